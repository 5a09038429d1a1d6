"""Vehicle headings with speed-dependent trust: a vehicle turns only as it moves.

The direction of the smoothed velocity is a good heading at speed and noise when a vehicle
crawls or stands (a smoothed velocity of a standing car is a few tenths of a m/s in a random
direction). :func:`smooth_headings` treats it as a measurement whose weight grows with the
square of the speed, and lets the heading change between two steps only in proportion to the
distance travelled in between (a car's path has a curvature of at most about 1 / 5 m). The
estimate is the minimiser, per track, of

    sum_k w_k |u_k - v_k / |v_k| |^2  +  sum_k p_k |u_{k+1} - u_k|^2

over unit-vector directions ``u_k`` relaxed to the plane (a linear smoother: one tridiagonal
solve for all tracks), with ``w_k = max(|v_k|^2 - 4 sigma_v^2, 0) / sigma_v^2`` (the angle's
inverse variance at speed, nothing below twice the velocity noise) and ``1 / p_k =
(kappa ds_k)^2 + (spin dt_k)^2`` (``ds_k`` the distance travelled at speed above that noise
floor). So a vehicle that slows, crawls and stands keeps the heading it had at speed, a vehicle
that stands and then pulls away gets the heading it pulls away with, and a turning vehicle
follows its turn. A track that never moved far enough at a usable speed has no heading of its
own: it takes ``prior`` (in the pipeline: the axis of its image boxes,
:func:`.vehicles.box_axes`), or NaN.

The curvature term is a prior, not a bound: where the smoothed velocity swings (a bus whose ground
point moves when a second camera starts to see it, a box cut by a queued car), the minimiser may
still turn faster than the vehicle can. With ``cls`` given, the heading change of every step is then
held within what the class can do, ``|dtheta_k| <= min(ds_k / R_min, a_lat dt_k / v_k) + spin dt_k``
(:attr:`HeadingConfig.min_turn_radius_m`, :attr:`HeadingConfig.max_lateral_mps2`): the links that
break it are stiffened and the system solved again (a few rounds), and what is left over is taken
off exactly by the mean of a forward and a backward rate limiter (each keeps every step within its
bound, so their mean does too, without the lag of one direction). The bounds sit a little inside
the plausibility bounds of :mod:`core.measures.support`, so a tracked vehicle never "turns faster
than it can": the turn it makes is spread over the time the vehicle needs for it.

On a regular time grid (``steering=True``: the resampled trajectories) the rate of turn itself changes
only as fast as a driver turns the wheels: a second-difference prior of 1-sigma ``v · steer_rate /
wheelbase`` per step (:attr:`HeadingConfig.steer_rate_rad_s`; the banded system gets a third band),
stiffened where broken as the turn bound is. Without it a car passing a queue, whose boxes the queue
cuts, swung 10–18° out of its lane and back within half a second, and its straight-line prediction
"hit" the next lane.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..classes import per_class

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class HeadingConfig:
    """Settings of :func:`smooth_headings`.

    Attributes:
        speed_sigma_mps: 1-sigma noise of the smoothed velocity per axis, m/s: below twice this
            speed the velocity's direction is not used at all.
        curvature_per_m: largest heading change per metre travelled, rad/m (1 / tightest turn
            radius, with a margin).
        spin_rad_s: heading change per second allowed while standing, rad/s.
        moved_m: a track has a heading of its own when it travelled at least this far at
            ``moving_mps`` or more, metres.
        moving_mps: see ``moved_m``, m/s.
        min_turn_radius_m: per class, the tightest turn the class makes (radius of its centre's path),
            m: the hard bound on the heading change per metre (used when the classes are given).
            Motor vehicles 5 m (inside the 4.4 m minimum inside radius of a passenger car, AASHTO
            Green Book Table 2-2, measured at the centre; buses and trucks turn wider, so this is
            permissive for them), bicycles 2.5 m.
        max_lateral_mps2: the largest lateral acceleration ``v * yaw_rate`` in a turn, m/s² (0.8 g:
            inside the 1 g of :mod:`core.measures.support`).
        steer_rate_rad_s: how fast a driver can turn the road wheels, rad/s (1.0: about 860°/s at
            the steering wheel with a 15:1 ratio, beyond an evasive manoeuvre's; a bound, not a
            typical rate). With the classes given, the
            heading's change of rate from step to step is a prior of 1-sigma ``v * steer_rate /
            wheelbase`` rad/s² (a bicycle model's yaw acceleration at speed ``v``, rad/s²): a car at
            8 m/s cannot swing 12° out and back within half a second (at most ~3°), however its boxes
            wander. None = off.
        wheelbase_m: per class, metres (persons: no such prior).
        min_yaw_accel_rad_s2: floor of that 1-sigma, rad/s² (a standing vehicle's rate is not frozen).
    """

    speed_sigma_mps: float = 0.25
    curvature_per_m: float = 0.25
    spin_rad_s: float = 0.005
    moved_m: float = 2.0
    moving_mps: float = 0.7
    min_turn_radius_m: dict[str, float] = field(
        default_factory=lambda: {"person": 0.5, "bicycle": 2.5, "motorcycle": 4.0, "car": 5.0, "bus": 5.0, "truck": 5.0}
    )
    max_lateral_mps2: float = 0.8 * 9.81
    steer_rate_rad_s: float | None = 1.0
    wheelbase_m: dict[str, float] = field(
        default_factory=lambda: {"bicycle": 1.1, "motorcycle": 1.5, "car": 2.7, "bus": 6.0, "truck": 5.5}
    )
    min_yaw_accel_rad_s2: float = 0.05


def _bounds(track: IntArray) -> tuple[IntArray, IntArray]:
    """Start row of each contiguous group and the group index of each row."""
    n = track.shape[0]
    new = np.r_[True, track[1:] != track[:-1]] if n else np.zeros(0, bool)
    return np.nonzero(new)[0], np.cumsum(new) - 1


def smooth_headings(
    track: IntArray,
    t: FloatArray,
    velocity: FloatArray,
    prior: FloatArray | None = None,
    config: HeadingConfig | None = None,
    cls: IntArray | None = None,
    steering: bool = False,
) -> FloatArray:
    """Smoothed heading of every row (see the module docstring).

    Args:
        track: (K,) track of each row; a track's rows contiguous and in time order.
        t: (K,) seconds. velocity: (K, 2) smoothed ``vx, vy``, m/s.
        prior: (K,) heading in radians to use for rows of tracks that never moved (NaN: none);
            None for no priors.
        config: :class:`HeadingConfig`.
        cls: (K,) class index of each row (:data:`core.classes.CLASSES`): hold every step's heading
            change within the class's turn (module docstring); None: the prior only.
        steering: with ``cls``, add the steering-rate prior (:attr:`HeadingConfig.steer_rate_rad_s`):
            for rows on a regular time grid (the resampled trajectories), where a change of rate
            between steps is defined; measurement rows of several cameras lie milliseconds apart.

    Returns:
        (K,) radians in (-pi, pi]; NaN for rows of tracks that never moved and have no prior.
    """
    cfg = config or HeadingConfig()
    n = int(track.shape[0])
    if n == 0:
        return np.zeros(0)
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    # Below twice the velocity noise the direction says nothing (weight 0), well above it the
    # angle's variance is sigma^2 / speed^2.
    w = np.maximum(speed**2 - (2.0 * cfg.speed_sigma_mps) ** 2, 0.0) / cfg.speed_sigma_mps**2
    same = track[1:] == track[:-1]
    dt = np.where(same, np.diff(t), 0.0)
    # Distance travelled, counting only speed above the noise floor (a standing car's noisy
    # velocity must not let its heading wander).
    moving = np.maximum(speed - 2.0 * cfg.speed_sigma_mps, 0.0)
    ds = 0.5 * (moving[1:] + moving[:-1]) * dt
    var = (cfg.curvature_per_m * ds) ** 2 + (cfg.spin_rad_s * dt) ** 2
    p = np.where(same, 1.0 / np.maximum(var, 1e-12), 0.0)
    rhs = velocity * (w / np.maximum(speed, 1e-12))[:, None]  # w_k v_k / |v_k|
    bend = _yaw_accel_prior(cls, speed, dt, same, cfg) if cls is not None and steering else None
    heading = _solve(w, p, rhs, bend)
    if cls is not None:
        step_bound = _step_bounds(cls, speed, dt, same, cfg)
        heading = _held_within(heading, w, p, rhs, same, step_bound, bend)
    starts, gid = _bounds(track)
    travelled = np.r_[np.where(same, 0.5 * (speed[1:] + speed[:-1]) * dt, 0.0), 0.0] * (speed >= cfg.moving_mps)
    moved = np.bincount(gid, travelled, starts.size)[gid] >= cfg.moved_m
    out = np.where(moved, heading, np.nan)
    if prior is not None:
        use = ~moved & np.isfinite(prior)
        out[use] = np.angle(np.exp(1j * prior[use]))
    return out


def held_to_turn(
    track: IntArray, t: FloatArray, heading: FloatArray, speed: FloatArray, cls: IntArray, config: HeadingConfig
) -> FloatArray:
    """``heading`` (K,) radians with every step's change held within the class's turn at ``speed`` (K,) m/s (the
    bound of :func:`smooth_headings` with ``cls`` (K,)), by the exact rate limiter alone: for headings smoothed
    at one speed and then given another (:mod:`.longitudinal`). ``track`` (K,) grouped, ``t`` (K,) seconds; NaN
    headings stay NaN."""
    if track.shape[0] < 2:
        return heading.copy()
    same = track[1:] == track[:-1]
    dt = np.where(same, np.diff(t), 0.0)
    finite = np.isfinite(heading)
    # A link into or out of a NaN heading is no link (the limiter must not spread a NaN).
    same &= finite[1:] & finite[:-1]
    bound = _step_bounds(cls, speed, dt, same, config)
    out = heading.copy()
    limited = _rate_limited(np.where(finite, heading, 0.0), same, bound)
    out[finite] = limited[finite]
    return out


#: A triple of rows whose middle row's change of rate is held by the yaw-acceleration prior:
#: ``(g (K,) its weight, 0 where there is none; c (K, 3) the coefficients of rows k-1, k, k+1)``.
Bend = tuple[FloatArray, FloatArray]


def _yaw_accel_prior(
    cls: IntArray, speed: FloatArray, dt: FloatArray, same: npt.NDArray[np.bool_], cfg: HeadingConfig
) -> Bend | None:
    """The steering-rate prior of :attr:`HeadingConfig.steer_rate_rad_s` on every row with a row before and
    after it in its track (both ``dt`` > 0): the change of rate ``(u_{k+1} - u_k) / dt_k - (u_k - u_{k-1}) /
    dt_{k-1}`` has 1-sigma ``alpha_k (dt_{k-1} + dt_k) / 2`` rad/s with ``alpha_k`` the yaw acceleration bound."""
    if cfg.steer_rate_rad_s is None or speed.shape[0] < 3:
        return None
    base = per_class(cfg.wheelbase_m, default=np.inf)[cls]
    alpha = np.maximum(speed * cfg.steer_rate_rad_s / base, cfg.min_yaw_accel_rad_s2)
    n = speed.shape[0]
    g = np.zeros(n)
    c = np.zeros((n, 3))
    before, after = dt[:-1], dt[1:]  # (K-2,) for the middle rows 1 .. K-2
    ok = same[:-1] & same[1:] & (before > 1e-6) & (after > 1e-6) & np.isfinite(base[1:-1])
    tau = 0.5 * (before + after)
    mid = np.arange(1, n - 1)[ok]
    g[mid] = 1.0 / (alpha[mid] * tau[ok]) ** 2
    c[mid, 0] = 1.0 / before[ok]
    c[mid, 2] = 1.0 / after[ok]
    c[mid, 1] = -(c[mid, 0] + c[mid, 2])
    return (g, c) if mid.size else None


def _solve(w: FloatArray, p: FloatArray, rhs: FloatArray, bend: Bend | None = None) -> FloatArray:
    """Headings (K,) radians minimising ``sum w_k |u_k - d_k|^2 + sum p_k |u_{k+1} - u_k|^2`` (``rhs`` (K, 2) =
    ``w_k d_k``; ``p`` (K-1,), 0 between tracks), plus with ``bend`` the yaw-acceleration prior
    ``sum g_k |c_k . (u_{k-1}, u_k, u_{k+1})|^2``: one banded solve (three bands, two without ``bend``)."""
    from scipy.linalg import solveh_banded

    n = w.shape[0]
    p = np.minimum(p, 1e9)
    # Banded (lower) form of the symmetric matrix, one column per row.
    ab = np.zeros((2 if bend is None else 3, n))
    ab[0] = w + 1e-9
    ab[0, 1:] += p
    ab[0, :-1] += p
    ab[1, :-1] = -p
    if bend is not None:
        g, c = bend
        for a in range(3):  # rows k-1+a and k-1+b of each triple centred on k
            for b in range(a, 3):
                val = g[1 : n - 1] * c[1 : n - 1, a] * c[1 : n - 1, b]
                ab[b - a, np.arange(n - 2) + a] += val
    # Strict diagonal dominance by 1e-10 of the diagonal: a long chain of stiff links (p up to
    # 1e9, a standing vehicle with w = 0) otherwise loses its Cholesky pivots to round-off
    # (LinAlgError on an hour of the congested scene); the headings move by ~1e-10 rad.
    ab[0] *= 1.0 + 1e-10
    u = solveh_banded(ab, rhs, lower=True, check_finite=False)
    out: FloatArray = np.arctan2(u[:, 1], u[:, 0])
    return out


def _step_bounds(
    cls: IntArray, speed: FloatArray, dt: FloatArray, same: npt.NDArray[np.bool_], cfg: HeadingConfig
) -> FloatArray:
    """(K-1,) the largest heading change (rad) from each row to the next of its track: the class's tightest
    turn over the distance travelled, no more lateral acceleration than ``max_lateral_mps2``, plus the
    standing spin; inf between tracks."""
    radius = per_class(cfg.min_turn_radius_m, default=5.0)[cls[:-1]]
    v = 0.5 * (speed[1:] + speed[:-1])
    turn = np.minimum(v / radius, cfg.max_lateral_mps2 / np.maximum(v, 1e-6)) * dt
    return np.where(same, turn + cfg.spin_rad_s * dt, np.inf)


#: Largest weight of a stiffened change of rate, s^2/rad^2 (kept well inside float range: times (1/dt)^2 it
#: enters the banded system, whose links are capped at 1e9 for the same reason).
_MAX_BEND_WEIGHT = 1e6
#: Rounds of stiffening the links that turn too fast before the exact limiter takes the rest.
_STIFFEN_ROUNDS = 6


def _bend_excess(heading: FloatArray, bend: Bend) -> FloatArray:
    """(K,) each row's change of rate in units of its yaw-acceleration 1-sigma (``|c_k . theta| sqrt(g_k)``; 0
    where the prior has no triple)."""
    g, c = bend
    out = np.zeros(heading.shape[0])
    if heading.shape[0] < 3:
        return out
    d = _wrap(np.diff(heading))
    out[1:-1] = np.abs(c[1:-1, 2] * d[1:] - c[1:-1, 0] * d[:-1]) * np.sqrt(g[1:-1])
    return out


def _held_within(
    heading: FloatArray,
    w: FloatArray,
    p: FloatArray,
    rhs: FloatArray,
    same: npt.NDArray[np.bool_],
    step_bound: FloatArray,
    bend: Bend | None = None,
) -> FloatArray:
    """``heading`` (K,) rad with every step's change within ``step_bound`` (K-1,) rad (module docstring), and
    with ``bend`` every change of rate held near its 1-sigma (the steering prior, stiffened where broken).

    Only the tracks that break a bound somewhere are solved again (their rows, as one smaller system). The
    step bound is then enforced exactly (:func:`_rate_limited`); the steering prior is not (a second-order
    limiter would need a solve of its own), so a change of rate may stay a little over its 1-sigma.
    """
    bad = same & (np.abs(_wrap(np.diff(heading))) > step_bound)
    track = np.r_[0, np.cumsum(~same)]  # (K,) a running track number
    bad_tracks = track[:-1][bad]
    if bend is not None:
        bad_tracks = np.union1d(bad_tracks, track[_bend_excess(heading, bend) > 1.0])
    if bad_tracks.size == 0:
        return heading
    rows = np.flatnonzero(np.isin(track, bad_tracks))
    # Links inside the subset: consecutive rows of one track (the subset holds whole tracks).
    inside = (np.diff(rows) == 1) & same[rows[:-1]]
    sub_p = np.where(inside, p[rows[:-1]], 0.0)
    sub_bound = np.where(inside, step_bound[rows[:-1]], np.inf)
    sub_w, sub_rhs, sub = w[rows], rhs[rows], heading[rows]
    sub_bend = None
    if bend is not None:
        # A triple lies inside the subset when both of its links do (the subset holds whole tracks).
        g = np.zeros(rows.size)
        g[1:-1] = np.where(inside[:-1] & inside[1:], bend[0][rows[1:-1]], 0.0)
        sub_bend = (g, bend[1][rows])
    for _ in range(_STIFFEN_ROUNDS):
        over = np.abs(_wrap(np.diff(sub))) / sub_bound
        bad_sub = inside & (over > 1.0)
        bent = _bend_excess(sub, sub_bend) if sub_bend is not None else np.zeros(rows.size)
        bad_bend = bent > 1.0
        if not bad_sub.any() and not bad_bend.any():
            break
        # Stiffer in proportion to the excess squared (the prior's variance shrinks to the bound's).
        sub_p[bad_sub] *= 4.0 * over[bad_sub] ** 2
        if sub_bend is not None and bad_bend.any():
            g = sub_bend[0]
            g[bad_bend] = np.minimum(g[bad_bend] * 4.0 * bent[bad_bend] ** 2, _MAX_BEND_WEIGHT)
        sub = _solve(sub_w, sub_p, sub_rhs, sub_bend)
    out = heading.copy()
    out[rows] = _rate_limited(sub, inside, sub_bound)
    return out


def _wrap(a: FloatArray) -> FloatArray:
    """Angles (any shape) wrapped to [-pi, pi)."""
    out: FloatArray = (a + np.pi) % (2.0 * np.pi) - np.pi
    return out


def _rate_limited(heading: FloatArray, same: npt.NDArray[np.bool_], step_bound: FloatArray) -> FloatArray:
    """The mean of a forward and a backward rate limiter over each track that still turns too fast somewhere;
    (K,) rad. Each limiter's sequence keeps every step within ``step_bound``, so does their mean (the
    set of such sequences is convex)."""
    out = heading.copy()
    bad = same & (np.abs(_wrap(np.diff(heading))) > step_bound)
    starts = np.r_[0, np.flatnonzero(~same) + 1]
    ends = np.r_[starts[1:], heading.shape[0]]
    for a, b in zip(starts, ends, strict=True):
        if b - a < 2 or not bad[a : b - 1].any():
            continue
        h = np.unwrap(heading[a:b])
        bound = step_bound[a : b - 1]
        fwd, bwd = h.copy(), h.copy()
        for i in range(1, b - a):
            fwd[i] = min(max(fwd[i], fwd[i - 1] - bound[i - 1]), fwd[i - 1] + bound[i - 1])
        for i in range(b - a - 2, -1, -1):
            bwd[i] = min(max(bwd[i], bwd[i + 1] - bound[i]), bwd[i + 1] + bound[i])
        out[a:b] = 0.5 * (fwd + bwd)
    return np.arctan2(np.sin(out), np.cos(out))


def axis_to_motion(axis: FloatArray, velocity: FloatArray) -> FloatArray:
    """Orient axes (a footprint's long axis, defined modulo pi) along the net motion.

    Args:
        axis: (K,) radians. velocity: (K, 2) m/s (e.g. a track's mean velocity).

    Returns:
        (K,) radians: ``axis`` or ``axis + pi``, whichever is closer to ``velocity``'s direction.
    """
    dot = np.cos(axis) * velocity[:, 0] + np.sin(axis) * velocity[:, 1]
    return np.where(dot < 0, axis + np.pi, axis)
