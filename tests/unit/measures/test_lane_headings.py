"""A standing vehicle turned off its lane is measured along it; lanes chained by tracks that switch lanes are
still told apart; a minimum at a track's end is not a conflict (issue 14, items 1, 2 and 5)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from core.measures import ConflictSettings, Trajectories, find_conflicts
from core.measures.movements import MovementPath, SiteMovements, learn_movements
from core.measures.path_ttc import lane_headings

from .scenes import CAR, PED, rear_end, rows, scene, straight, ticks

#: One eastbound lane along y = 0 from x = -40 to 40 (a straight movement path 1 m wide).
LANE = MovementPath("EB through", "EB through", np.column_stack([np.arange(-40.0, 41.0), np.zeros(81)]), 1.0, 3)


def _standing(track_id: int, heading_deg: float, *, at: tuple[float, float] = (0.0, 0.0), speed: float = 0.0):
    t = ticks(0, 4)
    n = len(t)
    x = at[0] + speed * t
    return rows(
        track_id, "car", t, x, np.full(n, at[1]), np.full(n, speed), np.zeros(n), size=CAR,
        heading_deg=np.full(n, heading_deg),
    )  # fmt: skip


def test_a_standing_car_turned_off_its_lane_takes_the_lane_and_a_car_within_45_degrees_keeps_its_own() -> None:
    traj = scene(
        _standing(1, 80.0),  # turned 80 degrees off its lane: along the lane
        _standing(2, 30.0, at=(10.0, 0.0)),  # 30 degrees off: its own
        _standing(3, 80.0, at=(-10.0, 0.0), speed=5.0),  # moving: its own (its motion says where it points)
        _standing(4, 80.0, at=(20.0, 6.0)),  # outside the lane: its own
        rows(5, "person", ticks(0, 4), np.full(61, -20.0), np.zeros(61), np.zeros(61), np.zeros(61), size=PED),
    )
    lane = lane_headings(traj, SiteMovements((LANE,), np.full(traj.n_tracks, -1)))
    by_track = {int(traj.track_ids[k]): lane[traj.rows(k)] for k in range(traj.n_tracks)}
    assert np.allclose(by_track[1], 0.0)
    for k in (2, 3, 4, 5):
        assert np.isnan(by_track[k]).all(), k
    assert np.isnan(lane_headings(scene(_standing(1, 80.0)), SiteMovements.none(1))).all()  # no movements
    assert lane_headings(Trajectories.empty(), SiteMovements((LANE,), np.zeros(0, np.int64))).shape == (0,)  # none


def test_where_lanes_of_two_directions_meet_nothing_is_assumed() -> None:
    crossing = MovementPath("NB through", "NB through", np.column_stack([np.zeros(81), np.arange(-40.0, 41.0)]), 1.0, 3)
    traj = scene(_standing(1, 45.0 + 20.0))  # at the crossing point of an EB and an NB lane, 65 degrees off EB
    lane = lane_headings(traj, SiteMovements((LANE, crossing), np.full(1, -1)))
    assert np.isnan(lane).all()


def test_a_car_passing_beside_a_turned_standing_car_is_no_conflict_once_that_one_stands_along_its_lane() -> None:
    # A queued car at the origin whose tracked heading is 75 degrees off its lane (a 4 m footprint turned that far
    # reaches 1.9 m to each side), and a car passing in the next lane, 3 m to its left, at 5 m/s: the corner of the
    # turned footprint is in its way; along the lane (1 m to each side) nothing is.
    t = ticks(0, 4)
    queued = _standing(1, 75.0)
    passing = straight(2, "car", at=(-15.0, 3.0), velocity=(5.0, 0.0), t=t, size=CAR)
    traj = scene(queued, passing)
    movements = SiteMovements((LANE,), np.array([0, -1]))
    as_filed = find_conflicts(traj, movements=movements)
    along = find_conflicts(traj, settings=ConflictSettings(lane_headings=True), movements=movements)
    assert len(as_filed.flags) == 1 and as_filed.flags["ttc"].iloc[0] < 1.5
    assert along.flags.empty


def _chained_lanes() -> pd.DataFrame:
    """Two eastbound lanes 3.5 m apart, four whole tracks each, three short ones in each lane's half, and two tracks
    that switch lanes half-way (tracks passed between road users): each is close to the short tracks of both."""
    t = ticks(0, 6)
    rng = np.random.default_rng(7)
    parts = []
    for k in range(4):
        for lane, y in enumerate((0.0, 3.5)):
            part = straight(10 * lane + k, "car", at=(-30.0, y), velocity=(10.0, 0.0), t=t, size=CAR)
            parts.append(part.assign(y=part["y"] + rng.normal(0, 0.05, len(part))))
    short = ticks(0, 2.5)
    for k in range(3):
        parts.append(straight(40 + k, "car", at=(-30.0, 0.0), velocity=(10.0, 0.0), t=short, size=CAR))
        parts.append(straight(50 + k, "car", at=(5.0, 3.5), velocity=(10.0, 0.0), t=short, size=CAR))
    for k in range(2):
        part = straight(60 + k, "car", at=(-30.0, 0.0), velocity=(10.0, 0.0), t=t, size=CAR)
        parts.append(part.assign(y=np.where(part["x"] >= 0.0, 3.5, 0.0)))
    return pd.concat(parts, ignore_index=True)


def test_lanes_chained_by_tracks_that_switch_lanes_are_still_two_lanes() -> None:
    traj = scene(_chained_lanes())
    learned = learn_movements(traj)
    assert sorted(p.name for p in learned.paths) == ["EB through, lane 1", "EB through, lane 2"]
    for path in learned.paths:
        assert path.width_m < 1.0
    by_id = dict(zip(traj.track_ids.tolist(), learned.track_path.tolist(), strict=True))
    lane_of = {p.name: i for i, p in enumerate(learned.paths)}
    assert {by_id[k] for k in range(4)} == {lane_of["EB through, lane 1"]}
    assert {by_id[10 + k] for k in range(4)} == {lane_of["EB through, lane 2"]}
    assert by_id[60] == by_id[61] == -1, "a track that switches lanes follows neither"


def test_a_minimum_at_the_end_of_a_track_is_not_observed_and_needs_a_look() -> None:
    # A follower at 14 m/s behind a leader at 8 m/s slows to 8 m/s at 3 s, TTC 0.8 s then (scenes.rear_end):
    # seen whole, a conflict; its track cut at 2.5 s (last tick 37 / 15 s), the TTC there (3.8 - 37 / 15 s) is
    # still falling.
    lead, follow = rear_end(1, 0.0, 0.8)
    whole = find_conflicts(scene(lead, follow))
    assert len(whole.conflicts) == 1 and whole.conflicts["ttc"].iloc[0] == pytest.approx(0.8, abs=0.01)
    cut = find_conflicts(scene(lead, follow[follow["t"] <= 2.5]))
    assert cut.conflicts.empty
    look = cut.listed("needs_look")
    assert len(look) == 1 and look["ttc"].iloc[0] == pytest.approx(3.8 - 37 / 15, abs=1e-3)
    assert "still falling when the track of the second road user (car 2) ended" in look["reason"].iloc[0]
