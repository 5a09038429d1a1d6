"""Courteous drivers for the conflict scenes, with a few staged mistakes.

The plain simulation of :mod:`.agents` lets vehicles drive through pedestrians and through each
other inside the intersection (no conflict avoidance), which makes every left turn a collision.
For scenes whose *conflicts* are evaluated that is useless as background, so
:class:`CourteousDriving` adds to the IDM, step by step:

* **yielding to pedestrians**: a vehicle stops 1 m short of where its footprint would come within
  0.8 m of a pedestrian who is in, or within 1.5 s of walking into, its path over the next 30 m
  (unless it can no longer stop at 7 m/s²);
* **left-turn gap acceptance**: a left-turner waits before the first opposing lane until every
  oncoming through vehicle arrives at the crossing point later than the turner needs to clear it
  plus its *critical gap* (2.5-4 s); oncoming vehicles brake for a turner that is in their lane;
* **lane leaders followed through the intersection** (the plain IDM forgets the leader once it
  passes the start of the turns, so a bus could run over a cyclist on the far side);
* **a path that someone occupies**: a vehicle brakes for any other vehicle on its own path over
  the next 40 m — one moving along it (a left-turner that merged into its lane ahead of it) as a
  leader, one crossing it (a cross-street vehicle still clearing the intersection when the green
  starts) where its footprint reaches in, now or within 1-2 s at its speed, when that one reaches
  the crossing point of their centre lines first. One that has stood blocked for
  :data:`GIVE_UP_BLOCKED_S` goes on (three vehicles waiting on each other in a ring would
  otherwise never move). A left-turner and the oncoming through traffic keep the gap-acceptance
  rules above, so an aggressive turner still makes the oncoming driver brake. Without this rule
  (before session 14) the truth of the conflict scenes held a collision every 6-12 s (seed 3: 30
  in 180 s), as the lane leader is only the vehicle that entered the same lane before, and the
  tracks of two vehicles driven through each other were scored as false alarms and id swaps.

Staged mistakes (the near-misses of :mod:`.staging`), chosen per vehicle by the staging's own
random generator and logged as :class:`StagedEvent`:

* **late braker** (rear-end): the driver ignores the vehicle ahead until the constant-velocity
  TTC to it (bumper gap / closing speed) falls to ``tau``, then brakes at
  ``max(dv / tau, dv² / (2 (gap - 1 m)))`` (≤ 8 m/s²), which keeps the TTC from falling much
  further;
* **aggressive turner** (crossing): a left-turner whose critical gap is 0.2-1.2 s, so that the
  oncoming vehicle has to brake for it.

All positions are plan metres, speeds m/s, arc lengths metres along a :class:`~.layout.Path`
(the front bumper's, as in :func:`~.agents.simulate_vehicles`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np
import numpy.typing as npt

from .agents import idm_accel
from .layout import CROSSWALK, ENTRY, ROAD_HALF, Path, rot90, vehicle_path
from .pedestrians import Walk

FloatArray = npt.NDArray[np.float64]

#: A vehicle stops this far (m) before a crosswalk it yields at.
STOP_BEFORE_M = 1.0
#: Hardest braking (m/s²) a driver uses to yield; beyond it the driver goes on.
MAX_YIELD_BRAKE = 7.0
#: Clearance (m) kept ahead of and behind a crossing point in the gap-acceptance rules.
CLEAR_M = 2.5
#: How far ahead (m) a driver watches its own path for vehicles standing or moving on it.
PATH_LOOKAHEAD_M = 40.0
#: Lateral clearance (m) beyond the half-widths at which another footprint is on the path.
PATH_CLEARANCE_M = 0.3
#: Seconds a vehicle stands blocked by the occupied-path rule before its driver goes on anyway.
GIVE_UP_BLOCKED_S = 8.0
#: Seconds ahead (s) at which a crossing vehicle's footprint, moved on along its path at its speed, counts as on
#: another's path too: a driver sees a car about to cross, not only one already across.
PATH_FORESIGHT_S = (1.0, 2.0)


@dataclass(frozen=True)
class StagedEvent:
    """A staged near-miss as designed (before the truth's conflict analysis).

    Attributes:
        kind: ``"pedestrian"``, ``"rear_end"`` or ``"crossing"``.
        first: ``("vehicle" | "pedestrian" | "staged", index)`` of one party (the one who made
            the mistake or evades); ``second`` the other.
        t: study time (s) of the decisive moment (evasive action or accepted gap).
        design_s: the designed value: the constant-velocity TTC at the evasive action
            (pedestrian, rear-end) or the accepted gap margin (crossing), seconds.
    """

    kind: str
    first: tuple[str, int]
    second: tuple[str, int]
    t: float
    design_s: float


def crosswalk_intervals(path: Path, margin_m: float = 0.5) -> list[tuple[float, float, int]]:
    """``(s_in, s_out, leg)`` arc-length intervals where ``path`` crosses a crosswalk band
    (grown by ``margin_m`` along the road), in path order."""
    out: list[tuple[float, float, int]] = []
    for leg in range(4):
        local = rot90(path.points, -leg)  # leg 0's frame: crosswalk at x in [-13.5, -10.5]
        inside = (
            (local[:, 0] >= -CROSSWALK[1] - margin_m)
            & (local[:, 0] <= -CROSSWALK[0] + margin_m)
            & (np.abs(local[:, 1]) <= ROAD_HALF + 0.5)
        )
        idx = np.flatnonzero(inside)
        if idx.size == 0:
            continue
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        out += [(float(path.s[r[0]]), float(path.s[r[-1]]), leg) for r in runs]
    return sorted(out)


@cache
def _crossing(turn: Path, other: Path) -> tuple[float, float] | None:
    """Arc lengths ``(on turn, on other)`` where the two centre lines cross (None if they do not)."""
    d = np.linalg.norm(turn.points[:, None, :] - other.points[None, ::2, :], axis=2)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    if d[i, j] > 0.4:
        return None
    return float(turn.s[i]), float(other.s[2 * j])


@cache
def _wait_point(turn: Path, approach: int) -> float:
    """Arc length (front bumper) where a left-turner from ``approach`` waits for a gap: before the
    first oncoming lane it crosses."""
    crossings = [c[0] for lane in (0, 1) if (c := _crossing(turn, vehicle_path((approach + 2) % 4, lane, "straight")))]
    return min(crossings) - CLEAR_M - 0.5 if crossings else float("inf")


@dataclass
class _Vehicle:
    cls: int
    length: float
    width: float
    path: Path
    approach: int
    move: str
    crosswalks: list[tuple[float, float, int]]
    gap_s: float = 3.0
    aggressive: bool = False
    committed: bool = False
    late_tau: float | None = None
    late_state: str = "off"  # off -> distracted -> braking -> done
    blocked_s: float = 0.0  # seconds standing with the occupied-path rule holding it
    given_up_on: int = -1  # the vehicle it stopped waiting for (GIVE_UP_BLOCKED_S), while that one is in its way


@dataclass
class CourteousDriving:
    """The behaviour of :mod:`.behaviour`'s docstring (implements :class:`~.agents.VehicleBehaviour`).

    Args:
        walks: every pedestrian's ``(steps, xy (k, 2), heading (k,), speed (k,))`` (study steps).
        fps: simulation rate; k_offset: vehicle step ``k`` is study step ``k - k_offset``.
        rng: draws of the staged mistakes and critical gaps (not the scene's main generator).
        late_braker_share: share of cars, trucks and buses that are late brakers.
        aggressive_turn_share: share of left-turners with a too short critical gap.
        rear_end_tau: (low, high) of the late brakers' trigger TTC, seconds.
    """

    walks: list[Walk]
    fps: float
    k_offset: int
    rng: np.random.Generator
    late_braker_share: float = 0.0
    aggressive_turn_share: float = 0.0
    rear_end_tau: tuple[float, float] = (0.8, 1.8)
    events: list[StagedEvent] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.walks:
            step = np.concatenate([w[0] for w in self.walks])
            xy = np.vstack([w[1] for w in self.walks])
            vel = np.vstack([w[3][:, None] * np.column_stack([np.cos(w[2]), np.sin(w[2])]) for w in self.walks])
        else:
            step, xy, vel = np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2))
        order = np.argsort(step, kind="stable")
        self._ped_step, self._ped_xy, self._ped_vel = step[order], xy[order], vel[order]
        self._veh: list[_Vehicle] = []
        self._k = 0
        self._t = 0.0
        self._active: list[int] = []
        self._s: list[float] = []
        self._v: list[float] = []
        self._peds = (np.zeros((0, 2)), np.zeros((0, 2)))
        # Per pair (A, A) of active vehicles (row: the driver, column: the other), from begin_step: the gap (m)
        # along the driver's path to the other (inf: not on it), whether the other moves along that path, whether
        # it is on it now (else only within the foresight), and its speed along the path (m/s).
        self._occupancy = (np.zeros((0, 0)), np.zeros((0, 0), bool), np.zeros((0, 0), bool), np.zeros((0, 0)))

    # -- VehicleBehaviour -------------------------------------------------------------------
    def add_vehicle(self, index: int, cls: int, dims: FloatArray, path: Path, approach: int, move: str) -> None:
        """Register vehicle ``index``; draws its critical gap and whether it makes a staged mistake."""
        veh = _Vehicle(cls, float(dims[0]), float(dims[1]), path, approach, move, crosswalk_intervals(path))
        veh.gap_s = float(self.rng.uniform(2.5, 4.0))
        if move == "left" and self.rng.random() < self.aggressive_turn_share:
            veh.aggressive, veh.gap_s = True, float(self.rng.uniform(0.2, 1.2))
        if self.rng.random() < self.late_braker_share and dims[0] > 3.0:  # not cyclists or motorcycles
            veh.late_tau, veh.late_state = float(self.rng.uniform(*self.rear_end_tau)), "distracted"
        self._veh.append(veh)

    def begin_step(self, k: int, t: float, active: list[int], s: list[float], v: list[float]) -> None:
        """Remember the step's vehicle states and select the pedestrians present."""
        self._k, self._t, self._active, self._s, self._v = k, t, active, s, v
        study = k - self.k_offset
        a, b = np.searchsorted(self._ped_step, [study, study + 1])
        self._peds = (self._ped_xy[a:b], self._ped_vel[a:b])
        self._occupancy = self._path_occupancy(active, s, v)

    def accel(self, i: int, a_idm: float, v_des: float, gap: float, dv: float, leader: int) -> float:
        """Acceleration of vehicle ``i`` (see the module docstring)."""
        veh, s, v = self._veh[i], self._s[i], self._v[i]
        a = a_idm
        if leader >= 0:
            lead_gap = self._lane_leader_gap(veh, s, leader)
            if lead_gap is not None and lead_gap < gap:  # the plain IDM had stopped following
                a = min(a, idm_accel(v, v_des, lead_gap, v - self._v[leader]))
        if veh.late_state in ("distracted", "braking"):
            late = self._late_braking(i, veh, s, v, v_des, leader)
            if late is not None:
                return late
        for obstacle in (
            self._pedestrian_obstacle(veh, s, v),
            self._turn_obstacle(i, veh, s, v),
            self._oncoming_turner(i, veh, s),
        ):
            if obstacle is not None:
                a = min(a, idm_accel(v, v_des, obstacle, v))
        occupied = self._occupied_path(i, leader, veh, s, v)
        if occupied is not None:
            a = min(a, idm_accel(v, v_des, occupied[0], v - occupied[1]))
        return a

    # -- rules ------------------------------------------------------------------------------
    def _lane_leader_gap(self, veh: _Vehicle, s: float, leader: int) -> float | None:
        """Bumper gap (m) to the lane leader while any part of it is still in this vehicle's
        path ahead (a leader that turns off, or waits to turn, inside the intersection), else None."""
        lead = self._veh[leader]
        if lead.path is veh.path:
            return self._s[leader] - lead.length - s
        rear, _ = lead.path.at(self._s[leader] - lead.length)
        ahead = (veh.path.s >= s) & (veh.path.s <= s + 40.0)
        if not ahead.any():
            return None
        d = np.linalg.norm(veh.path.points[ahead] - rear, axis=1)
        j = int(np.argmin(d))
        if d[j] > (veh.width + lead.width) / 2 + 0.3:
            return None
        return float(veh.path.s[ahead][j]) - s

    def _occupied_path(self, i: int, leader: int, veh: _Vehicle, s: float, v: float) -> tuple[float, float] | None:
        """``(gap m, speed m/s along this path)`` of the nearest vehicle other than the lane leader (which the IDM
        and :meth:`_lane_leader_gap` follow) that this vehicle must brake for (the module docstring's rule), else
        None: one moving along its path ahead (its rear bumper), or one crossing it where its footprint reaches in
        — now, or (before this vehicle's stop line only: one in the intersection clears it) within
        :data:`PATH_FORESIGHT_S` at its speed when that one reaches the crossing point first."""
        if s < veh.path.stop_s - PATH_LOOKAHEAD_M or not self._active:
            return None  # queued far up the approach: only the lane leader matters
        me = self._active.index(i)
        all_gaps, following, blocking, along = self._occupancy
        gaps = all_gaps[me].copy()
        if leader >= 0 and leader in self._active:
            gaps[self._active.index(leader)] = np.inf
        for n in np.argsort(gaps):
            if not np.isfinite(gaps[n]):
                break
            o = self._active[int(n)]
            other = self._veh[o]
            if o == veh.given_up_on:
                continue
            if self._conflicts_with(veh, other) or self._conflicts_with(other, veh):
                continue  # a left-turner and the oncoming through traffic: the gap-acceptance rules' pair
            # One whose footprint is on this path now is waited for, unless this one is on its path too (two in
            # each other's way): then, as for one only about to cross, the first to the crossing point goes.
            mutual = blocking[me, n] and np.isfinite(all_gaps[n, me]) and blocking[n, me]
            if not following[me, n] and (mutual or not blocking[me, n]) and self._goes_first(i, veh, s, v, o):
                continue
            # Standing counts (at a red light too). A driver who stood GIVE_UP_BLOCKED_S goes on past that one
            # vehicle until it is off the path (a ring of vehicles waiting on each other would never move).
            veh.blocked_s = veh.blocked_s + 1.0 / self.fps if v < 0.1 else 0.0
            if veh.blocked_s > GIVE_UP_BLOCKED_S:
                veh.given_up_on, veh.blocked_s = o, 0.0
                continue
            return float(gaps[n]), float(along[me, n])
        veh.blocked_s = 0.0
        if veh.given_up_on >= 0 and (
            veh.given_up_on not in self._active or not np.isfinite(gaps[self._active.index(veh.given_up_on)])
        ):
            veh.given_up_on = -1
        return None

    def _path_occupancy(
        self,
        active: list[int],
        s: list[float],
        v: list[float],
    ) -> tuple[FloatArray, npt.NDArray[np.bool_], npt.NDArray[np.bool_], FloatArray]:
        """Every active vehicle's path ahead against every other's footprint, in one array pass per step (see
        ``_occupancy`` in ``__post_init__``; ``active`` the vehicles, ``s, v`` every vehicle's front arc, m, and
        speed, m/s). A footprint is its front, middle and rear points, now and moved on along its path at its speed
        for each of :data:`PATH_FORESIGHT_S`; its heading the middle's. On a path = within the half-widths plus
        :data:`PATH_CLEARANCE_M` of its samples (1 m apart) over the next :data:`PATH_LOOKAHEAD_M`. One moving along
        the path (within 30 degrees of it) has its rear bumper as the gap, as the lane leader; one crossing it the
        first sample it reaches, now or within the foresight (the foresight only before the driver's stop line:
        in the intersection a driver clears it, and never for one moving along, whose moved-on footprint — the car
        behind — would lie ahead)."""
        n = len(active)
        if n == 0:
            return np.zeros((0, 0)), np.zeros((0, 0), bool), np.zeros((0, 0), bool), np.zeros((0, 0))
        m = int(PATH_LOOKAHEAD_M) + 1
        pts = np.full((n, m, 2), 1e6)
        arc = np.full((n, m), np.inf)
        path_heading = np.zeros((n, m))
        bodies = np.zeros((n, 1 + len(PATH_FORESIGHT_S), 3, 2))  # (A, now + F, front / middle / rear, xy)
        heading = np.zeros(n)
        along_body = np.array([0.0, 0.5, 1.0])
        for r, o in enumerate(active):
            path = self._veh[o].path
            arcs = s[o] + v[o] * np.array([0.0, *PATH_FORESIGHT_S])[:, None] - along_body * self._veh[o].length
            bodies[r], hd = path.at(arcs)
            heading[r] = hd[0, 1]
            lo, hi = np.searchsorted(path.s, [s[o], s[o] + PATH_LOOKAHEAD_M])
            k = min(len(range(lo, hi, 4)), m)
            pts[r, :k] = path.points[lo:hi:4][:k]
            arc[r, :k] = path.s[lo:hi:4][:k] - s[o]
            path_heading[r, :k] = path.heading[lo:hi:4][:k]
        width = np.array([self._veh[o].width for o in active])
        reach = (width[:, None] + width[None, :]) / 2 + PATH_CLEARANCE_M  # (A, A)
        # Only the pairs whose boxes meet (the driver's samples grown by the reach, the other's points now and
        # later) can touch: a few per driver, so the distances are taken on those pairs alone.
        finite = np.isfinite(arc)
        lo_pts = np.where(finite[..., None], pts, np.inf).min(axis=1)  # (A, 2)
        hi_pts = np.where(finite[..., None], pts, -np.inf).max(axis=1)
        flat = bodies.reshape(n, -1, 2)
        lo_body, hi_body = flat.min(axis=1), flat.max(axis=1)
        meet = np.all(
            (lo_body[None, :, :] <= hi_pts[:, None, :] + reach[..., None])
            & (hi_body[None, :, :] >= lo_pts[:, None, :] - reach[..., None]),
            axis=2,
        )
        np.fill_diagonal(meet, False)
        di, oi = np.nonzero(meet)  # (K,) pairs
        diff = bodies[oi][:, :, :, None, :] - pts[di][:, None, None, :, :]
        d2 = diff[..., 0] ** 2 + diff[..., 1] ** 2  # (K, 1 + F, 3 points, M samples)
        reach2 = (reach[di, oi] ** 2)[:, None, None]
        hit = d2.min(axis=2) <= reach2  # (K, 1 + F, M)
        idx_k = np.argmax(hit, axis=2)
        first_k = np.where(hit.any(axis=2), np.take_along_axis(arc[di], idx_k, axis=1), np.inf)
        nearest_k = np.argmin(d2[:, 0, 2], axis=1)  # the rear point's nearest sample
        rear_d2 = d2[np.arange(di.size), 0, 2, nearest_k]
        f = len(PATH_FORESIGHT_S)
        first = np.full((n, n, 1 + f), np.inf)
        idx = np.zeros((n, n, 1 + f), np.int64)
        rear = np.full((n, n), np.inf)
        first[di, oi], idx[di, oi] = first_k, idx_k
        rear[di, oi] = np.where(rear_d2 <= reach2[:, 0, 0], arc[di, nearest_k], np.inf)
        before_stop = np.array([s[o] < self._veh[o].path.stop_s for o in active])
        later_first = np.where(before_stop[:, None, None], first[:, :, 1:], np.inf)
        f_best = np.argmin(later_first, axis=2)
        ahead = np.take_along_axis(later_first, f_best[..., None], axis=2)[..., 0]
        idx_later = np.take_along_axis(idx[:, :, 1:], f_best[..., None], axis=2)[..., 0]
        cos_now = np.cos(heading[None, :] - path_heading[np.arange(n)[:, None], idx[:, :, 0]])
        cos_later = np.cos(heading[None, :] - path_heading[np.arange(n)[:, None], idx_later])
        parallel = np.cos(np.radians(30.0))
        now = first[:, :, 0]
        following = (cos_now > parallel) & np.isfinite(now)
        crossing_now = np.where(cos_now <= parallel, now, np.inf)
        crossing = np.minimum(crossing_now, np.where(cos_later <= parallel, ahead, np.inf))
        gaps = np.where(following, np.where(np.isfinite(rear), rear, now), crossing)
        cos_rel = np.where(following | (crossing == crossing_now), cos_now, cos_later)
        gaps[gaps < 0.5] = np.inf  # beside or under the driver's own front: nothing a driver can brake for
        np.fill_diagonal(gaps, np.inf)
        along = np.array([v[o] for o in active])[None, :] * cos_rel
        return gaps, following, np.isfinite(crossing_now), along

    def _goes_first(self, i: int, veh: _Vehicle, s: float, v: float, o: int) -> bool:
        """Whether vehicle ``i`` (front at ``s``, speed ``v``) goes before ``o``, which is about to cross its path
        (or, each on the other's path already, is in its way as it is in ``o``'s): the first to reach the point where
        their centre lines cross goes (a front past that point is first; the lower index on a tie): of two
        vehicles both short of that point exactly one goes first."""
        c = _crossing(veh.path, self._veh[o].path)
        if c is None:
            return True
        at_mine, at_theirs = c[0] - s, c[1] - self._s[o]
        if at_mine < 0.0:
            return True
        if at_theirs < 0.0:
            return False
        return (at_mine / max(v, 1.0), i) < (at_theirs / max(self._v[o], 1.0), o)

    def _late_braking(self, i: int, veh: _Vehicle, s: float, v: float, v_des: float, leader: int) -> float | None:
        """The late braker's acceleration, or None when it drives normally."""
        tau = veh.late_tau or 0.0
        if leader < 0 or s > veh.path.stop_s or s < ENTRY - 45.0:
            if s > veh.path.stop_s:
                veh.late_state = "done"  # no trigger before the stop line: the mistake did not happen
            return None
        gap = self._s[leader] - self._veh[leader].length - s
        closing = v - self._v[leader]
        ttc_now = gap / closing if closing > 0.3 else np.inf
        if veh.late_state == "distracted":
            if ttc_now > tau:
                return idm_accel(v, v_des, 1e9, 0.0)  # eyes off the road: free-road acceleration
            if ttc_now < tau - 0.3 or gap < 3.0:
                veh.late_state = "done"  # already too close when it started: not a designed event
                return None
            veh.late_state = "braking"
            self.events.append(StagedEvent("rear_end", ("vehicle", i), ("vehicle", leader), self._t, float(ttc_now)))
        if closing <= 0.2:
            veh.late_state = "done"
            return None
        # Hard enough that the TTC stops falling (dv / tau) and that it stops 1 m short, and
        # never softer than the IDM (the leader may be braking too).
        need = max(closing / tau, closing**2 / (2.0 * max(gap - 1.0, 0.3)))
        return min(-min(need, 8.0), idm_accel(v, v_des, gap, closing))

    def _pedestrian_obstacle(self, veh: _Vehicle, s: float, v: float) -> float | None:
        """Gap (m) to a stopping point 1 m before the first pedestrian in, or within 1.5 s of
        walking into, the strip this vehicle's footprint will sweep over the next 30 m (on a
        crosswalk or anywhere else: groups rounding a corner reach into the road), else None."""
        xy, vel = self._peds
        if xy.shape[0] == 0:
            return None
        ahead = (veh.path.s >= s) & (veh.path.s <= s + 30.0)
        pts, arc = veh.path.points[ahead][::4], veh.path.s[ahead][::4]
        if pts.shape[0] == 0:
            return None
        reach = veh.width / 2 + 0.8
        lo, hi = pts.min(axis=0) - reach - 2.5, pts.max(axis=0) + reach + 2.5
        near = np.all((xy >= lo) & (xy <= hi), axis=1)
        if not near.any():
            return None
        best = np.inf
        for q in (xy[near], xy[near] + 1.5 * vel[near]):
            d = np.linalg.norm(q[:, None, :] - pts[None, :, :], axis=2)
            hit = d <= reach
            if hit.any():
                first = int(np.argmax(hit.any(axis=0)))  # the first path sample in reach of someone
                best = min(best, float(arc[first]) - s)
        if not np.isfinite(best):
            return None
        if best <= 0.0 or v * v > 2.0 * MAX_YIELD_BRAKE * best:
            return None  # already there, or too late to stop: drives on
        # Waiting at the stop line, a crosswalk is less than STOP_BEFORE_M ahead: stay put.
        return max(best - STOP_BEFORE_M, 0.1)

    def _conflicts_with(self, turn: _Vehicle, other: _Vehicle) -> tuple[float, float] | None:
        if turn.move != "left" or other.move != "straight" or other.approach != (turn.approach + 2) % 4:
            return None
        return _crossing(turn.path, other.path)

    def _turn_obstacle(self, i: int, veh: _Vehicle, s: float, v: float) -> float | None:
        """A left-turner's gap (m) to its waiting point while the gap is not accepted, else None."""
        if veh.move != "left" or veh.committed:
            return None
        wait_at = _wait_point(veh.path, veh.approach)
        if s < wait_at - 40.0:
            return None
        worst, partner = np.inf, -1
        for o in self._active:
            other = self._veh[o]
            c = self._conflicts_with(veh, other)
            if c is None:
                continue
            s_turn, s_other = c
            if self._s[o] - other.length > s_other + CLEAR_M:
                continue  # already through the crossing point
            arrive = (s_other - CLEAR_M - self._s[o]) / max(self._v[o], 0.5)
            dist = s_turn + CLEAR_M + veh.length - s
            clear = (-v + np.sqrt(v * v + 3.0 * max(dist, 0.0))) / 1.5  # accelerating at 1.5 m/s²
            margin = arrive - clear if self._s[o] < s_other - CLEAR_M else -np.inf
            if margin < worst:
                worst, partner = margin, o
        if worst > veh.gap_s:
            if s >= wait_at - 0.5 or v > 1.0:
                veh.committed = s >= wait_at - 0.5
                if veh.committed and veh.aggressive and partner >= 0 and worst < 2.5:
                    self.events.append(
                        StagedEvent("crossing", ("vehicle", i), ("vehicle", partner), self._t, float(worst))
                    )
            return None
        return max(wait_at - s, 0.0)

    def _oncoming_turner(self, i: int, veh: _Vehicle, s: float) -> float | None:
        """A through vehicle's gap (m) to a committed left-turner still in its lane, else None."""
        if veh.move != "straight":
            return None
        best: float | None = None
        for o in self._active:
            turner = self._veh[o]
            if not turner.committed:
                continue
            c = self._conflicts_with(turner, veh)
            if c is None:
                continue
            s_turn, s_mine = c
            if self._s[o] - turner.length > s_turn + turner.width:
                continue  # cleared my lane
            gap = s_mine - turner.width / 2 - CLEAR_M - s
            if gap >= -1.0 and (best is None or gap < best):
                best = max(gap, 0.1)
        return best
