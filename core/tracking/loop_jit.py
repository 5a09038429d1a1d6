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
"""

from __future__ import annotations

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
def lsap(cost: FloatArray) -> tuple[IntArray, IntArray]:  # pragma: no cover - compiled
    """Minimum-cost assignment of a dense (nr, nc) cost matrix: ``(rows, cols)`` sorted by row,
    as :func:`scipy.optimize.linear_sum_assignment` (same algorithm, same tie-breaking)."""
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

    Args:
        bounds: (S + 1,) row bounds of the slots in the measurement arrays (sorted by slot).
        t: (M,) s. xy: (M, 2) m. cov: (M, 2, 2) m^2. cls, group, camera, birth: (M,) int64
            (``birth`` non-decreasing within a slot). score: (M,). origin: (M, 3) m, read only
            with ``use_origin``.
        q_c, v0_c, gate_c, coast_c, man_c: per class (the tracker's per-class settings; ``man_c``
            squared). half_h: (n_classes,) half class heights, m. The rest: :class:`.TrackerConfig`.

    Returns:
        ``(prov (M,), votes (n_ids, n_classes), reg_group (n_ids,), reg_confirmed (n_ids,), n_ids)``.
    """
    m_total = t.shape[0]
    prov = np.full(m_total, -1, np.int64)
    cap = 64
    x = np.zeros((cap, 4))
    P = np.zeros((cap, 4, 4))
    tt = np.zeros(cap)
    last = np.zeros(cap)
    ids = np.zeros(cap, np.int64)
    tgroup = np.zeros(cap, np.int64)
    tcls = np.zeros(cap, np.int64)
    hits = np.zeros(cap, np.int64)
    misses = np.zeros(cap, np.int64)
    conf = np.zeros(cap, np.bool_)
    n = 0
    rcap = 64
    votes = np.zeros((rcap, n_classes))
    reg_group = np.zeros(rcap, np.int64)
    reg_conf = np.zeros(rcap, np.bool_)
    n_ids = 0
    # Per-slot scratch (grown on demand).
    ccap = 64
    c_i = np.empty(ccap, np.int64)
    c_j = np.empty(ccap, np.int64)
    c_z = np.empty((ccap, 2))
    c_r = np.empty((ccap, 2, 2))
    c_v = np.empty(ccap)
    c_ok = np.empty(ccap, np.bool_)
    for s in range(bounds.shape[0] - 1):
        a0 = bounds[s]
        k = bounds[s + 1] - a0
        if k == 0:
            continue
        t_s = _mean(t[a0 : a0 + k])
        # Expiry before matching.
        if n:
            w = 0
            for i in range(n):
                if not (conf[i] and t_s - last[i] > coast_c[tcls[i]]):
                    if w != i:
                        _move_slot(w, i, x, P, tt, last, ids, tgroup, tcls, hits, misses, conf)
                    w += 1
            n = w
        n_c = 0
        if n:
            # Prediction of every live track to t_s (kalman.predict, element for element).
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
            reclass = False
            if use_origin:
                for j in range(a0, a0 + k):
                    if cls[j] != person and np.isfinite(origin[j, 2]):
                        reclass = True
                        break
            # Candidates in the order of np.nonzero over (track, measurement).
            for i in range(n):
                gate = gate_c[tcls[i]] + gate_growth * max(t_s - last[i], 0.0)
                wide = gate + (slack_m * (tcls[i] != person) if reclass else 0.0)
                for jl in range(k):
                    j = a0 + jl
                    dx = xy[j, 0] - x[i, 0]
                    dy = xy[j, 1] - x[i, 1]
                    if not (dx * dx + dy * dy <= wide * wide and tgroup[i] == group[j]):
                        continue
                    z0, z1 = xy[j, 0], xy[j, 1]
                    r00, r01, r10, r11 = cov[j, 0, 0], cov[j, 0, 1], cov[j, 1, 0], cov[j, 1, 1]
                    ex, ey = dx, dy
                    if reclass:
                        dc, nc_ = cls[j], tcls[i]
                        hh = origin[j, 2]
                        if dc != person and nc_ != person and dc != nc_ and np.isfinite(hh):
                            sc_ = (hh - half_h[nc_]) / (hh - half_h[dc])
                            f0, f1 = origin[j, 0], origin[j, 1]
                            z0 = f0 + (z0 - f0) * sc_
                            z1 = f1 + (z1 - f1) * sc_
                            s2 = sc_ * sc_
                            r00, r01, r10, r11 = r00 * s2, r01 * s2, r10 * s2, r11 * s2
                        ex, ey = z0 - x[i, 0], z1 - x[i, 1]
                        if not (ex * ex + ey * ey <= gate * gate):
                            continue
                    man = man_c[tcls[i]]
                    aa = P[i, 0, 0] + r00 + man
                    bb = P[i, 0, 1] + r01
                    dd_ = P[i, 1, 1] + r11 + man
                    det = aa * dd_ - bb * bb
                    m2 = (dd_ * ex * ex - 2.0 * bb * ex * ey + aa * ey * ey) / det
                    if not (m2 <= mahalanobis_gate):
                        continue
                    if n_c == ccap:
                        ccap *= 2
                        c_i = _grow_i(c_i, ccap)
                        c_j = _grow_i(c_j, ccap)
                        c_z = _grow_f2(c_z, ccap)
                        c_r = _grow_f22(c_r, ccap)
                        c_v = _grow_f(c_v, ccap)
                        c_ok = np.zeros(ccap, np.bool_)
                    value = m2 + np.log(max(det, 1e-12))
                    if not conf[i]:
                        value += tentative_penalty
                    c_i[n_c], c_j[n_c], c_v[n_c] = i, jl, value
                    c_z[n_c, 0], c_z[n_c, 1] = z0, z1
                    c_r[n_c, 0, 0], c_r[n_c, 0, 1], c_r[n_c, 1, 0], c_r[n_c, 1, 1] = r00, r01, r10, r11
                    n_c += 1
        got = np.full(k, -1, np.int64)  # live-track row that took each measurement
        if n_c:
            used_lsap = _choose(c_i, c_j, c_v, c_ok, n_c, camera[a0 : a0 + k], k, no_match)
            # The chosen pairs in the reference's order: by track, then (after the solver) by camera.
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
            any_multi = False
            for q in range(1, n_ch):
                if c_i[ch[q]] == c_i[ch[q - 1]]:
                    any_multi = True
                    break
            q = 0
            while q < n_ch:
                i = c_i[ch[q]]
                e = q + 1
                while e < n_ch and c_i[ch[e]] == i:
                    e += 1
                if not any_multi:
                    p = ch[q]
                    z0, z1 = c_z[p, 0], c_z[p, 1]
                    r00, r01, r10, r11 = c_r[p, 0, 0], c_r[p, 0, 1], c_r[p, 1, 0], c_r[p, 1, 1]
                else:
                    # Several cameras' detections of one track: one information-weighted measurement
                    # (every track of the slot goes through this, as in the reference).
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
        for jl in range(k):
            if got[jl] >= 0:
                prov[a0 + jl] = ids[got[jl]]
        # Births: one tentative track per birth key among the free measurements (keys are sorted
        # within a slot, so a key's free rows are contiguous among the free rows).
        free = np.nonzero(got < 0)[0]
        n_free = free.shape[0]
        any_multi = False
        for f in range(1, n_free):
            if birth[a0 + free[f]] == birth[a0 + free[f - 1]]:
                any_multi = True
                break
        f = 0
        while f < n_free:
            key = birth[a0 + free[f]]
            e = f + 1
            while e < n_free and birth[a0 + free[e]] == key:
                e += 1
            if not any_multi:
                j = a0 + free[f]
                z0, z1 = xy[j, 0], xy[j, 1]
                r00, r01, r10, r11 = cov[j, 0, 0], cov[j, 0, 1], cov[j, 1, 0], cov[j, 1, 1]
            else:
                z0, z1, r00, r01, r10, r11 = _fuse(a0 + free[f:e], cov, xy)
            if n_ids == rcap:
                rcap *= 2
                votes = _grow_f2(votes, rcap)
                reg_group = _grow_i(reg_group, rcap)
                reg_conf = _grow_b(reg_conf, rcap)
            nid = n_ids
            n_ids += 1
            for g in range(f, e):
                j = a0 + free[g]
                votes[nid, cls[j]] += score[j]
                prov[j] = nid
            j_first = a0 + free[f]
            reg_group[nid] = group[j_first]
            new_cls = np.argmax(votes[nid])
            if n == cap:
                cap *= 2
                x = _grow_f2(x, cap)
                P = _grow_f22(P, cap)
                tt, last = _grow_f(tt, cap), _grow_f(last, cap)
                ids, tgroup, tcls = _grow_i(ids, cap), _grow_i(tgroup, cap), _grow_i(tcls, cap)
                hits, misses, conf = _grow_i(hits, cap), _grow_i(misses, cap), _grow_b(conf, cap)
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
            n += 1
            f = e
        # End of slot: misses, confirmation, classes, drops.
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
        n = w
    return prov, votes[:n_ids].copy(), reg_group[:n_ids].copy(), reg_conf[:n_ids].copy(), n_ids


@njit(cache=True)
def _choose(
    c_i: IntArray, c_j: IntArray, c_v: FloatArray, c_ok: np.ndarray, n_c: int, camera: IntArray, k: int, no_match: float
) -> bool:  # pragma: no cover - compiled
    """Mark in ``c_ok`` the candidates of the optimal assignment (rows: (track, camera), columns:
    measurements); candidates are sorted by track, as from ``np.nonzero``. True when the solver ran
    (False: no two candidates share a row or a column, and all are chosen)."""
    # Conflict-free (each row key and each measurement once): all are chosen.
    col_cnt = np.zeros(k, np.int64)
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
    if not clash:
        c_ok[:n_c] = True
        return False
    key = np.empty(n_c, np.int64)
    for p in range(n_c):
        key[p] = c_i[p] * 64 + camera[c_j[p]]
    r_ord = np.argsort(key, kind="mergesort")
    r_inv = np.empty(n_c, np.int64)
    n_r = 0
    for q in range(n_c):
        p = r_ord[q]
        if q and key[p] != key[r_ord[q - 1]]:
            n_r += 1
        r_inv[p] = n_r
    n_r += 1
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
