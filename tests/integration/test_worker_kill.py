"""Workers are safe to kill: a job whose worker dies mid-way is queued again and completes once."""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

import pandas as pd
import pytest
from django.conf import settings
from django.db import transaction

from jobs.models import Job
from jobs.services import job_enqueue
from tests.conftest import WorkerProcess, wait_for_job
from video_ingest.models import Clip
from video_ingest.uploads import clip_create_from_file

pytestmark = [pytest.mark.worker, pytest.mark.django_db(transaction=True)]

# Quick heartbeats and a short stall, so the test needs seconds, not the production minute.
FAST_RECOVERY = {"JOB_HEARTBEAT_SECONDS": "0.5", "JOB_STALL_SECONDS": "3", "JOB_RECOVERY_INTERVAL_SECONDS": "1"}
QUEUE = "kill-test"


def _long_clip(demo_clip: Path) -> Path:
    """The demo clip padded (sparsely) to 1.5 GB: it still decodes, and its checksum takes seconds."""
    folder = Path(settings.MEDIA_ROOT) / "incoming"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"cam1-long-{time.monotonic_ns()}.avi"
    shutil.copyfile(demo_clip, path)
    os.truncate(path, 1536 * 1024 * 1024)
    return path


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(8 * 1024 * 1024):
            digest.update(block)
    return digest.hexdigest()


def test_a_job_killed_with_its_worker_completes_on_the_next_worker_once(study, owner, demo_clip, tmp_path) -> None:
    source = _long_clip(demo_clip)
    expected_sha = _sha256(source)
    first = WorkerProcess(tmp_path / "first.log", queues=QUEUE, env=FAST_RECOVERY)
    second = None
    try:
        first.wait_ready()
        clip, job = clip_create_from_file(
            study=study,
            camera=study.site.cameras.get(name="cam1"),
            source=source,
            original_name="cam1-long.avi",
            start_offset_s=0.0,
            user=owner,
            move=True,
            enqueue=False,
        )
        Job.objects.filter(pk=job.pk).update(queue=QUEUE)
        job.refresh_from_db()
        with transaction.atomic():
            job_enqueue(job=job)
        deadline = time.monotonic() + 60
        while not Job.objects.filter(pk=job.pk, state=Job.State.RUNNING, progress__gt=0).exists():
            assert time.monotonic() < deadline, "the first worker never started the job"
            time.sleep(0.1)
        first.kill()  # mid-checksum: the job is RUNNING and nobody will finish it
        assert Job.objects.get(pk=job.pk).state == Job.State.RUNNING

        second = WorkerProcess(tmp_path / "second.log", queues=QUEUE, env=FAST_RECOVERY)
        second.wait_ready()
        job = wait_for_job(job.pk, timeout_s=120)
    finally:
        for worker in (first, second):
            if worker is not None:
                worker.stop()
    assert job.state == Job.State.SUCCEEDED, job.error
    assert job.attempts == 2
    assert job.progress == 100
    assert "queued again jobs whose worker stopped" in second.log_path.read_text()
    clip.refresh_from_db()
    assert Clip.objects.filter(study=study).count() == 1
    assert clip.sha256 == expected_sha
    assert clip.frame_count == 300
    assert len(list(Path(clip.thumbnail.path).parent.iterdir())) == 1, "one thumbnail, not one per attempt"
    Path(clip.file.path).unlink()  # 1.5 GB of (sparse) zeros need not stay in the test media


def test_a_worker_killed_during_an_analysis_leaves_no_duplicated_or_missing_rows(
    study, owner, demo_clip, tmp_path, settings
) -> None:
    from calibration import workbench_services as cams
    from conflicts.models import StudyResults, Track
    from core.perception import read_detections
    from jobs.runner import run_job
    from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project
    from video_ingest.models import DetectionsChunk, DetectionsFile, Study
    from video_ingest.services import clip_validate
    from worker.analysis import analysis_start

    settings.DETECTION_CHUNK_FRAMES = 100  # the 300-frame clip in three chunk jobs
    Study.objects.filter(pk=study.pk).update(detection_stride=2)
    camera = study.site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    cams.camera_pairs_update(
        camera=camera,
        pairs=[
            {"image": list(map(float, i)), "plan": list(map(float, p))}
            for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
        ],
    )
    clip, validation = clip_create_from_file(
        study=study,
        camera=camera,
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=owner,
        move=False,
        enqueue=False,
    )
    run_job(job_id=validation.pk, service=clip_validate)
    first = WorkerProcess(tmp_path / "first.log", queues=QUEUE, env=FAST_RECOVERY)
    second = None
    try:
        first.wait_ready()
        with transaction.atomic():
            parent = analysis_start(study=Study.objects.get(pk=study.pk), user=owner, queue=QUEUE)
        deadline = time.monotonic() + 120
        while (
            running := Job.objects.filter(
                parent=parent, kind=Job.Kind.DETECT_CLIP, state=Job.State.RUNNING, progress__gt=20
            ).first()
        ) is None:
            assert time.monotonic() < deadline, "the first worker never got into a detection chunk"
            time.sleep(0.1)
        first.kill()  # mid-chunk: its detections are half computed, nothing of them stored
        second = WorkerProcess(tmp_path / "second.log", queues=QUEUE, env=FAST_RECOVERY)
        second.wait_ready()
        parent = wait_for_job(parent.pk, timeout_s=400)
    finally:
        for worker in (first, second):
            if worker is not None:
                worker.stop()
    stages = list(Job.objects.filter(parent=parent))
    assert parent.state == Job.State.SUCCEEDED, (parent.error, [(j.subject, j.state, j.error) for j in stages])
    assert Job.objects.get(pk=running.pk).attempts == 2, "the killed chunk ran again"
    assert sum(j.kind == Job.Kind.DETECT_CLIP for j in stages) == 3
    stored = DetectionsFile.objects.get(clip=clip)
    frames = [r["frame"] for r in read_detections(stored.file.path)]
    assert frames == list(range(0, 300, 2)), "every frame once, in order"
    assert stored.frame_count == 150, "every frame once, in order"
    assert not DetectionsChunk.objects.exists()
    trajectories = StudyResults.objects.get(study=study).trajectories.path
    assert Track.objects.filter(study=study).count() == pd.read_csv(trajectories)["track_id"].nunique() > 0
