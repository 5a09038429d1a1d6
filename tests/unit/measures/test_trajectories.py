"""The trajectories file: every bad input names its rows; good input round-trips."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest

from core.measures import (
    COLUMNS,
    TrajectoryChecks,
    TrajectoryError,
    read_trajectories,
    trajectories_from_frame,
    write_trajectories,
)

from .scenes import CAR, PED, straight, ticks


def walkers(n: int = 4, speed: float = 1.4) -> pd.DataFrame:
    t = ticks(0, 10)
    return pd.concat(
        [straight(k + 1, "person", at=(0, 3.0 * k), velocity=(speed, 0), t=t, size=PED) for k in range(n)],
        ignore_index=True,
    )


def cars(n: int = 3, speed: float = 12.0) -> pd.DataFrame:
    t = ticks(0, 10)
    return pd.concat(
        [straight(100 + k, "car", at=(-60, 3.5 * k), velocity=(speed, 0), t=t, size=CAR) for k in range(n)],
        ignore_index=True,
    )


def as_csv(df: pd.DataFrame) -> io.StringIO:
    return io.StringIO(df.to_csv(index=False))


def read_error(df: pd.DataFrame, **checks) -> TrajectoryError:
    with pytest.raises(TrajectoryError) as info:
        read_trajectories(as_csv(df), checks=TrajectoryChecks(**checks) if checks else None)
    return info.value


def codes(problems) -> set[str]:
    return {p.code for p in problems}


def test_a_file_without_a_required_column_is_refused_naming_the_column() -> None:
    err = read_error(walkers().drop(columns=["y"]))
    assert codes(err.problems) == {"missing_columns"}
    assert "y" in str(err)


def test_nans_are_refused_naming_the_column_and_csv_lines() -> None:
    df = walkers()
    df.loc[[5, 17], "vx"] = np.nan
    err = read_error(df)
    (problem,) = err.problems
    assert problem.code == "nan"
    assert "vx" in problem.message
    # Data row 5 is CSV line 7 (the header is line 1).
    assert problem.lines == (7, 19)
    assert "lines 7, 19" in problem.message


def test_text_where_a_number_belongs_is_refused_naming_the_line() -> None:
    df = walkers().astype({"y": object})
    df.loc[3, "y"] = "12,5"
    (problem,) = read_error(df).problems
    assert problem.code == "non_numeric"
    assert problem.lines == (5,)


def test_time_going_backwards_within_a_track_is_refused_naming_the_rows() -> None:
    df = walkers(1)
    df.loc[10, "t"] = df.loc[8, "t"] - 0.01
    problems = read_error(df).problems
    assert codes(problems) == {"time_backwards"}
    assert problems[0].lines == (12,)
    assert "track(s) 1" in problems[0].message


def test_a_repeated_time_within_a_track_is_refused() -> None:
    df = walkers(1)
    df.loc[10, "t"] = df.loc[9, "t"]
    assert codes(read_error(df).problems) == {"duplicate_time"}


def test_rows_of_different_tracks_may_interleave_in_time_order() -> None:
    df = walkers(3).sort_values(["t", "track_id"], kind="stable")
    traj = read_trajectories(as_csv(df))
    assert traj.n_tracks == 3
    assert not traj.warnings


def test_a_track_with_one_point_is_left_out_with_a_warning_naming_it() -> None:
    df = pd.concat([walkers(2), walkers(1).iloc[[0]].assign(track_id=77, y=50.0)], ignore_index=True)
    traj = read_trajectories(as_csv(df))
    (warning,) = traj.warnings
    assert warning.code == "single_point"
    assert "77" in warning.message
    assert warning.lines == (len(df) + 1,)
    assert 77 not in traj.track_ids


def test_pedestrian_speeds_in_feet_per_second_are_refused_as_a_unit_error() -> None:
    df = walkers()
    feet = 3.2808
    for col in ("x", "y", "vx", "vy", "speed", "length", "width"):
        df[col] *= feet
    problems = read_error(df).problems
    assert codes(problems) == {"implausible_speed"}
    assert "feet" in problems[0].message
    assert "4 of 4 pedestrian tracks" in problems[0].message


def test_vehicle_speeds_in_pixels_are_refused_as_a_unit_error() -> None:
    df = cars(speed=180.0)  # 180 "m/s": pixels per second
    problems = read_error(df).problems
    assert codes(problems) == {"implausible_speed"}
    assert "pixels" in problems[0].message


def test_one_fast_jogger_among_walkers_is_a_warning_not_an_error() -> None:
    df = pd.concat([walkers(6), walkers(1, speed=5.0).assign(track_id=50, y=40.0)], ignore_index=True)
    traj = read_trajectories(as_csv(df))
    assert codes(traj.warnings) == {"implausible_speed"}
    assert "50" in traj.warnings[0].message


def test_a_short_spike_above_the_limit_is_not_a_unit_problem() -> None:
    df = walkers(2)
    df.loc[4:6, ["vx", "speed"]] = 6.0  # 0.2 s at 6 m/s: a tracker jump, not sustained
    assert not read_trajectories(as_csv(df)).warnings


def test_velocities_in_other_units_than_the_positions_are_refused() -> None:
    df = cars()
    df[["vx", "vy", "speed"]] *= 3.6  # km/h with positions in metres
    problems = read_error(df).problems
    assert codes(problems) == {"velocity_mismatch"}
    assert "3.6" in problems[0].message


def test_compass_bearings_in_heading_deg_are_refused() -> None:
    df = cars()
    df["heading_deg"] = 90.0 - df["heading_deg"]  # bearing: 0 = north, clockwise
    assert codes(read_error(df).problems) == {"heading_mismatch"}


def test_an_unknown_class_is_refused_naming_it() -> None:
    df = walkers()
    df.loc[0:2, "class"] = "tram"
    (problem,) = read_error(df).problems
    assert problem.code == "unknown_class"
    assert "tram" in problem.message
    assert problem.lines == (2, 3, 4)


def test_a_negative_size_is_refused() -> None:
    df = cars()
    df.loc[0, "length"] = -4.0
    assert codes(read_error(df).problems) == {"negative_size"}


def test_every_error_is_reported_at_once() -> None:
    df = walkers()
    df.loc[1, "x"] = np.nan
    df.loc[2, "class"] = "unicorn"
    assert codes(read_error(df).problems) == {"nan", "unknown_class"}


def test_an_empty_file_is_refused() -> None:
    with pytest.raises(TrajectoryError, match="empty"):
        read_trajectories(io.StringIO(""))


def test_strict_checks_turn_warnings_into_errors() -> None:
    df = pd.concat([walkers(2), walkers(1).iloc[[0]].assign(track_id=77)], ignore_index=True)
    assert codes(read_error(df, strict=True).problems) == {"single_point"}


def test_other_tools_names_for_classes_are_accepted() -> None:
    df = walkers(2)
    df["class"] = "Pedestrian"
    assert set(trajectories_from_frame(df).track_class) == {"person"}


def test_missing_velocities_are_derived_by_smoothing_and_said_so() -> None:
    df = cars(1).drop(columns=["vx", "vy", "speed", "accel", "heading_deg"])
    rng = np.random.default_rng(0)
    df["x"] += rng.normal(0, 0.05, len(df))
    traj = trajectories_from_frame(df)
    assert codes(traj.warnings) == {"derived_columns"}
    # 5 cm of jitter at 15 Hz: raw differences would scatter by ~1 m/s; the 1 s quadratic fit does not.
    assert np.abs(traj.vx - 12.0).max() < 0.5
    assert np.abs(traj.heading_deg).max() < 5.0


def test_timestamps_off_a_common_clock_are_resampled_onto_it_with_a_warning() -> None:
    a = straight(1, "car", at=(0, 0), velocity=(10, 0), t=np.arange(0, 5, 1 / 15), size=CAR)
    # B's clock ticks between A's, with ±10 ms of jitter.
    t_b = np.arange(0, 5, 1 / 15) + 0.03 + 0.02 * (np.random.default_rng(1).random(75) - 0.5)
    b = straight(2, "car", at=(0, 5), velocity=(10, 0), t=t_b, size=CAR)  # x = 10 t
    traj = trajectories_from_frame(pd.concat([a, b]))
    assert "resampled" in codes(traj.warnings)
    steps_a, steps_b = traj.step[traj.rows(0)], traj.step[traj.rows(1)]
    assert len(np.intersect1d(steps_a, steps_b)) > 70  # now simultaneous
    k = traj.rows(1)
    np.testing.assert_allclose(traj.x[k], 10 * traj.t[k], atol=1e-6)  # still on the line x = 10 t


def test_hours_of_six_decimal_timestamps_stay_on_the_clock() -> None:
    t = np.round(np.arange(0, 4 * 3600 * 15) / 15, 6)  # 4 hours at 15 Hz, written with 6 decimals
    df = straight(1, "car", at=(0, 0), velocity=(0.01, 0), t=t, size=CAR)
    traj = trajectories_from_frame(df)
    assert not any(w.code == "resampled" for w in traj.warnings)
    assert traj.dt == pytest.approx(1 / 15, rel=1e-9)
    np.testing.assert_array_equal(traj.step, np.arange(len(t)))


def test_a_trajectories_file_round_trips_through_csv() -> None:
    df = pd.concat([walkers(2), cars(2)], ignore_index=True)
    df["cameras"] = "cam1;cam2"
    traj = trajectories_from_frame(df)
    buf = io.StringIO()
    write_trajectories(traj, buf)
    buf.seek(0)
    assert buf.getvalue().splitlines()[0] == ",".join([*COLUMNS, "cameras"])
    back = read_trajectories(buf)
    np.testing.assert_array_equal(back.track_ids, traj.track_ids)
    np.testing.assert_array_equal(back.track_class, traj.track_class)
    for col in ("t", "x", "y", "vx", "vy", "speed", "accel", "heading_deg", "length", "width"):
        np.testing.assert_allclose(getattr(back, col), getattr(traj, col), atol=1e-4, err_msg=col)
    np.testing.assert_array_equal(back.frame, traj.frame)
    assert set(back.cameras) == {"cam1;cam2"}


def test_text_track_ids_stay_text_and_leading_zeros_survive() -> None:
    df = walkers(2)
    df["track_id"] = df["track_id"].map({1: "007", 2: "ped-2"})
    traj = read_trajectories(as_csv(df))
    assert set(traj.track_ids) == {"007", "ped-2"}


def test_noisy_positions_with_smooth_velocities_are_not_a_unit_problem() -> None:
    df = pd.concat([walkers(4), cars(3)], ignore_index=True)
    rng = np.random.default_rng(4)
    df["x"] += rng.normal(0, 0.10, len(df))  # 10 cm of jitter: tick-to-tick speeds scatter by ~2 m/s
    df["y"] += rng.normal(0, 0.10, len(df))
    assert not read_trajectories(as_csv(df)).warnings
