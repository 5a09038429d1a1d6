"""Each camera's clock offset against a reference camera, found from the road users both see in the plan.

The typed start offsets of a study's clips put every camera's frames on one study clock; NVR clocks are
seconds apart and drift, so a typed offset can be wrong by a few frames or seconds. A wrong offset shows in
the plan: a road user seen by two cameras is at the same place at the same (true) time, so shifting one
camera's time stamps by the right correction ``shift_s`` brings its plan points onto the reference camera's.

Method (docs/clock-offsets.md):

1. **Points.** Each camera's valid plan points (:func:`camera_points`, from
   :func:`~.projection.project_detections`), with a velocity per point from its mutual nearest neighbour of
   the same class group in the next (or previous) frame of the same camera, so a camera can be read *between*
   its frames (``xy + v * dt``): the residual is continuous in the shift, and the minimum is found to a
   fraction of a frame.
2. **Residual.** For a shift ``s`` of camera ``c``, each reference point at study time ``t`` is compared with
   ``c``'s points of the same group predicted at ``c``'s stamped time ``t - s`` (its nearest frame, moved
   along each point's velocity); the loss of a reference point is ``min(d_min^2, cap^2) / cap^2`` (a truncated
   quadratic: a road user only one camera sees costs 1 whatever the shift, and a wrong match costs no more than
   that), and the residual is the mean over the reference points of the frames both cameras cover. Distances
   are Mahalanobis, in the two points' summed plan covariance (the cap is 3 standard deviations): a vehicle's
   box centre is uncertain along its camera's ray, and that error must not pass for a time shift.
3. **Search.** A coarse grid over ``[-max_offset_s, max_offset_s]`` (a frame apart, on at most 300 reference
   frames), then golden-section search of the best grid cell, on all frames, down to ``tolerance_frames`` of a
   frame.
4. **Confidence** from the residual curve: the depth of the minimum under the curve's median (the level of a
   wrong shift), its distinctness from the best shift outside its own basin (the shifts reached from the minimum
   while the residual keeps rising; a periodic scene, e.g. a platoon
   of equally spaced cars, has two basins of about the same depth), and the number of reference points matched
   within the cap at the minimum. No estimate when the cameras share no road user, do not overlap in time, or
   the best shift is at the edge of the searched range; the reason says which.
5. **Drift.** Over a long recording the shift is estimated in windows and a weighted line is fitted through
   the confident ones: ``shift(t) = shift_s + drift_s_per_h * (t - t_start) / 3600``, with ``t_start`` the
   camera's first frame.

Conventions: a camera's frames are stamped ``typed_offset_s + frame / fps`` on the study clock; the true
capture time of a stamp ``t`` is ``t + shift``, so the camera's right start offset is ``typed_offset_s +
shift_s``. Pure numpy; nothing here reads files.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from ..classes import CLASS_GROUP, CLASSES
from .detections import DetectionTable, FloatArray, IntArray
from .pairs import key_pairs
from .projection import PlanDetections
from .stamps import STAMP_TOLERANCE_S, restamp, shift_table, stamped_offset

_PERSON_GROUP = int(CLASS_GROUP[CLASSES.index("person")])
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class OffsetConfig:
    """Settings of :func:`estimate_offsets`.

    Attributes:
        max_offset_s: the largest correction searched, seconds either way.
        grid_step_frames: the coarse grid's step, in frames of the camera being aligned.
        tolerance_frames: the refinement stops when the bracket is this share of a frame.
        cap_m: truncation distance of the loss per class group (person, vehicles), metres, when the points have
            no covariance (or ``mahalanobis`` is 0): a reference point farther than this from every point of the
            other camera counts as unmatched.
        max_speed_mps: fastest plausible speed per group (person, vehicles), m/s: the gate of the frame-to-frame
            match that gives each point its velocity is ``max_speed * dt + link_margin_m``.
        link_margin_m: plan noise allowed in the frame-to-frame match, metres.
        min_pairs: fewer reference points matched at the minimum than this: no estimate.
        full_pairs: matched points from which the count no longer lowers the confidence.
        min_depth: a minimum less deep than this share of the curve's median: no estimate.
        full_depth: depth from which it no longer lowers the confidence.
        max_frames: reference frames used per estimate (evenly spaced): bounds the work on long recordings.
        coarse_frames: reference frames used for the coarse grid (evenly spaced among those); the refinement
            uses them all.
        pre_gate_m: a pair of points farther apart than this (metres) is unmatched without further arithmetic
            (most pairs in a frame are different road users).
        drift_window_s: window length of the drift fit, seconds.
        min_drift_windows: confident windows needed to fit a drift (fewer: drift 0).
        confident: the confidence from which an estimate is trusted (warnings, drift windows).
        mahalanobis: with the points' covariances, the cap in standard deviations of the two points' summed
            covariance (3: on the demo, 31 and 14 ms from the truth against 97 and 36 ms with plain metres, where
            vehicles' box centres, uncertain along their camera's ray, passed for a time shift); 0: metres and
            ``cap_m``.
    """

    max_offset_s: float = 3.0
    grid_step_frames: float = 1.0
    tolerance_frames: float = 0.01
    cap_m: tuple[float, float] = (1.0, 2.5)
    max_speed_mps: tuple[float, float] = (3.0, 25.0)
    link_margin_m: float = 0.5
    min_pairs: int = 20
    full_pairs: int = 100
    min_depth: float = 0.02
    full_depth: float = 0.2
    max_frames: int = 3000
    coarse_frames: int = 300
    pre_gate_m: float = 8.0
    drift_window_s: float = 600.0
    min_drift_windows: int = 3
    confident: float = 0.5
    mahalanobis: float = 3.0


@dataclass(frozen=True, eq=False)
class CameraPoints:
    """One camera's valid plan points, frame by frame.

    Attributes:
        frame_t: (F,) float64 stamped time of each frame, seconds on the study clock, strictly increasing
            (frames with no point included: they say when the camera was recording).
        frame: (P,) int64 index into ``frame_t`` of each point.
        xy: (P, 2) float64 plan position, metres.
        group: (P,) int64 class group (:data:`core.classes.CLASS_GROUP`).
        velocity: (P, 2) float64 plan velocity, m/s (0 where the point has no match in a neighbouring frame).
        cov: (P, 2, 2) float64 covariance of ``xy``, square metres, or None: with it (and
            ``OffsetConfig.mahalanobis``) distances are measured in the points' own uncertainty.
    """

    frame_t: FloatArray
    frame: IntArray
    xy: FloatArray
    group: IntArray
    velocity: FloatArray
    cov: FloatArray | None = None

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    @property
    def frame_interval_s(self) -> float:
        """Median time between frames, seconds (NaN with fewer than two frames)."""
        return float(np.median(np.diff(self.frame_t))) if self.frame_t.size > 1 else math.nan


@dataclass(frozen=True, eq=False)
class CameraOffset:
    """The clock correction of one camera against the reference.

    Attributes:
        camera: its name.
        shift_s: correction to add to its stamped times, seconds (its right start offset is the typed one plus
            this); None when there is no estimate (``reason`` says why).
        drift_s_per_h: the correction's change per hour of recording, s/h (0 when not fitted).
        confidence: in [0, 1], from the residual curve (see the module docstring); 0 without an estimate.
        pairs: reference points matched within the cap at the minimum.
        residual: the residual at the minimum (mean truncated loss, 0..1).
        depth: ``(median - minimum) / median`` of the residual curve.
        distinctness: ``(second - minimum) / (median - minimum)``, clipped to [0, 1].
        width_s: the width of the minimum's basin at half its depth, seconds (how sharp it is).
        frame_interval_s: the camera's frame interval, seconds ("one frame").
        reason: why there is no estimate, or why its confidence is low; "" for a clean one.
        grid_s: (G,) float64 the coarse grid of shifts, seconds.
        curve: (G,) float64 the residual at each grid shift (NaN where the cameras do not overlap in time).
        windows: (W, 3) float64 ``t_mid, shift_s, confidence`` of the drift windows (0 rows without a fit).
    """

    camera: str
    shift_s: float | None
    drift_s_per_h: float
    confidence: float
    pairs: int
    residual: float
    depth: float
    distinctness: float
    width_s: float
    frame_interval_s: float
    reason: str
    grid_s: FloatArray
    curve: FloatArray
    windows: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass(frozen=True, eq=False)
class OffsetsEstimate:
    """Every camera's correction against ``reference`` (the reference itself is not in ``cameras``)."""

    reference: str
    cameras: dict[str, CameraOffset]


# ---------------------------------------------------------------------------------------------------------------
# Points


def _first_per(index: IntArray, order_key: FloatArray) -> tuple[IntArray, IntArray]:
    """For each distinct ``index`` value, the position (into the arrays) of its smallest ``order_key``."""
    order = np.lexsort((order_key, index))
    values, first = np.unique(index[order], return_index=True)
    picked: IntArray = order[first]
    return values, picked


def _velocities(
    frame_t: FloatArray, frame: IntArray, xy: FloatArray, group: IntArray, config: OffsetConfig
) -> FloatArray:
    """(P, 2) m/s: each point's displacement to its mutual nearest neighbour of the same group in the next frame
    (or from the previous frame's), divided by the time between them; 0 where it has neither."""
    velocity = np.zeros_like(xy)
    if frame.size == 0 or frame_t.size < 2:
        return velocity
    n_groups = int(group.max()) + 1
    a, b = key_pairs(frame * n_groups + group, (frame - 1) * n_groups + group)  # a in frame k, b in frame k + 1
    if a.size == 0:
        return velocity
    dt = frame_t[frame[b]] - frame_t[frame[a]]
    d = np.linalg.norm(xy[b] - xy[a], axis=1)
    speed = np.where(group[a] == _PERSON_GROUP, config.max_speed_mps[0], config.max_speed_mps[1])
    ok = d <= speed * dt + config.link_margin_m
    a, b, d, dt = a[ok], b[ok], d[ok], dt[ok]
    _, best_of_a = _first_per(a, d)
    _, best_of_b = _first_per(b, d)
    mutual = np.intersect1d(best_of_a, best_of_b)
    a, b, dt = a[mutual], b[mutual], dt[mutual]
    v = (xy[b] - xy[a]) / dt[:, None]
    velocity[b] = v  # backward difference first, so a forward one (written next) wins where there are both
    velocity[a] = v
    return velocity


def points_of(
    frame_t: FloatArray,
    frame: IntArray,
    xy: FloatArray,
    group: IntArray,
    config: OffsetConfig | None = None,
    cov: FloatArray | None = None,
) -> CameraPoints:
    """A :class:`CameraPoints` from its arrays (shapes as in its docstring); rows with a NaN position dropped.

    Raises:
        ValueError: on arrays of the wrong shape or frame times that do not increase.
    """
    cfg = config or OffsetConfig()
    ft = np.asarray(frame_t, np.float64).reshape(-1)
    fr = np.asarray(frame, np.int64).reshape(-1)
    pts = np.asarray(xy, np.float64).reshape(-1, 2)
    gr = np.asarray(group, np.int64).reshape(-1)
    if not fr.shape[0] == pts.shape[0] == gr.shape[0]:
        raise ValueError("frame, xy and group must have one row per point")
    if ft.size > 1 and not np.all(np.diff(ft) > 0):
        raise ValueError("frame_t must increase strictly")
    if fr.size and (fr.min() < 0 or fr.max() >= ft.size):
        raise ValueError("frame index out of range")
    cv = None if cov is None else np.asarray(cov, np.float64).reshape(-1, 2, 2)
    keep = np.all(np.isfinite(pts), axis=1)
    if cv is not None:
        keep &= np.all(np.isfinite(cv), axis=(1, 2))
    order = np.nonzero(keep)[0][np.argsort(fr[keep], kind="stable")]
    fr, pts, gr = fr[order], pts[order], gr[order]
    cv = None if cv is None else cv[order]
    return CameraPoints(ft, fr, pts, gr, _velocities(ft, fr, pts, gr, cfg), cv)


def camera_points(
    table: DetectionTable, plan: PlanDetections, config: OffsetConfig | None = None
) -> dict[str, CameraPoints]:
    """Each camera's valid plan points (``plan.valid``) and frame times from a table and its projection."""
    out: dict[str, CameraPoints] = {}
    for ci, name in enumerate(table.cameras):
        frames = np.nonzero(table.frame_camera == ci)[0]
        frame_t = table.frame_t[frames]
        numbers = table.frame_number[frames]
        rows = np.nonzero((table.camera == ci) & plan.valid)[0]
        index = np.searchsorted(numbers, table.frame[rows])
        group = CLASS_GROUP[table.cls[rows]].astype(np.int64)
        out[name] = points_of(frame_t, index, plan.xy[rows], group, config, plan.cov[rows])
    return out


# ---------------------------------------------------------------------------------------------------------------
# Residual


@dataclass(frozen=True, eq=False)
class _Pair:
    """The reference frames (subsampled) and the camera, ready for residuals at any shift."""

    ref: CameraPoints
    cam: CameraPoints
    ref_frames: IntArray  # (U,) reference frame indices used
    cap2: FloatArray  # (P_ref,) squared cap of each reference point
    n_groups: int
    mahalanobis: float  # the cap in standard deviations (0: Euclidean distances)
    pre_gate2: float  # squared metres: pairs farther apart count as unmatched without a Mahalanobis distance


def _prepare(ref: CameraPoints, cam: CameraPoints, frames: IntArray, config: OffsetConfig) -> _Pair:
    if frames.size > config.max_frames:
        frames = frames[np.linspace(0, frames.size - 1, config.max_frames).round().astype(np.int64)]
    cap = np.where(ref.group == _PERSON_GROUP, config.cap_m[0], config.cap_m[1])
    n_groups = int(max(ref.group.max(initial=0), cam.group.max(initial=0))) + 1
    return _Pair(ref, cam, np.unique(frames), cap**2, n_groups, config.mahalanobis, config.pre_gate_m**2)


def _coarse(pair: _Pair, config: OffsetConfig) -> _Pair:
    """``pair`` on at most ``config.coarse_frames`` of its reference frames (evenly spaced), for the grid."""
    frames = pair.ref_frames
    if frames.size <= config.coarse_frames:
        return pair
    keep = frames[np.linspace(0, frames.size - 1, config.coarse_frames).round().astype(np.int64)]
    return replace(pair, ref_frames=np.unique(keep))


def _residual(pair: _Pair, shift: float) -> tuple[float, int, int]:
    """(residual, matched reference points, reference points compared) at ``shift`` seconds; NaN residual where
    the camera has no frame near any reference frame."""
    ref, cam = pair.ref, pair.cam
    if cam.frame_t.size == 0 or pair.ref_frames.size == 0:
        return math.nan, 0, 0
    dt_cam = cam.frame_interval_s if cam.frame_t.size > 1 else 1.0
    want = ref.frame_t[pair.ref_frames] - shift  # (U,) the camera's stamped time of each reference frame
    k = np.clip(np.searchsorted(cam.frame_t, want), 1, max(cam.frame_t.size - 1, 1))
    if cam.frame_t.size > 1:
        k = np.where(np.abs(cam.frame_t[k - 1] - want) <= np.abs(cam.frame_t[k] - want), k - 1, k)
    else:
        k = np.zeros_like(k)
    near = np.abs(cam.frame_t[k] - want) <= 0.75 * dt_cam  # a gap in the camera's frames: not compared
    if not np.any(near):
        return math.nan, 0, 0
    used = pair.ref_frames[near]
    k_of_frame = np.full(ref.frame_t.size, -1, np.int64)
    k_of_frame[used] = k[near]
    a_rows = np.nonzero(k_of_frame[ref.frame] >= 0)[0]  # reference points of the compared frames
    if a_rows.size == 0:
        return math.nan, 0, 0
    g = pair.n_groups
    ia, ib = key_pairs(k_of_frame[ref.frame[a_rows]] * g + ref.group[a_rows], cam.frame * g + cam.group)
    ia = a_rows[ia]
    lead = ref.frame_t[ref.frame[ia]] - shift - cam.frame_t[cam.frame[ib]]  # (pairs,) seconds to move along v
    predicted = cam.xy[ib] + cam.velocity[ib] * lead[:, None]
    diff = predicted - ref.xy[ia]
    near = np.einsum("ij,ij->i", diff, diff) < pair.pre_gate2  # most pairs are different road users, far apart
    ia, ib, diff = ia[near], ib[near], diff[near]
    if pair.mahalanobis and ref.cov is not None and cam.cov is not None:
        # In the two points' own uncertainty, scaled to metres of the cap: a vehicle's box centre is uncertain
        # along its camera's ray (its true mid-height), and that error must not pass for a time shift.
        S = ref.cov[ia] + cam.cov[ib]
        det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
        m2 = S[:, 1, 1] * diff[:, 0] ** 2 - 2 * S[:, 0, 1] * diff[:, 0] * diff[:, 1] + S[:, 0, 0] * diff[:, 1] ** 2
        d2 = m2 / det * pair.cap2[ia] / pair.mahalanobis**2
    else:
        d2 = np.sum(diff**2, axis=1)
    best = np.full(ref.frame.size, np.inf)
    np.minimum.at(best, ia, d2)
    cap2 = pair.cap2[a_rows]
    b = best[a_rows]
    loss = np.minimum(b, cap2) / cap2
    return float(loss.mean()), int(np.count_nonzero(b < cap2)), int(a_rows.size)


def _golden(f: Callable[[float], float], lo: float, hi: float, tol: float) -> float:
    """The minimiser of ``f`` on ``[lo, hi]`` by golden-section search, to ``tol``."""
    c, d = hi - _INV_PHI * (hi - lo), lo + _INV_PHI * (hi - lo)
    fc, fd = f(c), f(d)
    while hi - lo > tol:
        if fc <= fd:
            hi, d, fd = d, c, fc
            c = hi - _INV_PHI * (hi - lo)
            fc = f(c)
        else:
            lo, c, fc = c, d, fd
            d = lo + _INV_PHI * (hi - lo)
            fd = f(d)
    return (lo + hi) / 2.0


def _none(camera: str, reason: str, dt: float, grid: FloatArray, curve: FloatArray, pairs: int = 0) -> CameraOffset:
    return CameraOffset(camera, None, 0.0, 0.0, pairs, math.nan, 0.0, 0.0, math.nan, dt, reason, grid, curve)


def _refusal(
    name: str, reference: str, curve: FloatArray, most: int, depth: float, i1: int, config: OffsetConfig
) -> str:
    """Why the curve gives no estimate ("" when it gives one)."""
    span = f"±{config.max_offset_s:g} s"
    if not np.any(np.isfinite(curve)):
        return f"{name} and {reference} do not record at the same time (within {span})"
    if most < config.min_pairs:
        return (
            f"{name} and {reference} share no road user on the plan: at most {most} of {reference}'s points are "
            f"near one of {name}'s at any shift within {span} (need {config.min_pairs})"
        )
    if depth < config.min_depth:
        return f"the residual has no clear minimum (depth {depth:.3f}): no shift within {span} aligns the cameras"
    if i1 in (0, curve.size - 1):
        return f"the best alignment is at the edge of the {span} searched: the offset may be larger; search wider"
    return ""


def _basin(curve: FloatArray, i1: int, tolerance: float) -> npt.NDArray[np.bool_]:
    """(G,) True on the basin of the minimum at ``i1``: the grid shifts reached from it while the residual keeps
    rising (by at most ``tolerance`` of noise downhill)."""
    inside = np.zeros(curve.size, bool)
    finite = np.where(np.isfinite(curve), curve, np.inf)
    lo, hi = i1, i1
    while lo > 0 and finite[lo - 1] >= finite[lo] - tolerance and np.isfinite(finite[lo - 1]):
        lo -= 1
    while hi < curve.size - 1 and finite[hi + 1] >= finite[hi] - tolerance and np.isfinite(finite[hi + 1]):
        hi += 1
    inside[lo : hi + 1] = True
    return inside


def _basin_width(grid: FloatArray, curve: FloatArray, i1: int, level: float, step: float) -> float:
    """Width (seconds) of the run of grid shifts around ``i1`` whose residual is at most ``level``."""
    below = np.isfinite(curve) & (curve <= level)
    lo, hi = i1, i1
    while lo > 0 and below[lo - 1]:
        lo -= 1
    while hi < grid.size - 1 and below[hi + 1]:
        hi += 1
    return float(grid[hi] - grid[lo]) + step


def _align(name: str, reference: str, pair: _Pair, config: OffsetConfig) -> CameraOffset:
    """The best shift of ``pair.cam`` against ``pair.ref`` over the searched range, with its confidence."""
    dt = pair.cam.frame_interval_s if pair.cam.frame_t.size > 1 else pair.ref.frame_interval_s
    if not math.isfinite(dt) or dt <= 0:
        dt = 0.1
    step = config.grid_step_frames * dt
    n_half = max(1, math.ceil(config.max_offset_s / step))
    grid = np.arange(-n_half, n_half + 1, dtype=np.float64) * step
    if len(pair.ref) == 0 or len(pair.cam) == 0:
        who = reference if len(pair.ref) == 0 else name
        reason = f"{who} has no road user on the plan in the time both cameras cover"
        return _none(name, reason, dt, grid, np.full(grid.shape, np.nan))
    coarse = _coarse(pair, config)
    results = [_residual(coarse, float(s)) for s in grid]
    curve = np.array([r[0] for r in results])
    finite = bool(np.any(np.isfinite(curve)))
    i1 = int(np.nanargmin(curve)) if finite else 0
    r1 = float(curve[i1])
    baseline = float(np.nanmedian(curve)) if finite else math.nan
    depth = (baseline - r1) / baseline if finite and baseline > 0 else 0.0
    most = max(r[1] for r in results)
    refusal = _refusal(name, reference, curve, most, depth, i1, config)
    if refusal:
        return _none(name, refusal, dt, grid, curve, most)

    def f(s: float) -> float:
        value = _residual(pair, s)[0]
        return value if math.isfinite(value) else math.inf

    best = _golden(f, float(grid[i1 - 1]), float(grid[i1 + 1]), config.tolerance_frames * dt)
    r_best, matched, _ = _residual(pair, best)
    r_grid, matched_grid, _ = _residual(pair, float(grid[i1])) if coarse is not pair else results[i1]
    if not r_best <= r_grid:  # the refinement found nothing better than the grid point (a flat cell)
        best, r_best, matched = float(grid[i1]), r_grid, matched_grid
    # The curve's levels are the coarse ones: compare the minimum on the same frames.
    r_best_coarse = _residual(coarse, best)[0] if coarse is not pair else r_best
    outside = ~_basin(curve, i1, 0.05 * (baseline - r1))
    has_second = bool(np.any(np.isfinite(curve[outside])))
    i2 = int(np.nanargmin(np.where(outside, curve, np.nan))) if has_second else i1
    r2 = float(curve[i2]) if has_second else baseline
    low = min(r_best_coarse, r1)
    distinct = float(np.clip((r2 - low) / (baseline - low), 0.0, 1.0)) if baseline > low else 0.0
    width = _basin_width(grid, curve, i1, low + (baseline - low) / 2.0, step)
    confidence = distinct * min(1.0, depth / config.full_depth) * min(1.0, matched / config.full_pairs)
    reasons = []
    if distinct < 0.5:
        reasons.append(f"a second shift {float(grid[i2]):+.2f} s fits almost as well")
    if depth < config.full_depth:
        reasons.append(f"the minimum is shallow ({depth:.2f} of the residual)")
    if matched < config.full_pairs:
        reasons.append(f"few shared road-user points ({matched})")
    return CameraOffset(
        name, best, 0.0, float(confidence), matched, r_best, depth, distinct, width, dt, "; ".join(reasons), grid, curve
    )


def _overlap_frames(ref: CameraPoints, cam: CameraPoints, config: OffsetConfig) -> IntArray:
    """Reference frames within the searched range of the camera's recording."""
    if cam.frame_t.size == 0:
        return np.zeros(0, np.int64)
    lo, hi = cam.frame_t[0] - config.max_offset_s, cam.frame_t[-1] + config.max_offset_s
    frames: IntArray = np.nonzero((ref.frame_t >= lo) & (ref.frame_t <= hi))[0]
    return frames


def _drift(name: str, reference: str, ref: CameraPoints, cam: CameraPoints, whole: CameraOffset,
           config: OffsetConfig) -> CameraOffset:  # fmt: skip
    """``whole`` with a drift fitted through per-window shifts, when the recording holds enough windows."""
    frames = _overlap_frames(ref, cam, config)
    if frames.size == 0 or cam.frame_t.size < 2:
        return whole
    t = ref.frame_t[frames]
    n_windows = int((t[-1] - t[0]) // config.drift_window_s)
    if n_windows < config.min_drift_windows:
        return whole
    edges = t[0] + np.arange(n_windows + 1) * (t[-1] - t[0]) / n_windows
    rows = []
    for w in range(n_windows):
        inside = frames[(t >= edges[w]) & (t < edges[w + 1]) if w < n_windows - 1 else (t >= edges[w])]
        est = _align(name, reference, _prepare(ref, cam, inside, config), config)
        if est.shift_s is not None and est.confidence >= config.confident:
            rows.append(((edges[w] + edges[w + 1]) / 2.0, est.shift_s, est.confidence))
    windows = np.array(rows, np.float64).reshape(-1, 3)
    if windows.shape[0] < config.min_drift_windows:
        return replace(whole, windows=windows)
    t0 = float(cam.frame_t[0])
    x = (windows[:, 0] - t0) / 3600.0
    weight = windows[:, 2]
    design = np.stack([np.ones_like(x), x], axis=1) * np.sqrt(weight)[:, None]
    (intercept, slope), *_ = np.linalg.lstsq(design, windows[:, 1] * np.sqrt(weight), rcond=None)
    return replace(
        whole,
        shift_s=float(intercept),
        drift_s_per_h=float(slope),
        confidence=float(np.median(weight)),
        windows=windows,
    )


def estimate_offsets(
    points: Mapping[str, CameraPoints],
    *,
    reference: str | None = None,
    config: OffsetConfig | None = None,
) -> OffsetsEstimate:
    """Each camera's clock correction against ``reference``.

    Args:
        points: each camera's plan points (:func:`camera_points`), times on the study clock as typed.
        reference: the camera whose clock is kept; default: the first camera by name that has points.
        config: settings (:class:`OffsetConfig`).

    Returns:
        An :class:`OffsetsEstimate`; a camera with no estimate has ``shift_s`` None and its reason. No
        cameras: reference "" and no entries.

    Raises:
        KeyError: ``reference`` is not one of ``points``.
    """
    cfg = config or OffsetConfig()
    names = sorted(points)
    if not names:
        return OffsetsEstimate("", {})
    if reference is None:
        reference = next((n for n in names if len(points[n])), names[0])
    if reference not in points:
        raise KeyError(f"no camera {reference!r} among {names}")
    ref = points[reference]
    out: dict[str, CameraOffset] = {}
    for name in names:
        if name == reference:
            continue
        cam = points[name]
        whole = _align(name, reference, _prepare(ref, cam, _overlap_frames(ref, cam, cfg), cfg), cfg)
        out[name] = _drift(name, reference, ref, cam, whole, cfg) if whole.shift_s is not None else whole
    return OffsetsEstimate(reference, out)


def disagrees(shift_s: float | None, confidence: float, frame_interval_s: float, config: OffsetConfig | None = None,
              ) -> bool:  # fmt: skip
    """True when a confident estimate's correction is more than one frame: the typed offset is then wrong."""
    cfg = config or OffsetConfig()
    return shift_s is not None and confidence >= cfg.confident and abs(shift_s) > frame_interval_s * (1 + 1e-9)


def shift_points(points: CameraPoints, seconds: float) -> CameraPoints:
    """``points`` with every frame stamped ``seconds`` later (the way a wrong typed offset moves them)."""
    return replace(points, frame_t=points.frame_t + seconds)


def drift_points(points: CameraPoints, s_per_h: float) -> CameraPoints:
    """``points`` stamped by a clock that runs ``s_per_h`` seconds per hour slow from its first frame (the true
    time of a stamp ``t`` is ``t + drift * (t - t0) / 3600``)."""
    if points.frame_t.size == 0:
        return points
    t0 = float(points.frame_t[0])
    true = points.frame_t
    # stamped = t0 + (true - t0) / (1 + r): then true = stamped + r (stamped - t0), to first order in r.
    return replace(points, frame_t=t0 + (true - t0) / (1.0 + s_per_h / 3600.0))


__all__ = [
    "STAMP_TOLERANCE_S",
    "CameraOffset",
    "CameraPoints",
    "OffsetConfig",
    "OffsetsEstimate",
    "camera_points",
    "disagrees",
    "drift_points",
    "estimate_offsets",
    "points_of",
    "restamp",
    "shift_points",
    "shift_table",
    "stamped_offset",
]
