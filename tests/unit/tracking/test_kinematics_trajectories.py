"""Kinematics per step, the Trajectories table and its summary rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from core.tracking.kinematics import hold_fill, kinematics
from core.tracking.trajectories import (
    SUMMARY_COLUMNS,
    TRAJECTORY_COLUMNS,
    check_trajectories,
    empty_trajectories,
    read_trajectories,
    summarise,
    trajectories_frame,
    write_trajectories,
)


@pytest.mark.parametrize(("v", "heading"), [((1, 0), 0.0), ((0, 2), 90.0), ((-1, 0), 180.0), ((0, -1), 270.0)])
def test_heading_is_zero_east_counter_clockwise(v: tuple[float, float], heading: float) -> None:
    kin = kinematics(np.zeros(3, np.int64), np.arange(3) / 15.0, np.tile(v, (3, 1)).astype(float))
    np.testing.assert_allclose(kin.heading_deg, heading)


def test_speed_and_acceleration_of_a_braking_vehicle() -> None:
    t = np.arange(30) / 15.0
    speed = 10.0 - 2.0 * t
    kin = kinematics(np.zeros(30, np.int64), t, np.column_stack([speed, np.zeros(30)]))
    np.testing.assert_allclose(kin.speed, speed)
    np.testing.assert_allclose(kin.accel, -2.0, atol=1e-9)


def test_a_standing_road_user_keeps_the_heading_it_had_when_moving() -> None:
    v = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.0], [0.01, 0.0], [0.0, 0.0]])
    kin = kinematics(np.zeros(5, np.int64), np.arange(5) / 15.0, v, hold_speed=0.3)
    np.testing.assert_allclose(kin.heading_deg, 90.0)


def test_holding_stays_inside_each_track_and_a_track_that_never_moves_has_no_heading() -> None:
    values = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    valid = np.array([False, True, False, False, False])
    track = np.array([0, 0, 0, 1, 1])
    out = hold_fill(values, valid, track)
    np.testing.assert_allclose(out[:3], 20.0)
    assert np.isnan(out[3:]).all()
    assert hold_fill(np.zeros(0), np.zeros(0, bool), np.zeros(0, np.int64)).size == 0


def _frame() -> pd.DataFrame:
    t = np.arange(4) / 15.0
    state = np.column_stack([1.5 * t, np.zeros(4), np.full(4, 1.5), np.zeros(4)])
    kin = kinematics(np.zeros(4, np.int64), t, state[:, 2:])
    return trajectories_frame(
        np.zeros(4, np.int64),
        np.zeros(4, np.int64),
        np.arange(4),
        t,
        state,
        kin.speed,
        kin.accel,
        kin.heading_deg,
        np.full((4, 2), 0.5),
    )


def test_the_trajectories_table_has_exactly_the_design_columns() -> None:
    assert tuple(_frame().columns) == TRAJECTORY_COLUMNS
    assert tuple(empty_trajectories().columns) == TRAJECTORY_COLUMNS and len(empty_trajectories()) == 0


def test_the_csv_round_trips(tmp_path: Path) -> None:
    df = _frame()
    write_trajectories(df, tmp_path / "trajectories.csv")
    back = read_trajectories(tmp_path / "trajectories.csv")
    pd.testing.assert_frame_equal(back, df, check_exact=False, atol=1e-4)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.drop(columns=["accel"]), "columns"),
        (lambda d: d.assign(**{"class": "dog"}), "unknown classes"),
        (lambda d: d.assign(t=d["t"][::-1].to_numpy()), "increasing time"),
    ],
)
def test_a_malformed_table_is_refused(change, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=message):
        check_trajectories(change(_frame()))


def test_summary_rows_give_class_times_length_speed_and_cameras() -> None:
    s = summarise(_frame(), {0: ["cam1", "cam3"]})
    assert tuple(s.columns) == SUMMARY_COLUMNS
    row = s.iloc[0]
    assert row["class"] == "person" and row["n_steps"] == 4 and row["cameras"] == "cam1,cam3"
    assert row["length_travelled_m"] == pytest.approx(0.3) and row["mean_speed_mps"] == pytest.approx(1.5)
    assert row["first_t"] == 0.0 and row["last_t"] == pytest.approx(0.2)
    assert len(summarise(empty_trajectories())) == 0
