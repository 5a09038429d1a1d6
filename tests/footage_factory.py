"""Real frames moved by a known homography, and clips written from them, for the footage checks' tests."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np


def frame_of(path: Path, index: int = 0) -> np.ndarray:
    """Frame ``index`` (BGR) of the video at ``path``."""
    capture = cv2.VideoCapture(str(path))
    capture.set(cv2.CAP_PROP_POS_FRAMES, index)
    ok, frame = capture.read()
    capture.release()
    assert ok, f"{path}: frame {index} does not decode"
    return np.asarray(frame)


def motion(size: tuple[int, int], dx: float, dy: float, deg: float = 0.0) -> np.ndarray:
    """(3, 3) homography: a rotation by ``deg`` degrees about the centre of a ``size`` = (width, height) frame,
    then a shift by (dx, dy) px — a camera bumped on its pole."""
    width, height = size
    affine = cv2.getRotationMatrix2D((width / 2, height / 2), deg, 1.0)
    affine[0, 2] += dx
    affine[1, 2] += dy
    return np.vstack([affine, [0.0, 0.0, 1.0]])


def moved(frame: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``frame`` as the moved camera sees it: what was at pixel x is now at H·x."""
    height, width = frame.shape[:2]
    return np.asarray(
        cv2.warpPerspective(frame, H, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    )


def write_variant(
    source: Path, target: Path, change: Callable[[int, np.ndarray], np.ndarray], *, frames: int | None = None
) -> Path:
    """Copy the video ``source`` to ``target`` (MJPG in AVI, quality 95, the source's fps) with each frame ``i``
    replaced by ``change(i, frame)``; only the first ``frames`` frames when given."""
    capture = cv2.VideoCapture(str(source))
    fps = capture.get(cv2.CAP_PROP_FPS) or 10.0
    writer = None
    index = 0
    while frames is None or index < frames:
        ok, frame = capture.read()
        if not ok:
            break
        out = change(index, frame)
        if writer is None:
            writer = cv2.VideoWriter(str(target), cv2.VideoWriter.fourcc(*"MJPG"), fps, (out.shape[1], out.shape[0]))
            writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
            assert writer.isOpened(), "OpenCV could not open an MJPG writer"
        writer.write(out)
        index += 1
    capture.release()
    assert writer is not None, f"{source}: no frames"
    writer.release()
    return target


def validated_clip(study, source: Path, *, user, camera: str = "cam1", name: str = "") -> object:
    """A clip of ``source`` for ``study``'s ``camera``, validated by the real validation service."""
    from jobs.runner import run_job
    from video_ingest.services import clip_validate
    from video_ingest.uploads import clip_create_from_file

    clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name=camera),
        source=source,
        original_name=name or source.name,
        start_offset_s=0.0,
        user=user,
        move=False,
        enqueue=False,
    )
    run_job(job_id=job.pk, service=clip_validate)
    clip.refresh_from_db()
    assert clip.status == "valid", clip
    return clip


def scene_pairs() -> list[dict[str, list[float]]]:
    """Point pairs of the known scene camera (tests/scene_factory.py), exact."""
    from tests.scene_factory import PLAN_POINTS, project

    return [
        {"image": list(map(float, i)), "plan": list(map(float, p))}
        for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
    ]


def through_lens(frame: np.ndarray, lens, H: np.ndarray) -> np.ndarray:
    """``frame`` (raw, of ``lens``) as the camera sees it after turning by ``H``, a homography of its undistorted
    picture: each raw pixel shows what the original showed at raw → undistorted → H⁻¹ → raw."""
    from core.geometry.camera import distort_points, undistort_points
    from core.geometry.homography import apply_homography

    height, width = frame.shape[:2]
    grid = np.stack(np.meshgrid(np.arange(width), np.arange(height)), axis=-1).reshape(-1, 2).astype(np.float64)
    source = distort_points(lens, apply_homography(np.linalg.inv(H), undistort_points(lens, grid)))
    source[~np.all(np.isfinite(source), axis=1)] = -1
    maps = source.reshape(height, width, 2).astype(np.float32)
    return np.asarray(cv2.remap(frame, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, cv2.BORDER_REPLICATE))
