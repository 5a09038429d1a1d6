"""Looked toward the vehicle before stepping out, and Safe / Watch / Risk, on constructed interactions."""

from __future__ import annotations

import numpy as np
import pytest

from core.behaviour.attention import RISK, SAFE, WATCH, analyse, held_level, path_geometry

DT = 0.1
T = np.arange(120) * DT  # 12 s


def _crossing(head_deg: np.ndarray, head_conf: float = 0.9) -> tuple:
    """A pedestrian waits 3 s at the kerb (y = -3) facing north, then walks north at 1.5 m/s across a
    car's lane (y = 0); the car drives east along y = 0 at 12 m/s from x = -100 (reaching x = 0 at 8.3 s)."""
    y = np.where(T < 3.0, -3.0, -3.0 + 1.5 * (T - 3.0))
    ped = np.column_stack([np.zeros_like(T), y])
    vel = np.column_stack([np.zeros_like(T), np.where(T < 3.0, 0.0, 1.5)])
    car = np.column_stack([-100.0 + 12.0 * T, np.zeros_like(T)])
    body = np.full_like(T, 90.0)
    return T, ped, vel, body, head_deg, np.full_like(T, head_conf), car, np.full_like(T, 12.0), 0.9


def test_looked_n_seconds_before_stepping_out() -> None:
    # The head turns west (toward the car, bearing ~180°) from 1.0 s to 2.0 s, then faces north.
    head = np.where((T >= 1.0) & (T <= 2.0), 175.0, 90.0)
    a = analyse(*_crossing(head))
    # The pedestrian is within 0.9 + 0.5 m of the lane from y = -1.4, i.e. at 3 + 1.6/1.5 s.
    assert a.entry is not None and T[a.entry] == pytest.approx(4.1, abs=DT)
    assert a.looked is True
    assert a.seconds_before == pytest.approx(T[a.entry] - 2.0, abs=1e-9)
    assert a.sentence() == f"looked toward the vehicle {a.seconds_before:.1f} s before stepping out"


def test_did_not_look_and_unknown() -> None:
    a = analyse(*_crossing(np.full_like(T, 90.0)))
    assert a.looked is False and a.seconds_before is None
    assert a.sentence() == "did not look toward the vehicle before stepping out"
    u = analyse(*_crossing(np.full_like(T, np.nan), head_conf=0.0))
    assert u.looked is None and u.sentence() == "orientation unknown before stepping out"


def test_levels_safe_watch_risk() -> None:
    a = analyse(*_crossing(np.full_like(T, 90.0)))
    # At the kerb 3 m from the lane facing it: the car 8.3 s away, Safe; 5.8 s away, Watch.
    assert a.level[0] == SAFE
    assert a.level[25] == WATCH
    # Entering the lane with the car 4.2 s away: Watch; still in it when the car is under 3 s away: Risk.
    assert a.entry is not None and a.level[a.entry] == WATCH
    assert a.level[round(5.5 / DT)] == RISK and a.worst == RISK
    # Facing along the lane (parallel to the car path, east), at the kerb: Safe throughout the wait.
    args = list(_crossing(np.full_like(T, 90.0)))
    args[3] = np.full_like(T, 0.0)
    parallel = analyse(*args)
    assert (parallel.level[T < 3.0] == SAFE).all()


def test_no_entry_and_empty() -> None:
    args = list(_crossing(np.full_like(T, 90.0)))
    args[1] = np.column_stack([np.zeros_like(T), np.full_like(T, -6.0)])  # stays 6 m from the lane
    args[2] = np.zeros((T.size, 2))
    a = analyse(*args)
    assert a.entry is None and a.looked is None and a.worst == SAFE
    assert a.sentence() == "did not enter the vehicle's path"
    e = np.zeros(0)
    empty = analyse(e, np.zeros((0, 2)), np.zeros((0, 2)), e, e, e, np.zeros((0, 2)), e, 0.9)
    assert empty.entry is None and empty.worst == SAFE


def test_path_geometry_distance_along_the_path_ahead() -> None:
    veh = np.column_stack([np.arange(5.0), np.zeros(5)])
    ped = np.array([[2.0, 1.0], [2.0, 1.0], [2.0, 1.0], [2.0, 1.0], [2.0, 1.0]])
    dist, along, _ = path_geometry(ped, veh)
    assert dist[:3] == pytest.approx([1.0, 1.0, 1.0]) and along[:3] == pytest.approx([2.0, 1.0, 0.0])
    assert dist[4] == pytest.approx(np.hypot(2.0, 1.0))  # the car has passed: its path ahead is behind her


def test_the_interactions_level_is_the_worst_held_for_half_a_second() -> None:
    t = np.arange(20) * DT
    blip = np.zeros(20, np.int64)
    blip[5] = WATCH  # one step across the threshold
    assert held_level(t, blip, 0.5) == SAFE
    blip[5:10] = WATCH  # 0.5 s of Watch
    blip[7] = RISK
    assert held_level(t, blip, 0.5) == WATCH
    assert held_level(t[:2], np.array([SAFE, RISK]), 0.5) == RISK  # shorter than the hold: its worst step
    assert held_level(np.zeros(0), np.zeros(0, np.int64), 0.5) == SAFE
