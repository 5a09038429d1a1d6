"""The numeric kernels of the compiled slot loop (:mod:`.loop_jit`), each giving its numpy/scipy
reference's result bit for bit.

* :func:`choose`: a slot's assignment from its gated candidates, as :meth:`.tracker.Tracker._assign`: no
  solver when no two candidates share a measurement or a (track, camera) row (most slots); otherwise the
  (track, camera) x measurement cost matrix and :func:`lsap`, a port of the shortest-augmenting-path solver
  of :func:`scipy.optimize.linear_sum_assignment` (Crouse 2016), so ties resolve the same way.
* :func:`pairwise_mean`: ``np.mean`` of the slot's times, with numpy's pairwise summation.
* :func:`fuse`: the information-weighted mean of several cameras' measurements of one track;
  :func:`kalman_update`: :func:`.kalman.update` of one track row in place.

They live apart from the loop because each is self-contained numerics with a reference of its own
(``tests/unit/tracking/test_loop_jit.py`` checks :func:`lsap` against scipy, tied costs included), and
because they are compiled as functions of their own (``@njit``), not inlined into the loop as its step
helpers are. numba is optional (:mod:`..fusion.jit`): without it they stay plain Python and unused.
"""

from __future__ import annotations

import numpy as np

from ..fusion.jit import njit
from .jit_tables import IntArray
from .kalman import FloatArray

__all__ = ["choose", "fuse", "kalman_update", "lsap", "pairwise_mean"]

_INF = np.inf


@njit(cache=True)
def choose(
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
def lsap(cost: FloatArray) -> tuple[IntArray, IntArray]:  # noqa: C901  # pragma: no cover - compiled; kept whole for speed
    """Minimum-cost assignment of a dense (nr, nc) cost matrix: ``(rows, cols)`` sorted by row,
    as :func:`scipy.optimize.linear_sum_assignment` (same algorithm, same tie-breaking).

    Returns two (min(nr, nc),) int64 arrays. One function on purpose (an exception to the
    complexity limit, listed in the ruff configuration): the tracker solves one assignment of some
    80 x 70 per slot, so this loop is most of :func:`.loop_jit.run_slots`' time, and every split of it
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
def pairwise_mean(a: FloatArray) -> float:  # pragma: no cover - compiled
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
def _inv2(m00: float, m01: float, m10: float, m11: float) -> tuple[float, float, float, float]:  # pragma: no cover
    det = m00 * m11 - m01 * m10
    return m11 / det, -m01 / det, -m10 / det, m00 / det


@njit(cache=True)
def fuse(  # pragma: no cover - compiled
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
def kalman_update(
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
