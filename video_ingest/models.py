"""Studies (one recording session at a site), their synchronized clips, and each clip's stored detections."""

from __future__ import annotations

import math
import uuid

from django.conf import settings
from django.db import models

from calibration.models import Camera, Site
from core.clock import clip_span


class Study(models.Model):
    site = models.ForeignKey(Site, on_delete=models.CASCADE, related_name="studies")
    name = models.CharField(max_length=200)
    recorded_on = models.DateField(help_text="Date the recording started (local time at the site).")
    start_time = models.TimeField(help_text="Time of day the recording started (local time).")
    notes = models.TextField(blank=True)
    # Analysis settings (changing a later stage's setting re-runs only that stage and after).
    detection_stride = models.PositiveSmallIntegerField(
        default=1, help_text="Run the models on every n-th frame (1 = every frame)."
    )
    ttc_conflict_s = models.FloatField(default=1.5, help_text="TTC at or below this is a conflict (SSAM: 1.5 s).")
    ttc_serious_s = models.FloatField(default=1.0, help_text="TTC at or below this is serious (SSAM: 1.0 s).")
    pet_window_s = models.FloatField(default=5.0, help_text="PET at or below this is counted (SSAM: 5 s).")
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["-recorded_on", "-start_time", "name"]
        verbose_name_plural = "studies"

    def __str__(self) -> str:
        return f"{self.site.name}: {self.name}"


def clip_path(instance: Clip, filename: str) -> str:
    return f"studies/{instance.study_id}/clips/{uuid.uuid4().hex}/{filename}"


def thumbnail_path(instance: Clip, filename: str) -> str:
    return f"studies/{instance.study_id}/thumbnails/{filename}"


class Clip(models.Model):
    class Status(models.TextChoices):
        PENDING = "pending", "Waiting for validation"
        VALID = "valid", "Valid"

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="clips")
    # RESTRICT, not PROTECT: a camera with clips cannot be deleted alone, but deleting its site
    # (which deletes the site's studies and so their clips too) can.
    camera = models.ForeignKey(Camera, on_delete=models.RESTRICT, related_name="clips")
    file = models.FileField(upload_to=clip_path, max_length=500)
    original_name = models.CharField(max_length=300)
    size_bytes = models.BigIntegerField()
    # Seconds to add to the clip's own time to get the study's common clock.
    start_offset_s = models.FloatField(default=0.0)
    # Seconds the clip's clock loses per hour of recording, from its first frame: frame ``f`` is at
    # ``start_offset_s + f / fps * (1 + clock_drift_s_per_h / 3600)`` (core.fusion.stamps.stamp_times).
    clock_drift_s_per_h = models.FloatField(default=0.0)
    status = models.CharField(max_length=10, choices=Status.choices, default=Status.PENDING)
    # Measured by the validation job:
    fps = models.FloatField(null=True, blank=True)
    frame_count = models.PositiveIntegerField(null=True, blank=True)
    width = models.PositiveIntegerField(null=True, blank=True)
    height = models.PositiveIntegerField(null=True, blank=True)
    duration_s = models.FloatField(null=True, blank=True)
    codec = models.CharField(max_length=16, blank=True)
    sha256 = models.CharField(max_length=64, blank=True)
    thumbnail = models.FileField(upload_to=thumbnail_path, blank=True, max_length=500)
    uploaded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["camera__name", "start_offset_s", "id"]

    def __str__(self) -> str:
        return f"{self.camera.name}: {self.original_name}"

    @property
    def resolution(self) -> str:
        return f"{self.width}×{self.height}" if self.width and self.height else ""

    def study_span(self) -> tuple[float, float] | None:
        """``(start, end)`` of the clip on the study clock, seconds: its first frame's stamp and where a frame after
        its last would be, with its offset and clock drift (``core.clock.clip_span``, the one stamping function);
        None while its frame count or rate is unknown (not validated yet) or its offset is not finite."""
        if not self.fps or not self.frame_count or not math.isfinite(self.start_offset_s):
            return None
        return clip_span(
            int(self.frame_count), float(self.start_offset_s), float(self.fps), float(self.clock_drift_s_per_h)
        )


class Upload(models.Model):
    """A resumable chunked upload in progress. Bytes go to a part file until it is complete.

    ``fingerprint`` is the content fingerprint the client declared for the file at the start
    (``video_ingest.uploads.content_fingerprint``): only an upload of a file with the same
    fingerprint resumes this one, and the assembled file must have it before it becomes a clip.
    """

    class Status(models.TextChoices):
        RECEIVING = "receiving", "Receiving"
        COMPLETE = "complete", "Complete"

    id = models.UUIDField(primary_key=True, default=uuid.uuid4, editable=False)
    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="uploads")
    camera = models.ForeignKey(Camera, on_delete=models.CASCADE, related_name="+")
    filename = models.CharField(max_length=300)
    size_bytes = models.BigIntegerField()
    fingerprint = models.CharField(max_length=64, blank=True)
    received_bytes = models.BigIntegerField(default=0)
    start_offset_s = models.FloatField(default=0.0)
    status = models.CharField(max_length=10, choices=Status.choices, default=Status.RECEIVING)
    clip = models.OneToOneField(Clip, on_delete=models.SET_NULL, null=True, blank=True, related_name="+")
    created_by = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="+")
    created_at = models.DateTimeField(auto_now_add=True)
    updated_at = models.DateTimeField(auto_now=True)

    def __str__(self) -> str:
        return f"{self.filename} ({self.received_bytes}/{self.size_bytes} bytes)"


class DetectionsFile(models.Model):
    """The stored detections of one clip (design.md's detections file, JSON Lines).

    ``fingerprint`` hashes everything the detections depend on (the clip's checksum, the
    models' checksums, the stride, the regions of interest): a run with the same fingerprint
    re-uses the file instead of running the models again.
    """

    clip = models.OneToOneField(Clip, on_delete=models.CASCADE, related_name="detections")
    file = models.FileField(max_length=500)
    fingerprint = models.CharField(max_length=64)
    frame_count = models.PositiveIntegerField()
    object_count = models.PositiveIntegerField()
    seconds = models.FloatField(help_text="wall-clock time the models took")
    created_at = models.DateTimeField(auto_now=True)

    class Meta:
        db_table = "worker_detectionsfile"  # the name from when the model lived in the worker app

    def __str__(self) -> str:
        return f"detections of clip {self.clip_id}: {self.frame_count} frames, {self.object_count} objects"


class DetectionsChunk(models.Model):
    """The detections of frames ``[frame_start, frame_end)`` of a long clip, from one chunk's job.

    When every chunk of a clip with the same ``fingerprint`` is in, they are joined in frame
    order into the clip's :class:`DetectionsFile` and deleted.
    """

    clip = models.ForeignKey(Clip, on_delete=models.CASCADE, related_name="detection_chunks")
    frame_start = models.PositiveIntegerField()
    frame_end = models.PositiveIntegerField()
    file = models.FileField(max_length=500)
    fingerprint = models.CharField(max_length=64)
    frame_count = models.PositiveIntegerField()
    object_count = models.PositiveIntegerField()
    seconds = models.FloatField(help_text="wall-clock time the models took")
    created_at = models.DateTimeField(auto_now=True)

    class Meta:
        db_table = "worker_detectionschunk"  # the name from when the model lived in the worker app
        ordering = ["clip", "frame_start"]
        constraints = [
            models.UniqueConstraint(fields=["clip", "frame_start", "frame_end"], name="detections_chunk_unique")
        ]

    def __str__(self) -> str:
        return f"detections of clip {self.clip_id}, frames {self.frame_start}–{self.frame_end - 1}"


# The footage checks' results live in their own module; imported here so Django registers the model.
from video_ingest.footage_models import ClipCheck  # noqa: E402

__all__ = ["Clip", "ClipCheck", "DetectionsChunk", "DetectionsFile", "Study", "Upload"]
