"""The plan image's pixel ↔ metre transform from two points."""

from __future__ import annotations

import numpy as np
import pytest

from core.geometry.camera import GeometryError
from core.geometry.plan import (
    apply_plan_transform,
    latlon_to_local_m,
    metres_per_pixel,
    pixel_to_plan_from_distance,
    pixel_to_plan_from_latlon,
)


def test_two_points_and_a_distance_give_a_north_up_scale_with_origin_bottom_left() -> None:
    m = pixel_to_plan_from_distance([100, 500], [400, 100], distance_m=25.0, image_height_px=600)
    assert metres_per_pixel(m) == pytest.approx(25.0 / 500.0)  # the points are 500 px apart (3-4-5)
    np.testing.assert_allclose(apply_plan_transform(m, [[0, 600], [0, 0], [100, 500]]), [[0, 0], [0, 30], [5, 5]])


def test_the_transform_round_trips_through_its_inverse() -> None:
    m = pixel_to_plan_from_distance([0, 0], [200, 0], distance_m=10.0, image_height_px=300)
    pts = np.array([[12.5, 40.0], [199.0, 299.0], [0.0, 0.0]])
    np.testing.assert_allclose(apply_plan_transform(np.linalg.inv(m), apply_plan_transform(m, pts)), pts)


def test_no_points_map_to_no_points() -> None:
    assert apply_plan_transform(np.eye(3), np.zeros((0, 2))).shape == (0, 2)


@pytest.mark.parametrize(
    ("p1", "p2", "distance", "code"),
    [
        ([10, 10], [12, 11], 5.0, "points_too_close"),
        ([10, 10], [300, 10], 0.0, "bad_distance"),
        ([10, 10], [300, 10], float("nan"), "bad_distance"),
        ([float("nan"), 10], [300, 10], 5.0, "bad_points"),
    ],
)
def test_an_unusable_scale_raises_a_geometry_error_with_advice(
    p1: list[float], p2: list[float], distance: float, code: str
) -> None:
    with pytest.raises(GeometryError) as raised:
        pixel_to_plan_from_distance(p1, p2, distance_m=distance, image_height_px=400)
    assert raised.value.code == code
    assert raised.value.message


def test_a_degree_of_latitude_is_about_111_km() -> None:
    np.testing.assert_allclose(latlon_to_local_m([51.0], [0.0], 50.0, 0.0), [[0.0, 111_195.0]], rtol=1e-4)


def test_latlon_points_give_rotation_and_scale_of_a_rotated_plan() -> None:
    # A plan image drawn 90° rotated: image +u points north, image +v (down) points east.
    lat0, lon0 = 48.0, 11.0
    north_100m = 100.0 / 111_195.0
    m = pixel_to_plan_from_latlon([50, 50], [250, 50], (lat0, lon0), (lat0 + north_100m, lon0))
    assert metres_per_pixel(m) == pytest.approx(0.5, rel=1e-3)
    np.testing.assert_allclose(apply_plan_transform(m, [[50, 50], [250, 50]]), [[0, 0], [0, 100]], atol=0.05)
    east = apply_plan_transform(m, [[50, 150]])[0]  # 100 px down the image = 50 m east
    np.testing.assert_allclose(east, [50.0, 0.0], atol=0.05)


def test_latlon_outside_the_globe_is_refused() -> None:
    with pytest.raises(GeometryError) as raised:
        pixel_to_plan_from_latlon([0, 0], [100, 0], (95.0, 0.0), (48.0, 11.0))
    assert raised.value.code == "bad_latlon"
