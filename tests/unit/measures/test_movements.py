"""The site's movements learned from its tracks, and the TTC predicted along them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from core.measures import ConflictSettings, find_conflicts
from core.measures.movements import MovementPath, SiteMovements, dbscan, learn_movements, path_distance, path_distances
from core.measures.path_ttc import STEP_S

from .scenes import CAR, PED, piecewise, rear_end, rows, scene, straight, ticks

#: Prediction along the movements (the default is SSAM's straight line).
ALONG = ConflictSettings(prediction="movement")


def _arc_track(track_id: int, t0: float, speed: float = 5.0, radius: float = 10.0) -> pd.DataFrame:
    """A car turning left on a quarter circle of ``radius`` about (0, radius): east at (0, 0) to north at
    (radius, radius), entered at ``t0`` after 2 s straight, then 2 s straight north."""
    t = ticks(t0, t0 + 4.0 + math.pi / 2 * radius / speed)
    s = speed * (t - t0) - 2 * speed  # arc length from the start of the turn
    quarter = math.pi / 2 * radius
    phi = np.clip(s, 0.0, quarter) / radius
    x = np.where(s < 0, s, np.where(s <= quarter, radius * np.sin(phi), radius))
    y = np.where(s < 0, 0.0, np.where(s <= quarter, radius - radius * np.cos(phi), radius + (s - quarter)))
    vx, vy = speed * np.cos(phi), speed * np.sin(phi)
    return rows(track_id, "car", t, x, y, vx, vy, size=CAR)


def _arc_path(radius: float = 10.0) -> MovementPath:
    phi = np.linspace(0.0, math.pi / 2, 40)
    centre = np.column_stack([radius * np.sin(phi), radius - radius * np.cos(phi)])
    before = np.column_stack([np.arange(-10.0, 0.0, 1.0), np.zeros(10)])
    after = np.column_stack([np.full(10, radius), radius + np.arange(1.0, 11.0, 1.0)])
    return MovementPath("EB left", "EB left", np.vstack([before, centre, after]), 3.0, 3)


def test_dbscan_finds_dense_groups_and_leaves_the_stragglers_as_noise() -> None:
    x = np.array([0.0, 0.2, 0.4, 5.0, 5.1, 5.3, 9.0])
    labels = dbscan(np.abs(x[:, None] - x[None, :]), eps=0.5, min_samples=3)
    assert labels.tolist() == [0, 0, 0, 1, 1, 1, -1]
    assert dbscan(np.zeros((0, 0)), 1.0, 3).tolist() == []


def test_a_path_projects_points_to_arc_length_and_side() -> None:
    path = MovementPath("EB through", "EB through", np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]), 3.0, 3)
    s, offset, _ = path.project(np.array([[5.0, 1.0], [15.0, -2.0], [-3.0, 0.0]]))
    np.testing.assert_allclose(s, [5.0, 15.0, 0.0])
    np.testing.assert_allclose(offset, [1.0, -2.0, 0.0])  # left of the direction of travel is positive
    xy, direction = path.at(np.array([25.0]))
    np.testing.assert_allclose(xy, [[25.0, 0.0]])  # beyond the end: straight on
    assert direction[0] == 0.0
    with pytest.raises(ValueError, match="at least two"):
        MovementPath("x", "x", np.array([[0.0, 0.0]]), 3.0, 1)


def test_lanes_of_one_movement_are_told_apart_and_a_lone_track_is_on_none() -> None:
    t = ticks(0, 6)
    rng = np.random.default_rng(4)
    tracks = []
    for k in range(4):  # two eastbound lanes 3.5 m apart, four cars each
        for lane, y in enumerate((0.0, 3.5)):
            part = straight(10 * lane + k, "car", at=(-30.0 + 3 * k, y), velocity=(10.0, 0.0), t=t, size=CAR)
            tracks.append(part.assign(y=part["y"] + rng.normal(0, 0.1, len(part))))
    for k in range(3):  # three left-turners
        tracks.append(_arc_track(100 + k, t0=10.0 * k))
    tracks.append(straight(200, "car", at=(-30.0, 20.0), velocity=(10.0, 0.0), t=t, size=CAR))  # alone
    traj = scene(*tracks)
    learned = learn_movements(traj)
    names = sorted(p.name for p in learned.paths)
    assert names == ["EB left", "EB through, lane 1", "EB through, lane 2"]
    lane_1 = next(p for p in learned.paths if p.name == "EB through, lane 1")
    assert abs(float(np.median(lane_1.centreline[:, 1]))) < 0.2  # lane 1 is the right-hand (southern) lane
    assert lane_1.width_m < 1.0
    by_id = dict(zip(traj.track_ids.tolist(), learned.track_path.tolist(), strict=True))
    assert learned.paths[by_id[101]].name == "EB left"
    assert by_id[200] == -1
    assert SiteMovements.none(3).path_of(1) is None


def test_a_left_turner_is_predicted_along_its_turn_not_off_its_tangent() -> None:
    car = _arc_track(1, t0=0.0)
    # A pedestrian standing on the turn, 60 degrees round it: off the car's straight line at the turn's start.
    t = car["t"].to_numpy()
    phi = math.radians(60)
    person = rows(2, "person", t, np.full(len(t), 10 * math.sin(phi)), np.full(len(t), 10 - 10 * math.cos(phi)),
                  np.zeros(len(t)), np.zeros(len(t)), size=PED)  # fmt: skip
    traj = scene(car, person)
    path = SiteMovements((_arc_path(),), np.array([0, -1]))
    along = find_conflicts(traj, movements=path, settings=ALONG)
    straight_line = find_conflicts(traj, settings=ConflictSettings(prediction="constant_velocity"))
    ind = next(i for i in along.indicators if i.first.track_id == 1 or i.second.track_id == 1)
    start = int(np.searchsorted(ind.t, 2.0))  # the turn begins at t = 2 s
    # Along the arc: the front (2 m ahead, 1 m half-width) meets the 0.3 m disc about 10.47 - 2.3 m on, at 5 m/s.
    assert ind.ttc[start] == pytest.approx((10 * phi - 2.3) / 5.0, abs=0.12)
    assert ind.ttc[start + 15] == pytest.approx(ind.ttc[start] - 1.0, abs=0.02)  # one second on, a second less
    # In a straight line along the tangent at the start of the turn the car never reaches the pedestrian.
    (straight_ind,) = straight_line.indicators
    assert straight_ind.ttc[int(np.searchsorted(straight_ind.t, 2.0))] == math.inf


def test_a_car_whose_heading_swings_is_not_predicted_onto_the_kerb() -> None:
    t = ticks(0, 6)

    def swing(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # 10 m/s east; for 0.4 s around t = 3 s its tracked velocity swings 12 degrees to the kerb (south).
        angle = np.where(np.abs(tt - 3.0) <= 0.2, math.radians(-12.0), 0.0)
        return 10.0 * np.cos(angle), 10.0 * np.sin(angle)

    car = piecewise(1, "car", t=t, start=(-30.0, 0.0), velocity=swing, size=CAR)
    kerb = rows(2, "person", t, np.full(len(t), 8.0), np.full(len(t), -2.6), np.zeros(len(t)), np.zeros(len(t)),
                size=PED)  # fmt: skip
    lane = MovementPath("EB through", "EB through", np.column_stack([np.arange(-40.0, 41.0), np.zeros(81)]), 1.0, 5)
    straight_line = find_conflicts(scene(car, kerb), settings=ConflictSettings(prediction="constant_velocity"))
    along = find_conflicts(scene(car, kerb), movements=SiteMovements((lane,), np.array([0, -1])), settings=ALONG)
    assert len(straight_line.flags) == 1  # the swing "hits" the pedestrian waiting on the kerb
    assert along.flags.empty


def test_on_a_straight_path_the_prediction_is_the_straight_line_ttc() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    lane = MovementPath("EB through", "EB through", np.column_stack([np.arange(-10.0, 200.0), np.zeros(210)]), 1.0, 5)
    along = find_conflicts(scene(lead, follow), movements=SiteMovements((lane,), np.array([0, 0])), settings=ALONG)
    straight_line = find_conflicts(scene(lead, follow), settings=ConflictSettings(prediction="constant_velocity"))
    assert along.conflicts["ttc"].tolist() == pytest.approx(straight_line.conflicts["ttc"].tolist(), abs=STEP_S / 100)


def test_an_unknown_prediction_is_refused() -> None:
    with pytest.raises(ValueError, match="prediction must be one of movement, constant_velocity"):
        ConflictSettings(prediction="psychic")


def test_all_pairs_path_distances_are_the_pair_by_pair_ones() -> None:
    rng = np.random.default_rng(3)
    # Paths of different lengths (odd and even numbers of sampled points: both kinds of median).
    paths = [np.cumsum(rng.normal(0.0, 1.0, (n, 2)), axis=0) + rng.normal(0.0, 3.0, 2) for n in (7, 10, 12, 31, 2)]
    got = path_distances(paths)
    for i, a in enumerate(paths):
        for j, b in enumerate(paths):
            assert got[i, j] == (0.0 if i == j else path_distance(a, b))
    assert path_distances([]).shape == (0, 0)


def test_a_left_turn_across_opposing_traffic_is_typed_as_one_not_head_on() -> None:
    turner = _arc_track(1, t0=0.0)  # EB, turning left at t = 2 s; 60 deg round the turn at t = 3.7 s
    t = turner["t"].to_numpy()
    # A westbound car in the opposing lane (y = 3.5) that reaches the turner's path 1.1 s after the turner's
    # centre: along the two paths the turner's rear is just clipped (min TTC < 0.1 s).
    crossing_x = 10 * math.sin(math.acos(0.65))
    opposing = straight(2, "car", at=(crossing_x, 3.5), velocity=(-10.0, 0.0), t=t, size=CAR,
                        t_ref=2.0 + 10 * math.acos(0.65) / 5.0 + 1.1)  # fmt: skip
    lane = MovementPath("WB through", "WB through", np.column_stack([np.arange(60.0, -61.0, -1.0), np.full(121, 3.5)]),
                        1.0, 5)  # fmt: skip
    movements = SiteMovements((_arc_path(), lane), np.array([0, 1]))
    # So close a call goes with the overlaps by default (contact_ttc_s); the typing is what this test reads.
    settings = dataclasses.replace(ALONG, contact_ttc_s=0.0)
    along = find_conflicts(scene(turner, opposing), movements=movements, settings=settings)
    assert len(along.conflicts) == 1
    assert along.conflicts.loc[0, "conflict_type"] == "left_turn"
    assert 0.0 < along.conflicts.loc[0, "ttc"] < 0.2
    straight_line = find_conflicts(scene(turner, opposing), settings=ConflictSettings(prediction="constant_velocity"))
    # Without learned movements the tracks' own movements (each travels 15 m or more) type it the same way.
    assert set(straight_line.flags["conflict_type"]) == {"left_turn"}
    # A track seen over less than 15 m has no known movement: the angle rule types the pair.
    short = opposing[opposing["x"].between(crossing_x - 1.0, crossing_x + 12.0)]
    angle_only = find_conflicts(scene(turner, short), settings=ConflictSettings(prediction="constant_velocity"))
    assert len(angle_only.flags) == 1
    assert angle_only.flags["conflict_type"].iloc[0] != "left_turn"


def _opposing_pair(wb_lane_y: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """An eastbound car on y = 0 whose tracked velocity swings 17° north for 0.3 s around t = 1.2 s (its positions
    stay in its lane), and a westbound car on ``wb_lane_y``; they pass each other at t = 2 s."""
    t = ticks(0, 4)
    swing = np.abs(t - 1.2) <= 0.15
    n = len(t)
    eb = rows(1, "car", t, -20.0 + 10.0 * t, np.zeros(n), np.full(n, 10.0), np.where(swing, 3.0, 0.0), size=CAR)
    wb = rows(2, "car", t, 20.0 - 10.0 * t, np.full(n, wb_lane_y), np.full(n, -10.0), np.zeros(n), size=CAR)
    return eb, wb


def _lanes(wb_lane_y: float) -> SiteMovements:
    eb = MovementPath("EB through", "EB through", np.column_stack([np.arange(-40.0, 41.0), np.zeros(81)]), 1.0, 5)
    wb_line = np.column_stack([np.arange(40.0, -41.0, -1.0), np.full(81, wb_lane_y)])
    return SiteMovements((eb, MovementPath("WB through", "WB through", wb_line, 1.0, 5)), np.array([0, 1]))


def test_opposing_cars_in_their_own_lanes_are_a_sideswipe_and_in_one_lane_head_on_with_or_without_movements() -> None:
    straight_line = ConflictSettings(prediction="constant_velocity")  # the swing is what makes the flag
    own = find_conflicts(scene(*_opposing_pair(3.5)), movements=_lanes(3.5), settings=straight_line)
    assert own.flags["conflict_type"].tolist() == ["sideswipe_opposite"]
    # The same swing with the westbound car in the eastbound car's lane (a car on the wrong side): head-on.
    one = find_conflicts(scene(*_opposing_pair(0.5)), movements=_lanes(0.5), settings=straight_line)
    assert set(one.flags["conflict_type"]) == {"head_on"}
    # Without movements the angle rule types them the same way, by the lane at the minimum.
    no_paths = find_conflicts(scene(*_opposing_pair(3.5)), settings=straight_line).flags["conflict_type"]
    assert no_paths.tolist() == ["sideswipe_opposite"]
    assert set(find_conflicts(scene(*_opposing_pair(0.5)), settings=straight_line).flags["conflict_type"]) == {
        "head_on"
    }


def test_two_cars_in_one_lane_on_one_movement_are_a_rear_end() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    lane = MovementPath("EB through", "EB through", np.column_stack([np.arange(-10.0, 200.0), np.zeros(210)]), 1.0, 5)
    along = find_conflicts(scene(lead, follow), movements=SiteMovements((lane,), np.array([0, 0])), settings=ALONG)
    assert along.conflicts["conflict_type"].tolist() == ["rear_end"]


def test_the_movements_file_round_trips_and_a_bad_one_is_refused() -> None:
    from core.measures import movements_from_json, movements_to_json

    movements = SiteMovements((_arc_path(),), np.array([0, -1]))
    data = movements_to_json(movements, ["7", "8"])
    paths, tracks = movements_from_json(data)
    assert [p.name for p in paths] == ["EB left"]
    np.testing.assert_allclose(paths[0].centreline, _arc_path().centreline, atol=0.005)
    assert tracks == {"7": "EB left"}  # track 8 follows no movement
    with pytest.raises(ValueError, match="not a movements file"):
        movements_from_json({"movements": []})
    data["movements"][0]["centreline"] = [[0.0, 0.0]]
    with pytest.raises(ValueError, match=r"movement 1 of the movements file: .*at least two"):
        movements_from_json(data)


def test_the_default_is_the_straight_line_and_the_movements_still_type_the_pair() -> None:
    assert ConflictSettings().prediction == "constant_velocity"
    turner = _arc_track(1, t0=0.0)
    t = turner["t"].to_numpy()
    opposing = straight(2, "car", at=(10 * math.sin(math.acos(0.65)), 3.5), velocity=(-10.0, 0.0), t=t, size=CAR,
                        t_ref=2.0 + 10 * math.acos(0.65) / 5.0 + 1.1)  # fmt: skip
    lane = MovementPath("WB through", "WB through", np.column_stack([np.arange(60.0, -61.0, -1.0), np.full(121, 3.5)]),
                        1.0, 5)  # fmt: skip
    table = find_conflicts(scene(turner, opposing), movements=SiteMovements((_arc_path(), lane), np.array([0, 1])))
    assert len(table.flags) >= 1
    assert set(table.flags["conflict_type"]) == {"left_turn"}  # typed from the movements, never head-on
