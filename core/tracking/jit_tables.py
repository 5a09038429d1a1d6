"""The state of the compiled slot loop (:mod:`.loop_jit`): the tuples it travels in, and their allocation,
growth and compaction.

:func:`.loop_jit.run_slots` keeps the live tracks, the id registers and a slot's gated candidates in tuples
of arrays (:data:`Tracks`, :data:`Registers`, :data:`Candidates`) that start at 64 rows and double when full;
its inputs travel as :data:`Measurements`, :data:`PerClass` and :data:`GateSettings`. These are the
containers the loop's steps read and write, not the tracking algorithm, so they live apart from it. The
functions here are compiled as functions of their own (``@njit``, not inlined into the loop): they run when
a table is created, fills up, or closes the gap of a dropped track.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np

from ..fusion.jit import njit
from .kalman import FloatArray

IntArray = np.ndarray

__all__ = [
    "Candidates",
    "GateSettings",
    "IntArray",
    "Measurement",
    "Measurements",
    "PerClass",
    "Registers",
    "Tracks",
    "grow_candidates",
    "grow_registers",
    "grow_tracks",
    "move_slot",
    "new_candidates",
    "new_tracks",
]
#: The live tracks, rows ``0..n-1`` of (``cap`` rows allocated): ``x`` (cap, 4) state (m, m/s), ``P``
#: (cap, 4, 4) its covariance, ``tt`` (cap,) time of the state (s), ``last`` (cap,) time of the last update
#: (s), ``ids`` (cap,) provisional id, ``tgroup`` (cap,) class group, ``tcls`` (cap,) class, ``hits``,
#: ``misses`` (cap,) counts, ``conf`` (cap,) bool, confirmed.
Tracks: TypeAlias = tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, IntArray, IntArray, IntArray, IntArray, IntArray, np.ndarray
]
#: The registers of every provisional id ``0..n_ids-1``: ``votes`` (rcap, n_classes) score-weighted class
#: votes, ``reg_group`` (rcap,) class group, ``reg_conf`` (rcap,) bool, confirmed.
Registers: TypeAlias = tuple[FloatArray, IntArray, np.ndarray]
#: The gated (track, measurement) candidates of a slot, rows ``0..n_c-1`` (``ccap`` allocated): ``c_i``
#: (ccap,) track row, ``c_j`` (ccap,) measurement within the slot, ``c_z`` (ccap, 2) m and ``c_r``
#: (ccap, 2, 2) m^2 the measurement at the track's class height, ``c_v`` (ccap,) cost, ``c_ok`` (ccap,) chosen.
Candidates: TypeAlias = tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray, np.ndarray]
#: The measurements, (M, ...) sorted by slot: ``t`` s, ``xy`` m, ``cov`` m^2, ``cls``, ``group``, ``camera``,
#: ``score``, ``birth``, ``origin`` (M, 3) m (as the arguments of :func:`.loop_jit.run_slots`).
Measurements: TypeAlias = tuple[
    FloatArray, FloatArray, FloatArray, IntArray, IntArray, IntArray, FloatArray, IntArray, FloatArray
]
#: Per class: ``q_c``, ``v0_c``, ``gate_c``, ``coast_c``, ``man_c``, ``half_h`` (see :func:`.loop_jit.run_slots`).
PerClass: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
#: ``(person, gate_growth, mahalanobis_gate, tentative_penalty, slack_m)`` (see :func:`.loop_jit.run_slots`).
GateSettings: TypeAlias = tuple[int, float, float, float, float]
#: A measurement and its covariance: ``(z0, z1, r00, r01, r10, r11)``, m and m^2.
Measurement: TypeAlias = tuple[float, float, float, float, float, float]


@njit(cache=True)
def new_tracks(cap: int) -> Tracks:  # pragma: no cover - compiled
    """An empty :data:`Tracks` table of ``cap`` rows."""
    return (
        np.zeros((cap, 4)),
        np.zeros((cap, 4, 4)),
        np.zeros(cap),
        np.zeros(cap),
        np.zeros(cap, np.int64),
        np.zeros(cap, np.int64),
        np.zeros(cap, np.int64),
        np.zeros(cap, np.int64),
        np.zeros(cap, np.int64),
        np.zeros(cap, np.bool_),
    )


@njit(cache=True)
def new_candidates(cap: int) -> Candidates:  # pragma: no cover - compiled
    """:data:`Candidates` scratch of ``cap`` rows (uninitialised)."""
    return (
        np.empty(cap, np.int64),
        np.empty(cap, np.int64),
        np.empty((cap, 2)),
        np.empty((cap, 2, 2)),
        np.empty(cap),
        np.empty(cap, np.bool_),
    )


@njit(cache=True)
def grow_tracks(tracks: Tracks, cap: int) -> Tracks:  # pragma: no cover - compiled
    """The :data:`Tracks` table with ``cap`` rows, the rows so far kept."""
    x, P, tt, last, ids, tgroup, tcls, hits, misses, conf = tracks
    return (
        _grow_f2(x, cap),
        _grow_f22(P, cap),
        _grow_f(tt, cap),
        _grow_f(last, cap),
        _grow_i(ids, cap),
        _grow_i(tgroup, cap),
        _grow_i(tcls, cap),
        _grow_i(hits, cap),
        _grow_i(misses, cap),
        _grow_b(conf, cap),
    )


@njit(cache=True)
def grow_candidates(cand: Candidates) -> Candidates:  # pragma: no cover - compiled
    """The candidate scratch with twice the rows (the rows so far kept; ``c_ok`` fresh, it is set later)."""
    c_i, c_j, c_z, c_r, c_v, _c_ok = cand
    ccap = 2 * c_i.shape[0]
    return (
        _grow_i(c_i, ccap),
        _grow_i(c_j, ccap),
        _grow_f2(c_z, ccap),
        _grow_f22(c_r, ccap),
        _grow_f(c_v, ccap),
        np.zeros(ccap, np.bool_),
    )


@njit(cache=True)
def grow_registers(regs: Registers, rcap: int) -> Registers:  # pragma: no cover - compiled
    """The :data:`Registers` with ``rcap`` rows, the rows so far kept."""
    votes, reg_group, reg_conf = regs
    return _grow_f2(votes, rcap), _grow_i(reg_group, rcap), _grow_b(reg_conf, rcap)


@njit(cache=True)
def move_slot(  # pragma: no cover - compiled
    w: int,
    i: int,
    x: FloatArray,
    P: FloatArray,
    tt: FloatArray,
    last: FloatArray,
    ids: IntArray,
    tgroup: IntArray,
    tcls: IntArray,
    hits: IntArray,
    misses: IntArray,
    conf: np.ndarray,
) -> None:
    """Slot ``i``'s live track into slot ``w`` (``w < i``): how the slot table closes the gaps of dropped tracks."""
    x[w] = x[i]
    P[w] = P[i]
    tt[w], last[w], ids[w], tgroup[w] = tt[i], last[i], ids[i], tgroup[i]
    tcls[w], hits[w], misses[w], conf[w] = tcls[i], hits[i], misses[i], conf[i]


@njit(cache=True)
def _grow_f(a: FloatArray, cap: int) -> FloatArray:  # pragma: no cover - compiled
    out = np.zeros(cap)
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_i(a: IntArray, cap: int) -> IntArray:  # pragma: no cover - compiled
    out = np.zeros(cap, np.int64)
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_b(a: np.ndarray, cap: int) -> np.ndarray:  # pragma: no cover - compiled
    out = np.zeros(cap, np.bool_)
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_f2(a: FloatArray, cap: int) -> FloatArray:  # pragma: no cover - compiled
    out = np.zeros((cap, a.shape[1]))
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_f22(a: FloatArray, cap: int) -> FloatArray:  # pragma: no cover - compiled
    out = np.zeros((cap, 2, 2)) if a.shape[1] == 2 else np.zeros((cap, 4, 4))
    out[: a.shape[0]] = a
    return out
