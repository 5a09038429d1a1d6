"""The harness's simulated detector: the part of a box that nearer road users leave visible."""

from __future__ import annotations

import numpy as np

from simulation.render import VISIBLE_GRID, visible_part


def test_a_box_half_hidden_on_the_left_keeps_its_right_half() -> None:
    full = np.array([[100.0, 50.0, 200.0, 100.0]])
    occ = np.array([[[0.0, 0.0, 150.0, 400.0]]])  # a nearer car's box over the left half, top to bottom
    np.testing.assert_allclose(visible_part(full, occ), [[150.0, 50.0, 200.0, 100.0]])


def test_a_box_hidden_at_its_bottom_corner_only_keeps_its_extent() -> None:
    full = np.array([[100.0, 50.0, 200.0, 100.0]])
    occ = np.array([[[0.0, 80.0, 130.0, 400.0]]])  # the lower left corner: every row and column still shows
    np.testing.assert_allclose(visible_part(full, occ), full)


def test_no_occluder_or_a_wholly_hidden_box_is_left_whole_and_no_box_gives_none() -> None:
    full = np.array([[100.0, 50.0, 200.0, 100.0], [10.0, 10.0, 20.0, 30.0]])
    occ = np.array([[[np.nan] * 4], [[0.0, 0.0, 50.0, 50.0]]])
    np.testing.assert_allclose(visible_part(full, occ), full)
    assert visible_part(np.zeros((0, 4)), np.zeros((0, 1, 4))).shape == (0, 4)


def test_the_cut_is_cell_accurate() -> None:
    full = np.array([[0.0, 0.0, 100.0, 10.0]])
    occ = np.array([[[0.0, -5.0, 37.0, 15.0]]])  # covers 37 % from the left
    cell = 100.0 / VISIBLE_GRID
    left = visible_part(full, occ)[0, 0]
    assert 37.0 - cell <= left <= 37.0 + cell
