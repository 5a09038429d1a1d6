"""The plan image's pixel ↔ metre transform (pure: numpy only).

A plan image (aerial photo or drawing) has pixels x right, y down. Plan coordinates are metres,
x east, y north. The transform is a 3×3 similarity matrix ``M`` with ``[x, y, 1]ᵀ ∝ M [u, v, 1]ᵀ``,
set by the user in one of two ways:

* two points and the distance between them (the image is taken as north-up; the origin is the
  image's bottom-left corner, so the whole plan has x ≥ 0, y ≥ 0), or
* two points with their latitude/longitude: local east-north metres about the first point
  (equirectangular approximation: under 1 mm of error across a 1 km site), which also gives the
  image's rotation.

Points, distances or coordinates that cannot give a transform raise a
:class:`~core.geometry.camera.GeometryError` saying which.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from core.geometry.camera import FloatArray, GeometryError, as_points

EARTH_RADIUS_M = 6_371_008.8  # mean Earth radius (IUGG)
MIN_POINT_SEPARATION_PX = 10.0


def _two_points(p1_px: npt.ArrayLike, p2_px: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    a = np.asarray(p1_px, dtype=np.float64).reshape(-1)
    b = np.asarray(p2_px, dtype=np.float64).reshape(-1)
    if a.shape != (2,) or b.shape != (2,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise GeometryError("bad_points", "Click two points on the plan image (each an x, y pixel position).")
    if float(np.hypot(*(b - a))) < MIN_POINT_SEPARATION_PX:
        raise GeometryError(
            "points_too_close",
            f"The two scale points are less than {MIN_POINT_SEPARATION_PX:g} px apart; pick two points "
            "far apart (e.g. the ends of a long kerb or stop line).",
        )
    return a, b


def pixel_to_plan_from_distance(
    p1_px: npt.ArrayLike, p2_px: npt.ArrayLike, distance_m: float, image_height_px: int
) -> FloatArray:
    """Scale from two plan-image points ``distance_m`` metres apart; north-up, origin bottom-left."""
    points = _two_points(p1_px, p2_px)
    if not (math.isfinite(distance_m) and distance_m > 0):
        raise GeometryError("bad_distance", "Give the distance between the two points as a positive number of metres.")
    if image_height_px <= 0:
        raise GeometryError("bad_image", "The plan image has no height; upload it again.")
    a, b = points
    scale = distance_m / float(np.hypot(*(b - a)))
    return np.array([[scale, 0.0, 0.0], [0.0, -scale, scale * image_height_px], [0.0, 0.0, 1.0]])


def latlon_to_local_m(lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike, lat0_deg: float, lon0_deg: float) -> FloatArray:
    """East-north metres of (N,) latitudes/longitudes about (lat0, lon0); returns (N, 2)."""
    lat = np.radians(np.asarray(lat_deg, dtype=np.float64).reshape(-1))
    lon = np.radians(np.asarray(lon_deg, dtype=np.float64).reshape(-1))
    lat0, lon0 = math.radians(lat0_deg), math.radians(lon0_deg)
    east = EARTH_RADIUS_M * math.cos(lat0) * (lon - lon0)
    north = EARTH_RADIUS_M * (lat - lat0)
    return np.column_stack([east, north])


def pixel_to_plan_from_latlon(
    p1_px: npt.ArrayLike,
    p2_px: npt.ArrayLike,
    latlon1: tuple[float, float],
    latlon2: tuple[float, float],
) -> FloatArray:
    """Similarity (scale, rotation, translation) from two points with known (lat, lon) in degrees.

    The plan origin is the first point; x east, y north in metres.
    """
    points = _two_points(p1_px, p2_px)
    for lat, lon in (latlon1, latlon2):
        if not (math.isfinite(lat) and math.isfinite(lon) and -90 < lat < 90 and -180 <= lon <= 180):
            raise GeometryError(
                "bad_latlon", "Give latitude between -90 and 90 and longitude between -180 and 180 degrees."
            )
    a, b = points
    target = latlon_to_local_m([latlon1[0], latlon2[0]], [latlon1[1], latlon2[1]], *latlon1)
    ground = float(np.hypot(*(target[1] - target[0])))
    if ground < 1.0:
        raise GeometryError(
            "latlon_too_close", "The two points are less than 1 m apart on the ground; pick points farther apart."
        )
    # Image (u, v) with v down becomes a right-handed (u, -v); then a complex-number similarity
    # z ↦ s·e^{iθ}·z + t maps it onto (east, north).
    src = (b[0] - a[0]) + 1j * -(b[1] - a[1])
    dst = complex(*(target[1] - target[0]))
    rotation_scale = dst / src
    c, s = rotation_scale.real, rotation_scale.imag
    # [x, y] = [[c, s], [s, -c]] [u, v] + t  (the -v flip folded into the matrix)
    linear = np.array([[c, s], [s, -c]])
    translation = target[0] - linear @ a
    return np.array([[c, s, translation[0]], [s, -c, translation[1]], [0.0, 0.0, 1.0]])


def apply_plan_transform(matrix: npt.ArrayLike, pts: npt.ArrayLike) -> FloatArray:
    """Map (N, 2) points through a 3×3 transform (pixels → metres, or its inverse)."""
    m = np.asarray(matrix, dtype=np.float64)
    p = as_points(pts)
    if p.shape[0] == 0:
        return np.zeros((0, 2))
    h = np.column_stack([p, np.ones(len(p))]) @ m.T
    return np.asarray(h[:, :2] / h[:, 2:3], dtype=np.float64)


def metres_per_pixel(matrix: npt.ArrayLike) -> float:
    """The plan image's scale (a similarity has the same scale in every direction)."""
    m = np.asarray(matrix, dtype=np.float64)
    return float(math.sqrt(abs(np.linalg.det(m[:2, :2]))))
