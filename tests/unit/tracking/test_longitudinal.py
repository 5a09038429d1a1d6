"""The smoother of a vehicle's motion along its heading (core.tracking.longitudinal) and the heading re-hold."""

from __future__ import annotations

import numpy as np
import pytest

from core.classes import CLASS_INDEX
from core.tracking.heading import HeadingConfig, held_to_turn
from core.tracking.longitudinal import LongitudinalConfig, headings_at, smooth_along_heading
from core.tracking.smooth import smooth_batch

CAR, BUS, PERSON = CLASS_INDEX["car"], CLASS_INDEX["bus"], CLASS_INDEX["person"]
RATE = 15.0


def _smoothed(track: np.ndarray, t: np.ndarray, z: np.ndarray, sigma: float = 0.15, q: float = 3.0):  # type: ignore[no-untyped-def]
    n_tracks = int(track.max()) + 1 if track.size else 0
    R = np.tile(np.eye(2) * sigma**2, (t.size, 1, 1))
    return smooth_batch(track, t, z, R, np.full(n_tracks, q), np.full(n_tracks, 10.0), robust_passes=1)


def test_no_rows_and_no_kept_measurements_leave_the_states_as_they_are() -> None:
    empty = _smoothed(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2)))
    x, smoothed = smooth_along_heading(empty, np.zeros(0), np.zeros(0, np.int64))
    assert x.shape == (0, 4) and smoothed.shape == (0,)
    t = np.arange(30) / RATE
    sm = _smoothed(np.zeros(30, np.int64), t, np.column_stack([5.0 * t, np.zeros(30)]))
    without_z = type(sm)(sm.track, sm.t, sm.x, sm.P, sm.x_filt, sm.starts, sm.order, sm.R_meas, None)
    x, smoothed = smooth_along_heading(without_z, np.zeros(30), np.array([CAR]))
    np.testing.assert_array_equal(x, sm.x)
    assert not smoothed.any()


def test_a_straight_drive_keeps_its_speed_and_has_no_sideways_velocity() -> None:
    rng = np.random.default_rng(4)
    t = np.arange(90) / RATE
    heading = np.radians(30.0)
    u = np.array([np.cos(heading), np.sin(heading)])
    truth = np.outer(8.0 * t, u) + np.array([3.0, -2.0])
    z = truth + rng.normal(0.0, 0.15, truth.shape)
    sm = _smoothed(np.zeros(90, np.int64), t, z)
    x, _ = smooth_along_heading(sm, np.full(90, heading), np.array([CAR]))
    speed = x[:, 2:] @ u
    across = x[:, 2:] @ np.array([-u[1], u[0]])
    np.testing.assert_allclose(across, 0.0, atol=1e-12)
    cv_speed_err = np.abs(np.hypot(sm.x[:, 2], sm.x[:, 3]) - 8.0)
    # Inside the track (the ends have fewer measurements on one side), the speed is steadier than the
    # constant-velocity smoother's (q 3 on both axes) and close to the truth.
    inner = slice(15, 75)
    assert np.max(np.abs(speed[inner] - 8.0)) < 0.4
    assert np.sqrt(np.mean((speed[inner] - 8.0) ** 2)) < 0.75 * np.sqrt(np.mean(cv_speed_err[inner] ** 2))
    np.testing.assert_allclose(x[:, :2], truth, atol=0.2)


def test_a_ground_point_that_jumps_at_a_camera_hand_over_moves_the_speed_less() -> None:
    """A bus whose measured centre jumps 0.6 m ahead when a second camera starts to see it (its boxes
    explained with a class length that is not its own): the constant-velocity smoother turns the jump into a
    speed swing; along the heading, with a bus's small process noise, the swing is a fraction of it."""
    t = np.arange(120) / RATE
    z = np.column_stack([4.0 * t, np.zeros(120)])
    z[60:, 0] += 0.6
    sm = _smoothed(np.zeros(120, np.int64), t, z, sigma=0.1)
    x, _ = smooth_along_heading(sm, np.zeros(120), np.array([BUS]))
    cv_swing = np.max(np.abs(np.hypot(sm.x[:, 2], sm.x[:, 3]) - 4.0))
    swing = np.max(np.abs(x[:, 2] - 4.0))
    assert cv_swing > 1.0
    assert swing < 0.75 * cv_swing


def test_a_turn_at_constant_speed_is_followed_without_losing_speed() -> None:
    """A car rounding a 10-m radius at 6 m/s (3.6 m/s^2 centripetal): with the heading given, none of that is
    acceleration along the path, so the speed stays; the velocity is tangent to the arc."""
    rng = np.random.default_rng(7)
    t = np.arange(75) / RATE
    omega = 6.0 / 10.0
    ang = omega * t
    truth = np.column_stack([10.0 * np.sin(ang), 10.0 * (1.0 - np.cos(ang))])
    z = truth + rng.normal(0.0, 0.1, truth.shape)
    sm = _smoothed(np.zeros(75, np.int64), t, z, sigma=0.1)
    x, _ = smooth_along_heading(sm, ang.copy(), np.array([CAR]))
    speed = np.hypot(x[:, 2], x[:, 3])
    inner = slice(10, 65)
    assert np.max(np.abs(speed[inner] - 6.0)) < 0.3
    direction = np.arctan2(x[inner, 3], x[inner, 2])
    np.testing.assert_allclose(np.angle(np.exp(1j * (direction - ang[inner]))), 0.0, atol=1e-9)
    np.testing.assert_allclose(x[inner, :2], truth[inner], atol=0.15)


def test_a_reversing_vehicle_gets_a_negative_speed_along_its_heading() -> None:
    t = np.arange(45) / RATE
    z = np.column_stack([-2.0 * t, np.zeros(45)])
    sm = _smoothed(np.zeros(45, np.int64), t, z, sigma=0.05)
    x, _ = smooth_along_heading(sm, np.zeros(45), np.array([CAR]))  # faces east, moves west
    np.testing.assert_allclose(x[5:-5, 2], -2.0, atol=0.05)
    np.testing.assert_allclose(x[:, 3], 0.0, atol=1e-12)


def test_people_tracks_without_a_heading_and_classes_without_a_setting_are_left_alone() -> None:
    t = np.arange(30) / RATE
    track = np.repeat(np.arange(3), 30)
    tt = np.tile(t, 3)
    z = np.column_stack([np.tile(1.5 * t, 3) + np.repeat([0.0, 10.0, 20.0], 30), np.zeros(90)])
    sm = _smoothed(track, tt, z)
    heading = np.zeros(90)
    heading[30:32] = np.nan  # track 1: a heading missing somewhere
    x, smoothed = smooth_along_heading(sm, heading, np.array([PERSON, CAR, CAR]))
    np.testing.assert_array_equal(smoothed, [False, False, True])
    np.testing.assert_array_equal(x[:60], sm.x[:60])
    assert not np.array_equal(x[60:], sm.x[60:])
    only_cars, _ = smooth_along_heading(sm, heading, np.array([CAR, CAR, CAR]), LongitudinalConfig(process_noise={}))
    np.testing.assert_array_equal(only_cars, sm.x)


def test_headings_are_interpolated_across_north_and_held_beyond_a_tracks_ends() -> None:
    track_rows = np.array([0, 0, 0, 1, 1])
    t_rows = np.array([0.0, 1.0, 2.0, 0.0, 1.0])
    heading = np.radians([350.0, 10.0, 30.0, 90.0, np.nan])
    track = np.array([0, 0, 0, 0, 1, 2])
    t = np.array([-1.0, 0.5, 1.5, 5.0, 0.0, 0.0])
    out = np.degrees(headings_at(track_rows, t_rows, heading, track, t))
    np.testing.assert_allclose(out[:4], [-10.0, 0.0, 20.0, 30.0], atol=1e-9)
    assert out[4] == pytest.approx(90.0)
    assert np.isnan(out[5])  # no such track
    assert headings_at(track_rows[:0], t_rows[:0], heading[:0], track, t).shape == (6,)


def test_a_heading_held_again_at_a_lower_speed_turns_no_faster_than_the_class_can() -> None:
    cfg = HeadingConfig()
    t = np.arange(10) / RATE
    heading = np.radians(np.r_[np.zeros(5), np.full(5, 20.0)])  # a 20-degree step
    speed = np.full(10, 3.0)
    held = held_to_turn(np.zeros(10, np.int64), t, heading, speed, np.full(10, CAR), cfg)
    bound = min(3.0 / 5.0, cfg.max_lateral_mps2 / 3.0) / RATE + cfg.spin_rad_s / RATE
    assert np.max(np.abs(np.diff(held))) <= bound + 1e-12
    assert held[0] < heading[5] and held[-1] > 0.0
    with_nan = heading.copy()
    with_nan[3] = np.nan
    out = held_to_turn(np.zeros(10, np.int64), t, with_nan, speed, np.full(10, CAR), cfg)
    assert np.isnan(out[3]) and np.isfinite(np.delete(out, 3)).all()
