"""The online tracker's slot loop compiled with numba: the same algorithm as :class:`.tracker.Tracker`.

:class:`.tracker.Tracker` is the reference (pure numpy, one vectorised call per step of a slot);
its per-slot cost is almost all call overhead (~0.65 ms per slot for some 100 small numpy calls),
and the loop over slots cannot be vectorised because each slot depends on the tracks of the one
before. :func:`run_slots` runs every slot of a chunk in one compiled call, step for step the same
operations in the same order (prediction, distance/class/reclass/Mahalanobis gates, the optimal
assignment, the information-weighted update, births, confirmation and retirement), so its output
equals the reference's (checked in ``tests/unit/tracking/test_loop_jit.py``). The assignment
solver is a port of the shortest-augmenting-path algorithm that
:func:`scipy.optimize.linear_sum_assignment` uses (Crouse 2016), so ties resolve the same way.

numba is optional (:mod:`..fusion.jit`): :data:`AVAILABLE` is False without it (or with
``WORKER_NO_JIT=1`` in the environment) and :func:`.tracker.track_detections` then uses the numpy
tracker. Compiled code is cached on disk (``cache=True``): the first call in a fresh environment
compiles for ~15 s, later processes load it in ~0.3 s.

:func:`run_slots` is written as one helper per step of a slot (expiry, prediction, gates, update,
births, end of slot), its state in a few tuples of arrays (:data:`.jit_tables.Tracks`, ``Registers``,
``Candidates``). The helpers are inlined into it by numba (``inline="always"``): compiled as
separate functions they made the loop 4-7 % slower (each call passes some 30 arrays, and LLVM probably loses
the knowledge that the tables are distinct allocations); inlined, it is as fast as the one-function
loop it replaced. So this module holds :func:`run_slots` and all its step helpers, and two others hold what
those call as functions of their own: :mod:`.jit_tables` the state tuples (allocation, growth, compaction),
:mod:`.jit_kernels` the numerics (the assignment with :func:`lsap`, which stays one function, see its
docstring; the pairwise mean; fusion; the Kalman update). numba's disk cache checks only the file of the
function it caches: after editing either of those, delete ``core/tracking/__pycache__/*.nb[ic]`` (or touch
this file), or later processes load the old :func:`run_slots` from the cache.
"""

from __future__ import annotations

import numpy as np

from ..fusion.jit import AVAILABLE, njit
from .jit_kernels import choose, fuse, kalman_update, lsap, pairwise_mean
from .jit_tables import (
    Candidates,
    GateSettings,
    IntArray,
    Measurement,
    Measurements,
    PerClass,
    Registers,
    Tracks,
    grow_candidates,
    grow_registers,
    grow_tracks,
    move_slot,
    new_candidates,
    new_tracks,
)
from .kalman import FloatArray

__all__ = ["AVAILABLE", "lsap", "run_slots"]


@njit(cache=True)
def run_slots(
    bounds: IntArray,
    t: FloatArray,
    xy: FloatArray,
    cov: FloatArray,
    cls: IntArray,
    group: IntArray,
    camera: IntArray,
    score: FloatArray,
    birth: IntArray,
    origin: FloatArray,
    use_origin: bool,
    q_c: FloatArray,
    v0_c: FloatArray,
    gate_c: FloatArray,
    coast_c: FloatArray,
    man_c: FloatArray,
    half_h: FloatArray,
    person: int,
    n_classes: int,
    gate_growth: float,
    mahalanobis_gate: float,
    min_hits: int,
    tentative_max_misses: int,
    tentative_penalty: float,
    slack_m: float,
    no_match: float,
) -> tuple[IntArray, FloatArray, IntArray, np.ndarray, int]:  # pragma: no cover - compiled
    """All slots of :func:`.tracker._run` in one call.

    Per slot, as :meth:`.tracker.Tracker.step`: expiry (:func:`_expire`), then with live tracks the
    prediction, gates, assignment and update (:func:`_match_and_update`), the births (:func:`_births`) and
    the end of the slot (:func:`_end_slot`). The parameters are the tracker's arrays and settings as they
    are (the one caller, :func:`.tracker._run_compiled`, passes them); inside they travel as the tuples
    :data:`Measurements`, :data:`PerClass` and :data:`GateSettings`, and the state as :data:`Tracks`,
    :data:`Registers` and :data:`Candidates`.

    Args:
        bounds: (S + 1,) row bounds of the slots in the measurement arrays (sorted by slot).
        t: (M,) s. xy: (M, 2) m. cov: (M, 2, 2) m^2. cls, group, camera, birth: (M,) int64
            (``birth`` non-decreasing within a slot). score: (M,). origin: (M, 3) m, read only
            with ``use_origin``.
        q_c, v0_c, gate_c, coast_c, man_c: per class (the tracker's per-class settings; ``man_c``
            squared). half_h: (n_classes,) half class heights, m. The rest: :class:`.TrackerConfig`.

    Returns:
        ``(prov (M,), votes (n_ids, n_classes), reg_group (n_ids,), reg_conf (n_ids,), n_ids)``.
    """
    prov = np.full(t.shape[0], -1, np.int64)
    tracks = new_tracks(64)
    n = 0
    regs = (np.zeros((64, n_classes)), np.zeros(64, np.int64), np.zeros(64, np.bool_))
    n_ids = 0
    cand = new_candidates(64)  # per-slot scratch (grown on demand)
    meas = (t, xy, cov, cls, group, camera, score, birth, origin)
    per_class = (q_c, v0_c, gate_c, coast_c, man_c, half_h)
    gates = (person, gate_growth, mahalanobis_gate, tentative_penalty, slack_m)
    for s in range(bounds.shape[0] - 1):
        a0 = bounds[s]
        k = bounds[s + 1] - a0
        if k == 0:
            continue
        t_s = pairwise_mean(t[a0 : a0 + k])
        n = _expire(tracks, n, t_s, coast_c)
        got = np.full(k, -1, np.int64)  # live-track row that took each measurement
        if n:
            cand = _match_and_update(
                tracks, n, t_s, a0, k, meas, use_origin, cand, regs[0], per_class, gates, no_match, got
            )
        ids = tracks[4]
        for jl in range(k):
            if got[jl] >= 0:
                prov[a0 + jl] = ids[got[jl]]
        tracks, n, regs, n_ids = _births(tracks, n, regs, n_ids, a0, got, meas, v0_c, prov)
        n = _end_slot(tracks, n, t_s, regs, coast_c, min_hits, tentative_max_misses)
    votes, reg_group, reg_conf = regs
    return prov, votes[:n_ids].copy(), reg_group[:n_ids].copy(), reg_conf[:n_ids].copy(), n_ids


@njit(cache=True, inline="always")
def _expire(tracks: Tracks, n: int, t_s: float, coast_c: FloatArray) -> int:  # pragma: no cover - compiled
    """Drop the confirmed tracks past their coasting budget ``coast_c`` (per class, s) at the slot time
    ``t_s`` (s), before matching; returns the number of live tracks left."""
    x, P, tt, last, ids, tgroup, tcls, hits, misses, conf = tracks
    w = 0
    for i in range(n):
        if not (conf[i] and t_s - last[i] > coast_c[tcls[i]]):
            if w != i:
                move_slot(w, i, x, P, tt, last, ids, tgroup, tcls, hits, misses, conf)
            w += 1
    return w


@njit(cache=True, inline="always")
def _match_and_update(  # pragma: no cover - compiled
    tracks: Tracks,
    n: int,
    t_s: float,
    a0: int,
    k: int,
    meas: Measurements,
    use_origin: bool,
    cand: Candidates,
    votes: FloatArray,
    per_class: PerClass,
    gates: GateSettings,
    no_match: float,
    got: IntArray,
) -> Candidates:
    """Predict the ``n`` live tracks to ``t_s`` (s), gate them against the ``k`` measurements of the slot
    (rows ``a0..a0+k-1``), assign (at most one per track and camera) and update the tracks.

    Fills ``got`` (k,) with the track row that took each measurement and adds the votes; returns the
    candidate scratch (grown if it had to be).
    """
    _t, _xy, _cov, cls, _group, camera, _score, _birth, origin = meas
    _predict(tracks, n, t_s, per_class[0])
    reclass = _any_reclass(cls, origin, a0, k, gates[0]) if use_origin else False
    n_c, cand = _candidates(tracks, n, t_s, a0, k, meas, reclass, cand, per_class, gates)
    if n_c:
        c_i, c_j, _c_z, _c_r, c_v, c_ok = cand
        used_lsap = choose(c_i, c_j, c_v, c_ok, n_c, camera[a0 : a0 + k], k, no_match)
        ch = _chosen_in_order(cand, n_c, used_lsap, camera, a0)
        _update_chosen(tracks, ch, cand, t_s, a0, meas, votes, got)
    return cand


@njit(cache=True, inline="always")
def _predict(tracks: Tracks, n: int, t_s: float, q_c: FloatArray) -> None:  # pragma: no cover - compiled
    """Every live track to ``t_s`` (s), in place: :func:`.kalman.predict`, element for element, with the
    process noise ``q_c`` (per class, m^2/s^3)."""
    x, P, tt, _last, _ids, _tgroup, tcls, _hits, _misses, _conf = tracks
    for i in range(n):
        dt = max(t_s - tt[i], 0.0)
        q = q_c[tcls[i]]
        x[i, 0] = x[i, 0] + dt * x[i, 2]
        x[i, 1] = x[i, 1] + dt * x[i, 3]
        A00, A01, A10, A11 = P[i, 0, 0], P[i, 0, 1], P[i, 1, 0], P[i, 1, 1]
        B00, B01, B10, B11 = P[i, 0, 2], P[i, 0, 3], P[i, 1, 2], P[i, 1, 3]
        C00, C01, C10, C11 = P[i, 2, 2], P[i, 2, 3], P[i, 3, 2], P[i, 3, 3]
        dd = dt * dt
        P[i, 0, 0] = A00 + dt * (B00 + B00) + dd * C00
        P[i, 0, 1] = A01 + dt * (B01 + B10) + dd * C01
        P[i, 1, 0] = A10 + dt * (B10 + B01) + dd * C10
        P[i, 1, 1] = A11 + dt * (B11 + B11) + dd * C11
        P[i, 0, 2] = B00 + dt * C00
        P[i, 0, 3] = B01 + dt * C01
        P[i, 1, 2] = B10 + dt * C10
        P[i, 1, 3] = B11 + dt * C11
        P[i, 2, 0] = B00 + dt * C00
        P[i, 2, 1] = B10 + dt * C01
        P[i, 3, 0] = B01 + dt * C10
        P[i, 3, 1] = B11 + dt * C11
        qa, qb, qc = q * dt**3.0 / 3.0, q * dt**2.0 / 2.0, q * dt
        P[i, 0, 0] += qa
        P[i, 1, 1] += qa
        P[i, 0, 2] += qb
        P[i, 1, 3] += qb
        P[i, 2, 0] += qb
        P[i, 3, 1] += qb
        P[i, 2, 2] += qc
        P[i, 3, 3] += qc
        tt[i] = t_s


@njit(cache=True, inline="always")
def _any_reclass(cls: IntArray, origin: FloatArray, a0: int, k: int, person: int) -> bool:  # pragma: no cover
    """Whether the slot (rows ``a0..a0+k-1``) has a vehicle measurement with a known camera height, i.e.
    whether vehicle detections may be moved to their track's class height."""
    for j in range(a0, a0 + k):  # noqa: SIM110 (a loop, not a generator, in compiled code)
        if cls[j] != person and np.isfinite(origin[j, 2]):
            return True
    return False


@njit(cache=True, inline="always")
def _candidates(  # pragma: no cover - compiled
    tracks: Tracks,
    n: int,
    t_s: float,
    a0: int,
    k: int,
    meas: Measurements,
    reclass: bool,
    cand: Candidates,
    per_class: PerClass,
    gates: GateSettings,
) -> tuple[int, Candidates]:
    """The gated candidates of the slot, in the order of ``np.nonzero`` over (track, measurement):
    ``(n_c, cand)``, the scratch grown if it had to be.

    Per track, the slot's measurements of its class group within its distance gate (m, growing with the
    time since its last update; with ``reclass``, a vehicle track's is wider by ``slack_m``), then, with
    ``reclass``, moved to the track's class height (:func:`_at_track_height`) and within the exact gate,
    then within the Mahalanobis gate (:func:`_gated_cost`).
    """
    x, P, _tt, last, _ids, tgroup, tcls, _hits, _misses, conf = tracks
    _t, xy, cov, cls, group, _camera, _score, _birth, origin = meas
    _q_c, _v0_c, gate_c, _coast_c, man_c, half_h = per_class
    person, gate_growth, mahalanobis_gate, tentative_penalty, slack_m = gates
    c_i, c_j, c_z, c_r, c_v, c_ok = cand
    n_c = 0
    for i in range(n):
        gate = gate_c[tcls[i]] + gate_growth * max(t_s - last[i], 0.0)
        wide = gate + (slack_m * (tcls[i] != person) if reclass else 0.0)
        for jl in range(k):
            j = a0 + jl
            dx = xy[j, 0] - x[i, 0]
            dy = xy[j, 1] - x[i, 1]
            if not (dx * dx + dy * dy <= wide * wide and tgroup[i] == group[j]):
                continue
            z = (xy[j, 0], xy[j, 1], cov[j, 0, 0], cov[j, 0, 1], cov[j, 1, 0], cov[j, 1, 1])
            ex, ey = dx, dy
            if reclass:
                dc, nc_ = cls[j], tcls[i]
                z = _at_track_height(
                    z, origin[j, 0], origin[j, 1], origin[j, 2], dc, nc_, half_h[dc], half_h[nc_], person
                )
                ex, ey = z[0] - x[i, 0], z[1] - x[i, 1]
                if not (ex * ex + ey * ey <= gate * gate):
                    continue
            ok, value = _gated_cost(
                P[i, 0, 0],
                P[i, 0, 1],
                P[i, 1, 1],
                z,
                man_c[tcls[i]],
                ex,
                ey,
                mahalanobis_gate,
                conf[i],
                tentative_penalty,
            )
            if not ok:
                continue
            if n_c == c_i.shape[0]:
                c_i, c_j, c_z, c_r, c_v, c_ok = grow_candidates((c_i, c_j, c_z, c_r, c_v, c_ok))
            c_i[n_c], c_j[n_c], c_v[n_c] = i, jl, value
            c_z[n_c, 0], c_z[n_c, 1] = z[0], z[1]
            c_r[n_c, 0, 0], c_r[n_c, 0, 1], c_r[n_c, 1, 0], c_r[n_c, 1, 1] = z[2], z[3], z[4], z[5]
            n_c += 1
    return n_c, (c_i, c_j, c_z, c_r, c_v, c_ok)


@njit(cache=True, inline="always")
def _at_track_height(  # pragma: no cover - compiled
    z: Measurement, f0: float, f1: float, hh: float, dc: int, nc_: int, h_dc: float, h_nc: float, person: int
) -> Measurement:
    """A vehicle detection ``z`` (m, m^2) of class ``dc`` moved along its camera ray (camera at
    ``(f0, f1, hh)``, m) from its class's half height ``h_dc`` to the half height ``h_nc`` (m) of the track's
    class ``nc_``, covariance scaled to match; as it is for pedestrians, same classes, or an unknown camera
    height (:func:`~..fusion.projection.at_class_height`)."""
    z0, z1, r00, r01, r10, r11 = z
    if dc != person and nc_ != person and dc != nc_ and np.isfinite(hh):
        sc_ = (hh - h_nc) / (hh - h_dc)
        z0 = f0 + (z0 - f0) * sc_
        z1 = f1 + (z1 - f1) * sc_
        s2 = sc_ * sc_
        r00, r01, r10, r11 = r00 * s2, r01 * s2, r10 * s2, r11 * s2
    return z0, z1, r00, r01, r10, r11


@njit(cache=True, inline="always")
def _gated_cost(  # pragma: no cover - compiled
    p00: float,
    p01: float,
    p11: float,
    z: Measurement,
    man: float,
    ex: float,
    ey: float,
    mahalanobis_gate: float,
    confirmed: bool,
    tentative_penalty: float,
) -> tuple[bool, float]:
    """``(within the gate, cost)`` of a pair: the track's position covariance ``p00, p01, p11`` (m^2) plus
    the measurement's (``z``) and the squared manoeuvre allowance ``man`` (m^2), innovation ``(ex, ey)`` (m).
    Cost: squared Mahalanobis distance + log det of the innovation covariance, + ``tentative_penalty`` for
    a track not ``confirmed``."""
    aa = p00 + z[2] + man
    bb = p01 + z[3]
    dd_ = p11 + z[5] + man
    det = aa * dd_ - bb * bb
    m2 = (dd_ * ex * ex - 2.0 * bb * ex * ey + aa * ey * ey) / det
    if not (m2 <= mahalanobis_gate):
        return False, 0.0
    value = m2 + np.log(max(det, 1e-12))
    if not confirmed:
        value += tentative_penalty
    return True, value


@njit(cache=True, inline="always")
def _chosen_in_order(  # pragma: no cover - compiled
    cand: Candidates, n_c: int, used_lsap: bool, camera: IntArray, a0: int
) -> IntArray:
    """The chosen candidates (rows of ``cand``) in the reference's order: by track, then (after the solver) by
    camera (``camera`` (M,) of all measurements, the slot starting at row ``a0``)."""
    c_i, c_j, _c_z, _c_r, _c_v, c_ok = cand
    ch = np.empty(n_c, np.int64)
    n_ch = 0
    for p in range(n_c):
        if c_ok[p]:
            ch[n_ch] = p
            n_ch += 1
    ch = ch[:n_ch]
    if used_lsap:
        rk = np.empty(n_ch, np.int64)
        for q in range(n_ch):
            rk[q] = c_i[ch[q]] * 64 + camera[a0 + c_j[ch[q]]]
        ch = ch[np.argsort(rk, kind="mergesort")]
    return ch


@njit(cache=True, inline="always")
def _any_repeat(keys: IntArray, rows: IntArray, offset: int) -> bool:  # pragma: no cover - compiled
    """Whether two consecutive entries of ``rows`` have one key (``keys[offset + rows[f]]``)."""
    for f in range(1, rows.shape[0]):  # noqa: SIM110 (a loop, not a generator, in compiled code)
        if keys[offset + rows[f]] == keys[offset + rows[f - 1]]:
            return True
    return False


@njit(cache=True, inline="always")
def _run_end(keys: IntArray, rows: IntArray, offset: int, f: int) -> int:  # pragma: no cover - compiled
    """End (exclusive) of the run of entries of ``rows`` from ``f`` on with the key of ``rows[f]``."""
    key = keys[offset + rows[f]]
    e = f + 1
    while e < rows.shape[0] and keys[offset + rows[e]] == key:
        e += 1
    return e


@njit(cache=True, inline="always")
def _update_chosen(  # pragma: no cover - compiled
    tracks: Tracks,
    ch: IntArray,
    cand: Candidates,
    t_s: float,
    a0: int,
    meas: Measurements,
    votes: FloatArray,
    got: IntArray,
) -> None:
    """Kalman update of each track with its chosen candidates ``ch`` (sorted by track), in place, and their
    class votes; ``got`` (k,) gets the track row of each measurement taken.

    Several cameras' detections of one track are one information-weighted measurement (:func:`.jit_kernels.fuse`);
    as in the reference, every track of the slot goes through it once one track has several.
    """
    x, P, _tt, last, ids, _tgroup, _tcls, hits, misses, _conf = tracks
    c_i, c_j, c_z, c_r, _c_v, _c_ok = cand
    _t, _xy, _cov, cls, _group, _camera, score, _birth, _origin = meas
    n_ch = ch.shape[0]
    any_multi = _any_repeat(c_i, ch, 0)
    q = 0
    while q < n_ch:
        i = c_i[ch[q]]
        e = _run_end(c_i, ch, 0, q)
        if not any_multi:
            p = ch[q]
            z0, z1 = c_z[p, 0], c_z[p, 1]
            r00, r01, r10, r11 = c_r[p, 0, 0], c_r[p, 0, 1], c_r[p, 1, 0], c_r[p, 1, 1]
        else:
            z0, z1, r00, r01, r10, r11 = fuse(ch[q:e], c_r, c_z)
        kalman_update(x, P, i, z0, z1, r00, r01, r10, r11)
        last[i] = t_s
        hits[i] += 1
        misses[i] = -1
        for g in range(q, e):
            jl = c_j[ch[g]]
            votes[ids[i], cls[a0 + jl]] += score[a0 + jl]
            got[jl] = i
        q = e


@njit(cache=True, inline="always")
def _births(  # pragma: no cover - compiled
    tracks: Tracks,
    n: int,
    regs: Registers,
    n_ids: int,
    a0: int,
    got: IntArray,
    meas: Measurements,
    v0_c: FloatArray,
    prov: IntArray,
) -> tuple[Tracks, int, Registers, int]:
    """One tentative track per birth key among the slot's free measurements (``got < 0``; keys are sorted
    within a slot, so a key's free rows are contiguous among the free rows), at the (fused) measurement,
    at rest with speed sigma ``v0_c`` (per class, m/s). Sets ``prov`` of those rows to the new ids.

    Returns ``(tracks, n, regs, n_ids)``, the tables grown if they had to be.
    """
    _t, xy, cov, _cls, _group, _camera, _score, birth, _origin = meas
    free = np.nonzero(got < 0)[0]
    n_free = free.shape[0]
    any_multi = _any_repeat(birth, free, a0)
    f = 0
    while f < n_free:
        e = _run_end(birth, free, a0, f)
        rows = a0 + free[f:e]
        if not any_multi:
            j = rows[0]
            z = (xy[j, 0], xy[j, 1], cov[j, 0, 0], cov[j, 0, 1], cov[j, 1, 0], cov[j, 1, 1])
        else:
            z = fuse(rows, cov, xy)
        regs = _register(regs, n_ids, rows, meas, prov)
        if n == tracks[0].shape[0]:
            tracks = grow_tracks(tracks, 2 * n)
        _start_track(tracks, n, n_ids, z, rows[0], meas, regs[0], v0_c)
        n_ids += 1
        n += 1
        f = e
    return tracks, n, regs, n_ids


@njit(cache=True, inline="always")
def _register(  # pragma: no cover - compiled
    regs: Registers, nid: int, rows: IntArray, meas: Measurements, prov: IntArray
) -> Registers:
    """Register the provisional id ``nid`` for the measurements ``rows`` (their class votes, the first one's
    group) and set their ``prov``; returns the registers, doubled if they were full."""
    _t, _xy, _cov, cls, group, _camera, score, _birth, _origin = meas
    if nid == regs[0].shape[0]:
        regs = grow_registers(regs, 2 * nid)
    votes, reg_group, reg_conf = regs
    for j in rows:
        votes[nid, cls[j]] += score[j]
        prov[j] = nid
    reg_group[nid] = group[rows[0]]
    return votes, reg_group, reg_conf


@njit(cache=True, inline="always")
def _start_track(  # pragma: no cover - compiled
    tracks: Tracks,
    n: int,
    nid: int,
    z: Measurement,
    j_first: int,
    meas: Measurements,
    votes: FloatArray,
    v0_c: FloatArray,
) -> None:
    """Row ``n`` of ``tracks`` (allocated): a tentative track of id ``nid`` at ``z`` (m, m^2), at rest with
    speed sigma ``v0_c`` (m/s) of its voted class, at the time and group of measurement ``j_first``."""
    x, P, tt, last, ids, tgroup, tcls, hits, misses, conf = tracks
    t, _xy, _cov, _cls, group, _camera, _score, _birth, _origin = meas
    z0, z1, r00, r01, r10, r11 = z
    new_cls = np.argmax(votes[nid])
    x[n, 0], x[n, 1], x[n, 2], x[n, 3] = z0, z1, 0.0, 0.0
    P[n] = 0.0
    P[n, 0, 0], P[n, 0, 1], P[n, 1, 0], P[n, 1, 1] = r00, r01, r10, r11
    sig = v0_c[new_cls]
    P[n, 2, 2] = sig * sig
    P[n, 3, 3] = sig * sig
    tt[n] = t[j_first]
    last[n] = t[j_first]
    ids[n], tgroup[n], tcls[n] = nid, group[j_first], new_cls
    hits[n], misses[n], conf[n] = 1, -1, False


@njit(cache=True, inline="always")
def _end_slot(  # pragma: no cover - compiled
    tracks: Tracks, n: int, t_s: float, regs: Registers, coast_c: FloatArray, min_hits: int, tentative_max_misses: int
) -> int:
    """End of a slot: count misses, confirm tracks with ``min_hits`` hits, refresh classes from the votes, and
    drop tentative tracks past ``tentative_max_misses`` and confirmed ones past their coasting budget
    (``coast_c`` per class, s, at the slot time ``t_s``); returns the number of live tracks left."""
    x, P, tt, last, ids, tgroup, tcls, hits, misses, conf = tracks
    votes, _reg_group, reg_conf = regs
    w = 0
    for i in range(n):
        misses[i] += 1
        if not conf[i] and hits[i] >= min_hits:
            reg_conf[ids[i]] = True
            conf[i] = True
        tcls[i] = np.argmax(votes[ids[i]])
        drop = (not conf[i] and misses[i] > tentative_max_misses) or (conf[i] and t_s - last[i] > coast_c[tcls[i]])
        if not drop:
            if w != i:
                move_slot(w, i, x, P, tt, last, ids, tgroup, tcls, hits, misses, conf)
            w += 1
    return w
