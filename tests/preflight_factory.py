"""Clips and calibrations for the pre-flight tests."""

from __future__ import annotations

from pathlib import Path

from calibration.models import Camera
from calibration.pairs_services import camera_pairs_update
from jobs.models import Job
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project
from video_ingest.models import Clip, Study
from video_ingest.uploads import clip_create_from_file

PAIRS = [
    {"image": list(map(float, i)), "plan": list(map(float, p))}
    for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
]


def add_clip(study: Study, camera: str, demo_clip: Path, *, offset: float = 0.0, name: str = "") -> Clip:
    """A valid 30-s clip of ``camera`` (its image size known, as validation leaves it)."""
    row = study.site.cameras.get(name=camera)
    clip, job = clip_create_from_file(
        study=study,
        camera=row,
        source=demo_clip,
        original_name=name or f"{camera}.avi",
        start_offset_s=offset,
        user=None,
        move=False,
        enqueue=False,
    )
    Clip.objects.filter(pk=clip.pk).update(status=Clip.Status.VALID, fps=10.0, frame_count=300)
    Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED)
    Camera.objects.filter(pk=row.pk).update(image_width=WIDTH, image_height=HEIGHT)
    return clip


def calibrate(study: Study, camera: str, pairs: list[dict[str, list[float]]] = PAIRS) -> Camera:
    row = study.site.cameras.get(name=camera)
    camera_pairs_update(camera=row, pairs=pairs)
    return row
