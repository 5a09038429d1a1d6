"""A real ``celery worker`` process validates clips from the broker, on the real database."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.core.management import call_command

from jobs.models import Job
from tests.conftest import wait_for_job
from video_ingest.models import Clip
from video_ingest.uploads import clip_create_from_file

pytestmark = [pytest.mark.worker, pytest.mark.django_db(transaction=True)]


def test_the_worker_validates_a_real_clip_to_completion(
    celery_worker_process, study, owner, demo_clip: Path, settings
) -> None:
    clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1-0730.avi",
        start_offset_s=0.0,
        user=owner,
        move=False,
    )
    job = wait_for_job(job.pk)
    assert (job.state, job.progress, job.attempts) == (Job.State.SUCCEEDED, 100, 1), job.error
    clip.refresh_from_db()
    assert (clip.fps, clip.width, clip.height, clip.frame_count) == (10.0, 768, 576, 300)
    log = celery_worker_process.log_path.read_text()
    assert f"validate_clip[{job.celery_task_id}]" in log
    # The worker really is on the configured broker (filesystem here, Redis in CI's second run).
    assert f"Connected to {settings.CELERY_BROKER_URL.split(':')[0]}://" in log


def test_the_worker_rejects_a_corrupt_clip_and_removes_it(
    celery_worker_process, study, owner, truncated_clip: Path
) -> None:
    clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam2"),
        source=truncated_clip,
        original_name="cam2-0730.avi",
        start_offset_s=0.0,
        user=owner,
        move=False,
    )
    stored = Path(clip.file.path)
    job = wait_for_job(job.pk)
    assert job.state == Job.State.REJECTED
    assert "truncated or corrupt" in job.error
    assert not Clip.objects.filter(pk=clip.pk).exists()
    assert not stored.exists()


def test_clips_imported_from_a_folder_are_validated_by_the_worker(
    celery_worker_process, study, tmp_path: Path, demo_clip: Path
) -> None:
    folder = tmp_path / "disk"
    folder.mkdir()
    for name in ["cam1_0800.avi", "cam3_0800.avi", "readme.txt"]:
        (folder / name).write_bytes(demo_clip.read_bytes() if name.endswith(".avi") else b"notes")
    call_command("import_clips", str(folder), "--study", str(study.pk))
    jobs = list(Job.objects.filter(study=study))
    assert len(jobs) == 2
    for job in jobs:
        assert wait_for_job(job.pk).state == Job.State.SUCCEEDED
    assert sorted(Clip.objects.filter(study=study).values_list("camera__name", flat=True)) == ["cam1", "cam3"]
    assert (folder / "cam1_0800.avi").exists(), "import copies by default; the disk keeps its footage"
