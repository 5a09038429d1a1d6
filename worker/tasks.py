"""Celery tasks: thin. Each takes a job id, runs one service through ``run_job``, and returns."""

from __future__ import annotations

from celery import shared_task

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
