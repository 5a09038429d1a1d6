"""Camera models and point (un)distortion.

Conventions
-----------
* Image coordinates are pixels of the raw (distorted) frame: x right, y down, origin at the
  top-left corner of the top-left pixel.
* "Undistorted pixels" are the ideal pinhole image of the same camera with the same K, i.e. what
  ``cv2.undistortPoints(..., P=K)`` (or ``cv2.fisheye.undistortPoints(..., P=K)``) returns.
* ``kind == "pinhole"``: ``dist = (k1, k2, p1, p2[, k3])`` (OpenCV standard model).
* ``kind == "fisheye"``: ``dist = (k1, k2, k3, k4)`` (OpenCV fisheye / equidistant model).

Expected failures (bad parameters, degenerate points, a fit that fails) raise a
:class:`GeometryError` (a :class:`core.problems.CoreError`: a code and a message for the user);
points that cannot be undistorted are NaN rows in point arrays. Programming errors, such as
passing an array of the wrong shape, raise ``ValueError`` as usual.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, TypeAlias

import cv2
import numpy as np
import numpy.typing as npt

from ..problems import CoreError, Problem

FloatArray: TypeAlias = npt.NDArray[np.float64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
CameraKind: TypeAlias = Literal["pinhole", "fisheye"]

CAMERA_KINDS: tuple[CameraKind, ...] = ("pinhole", "fisheye")
PINHOLE_DIST_LENGTHS = (4, 5)
FISHEYE_DIST_LENGTH = 4

#: A point is reported as NaN by :func:`undistort_points` if re-distorting the undistorted
#: estimate misses the input by more than this many pixels (the lens model is not invertible
#: there, e.g. beyond 90 degrees off-axis for a fisheye, or far outside the image).
UNDISTORT_TOLERANCE_PX = 1e-2

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)


class GeometryError(CoreError):
    """An expected, recoverable failure of the geometry: one problem.

    ``code`` is a short machine-readable identifier, e.g. ``"non_finite"``; ``message`` a sentence
    saying what is wrong and what to do about it (also ``str(error)``).
    """

    def __init__(self, code: str, message: str) -> None:
        super().__init__([Problem(code, message)])


@dataclass(frozen=True, eq=False)
class CameraModel:
    """Intrinsic camera model.

    Build instances with :meth:`CameraModel.create`, which validates the parameters and raises a
    :class:`GeometryError` saying what is wrong. Arrays are stored as read-only float64 copies.

    Attributes:
        kind: ``"pinhole"`` or ``"fisheye"``.
        K: (3, 3) float64 camera matrix in pixels ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``.
        dist: (n,) float64 distortion coefficients; n in {4, 5} for pinhole, 4 for fisheye.
        image_size: ``(width, height)`` of the raw frame in pixels.
    """

    kind: CameraKind
    K: FloatArray
    dist: FloatArray
    image_size: tuple[int, int]

    @classmethod
    def create(
        cls,
        kind: str,
        K: npt.ArrayLike,
        dist: npt.ArrayLike,
        image_size: tuple[int, int] | Any,
    ) -> CameraModel:
        """Validate parameters and build a camera.

        Args:
            kind: ``"pinhole"`` or ``"fisheye"``.
            K: (3, 3) camera matrix in pixels.
            dist: distortion coefficients, any shape that flattens to (4,)/(5,) for pinhole or
                (4,) for fisheye.
            image_size: ``(width, height)`` in pixels.

        Raises:
            GeometryError: the first problem with the parameters (see :func:`validate_camera`).
        """
        _check_parameters(kind, K, dist, image_size)
        k_arr = _readonly(np.asarray(K, dtype=np.float64).reshape(3, 3))
        d_arr = _readonly(np.asarray(dist, dtype=np.float64).reshape(-1))
        width, height = (int(v) for v in image_size)
        kind_lit: CameraKind = "pinhole" if kind == "pinhole" else "fisheye"
        return cls(kind=kind_lit, K=k_arr, dist=d_arr, image_size=(width, height))

    @property
    def fx(self) -> float:
        """Focal length along x, pixels."""
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        """Focal length along y, pixels."""
        return float(self.K[1, 1])

    @property
    def principal_point(self) -> tuple[float, float]:
        """``(cx, cy)`` in pixels."""
        return float(self.K[0, 2]), float(self.K[1, 2])

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable ``{"model", "K", "dist", "image_size"}`` (the JSON import format)."""
        return {
            "model": self.kind,
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "image_size": list(self.image_size),
        }


def validate_camera(camera: CameraModel) -> None:
    """Re-check a camera (e.g. one constructed directly); returns if it is valid.

    Raises:
        GeometryError: the first problem, checked in a fixed order: ``bad_kind``, ``bad_shape``,
            ``non_finite``, ``bad_dist_length``, ``bad_matrix``, ``bad_focal_length``,
            ``bad_image_size``, ``principal_point_outside``.
    """
    _check_parameters(camera.kind, camera.K, camera.dist, camera.image_size)


def _readonly(arr: FloatArray) -> FloatArray:
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def _check_parameters(kind: str, K: npt.ArrayLike, dist: npt.ArrayLike, image_size: Any) -> None:
    """Raise a :class:`GeometryError` for the first problem with a camera's parameters, checked in a fixed order.

    Args:
        kind: model name; must be one of :data:`CAMERA_KINDS`.
        K: camera matrix, 9 numbers in pixels (reshaped to (3, 3)).
        dist: distortion coefficients, flattened to (n,).
        image_size: ``(width, height)`` of the raw frame in pixels.
    """
    if kind not in CAMERA_KINDS:
        raise GeometryError("bad_kind", f"Unknown camera model {kind!r}; use 'pinhole' or 'fisheye'.")
    k_arr, d_arr = _numeric_arrays(K, dist)
    _check_dist_length(kind, d_arr)
    _check_matrix_form(k_arr)
    size = _check_image_size(image_size)
    _check_principal_point(k_arr, *size)


def _numeric_arrays(K: npt.ArrayLike, dist: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(K, dist)`` as float64 arrays of shape (3, 3) and (n,), all finite; else a :class:`GeometryError`."""
    try:
        k_arr = np.asarray(K, dtype=np.float64)
        d_arr = np.asarray(dist, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise GeometryError("bad_shape", "K and dist must be numeric arrays.") from None
    if k_arr.size != 9:
        raise GeometryError("bad_shape", f"Camera matrix K must be 3x3, got shape {k_arr.shape}; re-enter K.")
    k_arr = k_arr.reshape(3, 3)
    if not np.all(np.isfinite(k_arr)):
        raise GeometryError(
            "non_finite",
            "Camera matrix K contains NaN or infinite values; recalibrate or re-import K.",
        )
    if not np.all(np.isfinite(d_arr)):
        raise GeometryError(
            "non_finite",
            "Distortion coefficients contain NaN or infinite values; recalibrate or re-import.",
        )
    return k_arr, d_arr


def _check_dist_length(kind: str, d_arr: FloatArray) -> None:
    """Check that the (n,) distortion coefficients have the length the model ``kind`` needs."""
    if kind == "pinhole" and d_arr.size not in PINHOLE_DIST_LENGTHS:
        raise GeometryError(
            "bad_dist_length",
            f"A pinhole camera needs 4 or 5 distortion coefficients (k1 k2 p1 p2 [k3]), got "
            f"{d_arr.size}; supply k1 k2 p1 p2 [k3] or choose the fisheye model.",
        )
    if kind == "fisheye" and d_arr.size != FISHEYE_DIST_LENGTH:
        raise GeometryError(
            "bad_dist_length",
            f"A fisheye camera needs exactly 4 distortion coefficients (k1 k2 k3 k4), got "
            f"{d_arr.size}; supply k1..k4 or choose the pinhole model.",
        )


def _check_matrix_form(k_arr: FloatArray) -> None:
    """Check that the (3, 3) K (pixels) is upper triangular with last row (0, 0, 1) and positive focal lengths."""
    if not np.allclose(k_arr[2], [0.0, 0.0, 1.0]) or k_arr[1, 0] != 0.0:
        raise GeometryError(
            "bad_matrix",
            "Camera matrix K must have the form [[fx, s, cx], [0, fy, cy], [0, 0, 1]]; "
            "check that K was not transposed or scaled.",
        )
    if k_arr[0, 0] <= 0.0 or k_arr[1, 1] <= 0.0:
        raise GeometryError(
            "bad_focal_length",
            f"Focal lengths must be positive, got fx={k_arr[0, 0]:g}, fy={k_arr[1, 1]:g}; recalibrate the camera.",
        )


def _check_image_size(image_size: Any) -> tuple[float, float]:
    """``(width, height)`` in pixels as floats if they are positive whole numbers, else a :class:`GeometryError`."""
    try:
        width, height = (float(v) for v in image_size)
    except (TypeError, ValueError):
        raise GeometryError("bad_image_size", "image_size must be a (width, height) pair of pixels.") from None
    if not (np.isfinite(width) and np.isfinite(height)) or width <= 0 or height <= 0:
        raise GeometryError(
            "bad_image_size",
            f"image_size must be positive (width, height) pixels, got {tuple(image_size)}.",
        )
    if width != int(width) or height != int(height):
        raise GeometryError("bad_image_size", "image_size must be whole pixels.")
    return width, height


def _check_principal_point(k_arr: FloatArray, width: float, height: float) -> None:
    """Check that K's principal point ``(cx, cy)`` (pixels) lies inside the ``width`` x ``height`` image."""
    cx, cy = float(k_arr[0, 2]), float(k_arr[1, 2])
    if not (0.0 <= cx <= width and 0.0 <= cy <= height):
        raise GeometryError(
            "principal_point_outside",
            f"Principal point ({cx:g}, {cy:g}) lies outside the {int(width)}x{int(height)} "
            "image; check image_size matches the calibration resolution, or recalibrate.",
        )


def as_points(pts: npt.ArrayLike, name: str = "points") -> FloatArray:
    """Return ``pts`` as a new contiguous (N, 2) float64 array.

    Accepts (N, 2) arrays and the OpenCV (N, 1, 2) layout; an empty input becomes (0, 2).

    Raises:
        ValueError: if the input cannot be read as (N, 2).
    """
    arr = np.array(pts, dtype=np.float64, copy=True)
    if arr.size == 0:
        return np.zeros((0, 2), dtype=np.float64)
    if arr.ndim == 3 and arr.shape[1] == 1:
        arr = arr.reshape(-1, arr.shape[2])
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    return np.ascontiguousarray(arr)


def normalize_pixels(K: FloatArray, pts: FloatArray) -> FloatArray:
    """Pixels (N, 2) -> normalised camera coordinates (N, 2) via ``K^-1`` (handles skew)."""
    fx, s, cx = K[0]
    fy, cy = K[1, 1], K[1, 2]
    y = (pts[:, 1] - cy) / fy
    x = (pts[:, 0] - cx - s * y) / fx
    return np.stack([x, y], axis=1)


def denormalize_points(K: FloatArray, xy: FloatArray) -> FloatArray:
    """Normalised camera coordinates (N, 2) -> pixels (N, 2) via ``K``."""
    u = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
    v = K[1, 1] * xy[:, 1] + K[1, 2]
    return np.stack([u, v], axis=1)


def _pinhole_distort_normalized(dist: FloatArray, xy: FloatArray) -> FloatArray:
    """OpenCV standard model: normalised undistorted (N, 2) -> normalised distorted (N, 2)."""
    k1, k2, p1, p2 = dist[:4]
    k3 = dist[4] if dist.size > 4 else 0.0
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=1)


def _distort_finite(camera: CameraModel, pts: FloatArray) -> FloatArray:
    """Undistorted px -> raw px for rows known to be finite."""
    if pts.shape[0] == 0:
        return pts.copy()
    xy = normalize_pixels(camera.K, pts)
    if camera.kind == "pinhole":
        return denormalize_points(camera.K, _pinhole_distort_normalized(camera.dist, xy))
    # OpenCV's fisheye functions take skew as a separate argument and ignore K[0, 1]; working
    # in normalised coordinates (K = I) and applying the full K ourselves keeps skew right.
    out = cv2.fisheye.distortPoints(xy.reshape(-1, 1, 2), np.eye(3), camera.dist)
    return denormalize_points(camera.K, np.asarray(out, dtype=np.float64).reshape(-1, 2))


def _undistort_finite(camera: CameraModel, pts: FloatArray) -> FloatArray:
    """Raw px -> undistorted px for rows known to be finite (no convergence check)."""
    # Normalise with the full K^-1 (OpenCV ignores skew when normalising but applies it when
    # re-projecting with P=K), undistort in normalised coordinates, then apply K.
    src = normalize_pixels(camera.K, pts).reshape(-1, 1, 2)
    identity = np.eye(3)
    if camera.kind == "pinhole":
        out = cv2.undistortPoints(src, identity, camera.dist, criteria=_UNDISTORT_CRITERIA)
    else:
        out = cv2.fisheye.undistortPoints(src, identity, camera.dist, criteria=_UNDISTORT_CRITERIA)
    return denormalize_points(camera.K, np.asarray(out, dtype=np.float64).reshape(-1, 2))


def undistort_points(camera: CameraModel | None, pts: npt.ArrayLike) -> FloatArray:
    """Raw (distorted) image pixels -> undistorted pixels (same K).

    Args:
        camera: the camera; ``None`` means an ideal camera (points are returned unchanged).
        pts: (N, 2) raw image pixels; N may be 0.

    Returns:
        New (N, 2) float64 array of undistorted pixels. Rows that are non-finite on input, or
        where the lens model cannot be inverted (re-distorting misses the input by more than
        :data:`UNDISTORT_TOLERANCE_PX`), are NaN.
    """
    arr = as_points(pts)
    if camera is None:
        return arr
    out = np.full_like(arr, np.nan)
    finite = np.all(np.isfinite(arr), axis=1)
    if not np.any(finite):
        return out
    src = arr[finite]
    und = _undistort_finite(camera, src)
    ok = np.all(np.isfinite(und), axis=1)
    back = np.full_like(und, np.nan)
    if np.any(ok):
        back[ok] = _distort_finite(camera, und[ok])
    with np.errstate(invalid="ignore"):
        err = np.hypot(back[:, 0] - src[:, 0], back[:, 1] - src[:, 1])
    ok &= err <= UNDISTORT_TOLERANCE_PX
    und[~ok] = np.nan
    out[finite] = und
    return out


def distort_points(camera: CameraModel | None, pts: npt.ArrayLike) -> FloatArray:
    """Undistorted pixels -> raw (distorted) image pixels; the inverse of :func:`undistort_points`.

    Args:
        camera: the camera; ``None`` means an ideal camera (points are returned unchanged).
        pts: (N, 2) undistorted pixels; N may be 0.

    Returns:
        New (N, 2) float64 array of raw pixels; non-finite input rows give NaN rows.
    """
    arr = as_points(pts)
    if camera is None:
        return arr
    out = np.full_like(arr, np.nan)
    finite = np.all(np.isfinite(arr), axis=1)
    if np.any(finite):
        out[finite] = _distort_finite(camera, arr[finite])
    return out
