"""Tests for core.geometry.pose: the camera pose from point pairs with known intrinsics."""

from __future__ import annotations

import numpy as np
import pytest

from core.geometry import CameraModel, GeometryError
from core.geometry.accuracy import compare_ground_models, ground_homography, project_ground, view_of_area
from core.geometry.pose import (
    FOUR_PAIR_MAX_RMS_PX,
    PoseFit,
    fit_ground_model,
    fit_pose,
    pose_homography,
    pose_image_to_plan,
    pose_plan_to_image,
)
from tests.unit.calibration.cameras import CAMERAS, PINHOLE, POLE, H, W  # the same known cameras

AREA = np.array([[0, 0], [20, 0], [20, 20], [0, 20]], dtype=float)
GRID = np.array([[a, b] for a in np.linspace(0, 20, 4) for b in np.linspace(0, 20, 4)])


def _view(camera: CameraModel):  # type: ignore[no-untyped-def]
    return view_of_area(camera, POLE, AREA)


@pytest.mark.parametrize("camera", CAMERAS)
def test_exact_pairs_give_the_true_pose(camera: CameraModel) -> None:
    view = _view(camera)
    fit = fit_pose(project_ground(view, GRID), GRID, camera)
    assert isinstance(fit, PoseFit)
    np.testing.assert_allclose(fit.R, view.R, atol=1e-9)
    np.testing.assert_allclose(fit.centre_m, POLE, atol=1e-7)
    np.testing.assert_allclose(fit.H, ground_homography(view), atol=1e-9)
    assert fit.rms_px < 1e-6
    assert fit.rms_m < 1e-6
    assert fit.inlier_mask.all()


def test_the_pose_homography_is_the_exact_ground_homography() -> None:
    view = _view(PINHOLE)
    np.testing.assert_allclose(pose_homography(PINHOLE.K, view.R, view.t), ground_homography(view), atol=1e-12)


@pytest.mark.parametrize("camera", CAMERAS)
@pytest.mark.parametrize("height", [0.0, 0.5, 1.7, 3.0])
def test_projecting_and_back_projecting_at_a_height_is_the_identity(camera: CameraModel, height: float) -> None:
    view = _view(camera)
    pts = np.column_stack([GRID + 0.3, np.full(len(GRID), height)])
    px = pose_plan_to_image(camera, view.R, view.t, pts)
    seen = np.all(np.isfinite(px), axis=1)
    assert seen.sum() >= 12
    back = pose_image_to_plan(camera, view.R, view.t, px[seen], height)
    np.testing.assert_allclose(back, pts[seen, :2], atol=1e-6)


def test_rays_that_never_reach_the_height_are_nan() -> None:
    view = _view(PINHOLE)
    px = pose_plan_to_image(PINHOLE, view.R, view.t, [[10.0, 10.0]])
    assert np.all(np.isnan(pose_image_to_plan(PINHOLE, view.R, view.t, px, 9.0)))  # above the camera
    sky = np.array([[W / 2, 5.0]])  # top of the frame of a camera pitched a little: above the horizon?
    ground = pose_image_to_plan(PINHOLE, view.R, view.t, sky)
    direction = view.R.T @ np.array([0.0, (5.0 - H / 2) / 960, 1.0])
    assert np.isnan(ground).all() == (direction[2] >= 0)
    assert np.all(np.isnan(pose_plan_to_image(PINHOLE, view.R, view.t, [[-30.0, -30.0, 0.0]])))  # behind


@pytest.mark.parametrize(
    ("image", "plan", "camera", "code"),
    [
        ([[10, 10], [20, 20], [30, 35]], [[0, 0], [1, 0], [1, 1]], PINHOLE, "too_few_points"),
        (
            [[100, 100], [400, 100], [700, 100], [1000, 100], [1300, 100]],
            [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]],
            PINHOLE,
            "collinear_points",
        ),
        ([[100, 100], [400, 120], [np.nan, 300], [700, 600]], [[0, 0], [5, 0], [5, 5], [0, 5]], PINHOLE, "non_finite"),
        ([[100, 100], [400, 120], [300, 300], [700, 600]], [[0, 0], [5, 0], [5, 5], [0, 5]], None, "no_intrinsics"),
        (
            [[100, 100], [100, 100.5], [300, 300], [700, 600]],
            [[0, 0], [5, 0], [5, 5], [0, 5]],
            PINHOLE,
            "duplicate_points",
        ),
    ],
)
def test_degenerate_input_is_a_clear_geometry_error(image, plan, camera, code: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(GeometryError) as raised:
        fit_pose(image, plan, camera)
    assert raised.value.code == code
    assert len(raised.value.message) > 20


def test_a_mirrored_plan_has_no_pose_above_the_ground() -> None:
    view = _view(PINHOLE)
    with pytest.raises(GeometryError) as raised:
        fit_pose(project_ground(view, GRID), GRID[:, ::-1], PINHOLE)  # x and y swapped
    assert raised.value.code == "below_ground"
    assert "mirrored" in raised.value.message


def test_with_the_right_intrinsics_the_pose_is_chosen() -> None:
    view = _view(PINHOLE)
    px = project_ground(view, GRID) + np.random.default_rng(4).normal(0, 1.0, (len(GRID), 2))
    fit = fit_ground_model(px, GRID, PINHOLE)
    assert fit.model == "pose"
    assert isinstance(fit.pose, PoseFit)
    assert fit.H is fit.pose.H
    assert 0.5 < fit.pose.rms_px < 1.5


def test_with_a_wrong_focal_length_the_homography_is_chosen() -> None:
    view = _view(PINHOLE)
    px = project_ground(view, GRID) + np.random.default_rng(4).normal(0, 0.5, (len(GRID), 2))
    wrong = CameraModel.create("pinhole", [[1150, 0, W / 2], [0, 1150, H / 2], [0, 0, 1]], PINHOLE.dist, (W, H))
    assert isinstance(wrong, CameraModel)
    fit = fit_ground_model(px, GRID, wrong)
    assert fit.model == "homography"
    assert "significantly better" in fit.reason
    assert fit.H is not None
    assert fit.rms_m == fit.homography.rms_m  # type: ignore[union-attr]


def test_four_pairs_keep_the_pose_only_if_it_reprojects_well() -> None:
    view = _view(PINHOLE)
    corners = AREA
    px = project_ground(view, corners)
    assert fit_ground_model(px, corners, PINHOLE).model == "pose"
    bent = px + np.array([[0, 0], [0, 0], [3 * FOUR_PAIR_MAX_RMS_PX, 0], [0, 0]])
    fit = fit_ground_model(bent, corners, PINHOLE)
    assert fit.model == "homography"
    assert "4 pairs" in fit.reason


def test_without_intrinsics_the_homography_is_used() -> None:
    view = _view(PINHOLE)
    fit = fit_ground_model(project_ground(view, GRID), GRID, None)
    assert fit.model == "homography"
    assert fit.pose is None
    assert "no lens intrinsics" in fit.reason


@pytest.mark.parametrize("camera", CAMERAS)
def test_the_pose_is_at_least_as_accurate_as_the_homography_over_the_area(camera: CameraModel) -> None:
    result = compare_ground_models(_view(camera), GRID, noise_px=1.0, n_trials=6, seed=0, spacing_m=0.5)
    hom, pose = result.maps["homography"], result.maps["pose"]
    assert pose.rms_m < hom.rms_m
    assert pose.p95_m < hom.p95_m * 1.02
    assert pose.max_m < 0.1
    assert result.pose_chosen >= 5
