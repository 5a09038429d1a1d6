"""Staged conflicts: known near-misses placed into a scene, with courteous traffic around them.

:class:`ConflictStaging` (an :class:`~.agents.Staging` for :func:`~.agents.simulate`) makes

* the background courteous (:class:`~.behaviour.CourteousDriving`: vehicles yield to
  pedestrians and, turning left, to oncoming traffic), so that conflicts are the exception;
* **pedestrian near-misses**: a pedestrian steps onto a crosswalk in front of a vehicle that
  does not see them (a real vehicle of the simulation: through, left or right turning), timed so
  that with constant velocities the pedestrian would walk into the vehicle's side just as its
  front arrives; when the constant-velocity TTC (with footprints, :func:`core.measures.ttc`)
  first falls to the designed ``tau`` (0.6-1.8 s) the pedestrian stops (3 m/s²), waits until the
  vehicle has passed and a reaction time more, and walks on. Every staged pedestrian is checked
  never to touch the vehicle;
* **rear-end near-misses** (late brakers) and **crossing near-misses** (left-turners that accept
  too short a gap): see :mod:`.behaviour`.

The staging's design is logged (:meth:`ConflictStaging.events`); what counts as the *staged
conflicts* of a scene is what the conflicts pipeline finds on the true trajectories (see
:mod:`.conflict_eval`), and the log says how that compares with the design.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd

from core.classes import CLASS_INDEX, DIMENSIONS, PERSON
from core.measures import Footprints, ttc

from .agents import IntArray, StagedUser
from .behaviour import CourteousDriving, StagedEvent, crosswalk_intervals
from .layout import CROSSWALK, ROAD_HALF, SIDEWALK, Path, rot90
from .pedestrians import Walk

FloatArray = npt.NDArray[np.float64]

#: Pedestrian disc radius (m) of the truth, as the measures make it: half the larger side of the class's footprint.
PED_RADIUS = float(DIMENSIONS[PERSON].max()) / 2
#: How hard a startled pedestrian stops, and how fast they set off again (m/s²).
PED_STOP, PED_GO = 3.0, 1.5


@dataclass
class ConflictStaging:
    """Staged near-misses (see the module docstring); implements :class:`~.agents.Staging`.

    Args:
        seed: the staging's own random generator (the scene's main one is untouched).
        pedestrian_events: how many pedestrian near-misses to stage (fewer if the traffic
            offers fewer suitable vehicle passages).
        late_braker_share, aggressive_turn_share: see :class:`~.behaviour.CourteousDriving`.
        tau_range: (low, high) of the designed TTC of the pedestrian near-misses, seconds.
        min_separation_s: staged pedestrian events are at least this far apart in time.
    """

    seed: int
    pedestrian_events: int = 10
    late_braker_share: float = 0.06
    aggressive_turn_share: float = 0.25
    tau_range: tuple[float, float] = (0.6, 1.8)
    min_separation_s: float = 4.0
    _events: list[StagedEvent] = field(default_factory=list)
    _ids: dict[tuple[str, int], int] = field(default_factory=dict)
    _driving: CourteousDriving | None = None
    _fps: float = 15.0
    _k_offset: int = 0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng([self.seed, 0x5747])

    # -- Staging ----------------------------------------------------------------------------
    def behaviour(self, walks: list[Walk], fps: float, k_offset: int) -> CourteousDriving:
        """The background's driver behaviour, with the staged late brakers and turners.

        Pedestrians walking along a road (groups abreast can reach into the kerb lane) are first
        kept on the kerb (in place: the same list is the scene's pedestrians)."""
        self._fps, self._k_offset = fps, k_offset
        walks[:] = [keep_off_road(w) for w in walks]
        self._driving = CourteousDriving(
            walks,
            fps,
            k_offset,
            np.random.default_rng([self.seed, 0xD71]),
            late_braker_share=self.late_braker_share,
            aggressive_turn_share=self.aggressive_turn_share,
        )
        return self._driving

    def staged_users(
        self,
        vehicles: list[tuple[int, FloatArray, Path]],
        history: list[tuple[IntArray, FloatArray, FloatArray]],
        walks: list[Walk],
        fps: float,
        k_offset: int,
        n_steps: int,
    ) -> list[StagedUser]:
        """The staged pedestrians (class, dims, study steps, xy, heading, speed each)."""
        users: list[StagedUser] = []
        cands = _passages(vehicles, history, fps, k_offset, n_steps)
        self._rng.shuffle(cands)
        taken: list[float] = []
        used: set[int] = set()
        for n, t_mid, s_mid, leg in cands:
            if len(users) >= self.pedestrian_events:
                break
            if n in used or any(abs(t_mid - t) < self.min_separation_s for t in taken):
                continue
            tau = float(self._rng.uniform(*self.tau_range))
            staged = _stage_pedestrian(
                vehicles[n],
                history[n],
                s_mid,
                leg,
                tau,
                self._rng,
                fps,
                k_offset,
                n_steps,
                list(zip(vehicles, history, strict=True)),
            )
            if staged is None:
                continue
            user, t_evade, ttc_evade = staged
            self._events.append(StagedEvent("pedestrian", ("staged", len(users)), ("vehicle", n), t_evade, ttc_evade))
            users.append(user)
            taken.append(t_mid)
            used.add(n)
        return users

    def set_user_ids(self, ids: dict[tuple[str, int], int]) -> None:
        """Remember the population's user ids (for :meth:`events`)."""
        self._ids = dict(ids)

    # -- the design log ---------------------------------------------------------------------
    def events(self) -> pd.DataFrame:
        """One row per staged event: ``kind, first_id, second_id, t, design_s`` (population user
        ids; -1 when that road user never appeared in the study period)."""
        evs = self._events + (self._driving.events if self._driving is not None else [])
        rows = [
            {
                "kind": e.kind,
                "first_id": self._ids.get(e.first, -1),
                "second_id": self._ids.get(e.second, -1),
                "t": e.t,
                "design_s": e.design_s,
            }
            for e in evs
        ]
        df = pd.DataFrame(rows, columns=["kind", "first_id", "second_id", "t", "design_s"])
        return df[(df["first_id"] >= 0) & (df["second_id"] >= 0)].sort_values("t").reset_index(drop=True)


#: Pedestrians walking along a road stay at least this far (m) from its centre line.
KERB_M = ROAD_HALF + 0.4


def keep_off_road(walk: Walk) -> Walk:
    """The walk with every state that walks *along* a road inside its carriageway (|heading
    component along the road| > 0.5, within ``KERB_M`` of its centre line, outside the
    intersection box) moved out onto the kerb line; crossing pedestrians are left alone."""
    steps, xy, heading, speed = walk
    xy = xy.copy()
    c, s = np.abs(np.cos(heading)), np.abs(np.sin(heading))
    for axis, along in ((1, c), (0, s)):  # EW road: |y| small, walking along x; NS road likewise
        other = 1 - axis
        on = (np.abs(xy[:, axis]) < KERB_M) & (np.abs(xy[:, other]) > KERB_M) & (along > 0.5)
        xy[on, axis] = np.where(xy[on, axis] >= 0, KERB_M, -KERB_M)
    return steps, xy, heading, speed


def _passages(
    vehicles: list[tuple[int, FloatArray, Path]],
    history: list[tuple[IntArray, FloatArray, FloatArray]],
    fps: float,
    k_offset: int,
    n_steps: int,
) -> list[tuple[int, float, float, int]]:
    """Vehicle passages over a crosswalk at >= 3 m/s inside the study period (with 4 s to spare at
    the start and 8 s at the end): ``(vehicle, study time, arc length of the crosswalk's middle, leg)``."""
    out = []
    for n, ((cls, _, path), (st, s, v)) in enumerate(zip(vehicles, history, strict=True)):
        if cls == CLASS_INDEX["bicycle"] or st.size < 2:
            continue
        for s_in, s_out, leg in crosswalk_intervals(path, margin_m=0.0):
            mid = 0.5 * (s_in + s_out)
            k = int(np.searchsorted(s, mid))
            if k <= 0 or k >= s.size:
                continue
            t = (int(st[k]) - k_offset) / fps
            if v[k] >= 3.0 and 4.0 <= t <= n_steps / fps - 8.0:
                out.append((n, t, mid, leg))
    return out


def _touches(
    vehicle: tuple[int, FloatArray, Path],
    hist: tuple[IntArray, FloatArray, FloatArray],
    ks: IntArray,
    xy: FloatArray,
    k_offset: int,
) -> bool:
    """Whether a pedestrian at ``xy`` (K, 2) on study steps ``ks`` (K,) ever overlaps ``vehicle``."""
    _, dims, path = vehicle
    steps, s_front, _ = hist
    study = steps - k_offset
    common = (study >= ks[0]) & (study <= ks[-1])
    m = int(np.count_nonzero(common))
    if m == 0:
        return False
    v_xy, v_h = path.at(s_front[common] - dims[0] / 2)
    at = np.searchsorted(ks, study[common])
    if float(np.min(np.linalg.norm(v_xy - xy[at], axis=1))) > dims[0] / 2 + dims[1] / 2 + 1.0:
        return False
    gap = ttc(
        xy[at],
        np.zeros((m, 2)),
        Footprints.discs(PED_RADIUS + 0.1, m),
        v_xy,
        np.zeros((m, 2)),
        Footprints.rectangles(dims[0], dims[1], v_h, n=m),
    )
    return bool(np.any(gap == 0.0))


def _stage_pedestrian(
    vehicle: tuple[int, FloatArray, Path],
    hist: tuple[IntArray, FloatArray, FloatArray],
    s_mid: float,
    leg: int,
    tau: float,
    rng: np.random.Generator,
    fps: float,
    k_offset: int,
    n_steps: int,
    others: list[tuple[tuple[int, FloatArray, Path], tuple[IntArray, FloatArray, FloatArray]]],
) -> tuple[StagedUser, float, float] | None:
    """A pedestrian who nearly walks into ``vehicle`` on the crosswalk of ``leg`` (module docstring).

    Returns ``(user, study time of the stop, constant-velocity TTC at the stop)`` or None when
    the geometry does not give a clean near-miss (TTC never reaches ``tau`` from above, or the
    pedestrian would touch the vehicle).
    """
    _, dims, path = vehicle
    steps, s_front, speed = hist
    length, width = float(dims[0]), float(dims[1])
    p_xy, p_head = path.at(s_mid)  # where the vehicle's path crosses the crosswalk's middle
    across = rot90(np.array([0.0, 1.0]), leg)  # the crosswalk's long axis
    u = across * (1.0 if rng.random() < 0.5 else -1.0)
    heading = np.array([np.cos(p_head), np.sin(p_head)])
    sin_angle = max(abs(float(u[0] * heading[1] - u[1] * heading[0])), 0.3)
    edge = (width / 2 + PED_RADIUS) / sin_angle  # distance along u from the centre line to the side
    w = float(rng.uniform(1.2, 1.6))
    # The pedestrian's line: through the vehicle's centre line, along the crosswalk's axis from
    # one sidewalk to the other (crosswalk ends are mid-sidewalk).
    centre_line = rot90(np.array([-(CROSSWALK[0] + CROSSWALK[1]) / 2, 0.0]), leg)
    offset = float((np.asarray(p_xy) - centre_line) @ across)  # where the vehicle crosses the line
    side = (SIDEWALK[0] + SIDEWALK[1]) / 2
    origin = centre_line + across * offset
    start_d = side + float(u @ across) * offset  # distance from the near sidewalk's middle to the crossing
    end_d = side - float(u @ across) * offset + 2.0
    # Time the vehicle's front passes the crossing; the pedestrian reaches the side then (+/- 0.3 s).
    k_front = int(np.searchsorted(s_front, s_mid))
    if k_front <= 0 or k_front >= s_front.size:
        return None
    t_contact = (steps[k_front] - k_offset) / fps + float(rng.uniform(-0.3, 0.3))
    t0 = t_contact - (start_d - edge) / w
    k0 = int(np.ceil(t0 * fps))
    if k0 < 0:
        return None
    # Vehicle states on the study clock.
    vt = (steps - k_offset) / fps
    v_xy, v_h = path.at(s_front - length / 2)
    vel = speed[:, None] * np.column_stack([np.cos(v_h), np.sin(v_h)])
    # Nominal (undeterred) pedestrian at the vehicle's steps before contact.
    sel = (vt >= k0 / fps) & (vt <= t_contact)
    if np.count_nonzero(sel) < 3:
        return None
    d_nominal = w * (vt[sel] - t0)
    q = origin - u * start_d + d_nominal[:, None] * u
    n = int(np.count_nonzero(sel))
    rect = Footprints.rectangles(length, width, v_h[sel], n=n)
    curve = ttc(q, np.tile(u * w, (n, 1)), Footprints.discs(PED_RADIUS, n), v_xy[sel], vel[sel], rect)
    below = np.flatnonzero(curve <= tau)
    if below.size == 0 or below[0] == 0 or not np.isfinite(curve[below[0] - 1]):
        return None
    i_stop = below[0]
    t_stop = float(vt[sel][i_stop])
    # The pedestrian's own clock: stop, wait until the rear has passed the line, go again.
    k_rear = int(np.searchsorted(s_front - length, s_mid + 0.5))
    if k_rear >= s_front.size:
        return None
    t_rear = (steps[k_rear] - k_offset) / fps
    t_halt = t_stop + w / PED_STOP
    t_go = max(t_rear, t_halt) + float(rng.uniform(0.3, 0.8))
    total = start_d + end_d
    d_halt = w * (t_stop - t0) + w * w / (2 * PED_STOP)
    # Cross on after the vehicle has passed; if that would touch another vehicle, step back.
    for forward in (True, False):
        rest = total - d_halt if forward else d_halt
        t_end = t_go + w / PED_GO + max(rest - w * w / (2 * PED_GO), 0.0) / w
        k1 = min(int(np.floor(t_end * fps)), n_steps - 1)
        ks = np.arange(k0, k1 + 1)
        tt = ks / fps
        sp = np.where(tt < t_stop, w, np.where(tt < t_halt, w - PED_STOP * (tt - t_stop), 0.0))
        sp = np.clip(np.where(tt >= t_go, np.minimum(w, PED_GO * (tt - t_go)), sp), 0.0, w)
        signed = np.where((tt >= t_go) & (not forward), -sp, sp)
        dist = w * (tt[0] - t0) + np.concatenate([[0.0], np.cumsum(0.5 * (signed[1:] + signed[:-1])) / fps])
        dist = np.clip(dist, 0.0, total)
        xy = origin - u * start_d + dist[:, None] * u
        if not any(_touches(o, h, ks, xy, k_offset) for o, h in others):  # the staged vehicle included
            break
    else:
        return None
    dims_p = np.array([*DIMENSIONS[PERSON], float(rng.normal(1.7, 0.08))])
    head = np.where((tt >= t_go) & (not forward), np.arctan2(-u[1], -u[0]), np.arctan2(u[1], u[0]))
    user: StagedUser = (PERSON, dims_p, ks.astype(np.int64), xy, head, sp)
    return user, t_stop, float(curve[i_stop])
