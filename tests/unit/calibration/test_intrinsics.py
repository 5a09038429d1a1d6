"""Tests for core.geometry.intrinsics."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from core.geometry import (
    CalibrationReport,
    CameraModel,
    GeometryError,
    board_object_points,
    calibrate_from_corners,
    calibrate_from_images,
    find_outlier_views,
    load_intrinsics,
)

DATA = Path("/usr/share/doc/opencv-doc/examples/data")
PUBLISHED = DATA / "left_intrinsics.yml"
needs_opencv_samples = pytest.mark.skipif(
    not (DATA / "left01.jpg").is_file() or not PUBLISHED.is_file(),
    reason="OpenCV sample chessboard photos not installed (apt-get install opencv-doc)",
)

BOARD = (9, 6)
SIZE = (640, 480)
K_TRUE = np.array([[520.0, 0.0, 322.0], [0.0, 524.0, 238.0], [0.0, 0.0, 1.0]])
DIST_PINHOLE = np.array([-0.25, 0.08, 0.001, -0.0005, 0.0])
K_FISHEYE = np.array([[300.0, 0.0, 318.0], [0.0, 301.0, 242.0], [0.0, 0.0, 1.0]])
DIST_FISHEYE = np.array([0.03, -0.01, 0.004, -0.001])


# --------------------------------------------------------------------------------------------
# Synthetic corners
# --------------------------------------------------------------------------------------------


def synthetic_views(kind: str, n_views: int = 12, seed: int = 0) -> list[np.ndarray]:
    """Projected board corners (M, 2) for random poses in front of the camera."""
    rng = np.random.default_rng(seed)
    obj = board_object_points(BOARD, 0.03)
    centred = obj - obj.mean(axis=0)
    views = []
    for _ in range(n_views):
        rvec = rng.uniform(-0.5, 0.5, 3)
        tvec = np.array([rng.uniform(-0.06, 0.06), rng.uniform(-0.04, 0.04), rng.uniform(0.35, 0.5)])
        if kind == "pinhole":
            pts, _ = cv2.projectPoints(centred, rvec, tvec, K_TRUE, DIST_PINHOLE)
        else:
            pts, _ = cv2.fisheye.projectPoints(centred.reshape(-1, 1, 3), rvec, tvec, K_FISHEYE, DIST_FISHEYE)
        pts = pts.reshape(-1, 2)
        assert np.all((pts > 0) & (pts < SIZE))
        views.append(pts)
    return views


def calibrate_ok(*args: Any, **kwargs: Any) -> CalibrationReport:
    result = calibrate_from_corners(*args, **kwargs)
    assert isinstance(result, CalibrationReport), result
    return result


def test_board_object_points_follow_opencv_corner_order_in_metres() -> None:
    obj = board_object_points((3, 2), 0.5)
    expected = np.array([[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [0, 0.5, 0], [0.5, 0.5, 0], [1, 0.5, 0]])
    np.testing.assert_allclose(obj, expected)


@pytest.mark.parametrize(
    ("kind", "k_true", "dist_true"),
    [("pinhole", K_TRUE, DIST_PINHOLE), ("fisheye", K_FISHEYE, DIST_FISHEYE)],
)
def test_calibration_from_exact_corners_recovers_the_camera(
    kind: str, k_true: np.ndarray, dist_true: np.ndarray
) -> None:
    views = synthetic_views(kind)
    obj = board_object_points(BOARD, 0.03)
    report = calibrate_ok([obj - obj.mean(axis=0)] * len(views), views, SIZE, kind)
    assert report.camera.kind == kind
    np.testing.assert_allclose(report.camera.K, k_true, rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(report.camera.dist, dist_true, atol=2e-3)
    assert report.rms_px < 1e-3
    assert report.dropped_views == ()
    assert report.used_views == tuple(range(len(views)))
    assert report.per_view_errors_px.shape == (len(views),)


def test_a_view_with_inconsistent_corners_is_dropped_for_high_error() -> None:
    views = synthetic_views("pinhole")
    views[4] = views[4] + np.random.default_rng(9).normal(0.0, 4.0, views[4].shape)
    noise = np.random.default_rng(1)
    views = [v + noise.normal(0.0, 0.1, v.shape) if i != 4 else v for i, v in enumerate(views)]
    obj = board_object_points(BOARD, 0.03)
    report = calibrate_ok([obj] * len(views), views, SIZE)
    assert [(d.index, d.reason) for d in report.dropped_views] == [(4, "high_error")]
    assert report.dropped_views[0].error_px is not None
    assert report.dropped_views[0].error_px > 1
    assert 4 not in report.used_views
    assert len(report.used_views) == len(views) - 1
    assert report.rms_px < 0.2
    np.testing.assert_allclose(report.camera.K, K_TRUE, rtol=0.01)


def test_views_without_corners_are_reported_as_dropped() -> None:
    views: list[np.ndarray | None] = list(synthetic_views("pinhole", 6))
    views.insert(2, None)
    obj = board_object_points(BOARD, 0.03)
    report = calibrate_ok([obj] * len(views), views, SIZE)
    assert [(d.index, d.reason) for d in report.dropped_views] == [(2, "no_corners")]
    assert report.used_views == (0, 1, 3, 4, 5, 6)


def test_too_few_views_with_corners_raise_a_geometry_error() -> None:
    views: list[np.ndarray | None] = [*synthetic_views("pinhole", 2), None]
    obj = board_object_points(BOARD, 0.03)
    with pytest.raises(GeometryError) as raised:
        calibrate_from_corners([obj] * 3, views, SIZE)
    assert raised.value.code == "too_few_views"
    assert "only 2 of 3" in raised.value.message
    assert "board_size" in raised.value.message


@pytest.mark.parametrize(
    ("errors", "expected"),
    [
        ([], ()),
        ([0.2, 0.25, 0.22, 0.3], ()),
        ([0.2, 0.25, 0.22, 1.5], (3,)),
        ([0.05, 0.06, 0.3], ()),  # above 3x median but below the 0.5 px floor
        ([2.0, 0.3, 0.3, 0.3, 5.0], (0, 4)),
    ],
)
def test_outlier_views_are_those_far_above_the_median_error(errors: list[float], expected: tuple[int, ...]) -> None:
    assert find_outlier_views(errors) == expected


# --------------------------------------------------------------------------------------------
# Real photos (OpenCV samples)
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sample_photos() -> list[np.ndarray]:
    paths = sorted(DATA.glob("left[0-9][0-9].jpg"))
    images = [np.asarray(cv2.imread(str(p))) for p in paths]
    assert len(images) >= 10
    assert all(im.ndim == 3 for im in images)
    return images


@pytest.fixture(scope="module")
def photo_report(sample_photos: list[np.ndarray]) -> CalibrationReport:
    blank = np.full_like(sample_photos[0], 128)
    result = calibrate_from_images([*sample_photos, blank], BOARD, 0.025)
    assert isinstance(result, CalibrationReport), result
    return result


@needs_opencv_samples
def test_calibrating_the_sample_photos_matches_the_published_intrinsics(
    photo_report: CalibrationReport,
) -> None:
    published = load_intrinsics(PUBLISHED)
    assert isinstance(published, CameraModel)
    cam = photo_report.camera
    assert cam.image_size == (640, 480)
    assert cam.dist.shape == (5,)
    for ours, theirs in [
        (cam.fx, published.fx),
        (cam.fy, published.fy),
        (cam.principal_point[0], published.principal_point[0]),
        (cam.principal_point[1], published.principal_point[1]),
    ]:
        assert ours == pytest.approx(theirs, rel=0.01)
    assert photo_report.rms_px < 0.5


@needs_opencv_samples
def test_a_blank_image_among_the_photos_is_dropped_for_having_no_corners(
    photo_report: CalibrationReport, sample_photos: list[np.ndarray]
) -> None:
    blank_index = len(sample_photos)
    no_corners = [d.index for d in photo_report.dropped_views if d.reason == "no_corners"]
    assert no_corners == [blank_index]
    assert blank_index not in photo_report.used_views
    assert len(photo_report.per_view_errors_px) == len(photo_report.used_views)


@needs_opencv_samples
def test_the_sample_photos_also_calibrate_as_a_fisheye(sample_photos: list[np.ndarray]) -> None:
    gray = [cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in sample_photos]
    report = calibrate_from_images(gray, BOARD, 0.025, kind="fisheye")
    assert isinstance(report, CalibrationReport), report
    assert report.camera.kind == "fisheye"
    assert report.camera.dist.shape == (4,)
    assert report.camera.fx == pytest.approx(536.0, rel=0.05)
    assert report.rms_px < 0.5


@needs_opencv_samples
def test_a_wrong_board_size_finds_no_boards_and_says_to_check_board_size(
    sample_photos: list[np.ndarray],
) -> None:
    with pytest.raises(GeometryError) as raised:
        calibrate_from_images(sample_photos[:3], (8, 8), 0.025)
    assert raised.value.code == "too_few_views"
    assert "board_size" in raised.value.message


@pytest.mark.parametrize(
    ("images", "kwargs", "words", "code"),
    [
        ([], {}, ["No images"], "no_images"),
        ([np.zeros((480, 640)), np.zeros((480, 640))], {}, ["8-bit"], "bad_image"),
        ([np.zeros((480, 640), np.uint8), np.zeros((240, 320), np.uint8)], {}, ["sizes"], "mixed_sizes"),
        ([np.zeros((480, 640), np.uint8)], {"board_size": (1, 6)}, ["inner corners"], "bad_board"),
        ([np.zeros((480, 640), np.uint8)], {"square_size_m": 0.0}, ["square_size_m"], "bad_board"),
        ([np.zeros((480, 640), np.uint8)], {"kind": "omnidir"}, ["Unknown camera model"], "bad_kind"),
    ],
)
def test_bad_calibration_input_raises_a_geometry_error(
    images: list[np.ndarray], kwargs: dict[str, Any], words: list[str], code: str
) -> None:
    with pytest.raises(GeometryError) as raised:
        calibrate_from_images(images, **kwargs)
    assert raised.value.code == code
    for word in words:
        assert word in raised.value.message


# --------------------------------------------------------------------------------------------
# Loading intrinsics files
# --------------------------------------------------------------------------------------------


@needs_opencv_samples
def test_loading_the_published_yaml_gives_its_camera_matrix_and_image_size() -> None:
    cam = load_intrinsics(PUBLISHED)
    assert isinstance(cam, CameraModel)
    assert cam.kind == "pinhole"
    assert cam.image_size == (640, 480)
    assert cam.fx == pytest.approx(535.91573396163199)
    assert cam.principal_point == pytest.approx((342.28315473308373, 235.57082909788173))
    assert cam.dist[0] == pytest.approx(-0.26637260909660682)


@needs_opencv_samples
def test_a_stereo_file_without_camera_matrix_keys_lists_the_keys_it_found() -> None:
    with pytest.raises(GeometryError) as raised:
        load_intrinsics(DATA / "intrinsics.yml")
    assert raised.value.code == "missing_key"
    assert "camera matrix" in raised.value.message
    assert "M1" in raised.value.message


def write_filestorage(path: Path, entries: dict[str, Any]) -> Path:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in entries.items():
        fs.write(key, value)
    fs.release()
    return path


@pytest.mark.parametrize("suffix", [".yml", ".yaml", ".xml"])
def test_filestorage_files_with_a_fisheye_model_load(tmp_path: Path, suffix: str) -> None:
    path = write_filestorage(
        tmp_path / f"cam{suffix}",
        {
            "camera_matrix": K_FISHEYE,
            "distortion_coefficients": DIST_FISHEYE.reshape(1, 4),
            "image_width": 640,
            "image_height": 480,
            "model": "fisheye",
        },
    )
    cam = load_intrinsics(path)
    assert isinstance(cam, CameraModel), cam
    assert cam.kind == "fisheye"
    assert cam.image_size == SIZE
    np.testing.assert_allclose(cam.K, K_FISHEYE)
    np.testing.assert_allclose(cam.dist, DIST_FISHEYE)


def test_a_rational_model_file_with_zero_extra_terms_loads_as_five_coefficients(
    tmp_path: Path,
) -> None:
    dist = np.zeros(14)
    dist[:5] = DIST_PINHOLE
    path = write_filestorage(
        tmp_path / "cam.yml",
        {"cameraMatrix": K_TRUE, "distCoeffs": dist, "imageSize": np.array([640, 480])},
    )
    cam = load_intrinsics(path)
    assert isinstance(cam, CameraModel), cam
    np.testing.assert_allclose(cam.dist, DIST_PINHOLE)


def test_a_file_without_image_size_needs_it_passed_in(tmp_path: Path) -> None:
    path = write_filestorage(tmp_path / "cam.yml", {"K": K_TRUE, "D": DIST_PINHOLE[:4]})
    with pytest.raises(GeometryError) as missing:
        load_intrinsics(path)
    assert missing.value.code == "missing_key"
    assert "image_size" in missing.value.message
    cam = load_intrinsics(path, image_size=SIZE)
    assert isinstance(cam, CameraModel)
    assert cam.image_size == SIZE


def test_json_intrinsics_round_trip_through_to_dict(tmp_path: Path) -> None:
    original = CameraModel.create("fisheye", K_FISHEYE, DIST_FISHEYE, SIZE)
    assert isinstance(original, CameraModel)
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(original.to_dict()))
    cam = load_intrinsics(path)
    assert isinstance(cam, CameraModel)
    assert cam.kind == "fisheye"
    assert cam.image_size == SIZE
    np.testing.assert_array_equal(cam.K, original.K)
    np.testing.assert_array_equal(cam.dist, original.dist)


def test_json_intrinsics_accept_a_flat_camera_matrix(tmp_path: Path) -> None:
    path = tmp_path / "cam.json"
    data = {
        "model": "pinhole",
        "K": K_TRUE.ravel().tolist(),
        "dist": [0, 0, 0, 0],
        "image_size": [640, 480],
    }
    path.write_text(json.dumps(data))
    cam = load_intrinsics(path)
    assert isinstance(cam, CameraModel)
    np.testing.assert_array_equal(cam.K, K_TRUE)


GOOD_JSON = {
    "model": "pinhole",
    "K": K_TRUE.tolist(),
    "dist": [0.1, 0, 0, 0],
    "image_size": [640, 480],
}


@pytest.mark.parametrize(
    ("content", "words", "code"),
    [
        ({**GOOD_JSON, "K": None}, ["no camera matrix", "found keys"], "missing_key"),
        ({k: v for k, v in GOOD_JSON.items() if k != "dist"}, ["no distortion"], "missing_key"),
        ({**GOOD_JSON, "dist": [float("nan"), 0, 0, 0]}, ["NaN"], "non_finite"),
        ({**GOOD_JSON, "K": [[float("nan")] * 3] * 3}, ["K", "NaN"], "non_finite"),
        ({**GOOD_JSON, "model": "fisheye", "dist": [0.1, 0, 0, 0, 0]}, ["exactly 4"], "bad_dist_length"),
        ({**GOOD_JSON, "image_size": [640]}, ["image_size"], "bad_value"),
        ({**GOOD_JSON, "image_size": [100, 100]}, ["Principal point", "outside"], "principal_point_outside"),
        ({**GOOD_JSON, "K": "abc"}, ["numeric"], "bad_value"),
        ([1, 2, 3], ["JSON object"], "parse_error"),
    ],
)
def test_bad_json_intrinsics_raise_a_geometry_error(tmp_path: Path, content: Any, words: list[str], code: str) -> None:
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(content))
    with pytest.raises(GeometryError) as raised:
        load_intrinsics(path)
    assert raised.value.code == code
    for word in words:
        assert word in raised.value.message


@pytest.mark.parametrize(
    ("name", "text", "words", "code"),
    [
        ("cam.json", "{not json", ["Could not parse", "JSON"], "parse_error"),
        ("cam.yml", "%YAML:1.0\n---\nK: [1, 2,\n", ["Could not parse"], "parse_error"),
    ],
)
def test_unparseable_files_raise_a_geometry_error(
    tmp_path: Path, name: str, text: str, words: list[str], code: str
) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(GeometryError) as raised:
        load_intrinsics(path)
    assert raised.value.code == code
    for word in words:
        assert word in raised.value.message


def test_a_missing_file_raises_a_geometry_error(tmp_path: Path) -> None:
    with pytest.raises(GeometryError) as raised:
        load_intrinsics(tmp_path / "nope.yml")
    assert raised.value.code == "not_found"
    assert "does not exist" in raised.value.message
