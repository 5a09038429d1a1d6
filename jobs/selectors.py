"""Reads of jobs, scoped to the user's teams."""

from __future__ import annotations

from django.contrib.auth.models import AnonymousUser, User
from django.db.models import QuerySet
from django.shortcuts import get_object_or_404

from calibration.selectors import sites_visible_to
from jobs.models import Job
from jobs.progress import live_progress
from jobs.services import job_can_retry, job_is_stalled

Viewer = User | AnonymousUser


def jobs_visible_to(*, user: Viewer) -> QuerySet[Job]:
    return Job.objects.filter(site__in=sites_visible_to(user=user)).select_related("study", "site")


def job_get(*, user: Viewer, job_id: int) -> Job:
    return get_object_or_404(jobs_visible_to(user=user), pk=job_id)


def job_as_dict(job: Job, *, live: bool = True) -> dict[str, object]:
    """The job for the pages' polling (static/js/jobs.js); an unfinished analysis's progress is its stages'
    (``live=False``: the caller has already put it there with one :func:`.progress.live_progress` for many)."""
    if live:
        live_progress([job])
    return {
        "id": job.pk,
        "kind": job.kind,
        "kind_label": job.get_kind_display(),
        "subject": job.subject,
        "state": job.state,
        "state_label": "Stalled" if job_is_stalled(job) else job.get_state_display(),
        "progress": job.progress,
        "stage": job.stage,
        "error": job.error,
        "message": job.message,
        "can_retry": job_can_retry(job),
        "finished": job.is_finished,
        "clip_id": job.clip_id,
        "created_at": job.created_at.isoformat(),
        "started_at": job.started_at.isoformat() if job.started_at else None,
        "finished_at": job.finished_at.isoformat() if job.finished_at else None,
        "url": f"/jobs/{job.pk}/",
    }
