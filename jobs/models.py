"""A Job is one unit of background work that a user waits for, with its progress and outcome.

The Job row, not Celery's result backend, is the record of truth: pages read it, tasks update it,
and a retry re-queues the same row.
"""

from __future__ import annotations

from django.conf import settings
from django.db import models


class Job(models.Model):
    class Kind(models.TextChoices):
        VALIDATE_CLIP = "validate_clip", "Clip validation"
        DETECT_CLIP = "detect_clip", "Detection (pedestrians and vehicles)"
        TRACK_STUDY = "track_study", "Fusion and tracking"
        CONFLICTS_STUDY = "conflicts_study", "Safety measures and conflicts"
        ANALYZE_STUDY = "analyze_study", "Analysis"
        EVIDENCE_STUDY = "evidence_study", "Video evidence"
        TRACK_CHUNK = "track_chunk", "Fusion and tracking of a time chunk"
        # Issue 20: did each clip's camera move, and which minutes of it are usable (video_ingest.footage).
        FOOTAGE_CHECK = "footage_check", "Footage checks"

    class State(models.TextChoices):
        QUEUED = "queued", "Queued"
        RUNNING = "running", "Running"
        SUCCEEDED = "succeeded", "Succeeded"
        # The input cannot be used (a corrupt clip, say); retrying would give the same answer.
        REJECTED = "rejected", "Rejected"
        # Something went wrong while running; a retry may complete it.
        FAILED = "failed", "Failed"

    FINISHED_STATES = (State.SUCCEEDED, State.REJECTED, State.FAILED)

    kind = models.CharField(max_length=32, choices=Kind.choices)
    state = models.CharField(max_length=10, choices=State.choices, default=State.QUEUED)
    progress = models.PositiveSmallIntegerField(default=0)  # percent, 0–100
    stage = models.CharField(max_length=200, blank=True)
    error = models.TextField(blank=True)
    subject = models.CharField(max_length=300, help_text="What the job works on, for people.")
    site = models.ForeignKey("calibration.Site", on_delete=models.CASCADE, related_name="jobs")
    study = models.ForeignKey(
        "video_ingest.Study", on_delete=models.CASCADE, null=True, blank=True, related_name="jobs"
    )
    # SET_NULL: a rejected clip is deleted, but its job stays to tell the user why.
    clip = models.ForeignKey("video_ingest.Clip", on_delete=models.SET_NULL, null=True, blank=True, related_name="jobs")
    # An analysis job is the parent of its stages' jobs (detection per clip, tracking, conflicts).
    parent = models.ForeignKey("self", on_delete=models.CASCADE, null=True, blank=True, related_name="children")
    # A video-evidence job for one conflict names it (its stable conflict_id, not the row, which
    # a re-analysis replaces); empty for the analysis's evidence stage (the study's first conflicts).
    conflict_key = models.CharField(max_length=100, blank=True)
    # A detection job of one chunk of a long clip: frames [frame_start, frame_end); null = the whole clip.
    frame_start = models.PositiveIntegerField(null=True, blank=True)
    frame_end = models.PositiveIntegerField(null=True, blank=True)
    # A tracking job of one time chunk of a long recording: its index in the run's chunks.
    chunk_index = models.PositiveIntegerField(null=True, blank=True)
    celery_task_id = models.CharField(max_length=64, blank=True)
    # The Celery queue the job's task goes to (and goes back to when it is recovered).
    queue = models.CharField(max_length=64, default="celery")
    attempts = models.PositiveSmallIntegerField(default=0)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)
    started_at = models.DateTimeField(null=True, blank=True)
    heartbeat_at = models.DateTimeField(null=True, blank=True)
    finished_at = models.DateTimeField(null=True, blank=True)

    class Meta:
        # The table keeps the name it had when the model lived in the worker app (migration jobs 0001).
        db_table = "worker_job"
        ordering = ["-created_at", "-id"]
        indexes = [models.Index(fields=["study", "-created_at"])]

    def __str__(self) -> str:
        return f"{self.get_kind_display()} of {self.subject}: {self.state}"

    @property
    def is_finished(self) -> bool:
        return self.state in self.FINISHED_STATES

    @property
    def message(self) -> str:
        """What the job has to tell: its error, or once finished what it did (its last stage's words, which
        carry a stage's warnings); "" for a plain "Done"."""
        if self.error:
            return self.error
        if self.is_finished and self.stage not in ("", "Done"):
            return self.stage
        return ""
