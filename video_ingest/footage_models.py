"""The footage checks' results: one row per clip (issue 20: moved cameras, image quality over time).

Imported by ``video_ingest.models`` so Django registers it with the app.
"""

from __future__ import annotations

from django.db import models


class ClipCheck(models.Model):
    """The last footage check of one clip: did its camera move since the calibration, and which of its windows
    are usable (``video_ingest.footage``). ``fingerprint`` hashes what the result depends on (the clip's checksum,
    the camera's calibration and calibration frame, the clip's detections, the checks' version): a check with
    the same fingerprint is not run again, and the page says when the result is stale."""

    class State(models.TextChoices):
        QUEUED = "queued", "Queued"
        RUNNING = "running", "Running"
        DONE = "done", "Done"
        FAILED = "failed", "Failed"

    clip = models.OneToOneField("video_ingest.Clip", on_delete=models.CASCADE, related_name="footage_check")
    state = models.CharField(max_length=10, choices=State.choices, default=State.QUEUED)
    fingerprint = models.CharField(max_length=64, blank=True)
    error = models.TextField(blank=True)
    # What the frames were compared with: "clip <id> frame <n>" of the camera's calibration frame.
    reference = models.CharField(max_length=300, blank=True)
    # core.perception.camera_motion.MotionReport.as_dict() and core.perception.image_quality.QualityReport.as_dict().
    motion = models.JSONField(null=True, blank=True)
    quality = models.JSONField(null=True, blank=True)
    moved = models.BooleanField(default=False)
    usable_s = models.FloatField(null=True, blank=True)
    duration_s = models.FloatField(null=True, blank=True)
    seconds = models.FloatField(null=True, blank=True, help_text="wall-clock time the checks took")
    started_at = models.DateTimeField(null=True, blank=True)
    updated_at = models.DateTimeField(auto_now=True)

    def __str__(self) -> str:
        return f"footage check of clip {self.clip_id}: {self.state}"
