"""Tests for core.geometry.homography."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest

from core.geometry import (
    CameraModel,
    GeometryError,
    HomographyFit,
    RegionHomography,
    apply_homography,
    assign_regions,
    distort_points,
    fit_homography,
    image_to_plan,
    image_to_plan_by_region,
    plan_to_image,
    points_in_polygon,
)
from core.geometry import homography as homography_module
from core.geometry.camera import denormalize_points

W, H = 1920, 1080
K = np.array([[1000.0, 0.0, 960.0], [0.0, 1000.0, 540.0], [0.0, 0.0, 1.0]])

# Pure scale + translation, image -> plan: x = 0.05 u + 10, y = -0.05 v + 20 (image y is down).
H_SCALE = np.array([[0.05, 0.0, 10.0], [0.0, -0.05, 20.0], [0.0, 0.0, 1.0]])
SQUARE_PX = np.array([[100.0, 100.0], [900.0, 120.0], [880.0, 700.0], [120.0, 680.0]])


def camera(kind: str) -> CameraModel:
    dist = [-0.3, 0.1, 0.0005, -0.0005, 0.0] if kind == "pinhole" else [0.05, -0.01, 0.002, 0.0]
    k = K if kind == "pinhole" else np.array([[600.0, 0, 960], [0, 600.0, 540], [0, 0, 1]])
    cam = CameraModel.create(kind, k, dist, (W, H))
    assert isinstance(cam, CameraModel)
    return cam


def ground_camera(tilt_deg: float = 30.0, height_m: float = 10.0) -> tuple[np.ndarray, ...]:
    """R (world->camera) and centre of a camera south of the origin, pitched down, facing north.

    World: x east, y north, z up. Camera: x right, y down (image), z forward.
    """
    t = np.radians(tilt_deg)
    rot = np.array([[1.0, 0, 0], [0, -np.sin(t), -np.cos(t)], [0, np.cos(t), -np.sin(t)]])
    return rot, np.array([2.0, -20.0, height_m])


def project_ground(plan: np.ndarray, tilt_deg: float = 30.0) -> np.ndarray:
    """Ideal (undistorted) pixels of ground points (N, 2) metres."""
    rot, centre = ground_camera(tilt_deg)
    xc = (np.column_stack([plan, np.zeros(len(plan))]) - centre) @ rot.T
    assert np.all(xc[:, 2] > 0)
    return denormalize_points(K, xc[:, :2] / xc[:, 2:3])


def ground_grid(nx: int = 5, ny: int = 6) -> np.ndarray:
    x, y = np.meshgrid(np.linspace(-8.0, 12.0, nx), np.linspace(0.0, 30.0, ny))
    return np.column_stack([x.ravel(), y.ravel()])


def fit_ok(*args: Any, **kwargs: Any) -> HomographyFit:
    result = fit_homography(*args, **kwargs)
    assert isinstance(result, HomographyFit), result
    return result


def proj(h: np.ndarray) -> np.ndarray:
    out: np.ndarray = h / h[2, 2]
    return out


# --------------------------------------------------------------------------------------------
# apply_homography
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("pts", "expected"),
    [
        (np.zeros((0, 2)), np.zeros((0, 2))),
        ([[0.0, 0.0]], [[10.0, 20.0]]),
        ([[100.0, 200.0], [20.0, -40.0]], [[15.0, 10.0], [11.0, 22.0]]),
    ],
)
def test_apply_homography_of_a_scale_and_translation_gives_the_analytic_answer(pts: Any, expected: Any) -> None:
    out = apply_homography(H_SCALE, pts)
    assert out.shape == np.asarray(expected).reshape(-1, 2).shape
    np.testing.assert_allclose(out, np.asarray(expected).reshape(-1, 2), atol=1e-12)


def test_apply_homography_gives_nan_where_the_point_maps_to_infinity() -> None:
    h = np.array([[1.0, 0, 0], [0, 1.0, 0], [1.0, 0, -1.0]])  # w = u - 1
    out = apply_homography(h, [[1.0, 5.0], [2.0, 5.0], [np.nan, 0.0]])
    assert np.all(np.isnan(out[0]))
    assert np.all(np.isnan(out[2]))
    np.testing.assert_allclose(out[1], [2.0, 5.0])


def test_apply_homography_rejects_a_matrix_that_is_not_3x3() -> None:
    with pytest.raises(ValueError, match="3, 3"):
        apply_homography(np.eye(2), [[1.0, 2.0]])


# --------------------------------------------------------------------------------------------
# Fitting: analytic answers and synthetic cameras
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [4, 9])
def test_fit_recovers_a_pure_scale_and_translation_homography(n: int) -> None:
    if n == 4:
        image = SQUARE_PX
    else:
        u, v = np.meshgrid([100.0, 500.0, 900.0], [100.0, 400.0, 700.0])
        image = np.column_stack([u.ravel(), v.ravel()])
    plan = apply_homography(H_SCALE, image)
    fit = fit_ok(image, plan, None)
    np.testing.assert_allclose(proj(fit.H), H_SCALE, atol=1e-9)
    assert fit.residuals_m.shape == (n,)
    assert fit.inlier_mask.shape == (n,)
    assert fit.rms_m < 1e-9
    assert fit.inlier_mask.all()
    assert fit.outlier_indices == ()
    assert not fit.mirrored
    assert any("Only 4 pairs" in w for w in fit.warnings) == (n == 4)


@pytest.mark.parametrize("kind", ["pinhole", "fisheye", "ideal"])
def test_fit_on_a_synthetic_ground_camera_recovers_plan_points_to_a_micrometre(kind: str) -> None:
    cam = None if kind == "ideal" else camera(kind)
    plan = ground_grid()
    und = project_ground(plan)
    if cam is not None and cam.kind == "fisheye":
        # Re-project with the fisheye camera's own K.
        und = denormalize_points(cam.K, np.linalg.solve(K, np.c_[und, np.ones(len(und))].T).T)
    raw = distort_points(cam, und)
    assert np.all((raw >= 0) & (raw <= [W, H]))
    fit = fit_ok(raw, plan, cam)
    assert fit.rms_m < 1e-6
    assert np.max(fit.residuals_m) < 1e-6
    assert fit.inlier_mask.all()
    assert not fit.mirrored, "a camera above the ground gives a negative Jacobian determinant"
    np.testing.assert_allclose(image_to_plan(cam, fit.H, raw), plan, atol=1e-6)
    np.testing.assert_allclose(plan_to_image(cam, fit.H, plan), raw, atol=1e-3)
    np.testing.assert_allclose(fit.undistorted_px, und, atol=1e-6)


@pytest.mark.parametrize("kind", ["pinhole", "fisheye"])
def test_plan_to_image_then_image_to_plan_is_the_identity(kind: str) -> None:
    cam = camera(kind)
    plan = ground_grid()
    raw = distort_points(cam, project_ground(plan))
    fit = fit_ok(raw, plan, cam)
    probe = np.random.default_rng(3).uniform([-5.0, 2.0], [10.0, 25.0], (50, 2))
    np.testing.assert_allclose(image_to_plan(cam, fit.H, plan_to_image(cam, fit.H, probe)), probe, atol=1e-6)


@pytest.mark.parametrize("func", [image_to_plan, plan_to_image])
def test_mapping_no_points_gives_an_empty_array(func: Any) -> None:
    out = func(camera("pinhole"), H_SCALE, np.zeros((0, 2)))
    assert out.shape == (0, 2)


def test_plan_coordinates_with_large_offsets_are_fitted_accurately() -> None:
    plan = ground_grid()
    offset = np.array([500_000.0, 4_200_000.0])  # UTM-like
    fit = fit_ok(project_ground(plan), plan + offset, None)
    assert fit.rms_m < 1e-6


def test_image_points_above_the_horizon_map_to_nan() -> None:
    plan = ground_grid()
    fit = fit_ok(project_ground(plan), plan, None)
    sky = [[960.0, -200.0]]  # 36.5 deg above the optical axis, which is pitched down 30 deg
    assert np.all(np.isnan(image_to_plan(None, fit.H, sky)))
    behind = [[0.0, -100.0]]  # plan point behind the camera
    assert np.all(np.isnan(plan_to_image(None, fit.H, behind)))


def test_ransac_flags_one_gross_outlier_and_fits_the_rest_exactly() -> None:
    plan = ground_grid()
    image = project_ground(plan)
    bad_plan = plan.copy()
    bad_plan[7] += [6.0, -4.0]
    fit = fit_ok(image, bad_plan, None, ransac_threshold_m=0.5)
    assert fit.outlier_indices == (7,)
    assert not fit.inlier_mask[7]
    assert fit.inlier_mask.sum() == len(plan) - 1
    assert fit.residuals_m[7] == pytest.approx(np.hypot(6.0, 4.0), rel=1e-3)
    assert fit.rms_m < 1e-6
    assert any("outliers" in w for w in fit.warnings)


def test_noisy_clicks_give_an_rms_of_the_noise_size() -> None:
    plan = ground_grid(8, 8)
    image = project_ground(plan) + np.random.default_rng(0).normal(0.0, 0.5, (64, 2))
    fit = fit_ok(image, plan, None, ransac_threshold_m=1.0)
    assert 0.005 < fit.rms_m < 0.2
    assert fit.inlier_mask.all()


def test_a_mirrored_map_is_accepted_with_a_warning() -> None:
    plan = apply_homography(H_SCALE, SQUARE_PX)[:, ::-1]  # x and y swapped
    fit = fit_ok(SQUARE_PX, plan, None)
    assert fit.mirrored
    assert any("swapped" in w for w in fit.warnings)
    assert fit.rms_m < 1e-9


# --------------------------------------------------------------------------------------------
# Fitting: degenerate input
# --------------------------------------------------------------------------------------------

GOOD_PLAN = apply_homography(H_SCALE, SQUARE_PX)
GRID_PX = project_ground(ground_grid())
GRID_PLAN = ground_grid()


def replace(arr: np.ndarray, row: int, value: Any) -> np.ndarray:
    out = np.array(arr, dtype=np.float64)
    out[row] = value
    return out


def line_px(n: int) -> np.ndarray:
    return np.column_stack([np.linspace(100.0, 1000.0, n), np.linspace(200.0, 600.0, n)])


FOLD_H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.002, 0.0, -1.0]])  # horizon u = 500
FOLD_PX = np.array([[100.0, 100], [300, 600], [800, 100], [900, 700]])


@pytest.mark.parametrize(
    ("image", "plan", "words", "code"),
    [
        (np.zeros((0, 2)), np.zeros((0, 2)), ["At least 4", "got 0"], "too_few_points"),
        (SQUARE_PX[:3], GOOD_PLAN[:3], ["At least 4", "got 3"], "too_few_points"),
        (SQUARE_PX, GOOD_PLAN[:3], ["4 image points", "3 plan points"], "mismatched_pairs"),
        (np.ones((4, 3)), GOOD_PLAN, ["shape"], "bad_shape"),
        (replace(SQUARE_PX, 2, [np.nan, 5.0]), GOOD_PLAN, ["Pairs [2]", "NaN"], "non_finite"),
        (SQUARE_PX, replace(GOOD_PLAN, 1, [np.inf, 0.0]), ["Pairs [1]", "infinite"], "non_finite"),
        (replace(SQUARE_PX, 3, SQUARE_PX[0] + 0.3), GOOD_PLAN, ["0 and 3", "duplicate image"], "duplicate_points"),
        (SQUARE_PX, replace(GOOD_PLAN, 2, GOOD_PLAN[1]), ["1 and 2", "duplicate plan"], "duplicate_points"),
        (
            replace(SQUARE_PX, 2, (SQUARE_PX[1] + SQUARE_PX[3]) / 2),
            GOOD_PLAN,
            ["image points", "[1, 2, 3]", "one line"],
            "collinear_points",
        ),
        (
            SQUARE_PX,
            replace(GOOD_PLAN, 0, (GOOD_PLAN[1] + GOOD_PLAN[2]) / 2 + 0.01),
            ["plan points", "[0, 1, 2]", "one line"],
            "collinear_points",
        ),
        (line_px(8), apply_homography(H_SCALE, line_px(8)), ["all pairs", "one line"], "collinear_points"),
        (
            np.vstack([line_px(6), [[400.0, 900.0]]]),
            apply_homography(H_SCALE, np.vstack([line_px(6), [[400.0, 900.0]]])),
            ["pairs [0, 1, 2, 3, 4, 5]", "one line"],
            "collinear_points",
        ),
        (FOLD_PX, apply_homography(FOLD_H, FOLD_PX), ["folds", "horizon"], "folded"),
    ],
    ids=[
        "no pairs",
        "three pairs",
        "mismatched counts",
        "wrong shape",
        "nan image point",
        "infinite plan point",
        "duplicate image points",
        "duplicate plan points",
        "three of four image points collinear",
        "three of four plan points collinear",
        "all points collinear",
        "all but one point collinear",
        "horizon between the points",
    ],
)
def test_degenerate_input_raises_a_geometry_error_with_a_clear_message(
    image: np.ndarray, plan: np.ndarray, words: list[str], code: str
) -> None:
    with pytest.raises(GeometryError) as raised:
        fit_homography(image, plan, None)
    assert raised.value.code == code
    for word in words:
        assert word in raised.value.message


@pytest.mark.parametrize("threshold", [0.0, -1.0, float("nan")])
def test_a_non_positive_ransac_threshold_raises_a_geometry_error(threshold: float) -> None:
    with pytest.raises(GeometryError) as raised:
        fit_homography(GRID_PX, GRID_PLAN, None, ransac_threshold_m=threshold)
    assert raised.value.code == "bad_threshold"
    assert "ransac_threshold_m" in raised.value.message


def test_image_points_outside_the_lens_model_raise_a_geometry_error() -> None:
    k_wide = np.array([[300.0, 0, 960], [0, 300.0, 540], [0, 0, 1]])
    wide = CameraModel.create("fisheye", k_wide, [0.05, -0.01, 0.002, 0.0], (W, H))
    assert isinstance(wide, CameraModel)
    image = replace(SQUARE_PX, 0, [0.0, 0.0])
    with pytest.raises(GeometryError) as raised:
        fit_homography(image, GOOD_PLAN, wide)
    assert raised.value.code == "undistort_failed"
    assert "cannot be undistorted" in raised.value.message


def test_a_none_matrix_from_opencv_raises_a_geometry_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cv2, "findHomography", lambda *a, **k: (None, None))
    with pytest.raises(GeometryError) as raised:
        fit_homography(GRID_PX, GRID_PLAN, None)
    assert raised.value.code == "fit_failed"
    assert "Could not fit" in raised.value.message


def test_an_opencv_error_raises_a_geometry_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*args: Any, **kwargs: Any) -> None:
        raise cv2.error("synthetic")

    monkeypatch.setattr(cv2, "findHomography", boom)
    with pytest.raises(GeometryError) as raised:
        fit_homography(GRID_PX, GRID_PLAN, None)
    assert raised.value.code == "fit_failed"


def test_an_ill_conditioned_fit_raises_a_geometry_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(homography_module, "MAX_CONDITION", 1.0)
    with pytest.raises(GeometryError) as raised:
        fit_homography(GRID_PX, GRID_PLAN, None)
    assert raised.value.code == "ill_conditioned"
    assert "ill-conditioned" in raised.value.message


# --------------------------------------------------------------------------------------------
# Regions
# --------------------------------------------------------------------------------------------

UNIT_SQUARE = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
L_SHAPE = [[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [4.0, 4.0], [4.0, 10.0], [0.0, 10.0]]


@pytest.mark.parametrize(
    ("polygon", "pts", "expected"),
    [
        (UNIT_SQUARE, np.zeros((0, 2)), []),
        (UNIT_SQUARE, [[5.0, 5.0], [15.0, 5.0], [-0.1, 5.0]], [True, False, False]),
        (UNIT_SQUARE, [[0.0, 5.0], [10.0, 10.0], [5.0, 0.0]], [True, True, True]),
        (L_SHAPE, [[2.0, 8.0], [8.0, 2.0], [8.0, 8.0], [4.0, 7.0]], [True, True, False, True]),
    ],
    ids=["empty", "inside and outside", "boundary and vertex", "concave"],
)
def test_points_in_polygon_includes_the_boundary(polygon: Any, pts: Any, expected: list[bool]) -> None:
    out = points_in_polygon(polygon, pts)
    assert out.dtype == bool
    assert out.tolist() == expected


def make_region(name: str, polygon: Any, h: np.ndarray) -> RegionHomography:
    region = RegionHomography.create(name, polygon, h)
    assert isinstance(region, RegionHomography), region
    return region


LEFT = make_region("left", [[0, 0], [960, 0], [960, 1080], [0, 1080]], H_SCALE)
RIGHT = make_region("right", [[900, 0], [1920, 0], [1920, 1080], [900, 1080]], np.diag([0.1, 0.1, 1.0]))


def test_assign_regions_uses_the_first_matching_region_and_minus_one_for_none() -> None:
    pts = [[100.0, 100.0], [930.0, 50.0], [1500.0, 50.0], [5000.0, 0.0]]
    assert assign_regions([LEFT, RIGHT], pts).tolist() == [0, 0, 1, -1]
    assert assign_regions([], pts).tolist() == [-1, -1, -1, -1]


def test_image_to_plan_by_region_uses_each_regions_homography_and_nan_outside() -> None:
    pts = np.array([[100.0, 200.0], [1500.0, 50.0], [-5.0, 10.0]])
    out = image_to_plan_by_region(None, [LEFT, RIGHT], pts)
    np.testing.assert_allclose(out[0], apply_homography(H_SCALE, pts[:1])[0])
    np.testing.assert_allclose(out[1], [150.0, 5.0])
    assert np.all(np.isnan(out[2]))
    assert image_to_plan_by_region(None, [LEFT], np.zeros((0, 2))).shape == (0, 2)


def test_image_to_plan_by_region_undistorts_raw_pixels_first() -> None:
    cam = camera("pinhole")
    raw = np.array([[200.0, 150.0], [1700.0, 900.0]])
    out = image_to_plan_by_region(cam, [LEFT, RIGHT], raw)
    np.testing.assert_allclose(out[0], image_to_plan(cam, LEFT.H, raw[:1])[0])
    np.testing.assert_allclose(out[1], image_to_plan(cam, RIGHT.H, raw[1:])[0])


@pytest.mark.parametrize(
    ("polygon", "h", "words", "code"),
    [
        ([[0, 0], [1, 1]], np.eye(3), ["at least 3"], "bad_polygon"),
        ([[0, 0], [1, 1], [2, 2]], np.eye(3), ["zero area"], "bad_polygon"),
        ([[0, 0], [1, np.nan], [2, 0]], np.eye(3), ["finite"], "bad_polygon"),
        (UNIT_SQUARE, np.zeros((3, 3)), ["invertible"], "bad_homography"),
        (UNIT_SQUARE, np.eye(2), ["3x3"], "bad_homography"),
    ],
)
def test_invalid_regions_raise_a_geometry_error(polygon: Any, h: np.ndarray, words: list[str], code: str) -> None:
    with pytest.raises(GeometryError) as raised:
        RegionHomography.create("r", polygon, h)
    assert raised.value.code == code
    for word in words:
        assert word in raised.value.message
