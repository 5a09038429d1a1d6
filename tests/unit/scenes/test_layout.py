"""The harness's vehicle paths: turns a steered vehicle can drive, ending in the lanes they were drawn for."""

from __future__ import annotations

import numpy as np
import pytest

from simulation.layout import LANE_W, TRANSITION_SHARE, turn_tangent, vehicle_path


def _curvature(path) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(K-1,) signed curvature between samples, 1/m."""
    return np.diff(np.unwrap(path.heading)) / np.diff(path.s)


@pytest.mark.parametrize(("lane", "movement", "radius", "turn"), [(1, "right", 6.0, -90.0), (0, "left", 8.75, 90.0)])
def test_a_turn_eases_in_and_out_and_keeps_its_tightest_radius(lane: int, movement: str, radius: float, turn: float):  # type: ignore[no-untyped-def]
    path = vehicle_path(0, lane, movement)
    kappa = _curvature(path)
    assert np.degrees(np.unwrap(path.heading)[-1] - path.heading[0]) == pytest.approx(turn, abs=1e-6)
    assert 1.0 / np.abs(kappa).max() == pytest.approx(radius, rel=0.01)  # the tightest radius as drawn
    # No jump: from one 0.25 m sample to the next the curvature changes by at most a clothoid's step.
    transition_m = 2.0 * TRANSITION_SHARE * np.radians(abs(turn)) * radius
    assert np.abs(np.diff(kappa)).max() <= 1.5 * (1.0 / radius) / transition_m * 0.26
    # A circular arc would jump from 0 to 1/R at once: 1/6 m in one step for the right turn.
    assert np.abs(np.diff(kappa)).max() < 0.1 / radius


def test_turns_start_and_end_on_their_lane_lines() -> None:
    right = vehicle_path(0, 1, "right")
    assert right.points[0, 1] == pytest.approx(-1.5 * LANE_W) and right.points[-1, 0] == pytest.approx(-1.5 * LANE_W)
    left = vehicle_path(0, 0, "left")
    assert left.points[0, 1] == pytest.approx(-0.5 * LANE_W) and left.points[-1, 0] == pytest.approx(0.5 * LANE_W)
    # Positions and headings agree: each step goes the way the heading says.
    for path in (right, left):
        step = np.diff(path.points, axis=0)
        along = np.arctan2(step[:, 1], step[:, 0])
        assert np.degrees(np.abs(np.angle(np.exp(1j * (along - path.heading[:-1]))))).max() < 1.5


def test_a_turn_without_transitions_is_the_circular_arc() -> None:
    assert turn_tangent(6.0, np.pi / 2, share=0.0) == pytest.approx(6.0, rel=1e-6)
    assert turn_tangent(6.0, np.pi / 2) > 6.0  # the transitions start the turn earlier
