"""A full camera pose from the same point pairs as the homography, when the intrinsics are known.

On the ground plane z = 0 a camera with known intrinsics ``K`` and pose ``(R, t)`` is the
homography ``inv(K [r1 r2 t])`` (undistorted pixels -> plan metres), but with 6 degrees of freedom
instead of 8. :func:`fit_pose` fits that pose from clicked pairs: the degeneracy checks and the
outlier flags of :func:`~.homography.fit_homography` (same pairs, same threshold in metres), an
IPPE start (``cv2.solvePnPGeneric``, planar points) on the undistorted inliers, then
Levenberg-Marquardt on the **raw-pixel** reprojection error (the clicking noise is in the raw
image, so this is the maximum-likelihood pose for Gaussian clicks, fisheye included).

:func:`choose_ground_model` says which of the two to use: the pose is a special case of the
homography, so an F-test on their image residuals tells whether the 2 extra parameters of the
homography explain real misfit (wrong intrinsics, or not a plane) or only clicking noise.

A pose also maps points above the ground (:func:`pose_image_to_plan` with ``height_m``).

Conventions: plan metres, x east, y north, z up; camera x right, y down, z forward;
``X_cam = R @ X_plan + t``; the camera centre is ``-R.T @ t``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt
from scipy import optimize, stats

from ..problems import Problem
from .camera import BoolArray, CameraModel, FloatArray, GeometryError, as_points, distort_points, undistort_points
from .homography import HomographyFit, _dlt, apply_homography, fit_homography

GroundModel = Literal["homography", "pose"]

#: Significance of the F-test that rejects the pose in favour of the homography.
F_TEST_ALPHA = 0.01
#: Residual standard deviation assumed at least (raw pixels), so that noise-free pairs do not make
#: the F-test reject a pose for rounding errors.
RESIDUAL_FLOOR_PX = 0.05
#: With exactly 4 pairs the homography is exact; the pose is kept if it reprojects within this.
FOUR_PAIR_MAX_RMS_PX = 2.0
_MIN_DEPTH = 1e-9


@dataclass(frozen=True, eq=False)
class PoseFit:
    """Result of :func:`fit_pose`.

    Attributes:
        R: (3, 3) rotation, plan -> camera.
        t: (3,) translation, metres (``X_cam = R X_plan + t``).
        centre_m: (3,) camera centre in plan metres; ``centre_m[2]`` is its height above the ground.
        H: (3, 3) the pose's ground homography, undistorted pixels -> plan metres, unit norm,
            ``w > 0`` on the ground (the sign convention of :func:`~.homography.fit_homography`).
        residuals_m: (N,) distance in metres between where the pose puts each pair's image point on
            the ground and its plan point.
        reprojection_px: (N,) distance in raw pixels between the projection of each plan point and
            the clicked image point.
        inlier_mask: (N,) bool, the pairs the pose was fitted on (the homography's inliers).
        rms_m: RMS of ``residuals_m`` over inliers, metres.
        rms_px: RMS of ``reprojection_px`` over inliers, raw pixels.
        warnings: notes that do not prevent use of the pose.
    """

    R: FloatArray
    t: FloatArray
    centre_m: FloatArray
    H: FloatArray
    residuals_m: FloatArray
    reprojection_px: FloatArray
    inlier_mask: BoolArray
    rms_m: float
    rms_px: float
    warnings: tuple[str, ...]


def pose_homography(K: npt.ArrayLike, R: npt.ArrayLike, t: npt.ArrayLike) -> FloatArray:
    """(3, 3) ground homography of a pose: undistorted pixels -> plan metres on z = 0.

    Unit Frobenius norm, ``w > 0`` for ground in front of the camera (``w`` = 1 / depth).
    """
    k, r = np.asarray(K, np.float64), np.asarray(R, np.float64)
    plane_to_image = k @ np.column_stack([r[:, 0], r[:, 1], np.asarray(t, np.float64).reshape(3)])
    h = np.asarray(np.linalg.inv(plane_to_image), dtype=np.float64)
    return np.asarray(h / np.linalg.norm(h), dtype=np.float64)


def pose_plan_to_image(camera: CameraModel, R: npt.ArrayLike, t: npt.ArrayLike, points_m: npt.ArrayLike) -> FloatArray:
    """Plan points (N, 2) on the ground, or (N, 3) with z up, metres -> raw image pixels (N, 2).

    Rows behind the camera are NaN.
    """
    p = np.asarray(points_m, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"points_m must have shape (N, 2) or (N, 3), got {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(p.shape[0])])
    xc = p @ np.asarray(R, np.float64).T + np.asarray(t, np.float64).reshape(3)
    out = np.full((p.shape[0], 2), np.nan)
    front = xc[:, 2] > _MIN_DEPTH
    if np.any(front):
        k = camera.K
        und = xc[front, :2] / xc[front, 2:3] @ k[:2, :2].T + k[:2, 2]
        out[front] = distort_points(camera, und)
    return out


def pose_image_to_plan(
    camera: CameraModel, R: npt.ArrayLike, t: npt.ArrayLike, raw_px: npt.ArrayLike, height_m: npt.ArrayLike = 0.0
) -> FloatArray:
    """Raw image pixels (N, 2) -> plan (x, y) metres (N, 2) where the ray is ``height_m`` above ground.

    ``height_m`` is a scalar or (N,) metres (0: the ground; a pedestrian's head, a headlight: more).
    Rows that cannot be undistorted, or whose ray does not reach that height in front of the
    camera (above the horizon, or a point higher than the camera), are NaN.
    """
    r, tv = np.asarray(R, np.float64), np.asarray(t, np.float64).reshape(3)
    und = undistort_points(camera, raw_px)
    rays = np.column_stack([und, np.ones(und.shape[0])]) @ np.linalg.inv(camera.K).T @ r  # (N, 3) plan frame
    centre = -r.T @ tv
    h = np.broadcast_to(np.asarray(height_m, np.float64), (und.shape[0],))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (h - centre[2]) / rays[:, 2]
        out = centre[:2] + s[:, None] * rays[:, :2]
    out[~(s > 0)] = np.nan
    return np.asarray(out, dtype=np.float64)


def _rotation(rvec: FloatArray) -> FloatArray:
    return np.asarray(cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3))[0], dtype=np.float64)


def _initial_pose(und: FloatArray, plan_c: FloatArray, K: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """IPPE on undistorted pixels: the solution with the camera above the ground and least error."""
    obj = np.column_stack([plan_c, np.zeros(len(plan_c))]).reshape(-1, 1, 3)
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, und.reshape(-1, 1, 2), K, None, flags=cv2.SOLVEPNP_IPPE)
    except cv2.error:
        return None
    best: tuple[float, FloatArray, FloatArray] | None = None
    for rvec, tvec in zip(rvecs[:n], tvecs[:n], strict=True):
        rv, tv = np.asarray(rvec, np.float64).reshape(3), np.asarray(tvec, np.float64).reshape(3)
        rot = _rotation(rv)
        xc = np.column_stack([plan_c, np.zeros(len(plan_c))]) @ rot.T + tv
        if (-rot.T @ tv)[2] <= 0 or np.any(xc[:, 2] <= _MIN_DEPTH):
            continue
        proj = xc[:, :2] / xc[:, 2:3] @ K[:2, :2].T + K[:2, 2]
        err = float(np.sum((proj - und) ** 2))
        if best is None or err < best[0]:
            best = (err, rv, tv)
    return None if best is None else (best[1], best[2])


def fit_pose(
    image_px: npt.ArrayLike,
    plan_m: npt.ArrayLike,
    camera: CameraModel | None,
    ransac_threshold_m: float = 0.5,
    homography: HomographyFit | None = None,
) -> PoseFit:
    """Fit the camera pose from clicked point pairs, with the intrinsics known.

    Args:
        image_px: (N, 2) raw (distorted) image pixels.
        plan_m: (N, 2) plan metres (x east, y north) of the same ground points.
        camera: the known intrinsics; ``None`` is a failure (a pose needs K).
        ransac_threshold_m: outlier threshold in plan metres, as for the homography.
        homography: the :func:`~.homography.fit_homography` result of the same pairs, if already
            made (its checks and inliers are reused).

    Returns:
        :class:`PoseFit`.

    Raises:
        GeometryError: every failure of the homography (too few pairs, NaN, duplicates, collinear
            points, folds...), ``no_intrinsics``, ``below_ground`` (no pose puts the camera above the
            plan: a mirrored plan, or intrinsics that do not belong to the image), ``not_converged``,
            ``behind_camera``.
    """
    if camera is None:
        raise GeometryError("no_intrinsics", "A camera pose needs the lens intrinsics (K); calibrate the lens first.")
    hfit = homography if homography is not None else fit_homography(image_px, plan_m, camera, ransac_threshold_m)
    img, plan = as_points(image_px, "image_px"), as_points(plan_m, "plan_m")
    inl = hfit.inlier_mask
    und = hfit.undistorted_px
    centroid = plan.mean(axis=0)
    plan_c = plan - centroid
    start = _initial_pose(und[inl], plan_c[inl], camera.K)
    if start is None:
        raise GeometryError(
            "below_ground",
            "No camera pose puts the camera above the ground in front of these points: the plan may be "
            "mirrored (x east and y north swapped), or the intrinsics do not belong to this image.",
        )
    obj = np.column_stack([plan_c[inl], np.zeros(int(np.count_nonzero(inl)))])
    raw = img[inl]

    def residual(x: FloatArray) -> FloatArray:
        proj = pose_plan_to_image(camera, _rotation(x[:3]), x[3:], obj)
        r = proj - raw
        return np.where(np.isfinite(r), r, 1e6).ravel()

    try:
        sol = optimize.least_squares(residual, np.concatenate(start), method="lm", xtol=1e-12, ftol=1e-12)
    except (ValueError, np.linalg.LinAlgError):
        sol = None
    if sol is None or not sol.success or not np.all(np.isfinite(sol.x)):
        raise GeometryError("not_converged", "The camera pose did not converge; check the pairs and the intrinsics.")
    rot, t_c = _rotation(sol.x[:3]), np.asarray(sol.x[3:], np.float64)
    # Undo the centring: X_cam = R (X - c) + t_c = R X + (t_c - R c).
    c3 = np.array([centroid[0], centroid[1], 0.0])
    t = t_c - rot @ c3
    centre = -rot.T @ t
    if centre[2] <= 0:
        raise GeometryError("below_ground", "The fitted pose puts the camera below the ground; check the pairs.")
    reproj = np.linalg.norm(pose_plan_to_image(camera, rot, t, plan) - img, axis=1)
    ground = pose_image_to_plan(camera, rot, t, img)
    with np.errstate(invalid="ignore"):
        res_m = np.linalg.norm(ground - plan, axis=1)
    res_m = np.where(np.isfinite(res_m), res_m, np.inf)
    reproj = np.where(np.isfinite(reproj), reproj, np.inf)
    if not (np.all(np.isfinite(res_m[inl])) and np.all(np.isfinite(reproj[inl]))):
        raise GeometryError("behind_camera", "The fitted pose puts some pairs behind the camera; check the pairs.")
    warnings = [w for w in hfit.warnings if not w.startswith("Only 4 pairs")]
    if int(np.count_nonzero(inl)) == 4:
        warnings.append("Only 4 pairs: add more to check the pose.")
    return PoseFit(
        R=rot,
        t=t,
        centre_m=centre,
        H=pose_homography(camera.K, rot, t),
        residuals_m=res_m,
        reprojection_px=reproj,
        inlier_mask=inl.copy(),
        rms_m=float(np.sqrt(np.mean(res_m[inl] ** 2))),
        rms_px=float(np.sqrt(np.mean(reproj[inl] ** 2))),
        warnings=tuple(warnings),
    )


@dataclass(frozen=True, eq=False)
class GroundModelFit:
    """Both fits of one camera's pairs and the choice between them (:func:`fit_ground_model`).

    A fit that failed is kept as the :class:`~core.problems.Problem` of its :class:`GeometryError` (its code
    and message), so that the outcome of both fits can be shown.

    Attributes:
        homography: the 8-DOF homography fit (or the Problem saying why it failed: then nothing can be used).
        pose: the 6-DOF pose fit, the Problem saying why it failed, or None without intrinsics.
        model: ``"pose"`` or ``"homography"``: the one to use.
        reason: one sentence saying why.
    """

    homography: HomographyFit | Problem
    pose: PoseFit | Problem | None
    model: GroundModel
    reason: str

    @property
    def H(self) -> FloatArray | None:
        """(3, 3) the chosen model's ground homography (undistorted px -> plan m), or None."""
        if self.model == "pose" and isinstance(self.pose, PoseFit):
            return self.pose.H
        return self.homography.H if isinstance(self.homography, HomographyFit) else None

    @property
    def residuals_m(self) -> FloatArray | None:
        """(N,) the chosen model's per-pair plan errors, metres, or None."""
        if self.model == "pose" and isinstance(self.pose, PoseFit):
            return self.pose.residuals_m
        return self.homography.residuals_m if isinstance(self.homography, HomographyFit) else None

    @property
    def rms_m(self) -> float | None:
        """The chosen model's RMS plan error over inliers, metres, or None."""
        if self.model == "pose" and isinstance(self.pose, PoseFit):
            return self.pose.rms_m
        return self.homography.rms_m if isinstance(self.homography, HomographyFit) else None


def homography_reprojection_rss(
    image_px: npt.ArrayLike, plan_m: npt.ArrayLike, camera: CameraModel | None, fit: HomographyFit
) -> float:
    """Sum of squared raw-pixel residuals of the best plan -> image homography on the fit's inliers.

    Refitted in the image (the plan-space fit is not the least-squares one in pixels), so that it
    can be compared with the pose's reprojection error.
    """
    img, plan = as_points(image_px), as_points(plan_m)
    inl = fit.inlier_mask
    c = plan[inl].mean(axis=0)
    h_img = _dlt(plan[inl] - c, fit.undistorted_px[inl])
    if h_img is None:
        return float("inf")
    raw = distort_points(camera, apply_homography(h_img, plan[inl] - c))
    r = np.sum((raw - img[inl]) ** 2, axis=1)
    return float(np.sum(r)) if np.all(np.isfinite(r)) else float("inf")


def choose_ground_model(
    image_px: npt.ArrayLike,
    plan_m: npt.ArrayLike,
    camera: CameraModel | None,
    homography: HomographyFit,
    pose: PoseFit | Problem | None,
) -> tuple[GroundModel, str]:
    """``("pose" | "homography", reason)``: the pose unless the homography fits significantly better.

    The pose (6 DOF, known K) is a special case of the homography (8 DOF). If the intrinsics are
    right and the ground is a plane, the 2 extra parameters only fit clicking noise, and the pose
    is better conditioned (a smaller error between and beyond the pairs). The F-test
    ``F = ((RSS_pose - RSS_H) / 2) / (RSS_H / (2n - 8))`` on raw-pixel residuals rejects the pose
    at the 1 % level when the homography explains real misfit (wrong focal length or distortion,
    a sloping or crowned road). With exactly 4 pairs there is no test: the pose is kept if it
    reprojects within :data:`FOUR_PAIR_MAX_RMS_PX`.
    """
    if not isinstance(pose, PoseFit):
        why = "no lens intrinsics" if pose is None else pose.message
        return "homography", f"Using the homography (no camera pose: {why})"
    n = int(np.count_nonzero(pose.inlier_mask))
    rss_p = float(np.sum(pose.reprojection_px[pose.inlier_mask] ** 2))
    if n == 4:
        if pose.rms_px <= FOUR_PAIR_MAX_RMS_PX:
            return "pose", f"Using the camera pose (reprojects within {pose.rms_px:.2f} px; 4 pairs cannot test it)"
        return "homography", (
            f"Using the homography: the camera pose misses the 4 pairs by {pose.rms_px:.1f} px RMS "
            "(check the intrinsics)"
        )
    dof = 2 * n - 8
    rss_h = homography_reprojection_rss(image_px, plan_m, camera, homography)
    sigma2 = max(rss_h / dof, RESIDUAL_FLOOR_PX**2)
    f_stat = max(rss_p - rss_h, 0.0) / 2.0 / sigma2
    critical = float(stats.f.ppf(1.0 - F_TEST_ALPHA, 2, dof))
    if f_stat <= critical:
        return "pose", (
            f"Using the camera pose: with the known intrinsics it fits as well as the homography "
            f"({pose.rms_px:.2f} px RMS, F = {f_stat:.2f} ≤ {critical:.2f}) with 6 parameters instead of 8"
        )
    return "homography", (
        f"Using the homography: it fits significantly better than the camera pose (F = {f_stat:.1f} > "
        f"{critical:.1f}; pose {pose.rms_px:.2f} px RMS), so the intrinsics may be off or the ground not flat"
    )


def fit_ground_model(
    image_px: npt.ArrayLike, plan_m: npt.ArrayLike, camera: CameraModel | None, ransac_threshold_m: float = 0.5
) -> GroundModelFit:
    """Fit the homography and, with intrinsics, the camera pose; choose with :func:`choose_ground_model`.

    Does not raise for pairs that cannot be fitted: a failed fit is kept as its :class:`~core.problems.Problem`
    (without a homography, the reason is its message).
    """
    try:
        hfit = fit_homography(image_px, plan_m, camera, ransac_threshold_m)
    except GeometryError as exc:
        return GroundModelFit(exc.problems[0], None, "homography", exc.message)
    pose: PoseFit | Problem | None = None
    if camera is not None:
        try:
            pose = fit_pose(image_px, plan_m, camera, ransac_threshold_m, homography=hfit)
        except GeometryError as exc:
            pose = exc.problems[0]
    model, reason = choose_ground_model(image_px, plan_m, camera, hfit, pose)
    return GroundModelFit(hfit, pose, model, reason)


__all__ = [
    "GroundModel",
    "GroundModelFit",
    "PoseFit",
    "choose_ground_model",
    "fit_ground_model",
    "fit_pose",
    "homography_reprojection_rss",
    "pose_homography",
    "pose_image_to_plan",
    "pose_plan_to_image",
]
