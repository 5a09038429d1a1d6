"""What the analysis stages store between jobs: a long recording's tracking run and its chunks."""

from __future__ import annotations

from django.db import models


class TrackingRun(models.Model):
    """A study's tracking split into time chunks that workers track in parallel.

    ``table`` holds every clip's detections as one columnar file (read once from the detections
    files), ``fingerprint`` what the trajectories will depend on. Each chunk job adds a
    :class:`TrackingChunk`; the last one in stitches them into the study's trajectories, and
    the run (with its files) is deleted.
    """

    study = models.ForeignKey("video_ingest.Study", on_delete=models.CASCADE, related_name="tracking_runs")
    fingerprint = models.CharField(max_length=64)
    table = models.FileField(max_length=500)
    chunk_count = models.PositiveIntegerField()
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        constraints = [models.UniqueConstraint(fields=["study", "fingerprint"], name="tracking_run_unique")]

    def __str__(self) -> str:
        return f"tracking of study {self.study_id} in {self.chunk_count} chunks"


class TrackingChunk(models.Model):
    """One chunk's trajectories (chunk-local track ids) and the cameras of each track."""

    run = models.ForeignKey(TrackingRun, on_delete=models.CASCADE, related_name="chunks")
    index = models.PositiveIntegerField()
    file = models.FileField(max_length=500)

    class Meta:
        ordering = ["run", "index"]
        constraints = [models.UniqueConstraint(fields=["run", "index"], name="tracking_chunk_unique")]

    def __str__(self) -> str:
        return f"chunk {self.index} of {self.run}"
