"""One action from clips to conflicts: the analysis job and the stages it runs.

Detection runs for every clip (every chunk of a long clip) in parallel (a Celery ``group``), then
fusion and tracking, then the safety measures, then the footage checks (issue 20: moved cameras and unusable
minutes of each clip, from its frames and stored detections — never a model run; the conflicts inside periods no
camera sees usably go to "needs a look"), then the video evidence of the most severe conflicts. The fan-in is kept
in the Job rows rather than a Celery chord (which needs a result backend, and loses its count
when a worker is killed): when a stage's job ends, ``analysis_advance`` looks at its siblings
and queues the next stage. A failed stage stops the analysis with its message; retrying the
analysis retries that stage and carries the analysis on from there. Before any of it,
``video_ingest.preflight`` checks the clips, offsets and calibrations, and a missing one refuses the
analysis with no job created.
Each stage re-uses its output when its inputs have not changed (fingerprints), so running the
analysis again after a calibration change re-runs tracking and conflicts but not the models.
"""

from __future__ import annotations

from celery import group
from django.conf import settings
from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils import timezone

from config.celery import app as celery_app
from jobs.models import Job
from jobs.progress import stages_progress
from jobs.services import TASK_FOR_KIND, job_create, job_enqueue, job_task_id_assign
from video_ingest.models import Clip, Study
from video_ingest.preflight import analysis_preflight
from worker.chunks import chunk_ranges


@transaction.atomic
def analysis_start(*, study: Study, user: User | None, queue: str = "celery") -> Job:
    """Queue the study's analysis; refuses while clips are still validating or one is running.

    Every stage's job goes to the Celery ``queue`` (e.g. a lane of workers kept for urgent studies).
    """
    # Everything the stages need is checked before any work starts, with the study page's own words: a
    # camera without calibration is refused now, not after minutes of detection (issue 17).
    Study.objects.select_for_update().filter(pk=study.pk).first()  # two presses at once: one analysis
    preflight = analysis_preflight(study=study)
    if not preflight.ok:
        raise ValidationError(preflight.messages())
    clips = list(Clip.objects.filter(study=study).select_related("camera"))
    parent = job_create(
        kind=Job.Kind.ANALYZE_STUDY, site=study.site, study=study, subject=str(study), created_by=user, queue=queue
    )
    Job.objects.filter(pk=parent.pk).update(state=Job.State.RUNNING, started_at=timezone.now(), stage="Detection")
    children = []
    for clip in clips:
        chunks = chunk_ranges(int(clip.frame_count or 0), study.detection_stride, settings.DETECTION_CHUNK_FRAMES)
        subject = f"{clip.camera.name}: {clip.original_name}"
        if len(chunks) <= 1:  # one job for the whole clip
            children.append(
                job_create(
                    kind=Job.Kind.DETECT_CLIP,
                    site=study.site,
                    study=study,
                    clip=clip,
                    created_by=user,
                    subject=subject,
                    queue=queue,
                    parent=parent,
                )
            )
            continue
        for start, end in chunks:
            children.append(
                job_create(
                    kind=Job.Kind.DETECT_CLIP,
                    site=study.site,
                    study=study,
                    clip=clip,
                    created_by=user,
                    subject=f"{subject}, frames {start}–{end - 1}",
                    queue=queue,
                    parent=parent,
                    frame_start=start,
                    frame_end=end,
                )
            )
    signatures = []
    for child in children:
        job_task_id_assign(job=child)
        signatures.append(
            celery_app.signature(TASK_FOR_KIND[Job.Kind.DETECT_CLIP], args=[child.pk], queue=child.queue).set(
                task_id=child.celery_task_id
            )
        )
    transaction.on_commit(lambda: group(signatures).apply_async())
    parent.refresh_from_db()
    return parent


def _next_stage(parent: Job, kind: str, subject: str) -> None:
    child = job_create(
        kind=kind,
        site=parent.site,
        study=parent.study,
        subject=subject,
        created_by=parent.created_by,
        queue=parent.queue,
        parent=parent,
    )
    job_enqueue(job=child)


def analysis_advance(*, parent_id: int) -> None:
    """Called when one of the analysis's stage jobs ends: queue the next stage, or finish."""
    with transaction.atomic():
        parent = (
            Job.objects.select_for_update(of=("self",)).select_related("study", "site").filter(pk=parent_id).first()
        )
        if parent is None or parent.state == Job.State.SUCCEEDED:
            return
        children = list(parent.children.all())
        by_kind: dict[str, list[Job]] = {}
        for child in children:
            by_kind.setdefault(child.kind, []).append(child)
        progress = stages_progress(children)
        failed = [c for c in children if c.state in (Job.State.FAILED, Job.State.REJECTED)]
        fields: dict[str, object] = {"progress": int(progress), "heartbeat_at": timezone.now()}
        if failed:
            first = failed[0]
            fields.update(
                state=Job.State.FAILED,
                finished_at=timezone.now(),
                stage=f"Stopped at {first.get_kind_display()}",
                # The Retry button is on this analysis's row (a rejected stage has none of its own): it runs the
                # stopped stage again and the analysis goes on from there.
                error=f"{first.get_kind_display()} of {first.subject} {first.state}: {first.error} "
                "Fix the cause, then press Retry on this analysis; it runs that stage again and goes on.",
            )
            Job.objects.filter(pk=parent.pk).update(**fields)
            return
        fields.update(state=Job.State.RUNNING, error="", finished_at=None)
        detect = by_kind.get(Job.Kind.DETECT_CLIP, [])
        track = by_kind.get(Job.Kind.TRACK_STUDY, [])
        conflicts = by_kind.get(Job.Kind.CONFLICTS_STUDY, [])
        footage = by_kind.get(Job.Kind.FOOTAGE_CHECK, [])
        evidence = by_kind.get(Job.Kind.EVIDENCE_STUDY, [])
        if detect and all(c.state == Job.State.SUCCEEDED for c in detect) and not track:
            _next_stage(parent, Job.Kind.TRACK_STUDY, f"{parent.study}: fusion and tracking")
            fields["stage"] = "Fusion and tracking"
        elif (
            track
            and track[-1].state == Job.State.SUCCEEDED
            and not conflicts
            and all(c.state == Job.State.SUCCEEDED for c in by_kind.get(Job.Kind.TRACK_CHUNK, []))
        ):  # a long recording's tracking chunks (queued by the tracking job) must all be in
            _next_stage(parent, Job.Kind.CONFLICTS_STUDY, f"{parent.study}: safety measures")
            fields["stage"] = "Safety measures"
        elif conflicts and conflicts[-1].state == Job.State.SUCCEEDED and not footage:
            # After the conflicts, so their rows exist to be marked; before the evidence, so it ranks the marked
            # ones with the needs-a-look flags, after the table's conflicts.
            _next_stage(parent, Job.Kind.FOOTAGE_CHECK, f"{parent.study}: footage checks")
            fields["stage"] = "Footage checks"
        elif footage and footage[-1].state == Job.State.SUCCEEDED and not evidence:
            _next_stage(parent, Job.Kind.EVIDENCE_STUDY, f"{parent.study}: video evidence")
            fields["stage"] = "Video evidence"
        elif evidence and evidence[-1].state == Job.State.SUCCEEDED:
            fields.update(state=Job.State.SUCCEEDED, progress=100, stage="Done", finished_at=timezone.now())
        Job.objects.filter(pk=parent.pk).update(**fields)


def advance_parent_of(*, job: Job, **_kwargs: object) -> None:
    """``jobs.signals.job_finished`` receiver: a stage job of an analysis ended, so the analysis moves on."""
    if job.parent_id is not None:
        analysis_advance(parent_id=job.parent_id)
