"""Celery tasks: thin. Each takes a job id, runs one service through ``run_job``, and returns."""

from __future__ import annotations

from typing import Any

from celery import shared_task

from jobs.models import Job
from jobs.runner import run_job


@shared_task(name="worker.validate_clip", acks_late=True, reject_on_worker_lost=True)
def validate_clip(job_id: int) -> None:
    from video_ingest.services import clip_validate

    run_job(job_id=job_id, service=clip_validate)


@shared_task(name="worker.track_study", acks_late=True, reject_on_worker_lost=True)
def track_study(job_id: int) -> None:
    from worker.stages.track import study_track

    run_job(job_id=job_id, service=study_track)


@shared_task(name="worker.conflicts_study", acks_late=True, reject_on_worker_lost=True)
def conflicts_study(job_id: int) -> None:
    from worker.stages.measures import study_conflicts

    run_job(job_id=job_id, service=study_conflicts)


@shared_task(name="worker.detect_clip", acks_late=True, reject_on_worker_lost=True)
def detect_clip(job_id: int) -> None:
    from worker.stages.detect import clip_detect

    run_job(job_id=job_id, service=clip_detect)


@shared_task(name="worker.evidence_study", acks_late=True, reject_on_worker_lost=True)
def evidence_study(job_id: int) -> None:
    from worker.stages.evidence import study_evidence

    run_job(job_id=job_id, service=study_evidence)


@shared_task(name="worker.track_chunk", acks_late=True, reject_on_worker_lost=True)
def track_chunk(job_id: int) -> None:
    from worker.stages.track import chunk_track

    run_job(job_id=job_id, service=chunk_track)


@shared_task(name="worker.footage_check", acks_late=True, reject_on_worker_lost=True)
def footage_check(job_id: int) -> None:
    """The footage checks of a study's stale clips (``video_ingest.footage_jobs``), then the conflicts inside the
    periods they exclude moved to needs a look (``conflicts.footage_marks``): the task sits here, at the top
    layer, because the marks are the conflicts app's and the checks the video app's."""
    from conflicts.footage_marks import conflicts_footage_apply
    from jobs.runner import JobOutcome
    from video_ingest.footage_jobs import study_footage_check
    from video_ingest.models import Study

    def service(*, job: Job, make_reporter: Any) -> JobOutcome:
        outcome = study_footage_check(job=job, make_reporter=make_reporter)  # it refuses a job without a study
        moved, restored = conflicts_footage_apply(study=Study.objects.get(pk=int(job.study_id or 0)))
        notes = [f"{moved} conflict(s) in unusable footage moved to needs a look"] if moved else []
        notes += [f"{restored} moved back to the conflicts"] if restored else []
        stage = "; ".join([outcome.stage, *notes])
        return JobOutcome(outcome.state, outcome.message, stage)

    run_job(job_id=job_id, service=service)
