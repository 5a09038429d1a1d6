"""A study whose clips' stored detections are a generated scene's, with offsets typed as a test chooses.

The harness (simulation) writes a site file and one detections file per camera, stamped with its own typed
offsets (cam1 0, cam2 0.39, cam3 1.02 s at 15 fps; cam2's true start is 0.37). Each clip here is valid, its
detections stored as the detection stage stores them, and its typed offset is the test's: the tracking stage and
the offsets estimate re-stamp the detections with it.
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

from django.core.files.base import ContentFile
from django.core.files.storage import default_storage

from accounts.models import Team
from calibration.services import site_import
from core.fusion.offsets_file import offsets_to_dict
from jobs.models import Job
from video_ingest.clock_offsets import offsets_name, study_offsets_refresh
from video_ingest.models import Clip, DetectionsFile, Study
from video_ingest.services import study_create
from video_ingest.uploads import clip_create_from_file

HARNESS_TYPED = {"cam1": 0.0, "cam2": 0.39, "cam3": 1.02}
HARNESS_TRUE = {"cam1": 0.0, "cam2": 0.37, "cam3": 1.02}
FPS = 15.0


def scene_files(folder: Path, *, seed: int = 11, seconds: float = 15.0) -> dict[str, Path]:
    from simulation import congested, generate_scene, write_scene

    return write_scene(generate_scene(congested(seed=seed, duration_s=seconds)), folder)


def offsets_study(
    team: Team,
    files: dict[str, Path],
    demo_clip: Path,
    *,
    typed: dict[str, float],
    seconds: float = 15.0,
    site_name: str | None = None,
) -> Study:
    """The study (its site imported from the scene's site file), one valid clip per camera of ``typed``."""
    site = site_import(team=team, data=json.loads(files["site"].read_text()), name=site_name)
    study = study_create(site=site, name="Clocks", recorded_on=dt.date(2026, 3, 10), start_time=dt.time(8, 0))
    for camera in site.cameras.filter(name__in=list(typed)):
        clip, job = clip_create_from_file(
            study=study,
            camera=camera,
            source=demo_clip,
            original_name=f"{camera.name}.avi",
            start_offset_s=typed[camera.name],
            user=None,
            move=False,
            enqueue=False,
        )
        Clip.objects.filter(pk=clip.pk).update(status=Clip.Status.VALID, fps=FPS, frame_count=int(seconds * FPS))
        Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED)
        stored = DetectionsFile(
            clip=clip, fingerprint=f"scene-{camera.name}", frame_count=0, object_count=0, seconds=0.0
        )
        stored.file.save(f"{camera.name}.jsonl", ContentFile(files[camera.name].read_bytes()), save=True)
    return study


def with_fitted_drift(study: Study, camera: str, drift_s_per_h: float) -> None:
    """The study's stored estimate made (``study_offsets_refresh``), then ``camera``'s fitted drift set to
    ``drift_s_per_h`` with its inputs fingerprint kept: the 15 s scene is too short for the estimate to fit one (it
    needs three 10-minute windows), and a half-hour scene too slow for a test."""
    doc = study_offsets_refresh(study=study)
    assert doc is not None and doc.cameras[camera].drift_s_per_h == 0.0
    data = offsets_to_dict(doc)
    data["cameras"][camera]["drift_s_per_h"] = drift_s_per_h
    default_storage.delete(offsets_name(study))
    default_storage.save(offsets_name(study), ContentFile(json.dumps(data).encode()))
