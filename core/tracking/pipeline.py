"""Detections of all cameras -> trajectories in the plan view: the whole pure pipeline.

1. project every detection to the plan with a covariance (:mod:`..fusion.projection`);
2. associate across cameras per slot and fuse (:mod:`..fusion.associate`);
3. track online, matching each camera's detections to the tracks' predictions; the clusters of
   step 2 start new tracks (:mod:`.tracker`);
4. smooth each track over its member detections, at their own capture times (:mod:`.smooth`),
   and bridge longer gaps (:func:`.stitch.link_tracklets`);
5. vehicles: refit each camera's box with the track's heading and class dimensions
   (:func:`..fusion.footprint.refine_centres`) and smooth again;
6. resample on the slot grid; vehicles: smooth the headings (:mod:`.heading`), then the motion along them
   (:mod:`.longitudinal`); compute kinematics and write the Trajectories table.

:func:`run` does one recording (or one chunk); :func:`run_chunked` cuts a long recording into
overlapping chunks, runs each (in production: one worker task per chunk) and stitches them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..classes import CLASSES, DIMENSIONS, PERSON, per_class
from ..fusion.associate import AssociationConfig, FusedObservations, associate, infer_rate
from ..fusion.detections import DetectionTable, table_from_arrays
from ..fusion.mapping import GroundMapping
from ..fusion.projection import (
    PlanDetections,
    ProjectionConfig,
    at_class_height,
    camera_origins,
    check_calibrated,
    project_detections,
)
from .duplicates import DuplicateConfig, duplicate_tracks
from .heading import HeadingConfig, held_to_turn, smooth_headings
from .kalman import FloatArray
from .kinematics import Kinematics, kinematics
from .longitudinal import LongitudinalConfig, headings_at, smooth_along_heading
from .smooth import IntArray, Smoothed, resample, smooth_batch
from .stitch import LinkConfig, StitchConfig, chunk_bounds, link_tracklets, stitch_chunks, track_ends_of
from .tracker import track_detections
from .tracker_config import PointTransform, TrackAssignment, TrackerConfig
from .trajectories import empty_trajectories, step_cameras, summarise, trajectories_frame
from .vehicles import SIZE_CLASSES, box_size_costs, piece_headings, refit_boxes, track_headings

BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class PipelineConfig:
    """All settings of the pipeline (each stage's own config).

    Attributes:
        refine_vehicles: run step 5 (box refit with the track's heading and class).
        link: settings of gap bridging; None to skip it.
        heading: settings of the vehicle heading smoother (:mod:`.heading`).
        duplicates: settings of merging duplicate vehicle tracks (:mod:`.duplicates`); None to skip.
        velocity_along_heading: a vehicle's velocity in the trajectories is its speed along its smoothed
            heading (:mod:`.heading`): a vehicle does not slide sideways, so the few tenths of a m/s of
            sideways velocity a smoother leaves (a queued car's jitter, a passing car whose box the queue
            cuts) do not send its straight-line prediction onto the kerb. Positions are unchanged.
        max_slip_deg: ... except where the velocity (of the smoothed positions) and the heading disagree by
            more than this at 1 m/s or more: no vehicle slides sideways at that angle (a car's body slip
            stays within a few degrees short of a skid), so one of the two is wrong, and it is the heading,
            which is inferred and held within the class's turn (:mod:`.heading`), not the positions, which
            are measured. Such a step is a track that took over another vehicle (a standing car's track
            that a passing car captures keeps the standing car's heading): its velocity stays the motion of
            its positions, and its turn is left for the conflicts' plausibility check to see.
        class_by_size: each car, truck or bus piece of the first pass is a car or a large vehicle by which
            cuboid, a car's or a truck's, better explains its boxes (:func:`.vehicles.box_size_costs`, summed
            over up to :data:`.vehicles.MAX_SIZE_BOXES` of them), instead of by the detector's vote; a large
            vehicle stays a truck or a bus by the vote. The detector tells a vehicle from a person well but a
            car from a truck poorly (a pickup, a van or a car seen from behind is often a "truck"), and the
            class sets the footprint the conflicts measure: a car typed "truck" is 4.6 m too long.
        min_size_boxes: a piece with fewer boxes that have a heading keeps the detector's vote.
        longitudinal: settings of the last smoothing of a vehicle's motion along its smoothed heading
            (:mod:`.longitudinal`: its speed changes only as a vehicle's can, its sideways steps are a drift
            within the lane); None to keep the constant-velocity smoothing's motion.
    """

    projection: ProjectionConfig = field(default_factory=ProjectionConfig)
    association: AssociationConfig = field(default_factory=AssociationConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    link: LinkConfig | None = field(default_factory=LinkConfig)
    stitch: StitchConfig = field(default_factory=StitchConfig)
    refine_vehicles: bool = True
    heading: HeadingConfig = field(default_factory=HeadingConfig)
    velocity_along_heading: bool = True
    max_slip_deg: float = 20.0
    duplicates: DuplicateConfig | None = field(default_factory=DuplicateConfig)
    class_by_size: bool = True
    min_size_boxes: int = 5
    longitudinal: LongitudinalConfig | None = field(default_factory=LongitudinalConfig)


@dataclass(frozen=True, eq=False)
class PipelineResult:
    """Output of :func:`run`.

    Attributes:
        trajectories: the Trajectories table (design.md columns).
        summary: one row per track (:func:`.trajectories.summarise`).
        cameras: track id -> names of the cameras whose detections it used.
        plan: per-detection plan positions (first pass); fused: the fused observations;
        assignment: fused observation -> track (before gap bridging).
        timings: CPU seconds per stage (projection, association, tracking, smoothing, ...).
    """

    trajectories: pd.DataFrame
    summary: pd.DataFrame
    cameras: dict[int, set[str]]
    plan: PlanDetections
    fused: FusedObservations
    assignment: TrackAssignment
    timings: dict[str, float] = field(default_factory=dict)


def _measurements(fused: FusedObservations, assign: TrackAssignment) -> tuple[IntArray, IntArray]:
    """Detection rows used by confirmed tracks, and their track."""
    if assign.detection_track is not None:
        rows = np.nonzero(assign.detection_track >= 0)[0]
        return rows, assign.detection_track[rows]
    mc = fused.member_cluster
    rows = np.nonzero(mc >= 0)[0]
    tr = assign.cluster_track[mc[rows]]
    keep = tr >= 0
    return rows[keep], tr[keep]


def _smooth(
    rows: IntArray,
    track: IntArray,
    n_tracks: int,
    z: FloatArray,
    R: FloatArray,
    t: FloatArray,
    track_class: IntArray,
    cfg: TrackerConfig,
    robust: bool = True,
    x_init: FloatArray | None = None,
) -> Smoothed:
    q = per_class(cfg.process_noise, default=1.0)[track_class]
    v0 = per_class(cfg.speed_sigma, default=5.0)[track_class]
    return smooth_batch(
        track, t[rows], z[rows], R[rows], q[:n_tracks], v0[:n_tracks], robust_passes=int(robust), x_init=x_init
    )


def _relabel(new_id: IntArray, track: IntArray, cls: IntArray, score: FloatArray) -> tuple[IntArray, IntArray, int]:
    """Tracks joined by ``new_id`` (T,): new ``track`` of each measurement (M,), the class of each joined
    track (T',) by the vote of all its measurements (``cls`` (M,) the class each votes for, ``score`` (M,) its
    detection score: a class flip in one piece neither splits nor retypes the whole), and T'."""
    n_new = int(new_id.max()) + 1
    joined = new_id[track]
    out: IntArray = np.argmax(class_scores(joined, cls, score, n_new), axis=1).astype(np.int64)
    return joined, out, n_new


def class_scores(track: IntArray, cls: IntArray, score: FloatArray, n_tracks: int) -> FloatArray:
    """(T, n_classes) the summed scores of each track's measurements (``track``, ``cls``, ``score`` (M,)) by class."""
    total = np.zeros((n_tracks, len(CLASSES)))
    np.add.at(total, (track, cls), score)
    return total


def run(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    config: PipelineConfig | None = None,
    transform: PointTransform | None = None,
) -> PipelineResult:
    """Fuse, track and smooth the detections of all cameras (see the module docstring).

    Args:
        table: detections of every camera.
        mappings: a :class:`~..fusion.mapping.GroundMapping` per camera name.
        config: settings; the slot grid is ``config.association`` (rate inferred if None).
        transform: injected into the tracker (see :class:`.tracker.Tracker`).

    Raises:
        CalibrationError: a camera has detections but no mapping (nothing is computed).
    """
    cfg = config or PipelineConfig()
    check_calibrated(table, mappings)
    clock = _Clock()
    plan = project_detections(table, mappings, cfg.projection)
    clock.lap("projection")
    fused = associate(table, plan, cfg.association)
    clock.lap("association")
    origin = camera_origins(table, mappings) if transform is None else None
    assign = track_detections(
        fused, table.t, plan.xy, plan.cov, table.camera, table.cls, table.score, cfg.tracker, transform, origin
    )
    clock.lap("tracking")
    rows, track = _measurements(fused, assign)
    n_tracks = assign.n_tracks
    track_class = assign.track_class
    z, R = plan.xy.copy(), plan.cov.copy()
    if rows.size == 0:
        empty = empty_trajectories()
        return PipelineResult(empty, summarise(empty), {}, plan, fused, assign, clock.laps)
    if origin is not None:
        # Vehicle detections at the height of their track's class (a car the detector called
        # "truck" in one frame is not 2-3 m off along its camera ray).
        z[rows], R[rows] = at_class_height(z[rows], R[rows], origin[rows], table.cls[rows], track_class[track])
    # First pass (no outlier re-weighting): ends for gap bridging, headings for the vehicle refit.
    sm = _smooth(rows, track, n_tracks, z, R, table.t, track_class, cfg.tracker, robust=False)
    clock.lap("smoothing")
    own = piece_headings(sm, track_class, cfg.heading)
    track_class, vote_class, sm = _sized(table, mappings, rows, track, track_class, sm, z, R, origin, cfg, own)
    clock.lap("class by size")
    piece_class, link_id = track_class, np.arange(n_tracks)
    merged = False
    if cfg.link is not None:
        q = per_class(cfg.tracker.process_noise, default=1.0)[track_class]
        v0 = per_class(cfg.tracker.speed_sigma, default=5.0)[track_class]
        new_id = link_tracklets(track_ends_of(sm, q, v0), track_class, q, cfg.link)
        if new_id.max(initial=-1) + 1 < n_tracks:
            track, track_class, n_tracks = _relabel(new_id, track, vote_class, table.score[rows])
            link_id = new_id
        clock.lap("gap bridging")
    if cfg.duplicates is not None and np.any(track_class != PERSON):
        # One vehicle tracked twice side by side (a split box, a camera that puts it a metre or
        # two away): one track.
        p_tr, p_slot, _, p_state = resample(sm, fused.rate_hz, fused.origin_s)
        new_id = duplicate_tracks(link_id[p_tr], p_slot, p_state, track_class, cfg.duplicates)
        if new_id.max(initial=-1) + 1 < n_tracks:
            track, track_class, n_tracks = _relabel(new_id, track, vote_class, table.score[rows])
            link_id = new_id[link_id]
            merged = True
        clock.lap("duplicates")
    heading_rows, prior = track_headings(
        sm,
        piece_class,
        link_id,
        table,
        mappings,
        rows,
        track,
        track_class,
        cfg.heading,
        cfg.projection.border_margin_px,
        own,
    )
    clock.lap("headings")
    if cfg.refine_vehicles and np.any(track_class != PERSON):
        # ``sm`` still has the pieces before bridging: their states and headings are as good.
        refit_boxes(
            table, mappings, rows, track, track_class, sm, heading_rows, z, R,
            cfg.projection.border_margin_px, occluded_edges=cfg.projection.occluded_edges,
        )  # fmt: skip
        clock.lap("vehicle refit")
    if merged:
        # A merged vehicle seen twice by one camera at once (a truck's front and rear boxes): the box of the
        # track's class counts, the other is left out of the last smoothing (its centre is a metre or more off).
        extra = repeated_sightings(track, fused.slot[fused.member_cluster[rows]], table.camera[rows],
                                   table.cls[rows] == track_class[track], table.score[rows])  # fmt: skip
        R[rows[extra]] *= _LEFT_OUT
    # The outlier weights of this pass come from the first pass's residuals (one solve fewer).
    sm = _smooth(rows, track, n_tracks, z, R, table.t, track_class, cfg.tracker, x_init=sm.x[sm.order, :2])
    clock.lap("smoothing")
    tr, slot, t, state = resample(sm, fused.rate_hz, fused.origin_s)
    kin = kinematics(tr, t, state[:, 2:])
    cls = track_class[tr]
    heading_deg, state = _vehicle_headings(tr, t, state, cls, prior, kin.heading_deg, kin.speed, cfg)
    state, heading_deg, kin = _along_heading_motion(sm, tr, t, state, kin, cls, heading_deg, track_class, fused, cfg)
    clock.lap("along heading")
    dims = DIMENSIONS[cls]
    df = trajectories_frame(tr, cls, slot, t, state, kin.speed, kin.accel, heading_deg, dims)
    df["cameras"] = step_cameras(
        tr, slot, track, table.t[rows], table.camera[rows], table.cameras, fused.rate_hz, fused.origin_s
    )
    cams: dict[int, set[str]] = {}
    cam_bits = np.zeros(n_tracks, np.int64)
    np.bitwise_or.at(cam_bits, track, np.left_shift(1, table.camera[rows]).astype(np.int64))
    for i in range(n_tracks):
        cams[i] = {name for ci, name in enumerate(table.cameras) if cam_bits[i] >> ci & 1}
    summary = summarise(df, {k: sorted(v) for k, v in cams.items()})
    clock.lap("output")
    return PipelineResult(df, summary, cams, plan, fused, assign, clock.laps)


def _sized(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    rows: IntArray,
    track: IntArray,
    track_class: IntArray,
    sm: Smoothed,
    z: FloatArray,
    R: FloatArray,
    origin: FloatArray | None,
    cfg: PipelineConfig,
    own: FloatArray,
) -> tuple[IntArray, IntArray, Smoothed]:
    """The pieces' classes by their boxes (:func:`_classes_by_size`); returns ``(track_class (T,), vote_class
    (M,), sm)``: each measurement votes for its piece's class where the boxes decided it, else for its
    detected class; where a class changed, ``z``, ``R`` are moved and those pieces of ``sm`` smoothed again and
    their headings in ``own`` (:func:`.vehicles.piece_headings`) made again, in place."""
    if not (cfg.class_by_size and np.any(np.isin(track_class, SIZE_CLASSES))):
        return track_class, table.cls[rows].astype(np.int64), sm
    new_class, sized = _classes_by_size(table, mappings, rows, track, track_class, sm, cfg, own)
    vote_class = np.where(sized[track], new_class[track], table.cls[rows].astype(np.int64))
    moved = np.nonzero(new_class[track] != track_class[track])[0]
    if moved.size == 0:
        return track_class, vote_class, sm
    if origin is not None:
        # The detections slide along their camera rays to half the new class's height (as in step 3).
        at = rows[moved]
        z[at], R[at] = at_class_height(z[at], R[at], origin[at], track_class[track[moved]], new_class[track[moved]])
    # The pieces whose class changed are smoothed again (those only: in a busy hour some piece changes class in
    # almost every chunk, and solving every track again cost as much as the first pass).
    changed = np.unique(track[moved])
    sub = np.isin(track, changed)
    local = np.searchsorted(changed, track[sub])
    again = _smooth(rows[sub], local, changed.size, z, R, table.t, new_class[changed], cfg.tracker, robust=False)
    for i, k in enumerate(changed):
        a, b = sm.starts[k], sm.starts[k + 1]
        sm.x[a:b] = again.x[again.starts[i] : again.starts[i + 1]]
        sm.R_meas[a:b] = again.R_meas[again.starts[i] : again.starts[i + 1]]
        if sm.z is not None and again.z is not None:
            sm.z[a:b] = again.z[again.starts[i] : again.starts[i + 1]]
    fresh = piece_headings(sm, new_class, cfg.heading, changed)
    own[np.isin(sm.track, changed)] = fresh[np.isin(sm.track, changed)]
    return new_class, vote_class, sm


def _classes_by_size(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    rows: IntArray,
    track: IntArray,
    track_class: IntArray,
    sm: Smoothed,
    cfg: PipelineConfig,
    heading: FloatArray,
) -> tuple[IntArray, BoolArray]:
    """(T,) each track's class, a car/truck/bus track's by its boxes (``PipelineConfig.class_by_size``), at
    the ``heading`` (radians per row of the first-pass smoothing ``sm``) of its pieces; and (T,) whether its
    boxes decided it."""
    cost, best = box_size_costs(table, mappings, rows, track, track_class, sm, heading, cfg.projection.border_margin_px)
    sized = best.sum(axis=1) >= cfg.min_size_boxes
    # The boxes tell a car from a large vehicle (the cuboids differ by 4.6 m or more in length); which large
    # vehicle stays the detector's call (a truck and a bus differ by 3 m, and a turning vehicle's boxes
    # hardly tell them apart, while the detector seldom confuses the two).
    car, truck, bus = SIZE_CLASSES
    detected = class_scores(track, table.cls[rows].astype(np.int64), table.score[rows], track_class.shape[0])
    large = np.where(detected[:, bus] > detected[:, truck], bus, truck)
    by_size = np.where(cost[:, 0] <= cost[:, 1], car, large)
    out = track_class.copy()
    out[sized] = by_size[sized]
    return out, sized


def _vehicle_headings(
    tr: IntArray,
    t: FloatArray,
    state: FloatArray,
    cls: IntArray,
    prior: FloatArray,
    heading_deg: FloatArray,
    speed: FloatArray,
    cfg: PipelineConfig,
) -> tuple[FloatArray, FloatArray]:
    """Vehicles' headings from the speed-weighted smoother (:mod:`.heading`; ``prior`` per track), and with
    ``cfg.velocity_along_heading`` their velocities turned onto them. Returns ``(heading_deg (K,), state (K, 4))``."""
    veh = cls != PERSON
    if not veh.any():
        return heading_deg, state
    own = smooth_headings(tr[veh], t[veh], state[veh, 2:], prior[tr[veh]], cfg.heading, cls[veh], steering=True)
    heading_deg = heading_deg.copy()
    heading_deg[veh] = np.degrees(own) % 360.0
    if not cfg.velocity_along_heading:
        return heading_deg, state
    return heading_deg, along_heading(state, speed, veh, own, np.radians(cfg.max_slip_deg))


def _along_heading_motion(
    sm: Smoothed,
    tr: IntArray,
    t: FloatArray,
    state: FloatArray,
    kin: Kinematics,
    cls: IntArray,
    heading_deg: FloatArray,
    track_class: IntArray,
    fused: FusedObservations,
    cfg: PipelineConfig,
) -> tuple[FloatArray, FloatArray, Kinematics]:
    """The vehicles' positions and velocities (rows ``tr``, ``t`` of the slot grid, ``state`` (K, 4)) smoothed
    again along their headings (``heading_deg`` (K,); :mod:`.longitudinal`, ``cfg.longitudinal``). Returns
    ``(state, heading_deg, kin)``: the headings held again within each class's turn at the new speeds
    (:func:`.heading.held_to_turn`), and the kinematics of the result; all as given with ``cfg.longitudinal``
    None or no vehicle. A step whose velocity slips off its heading (``cfg.max_slip_deg``, see
    :func:`along_heading`), and every step of a track whose first smoothing accelerates beyond
    ``cfg.longitudinal.implausible_accel_mps2`` somewhere, keep the state they had."""
    veh = cls != PERSON
    if cfg.longitudinal is None or not veh.any():
        return state, heading_deg, kin
    heading = np.radians(heading_deg)
    at_rows = headings_at(tr[veh], t[veh], heading[veh], sm.track, sm.t)
    x, smoothed = smooth_along_heading(sm, at_rows, track_class, cfg.longitudinal)
    # A track whose positions demand more acceleration than any vehicle can make is two road users, not one
    # badly smoothed: it keeps the motion of its positions, for the conflicts' plausibility check to see.
    beyond = veh & (np.abs(kin.accel) > cfg.longitudinal.implausible_accel_mps2)
    smoothed[np.unique(tr[beyond])] = False
    _, _, _, again = resample(replace(sm, x=x), fused.rate_hz, fused.origin_s)
    keep = ~smoothed[tr] | ~np.isfinite(heading) | slipping(state, kin.speed, heading, np.radians(cfg.max_slip_deg))
    out = np.where(keep[:, None], state, again)
    # The headings were held within each class's turn at the speeds of the first smoothing; held again at these.
    new_speed = np.hypot(out[:, 2], out[:, 3])
    rows = np.flatnonzero(~keep)
    held = held_to_turn(tr[rows], t[rows], heading[rows], new_speed[rows], cls[rows], cfg.heading)
    signed = np.sign(np.cos(np.arctan2(out[rows, 3], out[rows, 2]) - heading[rows]))
    out[rows, 2] = signed * new_speed[rows] * np.cos(held)
    out[rows, 3] = signed * new_speed[rows] * np.sin(held)
    heading_deg = heading_deg.copy()
    heading_deg[rows] = np.degrees(held) % 360.0
    return out, heading_deg, kinematics(tr, t, out[:, 2:])


def slipping(state: FloatArray, speed: FloatArray, heading: FloatArray, max_slip_rad: float) -> BoolArray:
    """(K,) steps whose velocity (``state`` (K, 4), ``speed`` (K,) m/s) is more than ``max_slip_rad`` off
    ``heading`` (K,) radians at :data:`SLIP_MIN_SPEED_MPS` or more (see :func:`along_heading`)."""
    slip = np.abs(np.angle(np.exp(1j * (np.arctan2(state[:, 3], state[:, 2]) - heading))))
    out: BoolArray = (speed >= SLIP_MIN_SPEED_MPS) & (slip > max_slip_rad)
    return out


#: Below this speed (m/s) the velocity's direction is too noisy to overrule the heading.
SLIP_MIN_SPEED_MPS = 1.0


def along_heading(
    state: FloatArray,
    speed: FloatArray,
    vehicle: npt.NDArray[np.bool_],
    heading: FloatArray,
    max_slip_rad: float = np.pi,
) -> FloatArray:
    """``state`` (K, 4) with each vehicle step's velocity turned onto its heading: speed (K,) m/s along
    ``heading`` (V,) radians of the V vehicle steps (``vehicle`` (K,) marks them; NaN: left as it is).
    A vehicle does not slide sideways; a step whose velocity (at :data:`SLIP_MIN_SPEED_MPS` or more) is
    more than ``max_slip_rad`` off its heading keeps its velocity (see ``PipelineConfig.max_slip_deg``)."""
    rows = np.flatnonzero(vehicle)
    known = np.isfinite(heading) & ~slipping(state[rows], speed[rows], heading, max_slip_rad)
    steps = rows[known]
    out = state.copy()
    out[steps, 2] = speed[steps] * np.cos(heading[known])
    out[steps, 3] = speed[steps] * np.sin(heading[known])
    return out


#: Variance factor of a measurement left out of a smoothing (its weight becomes negligible, its row stays).
_LEFT_OUT = 1e8


def repeated_sightings(
    track: IntArray, slot: IntArray, camera: IntArray, own_class: npt.NDArray[np.bool_], score: FloatArray
) -> IntArray:
    """Indices of the measurements (of M) that repeat a (track, slot, camera) sighting: of each such group the
    one of the track's class (``own_class`` (M,)) with the best ``score`` (M,) stays, the others are returned.
    ``track``, ``slot``, ``camera``: (M,) int."""
    order = np.lexsort((-score, ~own_class, camera, slot, track))
    key = np.column_stack([track[order], slot[order], camera[order]])
    repeat = np.r_[False, np.all(key[1:] == key[:-1], axis=1)]
    out: IntArray = np.sort(order[repeat])
    return out


class _Clock:
    """CPU seconds per stage (``time.process_time``: other processes on the machine do not count)."""

    def __init__(self) -> None:
        self.laps: dict[str, float] = {}
        self._t = time.process_time()

    def lap(self, name: str) -> None:
        now = time.process_time()
        self.laps[name] = self.laps.get(name, 0.0) + now - self._t
        self._t = now


def select_time(table: DetectionTable, t0: float, t1: float) -> DetectionTable:
    """The frames (and their objects) with ``t0 <= t < t1``."""
    fm = (table.frame_t >= t0) & (table.frame_t < t1)
    om = (table.t >= t0) & (table.t < t1)
    return table_from_arrays(
        cameras=table.cameras,
        sources=table.sources,
        frame_camera=table.frame_camera[fm],
        frame_number=table.frame_number[fm],
        frame_t=table.frame_t[fm],
        frame_line=table.frame_line[fm],
        camera=table.camera[om],
        frame=table.frame[om],
        t=table.t[om],
        cls=table.cls[om],
        score=table.score[om],
        box=table.box[om],
        ground_px=table.ground_px[om],
        from_ankles=table.from_ankles[om],
    )


def run_chunked(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    config: PipelineConfig | None = None,
    *,
    chunk_s: float = 300.0,
    overlap_s: float = 10.0,
) -> tuple[pd.DataFrame, pd.DataFrame, dict[int, set[str]]]:
    """Run :func:`run` on overlapping chunks and stitch them (here one after another; a worker
    pool runs the same calls in parallel). Returns ``(trajectories, summary, cameras)``."""
    cfg = config or PipelineConfig()
    check_calibrated(table, mappings)
    if table.n_frames == 0:
        empty = empty_trajectories()
        return empty, summarise(empty), {}
    rate = cfg.association.rate_hz or infer_rate(table)
    cfg = replace(cfg, association=replace(cfg.association, rate_hz=rate))
    bounds = chunk_bounds(float(table.frame_t.min()), float(table.frame_t.max()) + 1e-6, chunk_s, overlap_s)
    parts = []
    cams = []
    for t0, t1 in bounds:
        res = run(select_time(table, t0, t1), mappings, cfg)
        parts.append(res.trajectories)
        cams.append(res.cameras)
    df, cameras = stitch_chunks(parts, bounds, cfg.stitch, cams, cfg.heading)
    return df, summarise(df, {k: sorted(v) for k, v in cameras.items()}), cameras
