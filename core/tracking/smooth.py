"""Rauch-Tung-Striebel smoothing of many tracks at once, and resampling onto the slot grid.

A track is a time-ordered list of position measurements (one per camera detection, at the
camera's own capture time, so sync offsets between cameras cost nothing). The forward pass is
the constant-velocity filter of :mod:`.kalman`; the backward pass is RTS. Tracks of different
lengths are run together ("ragged batch"): step ``j`` of every track that has one is computed
in one vectorised call, so the Python loop runs over the longest track only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..fusion import jit
from . import kalman
from .kalman import FloatArray

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Smoothed:
    """Smoothed states at the measurement times (M rows, sorted by track then time).

    Attributes:
        track: (M,) int64 track index (0..T-1).
        t: (M,) float64 seconds.
        x: (M, 4) float64 smoothed ``[x, y, vx, vy]``.
        P: (M, 4, 4) float64 smoothed covariance.
        x_filt: (M, 4) float64 forward-filtered (causal) states, for comparison.
        starts: (T + 1,) int64 row offsets of each track.
        order: (M,) int64: for :func:`rts_smooth` the input row of each output row; for
            :func:`smooth_batch` the output row of each input row (merged rows share one).
        R_meas: (M, 2, 2) float64 measurement covariance of each row.
        z: (M, 2) float64 measured position of each row (merged, as ``R_meas``), metres; None if not kept.
    """

    track: IntArray
    t: FloatArray
    x: FloatArray
    P: FloatArray
    x_filt: FloatArray
    starts: IntArray
    order: IntArray
    R_meas: FloatArray
    z: FloatArray | None = None


def _order(track: IntArray, t: FloatArray, n_tracks: int) -> tuple[IntArray, IntArray, IntArray]:
    order = np.lexsort((t, track))
    counts = np.bincount(track, minlength=n_tracks)
    starts = np.r_[0, np.cumsum(counts)]
    return order, counts, starts


def rts_smooth(
    track: IntArray,
    t: FloatArray,
    z: FloatArray,
    R: FloatArray,
    q: FloatArray,
    speed_sigma: FloatArray,
    *,
    outlier_nis: float = 25.0,
) -> Smoothed:
    """Filter and smooth every track.

    Args:
        track: (M,) int64 track index of each measurement, 0..T-1.
        t: (M,) seconds. z: (M, 2) metres. R: (M, 2, 2) square metres.
        q: (T,) process-noise spectral density per track, m^2/s^3.
        speed_sigma: (T,) prior standard deviation of the initial velocity, m/s.
        outlier_nis: a measurement whose squared Mahalanobis distance exceeds this has its ``R``
            inflated by ``nis / outlier_nis`` (a soft, robust update against bad ground points).

    Returns:
        :class:`Smoothed`, rows sorted by track then time.
    """
    n_tracks = int(q.shape[0])
    order, counts, starts = _order(track, t, n_tracks)
    tr, ts, zs, rs = track[order], t[order], z[order], R[order]
    m = ts.shape[0]
    xf = np.zeros((m, 4))
    pf = np.zeros((m, 4, 4))
    xp = np.zeros((m, 4))
    pp = np.zeros((m, 4, 4))
    if m == 0:
        return Smoothed(tr, ts, xf, pf, xf.copy(), starts, order, rs, zs)
    # Tracks by decreasing length: those still running at step j are a prefix.
    by_len = np.argsort(-counts, kind="stable")
    len_sorted = counts[by_len]
    first = starts[by_len[len_sorted > 0]]
    x0, p0 = kalman.initial_state(zs[first], rs[first], speed_sigma[by_len[len_sorted > 0]])
    xf[first], pf[first], xp[first], pp[first] = x0, p0, x0, p0
    n_max = int(len_sorted[0])
    for j in range(1, n_max):
        k = int(np.searchsorted(-len_sorted, -j, side="left"))  # tracks with length > j
        alive = by_len[:k]
        rows = starts[alive] + j
        dt = ts[rows] - ts[rows - 1]
        x_pred, p_pred = kalman.predict(xf[rows - 1], pf[rows - 1], dt, q[alive])
        y, s = kalman.innovation(x_pred, p_pred, zs[rows], rs[rows])
        nis = np.einsum("ni,nij,nj->n", y, kalman.inv2(s), y)
        inflate = np.maximum(nis / outlier_nis, 1.0)
        xf[rows], pf[rows], _ = kalman.update(x_pred, p_pred, zs[rows], rs[rows] * inflate[:, None, None])
        xp[rows], pp[rows] = x_pred, p_pred
    xs, ps = xf.copy(), pf.copy()
    for j in range(n_max - 2, -1, -1):
        k = int(np.searchsorted(-len_sorted, -(j + 1), side="left"))  # tracks with length > j + 1
        alive = by_len[:k]
        rows = starts[alive] + j
        dt = ts[rows + 1] - ts[rows]
        f = kalman.transition(dt)
        gain = pf[rows] @ np.swapaxes(f, 1, 2) @ np.linalg.inv(pp[rows + 1])
        xs[rows] = xf[rows] + np.einsum("nij,nj->ni", gain, xs[rows + 1] - xp[rows + 1])
        ps[rows] = pf[rows] + gain @ (ps[rows + 1] - pp[rows + 1]) @ np.swapaxes(gain, 1, 2)
    return Smoothed(track=tr, t=ts, x=xs, P=ps, x_filt=xf, starts=starts, order=order, R_meas=rs, z=zs)


def resample(sm: Smoothed, rate_hz: float, origin_s: float) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """Smoothed states on the slot grid ``origin_s + k / rate_hz`` between each track's first and
    last measurement.

    Positions use cubic Hermite interpolation between the bracketing smoothed states (positions
    and velocities at both ends), velocities its derivative; across a gap (an occlusion) this is
    the smooth curve that leaves and rejoins the track with the right speed.

    Returns:
        ``(track (K,), slot (K,), t (K,), state (K, 4))``, sorted by track then slot.
    """
    n_tracks = sm.starts.size - 1
    counts = np.diff(sm.starts)
    nonempty = np.nonzero(counts > 0)[0]
    if nonempty.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 4))
    t_first = sm.t[sm.starts[nonempty]]
    t_last = sm.t[sm.starts[nonempty + 1] - 1]
    k0 = np.ceil((t_first - origin_s) * rate_hz - 1e-9).astype(np.int64)
    k1 = np.floor((t_last - origin_s) * rate_hz + 1e-9).astype(np.int64)
    n_k = np.maximum(k1 - k0 + 1, 0)
    tr = np.repeat(nonempty, n_k)
    total = int(n_k.sum())
    slot = np.repeat(k0, n_k) + (np.arange(total) - np.repeat(np.cumsum(n_k) - n_k, n_k))
    tau = origin_s + slot / rate_hz
    i, j, h, s = bracket(sm.track, sm.t, sm.starts[tr], sm.starts[tr + 1] - 1, tr, tau)
    p0, v0, p1, v1 = sm.x[i, :2], sm.x[i, 2:], sm.x[j, :2], sm.x[j, 2:]
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    hh = h[:, None]
    pos = h00[:, None] * p0 + h10[:, None] * hh * v0 + h01[:, None] * p1 + h11[:, None] * hh * v1
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = (d00[:, None] * p0 + d01[:, None] * p1) / np.where(hh > 0, hh, 1.0)
        vel = vel + d10[:, None] * v0 + d11[:, None] * v1
    vel = np.where(hh > 0, vel, v0)
    del n_tracks
    return tr.astype(np.int64), slot.astype(np.int64), tau, np.concatenate([pos, vel], axis=1)


def bracket(
    track_rows: IntArray, t_rows: FloatArray, lo: IntArray, hi: IntArray, track: IntArray, t: FloatArray
) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """The rows that bracket each query time: for ``track`` (Q,), ``t`` (Q,) s, the last row ``i`` of that track
    with ``t_rows[i] <= t`` and the next ``j`` (both held within the track's rows ``lo`` .. ``hi`` (Q,)), their
    spacing ``h`` (Q,) s and the fraction ``s`` (Q,) in [0, 1] of the way from ``i`` to ``j``. The rows
    ``track_rows`` (K,), ``t_rows`` (K,) are sorted by track, then time."""
    key_rows = track_rows.astype(np.float64) * 1e7 + t_rows
    key_q = track.astype(np.float64) * 1e7 + t
    # The key is only exact to ~1e-9 s relative; fine for studies shorter than ~100 days.
    i = np.clip(np.searchsorted(key_rows, key_q + 1e-9, side="right") - 1, lo, hi)
    j = np.minimum(i + 1, hi)
    h = t_rows[j] - t_rows[i]
    s = np.where(h > 0, (t - t_rows[i]) / np.where(h > 0, h, 1.0), 0.0).clip(0.0, 1.0)
    return i, j, h, s


def smooth_batch(
    track: IntArray,
    t: FloatArray,
    z: FloatArray,
    R: FloatArray,
    q: FloatArray,
    speed_sigma: FloatArray,
    *,
    outlier_nis: float = 25.0,
    robust_passes: int = 1,
    x_init: FloatArray | None = None,
) -> Smoothed:
    """The same smoothed means as :func:`rts_smooth`, for all tracks in one banded solve.

    The RTS smoother's estimate is the minimiser of ``sum |z_i - H x_i|^2_{R_i^-1} +
    sum |x_{i+1} - F_i x_i|^2_{Q_i^-1}`` (+ the velocity prior), whose normal equations are
    block-tridiagonal (4x4 blocks). Stacking every track gives one symmetric banded system
    (bandwidth 7, no coupling between tracks) that :func:`scipy.linalg.solveh_banded` solves in
    linear time in C, instead of a Python loop over the longest track. The blocks are written
    out per axis (x and y are independent in ``F`` and ``Q``), because numpy's stacked 4x4
    products are slow. Measurements of one track less than 5 ms apart are merged first
    (information-weighted, at their mean time) so that ``Q`` stays invertible.
    ``robust_passes`` re-solves with ``R`` inflated by ``nis / outlier_nis`` for measurements
    with a larger squared Mahalanobis residual; with ``x_init`` ((M, 2) positions, one per input
    row, e.g. a previous smoothing at these measurements) the first weights come from its
    residuals and the unweighted solve is skipped.

    Returns a :class:`Smoothed` whose rows are the (merged) measurements; ``P`` and ``x_filt``
    are NaN (use :func:`track_ends` for covariances at the ends), ``order`` maps each input row
    to its output row.
    """

    n_tracks = int(q.shape[0])
    order = np.lexsort((t, track))
    tr, ts, zs, rs = track[order], t[order], z[order], R[order]
    # Merge near-simultaneous measurements of a track.
    new_group = np.r_[True, (tr[1:] != tr[:-1]) | (ts[1:] - ts[:-1] > 0.005)][: tr.size]
    gid = np.cumsum(new_group) - 1
    n = int(gid[-1]) + 1 if gid.size else 0
    mtr = tr[new_group]
    counts = np.bincount(mtr, minlength=n_tracks)
    starts = np.r_[0, np.cumsum(counts)]
    inv_out = np.empty(order.size, np.int64)
    inv_out[order] = gid
    if n == 0:
        empty = np.zeros((0, 4))
        return Smoothed(
            mtr, np.zeros(0), empty, np.zeros((0, 4, 4)), empty, starts, inv_out, np.zeros((0, 2, 2)), np.zeros((0, 2))
        )
    w = kalman.inv2(rs)
    wz = np.einsum("nij,nj->ni", w, zs)
    info: FloatArray = np.asarray(
        np.stack([np.stack([np.bincount(gid, w[:, i, j], n) for j in (0, 1)], -1) for i in (0, 1)], -2), np.float64
    )
    vec = np.column_stack([np.bincount(gid, wz[:, 0], n), np.bincount(gid, wz[:, 1], n)])
    tm = np.bincount(gid, ts, n) / np.bincount(gid, minlength=n)
    r_merged = kalman.inv2(info)
    zm = np.einsum("nij,nj->ni", r_merged, vec)

    # Banded lower form: ab[i, j] = A[j + i, j], unknown 4k + c is component c of row k. ``abv`` is
    # the same memory as (8, n, 4): strided views instead of index arrays (several times faster).
    ab0 = np.zeros((8, 4 * n))
    abv = ab0.reshape(8, n, 4)
    same = mtr[1:] == mtr[:-1]
    dt = np.where(same, tm[1:] - tm[:-1], 1.0)
    qi = q[mtr[:-1]]
    # Per axis, Q^-1 = (1/q) [[a, b], [b, c]]; F = [[1, dt], [0, 1]].
    a, b, c = 12.0 / dt**3 / qi, -6.0 / dt**2 / qi, 4.0 / dt / qi
    a, b, c = a * same, b * same, c * same
    ftmf = (a, a * dt + b, a * dt * dt + 2 * b * dt + c)  # F^T Q^-1 F: (pos-pos, pos-vel, vel-vel)
    mf = ((a, a * dt + b), (b, b * dt + c))  # Q^-1 F: rows (pos, vel) of k+1, cols (pos, vel) of k
    for axis in (0, 1):
        p, v = axis, axis + 2
        # Block k gets F^T Q^-1 F, block k+1 gets Q^-1 (diagonal blocks, lower triangle only).
        abv[0, :-1, p] += ftmf[0]
        abv[0, :-1, v] += ftmf[2]
        abv[v - p, :-1, p] += ftmf[1]
        abv[0, 1:, p] += a
        abv[0, 1:, v] += c
        abv[v - p, 1:, p] += b
        # Off-diagonal block (k+1, k) = -Q^-1 F: row 4(k+1) + r, column 4k + col.
        for r_i, r_c in ((0, p), (1, v)):
            for c_i, c_c in ((0, p), (1, v)):
                abv[4 + r_c - c_c, :-1, c_c] -= mf[r_i][c_i]
    first = np.r_[True, ~same]
    prior = 1.0 / speed_sigma[mtr[first]] ** 2
    abv[0, first, 2] += prior
    abv[0, first, 3] += prior
    weights = info
    x = np.zeros((n, 4))
    passes = robust_passes + 1
    if x_init is not None and robust_passes > 0:
        # Outlier weights from a solution the caller already has: one banded solve fewer.
        cnt = np.bincount(gid, minlength=n)
        xi = x_init[order]
        xm = np.column_stack([np.bincount(gid, xi[:, 0], n), np.bincount(gid, xi[:, 1], n)]) / cnt[:, None]
        weights = _robust_weights(zm - xm, info, outlier_nis)
        passes = robust_passes
    for k in range(passes):
        ab = ab0.copy()
        ab[0, 0::4] += weights[:, 0, 0]
        ab[0, 1::4] += weights[:, 1, 1]
        ab[1, 0::4] += weights[:, 1, 0]
        rhs = np.zeros((n, 4))
        rhs[:, :2] = np.einsum("nij,nj->ni", weights, zm)
        x = solve_banded(ab, rhs.reshape(-1)).reshape(n, 4)
        if k + 1 < passes:
            weights = _robust_weights(zm - x[:, :2], info, outlier_nis)
    nan4 = np.full((n, 4), np.nan)
    return Smoothed(
        track=mtr,
        t=tm,
        x=x,
        P=np.full((n, 4, 4), np.nan),
        x_filt=nan4,
        starts=starts,
        order=inv_out,
        R_meas=r_merged,
        z=zm,
    )


def solve_banded(ab: FloatArray, b: FloatArray) -> FloatArray:
    """``A x = b`` for a symmetric positive definite banded ``A`` in lower form (``ab[i, j] = A[j + i, j]``,
    (kd + 1, N)), ``b`` (N,): compiled (:func:`..fusion.jit.solveh_banded_lower`) when numba is there, else
    scipy's ``solveh_banded``."""
    from scipy.linalg import solveh_banded

    if jit.AVAILABLE:
        out: FloatArray = jit.solveh_banded_lower(ab, b)
        return out
    return np.asarray(solveh_banded(ab, b, lower=True, check_finite=False), np.float64)


def _robust_weights(resid: FloatArray, info: FloatArray, outlier_nis: float) -> FloatArray:
    """Information matrices (n, 2, 2) deflated by ``nis / outlier_nis`` where the residual
    (n, 2) has a larger squared Mahalanobis distance than ``outlier_nis``."""
    nis = np.einsum("ni,nij,nj->n", resid, info, resid)
    out: FloatArray = info / np.maximum(nis / outlier_nis, 1.0)[:, None, None]
    return out


def track_ends(
    sm: Smoothed, q: FloatArray, speed_sigma: FloatArray, window: int = 30
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Covariances at both ends of each track, from short filters over its last/first
    ``window`` measurements (forward from the end, backward in time from the start).

    Args:
        sm: smoothed tracks (rows = measurements, see :func:`smooth_batch`).
        q, speed_sigma: (T,) per track.

    Returns:
        ``(P_end (T, 4, 4), P_start (T, 4, 4), x_end (T, 4), x_start (T, 4))``; NaN for empty tracks.
    """
    n_tracks = sm.starts.size - 1
    counts = np.diff(sm.starts)
    rank = np.arange(sm.t.size) - np.repeat(sm.starts[:-1], counts)
    out_p = []
    for head in (False, True):
        sel = rank < window if head else rank >= np.repeat(counts, counts) - window
        t = -sm.t[sel] if head else sm.t[sel]
        res = rts_smooth(sm.track[sel], t, sm.x[sel, :2], sm.R_meas[sel], q, speed_sigma)
        p = np.full((n_tracks, 4, 4), np.nan)
        last = res.starts[1:] - 1
        has = np.diff(res.starts) > 0
        # The last row (in the filter's time) is the track's end, or its start when reversed.
        p[has] = res.P[last[has]]
        if head:
            p[:, :2, 2:] *= -1.0
            p[:, 2:, :2] *= -1.0
        out_p.append(p)
    has = counts > 0
    x_end = np.full((n_tracks, 4), np.nan)
    x_start = np.full((n_tracks, 4), np.nan)
    x_end[has] = sm.x[sm.starts[1:][has] - 1]
    x_start[has] = sm.x[sm.starts[:-1][has]]
    return out_p[0], out_p[1], x_end, x_start
