"""Vehicle footprints: from corner points, completed from heading and class size, refitted boxes."""

from __future__ import annotations

import numpy as np
import pytest

from core.fusion.footprint import (
    Footprint,
    cuboid_corners,
    footprint_from_points,
    heading_costs,
    rectangle_corners,
    rectangle_iou,
    refine_centres,
)
from core.fusion.mapping import mappings_from_site
from simulation.cameras import default_rigs
from simulation.generate import site_dict
from simulation.layout import default_layout


def test_a_footprint_from_its_four_corners_equals_the_truth() -> None:
    truth = Footprint(np.array([3.0, -2.0]), np.radians(30.0), 4.6, 1.9)
    fp = footprint_from_points(truth.corners(), "car")
    assert fp is not None
    np.testing.assert_allclose(fp.centre, truth.centre, atol=1e-4)
    assert fp.length == pytest.approx(4.6, abs=1e-4)
    assert fp.width == pytest.approx(1.9, abs=1e-4)
    assert np.cos(2 * (fp.heading - truth.heading)) == pytest.approx(1.0)  # up to front/back
    assert fp.measured == (True, True)


def test_with_the_heading_given_the_four_corners_give_the_same_rectangle() -> None:
    truth = Footprint(np.array([0.0, 5.0]), 1.0, 12.0, 2.5)
    fp = footprint_from_points(truth.corners(), "bus", heading=1.0)
    assert fp is not None
    np.testing.assert_allclose(fp.corners(), truth.corners(), atol=1e-9)


def test_the_hidden_side_is_completed_away_from_the_camera_with_class_dimensions() -> None:
    # A car heading east, only its south (near) edge seen by a camera to the south.
    near_edge = np.array([[-2.25, -0.9], [2.25, -0.9]])
    fp = footprint_from_points(near_edge, "car", heading=0.0, camera_xy=np.array([0.0, -20.0]))
    assert fp is not None
    np.testing.assert_allclose(fp.centre, [0.0, 0.0], atol=1e-9)
    assert (fp.length, fp.width) == pytest.approx((4.5, 1.8))
    assert fp.measured == (True, False)


def test_one_point_without_a_heading_is_not_enough() -> None:
    assert footprint_from_points(np.array([[1.0, 2.0]]), "car") is None
    assert footprint_from_points(np.zeros((0, 2)), "car", heading=0.0) is None


def test_rectangle_iou_of_identical_disjoint_and_half_shifted_rectangles() -> None:
    a = rectangle_corners(np.zeros((3, 2)), np.zeros(3), np.full(3, 4.0), np.full(3, 2.0))
    centres = np.array([[0.0, 0.0], [10.0, 0.0], [2.0, 0.0]])
    b = rectangle_corners(centres, np.zeros(3), np.full(3, 4.0), np.full(3, 2.0))
    np.testing.assert_allclose(rectangle_iou(a, b), [1.0, 0.0, 1.0 / 3.0], atol=1e-5)


def test_a_class_sized_box_is_refitted_to_its_detected_box() -> None:
    rig = default_rigs()[0]
    mapping = mappings_from_site(site_dict(default_layout(), (rig,)))["cam1"]
    centre = np.array([[2.0, 3.0], [-6.0, -2.0]])
    heading = np.array([0.3, 2.0])
    dims = np.array([[4.5, 1.8, 1.5], [12.0, 2.5, 3.2]])
    px = mapping.project_world(cuboid_corners(centre, heading, dims).reshape(-1, 3)).reshape(-1, 8, 2)
    box = np.concatenate([px.min(axis=1), px.max(axis=1)], axis=1)
    start = centre + np.array([[0.6, -0.4], [-0.5, 0.7]])
    got, cov, ok = refine_centres(mapping.project_world, box, start, heading, dims, mapping.image_size, iterations=3)
    assert ok.all()
    np.testing.assert_allclose(got, centre, atol=0.02)
    assert np.all(np.linalg.eigvalsh(cov) > 0)


@pytest.mark.parametrize("true_deg", [0.0, 37.5, 90.0, 135.0])
def test_the_box_shape_tells_the_axis_of_a_vehicle_that_never_moved(true_deg: float) -> None:
    # A standing car seen by each of the harness's three cameras: the candidate axis whose
    # class-sized box explains the detected boxes best (summed over the cameras) is its own.
    rigs = default_rigs()
    mappings = mappings_from_site(site_dict(default_layout(), rigs))
    centre = np.array([[4.0, -3.0]])
    dims = np.array([[4.5, 1.8, 1.5]])
    candidates = np.radians(np.arange(0.0, 180.0, 7.5))
    total = np.zeros(candidates.size)
    for rig in rigs:
        m = mappings[rig.name]
        px = m.project_world(cuboid_corners(centre, np.radians([true_deg]), dims).reshape(-1, 3)).reshape(-1, 8, 2)
        box = np.concatenate([px.min(axis=1), px.max(axis=1)], axis=1)
        # The first-pass position is off by half a metre; the refit inside takes care of it.
        total += heading_costs(m.project_world, box, centre + 0.5, dims, m.image_size, candidates)[0]
    best = np.degrees(candidates[np.argmin(total)])
    assert abs((best - true_deg + 90.0) % 180.0 - 90.0) <= 7.5


def test_heading_costs_of_no_boxes_are_empty() -> None:
    mapping = mappings_from_site(site_dict(default_layout(), (default_rigs()[0],)))["cam1"]
    got = heading_costs(
        mapping.project_world, np.zeros((0, 4)), np.zeros((0, 2)), np.zeros((0, 3)), mapping.image_size, np.zeros(3)
    )
    assert got.shape == (0, 3)
