"""Safe / Watch / Risk around yielding vehicles and walking pedestrians: the vehicle's path continues straight
on beyond its last position, a stopped vehicle's time to the pedestrian does not hang on its speed noise, and a
walking pedestrian faces where they walk (docs/pedestrian-attention.md)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from core.behaviour.attention import RISK, SAFE, WATCH, Attention, AttentionConfig, analyse, path_geometry

DT = 0.1
T: npt.NDArray[np.float64] = np.arange(100, dtype=np.float64) * DT  # 10 s


def test_the_path_continues_straight_on_beyond_the_last_position() -> None:
    veh = np.array([[-1.0, 0.0], [0.0, 0.0]])
    ped = np.array([[5.0, 1.0], [5.0, 1.0]])
    dist, along, nearest = path_geometry(ped, veh, ahead_m=10.0)
    assert dist == pytest.approx([1.0, 1.0])
    assert along == pytest.approx([6.0, 5.0])
    assert nearest[0] == pytest.approx([5.0, 0.0])
    # Without the extension the path ends at the vehicle's last position.
    assert path_geometry(ped, veh)[0] == pytest.approx([np.hypot(5.0, 1.0)] * 2)
    # A vehicle that never moved half a metre has no direction to continue in.
    still = np.array([[0.0, 0.0], [0.1, 0.0]])
    assert path_geometry(ped, still, ahead_m=10.0)[0][1] == pytest.approx(np.hypot(4.9, 1.0))


def _yielding(speed_noise: np.ndarray, config: AttentionConfig | None = None) -> Attention:
    """A car drives east along y = 0 and stops with its centre at x = -4 (short of a crosswalk at x = 0) at
    t = 2 s, and stays; a pedestrian crosses the crosswalk northbound at 1.4 m/s from y = -4 from t = 2 s: their
    attention analysis."""
    x = np.where(T < 2.0, -4.0 - 5.0 * (2.0 - T), -4.0)
    car = np.column_stack([x, np.zeros_like(T)])
    speed = np.where(T < 2.0, 5.0, speed_noise)
    y = np.where(T < 2.0, -4.0, -4.0 + 1.4 * (T - 2.0))
    ped = np.column_stack([np.zeros_like(T), y])
    vel = np.column_stack([np.zeros_like(T), np.where(T < 2.0, 0.0, 1.4)])
    body = np.full_like(T, 90.0)
    return analyse(T, ped, vel, body, body, np.full_like(T, 0.9), car, speed, 0.9, config=config)


def test_a_pedestrian_in_front_of_a_yielding_car_is_watch_whatever_its_speed_noise() -> None:
    stopped = _yielding(np.zeros_like(T))
    noisy = _yielding(np.where(np.arange(T.size) % 2 == 0, 0.0, 0.15))
    for a in (stopped, noisy):
        assert a.entry is not None  # in front of the car: on its way through the crosswalk
        assert T[a.entry] == pytest.approx(2.0 + (4.0 - 1.4) / 1.4, abs=DT)
        assert a.worst == WATCH  # not Risk: the car is not moving toward them
    np.testing.assert_array_equal(stopped.level, noisy.level)
    # Without the path's continuation the crossing is 4 m from the stopped car: never in its path.
    short = _yielding(np.zeros_like(T), AttentionConfig(path_ahead_m=0.0))
    assert short.entry is None


def test_a_walker_along_the_kerb_faces_where_they_walk_not_the_shoulders_noise() -> None:
    """A pedestrian walks east along the sidewalk 2.5 m from a lane a car drives along (y = 0, 10 m/s); the
    shoulders' estimate swings 40 degrees toward the road and back."""
    ped = np.column_stack([-5.0 + 1.3 * T, np.full_like(T, -2.5)])
    vel = np.column_stack([np.full_like(T, 1.3), np.zeros_like(T)])
    body = np.where(np.arange(T.size) % 10 < 7, 40.0, 0.0)  # 40 degrees toward the road for 0.7 s in 1 s
    car = np.column_stack([-60.0 + 10.0 * T, np.zeros_like(T)])
    a = analyse(T, ped, vel, body, body, np.full_like(T, 0.9), car, np.full_like(T, 10.0), 0.9)
    approaching = car[:, 0] < ped[:, 0]
    assert a.entry is None and (a.level[approaching] == SAFE).all() and a.worst == SAFE
    # Standing at the kerb turned toward the road (north), the body is what says so: Watch.
    standing = analyse(T, np.column_stack([np.zeros_like(T), np.full_like(T, -2.5)]), np.zeros((T.size, 2)),
                       np.full_like(T, 80.0), np.full_like(T, 80.0), np.full_like(T, 0.9), car,
                       np.full_like(T, 10.0), 0.9)  # fmt: skip
    assert standing.worst == WATCH
    assert RISK not in standing.level
