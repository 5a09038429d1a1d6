"""Vehicle footprints: oriented rectangles on the ground, from whatever the cameras saw.

Two ways in, both completing what is missing from the heading and the typical dimensions of
the class (:data:`core.classes.DIMENSIONS`), as the seed paper did:

* :func:`footprint_from_points` takes ground points on the vehicle's outline (projected
  ground-level key points of any camera: wheels, lights, box corners). With three or more
  points and no heading it fits the minimum-area rectangle; with a heading it measures the
  extents along and across it, and where the points do not span the class length or width
  (the far side was hidden) extends the rectangle away from the camera that saw them.
* :func:`refine_centres` fits a class-sized box standing on the ground to each camera's
  detection box, given the heading (from the track): Gauss-Newton on the footprint centre so
  that the projected box matches the detected one, in pixels, edge by edge, leaving out edges
  cut by the image border. This removes the bias of the first-pass estimate of
  :mod:`.projection` (the box centre is not exactly the image of the vehicle's centre: the near
  end looks bigger) and uses the track's class, where one frame's detector may have said
  "car" for a bus.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from ..classes import DIMENSIONS, class_index
from . import jit
from .detections import BoolArray, FloatArray

#: (4,) signs of the corners along and across the heading: front-left, front-right, rear-right,
#: rear-left (counter-clockwise seen from above).
_ALONG = np.array([0.5, 0.5, -0.5, -0.5])
_ACROSS = np.array([0.5, -0.5, -0.5, 0.5])


@dataclass(frozen=True)
class Footprint:
    """An oriented rectangle on the ground.

    Attributes:
        centre: (2,) plan metres. heading: radians, 0 = east, counter-clockwise.
        length, width: metres. measured: True where the dimension came from the points, not the
        class average (``(length_measured, width_measured)``).
    """

    centre: FloatArray
    heading: float
    length: float
    width: float
    measured: tuple[bool, bool] = (False, False)

    def corners(self) -> FloatArray:
        """(4, 2) corners, counter-clockwise, plan metres."""
        corners: FloatArray = rectangle_corners(
            self.centre[None], np.array([self.heading]), np.array([self.length]), np.array([self.width])
        )[0]
        return corners


def rectangle_corners(centre: FloatArray, heading: FloatArray, length: FloatArray, width: FloatArray) -> FloatArray:
    """(N, 4, 2) corners of N rectangles: ``centre`` (N, 2), ``heading`` (N,) rad, sizes (N,) m."""
    f = np.stack([np.cos(heading), np.sin(heading)], -1)
    left = np.stack([-np.sin(heading), np.cos(heading)], -1)
    out: FloatArray = (
        centre[:, None, :]
        + (_ALONG[None, :, None] * length[:, None, None]) * f[:, None, :]
        + (_ACROSS[None, :, None] * width[:, None, None]) * left[:, None, :]
    )
    return out


def cuboid_corners(centre: FloatArray, heading: FloatArray, dims: FloatArray) -> FloatArray:
    """(N, 8, 3) corners of boxes standing on the ground: bottom four, then top four.

    ``dims`` (N, 3) is length, width, height in metres.
    """
    base = rectangle_corners(centre, heading, dims[:, 0], dims[:, 1])
    out = np.empty((centre.shape[0], 8, 3))
    out[:, :4, :2] = base
    out[:, 4:, :2] = base
    out[:, :4, 2] = 0.0
    out[:, 4:, 2] = dims[:, 2:3]
    return out


def footprint_from_points(
    points: FloatArray,
    cls: str | int,
    heading: float | None = None,
    camera_xy: FloatArray | None = None,
) -> Footprint | None:
    """Oriented rectangle from ground points on a vehicle's outline (see the module docstring).

    Args:
        points: (K, 2) plan metres; NaN rows are ignored.
        cls: class name or index; its average dimensions fill in what the points do not show.
        heading: direction of travel, radians; None to take it from the points' long axis.
        camera_xy: (2,) plan position of the camera that saw the points; a rectangle that must
            grow is grown away from it (the hidden side). None: grown symmetrically.

    Returns:
        :class:`Footprint`, or None without a usable point (or with fewer than 3 and no heading).
    """
    ci = class_index(cls) if isinstance(cls, str) else int(cls)
    avg_len, avg_wid = (float(v) for v in DIMENSIONS[ci])
    pts = np.asarray(points, np.float64).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.shape[0] == 0 or (heading is None and pts.shape[0] < 3):
        return None
    if heading is None:
        (cx, cy), (w, h), ang = cv2.minAreaRect(pts.astype(np.float32))
        theta = np.radians(ang)
        if w < h:
            w, h, theta = h, w, theta + np.pi / 2
        return Footprint(np.array([cx, cy]), float(np.angle(np.exp(1j * theta))), float(w), float(h), (True, True))
    f = np.array([np.cos(heading), np.sin(heading)])
    left = np.array([-f[1], f[0]])
    a, c = pts @ f, pts @ left
    extents = []
    measured = []
    for coord, avg, axis in ((a, avg_len, f), (c, avg_wid, left)):
        lo, hi = float(coord.min()), float(coord.max())
        span = hi - lo
        # Points that span (nearly) the class dimension measure it; otherwise the far side was
        # hidden and the class average completes it.
        if span >= 0.8 * avg:
            extents.append((lo, hi))
            measured.append(True)
            continue
        grow = avg - span
        if camera_xy is None:
            extents.append((lo - grow / 2, hi + grow / 2))
        else:
            toward = float(np.dot(np.asarray(camera_xy, np.float64) - pts.mean(axis=0), axis))
            extents.append((lo - grow, hi) if toward > 0 else (lo, hi + grow))
        measured.append(False)
    (a0, a1), (c0, c1) = extents
    centre = f * (a0 + a1) / 2 + left * (c0 + c1) / 2
    return Footprint(centre, float(heading), a1 - a0, c1 - c0, (measured[0], measured[1]))


def rectangle_iou(a: FloatArray, b: FloatArray) -> FloatArray:
    """(N,) intersection over union of convex quadrilaterals ``a`` and ``b`` (N, 4, 2)."""
    out = np.zeros(a.shape[0])
    for i in range(a.shape[0]):
        pa, pb = a[i].astype(np.float32), b[i].astype(np.float32)
        if not (np.all(np.isfinite(pa)) and np.all(np.isfinite(pb))):
            out[i] = np.nan
            continue
        inter, _ = cv2.intersectConvexConvex(pa, pb)
        union = abs(cv2.contourArea(pa)) + abs(cv2.contourArea(pb)) - inter
        out[i] = inter / union if union > 0 else 0.0
    return out


def _predicted_boxes(
    project: Callable[[FloatArray], FloatArray],
    centre: FloatArray,
    heading: FloatArray,
    dims: FloatArray,
    offset: FloatArray | None = None,
) -> FloatArray:
    """(N, 4) image boxes (raw pixels) of cuboids ``dims`` (N, 3) m at ``centre + offset`` (N, 2) m,
    ``heading`` (N,) rad. A ``project`` that is a mapping's ``project_world`` (pose and lens known)
    goes through the compiled :func:`.jit.cuboid_boxes` when numba is there; the same numbers."""
    off = np.zeros(2) if offset is None else np.asarray(offset, np.float64)
    owner = getattr(project, "__self__", None)
    camera, pose = getattr(owner, "camera", None), getattr(owner, "pose", None)
    if (
        jit.AVAILABLE
        and getattr(project, "__name__", "") == "project_world"
        and camera is not None
        and pose is not None
        and camera.kind in ("pinhole", "fisheye")
    ):
        return jit.cuboid_boxes(
            pose.R,
            np.asarray(pose.centre, np.float64),
            camera.K,
            camera.dist,
            camera.kind == "fisheye",
            np.ascontiguousarray(centre, np.float64),
            np.ascontiguousarray(heading, np.float64),
            np.ascontiguousarray(dims, np.float64),
            off,
        )
    c = centre if offset is None else centre + off
    px = project(cuboid_corners(c, heading, dims).reshape(-1, 3)).reshape(-1, 8, 2)
    return np.concatenate([px.min(axis=1), px.max(axis=1)], axis=1)


def _edge_weights(
    box: FloatArray, image_size: tuple[int, int], border_margin_px: float
) -> tuple[FloatArray, BoolArray]:
    """Inverse variances (N, 4) of the edges ``x1, y1, x2, y2`` of boxes (N, 4), pixels^-2, 0 for
    an edge cut by the image border, and the cut mask (N, 4)."""
    w, h = image_size
    bw, bh = box[:, 2] - box[:, 0], box[:, 3] - box[:, 1]
    # Edge noise, pixels: the sides and the top move with the unknown true length, width and
    # height (class averages are used); the bottom edge is the ground contact of the nearest
    # corner and moves least.
    sigma = np.stack(
        [np.hypot(1.5, 0.05 * bw), np.hypot(1.5, 0.07 * bh), np.hypot(1.5, 0.05 * bw), np.hypot(1.5, 0.03 * bh)], axis=1
    )
    cut = np.stack(
        [
            box[:, 0] <= border_margin_px,
            box[:, 1] <= border_margin_px,
            box[:, 2] >= w - border_margin_px,
            box[:, 3] >= h - border_margin_px,
        ],
        axis=1,
    )
    return np.where(cut, 0.0, 1.0 / sigma**2), cut


def heading_costs(
    project: Callable[[FloatArray], FloatArray],
    box: FloatArray,
    centre0: FloatArray,
    dims: FloatArray,
    image_size: tuple[int, int],
    candidates: FloatArray,
    *,
    border_margin_px: float = 2.0,
    edge_cap: float = 9.0,
) -> FloatArray:
    """How badly a class-sized box at each candidate heading explains each detected box (one camera).

    For every detection and candidate heading the footprint centre is refitted
    (:func:`refine_centres`, two Gauss-Newton steps from ``centre0``) and the squared edge
    residuals, in units of their noise, are summed (each capped at ``edge_cap``, so an occluded
    edge costs at most that; edges cut by the image border are left out). A footprint is the same
    rectangle at ``h`` and ``h + pi``, so candidates in ``[0, pi)`` are enough.

    Args:
        project: world points (M, 3) metres -> raw pixels (M, 2) of this camera.
        box: (N, 4) detected boxes, raw pixels. centre0: (N, 2) plan metres.
        dims: (N, 3) length, width, height, metres. image_size: ``(width, height)`` pixels.
        candidates: (H,) headings, radians.

    Returns:
        (N, H) cost (dimensionless); ``4 * edge_cap`` where the refit failed.
    """
    n, m = box.shape[0], candidates.shape[0]
    if n == 0 or m == 0:
        return np.zeros((n, m))
    cost = box_costs(
        project,
        np.repeat(box, m, axis=0),
        np.repeat(centre0, m, axis=0),
        np.tile(candidates, n),
        np.repeat(dims, m, axis=0),
        image_size,
        border_margin_px=border_margin_px,
        edge_cap=edge_cap,
    )
    out: FloatArray = cost.reshape(n, m)
    return out


def box_costs(
    project: Callable[[FloatArray], FloatArray],
    box: FloatArray,
    centre0: FloatArray,
    heading: FloatArray,
    dims: FloatArray,
    image_size: tuple[int, int],
    *,
    border_margin_px: float = 2.0,
    edge_cap: float = 9.0,
) -> FloatArray:
    """How badly a cuboid of ``dims`` at ``heading`` explains each detected box (one camera).

    The footprint centre is refitted first (:func:`refine_centres`, two Gauss-Newton steps from
    ``centre0``); the cost is the sum of the squared edge residuals in units of their noise, each
    capped at ``edge_cap`` (an occluded edge costs at most that; edges cut by the image border are
    left out).

    Args:
        project: world points (M, 3) metres -> raw pixels (M, 2) of this camera.
        box: (N, 4) detected boxes, raw pixels. centre0: (N, 2) plan metres. heading: (N,) radians.
        dims: (N, 3) length, width, height, metres. image_size: ``(width, height)`` pixels.

    Returns:
        (N,) cost (dimensionless); ``4 * edge_cap`` where the refit failed.
    """
    if box.shape[0] == 0:
        return np.zeros(0)
    centre, _, ok = refine_centres(
        project, box, centre0, heading, dims, image_size, iterations=2, border_margin_px=border_margin_px
    )
    weight, _ = _edge_weights(box, image_size, border_margin_px)
    r = _predicted_boxes(project, centre, heading, dims) - box
    term = np.minimum(np.where(np.isfinite(r), weight * r * r, edge_cap), edge_cap)
    cost: FloatArray = np.where(ok, term.sum(axis=1), 4.0 * edge_cap)
    return cost


def refine_centres(
    project: Callable[[FloatArray], FloatArray],
    box: FloatArray,
    centre0: FloatArray,
    heading: FloatArray,
    dims: FloatArray,
    image_size: tuple[int, int],
    *,
    iterations: int = 1,
    border_margin_px: float = 2.0,
    floor_m: float = 0.15,
    edge_hidden: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Footprint centres whose projected boxes best match the detected boxes (one camera).

    Args:
        project: world points (M, 3) metres -> raw pixels (M, 2) of this camera (NaN if not imaged).
        box: (N, 4) detected boxes ``x1, y1, x2, y2``, raw pixels.
        centre0: (N, 2) starting footprint centres, plan metres (e.g. the track's position).
        heading: (N,) radians. dims: (N, 3) length, width, height, metres.
        image_size: ``(width, height)`` pixels; edges within ``border_margin_px`` are left out.
        iterations: Gauss-Newton steps.
        floor_m: 1-sigma model error added to the covariance (dimensions are class averages).
        edge_hidden: (N, 4) share of each edge ``x1, y1, x2, y2`` that a nearer road user covers
            (:func:`.occlusion.edge_cover`); an edge counts by the share of it in view. None: all in view.

    Returns:
        ``(centre (N, 2), cov (N, 2, 2), ok (N,))``; where ``ok`` is False (fewer than two usable
        edges, a box the model cannot reproduce, no convergence) ``centre0`` is returned.
    """
    n = box.shape[0]
    weight, cut = _edge_weights(box, image_size, border_margin_px)
    if edge_hidden is not None:
        # An edge under a nearer road user is where the visible part ends, not the vehicle.
        weight = weight * (1.0 - np.clip(edge_hidden, 0.0, 1.0))
        cut = cut | (weight <= 0.0)
    c = centre0.copy()
    info = np.zeros((n, 2, 2))
    step = 0.05
    ok = np.count_nonzero(~cut, axis=1) >= 2
    for _ in range(iterations):
        b0 = _predicted_boxes(project, c, heading, dims)
        bx = _predicted_boxes(project, c, heading, dims, np.array([step, 0.0]))
        by = _predicted_boxes(project, c, heading, dims, np.array([0.0, step]))
        jac = np.stack([(bx - b0) / step, (by - b0) / step], axis=2)  # (n, 4, 2)
        r = b0 - box
        good = np.all(np.isfinite(jac), axis=(1, 2)) & np.all(np.isfinite(r), axis=1)
        jw = jac * weight[:, :, None]
        info = np.einsum("nki,nkj->nij", jw, jac)
        grad = np.einsum("nki,nk->ni", jw, np.where(np.isfinite(r), r, 0.0))
        det = info[:, 0, 0] * info[:, 1, 1] - info[:, 0, 1] * info[:, 1, 0]
        good &= det > 1e-12
        inv = np.zeros_like(info)
        inv[good, 0, 0] = info[good, 1, 1]
        inv[good, 1, 1] = info[good, 0, 0]
        inv[good, 0, 1] = -info[good, 0, 1]
        inv[good, 1, 0] = -info[good, 1, 0]
        inv[good] /= det[good, None, None]
        delta = -np.einsum("nij,nj->ni", inv, grad)
        # A step longer than 3 m means the model does not explain the box (wrong class, a
        # merged detection): give up on that one rather than wander off.
        good &= np.hypot(delta[:, 0], delta[:, 1]) < 3.0
        ok &= good
        c = np.where(ok[:, None], c + np.where(ok[:, None], delta, 0.0), c)
    det = info[:, 0, 0] * info[:, 1, 1] - info[:, 0, 1] * info[:, 1, 0]
    ok &= det > 1e-12
    cov = np.full((n, 2, 2), np.nan)
    safe = np.where(ok, det, 1.0)
    cov[:, 0, 0] = info[:, 1, 1] / safe
    cov[:, 1, 1] = info[:, 0, 0] / safe
    cov[:, 0, 1] = cov[:, 1, 0] = -info[:, 0, 1] / safe
    cov[:, 0, 0] += floor_m**2
    cov[:, 1, 1] += floor_m**2
    c = np.where(ok[:, None], c, centre0)
    return c, cov, ok
