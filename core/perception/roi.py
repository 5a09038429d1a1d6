"""Regions of interest: ground polygons in raw-image pixels (the paper crops to the crosswalks).

A detection is kept when its ground point lies inside (or on the edge of) any ROI. To save
inference the detector sees only crops around the ROIs: each ROI's bounding box widened by a
margin, with head-room above it (a person standing on the far edge of a crosswalk reaches well
above the polygon), and crops that overlap are merged when one crop is no larger than the two.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from core.geometry import points_in_polygon

Polygon = NDArray[np.float32]  # (M, 2) x, y in raw-image pixels
Rect = tuple[int, int, int, int]  # x1, y1, x2, y2 (integer pixel corners, x2/y2 exclusive)


def as_polygons(rois: Sequence[Sequence[Sequence[float]]] | Sequence[NDArray[np.floating]] | None) -> list[Polygon]:
    """Normalise ROIs to (M, 2) float32 arrays (``None`` → no ROIs, i.e. the whole frame)."""
    return [np.asarray(p, dtype=np.float32).reshape(-1, 2) for p in (rois or [])]


def check_rois(rois: Sequence[Polygon], width: int, height: int) -> str | None:
    """``None`` when every ROI is a usable polygon inside the ``width`` × ``height`` frame, else why not."""
    for i, polygon in enumerate(rois, start=1):
        if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3:
            return f"ROI {i} has {len(polygon)} points; a region needs at least 3 (x, y) vertices"
        if not np.all(np.isfinite(polygon)):
            return f"ROI {i} has a vertex that is not a number; redraw it"
        outside = (polygon[:, 0] < 0) | (polygon[:, 0] > width) | (polygon[:, 1] < 0) | (polygon[:, 1] > height)
        if outside.any():
            x, y = polygon[int(np.argmax(outside))]
            return (
                f"ROI {i} has a vertex at ({x:g}, {y:g}), outside the {width}×{height} frame; "
                "redraw it inside the picture (was it drawn on a frame of another camera or size?)"
            )
        if abs(cv2.contourArea(polygon)) < 1.0:
            return f"ROI {i} has no area (its points are on one line); redraw it"
    return None


def points_in_rois(points: NDArray[np.floating], rois: Sequence[Polygon]) -> NDArray[np.bool_]:
    """(N, 2) points → (N,) True where a point is inside or on the edge of any ROI (all True if none)."""
    pts = np.asarray(points, np.float64).reshape(-1, 2)
    if not rois:
        return np.ones(len(pts), bool)
    inside = np.zeros(len(pts), bool)
    for polygon in rois:
        inside |= points_in_polygon(np.asarray(polygon, np.float64).reshape(-1, 2), pts)
    return inside


def distance_to_rois(points: NDArray[np.floating], rois: Sequence[Polygon]) -> NDArray[np.float32]:
    """(N, 2) points → signed distance in pixels to the nearest ROI (positive inside; +inf if no ROIs)."""
    pts = np.asarray(points, np.float32).reshape(-1, 2)
    if not rois:
        return np.full(len(pts), np.inf, np.float32)
    best = np.full(len(pts), -np.inf, np.float32)
    for polygon in rois:
        contour = polygon.reshape(-1, 1, 2)
        for i, (x, y) in enumerate(pts):
            best[i] = max(best[i], cv2.pointPolygonTest(contour, (float(x), float(y)), True))
    return best


def _area(r: Rect) -> int:
    return max(0, r[2] - r[0]) * max(0, r[3] - r[1])


def _union(a: Rect, b: Rect) -> Rect:
    return min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])


def crop_rects(
    rois: Sequence[Polygon], width: int, height: int, *, margin: int = 16, headroom: float = 0.25
) -> list[Rect]:
    """Crops of the frame the detector must see: the whole frame without ROIs.

    Each ROI's bounding box grows by ``margin`` pixels on every side and by ``headroom`` × the
    frame height above; overlapping crops merge when the merged crop's area is at most the sum of
    the two (it then costs no more detector input than keeping them apart).
    """
    if not rois:
        return [(0, 0, width, height)]
    rects: list[Rect] = []
    for polygon in rois:
        x1, y1 = np.floor(polygon.min(axis=0)).astype(int)
        x2, y2 = np.ceil(polygon.max(axis=0)).astype(int)
        rects.append(
            (
                max(0, int(x1) - margin),
                max(0, int(y1) - margin - round(headroom * height)),
                min(width, int(x2) + margin),
                min(height, int(y2) + margin),
            )
        )
    merged = True
    while merged and len(rects) > 1:
        merged = False
        for i in range(len(rects)):
            for j in range(i + 1, len(rects)):
                union = _union(rects[i], rects[j])
                if _area(union) <= _area(rects[i]) + _area(rects[j]):
                    rects[i] = union
                    del rects[j]
                    merged = True
                    break
            if merged:
                break
    return rects
