"""Synthetic accuracy of plan-view calibration: how far off are plan positions?

A known camera (:class:`GroundView`: intrinsics plus pose) looks at the ground plane z = 0.
:func:`simulate_calibration` projects plan points into the raw image, adds clicking noise to the
pixels, fits a homography with :func:`~.homography.fit_homography` exactly as the workbench does,
and :func:`evaluate_error_map` measures the plan-position error of the fitted homography over a
grid covering the calibrated area (the convex hull of the pairs' plan points).
:func:`render_error_map_png` draws the map with a colour legend (used by the docs).

Conventions: plan metres, x east, y north, z up; camera coordinates x right, y down, z forward;
``X_cam = R @ X_world + t``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from ..problems import Problem
from .camera import BoolArray, CameraModel, FloatArray, GeometryError, as_points, denormalize_points, distort_points
from .homography import HomographyFit, fit_homography, image_to_plan, points_in_polygon
from .pose import PoseFit, fit_ground_model

#: Ground points closer to the camera's image plane than this (metres, along z) are "behind".
_MIN_DEPTH_M = 1e-6


@dataclass(frozen=True, eq=False)
class GroundView:
    """A camera with a known pose over the ground plane.

    Attributes:
        camera: intrinsics.
        R: (3, 3) rotation, world -> camera.
        t: (3,) translation in metres, world -> camera (``X_cam = R X_world + t``).
    """

    camera: CameraModel
    R: FloatArray
    t: FloatArray

    @property
    def centre_m(self) -> FloatArray:
        """(3,) camera centre in plan metres (x east, y north, z up)."""
        return np.asarray(-self.R.T @ self.t, dtype=np.float64)


def look_at(camera: CameraModel, position_m: npt.ArrayLike, target_m: npt.ArrayLike) -> GroundView:
    """A view from ``position_m`` (3,) towards ``target_m`` (3,), metres, with the image upright.

    Image x points right and image y down (world z projects upwards in the image).

    Raises:
        ValueError: if the camera looks straight up or down (the image roll is undefined).
    """
    c = np.asarray(position_m, dtype=np.float64).reshape(3)
    forward = np.asarray(target_m, dtype=np.float64).reshape(3) - c
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("look_at needs a viewing direction that is not vertical")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rot = np.stack([right, down, forward])
    return GroundView(camera=camera, R=rot, t=-rot @ c)


def view_of_area(camera: CameraModel, position_m: npt.ArrayLike, area_m: npt.ArrayLike) -> GroundView:
    """A view from ``position_m`` (3,) metres aimed at the ground points ``area_m`` (N, 2).

    The heading is the mean direction to the points; the pitch is midway between the steepest
    and the shallowest depression angle to them, so the area is centred vertically.
    """
    c = np.asarray(position_m, dtype=np.float64).reshape(3)
    d = as_points(area_m, "area_m") - c[:2]
    horizontal = np.linalg.norm(d, axis=1)
    depression = np.arctan2(c[2], horizontal)
    heading = np.mean(d / horizontal[:, None], axis=0)
    heading /= np.linalg.norm(heading)
    pitch = 0.5 * (depression.min() + depression.max())
    return look_at(camera, c, c + np.array([*(heading * np.cos(pitch)), -np.sin(pitch)]))


def ground_homography(view: GroundView) -> FloatArray:
    """(3, 3) exact homography, undistorted pixels -> plan metres, for the ground plane z = 0.

    Scaled like :func:`~.homography.fit_homography`: unit Frobenius norm, ``w > 0`` in front.
    """
    plane_to_image = view.camera.K @ np.column_stack([view.R[:, 0], view.R[:, 1], view.t])
    h = np.linalg.inv(plane_to_image)  # w = 1 / depth > 0 for ground in front
    return np.asarray(h / np.linalg.norm(h), dtype=np.float64)


def project_ground(view: GroundView, plan_m: npt.ArrayLike) -> FloatArray:
    """Ground points (N, 2) plan metres -> raw (distorted) image pixels (N, 2).

    Rows behind the camera (or, for a fisheye, 90 degrees or more off-axis) are NaN; rows may
    fall outside the image (see :func:`in_image`).
    """
    plan = as_points(plan_m, "plan_m")
    xc = np.column_stack([plan, np.zeros(plan.shape[0])]) @ view.R.T + view.t
    out = np.full_like(plan, np.nan)
    front = xc[:, 2] > _MIN_DEPTH_M
    if np.any(front):
        und = denormalize_points(view.camera.K, xc[front, :2] / xc[front, 2:3])
        out[front] = distort_points(view.camera, und)
    return out


def in_image(camera: CameraModel, px: npt.ArrayLike) -> BoolArray:
    """(N,) bool: finite pixels (N, 2) inside the ``camera.image_size`` frame."""
    p = as_points(px)
    width, height = camera.image_size
    with np.errstate(invalid="ignore"):
        inside: BoolArray = (p[:, 0] >= 0) & (p[:, 0] <= width) & (p[:, 1] >= 0) & (p[:, 1] <= height)
    return inside


@dataclass(frozen=True, eq=False)
class ErrorMap:
    """Plan-position error of a homography over the calibrated area.

    Attributes:
        x_m: (nx,) grid cell centres, east, metres.
        y_m: (ny,) grid cell centres, north, metres.
        error_m: (ny, nx) distance between the plan position the homography gives for the
            (noise-free) image of a cell centre and the true position, metres; NaN outside the
            calibrated area or where the ground is not visible in the image, inf where the
            homography puts a visible cell beyond its horizon.
        hull_m: (M, 2) convex hull of the pairs' plan points (the calibrated area), metres.
        pairs_plan_m: (N, 2) plan points of the pairs, metres.
        fit: the homography fit, when made by :func:`simulate_calibration`.
    """

    x_m: FloatArray
    y_m: FloatArray
    error_m: FloatArray
    hull_m: FloatArray
    pairs_plan_m: FloatArray
    fit: HomographyFit | None = None

    @property
    def valid(self) -> FloatArray:
        """(K,) the errors of the cells in the calibrated, visible area (not NaN), metres."""
        return np.asarray(self.error_m[~np.isnan(self.error_m)], dtype=np.float64)

    @property
    def max_m(self) -> float:
        """Largest error over the calibrated area, metres (NaN if no cell is valid)."""
        return float(np.max(self.valid)) if self.valid.size else float("nan")

    @property
    def p95_m(self) -> float:
        """95th percentile of the error, metres."""
        return float(np.percentile(self.valid, 95)) if self.valid.size else float("nan")

    @property
    def rms_m(self) -> float:
        """RMS error, metres."""
        return float(np.sqrt(np.mean(self.valid**2))) if self.valid.size else float("nan")


def convex_hull(pts: npt.ArrayLike) -> FloatArray:
    """(M, 2) convex hull vertices (counter-clockwise) of points (N, 2)."""
    p = as_points(pts)
    if p.shape[0] < 3:
        return p
    hull = cv2.convexHull(p.astype(np.float32).reshape(-1, 1, 2), returnPoints=False)
    out: FloatArray = p[np.asarray(hull).reshape(-1)]
    return out


def evaluate_error_map(
    view: GroundView,
    camera: CameraModel | None,
    H: npt.ArrayLike,
    pairs_plan_m: npt.ArrayLike,
    spacing_m: float = 0.25,
    fit: HomographyFit | None = None,
) -> ErrorMap:
    """Error map of a homography ``H`` (undistorted px -> plan m) used with intrinsics ``camera``.

    Args:
        view: the true camera and pose (ground truth).
        camera: the intrinsics used to undistort before ``H`` (``view.camera`` if known exactly).
        H: (3, 3) fitted homography.
        pairs_plan_m: (N >= 3, 2) plan points of the pairs; their convex hull is evaluated.
        spacing_m: grid spacing, metres.
        fit: stored on the result for reference.
    """
    plan = as_points(pairs_plan_m, "pairs_plan_m")
    hull = convex_hull(plan)
    if plan.shape[0] == 0:
        return ErrorMap(np.zeros(0), np.zeros(0), np.zeros((0, 0)), hull, plan, fit)
    lo, hi = plan.min(axis=0), plan.max(axis=0)
    x = np.arange(lo[0] + spacing_m / 2, hi[0], spacing_m)
    y = np.arange(lo[1] + spacing_m / 2, hi[1], spacing_m)
    gx, gy = np.meshgrid(x, y)
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    error = np.full(grid.shape[0], np.nan)
    inside = points_in_polygon(hull, grid) if hull.shape[0] >= 3 else np.zeros(grid.shape[0], dtype=bool)
    px = project_ground(view, grid[inside])
    seen = in_image(view.camera, px)
    est = image_to_plan(camera, H, px[seen])
    idx = np.nonzero(inside)[0][seen]
    with np.errstate(invalid="ignore"):
        error[idx] = np.where(np.all(np.isfinite(est), axis=1), np.linalg.norm(est - grid[idx], axis=1), np.inf)
    return ErrorMap(x_m=x, y_m=y, error_m=error.reshape(gx.shape), hull_m=hull, pairs_plan_m=plan, fit=fit)


def simulate_calibration(
    view: GroundView,
    pairs_plan_m: npt.ArrayLike,
    noise_px: float = 1.0,
    seed: int = 0,
    spacing_m: float = 0.25,
    ransac_threshold_m: float = 0.5,
) -> ErrorMap:
    """Click the pairs with pixel noise, fit a homography, and map its error.

    Args:
        view: the true camera and pose; its intrinsics are used (known) for the fit.
        pairs_plan_m: (N >= 4, 2) plan points of landmarks the user would click, metres.
        noise_px: standard deviation of the clicking noise per image axis, pixels.
        seed: random seed of the noise.
        spacing_m: grid spacing of the error map, metres.
        ransac_threshold_m: passed to :func:`~.homography.fit_homography`.

    Returns:
        :class:`ErrorMap` (with ``fit``).

    Raises:
        GeometryError: the fit's; also ``outside_image`` when a pair is not visible in the image.
    """
    plan = as_points(pairs_plan_m, "pairs_plan_m")
    px = project_ground(view, plan)
    hidden = np.nonzero(~in_image(view.camera, px))[0]
    if hidden.size:
        raise GeometryError("outside_image", f"Pairs {hidden.tolist()} are not visible in the image.")
    noisy = px + np.random.default_rng(seed).normal(0.0, noise_px, px.shape)
    fit = fit_homography(noisy, plan, view.camera, ransac_threshold_m=ransac_threshold_m)
    return evaluate_error_map(view, view.camera, fit.H, plan, spacing_m, fit)


def monte_carlo_error_map(
    view: GroundView,
    pairs_plan_m: npt.ArrayLike,
    noise_px: float = 1.0,
    n_trials: int = 20,
    seed: int = 0,
    spacing_m: float = 0.25,
) -> ErrorMap:
    """Per-cell RMS over ``n_trials`` noise draws of :func:`simulate_calibration`'s error.

    The result's ``error_m`` (ny, nx) is the root-mean-square plan error at each cell, metres:
    the typical error a user clicking with ``noise_px`` pixels of noise should expect there.
    ``fit`` is None. Raises the first trial's :class:`GeometryError` if any trial fails, and
    ``no_trials`` when ``n_trials < 1``.
    """
    maps: list[FloatArray] = []
    first: ErrorMap | None = None
    for trial in range(n_trials):
        one = simulate_calibration(view, pairs_plan_m, noise_px, seed + trial, spacing_m)
        first = one if first is None else first
        maps.append(one.error_m)
    if first is None:
        raise GeometryError("no_trials", "n_trials must be at least 1.")
    rms = np.sqrt(np.mean(np.stack(maps) ** 2, axis=0))
    return ErrorMap(x_m=first.x_m, y_m=first.y_m, error_m=rms, hull_m=first.hull_m, pairs_plan_m=first.pairs_plan_m)


@dataclass(frozen=True, eq=False)
class ModelComparison:
    """Per-cell RMS error maps of the homography, the camera pose and the automatic choice.

    Attributes:
        maps: ``{"homography": ErrorMap, "pose": ErrorMap, "chosen": ErrorMap}``; ``error_m``
            (ny, nx) is the per-cell RMS over the trials, metres (``chosen``: of whichever model
            :func:`~.pose.choose_ground_model` picked in each trial).
        pose_chosen: in how many trials the pose was chosen.
        n_trials: number of noise draws.
    """

    maps: dict[str, ErrorMap]
    pose_chosen: int
    n_trials: int


def compare_ground_models(
    view: GroundView,
    pairs_plan_m: npt.ArrayLike,
    noise_px: float = 1.0,
    n_trials: int = 20,
    seed: int = 0,
    spacing_m: float = 0.25,
) -> ModelComparison:
    """Homography vs camera pose from the same noisy clicks (:func:`~.pose.fit_ground_model`).

    Each trial clicks ``pairs_plan_m`` (N, 2) with ``noise_px`` pixels of Gaussian noise per axis
    (seed ``seed + trial``), fits both models with the known intrinsics, and maps the error of
    each over the calibrated area; returns the per-cell RMS maps. Raises a :class:`GeometryError`
    when a pair is not visible, a fit fails, or ``n_trials < 1``.
    """
    plan = as_points(pairs_plan_m, "pairs_plan_m")
    px = project_ground(view, plan)
    hidden = np.nonzero(~in_image(view.camera, px))[0]
    if hidden.size:
        raise GeometryError("outside_image", f"Pairs {hidden.tolist()} are not visible in the image.")
    if n_trials < 1:
        raise GeometryError("no_trials", "n_trials must be at least 1.")
    stacks: dict[str, list[FloatArray]] = {"homography": [], "pose": [], "chosen": []}
    first: ErrorMap | None = None
    chosen = 0
    for trial in range(n_trials):
        noisy = px + np.random.default_rng(seed + trial).normal(0.0, noise_px, px.shape)
        fit = fit_ground_model(noisy, plan, view.camera)
        if not isinstance(fit.homography, HomographyFit):
            raise GeometryError(fit.homography.code, fit.homography.message)
        if not isinstance(fit.pose, PoseFit):
            problem = fit.pose or Problem("no_pose", "No camera pose was fitted.")
            raise GeometryError(problem.code, problem.message)
        chosen_h = fit.pose.H if fit.model == "pose" else fit.homography.H
        for key, h in (("homography", fit.homography.H), ("pose", fit.pose.H), ("chosen", chosen_h)):
            one = evaluate_error_map(view, view.camera, h, plan, spacing_m)
            first = first or one
            stacks[key].append(one.error_m)
        chosen += fit.model == "pose"
    assert first is not None
    maps = {
        key: ErrorMap(
            x_m=first.x_m,
            y_m=first.y_m,
            error_m=np.sqrt(np.mean(np.stack(m) ** 2, axis=0)),
            hull_m=first.hull_m,
            pairs_plan_m=first.pairs_plan_m,
        )
        for key, m in stacks.items()
    }
    return ModelComparison(maps=maps, pose_chosen=chosen, n_trials=n_trials)


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------

_BG = (255, 255, 255)
_OUTSIDE = (215, 215, 215)
_INK = (20, 20, 20)
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def render_error_map_png(
    error_map: ErrorMap,
    path: str | Path | None = None,
    *,
    vmax_m: float | None = None,
    threshold_m: float | None = 0.1,
    width_px: int = 480,
    title: str = "",
) -> bytes:
    """Draw an error map as a PNG (north up) with a colour legend strip; returns the PNG bytes.

    Args:
        error_map: the map to draw; cells outside the calibrated area are grey.
        path: also write the PNG there.
        vmax_m: error (metres) at the top of the colour scale; default the map's maximum.
        threshold_m: draw the contour where the error crosses this many metres (None: none).
        width_px: approximate width of the map part of the image, pixels.
        title: caption lines (``\n``-separated) above the statistics line (max / p95 / RMS).
    """
    err = error_map.error_m[::-1]  # row 0 = north
    ny, nx = err.shape
    cell = max(1, int(width_px // max(nx, 1)))
    top = float(vmax_m) if vmax_m is not None else (error_map.max_m if error_map.valid.size else 1.0)
    top = top if np.isfinite(top) and top > 0 else 1.0
    area = ~np.isnan(err)  # calibrated and visible
    levels = np.clip(np.nan_to_num(err, nan=0.0) / top * 255.0, 0, 255).astype(np.uint8)
    colour = cv2.applyColorMap(levels, cv2.COLORMAP_VIRIDIS)
    colour[~area] = _OUTSIDE
    colour = cv2.resize(colour, (nx * cell, ny * cell), interpolation=cv2.INTER_NEAREST)

    lines = [
        *(t for t in title.split("\n") if t),
        f"max {error_map.max_m:.3f} m   p95 {error_map.p95_m:.3f} m   "
        f"RMS {error_map.rms_m:.3f} m   (x east, y north; grey: outside the calibrated area)",
    ]
    text_w = max(cv2.getTextSize(t, _FONT, 0.42, 1)[0][0] for t in lines) + 8
    pad, caption, legend = 12, 8 + 18 * len(lines), 100
    h_map, w_map = colour.shape[:2]
    canvas = np.full((caption + h_map + 2 * pad, max(w_map + 2 * pad + legend, text_w), 3), _BG, np.uint8)
    ox, oy = pad, caption + pad  # where the map's top-left corner goes
    canvas[oy : oy + h_map, ox : ox + w_map] = colour
    for i, text in enumerate(lines):
        cv2.putText(canvas, text, (4, 18 + 18 * i), _FONT, 0.42, _INK, 1, cv2.LINE_AA)

    def to_px(pts: FloatArray) -> npt.NDArray[np.int32]:
        step_x = error_map.x_m[1] - error_map.x_m[0] if nx > 1 else 1.0
        step_y = error_map.y_m[1] - error_map.y_m[0] if ny > 1 else 1.0
        col = (pts[:, 0] - error_map.x_m[0]) / step_x + 0.5
        row = (error_map.y_m[-1] - pts[:, 1]) / step_y + 0.5
        return np.round(np.column_stack([ox + col * cell, oy + row * cell])).astype(np.int32)

    if threshold_m is not None:
        mask = (area & (err > threshold_m)).astype(np.uint8)
        over = cv2.resize(mask, (nx * cell, ny * cell), interpolation=cv2.INTER_NEAREST)
        contours, _ = cv2.findContours(over, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE, offset=(ox, oy))
        cv2.drawContours(canvas, contours, -1, (255, 255, 255), 1, cv2.LINE_AA)
    if error_map.hull_m.shape[0] >= 3:
        cv2.polylines(canvas, [to_px(error_map.hull_m).reshape(-1, 1, 2)], True, _INK, 1, cv2.LINE_AA)
    for u, v in to_px(error_map.pairs_plan_m):
        cv2.circle(canvas, (int(u), int(v)), 4, _INK, -1, cv2.LINE_AA)
        cv2.circle(canvas, (int(u), int(v)), 2, (255, 255, 255), -1, cv2.LINE_AA)
    bar_h = max(h_map - 30, 20)
    ramp = np.linspace(255, 0, bar_h).astype(np.uint8)[:, None].repeat(16, axis=1)
    x0, y0 = w_map + 2 * pad + 6, caption + pad + 24
    canvas[y0 : y0 + bar_h, x0 : x0 + 16] = cv2.applyColorMap(ramp, cv2.COLORMAP_VIRIDIS)
    for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
        y = int(y0 + (1.0 - frac) * (bar_h - 1))
        cv2.line(canvas, (x0 + 16, y), (x0 + 20, y), _INK, 1)
        cv2.putText(canvas, f"{frac * top:.2f}", (x0 + 22, y + 4), _FONT, 0.4, _INK, 1, cv2.LINE_AA)
    cv2.putText(canvas, "error (m)", (x0 - 4, y0 - 10), _FONT, 0.4, _INK, 1, cv2.LINE_AA)
    ok, png = cv2.imencode(".png", canvas, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise RuntimeError("PNG encoding failed")
    data = bytes(np.asarray(png).tobytes())
    if path is not None:
        Path(path).write_bytes(data)
    return data
