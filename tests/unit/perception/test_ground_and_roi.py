"""Ground points and regions of interest, on small tables (including the empty case)."""

from __future__ import annotations

import numpy as np
import pytest

from core.perception import check_rois, crop_rects, person_ground_points, points_in_rois, vehicle_box_ground
from core.perception.geometry import nms
from core.perception.ground import vehicle_keypoint_ground
from core.perception.pose import APOLLO_GROUND_KEYPOINTS, plan_windows

BOX = [100.0, 50.0, 140.0, 150.0]  # a person 40 × 100 px; bottom centre (120, 150)


def _kps(left=(112, 146, 0.9), right=(128, 148, 0.8)) -> np.ndarray:
    k = np.zeros((17, 3), np.float32)
    k[:, :] = [120, 100, 0.9]
    k[15], k[16] = left, right
    return k


@pytest.mark.parametrize(
    ("keypoints", "expected", "from_ankles"),
    [
        (_kps(), (120, 147), True),  # both ankles confident: their midpoint
        (_kps(right=(128, 148, 0.1)), (120, 150), False),  # one ankle unsure: box bottom centre
        (_kps(left=(112, 60, 0.9), right=(128, 62, 0.9)), (120, 150), False),  # "ankles" near the head: implausible
        (_kps(left=(300, 146, 0.9), right=(310, 148, 0.9)), (120, 150), False),  # outside the box
        (None, (120, 150), False),  # no pose model
    ],
)
def test_a_person_stands_on_the_ankle_midpoint_when_confident_else_the_box_bottom(keypoints, expected, from_ankles):
    kps = None if keypoints is None else keypoints[None]
    points, flags = person_ground_points(np.array([BOX]), kps, min_score=0.3)
    np.testing.assert_allclose(points[0], expected)
    assert flags.tolist() == [from_ankles]


def test_no_people_give_empty_ground_tables() -> None:
    points, flags = person_ground_points(np.zeros((0, 4)), np.zeros((0, 17, 3)))
    assert points.shape == (0, 2)
    assert flags.shape == (0,)
    corners, centres = vehicle_box_ground(np.zeros((0, 4)))
    assert corners.shape == (0, 2, 2)
    assert centres.shape == (0, 2)
    used, centre, sources = vehicle_keypoint_ground(np.zeros((0, 4)), np.zeros((0, 24, 3)))
    assert used == []
    assert centre.shape == (0, 2)
    assert sources == []


def test_a_vehicle_box_gives_its_bottom_corners() -> None:
    corners, centres = vehicle_box_ground(np.array([[10, 20, 50, 40], [0, 0, 4, 2]], np.float32))
    np.testing.assert_allclose(corners, [[[10, 40], [50, 40]], [[0, 2], [4, 2]]])
    np.testing.assert_allclose(centres, [[30, 40], [2, 2]])


def test_a_vehicle_with_confident_ground_keypoints_stands_on_their_mean() -> None:
    k = np.zeros((2, 24, 3), np.float32)
    k[0, APOLLO_GROUND_KEYPOINTS[0]] = [10, 40, 0.9]
    k[0, APOLLO_GROUND_KEYPOINTS[3]] = [30, 44, 0.8]
    k[0, 0] = [500, 500, 1.0]  # a roof corner: not a ground point
    k[1, APOLLO_GROUND_KEYPOINTS[0]] = [10, 40, 0.9]  # only one: fall back to the box
    used, centre, sources = vehicle_keypoint_ground(np.array([[0, 0, 40, 45], [0, 0, 40, 45]]), k, min_score=0.3)
    assert sources == ["keypoints", "box"]
    np.testing.assert_allclose(centre, [[20, 42], [20, 45]])
    np.testing.assert_allclose(used[0], [[10, 40], [30, 44]])
    np.testing.assert_allclose(used[1], [[0, 45], [40, 45]])


SQUARE = np.array([[10, 10], [60, 10], [60, 60], [10, 60]], np.float32)


def shifted(dx: float, dy: float) -> np.ndarray:
    return SQUARE + np.array([dx, dy], np.float32)


@pytest.mark.parametrize(
    ("rois", "problem"),
    [
        ([SQUARE], None),
        ([SQUARE, shifted(100, 100)], None),
        ([np.array([[10, 10], [60, 10]], np.float32)], "ROI 1 has 2 points"),
        ([SQUARE, shifted(700, 0)], "ROI 2 has a vertex at (710, 10), outside the 640×480 frame"),
        ([np.array([[-5, 10], [60, 10], [60, 60]], np.float32)], "outside the 640×480 frame"),
        ([np.array([[0, 0], [10, 10], [20, 20]], np.float32)], "ROI 1 has no area"),
        ([np.array([[0, 0], [10, np.nan], [20, 0]], np.float32)], "not a number"),
    ],
)
def test_rois_are_checked_against_the_frame(rois, problem) -> None:
    message = check_rois(rois, 640, 480)
    assert message is None if problem is None else problem in (message or "")


def test_points_inside_or_on_the_edge_of_any_roi_are_kept() -> None:
    points = np.array([[30, 30], [60, 35], [0, 0], [130, 130], [200, 30]], np.float32)
    assert points_in_rois(points, [SQUARE, shifted(100, 100)]).tolist() == [True, True, False, True, False]
    assert points_in_rois(points, []).tolist() == [True] * 5
    assert points_in_rois(np.zeros((0, 2)), [SQUARE]).shape == (0,)


def test_crops_cover_each_roi_with_headroom_and_merge_when_that_costs_nothing() -> None:
    assert crop_rects([], 640, 480) == [(0, 0, 640, 480)]
    # Head-room above: 0.25 × 480 = 120 px; margin 16 px; clipped to the frame.
    assert crop_rects([shifted(0, 200)], 640, 480) == [(0, 74, 76, 276)]
    far_apart = crop_rects([shifted(0, 300), shifted(500, 300)], 640, 480, headroom=0.0)
    assert len(far_apart) == 2
    overlapping = crop_rects([shifted(0, 300), shifted(20, 300)], 640, 480, headroom=0.0)
    assert overlapping == [(0, 294, 96, 376)]


def test_nms_keeps_the_best_box_per_group() -> None:
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [1, 1, 11, 11], [50, 50, 60, 60]], np.float32)
    scores = np.array([0.9, 0.8, 0.7, 0.6], np.float32)
    assert nms(boxes, scores, 0.5).tolist() == [0, 3]
    assert sorted(nms(boxes, scores, 0.5, groups=np.array([0, 0, 1, 0])).tolist()) == [0, 2, 3]
    assert nms(np.zeros((0, 4)), np.zeros(0), 0.5).tolist() == []


def test_multipose_windows_hold_at_most_six_people_and_cover_everyone() -> None:
    crowd = np.array([[x, 100, x + 20, 160] for x in range(0, 200, 20)], np.float32)  # 10 people side by side
    windows = plan_windows(crowd, context=4.0)
    members = [m for _, m in windows]
    assert all(len(m) <= 6 for m in members)
    assert sorted(i for m in members for i in m) == list(range(10))
    assert plan_windows(np.zeros((0, 4))) == []
