"""Job lifecycle: create, queue (after commit), start, report progress, finish, retry."""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import timedelta

from django.conf import settings
from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.db import models, transaction
from django.utils import timezone

from calibration.models import Site
from config.celery import app as celery_app
from jobs.models import Job

#: Celery task name for each job kind (names, not imports, so apps don't import each other's tasks).
TASK_FOR_KIND = {
    Job.Kind.VALIDATE_CLIP: "worker.validate_clip",
    Job.Kind.DETECT_CLIP: "worker.detect_clip",
    Job.Kind.TRACK_STUDY: "worker.track_study",
    Job.Kind.CONFLICTS_STUDY: "worker.conflicts_study",
    Job.Kind.EVIDENCE_STUDY: "worker.evidence_study",
    Job.Kind.TRACK_CHUNK: "worker.track_chunk",
    Job.Kind.FOOTAGE_CHECK: "worker.footage_check",
}


def stall_after() -> timedelta:
    """A running job whose worker has not reported for this long has lost its worker."""
    return timedelta(seconds=settings.JOB_STALL_SECONDS)


def job_create(
    *,
    kind: str,
    site: Site,
    subject: str,
    # Typed as rows, not as video_ingest's classes: that app sits above this one and is not imported here.
    study: models.Model | None = None,
    clip: models.Model | None = None,
    created_by: User | None = None,
    queue: str = "celery",
    parent: Job | None = None,
    frame_start: int | None = None,
    frame_end: int | None = None,
    chunk_index: int | None = None,
    conflict_key: str = "",
) -> Job:
    """A new queued job. ``parent``: the analysis it is a stage of; ``frame_start``/``frame_end``: the frames
    [start, end) of a detection chunk; ``chunk_index``: a tracking chunk's index; ``conflict_key``: the one
    conflict an evidence job renders."""
    return Job.objects.create(
        kind=kind,
        site=site,
        study_id=study.pk if study is not None else None,
        clip_id=clip.pk if clip is not None else None,
        subject=subject,
        created_by=created_by,
        queue=queue,
        parent=parent,
        frame_start=frame_start,
        frame_end=frame_end,
        chunk_index=chunk_index,
        conflict_key=conflict_key,
    )


def job_enqueue(*, job: Job) -> Job:
    """Give the job a task id now and send it to the broker once the transaction commits.

    Sending after commit means a worker never picks up a job whose rows it cannot see yet.
    """
    task_id = job_task_id_assign(job=job)
    task_name = TASK_FOR_KIND[Job.Kind(job.kind)]
    job_id = job.pk
    queue = job.queue
    transaction.on_commit(lambda: celery_app.send_task(task_name, args=[job_id], task_id=task_id, queue=queue))
    return job


def job_task_id_assign(*, job: Job) -> str:
    """Mark the job queued under a new Celery task id (the caller sends the task)."""
    task_id = uuid.uuid4().hex
    Job.objects.filter(pk=job.pk).update(celery_task_id=task_id, state=Job.State.QUEUED)
    job.celery_task_id, job.state = task_id, Job.State.QUEUED
    return task_id


def jobs_recover_stalled() -> list[int]:
    """Queue again every running job whose worker stopped reporting; fail those out of attempts.

    This is what makes workers safe to kill on every broker: the embedded filesystem broker
    forgets a task once a worker has taken it, and Redis gives it back only after its
    visibility timeout. A recovered job that is also redelivered by the broker runs once: the
    second delivery finds it running (or finished) and does nothing.
    """
    cutoff = timezone.now() - stall_after()
    recovered = []
    stale = (
        Job.objects.filter(state=Job.State.RUNNING, heartbeat_at__lt=cutoff)
        .exclude(kind=Job.Kind.ANALYZE_STUDY)  # bookkeeping only: no worker runs it
        .values_list("pk", flat=True)
    )
    for job_id in list(stale):
        with transaction.atomic():
            job = Job.objects.select_for_update().get(pk=job_id)
            if job.state != Job.State.RUNNING or not job_is_stalled(job):
                continue  # its worker came back, or another recoverer was first
            if job.attempts >= settings.JOB_MAX_ATTEMPTS:
                job_finish(
                    job_id=job.pk,
                    state=Job.State.FAILED,
                    error=f"The worker stopped {job.attempts} times while running this job (killed or out of "
                    "memory). Press Retry to try again; if it keeps failing, tell your administrator.",
                )
                continue
            Job.objects.filter(pk=job.pk).update(
                state=Job.State.QUEUED, stage=f"Queued again after its worker stopped (attempt {job.attempts + 1})"
            )
            job.refresh_from_db()
            job_enqueue(job=job)
            recovered.append(job.pk)
    return recovered


def job_is_stalled(job: Job, *, now: object | None = None) -> bool:
    if job.state != Job.State.RUNNING:
        return False
    last = job.heartbeat_at or job.started_at
    current = now or timezone.now()
    return last is None or current - last > stall_after()  # type: ignore[operator]


def job_can_retry(job: Job) -> bool:
    return job.state == Job.State.FAILED or job_is_stalled(job)


@transaction.atomic
def job_retry(*, job: Job) -> Job:
    job = Job.objects.select_for_update().get(pk=job.pk)
    if job.kind == Job.Kind.ANALYZE_STUDY and job.state == Job.State.FAILED:
        # An analysis is retried by retrying its stages that failed; it goes on from there.
        for child in job.children.filter(state__in=[Job.State.FAILED, Job.State.REJECTED]):
            Job.objects.filter(pk=child.pk).update(state=Job.State.FAILED)  # a rejected input may be fixed now
            child.refresh_from_db()
            job_retry(job=child)
        Job.objects.filter(pk=job.pk).update(state=Job.State.RUNNING, error="", finished_at=None)
        job.refresh_from_db()
        return job
    if not job_can_retry(job):
        raise ValidationError(f"Job {job.pk} is {job.state}; only failed or stalled jobs can be retried.")
    Job.objects.filter(pk=job.pk).update(
        state=Job.State.QUEUED, progress=0, stage="Waiting for a worker", error="", finished_at=None
    )
    job.refresh_from_db()
    return job_enqueue(job=job)


def job_start(*, job_id: int) -> Job | None:
    """Mark the job running. Returns None when there is nothing to do (finished, or gone)."""
    now = timezone.now()
    with transaction.atomic():
        job = Job.objects.select_for_update().filter(pk=job_id).first()
        if job is None or job.is_finished:
            return None
        if job.state == Job.State.RUNNING and not job_is_stalled(job, now=now):
            return None  # another worker is on it and still reporting
        job.state = Job.State.RUNNING
        job.attempts += 1
        job.stage = "Starting"
        job.started_at = job.heartbeat_at = now
        job.progress = 0
        job.error = ""
        job.save(update_fields=["state", "attempts", "stage", "started_at", "heartbeat_at", "progress", "error"])
    return job


def fit_stage(text: str) -> str:
    """``text`` cut to what ``Job.stage`` holds, with an ellipsis (a stage's message can list warnings; PostgreSQL
    refuses a longer value where SQLite would store it)."""
    limit = Job._meta.get_field("stage").max_length or len(text)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def job_finish(*, job_id: int, state: str, error: str = "", stage: str = "") -> None:
    fields: dict[str, object] = {"state": state, "error": error, "finished_at": timezone.now()}
    if state == Job.State.SUCCEEDED:
        fields.update(progress=100, stage=fit_stage(stage or "Done"))
    elif stage:
        fields["stage"] = fit_stage(stage)
    Job.objects.filter(pk=job_id).update(**fields)


@dataclass
class ProgressReporter:
    """Writes a job's progress to the database, at most every ``min_interval_s`` seconds.

    ``stages`` splits 0–100 % between named stages: ``report("Checksum", 0.5)`` with
    stages ``{"Checksum": (0, 40), ...}`` writes 20 %.
    """

    job_id: int
    stages: dict[str, tuple[int, int]]
    min_interval_s: float = 0.5
    _last_write: float = float("-inf")
    _last_percent: int = -1

    def __call__(self, stage: str, fraction: float) -> None:
        low, high = self.stages[stage]
        percent = int(low + (high - low) * min(max(fraction, 0.0), 1.0))
        now = time.monotonic()
        if percent == self._last_percent or (now - self._last_write < self.min_interval_s and fraction < 1.0):
            return
        self._last_write, self._last_percent = now, percent
        Job.objects.filter(pk=self.job_id).update(progress=percent, stage=stage, heartbeat_at=timezone.now())

    def stage(self, stage: str) -> Callable[[float], None]:
        """A one-argument callback for code that only knows fractions."""
        return lambda fraction: self(stage, fraction)
