"""Calibrating one camera: intrinsics, regions of interest, and the images the workbench shows (a
frame, the frame corrected, the frame warped onto the plan). Point pairs, their fits and the
homography regions are in :mod:`calibration.pairs_services` (re-exported here).
"""

from __future__ import annotations

import itertools
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from django.core.exceptions import ValidationError
from django.core.files.uploadedfile import UploadedFile

from calibration import limits
from calibration.input_errors import as_validation_error
from calibration.models import Camera
from calibration.pairs_services import PairsOutcome as PairsOutcome  # re-exported for views and tests
from calibration.pairs_services import camera_pairs_state as camera_pairs_state
from calibration.pairs_services import camera_pairs_update
from calibration.pairs_services import camera_regions_set as camera_regions_set
from calibration.services import camera_image_size, camera_model_of
from config.storage import local_path
from core.geometry.camera import CameraModel, GeometryError
from core.geometry.homography import plan_to_image
from core.geometry.intrinsics import (
    CalibrationReport,
    calibrate_from_images,
    frames_from_video,
    load_intrinsics,
)
from core.geometry.plan import apply_plan_transform
from core.geometry.plumb_line import PlumbLineFit, fit_plumb_line

#: Zone outlines are cut into pieces this long before projection, so lens distortion bends them.
ZONE_EDGE_STEP_M = 0.5


def camera_intrinsics_set(*, camera: Camera, model: CameraModel, source: str, rms_px: float | None) -> Camera:
    """Store validated intrinsics and refit the homography (it maps *undistorted* pixels)."""
    size = camera_image_size(camera)
    if size is not None and tuple(model.image_size) != size:
        raise ValidationError(
            f"These intrinsics are for {model.image_size[0]}×{model.image_size[1]} images but camera "
            f"{camera.name} records {size[0]}×{size[1]}; calibrate at the camera's resolution."
        )
    camera.lens = model.kind
    camera.image_width, camera.image_height = int(model.image_size[0]), int(model.image_size[1])
    camera.K = np.asarray(model.K).tolist()
    camera.dist = [float(v) for v in model.dist]
    camera.intrinsics_source, camera.intrinsics_rms_px = source, rms_px
    camera.save()
    if camera.point_pairs or camera.regions:
        camera_pairs_update(camera=camera, pairs=camera.point_pairs)
    return camera


def camera_intrinsics_clear(*, camera: Camera) -> Camera:
    camera.K, camera.dist, camera.intrinsics_source, camera.intrinsics_rms_px = None, [], "", None
    camera.save()
    if camera.point_pairs or camera.regions:
        camera_pairs_update(camera=camera, pairs=camera.point_pairs)
    return camera


def camera_intrinsics_from_values(*, camera: Camera, K: Any, dist: Any, kind: str) -> Camera:
    size = camera_image_size(camera)
    if size is None:
        raise ValidationError("Validate a clip of this camera first: the intrinsics are in pixels of its frames.")
    try:
        model = CameraModel.create(kind, K, dist, size)
    except GeometryError as exc:
        raise ValidationError(exc.message) from exc
    return camera_intrinsics_set(camera=camera, model=model, source="entered by hand", rms_px=None)


def camera_intrinsics_from_file(*, camera: Camera, upload: UploadedFile) -> Camera:
    """Import an OpenCV YAML/XML or JSON intrinsics file."""
    suffix = Path(upload.name or "intrinsics.yml").suffix.lower()
    if suffix not in {".yml", ".yaml", ".xml", ".json"}:
        raise ValidationError("Upload an OpenCV .yml/.yaml/.xml file or a .json file with K and dist.")
    with tempfile.NamedTemporaryFile(suffix=suffix) as tmp:
        for chunk in upload.chunks():
            tmp.write(chunk)
        tmp.flush()
        try:
            model = load_intrinsics(tmp.name, camera_image_size(camera))
        except GeometryError as exc:
            raise ValidationError(exc.message) from exc
    return camera_intrinsics_set(camera=camera, model=model, source=f"imported from {upload.name}", rms_px=None)


def camera_intrinsics_from_checkerboard(
    *, camera: Camera, images: list[UploadedFile], board: tuple[int, int], square_m: float, fisheye: bool
) -> CalibrationReport:
    """Calibrate from checkerboard photos or a short clip of the board; bad views are dropped and reported."""
    decoded: list[np.ndarray] = []
    labels: list[str] = []
    for upload in images:
        data = upload.read()
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
        if image is not None:
            decoded.append(image)
            labels.append(upload.name or f"photo {len(labels) + 1}")
            continue
        with tempfile.NamedTemporaryFile(suffix=Path(upload.name or "clip").suffix) as tmp:
            tmp.write(data)
            tmp.flush()
            try:
                frames = frames_from_video(tmp.name)
            except GeometryError as exc:
                raise ValidationError(
                    f"{upload.name} is neither a photo nor a video of the board; "
                    "upload JPEG/PNG photos or a short clip."
                ) from exc
        decoded.extend(frames)
        labels.extend(f"{upload.name} frame {i + 1}" for i in range(len(frames)))
    try:
        report = calibrate_from_images(decoded, board, square_m, "fisheye" if fisheye else "pinhole")
    except GeometryError as exc:
        raise ValidationError(exc.message) from exc
    names = ", ".join(labels[v.index] for v in report.dropped_views)
    source = f"checkerboard {board[0]}×{board[1]}, {len(report.used_views)} views"
    if names:
        source += f" (left out: {names})"
    camera_intrinsics_set(camera=camera, model=report.camera, source=source, rms_px=report.rms_px)
    return report


def camera_intrinsics_from_plumb_lines(*, camera: Camera, lines: Any, hfov_deg: float | None = None) -> PlumbLineFit:
    """Fit the lens so that lines traced along straight edges in the world come out straight."""
    size = camera_image_size(camera)
    if size is None:
        raise ValidationError("Validate a clip of this camera first: the lines are traced on its frames.")
    with as_validation_error():
        items = limits.items_of(lines, "lines", at_most=limits.MAX_PLUMB_LINES, what="traced lines")
        traced = [
            np.asarray(limits.points(line, f"Line {i + 1}", at_most=limits.MAX_LINE_POINTS), dtype=np.float64).reshape(
                -1, 2
            )
            for i, line in enumerate(items)
        ]
        if hfov_deg is not None:
            hfov_deg = limits.number(hfov_deg, "The horizontal field of view")
    try:
        fit = fit_plumb_line(traced, size, "fisheye" if camera.lens == "fisheye" else "pinhole", hfov_deg=hfov_deg)
    except GeometryError as exc:
        raise ValidationError(exc.message) from exc
    source = (
        f"straight lines ({len(traced)} traced): {fit.rms_before_px:.1f} px → {fit.rms_after_px:.2f} px "
        f"from straight; focal length {fit.focal_source.replace('_', ' ')}"
    )
    camera_intrinsics_set(camera=camera, model=fit.camera, source=source, rms_px=fit.rms_after_px)
    return fit


def camera_rois_set(*, camera: Camera, rois: Any) -> Camera:
    """Replace the camera's regions of interest: a list (at most :data:`~calibration.limits.MAX_ROIS`) of
    polygons of 3 or more finite [u, v] points inside the frame; a ``ValidationError`` and nothing saved else."""
    size = camera_image_size(camera)
    cleaned = []
    with as_validation_error():
        items = limits.items_of(rois, "rois", at_most=limits.MAX_ROIS, what="regions of interest")
        polygons = [limits.points(roi, f"Region {index + 1}", at_least=3) for index, roi in enumerate(items)]
    for index, polygon in enumerate(polygons):
        points = np.asarray(polygon, dtype=np.float64)
        if size is not None and (points.min() < 0 or points[:, 0].max() > size[0] or points[:, 1].max() > size[1]):
            raise ValidationError(f"Region {index + 1} reaches outside the {size[0]}×{size[1]} frame.")
        cleaned.append(points.tolist())
    camera.rois = cleaned
    camera.save(update_fields=["rois"])
    return camera


# ---- images for the workbench -----------------------------------------------------------


def camera_frame(*, camera: Camera, undistorted: bool = False) -> np.ndarray:
    """A frame from the middle of the camera's first valid clip (BGR), lens-corrected if asked."""
    # Through the reverse relation: video_ingest (the clips) sits above this app and is not imported here.
    clips = camera.clips
    clip = clips.filter(status=clips.model.Status.VALID).order_by("created_at").first()
    if clip is None:
        raise ValidationError(f"Upload and validate a clip of {camera.name} first: the workbench shows its frames.")
    with local_path(clip.file) as path:
        capture = cv2.VideoCapture(str(path))
        capture.set(cv2.CAP_PROP_POS_FRAMES, (clip.frame_count or 1) // 2)
        ok, frame = capture.read()
        capture.release()
    if not ok:
        raise ValidationError(f"A frame of {clip.original_name} could not be decoded.")
    model = camera_model_of(camera)
    if undistorted and model is not None:
        frame = undistort_image(model, frame)
    return np.asarray(frame)


def undistort_image(model: CameraModel, frame: np.ndarray) -> np.ndarray:
    """The frame as an ideal pinhole camera with the same K would see it."""
    K, dist = np.asarray(model.K), np.asarray(model.dist)
    if model.kind == "fisheye":
        return np.asarray(cv2.fisheye.undistortImage(frame, K, dist, Knew=K))
    return np.asarray(cv2.undistort(frame, K, dist))


def camera_overlay(*, camera: Camera) -> np.ndarray:
    """The lens-corrected frame warped onto the plan image (BGRA, plan-image size)."""
    site = camera.site
    if camera.H is None:
        raise ValidationError("Fit the homography first (4 or more point pairs).")
    if site.plan_pixel_to_plan is None or not site.plan_image:
        raise ValidationError("Give the plan image its scale first.")
    with site.plan_image.open("rb") as handle:
        plan = cv2.imdecode(np.frombuffer(handle.read(), np.uint8), cv2.IMREAD_COLOR)
    if plan is None:
        raise ValidationError("The plan image cannot be read; upload it again.")
    frame = camera_frame(camera=camera, undistorted=True)
    H = np.asarray(camera.H)
    to_plan_px = np.linalg.inv(np.asarray(site.plan_pixel_to_plan)) @ H
    # Only the ground below the horizon (w > 0), and not absurdly far from the pairs, is warped:
    # beyond the horizon a homography folds the sky back onto the plan.
    height, width = frame.shape[:2]
    us, vs = np.meshgrid(np.arange(width), np.arange(height))
    w = H[2, 0] * us + H[2, 1] * vs + H[2, 2]
    plan_pts = np.asarray([p["plan"] for p in camera.point_pairs]) if camera.point_pairs else np.zeros((1, 2))
    reach = float(np.max(np.linalg.norm(plan_pts - plan_pts.mean(axis=0), axis=1))) * 2 + 20.0
    xy = apply_plan_transform(H, np.column_stack([us.ravel(), vs.ravel()])).reshape(height, width, 2)
    near = np.linalg.norm(xy - plan_pts.mean(axis=0), axis=2) < reach
    mask = ((w > 1e-9) & near).astype(np.uint8) * 255
    bgra = np.dstack([frame, mask])
    return np.asarray(
        cv2.warpPerspective(
            bgra,
            to_plan_px,
            (plan.shape[1], plan.shape[0]),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=(0, 0, 0, 0),
        )
    )


def zones_in_camera(*, camera: Camera) -> list[dict[str, Any]]:
    """The site's zones as polylines in the camera's raw image pixels (NaN-free pieces)."""
    if camera.H is None:
        return []
    model = camera_model_of(camera)
    outlines = []
    for zone in camera.site.zones.all():
        polygon = np.asarray(zone.polygon + zone.polygon[:1], dtype=np.float64)
        dense = [polygon[0]]
        for a, b in itertools.pairwise(polygon):
            steps = max(1, int(np.ceil(np.linalg.norm(b - a) / ZONE_EDGE_STEP_M)))
            dense.extend(a + (b - a) * t for t in np.linspace(0, 1, steps + 1)[1:])
        image = plan_to_image(model, camera.H, np.asarray(dense))
        outlines.append(
            {
                "name": zone.name,
                "kind": zone.kind,
                "points": [[float(u), float(v)] if np.all(np.isfinite([u, v])) else None for u, v in image],
            }
        )
    return outlines


def encode_png(image: np.ndarray) -> bytes:
    ok, buffer = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return bytes(buffer.tobytes())


def encode_jpeg(image: np.ndarray) -> bytes:
    ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 88])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return bytes(buffer.tobytes())
