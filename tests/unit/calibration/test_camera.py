"""Tests for core.geometry.camera."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest

from core.geometry import (
    CameraModel,
    GeometryError,
    distort_points,
    undistort_points,
    validate_camera,
)
from core.geometry.camera import as_points, denormalize_points, normalize_pixels

W, H = 1280, 720
K_PINHOLE = np.array([[800.0, 0.0, 640.0], [0.0, 820.0, 360.0], [0.0, 0.0, 1.0]])
K_FISHEYE = np.array([[500.0, 0.0, 645.0], [0.0, 500.0, 355.0], [0.0, 0.0, 1.0]])
DIST_PINHOLE = [-0.3, 0.1, 0.001, -0.0005, 0.0]
DIST_FISHEYE = [0.05, -0.01, 0.002, -0.0005]


def make(kind: str, K: Any, dist: Any, size: Any = (W, H)) -> CameraModel:
    cam = CameraModel.create(kind, K, dist, size)
    assert isinstance(cam, CameraModel), cam
    return cam


PINHOLE = make("pinhole", K_PINHOLE, DIST_PINHOLE)
FISHEYE = make("fisheye", K_FISHEYE, DIST_FISHEYE)


def image_grid(nx: int = 17, ny: int = 9, margin: float = 0.0) -> np.ndarray:
    u, v = np.meshgrid(np.linspace(margin, W - margin, nx), np.linspace(margin, H - margin, ny))
    return np.column_stack([u.ravel(), v.ravel()])


def with_k(**entries: float) -> np.ndarray:
    k = K_PINHOLE.copy()
    names = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2), "k10": (1, 0), "k22": (2, 2)}
    for name, value in entries.items():
        k[names[name]] = value
    return k


# --------------------------------------------------------------------------------------------
# Construction and validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kind", "dist"),
    [
        ("pinhole", [0.0, 0.0, 0.0, 0.0]),
        ("pinhole", DIST_PINHOLE),
        ("fisheye", DIST_FISHEYE),
    ],
)
def test_valid_parameters_build_a_camera_with_read_only_float_arrays(kind: str, dist: list[float]) -> None:
    cam = make(kind, K_PINHOLE.tolist(), dist)
    assert cam.kind == kind
    assert cam.K.dtype == np.float64
    assert cam.K.shape == (3, 3)
    assert cam.dist.shape == (len(dist),)
    assert cam.image_size == (W, H)
    assert not cam.K.flags.writeable
    assert not cam.dist.flags.writeable
    assert validate_camera(cam) is None


@pytest.mark.parametrize(
    ("kind", "K", "dist", "size", "words", "code"),
    [
        ("pinhole", with_k(fx=np.nan), DIST_PINHOLE, (W, H), ["K", "NaN"], "non_finite"),
        ("pinhole", with_k(cy=np.inf), DIST_PINHOLE, (W, H), ["K", "infinite"], "non_finite"),
        ("pinhole", K_PINHOLE, [np.nan, 0, 0, 0], (W, H), ["Distortion", "NaN"], "non_finite"),
        ("fisheye", K_PINHOLE, [0, 0, np.inf, 0], (W, H), ["Distortion", "infinite"], "non_finite"),
        ("pinhole", K_PINHOLE, [0.1, 0.0, 0.0], (W, H), ["4 or 5", "got 3"], "bad_dist_length"),
        ("pinhole", K_PINHOLE, [0.0] * 8, (W, H), ["4 or 5", "got 8"], "bad_dist_length"),
        ("fisheye", K_PINHOLE, DIST_PINHOLE, (W, H), ["exactly 4", "got 5"], "bad_dist_length"),
        ("pinhole", with_k(fx=0.0), DIST_PINHOLE, (W, H), ["Focal", "positive"], "bad_focal_length"),
        ("pinhole", with_k(fy=-800.0), DIST_PINHOLE, (W, H), ["Focal", "positive"], "bad_focal_length"),
        ("pinhole", with_k(cx=1500.0), DIST_PINHOLE, (W, H), ["Principal point", "outside"], "principal_point_outside"),
        ("pinhole", with_k(cy=-1.0), DIST_PINHOLE, (W, H), ["Principal point", "outside"], "principal_point_outside"),
        ("pinhole", with_k(k22=2.0), DIST_PINHOLE, (W, H), ["form"], "bad_matrix"),
        ("pinhole", with_k(k10=1.0), DIST_PINHOLE, (W, H), ["form"], "bad_matrix"),
        ("pinhole", np.eye(2), DIST_PINHOLE, (W, H), ["3x3"], "bad_shape"),
        ("pinhole", K_PINHOLE, DIST_PINHOLE, (0, H), ["image_size", "positive"], "bad_image_size"),
        ("pinhole", K_PINHOLE, DIST_PINHOLE, (W,), ["image_size"], "bad_image_size"),
        ("omnidir", K_PINHOLE, DIST_PINHOLE, (W, H), ["Unknown camera model"], "bad_kind"),
    ],
)
def test_invalid_parameters_raise_a_geometry_error_that_says_what_is_wrong(
    kind: str, K: Any, dist: Any, size: Any, words: list[str], code: str
) -> None:
    with pytest.raises(GeometryError) as raised:
        CameraModel.create(kind, K, dist, size)
    assert raised.value.code == code
    for word in words:
        assert word in raised.value.message
    assert str(raised.value) == raised.value.message


def test_validate_camera_catches_a_directly_constructed_invalid_camera() -> None:
    bad = CameraModel(kind="pinhole", K=with_k(fx=np.nan), dist=np.zeros(5), image_size=(W, H))
    with pytest.raises(GeometryError) as raised:
        validate_camera(bad)
    assert raised.value.code == "non_finite"


def test_to_dict_round_trips_through_create() -> None:
    data = FISHEYE.to_dict()
    again = make(data["model"], data["K"], data["dist"], tuple(data["image_size"]))
    assert again.kind == "fisheye"
    np.testing.assert_array_equal(again.K, FISHEYE.K)
    np.testing.assert_array_equal(again.dist, FISHEYE.dist)


# --------------------------------------------------------------------------------------------
# Point helpers
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("pts", "shape"),
    [([], (0, 2)), (np.zeros((0, 2)), (0, 2)), ([[1, 2]], (1, 2)), (np.ones((5, 1, 2)), (5, 2))],
)
def test_as_points_accepts_n_by_2_and_opencv_layouts(pts: Any, shape: tuple[int, int]) -> None:
    out = as_points(pts)
    assert out.shape == shape
    assert out.dtype == np.float64


@pytest.mark.parametrize("pts", [np.ones(3), np.ones((4, 3)), np.ones((2, 2, 2))])
def test_as_points_rejects_arrays_that_are_not_n_by_2(pts: np.ndarray) -> None:
    with pytest.raises(ValueError, match="shape"):
        as_points(pts)


def test_normalising_pixels_with_skew_inverts_denormalising() -> None:
    k = K_PINHOLE.copy()
    k[0, 1] = 3.0
    xy = np.random.default_rng(1).uniform(-1, 1, (20, 2))
    np.testing.assert_allclose(normalize_pixels(k, denormalize_points(k, xy)), xy, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Distortion
# --------------------------------------------------------------------------------------------

CAMERAS = [pytest.param(PINHOLE, id="pinhole"), pytest.param(FISHEYE, id="fisheye")]


@pytest.mark.parametrize("camera", [*CAMERAS, pytest.param(None, id="ideal")])
@pytest.mark.parametrize("func", [undistort_points, distort_points])
def test_empty_input_gives_an_empty_n_by_2_array(camera: CameraModel | None, func: Any) -> None:
    out = func(camera, np.zeros((0, 2)))
    assert out.shape == (0, 2)
    assert out.dtype == np.float64


@pytest.mark.parametrize("camera", CAMERAS)
def test_distorting_undistorted_raw_pixels_returns_the_raw_pixels(camera: CameraModel) -> None:
    raw = image_grid()
    und = undistort_points(camera, raw)
    assert np.all(np.isfinite(und))
    assert np.max(np.abs(distort_points(camera, und) - raw)) < 1e-3


@pytest.mark.parametrize("camera", CAMERAS)
def test_undistorting_distorted_pixels_returns_the_undistorted_pixels(
    camera: CameraModel,
) -> None:
    und = undistort_points(camera, image_grid(margin=100.0))
    raw = distort_points(camera, und)
    assert np.max(np.abs(undistort_points(camera, raw) - und)) < 1e-3


@pytest.mark.parametrize("camera", CAMERAS)
def test_distortion_moves_points_away_from_the_principal_point_only_slightly_near_it(
    camera: CameraModel,
) -> None:
    centre = np.array([camera.principal_point])
    np.testing.assert_allclose(undistort_points(camera, centre), centre, atol=1e-9)
    corner = np.array([[0.0, 0.0]])
    assert np.linalg.norm(undistort_points(camera, corner) - corner) > 10.0


def test_pinhole_distortion_matches_opencv_project_points() -> None:
    und = image_grid(margin=50.0)
    xy = normalize_pixels(PINHOLE.K, und)
    obj = np.column_stack([xy, np.ones(len(xy))])
    expected, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), PINHOLE.K, PINHOLE.dist)
    np.testing.assert_allclose(distort_points(PINHOLE, und), expected.reshape(-1, 2), atol=1e-9)


def test_pinhole_undistortion_matches_opencv_undistort_points_to_convergence() -> None:
    raw = image_grid()
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 500, 1e-14)
    expected = cv2.undistortPoints(raw.reshape(-1, 1, 2), PINHOLE.K, PINHOLE.dist, P=PINHOLE.K, criteria=criteria)
    np.testing.assert_allclose(undistort_points(PINHOLE, raw), expected.reshape(-1, 2), atol=1e-6)


@pytest.mark.parametrize("camera", CAMERAS)
@pytest.mark.parametrize("func", [undistort_points, distort_points])
def test_non_finite_rows_become_nan_and_other_rows_are_unaffected(camera: CameraModel, func: Any) -> None:
    pts = np.array([[100.0, 200.0], [np.nan, 5.0], [300.0, np.inf], [640.0, 360.0]])
    out = func(camera, pts)
    assert np.all(np.isnan(out[1:3]))
    np.testing.assert_allclose(out[[0, 3]], func(camera, pts[[0, 3]]))


def test_fisheye_points_beyond_the_lens_field_of_view_cannot_be_undistorted() -> None:
    wide = make("fisheye", [[300.0, 0, 640], [0, 300.0, 360], [0, 0, 1]], DIST_FISHEYE)
    out = undistort_points(wide, [[0.0, 0.0], [640.0, 360.0]])
    assert np.all(np.isnan(out[0]))
    np.testing.assert_allclose(out[1], [640.0, 360.0], atol=1e-9)


@pytest.mark.parametrize("func", [undistort_points, distort_points])
def test_no_camera_means_identity_and_returns_a_new_array(func: Any) -> None:
    pts = image_grid(3, 3)
    out = func(None, pts)
    np.testing.assert_array_equal(out, pts)
    assert out is not pts


@pytest.mark.parametrize("camera", CAMERAS)
def test_inputs_are_not_modified(camera: CameraModel) -> None:
    pts = image_grid(4, 3)
    before = pts.copy()
    undistort_points(camera, pts)
    distort_points(camera, pts)
    np.testing.assert_array_equal(pts, before)


@pytest.mark.parametrize(
    ("kind", "dist"),
    [
        ("pinhole", [0.0, 0.0, 0.0, 0.0]),
        ("pinhole", [-0.2, 0.05, 0.0, 0.0]),
        ("fisheye", [0.0, 0.0, 0.0, 0.0]),
        ("fisheye", [0.05, -0.01, 0.0, 0.0]),
    ],
)
def test_a_skewed_camera_round_trips_and_a_pinhole_without_distortion_is_the_identity(
    kind: str, dist: list[float]
) -> None:
    camera = CameraModel.create(kind, [[500.0, 2.0, 640.0], [0.0, 500.0, 360.0], [0.0, 0.0, 1.0]], dist, (1280, 720))
    assert isinstance(camera, CameraModel)
    pts = np.array([[100.0, 100.0], [640.0, 360.0], [1200.0, 650.0], [300.0, 600.0]])
    back = distort_points(camera, undistort_points(camera, pts))
    np.testing.assert_allclose(back, pts, atol=1e-6)
    if kind == "pinhole" and not any(dist):  # (a fisheye with k = 0 is still equidistant, not a pinhole)
        np.testing.assert_allclose(undistort_points(camera, pts), pts, atol=1e-9)
