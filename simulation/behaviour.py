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
  passes the start of the turns, so a bus could run over a cyclist on the far side).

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
