"""Kinematics per step, the Trajectories table and its summary rows."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import core.measures
from core.measures import validation
from core.tracking.kinematics import hold_fill, kinematics
from core.tracking.trajectories import (
    NUMERIC_COLUMNS,
    REQUIRED_COLUMNS,
    ROUNDED_DECIMALS,
    SUMMARY_COLUMNS,
    TRAJECTORY_COLUMNS,
    check_trajectories,
    empty_trajectories,
    read_trajectories,
    read_trajectories_table,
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
    assert tuple(empty_trajectories().columns) == TRAJECTORY_COLUMNS
    assert len(empty_trajectories()) == 0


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


def test_the_measures_take_the_trajectories_columns_from_here() -> None:
    assert core.measures.COLUMNS is TRAJECTORY_COLUMNS
    assert core.measures.REQUIRED_COLUMNS is REQUIRED_COLUMNS
    assert validation.NUMERIC_COLUMNS is NUMERIC_COLUMNS
    assert TRAJECTORY_COLUMNS[2:] == NUMERIC_COLUMNS


def test_the_pipelines_file_has_every_float_with_four_decimals(tmp_path: Path) -> None:
    write_trajectories(_frame(), tmp_path / "t.csv")
    lines = (tmp_path / "t.csv").read_bytes().split(b"\n")
    assert lines[0] == ",".join(TRAJECTORY_COLUMNS).encode()
    assert lines[2] == b"0,person,0.0667,1,0.1000,0.0000,1.5000,0.0000,1.5000,0.0000,0.0000,0.5000,0.5000"


def test_the_rounded_form_rounds_per_column_and_keeps_the_cameras_column(tmp_path: Path) -> None:
    df = _frame().assign(cameras="cam1;cam2")
    write_trajectories(df, tmp_path / "t.csv", decimals=ROUNDED_DECIMALS)
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[0] == ",".join([*TRAJECTORY_COLUMNS, "cameras"])
    assert lines[2] == "0,person,0.066667,1,0.1,0.0,1.5,0.0,1.5,0.0,0.0,0.5,0.5,cam1;cam2"


def test_a_column_out_of_place_is_not_written(tmp_path: Path) -> None:
    df = _frame()
    with pytest.raises(ValueError, match="columns"):
        write_trajectories(df[["class", *TRAJECTORY_COLUMNS[:1], *TRAJECTORY_COLUMNS[2:]]], tmp_path / "t.csv")
    with pytest.raises(ValueError, match="columns"):
        write_trajectories(df.assign(note="x"), tmp_path / "t.csv")


def test_the_reader_turns_integer_ids_into_integers_and_keeps_other_ids_as_text() -> None:
    text = "track_id,class,t,x,y,cameras\n7,car,0,1,2,cam1\n7,car,0.1,1,2,\n12,car,0,5,5,cam2\n"
    df = read_trajectories_table(io.StringIO(text))
    assert df["track_id"].dtype == np.int64
    assert df["track_id"].tolist() == [7, 7, 12]
    assert df["cameras"][0] == "cam1"
    assert pd.isna(df["cameras"][1])
    assert read_trajectories_table(io.StringIO(text), integer_ids=False)["track_id"].tolist() == ["7", "7", "12"]
    zeros = read_trajectories_table(io.StringIO(text.replace("\n12,", "\n012,")))
    assert zeros["track_id"].tolist() == ["7", "7", "012"]
    assert list(read_trajectories_table(io.StringIO(text), columns=["track_id", "t"]).columns) == ["track_id", "t"]


def test_an_empty_file_is_an_empty_data_error() -> None:
    with pytest.raises(pd.errors.EmptyDataError):
        read_trajectories_table(io.StringIO(""))


def test_summary_rows_give_class_times_length_speed_and_cameras() -> None:
    s = summarise(_frame(), {0: ["cam1", "cam3"]})
    assert tuple(s.columns) == SUMMARY_COLUMNS
    row = s.iloc[0]
    assert row["class"] == "person"
    assert row["n_steps"] == 4
    assert row["cameras"] == "cam1,cam3"
    assert row["length_travelled_m"] == pytest.approx(0.3)
    assert row["mean_speed_mps"] == pytest.approx(1.5)
    assert row["first_t"] == 0.0
    assert row["last_t"] == pytest.approx(0.2)
    assert len(summarise(empty_trajectories())) == 0


def test_each_step_names_the_cameras_whose_detections_it_used_and_a_bridged_step_none() -> None:
    from core.tracking.trajectories import step_cameras

    # Track 0 at slots 3, 4, 5 (10 Hz): seen by both cameras at slot 3 (capture times 0.31 s and 0.29 s: a
    # sync offset), by nobody at 4 (bridged), by cam b at 5. Track 1 at slot 3: seen by nobody.
    out = step_cameras(
        np.array([0, 0, 0, 1]),
        np.array([3, 4, 5, 3]),
        np.array([0, 0, 0]),
        np.array([0.31, 0.29, 0.52]),
        np.array([0, 1, 1]),
        ["a", "b"],
        10.0,
        0.0,
    )
    assert out.tolist() == ["a;b", "", "b", ""]
    empty = step_cameras(
        np.array([0]), np.array([0]), np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), ["a"], 10.0, 0.0
    )
    assert empty.tolist() == [""]
