"""Intrinsic calibration from checkerboard photos, and import of intrinsics files.

* :func:`calibrate_from_images` detects a checkerboard in each image and calibrates a pinhole
  (``cv2.calibrateCamera``) or fisheye (``cv2.fisheye.calibrate``) model, dropping views where no
  board is found or whose reprojection error is an outlier, then recalibrating without them.
* :func:`calibrate_from_corners` does the same from already detected corners.
* :func:`load_intrinsics` reads OpenCV FileStorage YAML/XML or a JSON
  ``{"model", "K", "dist", "image_size"}`` file.

Input that cannot give a camera (too few views, an unreadable file...) raises a
:class:`~.camera.GeometryError` saying what to do.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt

from .camera import CameraKind, CameraModel, FloatArray, GeometryError

_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
_CALIB_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-9)
_FIND_FLAGS = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
MIN_VIEWS = 3


@dataclass(frozen=True)
class DroppedView:
    """A view left out of the final calibration.

    Attributes:
        index: position of the view in the input sequence.
        reason: ``"no_corners"`` (board not found) or ``"high_error"`` (outlier reprojection).
        error_px: RMS reprojection error of the view in the first calibration, pixels, if known.
    """

    index: int
    reason: Literal["no_corners", "high_error"]
    error_px: float | None = None


@dataclass(frozen=True, eq=False)
class CalibrationReport:
    """Result of a checkerboard calibration.

    Attributes:
        camera: the calibrated :class:`CameraModel`.
        rms_px: overall RMS reprojection error over the used views, pixels.
        used_views: indices (into the input) of the views in the final calibration.
        per_view_errors_px: (len(used_views),) float64 RMS reprojection error per used view, px.
        dropped_views: views left out, with the reason.
    """

    camera: CameraModel
    rms_px: float
    used_views: tuple[int, ...]
    per_view_errors_px: FloatArray
    dropped_views: tuple[DroppedView, ...]


def board_object_points(board_size: tuple[int, int], square_size_m: float) -> FloatArray:
    """(cols*rows, 3) board corner coordinates in metres (z = 0), in findChessboardCorners order."""
    cols, rows = board_size
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * float(square_size_m)
    return np.column_stack([grid, np.zeros(len(grid))]).astype(np.float64)


def find_outlier_views(errors_px: npt.ArrayLike, factor: float = 3.0, min_error_px: float = 0.5) -> tuple[int, ...]:
    """Indices of views whose error exceeds ``factor`` * median and ``min_error_px`` pixels."""
    err = np.asarray(errors_px, dtype=np.float64).reshape(-1)
    if err.size == 0:
        return ()
    limit = max(factor * float(np.median(err)), min_error_px)
    return tuple(int(i) for i in np.nonzero(err > limit)[0])


def _to_gray(image: npt.NDArray[Any]) -> npt.NDArray[np.uint8] | None:
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3):
        return None
    if img.ndim == 3:
        if img.shape[2] == 1:
            return np.ascontiguousarray(img[:, :, 0])
        if img.shape[2] not in (3, 4):
            return None
        code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        return np.asarray(cv2.cvtColor(img, code), dtype=np.uint8)
    return np.ascontiguousarray(img)


def detect_corners(gray: npt.NDArray[np.uint8], board_size: tuple[int, int]) -> FloatArray | None:
    """(cols*rows, 2) sub-pixel checkerboard corners in pixels, or None if not found."""
    found, corners = cv2.findChessboardCorners(gray, board_size, flags=_FIND_FLAGS)
    if not found or corners is None:
        return None
    pts = np.asarray(corners, dtype=np.float32).reshape(-1, 1, 2)
    # Keep the search window inside one square.
    spacing = float(np.min(np.linalg.norm(np.diff(pts.reshape(-1, 2), axis=0), axis=1)))
    half = int(max(2, min(11, spacing * 0.4)))
    refined = cv2.cornerSubPix(gray, pts, (half, half), (-1, -1), _SUBPIX_CRITERIA)
    return np.asarray(refined, dtype=np.float64).reshape(-1, 2)


def _calibrate_once(
    obj: Sequence[FloatArray], img: Sequence[FloatArray], size: tuple[int, int], kind: CameraKind
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Returns (K, dist, per-view RMS errors); raises ``calibration_failed`` when OpenCV fails."""
    try:
        if kind == "pinhole":
            _, k, d, rvecs, tvecs = cv2.calibrateCamera(
                [o.astype(np.float32) for o in obj],
                [i.astype(np.float32).reshape(-1, 1, 2) for i in img],
                size,
                None,
                None,
                criteria=_CALIB_CRITERIA,
            )
        else:
            flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
            _, k, d, rvecs, tvecs = cv2.fisheye.calibrate(
                [o.reshape(1, -1, 3) for o in obj],
                [i.reshape(1, -1, 2) for i in img],
                size,
                np.eye(3),
                np.zeros(4),
                flags=flags,
                criteria=_CALIB_CRITERIA,
            )
    except cv2.error as exc:
        raise GeometryError(
            "calibration_failed",
            f"OpenCV calibration failed ({str(exc).strip().splitlines()[-1]}); use more views "
            "with the board tilted and covering different parts of the image.",
        ) from exc
    k_out: FloatArray = np.asarray(k, dtype=np.float64)
    d_out: FloatArray = np.asarray(d, dtype=np.float64).reshape(-1)
    errors: FloatArray = np.empty(len(obj), dtype=np.float64)
    for v, (o, i, r, t) in enumerate(zip(obj, img, rvecs, tvecs, strict=True)):
        if kind == "pinhole":
            proj, _ = cv2.projectPoints(o, r, t, k_out, d_out)
        else:
            proj, _ = cv2.fisheye.projectPoints(o.reshape(-1, 1, 3), r, t, k_out, d_out)
        diff = np.asarray(proj, dtype=np.float64).reshape(-1, 2) - i
        errors[v] = np.sqrt(np.mean(np.sum(diff**2, axis=1)))
    return k_out, d_out, errors


def calibrate_from_corners(
    object_points: Sequence[npt.ArrayLike],
    image_points: Sequence[npt.ArrayLike | None],
    image_size: tuple[int, int],
    kind: CameraKind = "pinhole",
    *,
    outlier_factor: float = 3.0,
    min_outlier_error_px: float = 0.5,
) -> CalibrationReport:
    """Calibrate from detected corners.

    Args:
        object_points: per view, (M, 3) board corners in metres (z = 0).
        image_points: per view, (M, 2) detected corners in raw pixels, or None if not detected.
        image_size: ``(width, height)`` in pixels.
        kind: ``"pinhole"`` (k1 k2 p1 p2 k3) or ``"fisheye"`` (k1..k4).
        outlier_factor: views with RMS error above this times the median (and above
            ``min_outlier_error_px``) are dropped and the camera recalibrated without them.
        min_outlier_error_px: views at or below this error are never dropped as outliers.

    Raises:
        GeometryError: ``bad_kind``, ``mismatched_views``, ``too_few_views``, ``calibration_failed``, or the
            calibrated camera's problem.
    """
    if kind not in ("pinhole", "fisheye"):
        raise GeometryError("bad_kind", f"Unknown camera model {kind!r}; use 'pinhole' or 'fisheye'.")
    if len(object_points) != len(image_points):
        raise GeometryError("mismatched_views", "object_points and image_points differ in length.")
    dropped = [DroppedView(v, "no_corners") for v, pts in enumerate(image_points) if pts is None]
    views = [v for v, pts in enumerate(image_points) if pts is not None]
    obj = [np.asarray(object_points[v], dtype=np.float64).reshape(-1, 3) for v in views]
    img = [np.asarray(image_points[v], dtype=np.float64).reshape(-1, 2) for v in views]
    if len(views) < MIN_VIEWS:
        raise GeometryError(
            "too_few_views",
            f"The board was found in only {len(views)} of {len(image_points)} views; at least "
            f"{MIN_VIEWS} are needed. Check board_size counts inner corners (cols, rows) and "
            "that the whole board is visible and sharp.",
        )
    k, d, errors = _calibrate_once(obj, img, image_size, kind)
    bad = set(find_outlier_views(errors, outlier_factor, min_outlier_error_px))
    if bad and len(views) - len(bad) >= MIN_VIEWS:
        dropped += [DroppedView(views[j], "high_error", float(errors[j])) for j in sorted(bad)]
        keep = [j for j in range(len(views)) if j not in bad]
        views = [views[j] for j in keep]
        obj, img = [obj[j] for j in keep], [img[j] for j in keep]
        k, d, errors = _calibrate_once(obj, img, image_size, kind)
    try:
        camera = CameraModel.create(kind, k, d, image_size)
    except GeometryError as exc:
        raise GeometryError(exc.code, f"Calibration produced an invalid camera: {exc.message}") from exc
    n_pts = np.array([len(img_v) for img_v in img], dtype=np.float64)
    rms = float(np.sqrt(np.sum(errors**2 * n_pts) / np.sum(n_pts)))
    return CalibrationReport(
        camera=camera,
        rms_px=rms,
        used_views=tuple(views),
        per_view_errors_px=errors,
        dropped_views=tuple(sorted(dropped, key=lambda dv: dv.index)),
    )


def calibrate_from_images(
    images: Sequence[npt.NDArray[Any]],
    board_size: tuple[int, int] = (9, 6),
    square_size_m: float = 0.025,
    kind: CameraKind = "pinhole",
    *,
    outlier_factor: float = 3.0,
    min_outlier_error_px: float = 0.5,
) -> CalibrationReport:
    """Calibrate a camera from checkerboard photos.

    Args:
        images: 8-bit grayscale (H, W) or BGR/BGRA (H, W, 3|4) images, all the same size.
        board_size: inner corners ``(cols, rows)``, e.g. (9, 6) for a 10x7-square board.
        square_size_m: side of one square, metres (only scales the extrinsics).
        kind: ``"pinhole"`` or ``"fisheye"``.
        outlier_factor, min_outlier_error_px: see :func:`calibrate_from_corners`.

    Returns:
        :class:`CalibrationReport` (dropped views list blank/undetected and outlier views).

    Raises:
        GeometryError: no images, a bad board or image, mixed sizes, or any of :func:`calibrate_from_corners`.
    """
    if len(images) == 0:
        raise GeometryError("no_images", "No images given; supply photos of the checkerboard.")
    if kind not in ("pinhole", "fisheye"):
        raise GeometryError("bad_kind", f"Unknown camera model {kind!r}; use 'pinhole' or 'fisheye'.")
    cols, rows = board_size
    if cols < 2 or rows < 2:
        raise GeometryError("bad_board", "board_size counts inner corners and must be at least (2, 2).")
    if not (np.isfinite(square_size_m) and square_size_m > 0):
        raise GeometryError("bad_board", "square_size_m must be a positive number of metres.")
    grays = [_to_gray(im) for im in images]
    bad = [i for i, g in enumerate(grays) if g is None]
    if bad:
        raise GeometryError(
            "bad_image",
            f"Images {bad} are not 8-bit grayscale or BGR images; convert them to uint8.",
        )
    sizes = {(g.shape[1], g.shape[0]) for g in grays if g is not None}
    if len(sizes) != 1:
        raise GeometryError(
            "mixed_sizes",
            f"Images have different sizes {sorted(sizes)}; all must come from the same camera at the same resolution.",
        )
    (size,) = sizes
    obj = board_object_points((cols, rows), square_size_m)
    corners = [detect_corners(g, (cols, rows)) for g in grays if g is not None]
    return calibrate_from_corners(
        [obj] * len(corners),
        corners,
        size,
        kind,
        outlier_factor=outlier_factor,
        min_outlier_error_px=min_outlier_error_px,
    )


# --------------------------------------------------------------------------------------------
# Loading intrinsics files
# --------------------------------------------------------------------------------------------

_K_KEYS = ("camera_matrix", "cameraMatrix", "K", "intrinsic_matrix", "intrinsics")
_DIST_KEYS = ("distortion_coefficients", "dist_coeffs", "distCoeffs", "dist", "D")
_MODEL_KEYS = ("model", "kind", "camera_model", "distortion_model")
_SIZE_KEYS = ("image_size", "imageSize")
_FISHEYE_NAMES = ("fisheye", "equidistant", "kannala_brandt")


def _node_value(node: Any) -> Any:
    """Convert a cv2.FileNode to Python/numpy values (None for an empty node)."""
    if node.empty() or node.isNone():
        return None
    if node.isSeq():
        return [_node_value(node.at(i)) for i in range(node.size())]
    if node.isMap():
        return np.asarray(node.mat(), dtype=np.float64)
    if node.isString():
        return node.string()
    return node.real()


def _read_filestorage(path: Path) -> dict[str, Any]:
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        raise GeometryError(
            "parse_error", f"Could not parse {path.name} as OpenCV YAML/XML: {exc.__cause__ or exc}"
        ) from exc
    try:
        if not fs.isOpened():
            raise GeometryError("parse_error", f"Could not open {path.name} as OpenCV YAML/XML.")
        root = fs.root()
        out: dict[str, Any] = {}
        for key in root.keys():  # noqa: SIM118 (FileNode is not a dict)
            try:
                out[key] = _node_value(root.getNode(key))
            except cv2.error:
                out[key] = None
        return out
    finally:
        fs.release()


def _pick(data: dict[str, Any], keys: Sequence[str]) -> Any:
    for key in keys:
        if data.get(key) is not None:
            return data[key]
    return None


def _intrinsics_from_mapping(data: dict[str, Any], name: str, image_size: tuple[int, int] | None) -> CameraModel:
    """The camera described by the keys of an intrinsics file; a :class:`GeometryError` naming the file ``name``.

    Args:
        data: the file's top-level keys; K (3, 3) in pixels, dist (n,), the size in pixels.
        name: the file's name, for the messages.
        image_size: ``(width, height)`` in pixels; overrides the file's size when given.
    """
    k = _pick(data, _K_KEYS)
    dist = _pick(data, _DIST_KEYS)
    present = ", ".join(sorted(data)) or "none"
    if k is None:
        raise GeometryError(
            "missing_key",
            f"{name} has no camera matrix (expected one of {', '.join(_K_KEYS)}; found keys: {present}).",
        )
    if dist is None:
        raise GeometryError(
            "missing_key",
            f"{name} has no distortion coefficients (expected one of {', '.join(_DIST_KEYS)}; found keys: {present}).",
        )
    model = _model_name(data)
    size = image_size if image_size is not None else _file_image_size(data)
    if size is None:
        raise GeometryError(
            "missing_key",
            f"{name} has no image size (image_width/image_height or image_size); pass "
            "image_size=(width, height) of the calibration resolution.",
        )
    k_arr, d_arr, size_arr = _numeric_intrinsics(k, dist, size, model, name)
    try:
        return CameraModel.create(model, k_arr, d_arr, (size_arr[0], size_arr[1]))
    except GeometryError as exc:
        raise GeometryError(exc.code, f"{name}: {exc.message}") from exc


def _model_name(data: dict[str, Any]) -> str:
    """The lens model a file names, lower case: ``"fisheye"`` or ``"pinhole"`` for their known aliases, else
    the name as written (which :meth:`CameraModel.create` refuses); pinhole unless ``fisheye_model`` is set."""
    model = _pick(data, _MODEL_KEYS)
    if model is None:
        model = "fisheye" if data.get("fisheye_model") not in (None, 0, 0.0) else "pinhole"
    model = str(model).strip().lower()
    if model in _FISHEYE_NAMES:
        return "fisheye"
    if model in ("pinhole", "plumb_bob", "radtan", "opencv"):
        return "pinhole"
    return model


def _file_image_size(data: dict[str, Any]) -> Any:
    """The file's image size in pixels (``image_size`` or ``(image_width, image_height)``), or ``None``."""
    size = _pick(data, _SIZE_KEYS)
    if size is None and data.get("image_width") is not None:
        size = (data.get("image_width"), data.get("image_height"))
    return size


def _numeric_intrinsics(
    k: Any, dist: Any, size: Any, model: str, name: str
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(K, dist, size)`` as float64 arrays: K as given (reshaped later), dist (n,), size (2,) pixels.

    A pinhole file's rational/thin-prism coefficients (8, 12, 14 of them) are cut to 5 if the
    extra terms are 0. Raises a :class:`GeometryError` for values that are not numeric or a bad size.
    """
    try:
        k_arr = np.asarray(k, dtype=np.float64)
        d_arr = np.asarray(dist, dtype=np.float64).reshape(-1)
        size_arr = np.asarray(size, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise GeometryError("bad_value", f"{name}: K, dist and image_size must be numeric.") from None
    if size_arr.size != 2 or not np.all(np.isfinite(size_arr)):
        raise GeometryError("bad_value", f"{name}: image_size must be two numbers (width, height).")
    # Rational/thin-prism files (8, 12, 14 coefficients) are accepted if the extra terms are 0.
    if model == "pinhole" and d_arr.size > 5 and not np.any(d_arr[5:]):
        d_arr = d_arr[:5]
    return k_arr, d_arr, size_arr


def load_intrinsics(path: str | Path, image_size: tuple[int, int] | None = None) -> CameraModel:
    """Read intrinsics from an OpenCV FileStorage (.yml/.yaml/.xml) or JSON (.json) file.

    FileStorage keys: ``camera_matrix`` (or cameraMatrix, K), ``distortion_coefficients`` (or
    dist_coeffs, distCoeffs, D), ``image_width``/``image_height`` (or image_size), and optionally
    ``model`` ("pinhole"/"fisheye") or ``fisheye_model`` (non-zero = fisheye); the default model
    is pinhole. JSON: ``{"model", "K" (3x3 or 9 values), "dist", "image_size": [w, h]}``.

    Args:
        path: file to read.
        image_size: ``(width, height)``; overrides/supplies the size when the file has none.

    Raises:
        GeometryError: the file is missing or cannot be parsed, lacks a key, or describes an invalid camera.
    """
    p = Path(path)
    if not p.is_file():
        raise GeometryError("not_found", f"Intrinsics file {str(p)!r} does not exist.")
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise GeometryError("parse_error", f"Could not parse {p.name} as JSON: {exc}") from exc
        if not isinstance(data, dict):
            raise GeometryError("parse_error", f"{p.name} must contain a JSON object.")
        return _intrinsics_from_mapping(data, p.name, image_size)
    return _intrinsics_from_mapping(_read_filestorage(p), p.name, image_size)


def frames_from_video(path: str | Path, count: int = 30) -> list[npt.NDArray[np.uint8]]:
    """Up to ``count`` grey frames spread evenly over a short clip of a checkerboard being moved.

    Raises:
        GeometryError: ``not_video`` (the file cannot be opened as a video) or ``no_frames``.
    """
    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise GeometryError("not_video", f"{Path(path).name} is neither an image nor a video this system can read.")
        total = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        wanted = set(np.linspace(0, max(total - 1, 0), num=min(count, max(total, 1))).round().astype(int).tolist())
        frames: list[npt.NDArray[np.uint8]] = []
        index = 0
        while len(frames) < len(wanted):
            ok, frame = capture.read()
            if not ok:
                break
            if index in wanted:
                frames.append(np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), dtype=np.uint8))
            index += 1
    finally:
        capture.release()
    if not frames:
        raise GeometryError("no_frames", f"No frame of {Path(path).name} could be decoded.")
    return frames
