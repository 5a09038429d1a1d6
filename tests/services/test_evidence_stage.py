"""The video-evidence stage against the database, with real clips, detections and trajectories.

``evidence_inputs`` (used by the page and browser tests too) adds to ``build_results``' analysed
study what evidence needs: the demo clip as cam1's and cam2's recording (valid, 10 fps, 30 s),
cam1 calibrated with the known ground plane of ``tests/scene_factory.py``, and a detections file
for cam1 whose boxes stand where the trajectories put pedestrian 1 and car 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from django.core.files.base import ContentFile

from calibration import workbench_services as cams
from conflicts.models import Conflict, ConflictEvidence, StudyResults
from conflicts.selectors import conflict_evidence
from conflicts.services import evidence_request
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests import scene_factory as scene
from tests.services.test_exports import CID, build_results, trajectories_frame
from video_ingest.models import Clip, DetectionsFile
from video_ingest.uploads import clip_create_from_file
from worker.stages.evidence import study_evidence

pytestmark = pytest.mark.django_db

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
    job = job_create(kind=Job.Kind.EVIDENCE_STUDY, site=study.site, study=study, subject=str(study))
    Job.objects.filter(pk=job.pk).update(conflict_key=conflict_key)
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


def test_the_stage_renders_each_camera_that_saw_a_conflict_in_step_and_keeps_what_is_current(
    study, demo_clip: Path
) -> None:
    evidence_inputs(study, demo_clip)
    job = run_evidence(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    # Conflict 1 (t = 7 s, cam1 + cam2) is covered by both clips; conflicts 2 and 3 by none.
    rows = list(ConflictEvidence.objects.filter(study=study).order_by("camera"))
    assert [(r.conflict_key, r.camera) for r in rows] == [(CID[1], "cam1"), (CID[1], "cam2")]
    assert "2 evidence clip(s)" in job.stage
    for row in rows:
        assert (row.t_from, row.t_to, row.fps, row.frames, row.frames_with_video) == (4.0, 10.0, 10.0, 61, 61)
        assert len(frames_of(row.video.path)) == 61
    assert rows[0].frames_with_detections == 61 and rows[1].frames_with_detections == 0  # cam2 has no detections
    shown = {e.camera: e for e in conflict_evidence(conflict=Conflict.objects.get(study=study, conflict_id=CID[1]))}
    assert set(shown) == {"cam1", "cam2"}, "the cameras that saw it"
    assert shown["cam1"].evidence == rows[0] and shown["cam2"].evidence == rows[1]
    # Conflict 3 names no cameras: every camera of the site is listed, and no clip covers 17:00.
    late = conflict_evidence(conflict=Conflict.objects.get(study=study, conflict_id=CID[3]))
    assert [(e.camera, e.clip, e.evidence) for e in late] == [
        ("cam1", None, None),
        ("cam2", None, None),
        ("cam3", None, None),
    ]
    again = run_evidence(study)
    assert again.state == Job.State.SUCCEEDED and "up to date" in again.stage


def test_new_trajectories_make_the_old_evidence_stale_and_the_stage_replaces_its_files(study, demo_clip: Path) -> None:
    evidence_inputs(study, demo_clip)
    run_evidence(study)
    old = ConflictEvidence.objects.get(study=study, camera="cam1")
    old_path = Path(old.video.path)
    StudyResults.objects.filter(study=study).update(tracking_fingerprint="a new tracking run")
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    assert all(e.evidence is None for e in conflict_evidence(conflict=conflict)), "stale evidence is not shown"
    assert run_evidence(study).state == Job.State.SUCCEEDED
    new = ConflictEvidence.objects.get(study=study, camera="cam1")
    assert new.pk == old.pk and new.video.name != old.video.name
    assert Path(new.video.path).is_file() and not old_path.exists()
    assert all(e.evidence is not None for e in conflict_evidence(conflict=conflict) if e.clip is not None)


def test_a_reviewer_asks_for_one_conflicts_evidence_and_a_gone_conflict_is_explained(
    study, owner, demo_clip: Path
) -> None:
    evidence_inputs(study, demo_clip)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    job = evidence_request(conflict=conflict, user=owner)
    assert job.conflict_key == CID[1] and job.state == Job.State.QUEUED and job.celery_task_id
    assert evidence_request(conflict=conflict, user=owner) == job, "one job at a time per conflict"
    run_job(job_id=job.pk, service=study_evidence)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED and ConflictEvidence.objects.filter(conflict_key=CID[1]).count() == 2
    gone = run_evidence(study, conflict_key="9-9-999")
    assert gone.state == Job.State.REJECTED and "no longer in the study" in gone.error


def test_a_clip_that_stops_decoding_rejects_the_job_and_stores_no_evidence(
    study, demo_clip: Path, truncated_clip: Path
) -> None:
    evidence_inputs(study, truncated_clip)  # half the bytes: decodes to about 15 s, then stops
    Clip.objects.filter(study=study).update(frame_count=300)
    # Conflict 1 at 7 s decodes; put it at 25 s, past where the file stops.
    Conflict.objects.filter(study=study, conflict_id=CID[1]).update(t_min_ttc=25.0)
    job = run_evidence(study)
    assert job.state == Job.State.REJECTED and "stops decoding" in job.error and "upload a complete copy" in job.error
    assert not ConflictEvidence.objects.filter(study=study).exists()
    evidence_dir = Path(study.clips.first().file.path).parents[2] / "evidence"
    assert not evidence_dir.exists() or not any(p.is_file() for p in evidence_dir.rglob("*"))


def test_evidence_of_conflicts_that_no_longer_exist_is_deleted_with_its_files(study, demo_clip: Path) -> None:
    evidence_inputs(study, demo_clip)
    run_evidence(study)
    paths = [Path(e.video.path) for e in ConflictEvidence.objects.filter(study=study)]
    Conflict.objects.filter(study=study, conflict_id=CID[1]).delete()
    assert run_evidence(study).state == Job.State.SUCCEEDED
    assert not ConflictEvidence.objects.filter(study=study).exists()
    assert not any(p.exists() for p in paths)
