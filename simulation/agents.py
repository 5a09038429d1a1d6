"""Road users of a ground-truth scene: vehicles that queue at the signal and turn, pedestrians
who walk the sidewalks, wait at the kerb and cross.

Vehicles follow the Intelligent Driver Model along their lane's path (a leader in the same
lane, a virtual stopped leader at the stop line when the signal says stop); cyclists are slow
vehicles in the kerb lane. Pedestrians walk at their own speed along a route of sidewalk and
crosswalk segments and wait at the kerb until the walk signal of their crosswalk; they are
simulated in :mod:`.pedestrians`. :func:`simulate` runs both and gathers them in a :class:`Population`.

Everything is driven by one ``numpy.random.Generator``, so a seed fixes the scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Protocol

import numpy as np
import numpy.typing as npt

from core.classes import CLASS_INDEX, DIMENSIONS, HEIGHTS, PERSON

from .layout import Path, signal_stop, vehicle_path
from .pedestrians import Walk, separate_pedestrians, simulate_pedestrians

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Vehicle class mix (cyclists are added separately).
VEHICLE_MIX = {"car": 0.84, "truck": 0.06, "bus": 0.05, "motorcycle": 0.05}


@dataclass(frozen=True, eq=False)
class Population:
    """True states of all road users on the simulation clock (``step / fps`` seconds).

    Per road user (U rows): ``cls`` (U,) class index, ``dims`` (U, 3) length, width, height in
    metres (a pedestrian's length and width are the 0.5 m disc; height is the stature).

    Per state (S rows, sorted by user then step): ``user``, ``step`` (S,) int64; ``xy`` (S, 2)
    plan metres of the footprint centre (the ground point between the feet for a pedestrian);
    ``heading`` (S,) radians, 0 = east, counter-clockwise; ``speed`` (S,) m/s.
    """

    fps: float
    cls: IntArray
    dims: FloatArray
    user: IntArray
    step: IntArray
    xy: FloatArray
    heading: FloatArray
    speed: FloatArray

    @property
    def n_users(self) -> int:
        """Number of road users (U)."""
        return int(self.cls.shape[0])


@cache
def lane_paths() -> dict[tuple[int, int, str], Path]:
    """Every vehicle path of the layout by (approach index, lane, move): the lanes the traffic drives, and the
    true movements the counts evaluation scores against."""
    out = {}
    for approach in range(4):
        for lane, moves in ((0, ("straight", "left")), (1, ("straight", "right"))):
            for move in moves:
                out[(approach, lane, move)] = vehicle_path(approach, lane, move)
    return out


def _vehicle_dims(rng: np.random.Generator, cls: int) -> FloatArray:
    base = np.array([*DIMENSIONS[cls], HEIGHTS[cls]])
    return base * (1.0 + rng.normal(0.0, 0.06, 3).clip(-0.15, 0.15))


class VehicleBehaviour(Protocol):
    """Optional driver behaviour on top of the IDM (see :mod:`.behaviour`): yielding, gap
    acceptance, staged late braking. Called by :func:`simulate_vehicles`."""

    def add_vehicle(self, index: int, cls: int, dims: FloatArray, path: Path, approach: int, move: str) -> None:
        """A vehicle entered (indices count up from 0 in order of entry)."""

    def begin_step(self, k: int, t: float, active: list[int], s: list[float], v: list[float]) -> None:
        """Step ``k`` (time ``t``) starts; ``s``, ``v`` are every vehicle's front arc length and speed."""

    def accel(self, i: int, a_idm: float, v_des: float, gap: float, dv: float, leader: int) -> float:
        """Vehicle ``i``'s acceleration (m/s²) given the plain IDM's ``a_idm``, its desired speed,
        the IDM's ``gap, dv`` (leader or stop line) and its lane leader (-1: none)."""


StagedUser = tuple[int, FloatArray, IntArray, FloatArray, FloatArray, FloatArray]


class Staging(Protocol):
    """Driver behaviour and staged road users for :func:`simulate` (see :mod:`.staging`)."""

    def behaviour(self, walks: list[Walk], fps: float, k_offset: int) -> VehicleBehaviour:
        """The behaviour of the vehicles, given the pedestrians' walks (steps on the study clock;
        the vehicle simulation's step ``k`` is study step ``k - k_offset``)."""

    def staged_users(
        self,
        vehicles: list[tuple[int, FloatArray, Path]],
        history: list[tuple[IntArray, FloatArray, FloatArray]],
        walks: list[Walk],
        fps: float,
        k_offset: int,
        n_steps: int,
    ) -> list[StagedUser]:
        """Road users added after the simulation: ``(class, dims (3,), study steps (k,), xy (k, 2),
        heading (k,), speed (k,))`` each."""

    def set_user_ids(self, ids: dict[tuple[str, int], int]) -> None:
        """Population user ids of ``("vehicle" | "pedestrian" | "staged", index)``."""


def idm_accel(v: float, v_des: float, gap: float, dv: float) -> float:
    """Intelligent Driver Model acceleration (m/s², at least -8) at speed ``v`` towards ``v_des``
    with a gap (m) to an obstacle closing at ``dv`` (m/s)."""
    s_star = 2.0 + v * 1.2 + v * dv / (2 * np.sqrt(1.5 * 2.0))
    a = 1.5 * (1 - (v / max(v_des, 0.1)) ** 4 - (max(s_star, 0.0) / max(gap, 0.1)) ** 2)
    return float(max(a, -8.0))


def simulate_vehicles(
    rng: np.random.Generator,
    *,
    t_start: float,
    t_end: float,
    fps: float,
    rate_per_lane: float,
    cyclist_share: float,
    behaviour: VehicleBehaviour | None = None,
) -> tuple[list[tuple[int, FloatArray, Path]], list[tuple[IntArray, FloatArray, FloatArray]]]:
    """IDM simulation of all approaches.

    ``behaviour`` (optional) adjusts each vehicle's acceleration every step (yielding to
    pedestrians and to oncoming traffic, staged late braking); without it, vehicles only follow
    their lane leader and stop at red, and drive through each other in the intersection.

    Returns ``(vehicles, history)``: per vehicle ``(class index, dims (3,), path)`` and per
    vehicle ``(steps (k,), arc length of the front bumper (k,), speed (k,))``.
    """
    dt = 1.0 / fps
    n_steps = round((t_end - t_start) * fps)
    lanes = [(a, ln) for a in range(4) for ln in (0, 1)]
    # Poisson arrivals per lane, queued at the entry until there is room.
    arrivals: dict[tuple[int, int], list[float]] = {}
    for lane in lanes:
        n = rng.poisson(rate_per_lane * (t_end - t_start))
        arrivals[lane] = sorted(rng.uniform(t_start, t_end, n).tolist())
    traffic = _Traffic(lane_paths(), behaviour)
    for k in range(n_steps):
        t = t_start + k * dt
        for lane in lanes:
            if traffic.has_room(lane, arrivals[lane], t):
                arrivals[lane].pop(0)
                traffic.enter(rng, lane, cyclist_share)
        traffic.step(k, t, dt)
    history = [
        (np.array(a, np.int64), np.array(b), np.array(c))
        for a, b, c in zip(traffic.hist_steps, traffic.hist_s, traffic.hist_v, strict=True)
    ]
    return traffic.vehicles, history


class _Traffic:
    """The vehicles of :func:`simulate_vehicles` so far, and their state at the current step.

    Attributes:
        paths: the lane paths, by ``(approach, lane, move)``.
        behaviour: the optional driver behaviour.
        vehicles: per vehicle ``(class index, dims (3,) m, path)``, in order of entry.
        info: per vehicle ``(path, length m, desired speed m/s, approach)``.
        leader: per vehicle, the vehicle that entered its lane before it (-1: none).
        s_now, v_now: per vehicle, the arc length of its front bumper (m) and its speed (m/s) now.
        hist_steps, hist_s, hist_v: per vehicle, the steps it was on the road and its s (m), v (m/s) then.
        active: the vehicles on the road.
        last_in_lane: per entry lane ``(approach, lane)``, the vehicle that entered it last.
    """

    def __init__(self, paths: dict[tuple[int, int, str], Path], behaviour: VehicleBehaviour | None) -> None:
        self.paths = paths
        self.behaviour = behaviour
        self.vehicles: list[tuple[int, FloatArray, Path]] = []
        self.info: list[tuple[Path, float, float, int]] = []
        self.leader: list[int] = []
        self.s_now: list[float] = []
        self.v_now: list[float] = []
        self.hist_steps: list[list[int]] = []
        self.hist_s: list[list[float]] = []
        self.hist_v: list[list[float]] = []
        self.active: list[int] = []
        self.last_in_lane: dict[tuple[int, int], int] = {}

    def has_room(self, lane: tuple[int, int], queue: list[float], t: float) -> bool:
        """Whether the next vehicle queued at ``lane``'s entry (arrival times ``queue``, s) may enter at
        ``t`` (s): it has arrived, and the lane's last vehicle is 12 m in."""
        if not queue or queue[0] > t:
            return False
        prev = self.last_in_lane.get(lane)
        return not (prev is not None and prev in self.active and self.s_now[prev] - self.info[prev][1] < 12.0)

    def enter(self, rng: np.random.Generator, lane: tuple[int, int], cyclist_share: float) -> None:
        """A new vehicle enters ``lane``: a cyclist (kerb lane, share ``cyclist_share``) going straight at
        4-6 m/s, or a vehicle of :data:`VEHICLE_MIX` turning (30 %) or going straight at 10-14 m/s; it starts
        no faster than 2 m/s above the vehicle ahead in its lane."""
        approach, ln = lane
        if ln == 1 and rng.random() < cyclist_share:
            cls, move, v0 = CLASS_INDEX["bicycle"], "straight", float(rng.uniform(4.0, 6.0))
        else:
            names = list(VEHICLE_MIX)
            cls = CLASS_INDEX[str(rng.choice(names, p=list(VEHICLE_MIX.values())))]
            turn = "left" if ln == 0 else "right"
            move = turn if rng.random() < 0.3 else "straight"
            v0 = float(rng.uniform(10.0, 14.0))
        dims = _vehicle_dims(rng, cls)
        idx = len(self.vehicles)
        path = self.paths[(approach, ln, move)]
        self.vehicles.append((cls, dims, path))
        if self.behaviour is not None:
            self.behaviour.add_vehicle(idx, cls, dims, path, approach, move)
        self.info.append((path, float(dims[0]), v0, approach))
        prev = self.last_in_lane.get(lane)
        self.leader.append(prev if prev is not None else -1)
        self.last_in_lane[lane] = idx
        v_start = v0 if prev is None or prev not in self.active else min(v0, self.v_now[prev] + 2.0)
        self.s_now.append(0.0)
        self.v_now.append(v_start)
        self.hist_steps.append([])
        self.hist_s.append([])
        self.hist_v.append([])
        self.active.append(idx)

    def step(self, k: int, t: float, dt: float) -> None:
        """Step ``k`` at time ``t`` (s): every vehicle on the road accelerates for ``dt`` (s) and moves; those
        past the end of their path leave."""
        stop_now = [bool(signal_stop(a, t)) for a in range(4)]
        if self.behaviour is not None:
            self.behaviour.begin_step(k, t, self.active, self.s_now, self.v_now)
        accel = [self.accel(i, stop_now) for i in self.active]
        done = []
        for i, a in zip(list(self.active), accel, strict=True):
            path, length, _, _ = self.info[i]
            v = max(0.0, self.v_now[i] + a * dt)
            self.s_now[i] += v * dt
            self.v_now[i] = v
            self.hist_steps[i].append(k)
            self.hist_s[i].append(self.s_now[i])
            self.hist_v[i].append(v)
            if self.s_now[i] - length > path.length - 1.0:
                done.append(i)
        for i in done:
            self.active.remove(i)

    def accel(self, i: int, stop_now: list[bool]) -> float:
        """Vehicle ``i``'s acceleration (m/s²): the IDM towards its desired speed (capped by its path's
        curvature) behind its lane leader, or the stop line of an approach that must stop (``stop_now``
        per approach) if it can still stop comfortably; then the behaviour's adjustment."""
        path, _, v0, approach = self.info[i]
        s, v = self.s_now[i], self.v_now[i]
        ci = min(int(np.searchsorted(path.s, max(s, 0.0))), len(path.s) - 1)
        v_des = min(v0, float(path.curvature_speed[ci]))
        gap, dv = 1e9, 0.0
        lead = self.leader[i]
        if lead >= 0 and lead in self.active:
            lpath, llen, _, _ = self.info[lead]
            if self.s_now[lead] - llen < min(lpath.shared_s, path.shared_s) + 2.0:
                gap, dv = self.s_now[lead] - llen - s, v - self.v_now[lead]
        if stop_now[approach] and s < path.stop_s:
            dist = path.stop_s - s
            if dist > v * v / (2 * 4.0) and dist < gap:  # can still stop comfortably
                gap, dv = dist, v
        a = idm_accel(v, v_des, gap, dv)
        if self.behaviour is not None:
            a = self.behaviour.accel(i, a, v_des, gap, dv, lead if lead >= 0 and lead in self.active else -1)
        return a


def simulate(
    rng: np.random.Generator,
    *,
    duration_s: float,
    fps: float = 15.0,
    warmup_s: float = 60.0,
    vehicle_rate_per_lane: float = 0.05,
    cyclist_share: float = 0.08,
    pedestrian_rate: float = 0.25,
    group_mean: float = 1.6,
    staging: Staging | None = None,
) -> Population:
    """Simulate ``duration_s`` seconds (after a warm-up, so the scene starts populated).

    Args:
        rng: the random generator (its state fixes the scene).
        duration_s: length of the study, seconds; steps are ``0 .. duration_s * fps - 1``.
        fps: simulation rate (the common-clock grid of the truth).
        warmup_s: seconds simulated before 0 and thrown away.
        vehicle_rate_per_lane: mean vehicle arrivals per second per approach lane (8 lanes).
        cyclist_share: share of kerb-lane arrivals that are cyclists.
        pedestrian_rate: mean pedestrian arrivals per second over the whole site.
        group_mean: mean size of a group walking together (>= 1).
        staging: driver behaviour and staged road users (:class:`Staging`); None keeps the plain
            simulation (and its random draws) unchanged.
    """
    t0 = -warmup_s
    k_offset = round(-t0 * fps)
    extra: list[tuple[int, FloatArray, IntArray, FloatArray, FloatArray, FloatArray]] = []
    if staging is None:
        vehicles, vhist = simulate_vehicles(
            rng,
            t_start=t0,
            t_end=duration_s,
            fps=fps,
            rate_per_lane=vehicle_rate_per_lane,
            cyclist_share=cyclist_share,
        )
        statures, phist = simulate_pedestrians(
            rng, t_start=t0, t_end=duration_s, fps=fps, rate=pedestrian_rate, group_mean=max(group_mean, 1.0)
        )
        phist = separate_pedestrians(phist, fps)
    else:
        # Pedestrians first (they do not react to vehicles), so that drivers can yield to them.
        rng_v, rng_p = rng.spawn(2)
        statures, phist = simulate_pedestrians(
            rng_p, t_start=t0, t_end=duration_s, fps=fps, rate=pedestrian_rate, group_mean=max(group_mean, 1.0)
        )
        phist = separate_pedestrians(phist, fps)
        vehicles, vhist = simulate_vehicles(
            rng_v,
            t_start=t0,
            t_end=duration_s,
            fps=fps,
            rate_per_lane=vehicle_rate_per_lane,
            cyclist_share=cyclist_share,
            behaviour=staging.behaviour(phist, fps, k_offset),
        )
        extra = staging.staged_users(vehicles, vhist, phist, fps, k_offset, round(duration_s * fps))
    cls: list[int] = []
    dims: list[FloatArray] = []
    users: list[IntArray] = []
    steps: list[IntArray] = []
    xys: list[FloatArray] = []
    heads: list[FloatArray] = []
    speeds: list[FloatArray] = []
    n_steps = round(duration_s * fps)

    ids: dict[tuple[str, int], int] = {}

    def add(
        c: int, d: FloatArray, st: IntArray, xy: FloatArray, hd: FloatArray, sp: FloatArray, key: tuple[str, int]
    ) -> None:
        keep = (st >= 0) & (st < n_steps)
        if np.count_nonzero(keep) < 2:
            return
        ids[key] = len(cls)
        users.append(np.full(int(np.count_nonzero(keep)), len(cls), np.int64))
        cls.append(c)
        dims.append(d)
        steps.append(st[keep])
        xys.append(xy[keep])
        heads.append(hd[keep])
        speeds.append(sp[keep])

    for n, ((c, d, path), (st, s, v)) in enumerate(zip(vehicles, vhist, strict=True)):
        if st.size == 0:
            continue
        xy, hd = path.at(s - d[0] / 2)
        add(c, d, st - k_offset, xy, hd, v, ("vehicle", n))
    for n, (stature, (st, xy, hd, sp)) in enumerate(zip(statures, phist, strict=True)):
        add(PERSON, np.array([*DIMENSIONS[PERSON], stature]), st, xy, hd, sp, ("pedestrian", n))  # on the study clock
    for n, (c, d, st, xy, hd, sp) in enumerate(extra):
        add(c, d, st, xy, hd, sp, ("staged", n))
    if staging is not None:
        staging.set_user_ids(ids)
    if not cls:
        return Population(
            fps,
            np.zeros(0, np.int64),
            np.zeros((0, 3)),
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros((0, 2)),
            np.zeros(0),
            np.zeros(0),
        )
    return Population(
        fps=fps,
        cls=np.array(cls, np.int64),
        dims=np.array(dims),
        user=np.concatenate(users),
        step=np.concatenate(steps),
        xy=np.vstack(xys),
        heading=np.concatenate(heads),
        speed=np.concatenate(speeds),
    )
