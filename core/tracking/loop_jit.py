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
births, end of slot), its state in a few tuples of arrays (:data:`Tracks`, :data:`Registers`,
:data:`Candidates`). The helpers are inlined into it by numba (``inline="always"``): compiled as
separate functions they made the loop 4-7 % slower (each call passes some 30 arrays, and LLVM probably loses
the knowledge that the tables are distinct allocations); inlined, it is as fast as the one-function
loop it replaced. :func:`lsap` stays one function (see its docstring).
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np

from ..fusion.jit import AVAILABLE, njit
from .kalman import FloatArray

IntArray = np.ndarray

__all__ = ["AVAILABLE", "lsap", "run_slots"]

_INF = np.inf


@njit(cache=True)
def _mean(a: FloatArray) -> float:  # pragma: no cover - compiled
    """``np.mean`` of a contiguous 1-D array, with numpy's pairwise summation (bit for bit)."""
    return float(_pairwise(a, 0, a.shape[0]) / a.shape[0])


@njit(cache=True)
def _block(a: FloatArray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """numpy's pairwise-sum leaf (n <= 128): eight running sums, then the remainder."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - n % 8:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return float(res)


@njit(cache=True)
def _pairwise(a: FloatArray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """numpy's pairwise summation of ``a[lo:lo + n]``; its recursion written with an explicit
    stack (numba's cached code does not take recursive functions reliably)."""
    if n <= 128:
        return _block(a, lo, n)
    s_lo = np.empty(64, np.int64)
    s_n = np.empty(64, np.int64)
    s_st = np.empty(64, np.int64)
    vals = np.empty(64)
    top, nv = 0, 0
    s_lo[0], s_n[0], s_st[0] = lo, n, 0
    while top >= 0:
        cl, cn = s_lo[top], s_n[top]
        half = cn // 2
        half -= half % 8
        if cn <= 128:
            vals[nv] = _block(a, cl, cn)
            nv += 1
            top -= 1
        elif s_st[top] == 0:
            s_st[top] = 1
            top += 1
            s_lo[top], s_n[top], s_st[top] = cl, half, 0
        elif s_st[top] == 1:
            s_st[top] = 2
            top += 1
            s_lo[top], s_n[top], s_st[top] = cl + half, cn - half, 0
        else:
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
    return float(vals[0])


@njit(cache=True)
def lsap(cost: FloatArray) -> tuple[IntArray, IntArray]:  # noqa: C901  # pragma: no cover - compiled; kept whole for speed
    """Minimum-cost assignment of a dense (nr, nc) cost matrix: ``(rows, cols)`` sorted by row,
    as :func:`scipy.optimize.linear_sum_assignment` (same algorithm, same tie-breaking).

    Returns two (min(nr, nc),) int64 arrays. One function on purpose (an exception to the
    complexity limit, listed in the ruff configuration): the tracker solves one assignment of some
    80 x 70 per slot, so this loop is most of :func:`run_slots`' time, and every split of it
    measured slower. With the shortest augmenting path (per row) and its column scan (per step) as
    separate compiled functions it ran 15-50 % slower (each call passes the scratch arrays, and
    LLVM probably no longer knows that ``u``, ``v``, ``spc`` and ``c`` are distinct allocations);
    inlined by numba (``inline="always"``), still 2-6 % slower. It reads as the algorithm it ports:
    for each row, Dijkstra on the reduced costs to the nearest free column (the ``while sink == -1``
    loop), then the dual update and the flip of the augmenting path.
    """
    nr0, nc0 = cost.shape
    transpose = nc0 < nr0
    c = cost.T.copy() if transpose else cost.copy()
    nr, nc = c.shape
    u = np.zeros(nr)
    v = np.zeros(nc)
    spc = np.empty(nc)
    path = np.full(nc, -1, np.int64)
    col4row = np.full(nr, -1, np.int64)
    row4col = np.full(nc, -1, np.int64)
    sr = np.zeros(nr, np.bool_)
    sc = np.zeros(nc, np.bool_)
    remaining = np.empty(nc, np.int64)
    for cur in range(nr):
        min_val = 0.0
        num_rem = nc
        for it in range(nc):
            remaining[it] = nc - it - 1
        sr[:] = False
        sc[:] = False
        spc[:] = _INF
        sink = -1
        i = cur
        while sink == -1:
            index = -1
            lowest = _INF
            sr[i] = True
            for it in range(num_rem):
                j = remaining[it]
                r = min_val + c[i, j] - u[i] - v[j]
                if r < spc[j]:
                    path[j] = i
                    spc[j] = r
                if spc[j] < lowest or (spc[j] == lowest and row4col[j] == -1):
                    lowest = spc[j]
                    index = it
            min_val = lowest
            if min_val == _INF:
                raise ValueError("infeasible cost matrix")
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            sc[j] = True
            num_rem -= 1
            remaining[index] = remaining[num_rem]
        u[cur] += min_val
        for i in range(nr):
            if sr[i] and i != cur:
                u[i] += min_val - spc[col4row[i]]
        for j in range(nc):
            if sc[j]:
                v[j] -= min_val - spc[j]
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            j, col4row[i] = col4row[i], j
            if i == cur:
                break
    if transpose:
        order = np.argsort(col4row, kind="mergesort")
        return col4row[order], order.astype(np.int64)
    return np.arange(nr, dtype=np.int64), col4row


@njit(cache=True)
def _inv2(m00: float, m01: float, m10: float, m11: float) -> tuple[float, float, float, float]:  # pragma: no cover
    det = m00 * m11 - m01 * m10
    return m11 / det, -m01 / det, -m10 / det, m00 / det


@njit(cache=True)
def _fuse(  # pragma: no cover - compiled
    rows: IntArray, R: FloatArray, Z: FloatArray
) -> tuple[float, float, float, float, float, float]:
    """Information-weighted mean of measurements ``Z[rows]`` (K, 2) with covariances ``R[rows]`` (K, 2, 2):
    ``(z0, z1, r00, r01, r10, r11)``, summed in the order of ``rows`` (as the numpy reference does)."""
    i00 = i01 = i10 = i11 = 0.0
    v0 = v1 = 0.0
    for p in rows:
        w00, w01, w10, w11 = _inv2(R[p, 0, 0], R[p, 0, 1], R[p, 1, 0], R[p, 1, 1])
        i00 += w00
        i01 += w01
        i10 += w10
        i11 += w11
        v0 += w00 * Z[p, 0] + w01 * Z[p, 1]
        v1 += w10 * Z[p, 0] + w11 * Z[p, 1]
    r00, r01, r10, r11 = _inv2(i00, i01, i10, i11)
    return r00 * v0 + r01 * v1, r10 * v0 + r11 * v1, r00, r01, r10, r11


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
#: ``score``, ``birth``, ``origin`` (M, 3) m (as the arguments of :func:`run_slots`).
Measurements: TypeAlias = tuple[
    FloatArray, FloatArray, FloatArray, IntArray, IntArray, IntArray, FloatArray, IntArray, FloatArray
]
#: Per class: ``q_c``, ``v0_c``, ``gate_c``, ``coast_c``, ``man_c``, ``half_h`` (see :func:`run_slots`).
PerClass: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
#: ``(person, gate_growth, mahalanobis_gate, tentative_penalty, slack_m)`` (see :func:`run_slots`).
GateSettings: TypeAlias = tuple[int, float, float, float, float]
#: A measurement and its covariance: ``(z0, z1, r00, r01, r10, r11)``, m and m^2.
Measurement: TypeAlias = tuple[float, float, float, float, float, float]


@njit(cache=True)
def _move_slot(  # pragma: no cover - compiled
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
    tracks = _new_tracks(64)
    n = 0
    regs = (np.zeros((64, n_classes)), np.zeros(64, np.int64), np.zeros(64, np.bool_))
    n_ids = 0
    cand = _new_candidates(64)  # per-slot scratch (grown on demand)
    meas = (t, xy, cov, cls, group, camera, score, birth, origin)
    per_class = (q_c, v0_c, gate_c, coast_c, man_c, half_h)
    gates = (person, gate_growth, mahalanobis_gate, tentative_penalty, slack_m)
    for s in range(bounds.shape[0] - 1):
        a0 = bounds[s]
        k = bounds[s + 1] - a0
        if k == 0:
            continue
        t_s = _mean(t[a0 : a0 + k])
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


@njit(cache=True)
def _new_tracks(cap: int) -> Tracks:  # pragma: no cover - compiled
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
def _new_candidates(cap: int) -> Candidates:  # pragma: no cover - compiled
    """:data:`Candidates` scratch of ``cap`` rows (uninitialised)."""
    return (
        np.empty(cap, np.int64),
        np.empty(cap, np.int64),
        np.empty((cap, 2)),
        np.empty((cap, 2, 2)),
        np.empty(cap),
        np.empty(cap, np.bool_),
    )


@njit(cache=True, inline="always")
def _expire(tracks: Tracks, n: int, t_s: float, coast_c: FloatArray) -> int:  # pragma: no cover - compiled
    """Drop the confirmed tracks past their coasting budget ``coast_c`` (per class, s) at the slot time
    ``t_s`` (s), before matching; returns the number of live tracks left."""
    x, P, tt, last, ids, tgroup, tcls, hits, misses, conf = tracks
    w = 0
    for i in range(n):
        if not (conf[i] and t_s - last[i] > coast_c[tcls[i]]):
            if w != i:
                _move_slot(w, i, x, P, tt, last, ids, tgroup, tcls, hits, misses, conf)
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
        used_lsap = _choose(c_i, c_j, c_v, c_ok, n_c, camera[a0 : a0 + k], k, no_match)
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
                c_i, c_j, c_z, c_r, c_v, c_ok = _grow_candidates((c_i, c_j, c_z, c_r, c_v, c_ok))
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


@njit(cache=True)
def _grow_candidates(cand: Candidates) -> Candidates:  # pragma: no cover - compiled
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

    Several cameras' detections of one track are one information-weighted measurement (:func:`_fuse`); as in
    the reference, every track of the slot goes through it once one track has several.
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
            z0, z1, r00, r01, r10, r11 = _fuse(ch[q:e], c_r, c_z)
        _kalman_update(x, P, i, z0, z1, r00, r01, r10, r11)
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
            z = _fuse(rows, cov, xy)
        regs = _register(regs, n_ids, rows, meas, prov)
        if n == tracks[0].shape[0]:
            tracks = _grow_tracks(tracks, 2 * n)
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
    votes, reg_group, reg_conf = regs
    rcap = votes.shape[0]
    if nid == rcap:
        rcap *= 2
        votes = _grow_f2(votes, rcap)
        reg_group = _grow_i(reg_group, rcap)
        reg_conf = _grow_b(reg_conf, rcap)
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


@njit(cache=True)
def _grow_tracks(tracks: Tracks, cap: int) -> Tracks:  # pragma: no cover - compiled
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
                _move_slot(w, i, x, P, tt, last, ids, tgroup, tcls, hits, misses, conf)
            w += 1
    return w


@njit(cache=True)
def _choose(
    c_i: IntArray, c_j: IntArray, c_v: FloatArray, c_ok: np.ndarray, n_c: int, camera: IntArray, k: int, no_match: float
) -> bool:  # pragma: no cover - compiled
    """Mark in ``c_ok`` the candidates of the optimal assignment (rows: (track, camera), columns:
    measurements); candidates are sorted by track, as from ``np.nonzero``. True when the solver ran
    (False: no two candidates share a row or a column, and all are chosen).

    Args:
        c_i, c_j: (n_c,) track row and measurement within the slot of each candidate. c_v: (n_c,) costs.
        c_ok: (n_c,) bool, set here. camera: (k,) camera of each measurement of the slot.
        no_match: the cost of a pair that is not a candidate (never chosen).
    """
    col_cnt = np.zeros(k, np.int64)
    if not _clash(c_i, c_j, n_c, camera, col_cnt):
        c_ok[:n_c] = True
        return False
    key = np.empty(n_c, np.int64)
    for p in range(n_c):
        key[p] = c_i[p] * 64 + camera[c_j[p]]
    r_inv, n_r = _dense_rank(key)
    c_map = np.full(k, -1, np.int64)
    n_col = 0
    for jl in range(k):
        if col_cnt[jl]:
            c_map[jl] = n_col
            n_col += 1
    cost = np.full((n_r, n_col), no_match)
    cand = np.full((n_r, n_col), -1, np.int64)
    for p in range(n_c):
        cost[r_inv[p], c_map[c_j[p]]] = c_v[p]
        cand[r_inv[p], c_map[c_j[p]]] = p
    rr, cc = lsap(cost)
    c_ok[:n_c] = False
    for q in range(rr.shape[0]):
        if cost[rr[q], cc[q]] < no_match:
            c_ok[cand[rr[q], cc[q]]] = True
    return True


@njit(cache=True, inline="always")
def _clash(c_i: IntArray, c_j: IntArray, n_c: int, camera: IntArray, col_cnt: IntArray) -> bool:  # pragma: no cover
    """Whether two of the ``n_c`` candidates share a measurement, or a track and a camera (then the
    assignment needs the solver); counts each measurement's candidates into ``col_cnt`` (k,)."""
    clash = False
    for p in range(n_c):
        col_cnt[c_j[p]] += 1
        if col_cnt[c_j[p]] > 1:
            clash = True
        if not clash and p and c_i[p] == c_i[p - 1]:
            for g in range(p - 1, -1, -1):
                if c_i[g] != c_i[p]:
                    break
                if camera[c_j[g]] == camera[c_j[p]]:
                    clash = True
                    break
    return clash


@njit(cache=True, inline="always")
def _dense_rank(key: IntArray) -> tuple[IntArray, int]:  # pragma: no cover - compiled
    """``(rank, n)``: each key's rank (n,) among the ``n`` distinct values of ``key`` (n,), as
    ``np.unique(key, return_inverse=True)``."""
    r_ord = np.argsort(key, kind="mergesort")
    r_inv = np.empty(key.shape[0], np.int64)
    n_r = 0
    for q in range(key.shape[0]):
        p = r_ord[q]
        if q and key[p] != key[r_ord[q - 1]]:
            n_r += 1
        r_inv[p] = n_r
    return r_inv, n_r + 1


@njit(cache=True)
def _kalman_update(
    x: FloatArray, P: FloatArray, i: int, z0: float, z1: float, r00: float, r01: float, r10: float, r11: float
) -> None:  # pragma: no cover - compiled
    """:func:`.kalman.update` of track row ``i`` in place."""
    y0, y1 = z0 - x[i, 0], z1 - x[i, 1]
    s00, s01, s10, s11 = _inv2(P[i, 0, 0] + r00, P[i, 0, 1] + r01, P[i, 1, 0] + r10, P[i, 1, 1] + r11)
    g = np.empty((4, 2))
    for a in range(4):
        g[a, 0] = P[i, a, 0] * s00 + P[i, a, 1] * s10
        g[a, 1] = P[i, a, 0] * s01 + P[i, a, 1] * s11
    pn = np.empty((4, 4))
    for a in range(4):
        for b in range(4):
            pn[a, b] = P[i, a, b] - (g[a, 0] * P[i, 0, b] + g[a, 1] * P[i, 1, b])
    for a in range(4):
        x[i, a] = x[i, a] + (g[a, 0] * y0 + g[a, 1] * y1)
    for a in range(4):
        for b in range(4):
            P[i, a, b] = 0.5 * (pn[a, b] + pn[b, a])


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
