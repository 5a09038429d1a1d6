"""The evidence of each flag and the list it goes on: conflicts, "needs a look", overlaps."""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest

from core.measures import (
    ALL_COLUMNS,
    KINEMATIC_BOUNDS,
    LIST_COLUMNS,
    VEHICLE,
    find_conflicts,
    read_conflicts,
    write_conflict_lists,
)
from core.measures.support import seen_gap_s, yaw_rate_deg_s

from .scenes import CAR, piecewise, rear_end, scene, straight, ticks


def _seen(df: pd.DataFrame, unseen: tuple[float, float] | None = None) -> pd.DataFrame:
    """The rows with a ``cameras`` column: ``cam1`` everywhere but in ``unseen`` (t0, t1), where it is empty."""
    cams = np.full(len(df), "cam1", dtype=object)
    if unseen is not None:
        cams[(df["t"] >= unseen[0]) & (df["t"] <= unseen[1])] = ""
    return df.assign(cameras=cams)


def test_a_turn_at_a_steady_rate_has_that_yaw_rate_and_none_where_the_second_is_cut() -> None:
    t = np.arange(0, 31) / 10.0  # 3 s at 10 Hz
    direction = (170.0 + 30.0 * t + 180.0) % 360.0 - 180.0  # 30 deg/s, wrapping past 180 at t = 1/3 s
    rate = yaw_rate_deg_s(t, direction)
    np.testing.assert_allclose(rate[5:-5], 30.0, atol=1e-9)
    assert np.isnan(rate[:3]).all()
    assert np.isnan(rate[-3:]).all()


def test_one_tick_whose_direction_glitches_is_no_turn() -> None:
    # Straight north at 15 Hz, but one tick's velocity points 22 degrees off (a seam between two linked
    # pieces of a track): the end-to-end difference across 1 s read that tick as a 22 deg/s turn.
    t = np.arange(0, 46) / 15.0
    direction = np.full(t.size, 90.0)
    direction[23] = 68.0
    rate = yaw_rate_deg_s(t, direction)
    assert np.nanmax(yaw_rate_deg_s(t, direction, end_window_s=0.0)) > 20.0
    assert np.nanmax(rate) < 22.0 / 4.0  # averaged with the 4 neighbours of its 0.3 s window, over 14 ticks (0.93 s)


def test_the_yaw_bound_is_the_tighter_of_the_turning_circle_and_one_g_across() -> None:
    bound = KINEMATIC_BOUNDS[VEHICLE].max_yaw_rate_deg_s(np.array([3.0, 10.0]))
    # 3 m/s: v / 4.4 m = 0.68 rad/s (the turning circle binds); 10 m/s: 9.81 / v = 0.98 rad/s (grip binds).
    np.testing.assert_allclose(bound, np.degrees([3.0 / 4.4, 9.81 / 10.0]))


def test_the_seen_gap_is_the_time_to_the_nearest_sighting() -> None:
    from core.measures.indicators import RoadUserSeries

    t = np.arange(0, 11) / 10.0
    cams = np.array(["cam1", "cam1", "", "", "", "", "", "", "", "", "cam2"], dtype=object)

    def user(cameras: np.ndarray | None) -> RoadUserSeries:
        z = np.zeros(11)
        return RoadUserSeries(0, 0, "car", VEHICLE, None, z, z, z, z, z, z, z, None, cameras)  # type: ignore[arg-type]

    assert seen_gap_s(user(cams), t, 5) == pytest.approx(0.4)
    assert seen_gap_s(user(cams), t, 0) == 0.0
    assert seen_gap_s(user(np.full(11, "", dtype=object)), t, 5) == math.inf
    assert math.isnan(seen_gap_s(user(None), t, 5))


def test_a_rear_end_both_cameras_saw_is_a_conflict_with_its_evidence() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    table = find_conflicts(scene(_seen(lead), _seen(follow)))
    assert len(table.conflicts) == 1
    row = table.conflicts.iloc[0]
    assert row["cameras"] == "cam1"
    assert row["first_seen_gap_s"] == 0.0
    assert row["second_seen_gap_s"] == 0.0
    assert row["second_age_s"] == pytest.approx(3.0)  # the minimum is at t = 3 s, the track starts at 0
    assert row["under_threshold_s"] > 0.0
    assert table.needs_look.empty
    assert table.overlaps.empty


def test_a_flag_that_rests_on_a_bridged_gap_needs_a_look_and_says_why() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    table = find_conflicts(scene(_seen(lead), _seen(follow, unseen=(2.0, 4.0))))
    assert table.conflicts.empty
    assert len(table.needs_look) == 1
    row = table.needs_look.iloc[0]
    assert row["second_seen_gap_s"] == pytest.approx(1.0 + 1 / 15, abs=1e-6)  # last seen at 1.933 s, minimum at 3 s
    assert "no camera saw the second road user (car 2) within 0.5 s" in row["reason"]
    assert "bridges a gap" in row["reason"]


def test_a_gap_shorter_than_the_window_keeps_the_conflict() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    table = find_conflicts(scene(_seen(lead), _seen(follow, unseen=(2.7, 3.3))))
    assert len(table.conflicts) == 1
    assert table.conflicts.iloc[0]["second_seen_gap_s"] == pytest.approx(0.3333, abs=1e-3)


def test_trajectories_that_do_not_say_who_was_seen_keep_their_conflicts() -> None:
    table = find_conflicts(scene(*rear_end(1, 0.0, 0.8)))
    assert len(table.conflicts) == 1
    assert math.isnan(table.conflicts.iloc[0]["second_seen_gap_s"])


def test_an_acceleration_no_vehicle_can_make_needs_a_look() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    follow = follow.assign(accel=np.where((follow["t"] > 2.9) & (follow["t"] < 3.1), -12.0, 0.0))
    table = find_conflicts(scene(lead, follow))
    assert table.conflicts.empty
    assert "changes speed at 12.0 m/s² (the bound is 9.81 m/s²)" in table.needs_look.iloc[0]["reason"]


def test_a_vehicle_turning_tighter_than_any_car_can_needs_a_look() -> None:
    t = ticks(0, 5)

    def turn(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # 8 m/s east, then a quarter turn to the north within 0.5 s (180 deg/s; at 8 m/s a car manages 70);
        # then it slows to the speed of the car ahead at 2.8 s, 4.2 m short of it (TTC 0.7 s, no contact).
        heading = np.radians(90.0 * np.clip((t - 2.0) / 0.5, 0.0, 1.0))
        speed = np.where(t <= 2.8 + 1e-9, 8.0, 2.0)
        return speed * np.cos(heading), speed * np.sin(heading)

    follow = piecewise(2, "car", t=t, start=(0.0, 0.0), velocity=turn, size=CAR)
    after = follow[follow["t"] >= 2.5].iloc[0]
    # A car ahead on the new path, 10 m ahead at the end of the turn, driving north at 2 m/s: TTC ~1 s.
    lead = straight(1, "car", at=(after["x"], after["y"] + 10.0), velocity=(0.0, 2.0), t=t, size=CAR, t_ref=2.5)
    table = find_conflicts(scene(lead, follow))
    assert table.conflicts.empty
    assert len(table.needs_look) == 1
    reason = table.needs_look.iloc[0]["reason"]
    assert "the second road user (car 2) turns at" in reason
    assert (
        table.needs_look.iloc[0]["second_max_yaw_rate"]
        > KINEMATIC_BOUNDS[VEHICLE].max_yaw_rate_deg_s(np.array([8.0]))[0]
    )


def test_a_vehicle_that_moves_sideways_to_its_footprint_needs_a_look_and_one_a_few_degrees_off_does_not() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)  # both drive east
    # The follower's footprint turned 50 degrees off its motion around the minimum (a track a passing car
    # took over keeps the standing car's heading); 10 degrees is within what a tracked heading is off by.
    turned = ((follow["t"] >= 2.8) & (follow["t"] <= 3.2)).to_numpy()
    sideways = find_conflicts(scene(lead, follow.assign(heading_deg=np.where(turned, 50.0, 0.0))))
    assert sideways.conflicts.empty
    reason = sideways.needs_look.iloc[0]["reason"]
    assert (
        "the second road user (car 2) moves sideways" in reason and "travels 50° off its footprint's heading" in reason
    )
    slight = find_conflicts(scene(lead, follow.assign(heading_deg=np.where(turned, 10.0, 0.0))))
    assert len(slight.conflicts) == 1


def _standing_and_crossing(moved_first: bool) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A car standing at the origin (heading 0) the whole time, or one that first drives 3 m east at 1.5 m/s
    (2 s) and then stands there; a car driving north at 10 m/s on x = 0 that stops dead after the tick at 4 s,
    its centre at y = -10 m: its front bumper (2 m ahead of the centre) is then 7 m from the standing car's side
    (y = -1 m), so the min TTC is 7 / 10 = 0.7 s (both tracks go on to 6 s: the minimum is observed)."""
    t = ticks(0, 6)
    if moved_first:
        standing = piecewise(
            1, "car", t=t, start=(-3.0, 0.0), size=CAR,
            velocity=lambda tt: (np.where(tt < 2.0 - 1e-9, 1.5, 0.0), np.zeros_like(tt)),
        )  # fmt: skip
    else:
        standing = straight(1, "car", at=(0.0, 0.0), velocity=(0.0, 0.0), t=t, size=CAR)
    crossing = piecewise(
        2, "car", t=t, start=(0.0, -50.0), size=CAR,
        velocity=lambda tt: (np.zeros_like(tt), np.where(tt <= 4.0 + 1e-9, 10.0, 0.0)),
    )  # fmt: skip
    return standing, crossing


def test_a_flag_with_a_vehicle_that_never_moved_needs_a_look_its_orientation_being_a_guess() -> None:
    standing, crossing = _standing_and_crossing(moved_first=False)
    table = find_conflicts(scene(_seen(standing), _seen(crossing)))
    assert table.conflicts.empty
    assert len(table.needs_look) == 1
    row = table.needs_look.iloc[0]
    assert row["ttc"] == pytest.approx(0.7, abs=0.01)
    assert "road user (car 1) never moved while tracked" in row["reason"]
    assert "orientation is a guess from its image boxes" in row["reason"]


def test_a_vehicle_that_moved_before_it_stood_keeps_the_conflict_and_imported_tracks_are_taken_as_measured() -> None:
    standing, crossing = _standing_and_crossing(moved_first=True)  # 3 m at 1.5 m/s: its heading is measured
    moved = find_conflicts(scene(_seen(standing), _seen(crossing)))
    assert len(moved.conflicts) == 1 and moved.needs_look.empty
    # Without the tracker's cameras column nothing says how the headings were found: the flag stays.
    imported = find_conflicts(scene(*_standing_and_crossing(moved_first=False)))
    assert len(imported.conflicts) == 1 and imported.needs_look.empty


def test_footprints_that_overlap_are_listed_apart_not_as_conflicts() -> None:
    t = ticks(0, 6)
    lead = straight(1, "car", at=(20.0, 0.0), velocity=(5.0, 0.0), t=t, size=CAR)
    follow = straight(2, "car", at=(0.0, 0.0), velocity=(10.0, 0.0), t=t, size=CAR)  # never brakes: touches
    table = find_conflicts(scene(_seen(lead), _seen(follow)))
    assert table.conflicts.empty
    assert len(table.overlaps) == 1
    assert table.overlaps.iloc[0]["ttc"] == 0.0
    assert "collision or a tracking error" in table.overlaps.iloc[0]["reason"]


def test_the_lists_partition_the_flags_and_survive_a_reclassification() -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    other_lead, other_follow = rear_end(3, 10.0, 1.25)
    table = find_conflicts(scene(_seen(lead), _seen(follow, unseen=(2.0, 4.0)), _seen(other_lead), _seen(other_follow)))
    assert len(table.flags) == len(table.conflicts) + len(table.needs_look) + len(table.overlaps) == 2
    assert list(table.conflicts.columns) == list(ALL_COLUMNS)
    assert list(table.needs_look.columns) == list(LIST_COLUMNS)
    stricter = table.reclassify(ttc_conflict_s=1.0)
    assert stricter.conflicts.empty  # the 1.25 s one is no flag any more
    assert len(stricter.needs_look) == 1
    wider = table.reclassify(seen_window_s=1.5)
    assert len(wider.conflicts) == 2


def test_the_three_lists_are_written_side_by_side_and_read_back(tmp_path) -> None:
    lead, follow = rear_end(1, 0.0, 0.8)
    table = find_conflicts(scene(_seen(lead), _seen(follow, unseen=(2.0, 4.0))))
    paths = write_conflict_lists(table, tmp_path / "conflicts.csv")
    assert [p.name for p in paths] == ["conflicts.csv", "needs_look.csv", "overlaps.csv"]
    assert read_conflicts(paths[0]).empty
    needs = read_conflicts(paths[1])
    assert needs.columns[: len(LIST_COLUMNS)].tolist() == list(LIST_COLUMNS)
    assert needs.loc[0, "reason"] == table.needs_look.loc[0, "reason"]
    assert read_conflicts(io.StringIO(paths[2].read_text())).empty


def test_no_trajectories_give_three_empty_lists() -> None:
    from core.measures import Trajectories

    table = find_conflicts(Trajectories.empty())
    assert table.conflicts.empty
    assert table.needs_look.empty
    assert table.overlaps.empty


def test_a_call_closer_than_the_tracks_resolve_goes_with_the_overlaps_and_says_so() -> None:
    lead, follow = rear_end(1, 0.0, 0.08)  # the follower comes within 0.08 s of the lead's rear
    table = find_conflicts(scene(_seen(lead), _seen(follow)))
    assert table.conflicts.empty
    assert len(table.overlaps) == 1
    row = table.overlaps.iloc[0]
    assert row["ttc"] == pytest.approx(0.08)
    assert "within 0.08 s of touching" in row["reason"] and "collision or a tracking error" in row["reason"]
    # Only overlapping footprints with the rule off; and a 0.15 s call is a conflict either way.
    assert len(table.reclassify(contact_ttc_s=0.0).conflicts) == 1
    lead, follow = rear_end(1, 0.0, 0.15)
    assert len(find_conflicts(scene(_seen(lead), _seen(follow))).conflicts) == 1


def test_the_contact_threshold_must_lie_below_the_serious_one() -> None:
    from core.measures import ConflictSettings

    with pytest.raises(ValueError, match="contact_ttc_s < ttc_serious_s"):
        ConflictSettings(contact_ttc_s=1.0)
