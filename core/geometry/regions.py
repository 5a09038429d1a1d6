"""Several homography regions per camera: named image polygons, each fitted on the pairs inside it.

Where the ground is not one plane (a crowned road, a ramp, a sidewalk above the roadway), one
homography per part of the image is more accurate than one for the whole frame, as the seed paper
did for vehicles (Fig. 10). A region is a polygon in raw image pixels; a pair **belongs to** every
region whose polygon contains its image point (boundary included), and each region's homography
is fitted on those pairs only. A raw point is mapped with the first listed region that contains
it; a point outside every region uses the camera's whole-image homography (fitted on all pairs),
or is NaN when there is none (:func:`image_to_plan_with_regions`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..problems import Problem
from .camera import CameraModel, FloatArray, GeometryError, as_points, undistort_points
from .homography import (
    HomographyFit,
    RegionHomography,
    _apply_front,
    assign_regions,
    fit_homography,
    points_in_polygon,
)

#: Longest region name accepted (characters).
MAX_REGION_NAME = 60


def check_region(name: str, polygon_px: npt.ArrayLike, image_size: tuple[int, int] | None) -> None:
    """Check that a region can be used: a name, >= 3 finite vertices, an area, inside the frame.

    Args:
        name: the region's label (non-empty, at most :data:`MAX_REGION_NAME` characters).
        polygon_px: (M, 2) vertices in raw image pixels.
        image_size: ``(width, height)`` of the frame, or None when unknown (not checked).

    Raises:
        GeometryError: ``bad_name``, ``bad_polygon`` or ``outside_image``, saying why not.
    """
    if not name.strip():
        raise GeometryError("bad_name", "Give the region a name, e.g. 'north approach'.")
    if len(name) > MAX_REGION_NAME:
        raise GeometryError("bad_name", f"Region names are at most {MAX_REGION_NAME} characters.")
    try:
        poly = as_points(polygon_px, "polygon_px")
    except ValueError:
        raise GeometryError("bad_polygon", f"Region {name!r} must be a polygon of [u, v] points.") from None
    if poly.shape[0] < 3 or not np.all(np.isfinite(poly)):
        raise GeometryError("bad_polygon", f"Region {name!r} needs at least 3 points with finite coordinates.")
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    if area < 1.0:
        raise GeometryError("bad_polygon", f"Region {name!r} has no area (its points lie on a line).")
    if image_size is not None and (
        poly.min() < 0 or poly[:, 0].max() > image_size[0] or poly[:, 1].max() > image_size[1]
    ):
        raise GeometryError(
            "outside_image",
            f"Region {name!r} reaches outside the {image_size[0]}×{image_size[1]} frame; draw it inside the frame.",
        )


@dataclass(frozen=True, eq=False)
class RegionFit:
    """One region's share of the pairs and its homography fit.

    Attributes:
        name: the region's label.
        polygon_px: (M, 2) raw-pixel vertices.
        members: indices (into the camera's pairs) of the pairs whose image point is inside.
        fit: the homography fitted on those pairs, or the :class:`~core.problems.Problem` saying why
            there is none (fewer than 4 pairs inside, collinear, ...).
    """

    name: str
    polygon_px: FloatArray
    members: tuple[int, ...]
    fit: HomographyFit | Problem

    @property
    def residuals_m(self) -> dict[int, float]:
        """``{pair index: error in metres under this region's fit}`` (empty without a fit)."""
        if not isinstance(self.fit, HomographyFit):
            return {}
        return {i: float(e) for i, e in zip(self.members, self.fit.residuals_m, strict=True)}


def region_members(polygon_px: npt.ArrayLike, image_px: npt.ArrayLike) -> tuple[int, ...]:
    """Indices of the image points (N, 2) inside or on the polygon (M, 2)."""
    return tuple(int(i) for i in np.nonzero(points_in_polygon(polygon_px, image_px))[0])


def fit_regions(
    image_px: npt.ArrayLike,
    plan_m: npt.ArrayLike,
    camera: CameraModel | None,
    regions: Sequence[tuple[str, npt.ArrayLike]],
    ransac_threshold_m: float = 0.5,
) -> list[RegionFit]:
    """Fit one homography per region on the pairs inside it.

    Args:
        image_px: (N, 2) raw image pixels of all the camera's pairs.
        plan_m: (N, 2) plan metres of the same pairs.
        camera: intrinsics (None: an ideal camera).
        regions: ``(name, polygon (M, 2) raw pixels)`` in lookup order.
        ransac_threshold_m: as for :func:`~.homography.fit_homography`.

    Returns:
        One :class:`RegionFit` per region, in the same order; a region that cannot be fitted has the
        problem saying why (this does not raise for it).
    """
    img = as_points(image_px, "image_px")
    plan = as_points(plan_m, "plan_m")
    out = []
    for name, polygon in regions:
        poly = as_points(polygon, "polygon_px")
        members = region_members(poly, img) if img.shape[0] else ()
        fit: HomographyFit | Problem
        if len(members) < 4:
            fit = Problem(
                "too_few_points",
                f"Region {name!r} has {len(members)} pair(s) inside: add {4 - len(members)} more in it "
                "(4 at least, spread over the region).",
            )
        else:
            idx = list(members)
            try:
                fit = fit_homography(img[idx], plan[idx], camera, ransac_threshold_m)
            except GeometryError as exc:
                fit = Problem(exc.code, f"Region {name!r}: {exc.message} (pair numbers count within the region)")
        out.append(RegionFit(name=name, polygon_px=poly, members=members, fit=fit))
    return out


def image_to_plan_with_regions(
    camera: CameraModel | None,
    regions: Sequence[RegionHomography],
    fallback_H: npt.ArrayLike | None,
    raw_px: npt.ArrayLike,
) -> FloatArray:
    """Raw pixels (N, 2) -> plan metres (N, 2): the first region containing the point, else ``fallback_H``.

    ``fallback_H`` (3, 3) is the camera's whole-image homography (undistorted px -> plan m), or
    None: then points outside every region are NaN. Points that cannot be undistorted, or lie
    beyond the horizon of the homography used, are NaN.
    """
    p = as_points(raw_px)
    idx = assign_regions(regions, p)
    und = undistort_points(camera, p)
    out = np.full_like(p, np.nan)
    for k, region in enumerate(regions):
        sel = idx == k
        if np.any(sel):
            out[sel] = _apply_front(np.asarray(region.H, dtype=np.float64), und[sel])
    rest = idx < 0
    if fallback_H is not None and np.any(rest):
        out[rest] = _apply_front(np.asarray(fallback_H, dtype=np.float64), und[rest])
    return out


__all__ = [
    "MAX_REGION_NAME",
    "RegionFit",
    "check_region",
    "fit_regions",
    "image_to_plan_with_regions",
    "region_members",
]
