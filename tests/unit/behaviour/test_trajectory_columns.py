"""The trajectories file's optional orientation columns: one schema, a round trip, ignored by the measures."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd

from core.measures import read_trajectories, write_trajectories
from core.tracking.trajectories import OPTIONAL_COLUMNS, ORIENTATION_COLUMNS, TRAJECTORY_COLUMNS, file_columns


def _table(with_orientation: bool) -> pd.DataFrame:
    t = np.arange(4) / 10.0
    df = pd.DataFrame(
        {
            "track_id": [1] * 4 + [2] * 4,
            "class": ["person"] * 4 + ["car"] * 4,
            "t": np.r_[t, t],
            "frame": np.r_[np.arange(4), np.arange(4)],
            "x": np.r_[1.2 * t, 10.0 * t],
            "y": np.r_[np.zeros(4), np.full(4, 5.0)],
        }
    )
    if with_orientation:
        df["body_heading_deg"] = [0.5, 1.0, np.nan, 359.5] + [np.nan] * 4
        df["head_heading_deg"] = [30.0, 31.0, np.nan, 40.0] + [np.nan] * 4
        df["orientation_conf"] = [0.9, 0.8, np.nan, 0.5] + [np.nan] * 4
    return df


def test_orientation_columns_are_optional_columns_of_the_one_schema() -> None:
    assert OPTIONAL_COLUMNS[-3:] == ORIENTATION_COLUMNS
    assert file_columns(pd.DataFrame(columns=[*TRAJECTORY_COLUMNS, *ORIENTATION_COLUMNS]))[-3:] == ORIENTATION_COLUMNS


def test_round_trip_keeps_the_orientation() -> None:
    traj = read_trajectories(io.StringIO(_table(True).to_csv(index=False)))
    assert traj.orientation is not None
    out = io.StringIO()
    write_trajectories(traj, out)
    back = pd.read_csv(io.StringIO(out.getvalue()))
    assert list(back.columns[-3:]) == list(ORIENTATION_COLUMNS)
    pd.testing.assert_series_equal(back["body_heading_deg"], _table(True)["body_heading_deg"], check_names=False)
    assert back["orientation_conf"].isna().sum() == 5


def test_a_file_without_them_reads_and_writes_as_before() -> None:
    plain = read_trajectories(io.StringIO(_table(False).to_csv(index=False)))
    with_o = read_trajectories(io.StringIO(_table(True).to_csv(index=False)))
    assert plain.orientation is None
    np.testing.assert_array_equal(plain.speed, with_o.speed)  # the measures' columns do not depend on them
    out = io.StringIO()
    write_trajectories(plain, out)
    assert "body_heading_deg" not in out.getvalue()
