"""What the video-evidence stage needs, stored for the services, page and browser tests.

``evidence_inputs`` adds to ``build_results``' analysed study the demo clip as cam1's and cam2's recording
(valid, 10 fps, 30 s), cam1 calibrated with the known ground plane of ``tests/scene_factory.py``, and a
detections file for cam1 whose boxes stand where the trajectories put pedestrian 1 and car 2;
``run_evidence`` runs the stage in-process.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from django.core.files.base import ContentFile

from calibration import workbench_services as cams
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests import scene_factory as scene
from tests.results_factory import build_results, trajectories_frame
from video_ingest.models import Clip, DetectionsFile
from video_ingest.uploads import clip_create_from_file
from worker.stages.evidence import study_evidence

FPS = 10.0


def _box(x: float, y: float, height_px: float = 90.0) -> list[float]:
    u, v = scene.project(np.array([[x, y]]))[0]
    return [float(u - height_px / 5), float(v - height_px), float(u + height_px / 5), float(v)]


def detections_jsonl(frame: pd.DataFrame, camera: str, n_frames: int) -> bytes:
    """A detections file for ``camera``: a box at each track's position, every other frame."""
    lines = []
    for k in range(0, n_frames, 2):
        t = k / FPS
        rows = frame[np.isclose(frame["t"], t)]
        objects = [
            {"class": r["class"], "score": 0.9, "box": _box(r["x"], r["y"]), "keypoints": None}
            for r in rows.to_dict("records")
        ]
        lines.append(json.dumps({"camera": camera, "frame": k, "t": t, "objects": objects}))
    return ("\n".join(lines) + "\n").encode()


def evidence_inputs(study, source: Path, user=None) -> list[Clip]:
    """Clips, calibration and detections for ``build_results``' study (see the module doc)."""
    build_results(study)
    camera = study.site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = scene.WIDTH, scene.HEIGHT
    camera.save()
    pairs = [
        {"image": list(map(float, i)), "plan": list(map(float, p))}
        for i, p in zip(scene.project(scene.PLAN_POINTS), scene.PLAN_POINTS, strict=True)
    ]
    cams.camera_pairs_update(camera=camera, pairs=pairs)
    clips = []
    for name in ("cam1", "cam2"):
        clip, job = clip_create_from_file(
            study=study,
            camera=study.site.cameras.get(name=name),
            source=source,
            original_name=f"{name}.avi",
            start_offset_s=0.0,
            user=user,
            move=False,
            enqueue=False,
        )
        Clip.objects.filter(pk=clip.pk).update(
            status=Clip.Status.VALID,
            fps=FPS,
            frame_count=300,
            width=scene.WIDTH,
            height=scene.HEIGHT,
            duration_s=30.0,
            sha256=f"sha-{name}",
        )
        Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED)
        clips.append(Clip.objects.get(pk=clip.pk))
    stored = DetectionsFile(clip=clips[0], fingerprint="det-cam1", frame_count=150, object_count=0, seconds=0.0)
    stored.file.save("cam1.jsonl", ContentFile(detections_jsonl(trajectories_frame(), "cam1", 300)), save=True)
    return clips


def run_evidence(study, conflict_key: str = "") -> Job:
    job = job_create(
        kind=Job.Kind.EVIDENCE_STUDY, site=study.site, study=study, subject=str(study), conflict_key=conflict_key
    )
    run_job(job_id=job.pk, service=study_evidence)
    job.refresh_from_db()
    return job


def frames_of(path: str) -> list[np.ndarray]:
    capture = cv2.VideoCapture(path)
    out = []
    while True:
        ok, image = capture.read()
        if not ok:
            break
        out.append(image)
    capture.release()
    return out
