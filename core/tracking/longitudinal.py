"""Vehicle motion along its heading: a smoother in which a vehicle's speed changes only as a vehicle can.

The constant-velocity smoother (:mod:`.smooth`) has one process noise for both plan axes. A turn's centripetal
acceleration (``v^2 / r``: 1-3 m/s^2 in an intersection turn) and a jump of a vehicle's ground point look alike
to it, so its ``q`` must be loose enough to turn, and then a bus whose ground point moves a metre when a second
camera starts to see it "accelerates" by +-6 m/s^2, and its speed swings by 20 % where the conflicts measure it.

Given the vehicle's heading ``u_k`` (the speed-weighted heading smoother, :mod:`.heading`), the motion splits
into the part along the heading, where a vehicle's acceleration is bounded (its speed is a white-noise
acceleration process with a small spectral density ``q_long``), and the part across it, where a vehicle does
not move on its own (a small random walk ``q_lat`` for a drift within the lane, plus the heading's own error
times the distance travelled). Per track, the estimate minimises

    sum_k |z_k - p_k|^2_{W_k}  +  sum_k [a_k, s_k] Q_k^-1 [a_k, s_k]^T  +  sum_k l_k^2 / sigma_lat,k^2

over positions ``p_k`` (2) and speeds ``v_k`` (signed, along ``u_k``), with ``a_k = u_k . (p_{k+1} - p_k) -
dt_k v_k``, ``s_k = v_{k+1} - v_k``, ``l_k = n_k . (p_{k+1} - p_k)`` (``u``, ``n``: the unit heading and its
normal, at the step's middle), ``Q_k = q_long [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` (the white-noise acceleration
model of :mod:`.kalman`, along the heading only) and ``sigma_lat,k^2 = q_lat dt_k + (heading_sigma ds_k)^2``.
The headings are given, so the problem is linear: one symmetric banded solve for all tracks (3 unknowns per
measurement, bandwidth 5). ``W_k`` are the measurement informations with the outlier weights of the
constant-velocity pass (its residuals).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..classes import per_class
from . import kalman
from .smooth import Smoothed, bracket, solve_banded

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class LongitudinalConfig:
    """Settings of :func:`smooth_along_heading`.

    Attributes:
        process_noise: ``q_long`` per class, m^2/s^3: the spectral density of the white-noise acceleration
            along the heading. Its square root is the 1-sigma speed change a second may bring; 1.0 for a car
            (braking at 1 m/s^2 for a second is ordinary, 3-4 m/s^2 hard, and the measurements then take
            over), half that for a bus or a truck (their drivers accelerate and brake more gently, and their
            ground points jump most when a camera starts or stops seeing them).
        lateral_noise: ``q_lat``, m^2/s: the random walk across the heading (a drift within the lane, a lane
            change; 0.05: 0.22 m over a second).
        heading_sigma_rad: 1-sigma error of the given heading, radians: the step across it grows with the
            distance travelled (3 degrees, the heading smoother's error on straight paths in the harness).
        outlier_nis: measurements whose squared Mahalanobis residual in the constant-velocity pass exceeds
            this lose weight as there (:func:`.smooth.smooth_batch`).
        speed_sigma_mps: prior 1-sigma of a track's first speed, m/s (around 0; only a one-measurement track
            needs it).
        implausible_accel_mps2: a track whose constant-velocity smoothing accelerates or brakes harder than
            this somewhere is not smoothed along its heading (the pipeline's rule): no vehicle does more than
            1 g (friction at most 1; the bound of :mod:`core.measures.support`), so its positions belong to two
            road users (an id passed between them), and a smoothing with a vehicle's small process noise would
            only hide that from the plausibility check.
    """

    process_noise: dict[str, float] = field(
        default_factory=lambda: {"bicycle": 1.0, "motorcycle": 1.5, "car": 1.0, "bus": 0.5, "truck": 0.5}
    )
    lateral_noise: float = 0.05
    heading_sigma_rad: float = np.radians(3.0)
    outlier_nis: float = 25.0
    speed_sigma_mps: float = 10.0
    implausible_accel_mps2: float = 9.81


def headings_at(
    track_rows: IntArray, t_rows: FloatArray, heading: FloatArray, track: IntArray, t: FloatArray
) -> FloatArray:
    """Headings (radians) at times ``t`` (M,) of tracks ``track`` (M,), linearly interpolated (unwrapped) from
    each track's rows ``track_rows`` (K,), ``t_rows`` (K,), ``heading`` (K,) radians (rows grouped by track, in
    time order; held beyond a track's ends). NaN where the track has no row or a NaN heading near ``t``."""
    out = np.full(t.shape[0], np.nan)
    if track_rows.size == 0 or t.size == 0:
        return out
    starts = np.r_[0, np.flatnonzero(np.diff(track_rows)) + 1]
    ends = np.r_[starts[1:], track_rows.size]
    ids = track_rows[starts]
    pos = np.searchsorted(ids, track)
    pos = np.clip(pos, 0, ids.size - 1)
    has = ids[pos] == track
    lo, hi = starts[pos], ends[pos] - 1
    # Unwrapping over the whole column is exact within each track (the offsets between tracks are multiples
    # of 2 pi, and no interpolation crosses a track's bounds).
    unwrapped = heading.copy()
    finite = np.isfinite(unwrapped)
    unwrapped[finite] = np.unwrap(unwrapped[finite])
    i, j, _, s = bracket(track_rows, t_rows, lo, hi, track, t)
    # At a row's own time its heading alone counts (a NaN neighbour does not spread into it).
    val = np.where(
        s <= 0.0, unwrapped[i], np.where(s >= 1.0, unwrapped[j], unwrapped[i] * (1.0 - s) + unwrapped[j] * s)
    )
    out[has] = np.angle(np.exp(1j * val[has]))
    return out


def smooth_along_heading(
    sm: Smoothed, heading: FloatArray, track_class: IntArray, config: LongitudinalConfig | None = None
) -> tuple[FloatArray, BoolArray]:
    """States ``[x, y, vx, vy]`` of the rows of ``sm`` whose track has a heading, smoothed along it.

    Args:
        sm: a smoothing at the (merged) measurements (:func:`.smooth.smooth_batch`, with ``z``): its ``x``
            gives the outlier weights and the distance travelled per step.
        heading: (M,) radians at each row of ``sm`` (:func:`headings_at`); a track with a NaN anywhere keeps
            its rows of ``sm.x``.
        track_class: (T,) class index of each track: a class with no ``process_noise`` keeps ``sm.x``.
        config: :class:`LongitudinalConfig`.

    Returns:
        ``(x (M, 4), smoothed (T,))``: metres and m/s, the velocity along ``heading`` (speed ``v_k``, negative
        when reversing) on the rows of the tracks marked in ``smoothed``, ``sm.x`` on the others.
    """
    cfg = config or LongitudinalConfig()
    out = sm.x.copy()
    m = sm.t.shape[0]
    if m == 0 or sm.z is None:
        return out, np.zeros(track_class.shape[0], bool)
    q_class = per_class(cfg.process_noise, default=np.nan)
    q_track = q_class[track_class]
    bad = np.bincount(sm.track, ~np.isfinite(heading), track_class.shape[0]) > 0
    use_track = np.isfinite(q_track) & ~bad
    rows = np.flatnonzero(use_track[sm.track])
    if rows.size == 0:
        return out, use_track
    tr, t, z, h = sm.track[rows], sm.t[rows], sm.z[rows], heading[rows]
    n = rows.size
    info = kalman.inv2(sm.R_meas[rows])
    resid = z - sm.x[rows, :2]
    nis = np.einsum("ni,nij,nj->n", resid, info, resid)
    info = info / np.maximum(nis / cfg.outlier_nis, 1.0)[:, None, None]

    same = tr[1:] == tr[:-1]
    dt = np.where(same, np.diff(t), 1.0)
    dt = np.maximum(dt, 1e-3)
    mid = np.angle(np.exp(1j * h[:-1]) + np.exp(1j * h[1:]))
    c, s = np.cos(mid), np.sin(mid)
    q = q_track[tr[:-1]]
    ds = np.hypot(*(sm.x[rows[1:], :2] - sm.x[rows[:-1], :2]).T)
    lat_var = cfg.lateral_noise * dt + (cfg.heading_sigma_rad * ds) ** 2
    # Per link: residual r = A0 w_k + A1 w_{k+1} (rows: along, speed, across; w = [x, y, v]), weight W.
    a0 = np.zeros((n - 1, 3, 3))
    a1 = np.zeros((n - 1, 3, 3))
    a0[:, 0, 0], a0[:, 0, 1], a0[:, 0, 2] = -c, -s, -dt
    a1[:, 0, 0], a1[:, 0, 1] = c, s
    a0[:, 1, 2], a1[:, 1, 2] = -1.0, 1.0
    a0[:, 2, 0], a0[:, 2, 1] = s, -c
    a1[:, 2, 0], a1[:, 2, 1] = -s, c
    w = np.zeros((n - 1, 3, 3))
    w[:, 0, 0] = 12.0 / dt**3 / q
    w[:, 0, 1] = w[:, 1, 0] = -6.0 / dt**2 / q
    w[:, 1, 1] = 4.0 / dt / q
    w[:, 2, 2] = 1.0 / lat_var
    w *= same[:, None, None]
    wa0, wa1 = w @ a0, w @ a1
    d0 = np.swapaxes(a0, 1, 2) @ wa0  # block (k, k)
    d1 = np.swapaxes(a1, 1, 2) @ wa1  # block (k+1, k+1)
    off = np.swapaxes(a1, 1, 2) @ wa0  # block (k+1, k)
    diag = np.zeros((n, 3, 3))
    diag[:-1] += d0
    diag[1:] += d1
    diag[:, :2, :2] += info
    first = np.r_[True, ~same]
    diag[first, 2, 2] += 1.0 / cfg.speed_sigma_mps**2
    # Banded lower form: ab[i, 3k + col] = A[3k + col + i, 3k + col].
    ab = np.zeros((6, 3 * n))
    abv = ab.reshape(6, n, 3)
    for r in range(3):
        for col in range(r + 1):
            abv[r - col, :, col] += diag[:, r, col]
        for col in range(3):
            abv[3 + r - col, :-1, col] += off[:, r, col]
    rhs = np.zeros((n, 3))
    rhs[:, :2] = np.einsum("nij,nj->ni", info, z)
    sol = solve_banded(ab, rhs.reshape(-1)).reshape(n, 3)
    out[rows, :2] = sol[:, :2]
    out[rows, 2] = sol[:, 2] * np.cos(h)
    out[rows, 3] = sol[:, 2] * np.sin(h)
    return out, use_track
