"""Tests for core.geometry.regions: several homography regions per camera."""

from __future__ import annotations

import numpy as np
import pytest

from core.geometry import CameraModel, GeometryError, HomographyFit, RegionHomography, apply_homography
from core.geometry.regions import check_region, fit_regions, image_to_plan_with_regions, region_members

LEFT = [[0, 0], [50, 0], [50, 100], [0, 100]]
RIGHT = [[50, 0], [100, 0], [100, 100], [50, 100]]
H_A = np.array([[0.1, 0.0, -2.0], [0.0, -0.1, 8.0], [0.0, 0.0, 1.0]])
H_B = np.array([[0.12, 0.01, -3.0], [0.0, -0.11, 9.0], [0.0, 0.0005, 1.0]])
CAMERA = CameraModel.create("pinhole", [[100, 0, 50], [0, 100, 50], [0, 0, 1]], [-0.1, 0.0, 0, 0], (100, 100))
assert isinstance(CAMERA, CameraModel)


def _grid(x0: float, x1: float) -> np.ndarray:
    return np.array([[x, y] for x in np.linspace(x0, x1, 3) for y in (10.0, 50.0, 90.0)])


@pytest.mark.parametrize(
    ("name", "polygon", "size"),
    [
        ("a", LEFT, (100, 100)),
        ("a", [[0, 0], [120, 0], [0, 50]], None),
    ],
)
def test_check_region_accepts_a_usable_region(name: str, polygon, size) -> None:  # type: ignore[no-untyped-def]
    check_region(name, polygon, size)  # does not raise


@pytest.mark.parametrize(
    ("name", "polygon", "size", "code"),
    [
        ("", LEFT, None, "bad_name"),
        ("x" * 61, LEFT, None, "bad_name"),
        ("a", [[0, 0], [1, 1]], None, "bad_polygon"),
        ("a", [[0, 0], [1, 1], [2, 2]], None, "bad_polygon"),
        ("a", [[0, 0], [np.inf, 1], [2, 5]], None, "bad_polygon"),
        ("a", [[0, 0], [120, 0], [0, 50]], (100, 100), "outside_image"),
    ],
)
def test_check_region_raises_for_an_unusable_region(name: str, polygon, size, code) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(GeometryError) as raised:
        check_region(name, polygon, size)
    assert raised.value.code == code


def test_a_pair_on_the_shared_edge_belongs_to_both_regions_and_none_to_neither() -> None:
    pts = [[50.0, 20.0], [10.0, 10.0], [90.0, 10.0], [150.0, 10.0]]
    assert region_members(LEFT, pts) == (0, 1)
    assert region_members(RIGHT, pts) == (0, 2)
    assert region_members(LEFT, np.zeros((0, 2))) == ()


def test_each_region_is_fitted_on_its_own_pairs_exactly() -> None:
    left, right = _grid(5, 45), _grid(55, 95)
    image = np.vstack([left, right])
    plan = np.vstack([apply_homography(H_A, left), apply_homography(H_B, right)])
    fits = fit_regions(image, plan, None, [("west", LEFT), ("east", RIGHT), ("empty", [[0, 0], [3, 0], [0, 3]])])
    west, east, empty = fits
    assert west.members == tuple(range(9))
    assert east.members == tuple(range(9, 18))
    assert isinstance(west.fit, HomographyFit)
    assert west.fit.rms_m < 1e-9
    assert isinstance(east.fit, HomographyFit)
    assert east.fit.rms_m < 1e-9
    assert not isinstance(empty.fit, HomographyFit)
    assert "add 4 more" in empty.fit.message
    assert set(west.residuals_m) == set(range(9))
    assert empty.residuals_m == {}


def test_a_degenerate_region_names_itself() -> None:
    line = np.array([[10.0, y] for y in (10, 30, 50, 70)])
    (fit,) = fit_regions(line, apply_homography(H_A, line), None, [("kerb", LEFT)])
    assert not isinstance(fit.fit, HomographyFit)
    assert fit.fit.message.startswith("Region 'kerb':")


def test_points_use_the_first_region_containing_them_then_the_fallback_or_nan() -> None:
    a = RegionHomography.create("a", LEFT, H_A)
    b = RegionHomography.create("b", [[40, 0], [100, 0], [100, 100], [40, 100]], H_B)
    assert isinstance(a, RegionHomography)
    assert isinstance(b, RegionHomography)
    fallback = np.array([[0.2, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 1.0]])
    pts = np.array([[45.0, 50.0], [70.0, 50.0], [150.0, 50.0]])  # in a and b; in b only; in neither
    out = image_to_plan_with_regions(None, [a, b], fallback, pts)
    np.testing.assert_allclose(out[0], apply_homography(H_A, pts[:1])[0])
    np.testing.assert_allclose(out[1], apply_homography(H_B, pts[1:2])[0])
    np.testing.assert_allclose(out[2], [30.0, 10.0])
    assert np.all(np.isnan(image_to_plan_with_regions(None, [a, b], None, pts)[2]))
    assert image_to_plan_with_regions(None, [a, b], None, np.zeros((0, 2))).shape == (0, 2)


def test_regions_undistort_before_their_homography() -> None:
    a = RegionHomography.create("a", [[0, 0], [100, 0], [100, 100], [0, 100]], H_A)
    assert isinstance(a, RegionHomography)
    raw = np.array([[10.0, 15.0]])
    from core.geometry import undistort_points

    expected = apply_homography(H_A, undistort_points(CAMERA, raw))
    np.testing.assert_allclose(image_to_plan_with_regions(CAMERA, [a], None, raw), expected, atol=1e-9)
