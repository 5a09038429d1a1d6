"""Box edges covered by nearer road users, and the footprint refit that leaves them out."""

from __future__ import annotations

import numpy as np

from core.classes import CLASS_INDEX, DIMENSIONS, HEIGHTS
from core.fusion.detections import table_from_arrays
from core.fusion.footprint import _predicted_boxes, refine_centres
from core.fusion.occlusion import edge_cover
from core.tracking.vehicles import hidden_edges
from simulation.cameras import default_rigs

CAR = CLASS_INDEX["car"]
LEFT, TOP, RIGHT, BOTTOM = range(4)


def test_no_boxes_and_one_box_have_nothing_covered() -> None:
    assert edge_cover(np.zeros((0, 4)), np.zeros(0, np.int64)).shape == (0, 4)
    np.testing.assert_array_equal(edge_cover(np.array([[0.0, 0, 10, 10]]), np.array([0])), [[0.0] * 4])


def test_a_nearer_box_over_the_lower_half_covers_the_bottom_and_half_of_each_side() -> None:
    far = [100.0, 100.0, 200.0, 160.0]  # 100 x 60 px
    near = [80.0, 130.0, 220.0, 220.0]  # lower in the image: nearer; over the far box's bottom 30 px, full width
    out = edge_cover(np.array([far, near]), np.array([7, 7]))
    np.testing.assert_allclose(out[0], [0.5, 0.0, 0.5, 1.0])
    np.testing.assert_allclose(out[1], [0.0] * 4)  # the farther box covers nothing of the nearer one


def test_a_box_drawn_to_the_visible_part_ends_at_the_occluder_and_still_counts_as_covered() -> None:
    near = [150.0, 100.0, 260.0, 200.0]
    far = [60.0, 80.0, 147.0, 150.0]  # its right edge ends 3 px short of the nearer box's left outline
    out = edge_cover(np.array([far, near]), np.array([0, 0]))
    # the nearer box lies over the far box's right edge from y 100 to its bottom at 150: 50 of its 70 px
    np.testing.assert_allclose(out[0], [0.0, 0.0, 50.0 / 70.0, 0.0])
    assert edge_cover(np.array([far, near]), np.array([0, 0]), margin_px=1.0)[0, RIGHT] == 0.0


def test_of_several_occluders_the_one_covering_most_of_an_edge_counts_and_frames_stay_apart() -> None:
    far = [100.0, 100.0, 200.0, 160.0]
    small = [90.0, 150.0, 130.0, 170.0]  # 30 of the bottom's 100 px
    big = [120.0, 140.0, 190.0, 180.0]  # 70 of them
    boxes = np.array([far, small, big, far])
    frames = np.array([3, 3, 3, 4])  # the last row is alone in its frame
    out = edge_cover(boxes, frames)
    np.testing.assert_allclose(out[0, BOTTOM], 0.7)
    np.testing.assert_allclose(out[0, LEFT], 10.0 / 60.0)  # only the small one reaches the left side
    np.testing.assert_allclose(out[3], [0.0] * 4)
    shuffled = np.array([2, 0, 3, 1])  # rows in any order give the same answer per row
    np.testing.assert_allclose(edge_cover(boxes[shuffled], frames[shuffled]), out[shuffled])


def test_the_refit_places_a_car_by_its_visible_edges_when_the_bottom_is_cut() -> None:
    rig = default_rigs()[0]

    def project(points: np.ndarray) -> np.ndarray:
        return rig.project(points)[0]

    dims = np.array([[*DIMENSIONS[CAR], HEIGHTS[CAR]]])
    centre = np.array([[0.0, 0.0]])  # mid-image of cam1
    heading = np.array([0.3])
    box = _predicted_boxes(project, centre, heading, dims)
    cut = box.copy()
    cut[0, 3] -= 0.2 * (box[0, 3] - box[0, 1])  # a queued car hides the lower 20 % of the box
    start = centre + 0.5
    plain, _, ok1 = refine_centres(project, cut, start, heading, dims, rig.image_size, iterations=4)
    aware, cov, ok2 = refine_centres(
        project, cut, start, heading, dims, rig.image_size, iterations=4, edge_hidden=np.array([[0.2, 0.0, 0.2, 1.0]])
    )
    assert ok1[0] and ok2[0]
    err_plain = np.hypot(*(plain[0] - centre[0]))
    err_aware = np.hypot(*(aware[0] - centre[0]))
    assert err_aware < 0.5 * err_plain, (err_plain, err_aware)
    assert np.all(np.isfinite(cov))


def test_boxes_of_two_cameras_never_cover_each_other() -> None:
    far, near = [100.0, 100.0, 200.0, 160.0], [80.0, 130.0, 220.0, 220.0]
    table = table_from_arrays(
        cameras=["cam1", "cam2"],
        frame_camera=[0, 1],
        frame_number=[5, 5],
        frame_t=[0.5, 0.5],
        camera=[0, 0, 1],
        frame=[5, 5, 5],
        t=[0.5, 0.5, 0.5],
        cls=[CAR, CAR, CAR],
        score=[0.9, 0.9, 0.9],
        box=[far, near, far],
        ground_px=[[150.0, 160.0], [150.0, 220.0], [150.0, 160.0]],
        from_ankles=[False, False, False],
    )
    np.testing.assert_allclose(hidden_edges(table), [[0.5, 0.0, 0.5, 1.0], [0.0] * 4, [0.0] * 4])
