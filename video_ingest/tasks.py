"""Celery task of the footage checks (found by ``app.autodiscover_tasks()``): thin, like ``worker.tasks``."""

from __future__ import annotations

from celery import shared_task


@shared_task(name="video_ingest.footage_check", acks_late=True, reject_on_worker_lost=True)
def footage_check(study_id: int) -> int:
    """Run the study's queued footage checks (``video_ingest.footage.footage_checks_run``)."""
    from video_ingest.footage import footage_checks_run

    return footage_checks_run(study_id=study_id)
