"""Reads of studies, clips and uploads, scoped to the user's teams (outsiders get 404)."""

from __future__ import annotations

import math
import uuid

from django.contrib.auth.models import AnonymousUser, User
from django.db.models import QuerySet
from django.shortcuts import get_object_or_404

from calibration.selectors import sites_visible_to
from video_ingest.models import Clip, Study, Upload

Viewer = User | AnonymousUser


def studies_visible_to(*, user: Viewer) -> QuerySet[Study]:
    return Study.objects.filter(site__in=sites_visible_to(user=user)).select_related("site")


def study_get(*, user: Viewer, study_id: int) -> Study:
    return get_object_or_404(studies_visible_to(user=user), pk=study_id)


def clip_get(*, user: Viewer, clip_id: int) -> Clip:
    return get_object_or_404(
        Clip.objects.filter(study__in=studies_visible_to(user=user)).select_related("camera", "study"),
        pk=clip_id,
    )


def clips_of(*, study: Study) -> QuerySet[Clip]:
    return study.clips.select_related("camera").order_by("camera__name", "start_offset_s", "id")


def upload_get(*, user: Viewer, upload_id: uuid.UUID) -> Upload:
    """An upload is private to the person sending it."""
    return get_object_or_404(
        Upload.objects.filter(study__in=studies_visible_to(user=user), created_by_id=user.pk).select_related(
            "study", "camera"
        ),
        pk=upload_id,
    )


def _finite(value: float | None) -> float | None:
    """JSON has no NaN or Infinity (json.dumps would write invalid JSON): a non-finite value is null."""
    return value if value is None or math.isfinite(value) else None


def clip_as_dict(clip: Clip) -> dict[str, object]:
    return {
        "id": clip.pk,
        "camera": clip.camera.name,
        "name": clip.original_name,
        "status": clip.status,
        "fps": _finite(clip.fps),
        "frame_count": clip.frame_count,
        "width": clip.width,
        "height": clip.height,
        "duration_s": _finite(clip.duration_s),
        "start_offset_s": _finite(clip.start_offset_s),
        "clock_drift_s_per_h": _finite(clip.clock_drift_s_per_h),
        "size_bytes": clip.size_bytes,
        "sha256": clip.sha256,
    }
