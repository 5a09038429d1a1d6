"""The workbench tests' camera, plan and clicks (shared by the browser tests of the calibration pages)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile

from jobs.runner import run_job
from tests.scene_factory import true_homography
from video_ingest.services import clip_validate
from video_ingest.uploads import clip_create_from_file

# Plan image: 5 cm per pixel over x ∈ [-10, 10] m, y ∈ [-2, 24] m (north up).
PIXEL_TO_PLAN = np.array([[0.05, 0.0, -10.0], [0.0, -0.05, 24.0], [0.0, 0.0, 1.0]])
PLAN_SIZE = (400, 520)


def _plan_px(plan_m: np.ndarray) -> np.ndarray:
    h = np.column_stack([plan_m, np.ones(len(plan_m))]) @ np.linalg.inv(PIXEL_TO_PLAN).T
    return h[:, :2] / h[:, 2:]


@pytest.fixture
def calibration_site(site, study, demo_clip: Path):
    camera = site.cameras.get(name="cam1")
    _clip, job = clip_create_from_file(
        study=study,
        camera=camera,
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=None,
        move=False,
        enqueue=False,
    )
    run_job(job_id=job.pk, service=clip_validate)
    capture = cv2.VideoCapture(str(demo_clip))
    capture.set(cv2.CAP_PROP_POS_FRAMES, 150)
    frame = capture.read()[1]
    top_view = cv2.warpPerspective(frame, np.linalg.inv(PIXEL_TO_PLAN) @ true_homography(), PLAN_SIZE)
    site.plan_image.save("plan.png", ContentFile(cv2.imencode(".png", top_view)[1].tobytes()), save=False)
    site.plan_pixel_to_plan = PIXEL_TO_PLAN.tolist()
    site.plan_scale_note = "test scale"
    site.save()
    camera.refresh_from_db()
    return camera


def _click(page, selector: str, natural: tuple[float, float], natural_width: float) -> None:
    box = page.locator(selector).bounding_box()
    scale = box["width"] / natural_width
    page.mouse.click(box["x"] + natural[0] * scale, box["y"] + natural[1] * scale)
