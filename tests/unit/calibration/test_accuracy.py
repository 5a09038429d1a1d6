"""Tests for core.geometry.accuracy: synthetic plan-position error of fitted homographies."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from core.geometry import CameraModel, GeometryError, fit_homography, image_to_plan, undistort_points
from core.geometry.accuracy import (
    ErrorMap,
    GroundView,
    convex_hull,
    evaluate_error_map,
    ground_homography,
    in_image,
    look_at,
    monte_carlo_error_map,
    project_ground,
    render_error_map_png,
    simulate_calibration,
    view_of_area,
)

from .cameras import CAMERAS, F_FISHEYE, FISHEYE, PINHOLE, POLE, H, W


def area(size: float) -> np.ndarray:
    return np.array([[0, 0], [size, 0], [size, size], [0, size]], dtype=float)


def pairs(size: float) -> np.ndarray:
    """20 landmarks: a 4x4 grid plus 4 more on the far (north and east) edges."""
    g = np.linspace(0.0, size, 4)
    grid = np.array([[a, b] for a in g for b in g])
    return np.vstack([grid, size * np.array([[1.0, 0.5], [0.5, 1.0], [0.75, 1.0], [1.0, 0.75]])])


def view(camera: CameraModel, size: float = 20.0) -> GroundView:
    return view_of_area(camera, POLE, area(size))


# --------------------------------------------------------------------------------------------
# Scene
# --------------------------------------------------------------------------------------------


def test_look_at_puts_the_target_at_the_principal_point_with_north_up() -> None:
    v = look_at(PINHOLE, (0.0, -20.0, 10.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(v.centre_m, [0.0, -20.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(v.R @ v.R.T, np.eye(3), atol=1e-12)
    px = project_ground(v, [[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    np.testing.assert_allclose(px[0], [W / 2, H / 2], atol=1e-9)
    assert px[1, 0] > W / 2  # east is to the right for a camera facing north
    assert px[2, 1] < H / 2  # farther north is higher in the image


def test_looking_straight_down_is_refused() -> None:
    with pytest.raises(ValueError, match="vertical"):
        look_at(PINHOLE, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0))


def test_ground_behind_the_camera_projects_to_nan() -> None:
    px = project_ground(view(PINHOLE), [[-40.0, -40.0], [10.0, 10.0]])
    assert np.all(np.isnan(px[0]))
    assert np.all(np.isfinite(px[1]))
    assert in_image(PINHOLE, px).tolist() == [False, True]


@pytest.mark.parametrize("camera", CAMERAS)
def test_the_exact_homography_maps_images_of_ground_points_back_onto_them(camera: CameraModel) -> None:
    v = view(camera)
    plan = np.random.default_rng(0).uniform(0, 20, (50, 2))
    px = project_ground(v, plan)
    assert np.all(in_image(camera, px))
    np.testing.assert_allclose(image_to_plan(camera, ground_homography(v), px), plan, atol=1e-6)


@pytest.mark.parametrize("camera", CAMERAS)
def test_the_whole_area_and_every_pair_is_in_view(camera: CameraModel) -> None:
    for size in (20.0, 30.0):
        assert np.all(in_image(camera, project_ground(view(camera, size), pairs(size))))


def test_the_convex_hull_of_a_square_with_an_inner_point_is_the_square() -> None:
    hull = convex_hull([[0, 0], [4, 0], [4, 4], [0, 4], [2, 2]])
    assert hull.shape == (4, 2)
    assert {tuple(p) for p in hull.tolist()} == {(0, 0), (4, 0), (4, 4), (0, 4)}


# --------------------------------------------------------------------------------------------
# Error maps
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("camera", CAMERAS)
def test_noise_free_pairs_give_a_zero_error_map(camera: CameraModel) -> None:
    result = simulate_calibration(view(camera), pairs(20.0), noise_px=0.0, spacing_m=0.5)
    assert isinstance(result, ErrorMap)
    assert result.fit is not None
    assert result.max_m < 1e-6
    assert result.fit.rms_m < 1e-6


@pytest.mark.parametrize("camera", CAMERAS)
def test_one_pixel_noise_keeps_plan_positions_within_a_tenth_of_a_metre_over_the_calibrated_area(
    camera: CameraModel,
) -> None:
    # 1920x1080 on an 8 m pole, 20 x 20 m area, 20 pairs; per-cell RMS over 20 noise draws.
    result = monte_carlo_error_map(view(camera), pairs(20.0), noise_px=1.0, n_trials=20, spacing_m=0.5)
    assert isinstance(result, ErrorMap)
    assert result.valid.size == result.error_m.size  # the whole square is calibrated and in view
    assert result.max_m <= 0.1
    assert result.p95_m <= 0.07
    assert result.rms_m <= 0.05


def test_the_error_is_largest_far_from_the_camera() -> None:
    result = monte_carlo_error_map(view(PINHOLE, 30.0), pairs(30.0), noise_px=1.0, n_trials=10, spacing_m=1.0)
    assert isinstance(result, ErrorMap)
    near, far = result.error_m[0, 0], result.error_m[-1, -1]  # south-west vs north-east corner
    assert far > 2 * near
    assert result.max_m > 0.1  # one camera cannot hold 0.1 m over a 30 m square with 1 px noise


def test_the_error_scales_with_the_clicking_noise() -> None:
    one, two = (
        monte_carlo_error_map(view(PINHOLE), pairs(20.0), noise_px=n, n_trials=10, spacing_m=1.0) for n in (1.0, 2.0)
    )
    assert isinstance(one, ErrorMap)
    assert isinstance(two, ErrorMap)
    assert two.rms_m / one.rms_m == pytest.approx(2.0, rel=0.1)


def test_ignoring_the_lens_distortion_shows_up_in_the_error_map() -> None:
    v = view(PINHOLE)
    px = project_ground(v, pairs(20.0))
    fit = fit_homography(px, pairs(20.0), None, ransac_threshold_m=5.0)
    result = evaluate_error_map(v, None, fit.H, pairs(20.0), spacing_m=0.5)
    assert result.max_m > 0.3


def test_cells_outside_the_convex_hull_of_the_pairs_are_nan() -> None:
    v = view(PINHOLE)
    triangle = np.array([[0.0, 0.0], [20.0, 0.0], [0.0, 20.0], [5.0, 5.0]])
    result = evaluate_error_map(v, PINHOLE, ground_homography(v), triangle, spacing_m=1.0)
    assert result.error_m.shape == (result.y_m.size, result.x_m.size) == (20, 20)
    gx, gy = np.meshgrid(result.x_m, result.y_m)
    inside = gx + gy <= 20.0  # the hypotenuse itself counts as inside
    assert np.all(np.isfinite(result.error_m[inside]))
    assert np.all(np.isnan(result.error_m[~inside]))
    assert result.hull_m.shape == (3, 2)
    assert result.max_m < 1e-6


def test_a_pair_outside_the_image_raises_a_geometry_error() -> None:
    with pytest.raises(GeometryError) as raised:
        simulate_calibration(view(PINHOLE), np.vstack([pairs(20.0), [[-40.0, -40.0]]]))
    assert raised.value.code == "outside_image"
    assert "20" in raised.value.message


def test_too_few_pairs_raise_the_homography_fit_error() -> None:
    with pytest.raises(GeometryError) as raised:
        monte_carlo_error_map(view(PINHOLE), pairs(20.0)[:3], n_trials=3)
    assert raised.value.code == "too_few_points"


def test_a_homography_that_sends_the_area_beyond_its_horizon_gives_infinite_errors() -> None:
    v = view(PINHOLE)
    flipped = -ground_homography(v)  # w < 0 everywhere: every visible cell maps beyond the horizon
    result = evaluate_error_map(v, PINHOLE, flipped, pairs(20.0), spacing_m=2.0)
    assert result.valid.size == result.error_m.size
    assert np.all(np.isinf(result.valid))
    assert result.max_m == np.inf


def test_no_pairs_give_an_empty_map_and_no_trials_a_geometry_error() -> None:
    empty = evaluate_error_map(view(PINHOLE), PINHOLE, np.eye(3), np.zeros((0, 2)))
    assert empty.error_m.shape == (0, 0)
    assert np.isnan(empty.max_m)
    with pytest.raises(GeometryError) as raised:
        monte_carlo_error_map(view(PINHOLE), pairs(20.0), n_trials=0)
    assert raised.value.code == "no_trials"


def test_an_empty_error_map_has_nan_statistics() -> None:
    empty = ErrorMap(
        x_m=np.arange(3.0),
        y_m=np.arange(2.0),
        error_m=np.full((2, 3), np.nan),
        hull_m=np.zeros((0, 2)),
        pairs_plan_m=np.zeros((0, 2)),
    )
    assert empty.valid.size == 0
    assert all(np.isnan([empty.max_m, empty.p95_m, empty.rms_m]))


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------


def test_the_error_map_renders_to_a_small_png_with_a_legend(tmp_path: Path) -> None:
    v = view(PINHOLE)
    triangle = np.array([[0.0, 0.0], [20.0, 0.0], [0.0, 20.0]])
    result = simulate_calibration(v, np.vstack([triangle, [[5.0, 5.0]]]), noise_px=1.0, spacing_m=0.25)
    assert isinstance(result, ErrorMap)
    out = tmp_path / "map.png"
    data = render_error_map_png(result, out, vmax_m=0.2, title="test map")
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.read_bytes() == data
    assert len(data) < 150_000
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    cell = 480 // result.x_m.size
    assert img.shape[1] >= result.x_m.size * cell + 90  # map plus legend strip
    # The north-east corner is outside the triangle: grey.
    caption = 8 + 18 * 2
    ne = img[caption + 12 + 2, 12 + result.x_m.size * cell - 3]
    assert tuple(int(c) for c in ne) == (215, 215, 215)


def test_an_all_nan_error_map_still_renders() -> None:
    empty = ErrorMap(
        x_m=np.arange(4.0),
        y_m=np.arange(4.0),
        error_m=np.full((4, 4), np.nan),
        hull_m=np.zeros((0, 2)),
        pairs_plan_m=np.zeros((0, 2)),
    )
    img = cv2.imdecode(np.frombuffer(render_error_map_png(empty), np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    assert img.shape[0] > 4


def test_undistorting_the_projected_pairs_matches_the_pinhole_projection() -> None:
    # The synthetic clicks go through the same lens model the fit undoes.
    v = view(FISHEYE)
    plan = pairs(20.0)
    xc = np.column_stack([plan, np.zeros(len(plan))]) @ v.R.T + v.t
    ideal = (xc[:, :2] / xc[:, 2:3]) * F_FISHEYE + [W / 2, H / 2]
    np.testing.assert_allclose(undistort_points(FISHEYE, project_ground(v, plan)), ideal, atol=1e-6)
