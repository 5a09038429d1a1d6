"""The harness's courteous drivers (simulation.behaviour): nobody drives through a vehicle on their path.

Two or three vehicles on the layout's real lane paths, driven by the behaviour alone (a free-road IDM under it,
no signals), 15 steps a second; the scene-level check counts the collisions left in a conflict scene's truth.
"""

from __future__ import annotations

import numpy as np

from core.classes import CLASS_INDEX
from core.measures import find_conflicts, trajectories_from_frame
from simulation.agents import idm_accel
from simulation.behaviour import CourteousDriving
from simulation.generate import conflict_scenario, scene_population, truth_frame
from simulation.layout import Path, vehicle_path

FPS = 15.0
CAR = np.array([4.5, 1.8, 1.5])


def _drive(
    vehicles: list[tuple[Path, int, str, float, float, float]], seconds: float, standing: tuple[int, ...] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """Drive ``vehicles`` ``(path, approach, move, front arc m, speed m/s, desired speed m/s)``; those in
    ``standing`` stay where they are. Returns the front arcs (T, V) m and the footprint centres (T, V, 2) m."""
    beh = CourteousDriving(walks=[], fps=FPS, k_offset=0, rng=np.random.default_rng(0))
    for i, (path, approach, move, *_) in enumerate(vehicles):
        beh.add_vehicle(i, CLASS_INDEX["car"], CAR, path, approach, move)
    s = [float(v[3]) for v in vehicles]
    v = [float(v[4]) for v in vehicles]
    arcs, centres = [], []
    active = list(range(len(vehicles)))
    for k in range(round(seconds * FPS)):
        beh.begin_step(k, k / FPS, active, s, v)
        acc = []
        for i in active:
            v_des = vehicles[i][5]
            acc.append(beh.accel(i, idm_accel(v[i], v_des, 1e9, 0.0), v_des, 1e9, 0.0, -1))
        for i, a in zip(active, acc, strict=True):
            if i in standing:
                continue
            v[i] = max(0.0, v[i] + a / FPS)
            s[i] += v[i] / FPS
        arcs.append(list(s))
        centres.append([vehicles[i][0].at(s[i] - CAR[0] / 2)[0] for i in active])
    return np.array(arcs), np.array(centres)


def test_a_vehicle_standing_across_the_path_is_waited_for() -> None:
    # A northbound car stands in the box with its middle on the eastbound inner lane's centre line (1.75, -1.75);
    # an eastbound car comes at 10 m/s from 31.75 m before that point.
    northbound, eastbound = vehicle_path(1, 0, "straight"), vehicle_path(0, 0, "straight")
    crossing_nb, crossing_eb = 70.0 - 1.75, 70.0 + 1.75  # arc lengths of the crossing point on each path
    arcs, _ = _drive(
        [
            (northbound, 1, "straight", crossing_nb + CAR[0] / 2, 0.0, 12.0),
            (eastbound, 0, "straight", 40.0, 10.0, 12.0),
        ],
        seconds=8.0,
        standing=(0,),
    )
    front = arcs[:, 1]
    assert front.max() < crossing_eb - CAR[1] / 2  # stopped short of the standing car's side
    assert front[-1] > crossing_eb - 12.0  # ... and not far short (it drove up to it)
    assert np.diff(front)[-15:].max() * FPS < 0.2  # standing, or creeping up to it, at the end (m/s)


def test_a_turner_merged_ahead_is_followed_though_it_is_not_the_lane_leader() -> None:
    # A northbound left-turner has finished its turn into the westbound inner lane at 4 m/s; a westbound through
    # car of that lane comes 25 m behind it at 12 m/s. Its lane leader (the IDM's) is none.
    turner, through = vehicle_path(1, 0, "left"), vehicle_path(2, 0, "straight")
    on_west_leg = int(np.argmax(turner.points[:, 0] < -20.0))  # the turner's path past x = -20 (west leg)
    s_turner = float(turner.s[on_west_leg])
    ahead_x = float(turner.points[on_west_leg, 0])
    s_through = 70.0 - ahead_x - 25.0  # its front 25 m behind (east of) the turner's front
    _, centres = _drive(
        [(turner, 1, "left", s_turner, 4.0, 4.0), (through, 2, "straight", s_through, 12.0, 12.0)], seconds=8.0
    )
    gap = (centres[:, 1, 0] - CAR[0] / 2) - (centres[:, 0, 0] + CAR[0] / 2)  # through's front to turner's rear, m
    assert np.all(np.abs(centres[:, :, 1] - 1.75) < 0.05)  # both in the westbound inner lane all along
    assert gap.min() > 1.0
    assert gap[-1] < 10.0  # it closed up and follows


def test_two_vehicles_about_to_cross_take_turns() -> None:
    # An eastbound and a northbound car reach the crossing point of their inner lanes within 0.2 s of each other.
    northbound, eastbound = vehicle_path(1, 0, "straight"), vehicle_path(0, 0, "straight")
    arcs, centres = _drive(
        [(eastbound, 0, "straight", 50.0, 10.0, 10.0), (northbound, 1, "straight", 46.5, 10.0, 10.0)], seconds=9.0
    )
    distance = np.linalg.norm(centres[:, 0] - centres[:, 1], axis=1)
    assert distance.min() > 2.5  # two 4.5 x 1.8 m cars crossing at right angles never touch
    assert arcs[-1, 0] > 90.0 and arcs[-1, 1] > 85.0  # both went on through


def test_a_conflict_scene_keeps_its_traffic_moving_and_few_collisions() -> None:
    # Seed 21's staged scene, 180 s after the warm-up: before the rule its truth held 22 vehicle-vehicle collisions
    # (footprints overlapping), now 5; and traffic keeps flowing (no vehicle stands half a minute in the box; the
    # longest wait there was 24 s before, 20 s now: a left-turner waiting for a gap).
    cfg = conflict_scenario(seed=21, duration_s=180.0)
    pop, _ = scene_population(cfg)
    truth = truth_frame(pop)
    overlaps = find_conflicts(trajectories_from_frame(truth)).listed("overlap")
    vehicles_only = overlaps[(overlaps["first_class"] != "person") & (overlaps["second_class"] != "person")]
    assert len(vehicles_only) <= 8
    veh = truth[truth["class"] != "person"]
    in_box = veh[(veh["x"].abs() < 10.0) & (veh["y"].abs() < 10.0)]
    longest_stand = in_box[in_box["speed"] < 0.1].groupby("track_id").size().max() / cfg.fps
    assert longest_stand < 30.0
