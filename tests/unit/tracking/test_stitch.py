"""Gap bridging between tracklets, and stitching of overlapping chunks."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from core.classes import PERSON
from core.tracking.kinematics import kinematics
from core.tracking.smooth import smooth_batch
from core.tracking.stitch import LinkConfig, chunk_bounds, link_tracklets, stitch_chunks, track_ends_of
from core.tracking.trajectories import TRAJECTORY_COLUMNS, trajectories_frame


def test_chunks_cover_the_recording_with_overlap() -> None:
    assert chunk_bounds(0.0, 25.0, 10.0, 2.0) == [(0.0, 12.0), (10.0, 22.0), (20.0, 25.0)]
    assert chunk_bounds(0.0, 5.0, 10.0, 2.0) == [(0.0, 5.0)]
    with pytest.raises(ValueError):
        chunk_bounds(0.0, 5.0, 0.0, 1.0)


def _walk(tid: int, t: np.ndarray, x0: float, vx: float, y: float) -> pd.DataFrame:
    state = np.column_stack([x0 + vx * t, np.full(t.size, y), np.full(t.size, vx), np.zeros(t.size)])
    kin = kinematics(np.full(t.size, tid), t, state[:, 2:])
    return trajectories_frame(
        np.full(t.size, tid),
        np.full(t.size, PERSON),
        np.rint(t * 15).astype(np.int64),
        t,
        state,
        kin.speed,
        kin.accel,
        kin.heading_deg,
        np.full((t.size, 2), 0.5),
    )


def test_stitching_two_overlapping_chunks_yields_one_id_per_road_user() -> None:
    t_a, t_b = np.arange(0, 181) / 15.0, np.arange(150, 330) / 15.0  # overlap 10-12 s
    a = pd.concat([_walk(0, t_a, 0.0, 1.2, 0.0), _walk(1, t_a, 0.0, 1.2, 3.0)])
    # In chunk b the same two people have other local ids (and one newcomer).
    b = pd.concat([_walk(7, t_b, 0.0, 1.2, 3.0), _walk(4, t_b, 0.0, 1.2, 0.0), _walk(9, t_b[60:], 30.0, -1.0, 8.0)])
    df, cams = stitch_chunks([a, b], [(0.0, 12.0), (10.0, 22.0)], cameras=[{0: {"cam1"}, 1: {"cam2"}}, {4: {"cam3"}}])
    assert tuple(df.columns) == TRAJECTORY_COLUMNS
    assert df["track_id"].nunique() == 3
    for y in (0.0, 3.0):
        rows = df[np.isclose(df["y"], y)]
        assert rows["track_id"].nunique() == 1
        assert np.all(np.diff(rows["frame"].to_numpy()) == 1)  # no duplicate or missing step at the seam
        np.testing.assert_allclose(rows["accel"], 0.0, atol=1e-9)
    joined = int(df[np.isclose(df["y"], 0.0)]["track_id"].iloc[0])
    assert cams[joined] == {"cam1", "cam3"}


def test_chunks_with_no_tracks_stitch_to_an_empty_table() -> None:
    empty = _walk(0, np.zeros(0), 0.0, 1.0, 0.0)
    df, cams = stitch_chunks([empty, empty], [(0.0, 12.0), (10.0, 20.0)])
    assert len(df) == 0
    assert cams == {}


def test_a_track_that_reappears_where_its_motion_predicts_is_linked() -> None:
    t1, t2 = np.arange(0, 30) / 15.0, np.arange(75, 110) / 15.0  # a 3 s gap
    t3 = np.arange(75, 110) / 15.0
    tr = np.r_[np.zeros(t1.size), np.ones(t2.size), np.full(t3.size, 2)].astype(np.int64)
    t = np.r_[t1, t2, t3]
    z = np.r_[
        np.column_stack([1.3 * t1, np.zeros(t1.size)]),
        np.column_stack([1.3 * t2, np.zeros(t2.size)]),
        np.column_stack([1.3 * t3, np.full(t3.size, 6.0)]),
    ]  # someone else, 6 m away
    R = np.tile(np.eye(2) * 0.01, (t.size, 1, 1))
    q, v0 = np.full(3, 0.5), np.full(3, 1.5)
    sm = smooth_batch(tr, t, z, R, q, v0)
    ids = link_tracklets(track_ends_of(sm, q, v0), np.full(3, PERSON), q)
    assert ids[0] == ids[1] != ids[2]


def test_the_bridge_of_a_steady_or_uniformly_braking_motion_has_its_true_acceleration() -> None:
    from core.tracking.stitch import bridge_acceleration

    steady = bridge_acceleration(np.array([[0.0, 0.0, 8.0, 0.0]]), np.array([[40.0, 0.0, 8.0, 0.0]]), np.array([5.0]))
    assert steady[0] == pytest.approx(0.0, abs=1e-9)
    # Braking at 1.5 m/s^2 from 8 m/s for 4 s: 20 m on, at 2 m/s.
    braking = bridge_acceleration(np.array([[0.0, 0.0, 8.0, 0.0]]), np.array([[20.0, 0.0, 2.0, 0.0]]), np.array([4.0]))
    assert braking[0] == pytest.approx(1.5)
    # Turning round: 8 m/s east, then 5 s later 45 m on moving west at 2 m/s.
    back = bridge_acceleration(np.array([[0.0, 0.0, 8.0, 0.0]]), np.array([[45.0, 0.0, -2.0, 0.0]]), np.array([5.0]))
    assert back[0] > 9.0


def _two_vehicle_pieces(successor_vy: float, successor_y0: float) -> list[int]:
    """A car driving north at 8 m/s for 3 s, then (after a 5 s gap) a piece near where it should be."""
    from core.classes import CLASS_INDEX

    t1 = np.arange(0, 45) / 15.0
    t2 = 8.0 + np.arange(0, 45) / 15.0
    tr = np.r_[np.zeros(t1.size), np.ones(t2.size)].astype(np.int64)
    t = np.r_[t1, t2]
    z = np.r_[
        np.column_stack([np.zeros(t1.size), 8.0 * t1]),
        np.column_stack([np.full(t2.size, -1.5), successor_y0 + successor_vy * (t2 - 8.0)]),
    ]
    R = np.tile(np.eye(2) * 0.04, (t.size, 1, 1))
    q, v0 = np.full(2, 3.0), np.full(2, 10.0)
    sm = smooth_batch(tr, t, z, R, q, v0)
    ids = link_tracklets(track_ends_of(sm, q, v0), np.full(2, CLASS_INDEX["car"]), q)
    return [int(i) for i in ids]


def test_a_vehicle_piece_that_goes_on_where_and_how_the_car_left_is_linked() -> None:
    ids = _two_vehicle_pieces(successor_vy=8.0, successor_y0=63.0)  # the car is at 64 m at t = 8 s
    assert ids[0] == ids[1]


def test_a_piece_moving_back_in_the_next_lane_is_not_the_car_that_left() -> None:
    # Where the straight-line prediction puts the car (64 m), but driving south at 2 m/s: no car turns round
    # like that in 5 s; the position gates alone took it (a truck's track once became the opposing queue's car).
    ids = _two_vehicle_pieces(successor_vy=-2.0, successor_y0=62.0)
    assert ids[0] != ids[1]


def test_a_short_gap_is_bridged_whatever_the_noise_at_the_ends_makes_its_acceleration() -> None:
    from core.classes import CLASS_INDEX
    from core.tracking.stitch import TrackEnds

    # A car at 5 m/s seen again 0.1 s later 0.4 m off its straight line (box noise): the bridge "needs"
    # hundreds of m/s^2, but over 0.1 s that is noise, not driving.
    x_end = np.array([[0.0, 0.0, 0.0, 5.0], [np.nan] * 4])
    x_start = np.array([[np.nan] * 4, [0.4, 0.5, 0.0, 5.0]])
    cov = np.tile(np.diag([0.09, 0.09, 1.0, 1.0]), (2, 1, 1))
    ends = TrackEnds(
        t_start=np.array([-3.0, 0.1]), x_start=np.where(np.isnan(x_start), x_end[::-1], x_start), P_start=cov,
        t_end=np.array([0.0, 3.0]), x_end=np.where(np.isnan(x_end), x_start[::-1], x_end), P_end=cov,
    )  # fmt: skip
    from core.tracking.stitch import bridge_acceleration

    assert bridge_acceleration(ends.x_end[[0]], ends.x_start[[1]], np.array([0.1]))[0] > 100.0
    q = np.full(2, 3.0)
    ids = link_tracklets(ends, np.full(2, CLASS_INDEX["car"]), q)
    assert ids[0] == ids[1]
    strict = link_tracklets(ends, np.full(2, CLASS_INDEX["car"]), q, LinkConfig(accel_min_gap_s=0.0))
    assert strict[0] != strict[1]  # what the gate alone would do
