"""Image-to-plan mappings, injected into projection (and so into tracking) as a protocol.

Projection, fusion and tracking never hard-wire a homography: they call a :class:`GroundMapping`,
which turns raw image pixels into plan metres (x east, y north) and, when it knows it, tells where
the camera is. :class:`HomographyMapping` (one ``H`` per camera) and :class:`RegionMapping` (one
``H`` per image region, the camera's whole-image ``H`` outside them) wrap :mod:`core.geometry`;
tests can pass any object with the same two members, e.g. an affine map for a drone's plan-view
detections.

A camera whose ``H`` came from a fitted camera pose (``"ground_model": "pose"``, or chosen by
:func:`core.geometry.fit_ground_model` when ``H`` is fitted here) is a
:class:`HomographyMapping` too: on the ground the pose *is* that homography, and its pose (from
:func:`camera_pose`, exact for such an ``H``) maps points above the ground
(:meth:`HomographyMapping.to_plan_at_height`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from core.geometry import (
    CameraModel,
    GeometryError,
    RegionHomography,
    apply_homography,
    assign_regions,
    distort_points,
    fit_ground_model,
    fit_homography,
    image_to_plan,
    image_to_plan_with_regions,
    points_in_polygon,
    pose_image_to_plan,
    region_members,
    undistort_points,
)

from ..problems import CoreError, Problem
from .detections import BoolArray, FloatArray


class CalibrationError(CoreError):
    """A camera has no usable calibration; the message names the camera (one problem, code ``"calibration"``)."""

    def __init__(self, camera: str, problem: str) -> None:
        super().__init__([Problem("calibration", f"camera {camera!r}: {problem}")])
        self.camera = camera
        self.problem = problem


@runtime_checkable
class GroundMapping(Protocol):
    """Raw image pixels of one camera -> plan metres on the ground (z = 0).

    ``camera_position`` is the camera centre ``(x, y, height)`` in plan metres, or None when
    unknown; projection uses it to correct for points above the ground (ankles, a vehicle's
    mid-height). ``roi`` is an (M, 2) raw-pixel polygon outside which detections are ignored, or
    None for the whole image.
    """

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the raw frame, pixels."""
        ...

    @property
    def camera_position(self) -> FloatArray | None:
        """(3,) camera centre in plan metres (z = height), or None."""
        ...

    @property
    def roi(self) -> FloatArray | None:
        """(M, 2) raw-pixel polygon where detections count, or None for the whole frame."""
        ...

    def to_plan(self, raw_px: FloatArray) -> FloatArray:
        """(N, 2) raw pixels -> (N, 2) plan metres; NaN rows where the point has no ground image."""
        ...


@dataclass(frozen=True, eq=False)
class HomographyMapping:
    """One homography for the whole image (see :func:`core.geometry.image_to_plan`).

    Attributes:
        camera: lens model used to undistort; None for an ideal (already undistorted) camera.
        H: (3, 3) undistorted pixels -> plan metres, ``w > 0`` on the visible ground.
        image_size: ``(width, height)`` raw pixels.
        camera_position: (3,) camera centre in plan metres, or None (see :func:`camera_pose`).
        roi: (M, 2) raw-pixel polygon, or None.
        pose: full pose (for :meth:`project_world`), or None.
    """

    camera: CameraModel | None
    H: FloatArray
    image_size: tuple[int, int]
    camera_position: FloatArray | None = None
    roi: FloatArray | None = None
    pose: CameraPose | None = None

    def to_plan(self, raw_px: FloatArray) -> FloatArray:
        """(N, 2) raw pixels -> (N, 2) plan metres (NaN above the horizon)."""
        return image_to_plan(self.camera, self.H, raw_px)

    def jacobian(self, raw_px: FloatArray, und_px: FloatArray | None = None) -> FloatArray:
        """(N, 2, 2) d(plan metres)/d(raw pixels), without extra undistortions (see :func:`homography_jacobian`).

        ``und_px`` (N, 2) is the undistorted points if known.
        """
        u = undistort_points(self.camera, raw_px) if und_px is None else und_px
        return homography_jacobian(self.camera, self.H, u)

    def to_plan_with_jacobian(self, raw_px: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(to_plan(raw_px), jacobian(raw_px))`` with a single undistortion."""
        u = undistort_points(self.camera, raw_px)
        plan = apply_front(self.H, u)
        return plan, self.jacobian(raw_px, u)

    def project_world(self, points: FloatArray) -> FloatArray:
        """(M, 3) plan points (metres, z up) -> (M, 2) raw pixels; NaN behind the camera.

        Needs ``pose`` and ``camera``; raises ``ValueError`` without them.
        """
        if self.pose is None or self.camera is None:
            raise ValueError("projecting 3D points needs the camera pose and lens model")
        return project_points(self.camera, self.pose, points)

    def to_plan_at_height(self, raw_px: FloatArray, height_m: FloatArray | float) -> FloatArray:
        """(N, 2) raw pixels -> (N, 2) plan metres of the point on each ray ``height_m`` above the ground.

        ``height_m`` is a scalar or (N,) metres (a pedestrian's head, a headlight). Exact
        ray-plane intersection through the pose; NaN where the ray does not reach that height in
        front of the camera. Needs ``pose`` and ``camera``; raises ``ValueError`` without them.
        """
        if self.pose is None or self.camera is None:
            raise ValueError("points above the ground need the camera pose and lens model")
        t = -self.pose.R @ self.pose.centre
        return pose_image_to_plan(self.camera, self.pose.R, t, raw_px, height_m)


def homography_jacobian(camera: CameraModel | None, H: FloatArray, und_px: FloatArray) -> FloatArray:
    """(N, 2, 2) d(plan metres)/d(raw pixels) of ``H`` after undistortion, at undistorted pixels (N, 2).

    ``J = J_H(u) J_dist(u)^-1``: the homography's Jacobian at the undistorted point ``u`` (closed
    form) times the inverse of the lens distortion's Jacobian there (forward differences of
    :func:`core.geometry.distort_points`, which is cheap, unlike the iterative
    undistortion).
    """
    u, h = und_px, H
    w = u[:, 0] * h[2, 0] + u[:, 1] * h[2, 1] + h[2, 2]
    px = (u[:, 0] * h[0, 0] + u[:, 1] * h[0, 1] + h[0, 2]) / w
    py = (u[:, 0] * h[1, 0] + u[:, 1] * h[1, 1] + h[1, 2]) / w
    j_h = np.empty((u.shape[0], 2, 2))
    j_h[:, 0, 0] = (h[0, 0] - px * h[2, 0]) / w
    j_h[:, 0, 1] = (h[0, 1] - px * h[2, 1]) / w
    j_h[:, 1, 0] = (h[1, 0] - py * h[2, 0]) / w
    j_h[:, 1, 1] = (h[1, 1] - py * h[2, 1]) / w
    if camera is None:
        return j_h
    step = 0.5
    d0 = distort_points(camera, u)
    dx = distort_points(camera, u + np.array([step, 0.0]))
    dy = distort_points(camera, u + np.array([0.0, step]))
    j_d = np.stack([(dx - d0) / step, (dy - d0) / step], axis=2)  # d raw / d und
    det = j_d[:, 0, 0] * j_d[:, 1, 1] - j_d[:, 0, 1] * j_d[:, 1, 0]
    inv = np.stack([np.stack([j_d[:, 1, 1], -j_d[:, 0, 1]], -1), np.stack([-j_d[:, 1, 0], j_d[:, 0, 0]], -1)], -2)
    out: FloatArray = j_h @ (inv / det[:, None, None])
    return out


def project_points(camera: CameraModel, pose: CameraPose, points: FloatArray) -> FloatArray:
    """World points (M, 3) -> raw pixels (M, 2) through pose and lens; NaN behind the camera.

    The same lens models as :func:`core.geometry.distort_points` (OpenCV standard and
    fisheye), written out in numpy row by row because this is the inner loop of the vehicle box
    fits: about 20x faster than ``cv2.projectPoints``, which also computes a 15-column Jacobian.
    """
    r, c = pose.R, pose.centre
    x, y, z = points[:, 0] - c[0], points[:, 1] - c[1], points[:, 2] - c[2]
    xc = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z
    yc = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z
    zc = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z
    zc = np.where(zc > 1e-6, zc, np.nan)
    a, b = xc / zc, yc / zc
    d = camera.dist
    if camera.kind == "pinhole":
        k1, k2, p1, p2 = d[:4]
        k3 = d[4] if d.size > 4 else 0.0
        r2 = a * a + b * b
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a)
        yd = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b
    else:
        rr = np.sqrt(a * a + b * b)
        th = np.arctan(rr)
        t2 = th * th
        thd = th * (1.0 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
        scale = np.where(rr > 1e-12, thd / np.where(rr > 1e-12, rr, 1.0), 1.0)
        xd, yd = a * scale, b * scale
    k = camera.K
    return np.column_stack([k[0, 0] * xd + k[0, 1] * yd + k[0, 2], k[1, 1] * yd + k[1, 2]])


@dataclass(frozen=True, eq=False)
class RegionMapping:
    """One homography per image region (see :func:`core.geometry.image_to_plan_with_regions`).

    A raw point uses the first region whose polygon contains it; a point outside every region uses
    ``fallback_H``, the camera's whole-image homography (NaN when it is None). ``pose`` (from the
    whole-image homography) serves :meth:`project_world` and the height correction, approximately:
    regions exist because the ground is not one plane.

    Attributes:
        camera: lens model, or None.
        regions: the regions in lookup order, each with its (3, 3) homography.
        image_size: ``(width, height)`` raw pixels.
        camera_position: (3,) camera centre in plan metres, or None.
        roi: (M, 2) raw-pixel polygon, or None.
        fallback_H: (3, 3) whole-image homography, or None.
        pose: full pose of the whole-image homography, or None.
    """

    camera: CameraModel | None
    regions: tuple[RegionHomography, ...]
    image_size: tuple[int, int]
    camera_position: FloatArray | None = None
    roi: FloatArray | None = None
    fallback_H: FloatArray | None = None
    pose: CameraPose | None = None

    def to_plan(self, raw_px: FloatArray) -> FloatArray:
        """(N, 2) raw pixels -> (N, 2) plan metres (the fallback, or NaN, outside every region)."""
        return image_to_plan_with_regions(self.camera, self.regions, self.fallback_H, raw_px)

    def to_plan_with_jacobian(self, raw_px: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(to_plan(raw_px) (N, 2), d plan / d raw (N, 2, 2))``, each point with its region's ``H``."""
        u = undistort_points(self.camera, raw_px)
        idx = assign_regions(self.regions, raw_px)
        plan = np.full((raw_px.shape[0], 2), np.nan)
        jac = np.full((raw_px.shape[0], 2, 2), np.nan)
        homographies = [np.asarray(r.H, np.float64) for r in self.regions]
        for k, h in [*enumerate(homographies), (-1, self.fallback_H)]:
            sel = idx == k
            if h is not None and np.any(sel):
                plan[sel] = apply_front(h, u[sel])
                jac[sel] = homography_jacobian(self.camera, h, u[sel])
        return plan, jac

    def project_world(self, points: FloatArray) -> FloatArray:
        """(M, 3) plan points -> (M, 2) raw pixels through the whole-image pose; needs ``pose``."""
        if self.pose is None or self.camera is None:
            raise ValueError("projecting 3D points needs the camera pose and lens model")
        return project_points(self.camera, self.pose, points)


@dataclass(frozen=True)
class CameraPose:
    """Camera pose in the plan frame.

    Attributes:
        R: (3, 3) rotation, plan (x east, y north, z up) -> camera (x right, y down, z forward).
        centre: (3,) camera centre in plan metres; ``centre[2]`` is the height above the ground.
    """

    R: FloatArray
    centre: FloatArray


def camera_pose(K: npt.ArrayLike, H: npt.ArrayLike) -> CameraPose:
    """Recover the camera pose from its intrinsics and ground homography (Zhang's decomposition).

    ``inv(H)`` maps plan ``(x, y, 1)`` to undistorted pixels and equals ``s K [r1 r2 t]``; with the
    sign convention of :func:`core.geometry.fit_homography` (``w > 0`` in view) ``s > 0``.

    Args:
        K: (3, 3) camera matrix, pixels.
        H: (3, 3) undistorted pixels -> plan metres.

    Returns:
        :class:`CameraPose`.

    Raises:
        GeometryError: ``singular``, ``mirrored`` or ``below_ground`` when H is singular or puts the
            camera at or below the ground (a mirrored plan, or an H that does not belong to this K).
    """
    k = np.asarray(K, np.float64).reshape(3, 3)
    h = np.asarray(H, np.float64).reshape(3, 3)
    try:
        m = np.linalg.solve(k, np.linalg.inv(h))
    except np.linalg.LinAlgError as exc:
        raise GeometryError("singular", "The homography or camera matrix is singular.") from exc
    scale = 2.0 / (np.linalg.norm(m[:, 0]) + np.linalg.norm(m[:, 1]))
    r1, r2, t = m[:, 0] * scale, m[:, 1] * scale, m[:, 2] * scale
    # Nearest rotation to [r1 r2 r1 x r2] (the columns are only nearly orthonormal for a fitted H).
    u, _, vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    rot = u @ vt
    if np.linalg.det(rot) < 0:
        raise GeometryError("mirrored", "The homography mirrors the plan; check that plan x is east and y north.")
    centre = -rot.T @ t
    if not np.all(np.isfinite(centre)) or centre[2] <= 0:
        raise GeometryError("below_ground", "The homography puts the camera at or below the ground.")
    return CameraPose(R=rot, centre=centre)


def _lens(name: str, cam: Mapping[str, Any]) -> tuple[CameraModel, tuple[int, int]]:
    size = cam.get("image_size")
    if not (isinstance(size, Sequence) and len(size) == 2):
        raise CalibrationError(name, "no image_size; give [width, height] in pixels")
    if cam.get("K") is None:
        raise CalibrationError(name, "no calibration: the camera matrix K is missing")
    try:
        model = CameraModel.create(str(cam.get("model", "pinhole")), cam["K"], cam.get("dist", [0, 0, 0, 0]), size)
    except GeometryError as exc:
        raise CalibrationError(name, f"no usable lens calibration: {exc.message}") from exc
    return model, (int(size[0]), int(size[1]))


def _whole_image_h(name: str, cam: Mapping[str, Any], model: CameraModel) -> FloatArray:
    if cam.get("H") is not None:
        h = np.asarray(cam["H"], np.float64)
        if h.shape != (3, 3) or not np.all(np.isfinite(h)):
            raise CalibrationError(name, "H must be a finite 3x3 matrix")
        return h
    pairs = cam.get("point_pairs") or []
    if len(pairs) < 4:
        raise CalibrationError(name, "no calibration: give H or at least 4 point_pairs")
    image, plan = [p["image"] for p in pairs], [p["plan"] for p in pairs]
    if cam.get("nominal_lens"):  # a guessed K: a pose from it would be wrong, the homography is not
        try:
            return fit_homography(image, plan, model).H
        except GeometryError as exc:
            raise CalibrationError(name, f"the homography could not be fitted: {exc.message}") from exc
    chosen = fit_ground_model(image, plan, model)
    if chosen.H is None:
        raise CalibrationError(name, f"the homography could not be fitted: {chosen.reason}")
    return chosen.H


def mapping_from_site_camera(cam: Mapping[str, Any]) -> HomographyMapping | RegionMapping:
    """Build the mapping of one ``cameras`` entry of a Site file.

    Uses ``H`` when given, else fits it from ``point_pairs`` (the camera pose's homography when it
    is as good, see :func:`core.geometry.choose_ground_model`). The camera position comes
    from :func:`camera_pose` (None when the decomposition fails: projection then skips the height
    correction). A camera with ``regions`` gives a :class:`RegionMapping`: each region's ``H``
    (fitted from the pairs inside it when omitted), the whole-image ``H`` outside them.

    Raises:
        CalibrationError: naming the camera, when the lens model is invalid or neither ``H`` nor
            at least 4 ``point_pairs`` are given, a fit fails, or a region has no homography.
    """
    name = str(cam.get("name", "?"))
    model, size = _lens(name, cam)
    regions = cam.get("regions") or []
    try:
        h: FloatArray | None = _whole_image_h(name, cam, model)
    except CalibrationError:
        if not regions:
            raise
        h = None  # regions alone: NaN outside them
    found = _pose_or_none(model, h)
    roi = cam.get("roi")
    roi_px = np.asarray(roi, np.float64).reshape(-1, 2) if roi else None
    if regions:
        return RegionMapping(
            camera=model,
            regions=tuple(_region(name, cam, model, r) for r in regions),
            image_size=size,
            camera_position=found.centre if found else None,
            roi=roi_px,
            fallback_H=h,
            pose=found,
        )
    if h is None:
        raise CalibrationError(name, "no whole-image homography")
    return HomographyMapping(
        camera=model,
        H=h,
        image_size=size,
        camera_position=found.centre if found else None,
        roi=roi_px,
        pose=found,
    )


def _pose_or_none(model: CameraModel, h: FloatArray | None) -> CameraPose | None:
    """The pose of the lens ``model`` with the (3, 3) ground homography ``h``; None without ``h`` or when the
    decomposition fails (see :func:`camera_pose`)."""
    if h is None:
        return None
    try:
        return camera_pose(model.K, h)
    except GeometryError:
        return None


def _region(name: str, cam: Mapping[str, Any], model: CameraModel, entry: Mapping[str, Any]) -> RegionHomography:
    label = str(entry.get("name", "?"))
    polygon = entry.get("polygon")
    if polygon is None:
        raise CalibrationError(name, f"region {label!r} has no polygon")
    h = entry.get("H")
    if h is None:
        pairs = cam.get("point_pairs") or []
        inside = region_members(polygon, [p["image"] for p in pairs]) if pairs else ()
        if len(inside) < 4:
            raise CalibrationError(
                name, f"region {label!r} has no homography and {len(inside)} point pair(s) inside (4 needed)"
            )
        try:
            h = fit_homography([pairs[i]["image"] for i in inside], [pairs[i]["plan"] for i in inside], model).H
        except GeometryError as exc:
            raise CalibrationError(name, f"region {label!r}: {exc.message}") from exc
    try:
        return RegionHomography.create(label, polygon, h)
    except GeometryError as exc:
        raise CalibrationError(name, exc.message) from exc


def mappings_from_site(site: Mapping[str, Any]) -> dict[str, HomographyMapping | RegionMapping]:
    """One mapping per camera of a Site-file dict, keyed by camera name.

    Raises:
        CalibrationError: for the first camera without a usable calibration.
    """
    out: dict[str, HomographyMapping | RegionMapping] = {}
    for cam in site.get("cameras", []):
        out[str(cam.get("name"))] = mapping_from_site_camera(cam)
    return out


def apply_front(H: FloatArray, und_px: FloatArray) -> FloatArray:
    """Undistorted pixels (N, 2) -> plan (N, 2) by ``H``; NaN where ``w <= 0`` (above the
    horizon), as :func:`core.geometry.image_to_plan` does after undistorting."""
    out = apply_homography(H, und_px)
    w = und_px @ H[2, :2] + H[2, 2]
    with np.errstate(invalid="ignore"):
        out[~(w > 0)] = np.nan
    return out


def in_roi(mapping: GroundMapping, raw_px: FloatArray) -> BoolArray:
    """(N,) bool: raw pixels inside the mapping's ROI (all True without one)."""
    if mapping.roi is None:
        return np.ones(raw_px.shape[0], dtype=bool)
    return points_in_polygon(mapping.roi, raw_px)


def plan_jacobian(
    mapping: GroundMapping, raw_px: FloatArray, step_px: float = 0.5, at: FloatArray | None = None
) -> FloatArray:
    """(N, 2, 2) Jacobian d(plan metres)/d(raw pixels) by forward differences.

    Column 0 is the derivative along image x, column 1 along image y; NaN where the mapping is
    undefined at a neighbouring point. Works for any mapping, lens distortion included. ``at``
    (N, 2) is ``mapping.to_plan(raw_px)`` when the caller has it already (saves one call). A
    half-pixel forward step is plenty for a covariance: the map is smooth on that scale.
    """
    n = raw_px.shape[0]
    offsets = np.array([[step_px, 0.0], [0.0, step_px]])
    probe = (raw_px[None, :, :] + offsets[:, None, :]).reshape(-1, 2)
    plan = mapping.to_plan(probe).reshape(2, n, 2)
    base = mapping.to_plan(raw_px) if at is None else at
    jac = np.empty((n, 2, 2))
    jac[:, :, 0] = (plan[0] - base) / step_px
    jac[:, :, 1] = (plan[1] - base) / step_px
    return jac
