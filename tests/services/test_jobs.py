"""Job lifecycle: start, progress, stalled detection and retry."""

from __future__ import annotations

from datetime import timedelta

import pytest
from django.core.exceptions import ValidationError
from django.utils import timezone

from jobs.models import Job
from jobs.services import (
    ProgressReporter,
    job_can_retry,
    job_create,
    job_finish,
    job_is_stalled,
    job_retry,
    job_start,
)

pytestmark = pytest.mark.django_db


@pytest.fixture
def job(site, study) -> Job:
    return job_create(kind=Job.Kind.VALIDATE_CLIP, site=site, study=study, subject="cam1: a.avi")


def test_a_long_finishing_message_is_cut_to_the_stage_field_not_refused(job: Job) -> None:
    """A stage's message may list warnings (the conflicts stage's short tracks); PostgreSQL refuses more than the
    column holds, so the job would not finish at all."""
    job_start(job_id=job.pk)
    message = "13 conflicts; 1 warning(s): " + "tracks " + ", ".join(str(i) for i in range(200))
    job_finish(job_id=job.pk, state=Job.State.SUCCEEDED, stage=message)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED
    assert len(job.stage) == Job._meta.get_field("stage").max_length
    assert job.stage.startswith("13 conflicts; 1 warning(s): tracks 0, 1, 2")
    assert job.stage.endswith("…")


def test_starting_a_job_marks_it_running_and_counts_the_attempt(job: Job) -> None:
    started = job_start(job_id=job.pk)
    assert started is not None
    job.refresh_from_db()
    assert (job.state, job.attempts) == (Job.State.RUNNING, 1)
    assert job.started_at
    assert job.heartbeat_at


def test_a_running_job_that_still_reports_is_not_taken_by_a_second_worker(job: Job) -> None:
    job_start(job_id=job.pk)
    assert job_start(job_id=job.pk) is None
    job.refresh_from_db()
    assert job.attempts == 1


def test_a_running_job_silent_for_five_minutes_is_stalled_and_may_be_retried(job: Job) -> None:
    job_start(job_id=job.pk)
    Job.objects.filter(pk=job.pk).update(heartbeat_at=timezone.now() - timedelta(minutes=6))
    job.refresh_from_db()
    assert job_is_stalled(job)
    assert job_can_retry(job)
    assert job_start(job_id=job.pk) is not None, "a redelivered task takes over a stalled job"


def test_a_job_that_reports_progress_is_not_stalled(job: Job) -> None:
    job_start(job_id=job.pk)
    Job.objects.filter(pk=job.pk).update(heartbeat_at=timezone.now() - timedelta(minutes=6))
    report = ProgressReporter(job.pk, {"Reading": (0, 50), "Writing": (50, 100)}, min_interval_s=0)
    report("Writing", 0.5)
    job.refresh_from_db()
    assert (job.progress, job.stage) == (75, "Writing")
    assert not job_is_stalled(job)


@pytest.mark.parametrize(
    ("stage", "fraction", "percent"),
    [
        ("Reading", 0.0, 0),
        ("Reading", 1.0, 50),
        ("Writing", 0.0, 50),
        ("Writing", 1.0, 100),
        ("Writing", 7.0, 100),
        ("Reading", -1.0, 0),
    ],
)
def test_progress_maps_each_stage_onto_its_share_of_the_bar(
    job: Job, stage: str, fraction: float, percent: int
) -> None:
    ProgressReporter(job.pk, {"Reading": (0, 50), "Writing": (50, 100)}, min_interval_s=0)(stage, fraction)
    job.refresh_from_db()
    assert job.progress == percent


def test_progress_writes_are_throttled_but_the_last_one_always_lands(job: Job) -> None:
    report = ProgressReporter(job.pk, {"Reading": (0, 100)}, min_interval_s=60)
    report("Reading", 0.1)
    report("Reading", 0.5)  # within the interval: skipped
    job.refresh_from_db()
    assert job.progress == 10
    report("Reading", 1.0)
    job.refresh_from_db()
    assert job.progress == 100


@pytest.mark.parametrize("state", [Job.State.QUEUED, Job.State.SUCCEEDED, Job.State.REJECTED])
def test_only_failed_or_stalled_jobs_can_be_retried(job: Job, state: str) -> None:
    Job.objects.filter(pk=job.pk).update(state=state)
    job.refresh_from_db()
    with pytest.raises(ValidationError, match="only failed or stalled"):
        job_retry(job=job)


def test_a_retried_job_is_queued_again_with_a_new_task_id(job: Job) -> None:
    Job.objects.filter(pk=job.pk).update(state=Job.State.FAILED, error="boom", celery_task_id="old")
    job.refresh_from_db()
    retried = job_retry(job=job)
    assert (retried.state, retried.error, retried.progress) == (Job.State.QUEUED, "", 0)
    assert retried.celery_task_id not in ("", "old")


def test_a_job_is_created_with_its_parent_frames_chunk_and_conflict(site, study) -> None:
    parent = job_create(kind=Job.Kind.ANALYZE_STUDY, site=site, study=study, subject="analysis")
    fields = {"parent": parent, "frame_start": 4500, "frame_end": 9000, "chunk_index": 2, "conflict_key": "3-7-120"}
    child = job_create(kind=Job.Kind.DETECT_CLIP, site=site, study=study, subject="cam1, frames", **fields)
    stored = Job.objects.get(pk=child.pk)
    for job in (child, stored):
        assert (job.parent_id, job.frame_start, job.frame_end) == (parent.pk, 4500, 9000)
        assert (job.chunk_index, job.conflict_key) == (2, "3-7-120")
    assert list(parent.children.all()) == [stored]
    plain = job_create(kind=Job.Kind.VALIDATE_CLIP, site=site, study=study, subject="cam1: a.avi")
    assert (plain.parent_id, plain.frame_start, plain.chunk_index, plain.conflict_key) == (None, None, None, "")
