"""Indicators of one interaction: the TTC curve and everything that does not depend on thresholds.

For an interaction of road users A and B over its common clock ticks ``i = 0 .. n-1``:

* ``ttc[i]``: TTC with extents (:mod:`.ttc`) from the states at tick ``i``; inf where TTC is not
  defined (:func:`~.interactions.ttc_gate`: not closing in, or no vehicle moving).
* ``valid[i]``: ``ttc[i]`` is finite and is not a *suspect overlap* (footprints that overlap at
  ticks reached without a finite TTC <= ``overlap_entry_ttc_s`` at the tick before: see
  :class:`~.settings.ConflictSettings`).
* min TTC: the smallest valid ``ttc[i]`` (first tick on ties), at ``t_min_ttc``; the conflict point
  ``(x, y)`` is where the footprints would first touch, predicted from that tick
  (:func:`~.ttc.contact_point` of both footprints advanced by ``min_ttc`` at constant velocity).
* PET: :mod:`.pet`, over both road users' rows from ``pet_search_s`` before the interaction to
  ``pet_search_s`` after it.
* first/second road user: the one that passed the PET point first is *first* (SSAM's first
  vehicle; the second is the one that had to give way and is evaluated for DR and MaxD). When PET
  is undefined or 0, the order is predicted at the min-TTC tick: a road user standing still (below
  0.5 m/s) is first; else, for paths crossing at >= 10°, the one whose centre reaches the crossing
  of the two centre lines sooner; for near-parallel paths, the one ahead (the leader).
* speeds at min TTC: ``|v|`` of each road user at the min-TTC tick (m/s).
* DeltaS: ``|v_first - v_second|`` at the min-TTC tick, the magnitude of the vector difference
  (SSAM) (m/s).
* conflict angle: direction of travel of the second minus that of the first at the min-TTC tick,
  wrapped to (-180°, 180°]. Direction of travel is the velocity's direction, held from the last
  tick at >= 0.5 m/s while slower (footprint heading if never faster).
* DRAC at tick i: ``c / (2 ttc[i])`` with ``c = (v_second - v_first) · u_second`` the closing speed
  along the second road user's direction of travel ``u_second``; it is the constant deceleration
  with which the second, braking alone, sheds ``c`` over the distance ``c · ttc``. 0 where ``c <= 0``
  or TTC is undefined; ``max_drac`` is the maximum over valid ticks with ``ttc > 0`` (m/s²).
* point-based TTC (:func:`~.ttc.ttc_point`) on the same ticks, for comparison, and its minimum.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._types import PEDESTRIAN, AnyArray, BoolArray, FloatArray, IntArray
from .arrays import expand_ranges
from .interactions import (
    Interactions,
    StepIndex,
    footprints_of,
    pair_ttc,
    relative_speed,
    relative_speed_half_window,
    ttc_gate,
)
from .kinematics import HEADING_MIN_SPEED, hold_heading, wrap_deg
from .movements import MOVING_MPS, SiteMovements, track_path
from .path_ttc import Motion, motion_of, predicted_placements, predicted_ttc
from .pet import PetInput, PetResult, pet_batch
from .settings import ConflictSettings
from .trajectories import Trajectories, seen_rows
from .ttc import Footprints, contact_point, placed, ttc_point
from .zones import Movement, Zone, track_movement

#: Paths crossing at less than this angle are "parallel" when ordering first and second.
_PARALLEL_DEG = 10.0
#: A vehicle's footprint orientation is measured once its track has moved this far (m) at MOVING_MPS or more:
#: the tracker's heading smoother takes a heading from motion after 2 m (core.tracking.heading.HeadingConfig).
ORIENTED_M = 2.0


@dataclass(frozen=True, eq=False)
class RoadUserSeries:
    """One road user over the n ticks of an interaction (metres, m/s, m/s², degrees).

    Attributes:
        track, track_id, cls, category: index, file id, class and category of its track.
        movement: its whole track's :class:`~.zones.Movement`.
        x, y, vx, vy, speed, accel: (n,) states at the interaction's ticks.
        direction_deg: (n,) direction of travel (see the module docstring).
        footprint: n footprints (orientation from the file's heading).
        cameras: (n,) camera names per tick (``"cam1;cam2"``) or None.
        track_start_s, track_end_s: times of its track's first and last rows (s): the track's age, and whether
            an interaction's minimum lies at either end of what was observed of it.
        track_seen_share: share of its track's rows at which a camera saw it (NaN: not known).
        path: index of the learned movement path its track follows (-1: none, or no movements).
        path_name: that path's name (``"EB through, lane 2"``, or the engineer's name of a site movement); "".
        travels: its track (a vehicle's or a cyclist's) travels at least :data:`.movements.MIN_PATH_M` at
            1 m/s or more, so that its ``movement`` (entry and turn) is known even on no learned path.
        oriented: its footprint's orientation was measured: the road user is a pedestrian (a disc), or its
            track moves at least :data:`ORIENTED_M` at 1 m/s or more at some time (a vehicle's heading comes
            from its motion; one that never moves has only the axis of its image boxes, which is tens of
            degrees off from an oblique view).
    """

    track: int
    track_id: object
    cls: str
    category: int
    movement: Movement
    x: FloatArray
    y: FloatArray
    vx: FloatArray
    vy: FloatArray
    speed: FloatArray
    accel: FloatArray
    direction_deg: FloatArray
    footprint: Footprints
    cameras: AnyArray | None
    track_start_s: float = np.nan
    track_end_s: float = np.nan
    track_seen_share: float = np.nan
    path: int = -1
    path_name: str = ""
    travels: bool = False
    oriented: bool = True

    @property
    def pos(self) -> FloatArray:
        return np.column_stack([self.x, self.y])

    @property
    def vel(self) -> FloatArray:
        return np.column_stack([self.vx, self.vy])


@dataclass(frozen=True, eq=False)
class InteractionIndicators:
    """Threshold-free indicators of one interaction (definitions in the module docstring).

    Attributes:
        first, second: the two road users, ordered. t: (n,) seconds. frame: (n,) frames.
        ttc, ttc_point, drac: (n,) curves (s, s, m/s²). valid: (n,) bool.
        i_min: tick of the minimum TTC, -1 when no tick is valid. min_ttc, t_min_ttc: seconds
            (inf / nan when none). x, y: conflict point (m). pet: the :class:`~.pet.PetResult`
            with ``first`` relative to (first, second) (0 = first passed first).
        speed_first, speed_second, delta_s: m/s at the min-TTC tick. conflict_angle_deg.
        max_drac, min_ttc_point: maxima/minima over the curve. order_source: ``"pet"``,
        ``"prediction"`` or ``"none"``. suspect_overlap_steps: ticks left out as artefacts.
    """

    first: RoadUserSeries
    second: RoadUserSeries
    t: FloatArray
    frame: IntArray
    ttc: FloatArray
    ttc_point: FloatArray
    valid: BoolArray
    drac: FloatArray
    i_min: int
    min_ttc: float
    t_min_ttc: float
    x: float
    y: float
    pet: PetResult
    speed_first: float
    speed_second: float
    delta_s: float
    conflict_angle_deg: float
    max_drac: float
    min_ttc_point: float
    order_source: str
    suspect_overlap_steps: int = field(default=0)

    def conflict_period(self, threshold_s: float) -> tuple[int, int] | None:
        """``(i0, i1)``: the maximal run of consecutive valid ticks with ``ttc <= threshold_s``
        that contains the min-TTC tick (SSAM's conflict start and end), or None."""
        if self.i_min < 0 or not self.min_ttc <= threshold_s:
            return None
        inside = self.valid & (self.ttc <= threshold_s)
        outside = np.flatnonzero(~inside)
        before, after = outside[outside < self.i_min], outside[outside > self.i_min]
        return (int(before[-1]) + 1 if len(before) else 0, int(after[0]) - 1 if len(after) else len(self.t) - 1)


class TrackCache:
    """Per-track quantities reused by every interaction of a track; ``movements``: the site's learned
    movements (the types use them), ``predict_along``: the TTC follows them (:mod:`.path_ttc`);
    ``fixed_direction``: (N,) radians, the direction of travel of the rows where it is finite (a standing
    vehicle's lane, :func:`.path_ttc.lane_headings`), held from motion elsewhere."""

    def __init__(
        self,
        traj: Trajectories,
        zones: Sequence[Zone],
        movements: SiteMovements | None = None,
        *,
        predict_along: bool = False,
        fixed_direction: FloatArray | None = None,
    ) -> None:
        self.traj, self.zones, self.movements, self.predict_along = traj, zones, movements, predict_along
        self.fixed_direction = fixed_direction
        self._direction: dict[int, FloatArray] = {}
        self._movement: dict[int, Movement] = {}
        self._travels: dict[int, bool] = {}
        self._oriented: dict[int, bool] = {}
        self._index: StepIndex | None = None
        self._row_direction: FloatArray | None = None
        self._row_seen: BoolArray | None = None

    def seen_share(self, k: int) -> float:
        """Share of track ``k``'s rows with a camera in the ``cameras`` column (NaN without the column)."""
        if self.traj.cameras is None:
            return float("nan")
        if self._row_seen is None:  # once for all rows: every interaction of a track asks again
            self._row_seen = seen_rows(self.traj)
        assert self._row_seen is not None
        seen = self._row_seen[self.traj.rows(k)]
        return float(seen.mean()) if len(seen) else float("nan")

    @property
    def row_direction(self) -> FloatArray:
        """(N,) direction of travel of every row, radians (held while slow, as :meth:`direction_deg`)."""
        if self._row_direction is None:
            t = self.traj
            self._row_direction = self._fixed(hold_heading(t.vx, t.vy, t.starts, fallback=t.heading_rad), slice(None))
        return self._row_direction

    def _fixed(self, held: FloatArray, rows: slice) -> FloatArray:
        """``held`` (radians) of ``rows`` with :attr:`fixed_direction` where that is finite."""
        if self.fixed_direction is None:
            return held
        fixed = self.fixed_direction[rows]
        return np.where(np.isfinite(fixed), fixed, held)

    @property
    def step_index(self) -> StepIndex:
        if self._index is None:
            self._index = StepIndex.of(self.traj)
        return self._index

    def direction_deg(self, k: int) -> FloatArray:
        if k not in self._direction:
            rows = self.traj.rows(k)
            vx, vy = self.traj.vx[rows], self.traj.vy[rows]
            held = hold_heading(vx, vy, np.array([0, len(vx)]), fallback=self.traj.heading_rad[rows])
            self._direction[k] = np.degrees(self._fixed(held, rows))
        return self._direction[k]

    def travels(self, k: int) -> bool:
        """Whether track ``k`` travels far enough for its movement to be known (:func:`.movements.track_path`)."""
        if k not in self._travels:
            self._travels[k] = bool(len(track_path(self.traj, k)))
        return self._travels[k]

    def oriented(self, k: int) -> bool:
        """Whether track ``k`` moves :data:`ORIENTED_M` or more at :data:`.movements.MOVING_MPS` or more."""
        if k not in self._oriented:
            speed = self.traj.speed[self.traj.rows(k)]
            moving = speed[np.isfinite(speed) & (speed >= MOVING_MPS)]
            self._oriented[k] = bool(moving.sum() * self.traj.dt >= ORIENTED_M)
        return self._oriented[k]

    def movement(self, k: int) -> Movement:
        if k not in self._movement:
            self._movement[k] = track_movement(self.traj, k, self.zones)
        return self._movement[k]


def _window(traj: Trajectories, k: int, step_lo: int, step_hi: int) -> IntArray:
    """Rows of track ``k`` with ticks in ``[step_lo, step_hi]``."""
    lo, hi = int(traj.starts[k]), int(traj.starts[k + 1])
    a, b = np.searchsorted(traj.step[lo:hi], [step_lo, step_hi + 1])
    return np.arange(lo + a, lo + b, dtype=np.int64)


def _series(traj: Trajectories, cache: TrackCache, k: int, rows: IntArray) -> RoadUserSeries:
    direction = cache.direction_deg(k)[rows - traj.starts[k]]
    track_id = traj.track_ids[k]
    return RoadUserSeries(
        track=k,
        track_id=track_id.item() if isinstance(track_id, np.generic) else track_id,
        cls=str(traj.track_class[k]),
        category=int(traj.track_category[k]),
        movement=cache.movement(k),
        x=traj.x[rows],
        y=traj.y[rows],
        vx=traj.vx[rows],
        vy=traj.vy[rows],
        speed=traj.speed[rows],
        accel=traj.accel[rows],
        direction_deg=direction,
        footprint=footprints_of(traj, rows),
        cameras=traj.cameras[rows] if traj.cameras is not None else None,
        track_start_s=float(traj.t[traj.starts[k]]),
        track_end_s=float(traj.t[traj.starts[k + 1] - 1]),
        track_seen_share=cache.seen_share(k),
        path=int(cache.movements.track_path[k]) if cache.movements is not None else -1,
        path_name=path.name if cache.movements is not None and (path := cache.movements.path_of(k)) else "",
        travels=int(traj.track_category[k]) != PEDESTRIAN and cache.travels(k),
        oriented=int(traj.track_category[k]) == PEDESTRIAN or cache.oriented(k),
    )


def suspect_overlaps(tau: FloatArray, step: IntArray, entry_ttc_s: float) -> BoolArray:
    """(n,) ticks of overlap runs (``tau == 0``) not entered from a tick with ``0 < tau <= entry``.

    A run is entered properly when the tick just before its first tick is the previous clock tick
    and had a finite TTC at most ``entry_ttc_s``: the pair was closing in and touched.
    """
    overlap = tau == 0
    out = np.zeros(len(tau), dtype=bool)
    starts = np.flatnonzero(overlap & ~np.concatenate([[False], overlap[:-1]]))
    ends = np.flatnonzero(overlap & ~np.concatenate([overlap[1:], [False]]))
    for s, e in zip(starts, ends, strict=True):
        entered = s > 0 and step[s] - step[s - 1] == 1 and 0 < tau[s - 1] <= entry_ttc_s
        out[s : e + 1] = not entered
    return out


def _predicted_first(a: RoadUserSeries, b: RoadUserSeries, i: int) -> bool:
    """True when A is predicted to pass first at tick ``i`` (see the module docstring)."""
    pa, pb, va, vb = a.pos[i], b.pos[i], a.vel[i], b.vel[i]
    sa, sb = float(np.hypot(*va)), float(np.hypot(*vb))
    if sa < HEADING_MIN_SPEED or sb < HEADING_MIN_SPEED:
        return sa <= sb
    cross = float(va[0] * vb[1] - va[1] * vb[0])
    if abs(cross) >= np.sin(np.radians(_PARALLEL_DEG)) * sa * sb:
        d = pb - pa
        time_a = float(d[0] * vb[1] - d[1] * vb[0]) / cross  # pa + va time_a = pb + vb time_b
        time_b = float(d[0] * va[1] - d[1] * va[0]) / cross
        return time_a <= time_b
    return float(np.dot(pb - pa, va + vb)) < 0  # B behind A: A leads


def compute_indicators(
    traj: Trajectories, interactions: Interactions, which: IntArray, *, settings: ConflictSettings, cache: TrackCache
) -> list[InteractionIndicators]:
    """Indicators of the interactions ``which`` (indices into ``interactions``), batched: one TTC
    call for all their ticks and one :func:`~.pet.pet_batch` for all their PETs."""
    which = np.asarray(which, dtype=np.int64)
    if not len(which):
        return []
    index = cache.step_index
    ta, tb = interactions.track_a[which], interactions.track_b[which]
    s0, s1 = interactions.start_step[which], interactions.end_step[which]
    owner, step = expand_ranges(s0, s1 - s0 + 1)
    ra, rb = index.rows(ta[owner], step), index.rows(tb[owner], step)
    both = (ra >= 0) & (rb >= 0)
    owner, ra, rb = owner[both], ra[both], rb[both]
    bounds = np.searchsorted(owner, np.arange(len(which) + 1))
    new_run = owner != np.concatenate([[-1], owner[:-1]])
    rel = relative_speed(traj, ra, rb, new_run, relative_speed_half_window(traj, settings))
    tau_all = pair_ttc(traj, ra, rb, settings, rel_speed=rel)
    gate = ttc_gate(traj, ra, rb, settings, rel_speed=rel)
    motions = None
    if cache.predict_along and cache.movements is not None and cache.movements.paths:
        tau_all, motions = _along_movements(traj, cache, ra, rb, gate, tau_all, settings)
    rel_p = np.column_stack([traj.x[rb] - traj.x[ra], traj.y[rb] - traj.y[ra]])
    rel_v = np.column_stack([traj.vx[rb] - traj.vx[ra], traj.vy[rb] - traj.vy[ra]])
    point_all = np.where(gate, ttc_point(rel_p, rel_v), np.inf)

    pad = round(settings.pet_search_s / traj.dt)
    pet_inputs = []
    for e in range(len(which)):
        rows_a = _window(traj, int(ta[e]), int(s0[e]) - pad, int(s1[e]) + pad)
        rows_b = _window(traj, int(tb[e]), int(s0[e]) - pad, int(s1[e]) + pad)
        pet_inputs.append(
            PetInput(
                traj.t[rows_a],
                np.column_stack([traj.x[rows_a], traj.y[rows_a]]),
                footprints_of(traj, rows_a),
                traj.t[rows_b],
                np.column_stack([traj.x[rows_b], traj.y[rows_b]]),
                footprints_of(traj, rows_b),
                traj.speed[rows_a],
                traj.speed[rows_b],
            )
        )
    pets = pet_batch(pet_inputs, max_pet=settings.pet_search_s)
    out = []
    for e in range(len(which)):
        sl = slice(int(bounds[e]), int(bounds[e + 1]))
        ticks = np.arange(sl.start, sl.stop)
        along = None if motions is None else (motions[0].take(ticks), motions[1].take(ticks), motions[2][sl])
        one = _one(
            traj, int(ta[e]), int(tb[e]), ra[sl], rb[sl], tau_all[sl], point_all[sl], pets[e], settings, cache, along
        )
        out.append(one)
    return out


def _along_movements(
    traj: Trajectories,
    cache: TrackCache,
    ra: IntArray,
    rb: IntArray,
    gate: BoolArray,
    tau: FloatArray,
    settings: ConflictSettings,
) -> tuple[FloatArray, tuple[Motion, Motion, BoolArray]]:
    """The TTC of row pairs with prediction along the movements (:mod:`.path_ttc`) where either road user is
    on its movement path; the others keep ``tau``. Returns the TTCs and ``(motion a, motion b, used)``."""
    movements = cache.movements
    assert movements is not None
    direction = cache.row_direction

    def motion(rows: IntArray) -> Motion:
        pos = np.column_stack([traj.x[rows], traj.y[rows]])
        vel = np.column_stack([traj.vx[rows], traj.vy[rows]])
        return motion_of(movements, traj.track[rows], pos, vel, direction[rows], footprints_of(traj, rows))

    ma, mb = motion(ra), motion(rb)
    used = gate & ((ma.path >= 0) | (mb.path >= 0))
    idx = np.flatnonzero(used)
    out = tau.copy()
    out[idx] = predicted_ttc(ma.take(idx), mb.take(idx), settings.candidate_ttc_s)
    return out, (ma, mb, used)


def interaction_indicators(
    traj: Trajectories,
    track_a: int,
    track_b: int,
    start_step: int,
    end_step: int,
    *,
    settings: ConflictSettings,
    cache: TrackCache | None = None,
) -> InteractionIndicators:
    """Indicators of the interaction of tracks ``track_a`` and ``track_b`` over clock ticks
    ``[start_step, end_step]`` (as found by :func:`~.interactions.find_interactions`)."""
    one = Interactions(
        np.array([track_a]),
        np.array([track_b]),
        np.array([start_step]),
        np.array([end_step]),
        np.array([0]),
        np.array([np.nan]),
        np.array([np.nan]),
    )
    return compute_indicators(traj, one, np.array([0]), settings=settings, cache=cache or TrackCache(traj, ()))[0]


def _one(
    traj: Trajectories,
    track_a: int,
    track_b: int,
    ra: IntArray,
    rb: IntArray,
    tau: FloatArray,
    tau_point: FloatArray,
    pet: PetResult,
    settings: ConflictSettings,
    cache: TrackCache,
    along: tuple[Motion, Motion, BoolArray] | None = None,
) -> InteractionIndicators:
    """Assemble one interaction's indicators from its ticks' TTCs and its PET (``along``: the ticks'
    predicted motions and where they were used, when the TTC follows the movements)."""
    suspect = suspect_overlaps(tau, traj.step[ra], settings.overlap_entry_ttc_s)
    valid = np.isfinite(tau) & ~suspect
    a, b = _series(traj, cache, track_a, ra), _series(traj, cache, track_b, rb)
    i_min = int(np.argmin(np.where(valid, tau, np.inf))) if valid.any() else -1
    if pet.first >= 0:
        a_first, source = pet.first == 0, "pet"
    elif i_min >= 0:
        a_first, source = _predicted_first(a, b, i_min), "prediction"
    else:
        a_first, source = True, "none"
    first, second = (a, b) if a_first else (b, a)
    if pet.first >= 0:  # re-expressed for (first, second): the first passed first by definition
        pet = dataclasses.replace(pet, first=0)

    rad = np.radians(second.direction_deg)
    closing = (second.vx - first.vx) * np.cos(rad) + (second.vy - first.vy) * np.sin(rad)
    with np.errstate(divide="ignore", invalid="ignore"):
        drac = np.where(valid & (tau > 0) & (closing > 0), closing / (2.0 * tau), 0.0)
    drac = np.where(valid & (tau == 0), np.nan, drac)
    finite_drac = drac[np.isfinite(drac)]

    nan = float("nan")
    if i_min >= 0:
        m = float(tau[i_min])
        if along is not None and along[2][i_min]:
            at_a, at_b = predicted_placements(along[0], along[1], i_min, m)
        else:
            at_a = placed(a.pos + a.vel * m, a.footprint, i_min)
            at_b = placed(b.pos + b.vel * m, b.footprint, i_min)
        x, y = contact_point(at_a, at_b)
        v1, v2 = first.vel[i_min], second.vel[i_min]
        speeds = (float(first.speed[i_min]), float(second.speed[i_min]))
        delta_s = float(np.hypot(*(v1 - v2)))
        angle = float(wrap_deg(second.direction_deg[i_min] - first.direction_deg[i_min]))
        t_min = float(traj.t[ra[i_min]])
    else:
        m, x, y, speeds, delta_s, angle, t_min = float("inf"), nan, nan, (nan, nan), nan, nan, nan
    return InteractionIndicators(
        first=first,
        second=second,
        t=traj.t[ra],
        frame=traj.frame[ra],
        ttc=tau,
        ttc_point=tau_point,
        valid=valid,
        drac=drac,
        i_min=i_min,
        min_ttc=m,
        t_min_ttc=t_min,
        x=x,
        y=y,
        pet=pet,
        speed_first=speeds[0],
        speed_second=speeds[1],
        delta_s=delta_s,
        conflict_angle_deg=angle,
        max_drac=float(finite_drac.max()) if len(finite_drac) else 0.0,
        min_ttc_point=float(tau_point.min()) if len(tau_point) else float("inf"),
        order_source=source,
        suspect_overlap_steps=int(suspect.sum()),
    )
