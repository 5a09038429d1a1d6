"""Vehicle headings with speed-dependent trust, box axes of vehicles that never moved, duplicate tracks."""

from __future__ import annotations

import numpy as np
import pytest

from core.classes import CLASS_INDEX, PERSON
from core.tracking.duplicates import duplicate_tracks
from core.tracking.heading import axis_to_motion, smooth_headings

CAR = CLASS_INDEX["car"]
RATE = 15.0


def _angle_deg(a: np.ndarray, b: float) -> np.ndarray:
    return np.abs(np.degrees(np.angle(np.exp(1j * (a - np.radians(b))))))


def _noise(n: int, sigma: float, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, sigma, (n, 2))


def test_no_rows_give_no_headings() -> None:
    assert smooth_headings(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2))).shape == (0,)


def test_a_vehicle_that_slows_and_stands_keeps_the_heading_it_had_at_speed() -> None:
    # North at 8 m/s, braking to a stop over 4 s, then 20 s standing with 0.2 m/s velocity noise.
    t = np.arange(0, 30, 1 / RATE)
    speed = np.clip(8.0 * np.minimum(1.0, (10.0 - t) / 4.0), 0.0, 8.0)
    v = np.column_stack([np.zeros_like(t), speed]) + _noise(t.size, 0.2)
    h = smooth_headings(np.zeros(t.size, np.int64), t, v)
    # (The last metre of braking, at 0.5-2 m/s with that noise, leaves a few degrees.)
    assert np.all(_angle_deg(h, 90.0) < 5.0)
    # The old rule (the velocity's direction, held below 0.3 m/s) is far off while standing.
    raw = np.arctan2(v[:, 1], v[:, 0])
    assert np.mean(_angle_deg(raw[t > 12], 90.0)) > 30.0


def test_a_vehicle_that_stands_and_then_pulls_away_has_its_pull_away_heading_throughout() -> None:
    t = np.arange(0, 20, 1 / RATE)
    speed = np.clip(2.0 * (t - 12.0), 0.0, 10.0)
    v = np.column_stack([-speed, np.zeros_like(t)]) + _noise(t.size, 0.2, seed=1)
    h = smooth_headings(np.zeros(t.size, np.int64), t, v)
    assert np.all(_angle_deg(h, 180.0) < 3.0)


def test_a_turning_vehicle_follows_its_turn() -> None:
    # A right turn on a 9 m radius at 5 m/s: the heading goes from 90 to 0 degrees.
    t = np.arange(0, 2.8, 1 / RATE)
    theta = np.pi / 2 - 5.0 / 9.0 * t
    v = 5.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    h = smooth_headings(np.zeros(t.size, np.int64), t, v)
    assert np.max(np.abs(np.angle(np.exp(1j * (h - theta))))) < np.radians(2.0)


def _yaw_rate(h: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * np.diff(h)))) / np.diff(t)


def test_a_velocity_that_snaps_round_turns_the_heading_no_faster_than_the_class_can() -> None:
    # A bus at 3 m/s whose smoothed velocity swings 60 degrees within 0.2 s (its ground point moved when
    # a second camera started to see it), then runs on in the new direction.
    t = np.arange(0, 8, 1 / RATE)
    theta = np.radians(np.where(t < 4.0, 0.0, np.where(t < 4.2, -60.0 * (t - 4.0) / 0.2, -60.0)))
    v = 3.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    tr = np.zeros(t.size, np.int64)
    bus = np.full(t.size, CLASS_INDEX["bus"])
    free = smooth_headings(tr, t, v)
    held = smooth_headings(tr, t, v, cls=bus)
    bound = min(3.0 / 5.0, 0.8 * 9.81 / 3.0)  # rad/s: the 5 m radius at 3 m/s
    assert np.max(_yaw_rate(free, t)) > 1.5 * bound  # the prior alone follows the snap
    assert np.max(_yaw_rate(held, t)) <= bound * (1.0 + 1e-6) + 0.005
    # The turn is made, spread over the time a bus needs for it, centred on the snap.
    assert _angle_deg(held[:1], 0.0)[0] < 1.0 and _angle_deg(held[-1:], -60.0)[0] < 1.0
    assert _angle_deg(held[np.searchsorted(t, 4.1) : np.searchsorted(t, 4.1) + 1], -30.0)[0] < 10.0


def test_a_turn_within_the_bound_is_not_changed_by_it() -> None:
    # The right turn on a 9 m radius at 5 m/s (0.56 rad/s, inside the car's bound of 1 rad/s).
    t = np.arange(0, 2.8, 1 / RATE)
    theta = np.pi / 2 - 5.0 / 9.0 * t
    v = 5.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    tr = np.zeros(t.size, np.int64)
    np.testing.assert_allclose(smooth_headings(tr, t, v, cls=np.full(t.size, CAR)), smooth_headings(tr, t, v))


def test_the_bound_is_per_track_and_per_class() -> None:
    # Two tracks with the same 90-degree snap at 4 m/s: a bicycle (2.5 m radius) turns faster than a car (5 m).
    t1 = np.arange(0, 6, 1 / RATE)
    theta = np.radians(np.where(t1 < 3.0, 0.0, 90.0))
    v1 = 4.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    t, v = np.r_[t1, t1], np.r_[v1, v1]
    tr = np.repeat([0, 1], t1.size)
    cls = np.where(tr == 0, CLASS_INDEX["bicycle"], CAR)
    h = smooth_headings(tr, t, v, cls=cls)
    bike, car = _yaw_rate(h[tr == 0], t1).max(), _yaw_rate(h[tr == 1], t1).max()
    assert car <= 4.0 / 5.0 + 0.01 and bike <= 4.0 / 2.5 + 0.01 and bike > 1.5 * car
    assert np.all(_angle_deg(h[[t1.size - 1, -1]], 90.0) < 1.0)  # both finish the turn


def test_with_steering_a_car_does_not_swing_out_and_back_as_its_boxes_wander() -> None:
    # A car at 8 m/s straight east whose smoothed velocity swings 12 degrees to the left and back within half a
    # second (its box cut by the queue it passes): a car has v * steer_rate / wheelbase = 3 rad/s^2 of yaw
    # acceleration at most, which allows a swing of alpha T^2 / 16 = 0.046 rad (2.6 degrees) out and back in
    # T = 0.5 s.
    t = np.arange(0, 6, 1 / RATE)
    swing = np.radians(12.0) * np.sin(np.pi * np.clip((t - 2.5) / 0.5, 0.0, 1.0)) ** 2
    v = 8.0 * np.column_stack([np.cos(swing), np.sin(swing)])
    tr, cls = np.zeros(t.size, np.int64), np.full(t.size, CAR)
    held = smooth_headings(tr, t, v, cls=cls)
    steered = smooth_headings(tr, t, v, cls=cls, steering=True)
    assert _angle_deg(held, 0.0).max() > 10.0  # the turn bound alone follows the swing
    assert _angle_deg(steered, 0.0).max() < 6.0
    assert _angle_deg(steered[t < 1.0], 0.0).max() < 0.5 and _angle_deg(steered[t > 5.0], 0.0).max() < 0.5


def test_with_steering_a_car_still_makes_its_turn_and_a_person_is_left_alone() -> None:
    # A right turn on a 9 m radius at 5 m/s, entered and left over half a second each (a driver's steering),
    # between straight runs.
    t = np.arange(0, 8, 1 / RATE)
    rate = (5.0 / 9.0) * np.clip(np.minimum(t - 2.0, 5.3 - t) / 0.5, 0.0, 1.0)
    theta = np.pi / 2 - np.cumsum(rate) / RATE
    v = 5.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    tr = np.zeros(t.size, np.int64)
    steered = smooth_headings(tr, t, v, cls=np.full(t.size, CAR), steering=True)
    assert np.max(np.abs(np.angle(np.exp(1j * (steered - theta))))) < np.radians(2.0)
    person = np.full(t.size, PERSON)
    np.testing.assert_allclose(
        smooth_headings(tr, t, v, cls=person, steering=True), smooth_headings(tr, t, v, cls=person)
    )


def test_a_vehicle_velocity_goes_onto_its_heading_unless_it_is_far_off_it() -> None:
    from core.tracking.pipeline import along_heading

    # Three vehicle steps at 5 m/s heading east: 10 degrees off (turned onto the heading), 60 degrees off
    # (kept: no vehicle slides so; its heading is what is wrong), 60 degrees off at 0.5 m/s (too slow to
    # overrule the heading: turned); a pedestrian step is left alone.
    ang = np.radians([10.0, 60.0, 60.0, 60.0])
    speed = np.array([5.0, 5.0, 0.5, 5.0])
    state = np.column_stack([np.zeros(4), np.zeros(4), speed * np.cos(ang), speed * np.sin(ang)])
    vehicle = np.array([True, True, True, False])
    out = along_heading(state, speed, vehicle, np.zeros(3), np.radians(20.0))
    np.testing.assert_allclose(out[[0, 2], 2:], [[5.0, 0.0], [0.5, 0.0]], atol=1e-12)
    np.testing.assert_array_equal(out[[1, 3]], state[[1, 3]])
    # Without a slip bound every vehicle step is turned.
    np.testing.assert_allclose(along_heading(state, speed, vehicle, np.zeros(3))[1, 2:], [5.0, 0.0], atol=1e-12)


def test_a_track_that_never_moved_has_no_heading_unless_given_a_prior() -> None:
    t = np.arange(0, 10, 1 / RATE)
    v = _noise(t.size, 0.2, seed=2)
    tr = np.zeros(t.size, np.int64)
    assert np.all(np.isnan(smooth_headings(tr, t, v)))
    got = smooth_headings(tr, t, v, prior=np.full(t.size, np.pi / 2))
    np.testing.assert_allclose(got, np.pi / 2)


def test_tracks_are_smoothed_independently() -> None:
    t = np.r_[np.arange(0, 5, 1 / RATE), np.arange(0, 5, 1 / RATE)]
    tr = np.repeat([0, 1], t.size // 2)
    v = np.where(tr[:, None] == 0, [[5.0, 0.0]], [[0.0, -5.0]])
    h = smooth_headings(tr, t, v)
    assert np.all(_angle_deg(h[tr == 0], 0.0) < 0.5)
    assert np.all(_angle_deg(h[tr == 1], -90.0) < 0.5)


def test_an_axis_is_oriented_along_the_motion() -> None:
    got = axis_to_motion(np.array([0.0, np.pi / 2]), np.array([[-1.0, 0.0], [0.0, 1.0]]))
    np.testing.assert_allclose(np.cos(got), [-1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.sin(got), [0.0, 1.0], atol=1e-12)


def _pair(offset: tuple[float, float], v_b: tuple[float, float], n: int = 60) -> tuple[np.ndarray, ...]:
    """Two car tracks on slots 0..n-1: A east at 6 m/s from the origin, B offset from A."""
    k = np.arange(n)
    a = np.column_stack([6.0 * k / RATE, np.zeros(n), np.full(n, 6.0), np.zeros(n)])
    b = np.column_stack(
        [offset[0] + v_b[0] * k / RATE, offset[1] + v_b[1] * k / RATE, np.full(n, v_b[0]), np.full(n, v_b[1])]
    )
    return (
        np.repeat([0, 1], n).astype(np.int64),
        np.r_[k, k].astype(np.int64),
        np.vstack([a, b]),
        np.array([CAR, CAR], np.int64),
    )


@pytest.mark.parametrize(
    ("offset", "v_b", "same"),
    [
        ((0.8, 0.4), (6.0, 0.0), True),  # one car tracked twice, 0.9 m apart, moving together
        ((0.0, 3.5), (6.0, 0.0), False),  # its neighbour in the adjacent lane
        ((-7.0, 0.0), (6.0, 0.0), False),  # the car behind it in the same lane
        ((3.0, -3.0), (0.0, 6.0), False),  # a crossing car that meets it (a collision is kept)
    ],
)
def test_only_tracks_that_overlap_while_moving_together_are_one_vehicle(
    offset: tuple[float, float], v_b: tuple[float, float], same: bool
) -> None:
    track, slot, state, cls = _pair(offset, v_b)
    ids = duplicate_tracks(track, slot, state, cls)
    assert bool(ids[0] == ids[1]) == same


def test_a_pedestrian_beside_a_car_is_no_duplicate() -> None:
    track, slot, state, _ = _pair((0.3, 0.3), (6.0, 0.0))
    ids = duplicate_tracks(track, slot, state, np.array([CAR, PERSON], np.int64))
    assert ids[0] != ids[1]


def test_two_standing_vehicles_on_one_spot_are_one_and_a_queue_is_not() -> None:
    n = 40
    k = np.arange(n)
    still = np.zeros((n, 4))
    track = np.repeat([0, 1, 2], n).astype(np.int64)
    slot = np.r_[k, k, k].astype(np.int64)
    state = np.vstack([still, still + np.array([0.5, 0.3, 0, 0]), still + np.array([0.0, 6.5, 0, 0])])
    ids = duplicate_tracks(track, slot, state, np.full(3, CAR, np.int64))
    assert ids[0] == ids[1]
    assert ids[2] != ids[0]


def _truck_and_car(
    car_offset: tuple[float, float], truck_speed: float, car_speed: float, n: int
) -> tuple[np.ndarray, ...]:
    """A truck track east along y = 0 from the origin and a car track ``car_offset`` from it (at the car track's
    middle slot), on slots 0..59; the car track exists for the last ``n`` slots only."""
    k = np.arange(60)
    truck = np.column_stack([truck_speed * k / RATE, np.zeros(60), np.full(60, truck_speed), np.zeros(60)])
    kc = k[60 - n :]
    # Offset from the truck at the car track's middle slot, drifting at the speed difference.
    drift = (car_speed - truck_speed) * (kc - kc.mean()) / RATE
    car_x = truck_speed * kc / RATE + car_offset[0] + drift
    car = np.column_stack([car_x, np.full(n, car_offset[1]), np.full(n, car_speed), np.zeros(n)])
    return (
        np.r_[np.zeros(60), np.ones(n)].astype(np.int64),
        np.r_[k, kc].astype(np.int64),
        np.vstack([truck, car]),
        np.array([CLASS_INDEX["truck"], CAR], np.int64),
    )


@pytest.mark.parametrize(
    ("car_offset", "truck_speed", "car_speed", "same"),
    [
        # The truck's rear half tracked as a car for 0.8 s, 2.5 m behind the centre, its speed 2 m/s off
        # (the old rule's 1.5 m/s and 30 % of the truck's life are not met): part of the truck.
        ((-2.5, 0.4), 4.0, 6.0, True),
        ((-2.5, 3.5), 4.0, 6.0, False),  # a car in the adjacent lane beside the truck
        ((-7.0, 0.0), 4.0, 4.0, False),  # the car queued behind it
        ((-2.5, 0.4), 0.0, 2.0, False),  # a standing truck's track a car creeps through: both must move
    ],
)
def test_a_car_track_inside_a_moving_truck_is_part_of_it(
    car_offset: tuple[float, float], truck_speed: float, car_speed: float, same: bool
) -> None:
    track, slot, state, cls = _truck_and_car(car_offset, truck_speed, car_speed, n=12)
    ids = duplicate_tracks(track, slot, state, cls)
    assert bool(ids[0] == ids[1]) == same


def test_one_camera_seeing_a_merged_vehicle_twice_at_once_keeps_the_box_of_its_class() -> None:
    from core.tracking.pipeline import repeated_sightings

    # Track 0, slot 5: camera 1 saw a truck box (score 0.6) and a car box (0.9); camera 2 one box.
    track = np.array([0, 0, 0, 0, 1])
    slot = np.array([5, 5, 5, 6, 5])
    camera = np.array([1, 1, 2, 1, 1])
    own_class = np.array([True, False, False, True, True])
    score = np.array([0.6, 0.9, 0.8, 0.7, 0.5])
    assert repeated_sightings(track, slot, camera, own_class, score).tolist() == [1]


def _standing_car_records(heading_deg: float, seconds: float = 3.0) -> tuple[object, dict[str, object]]:
    """Detections-file records of one car standing at (-1.75, -12) (the southern approach), boxes
    exactly as its class-sized cuboid projects in each of the harness's three cameras, 10 fps."""
    from core.fusion.detections import concat_tables, table_from_records
    from core.fusion.footprint import cuboid_corners
    from core.fusion.mapping import mappings_from_site
    from simulation.cameras import default_rigs
    from simulation.generate import site_dict
    from simulation.layout import default_layout

    rigs = default_rigs()
    mappings = mappings_from_site(site_dict(default_layout(), rigs))
    corners = cuboid_corners(np.array([[-1.75, -12.0]]), np.radians([heading_deg]), np.array([[4.5, 1.8, 1.5]]))
    tables = []
    for rig in rigs:
        px = mappings[rig.name].project_world(corners.reshape(-1, 3))
        box = [float(px[:, 0].min()), float(px[:, 1].min()), float(px[:, 0].max()), float(px[:, 1].max())]
        recs = [
            {
                "camera": rig.name,
                "frame": f,
                "t": f / 10.0,
                "objects": [{"class": "car", "score": 0.9, "box": box, "keypoints": None}],
            }
            for f in range(int(seconds * 10))
        ]
        tables.append(table_from_records(recs, source=f"{rig.name}.jsonl", camera=rig.name))
    return concat_tables(tables), dict(mappings)


@pytest.mark.parametrize("heading_deg", [90.0, 60.0])
def test_a_queued_car_that_never_moved_gets_the_axis_of_its_image_boxes(heading_deg: float) -> None:
    from core.tracking.pipeline import run

    table, mappings = _standing_car_records(heading_deg)
    traj = run(table, mappings).trajectories  # type: ignore[arg-type]
    assert traj["track_id"].nunique() == 1
    h = traj["heading_deg"].to_numpy()
    assert np.all(np.isfinite(h))  # was NaN (written as 0 degrees, east, by ``analyze``)
    assert np.all(np.abs((h - heading_deg + 90.0) % 180.0 - 90.0) <= 7.5)
