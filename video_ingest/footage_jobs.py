"""The footage checks as a job (``Job.Kind.FOOTAGE_CHECK``): queued by the study page's button or as a stage of
every analysis (``worker.analysis``, after the safety measures), run by the worker (task ``worker.footage_check``,
which then marks the conflicts found in excluded periods: ``conflicts.footage_marks``).

Like every job it has a progress bar (per clip, and within a clip per frame measured and per sample compared), a
heartbeat, recovery when its worker is killed and a Retry. It checks the clips whose result is missing, failed or
stale when it *runs*, not when it is queued: a retry after a killed worker goes on with the clips not done yet, and
each clip's row is written once, complete (``video_ingest.footage.footage_check_clip``).
"""

from __future__ import annotations

from typing import Any

from django.contrib.auth.models import User
from django.db import transaction

from jobs.models import Job
from jobs.runner import JobOutcome
from jobs.services import job_create, job_enqueue, job_is_stalled
from video_ingest.footage import footage_check_clip, last_footage_job, stale_clips
from video_ingest.footage_models import ClipCheck
from video_ingest.models import Clip, Study

SUBJECT = "{study}: footage checks"


@transaction.atomic
def footage_check_start(*, study: Study, user: User | None, queue: str = "celery") -> Job | None:
    """Queue a footage-check job (on the Celery ``queue``) for the study's stale clips; None when every result is
    up to date. A job of the study still queued or running (and reporting) is returned as it is, not queued
    twice."""
    Study.objects.select_for_update().filter(pk=study.pk).first()  # two presses at once: one job
    last = last_footage_job(study)
    if last is not None and not last.is_finished and not job_is_stalled(last):
        return last
    if not stale_clips(study):
        return None
    job = job_create(
        kind=Job.Kind.FOOTAGE_CHECK,
        site=study.site,
        study=study,
        subject=SUBJECT.format(study=study),
        created_by=user,
        queue=queue,
    )
    return job_enqueue(job=job)


def _clip_stage(clip: Clip, k: int, n: int) -> str:
    return f"Checking {clip.camera.name}: {clip.original_name[:120]} ({k} of {n})"


def study_footage_check(*, job: Job, make_reporter: Any) -> JobOutcome:
    """The job's service (``jobs.runner.run_job``): check every stale clip of the job's study, the bar split
    evenly between them."""
    assert job.study_id is not None, "a footage-check job names its study"
    study = Study.objects.get(pk=job.study_id)
    clips = stale_clips(study)
    if not clips:
        return JobOutcome(Job.State.SUCCEEDED, stage="Every clip's footage check was up to date")
    n = len(clips)
    stages = {_clip_stage(c, k + 1, n): (round(100 * k / n), round(100 * (k + 1) / n)) for k, c in enumerate(clips)}
    report = make_reporter(stages)
    for k, clip in enumerate(clips):
        stage = _clip_stage(clip, k + 1, n)
        report(stage, 0.0)
        footage_check_clip(clip=clip, progress=report.stage(stage))
    return JobOutcome(Job.State.SUCCEEDED, stage=outcome_words(clips))


def outcome_words(clips: list[Clip]) -> str:
    """What the finished job says: "Checked 2 clips: 1 moved since its calibration, 1 failed (…)"."""
    checks = list(ClipCheck.objects.filter(clip__in=clips).select_related("clip"))
    moved = sum(c.state == ClipCheck.State.DONE and c.moved for c in checks)
    failed = [c for c in checks if c.state == ClipCheck.State.FAILED]
    lost = sum((c.duration_s or 0) - (c.usable_s or 0) for c in checks if c.state == ClipCheck.State.DONE)
    parts = [f"Checked {len(clips)} clip{'' if len(clips) == 1 else 's'}"]
    notes = []
    if moved:
        notes.append(f"{moved} moved since its calibration")
    if lost > 0:
        notes.append(f"{lost / 60:.1f} min of picture not usable")
    if failed:
        notes.append(f"{len(failed)} could not be checked ({failed[0].clip.original_name}: {failed[0].error})")
    return parts[0] + (": " + "; ".join(notes) if notes else "")
