"""A real ``celery worker`` process runs the footage checks as a job (issue 20): queued from the study page's
action, with its progress; killed mid-check, the page says so, Retry completes it, and no half-written result is
left behind."""

from __future__ import annotations

import html
import time
from pathlib import Path

import pytest
from django.db import transaction
from django.test import Client

from jobs.models import Job
from tests.conftest import WorkerProcess, wait_for_job
from tests.footage_factory import validated_clip
from video_ingest.footage_jobs import footage_check_start
from video_ingest.footage_models import ClipCheck

pytestmark = [pytest.mark.worker, pytest.mark.django_db(transaction=True)]

QUEUE = "footage-kill-test"
# Quick heartbeats and a short stall; recovery so rare that only the Retry can bring the killed job back.
FAST = {"JOB_HEARTBEAT_SECONDS": "0.5", "JOB_STALL_SECONDS": "3", "JOB_RECOVERY_INTERVAL_SECONDS": "3600"}


def test_the_worker_runs_the_queued_checks_of_a_study(celery_worker_process, study, owner, demo_clip: Path) -> None:
    clip = validated_clip(study, demo_clip, user=owner)
    job = footage_check_start(study=study, user=owner)
    assert job is not None
    job = wait_for_job(job.pk, timeout_s=120)
    assert (job.state, job.progress, job.attempts) == (Job.State.SUCCEEDED, 100, 1), job.error
    assert job.stage == "Checked 1 clip"
    check = ClipCheck.objects.get(clip=clip)
    assert check.state == ClipCheck.State.DONE, check.error
    assert check.motion["verdict"] == "still" and check.usable_s == pytest.approx(30.0)
    assert "worker.footage_check" in celery_worker_process.log_path.read_text()


def test_a_check_killed_with_its_worker_is_shown_stopped_and_its_retry_completes_it(
    study, owner, demo_clip: Path, tmp_path: Path, settings
) -> None:
    settings.JOB_STALL_SECONDS = 3  # this process judges the job stalled as quickly as the workers do
    clips = [validated_clip(study, demo_clip, user=owner, camera=c, name=f"{c}.avi") for c in ("cam1", "cam2", "cam3")]
    first = WorkerProcess(tmp_path / "first.log", queues=QUEUE, env=FAST)
    second = None
    try:
        first.wait_ready()
        with transaction.atomic():
            job = footage_check_start(study=study, user=owner, queue=QUEUE)
        assert job is not None
        deadline = time.monotonic() + 120
        while not Job.objects.filter(pk=job.pk, state=Job.State.RUNNING, stage__contains="(2 of 3)").exists():
            assert time.monotonic() < deadline, "the first worker never got to the second clip"
            time.sleep(0.05)
        first.kill()  # mid-way through the second clip: its result is half computed, nothing of it stored
        running = Job.objects.get(pk=job.pk)
        assert running.state == Job.State.RUNNING and 30 <= running.progress < 67
        assert [c.clip_id for c in ClipCheck.objects.all()] == [clips[0].pk], "only the finished clip has a row"
        done_first = ClipCheck.objects.get(clip=clips[0])
        assert done_first.state == ClipCheck.State.DONE

        time.sleep(3.5)  # the heartbeat is older than the stall: the pages call the job stopped
        client = Client()
        client.force_login(owner)
        page = html.unescape(client.get(f"/studies/{study.pk}/").content.decode())
        assert 'id="footage-stopped"' in page and f"/jobs/{job.pk}/retry/" in page
        response = client.post(f"/jobs/{job.pk}/retry/", {"next": f"/studies/{study.pk}/"})
        assert response.status_code == 302
        assert Job.objects.get(pk=job.pk).state == Job.State.QUEUED

        second = WorkerProcess(tmp_path / "second.log", queues=QUEUE, env=FAST)
        second.wait_ready()
        job = wait_for_job(job.pk, timeout_s=180)
    finally:
        for worker in (first, second):
            if worker is not None:
                worker.stop()
    assert (job.state, job.progress, job.attempts) == (Job.State.SUCCEEDED, 100, 2), job.error
    assert job.stage == "Checked 2 clips", "the retry went on with the two clips not done, not all three"
    checks = {c.clip_id: c for c in ClipCheck.objects.all()}
    assert sorted(checks) == sorted(c.pk for c in clips)
    assert all(c.state == ClipCheck.State.DONE and c.quality and c.motion for c in checks.values())
    assert checks[clips[0].pk].started_at == done_first.started_at, "the finished clip was not checked again"
    assert "queued again jobs whose worker stopped" not in second.log_path.read_text(), "the Retry did it"
