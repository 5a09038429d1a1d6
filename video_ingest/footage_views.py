"""The footage checks' two page actions: check a study's clips, carry a moved camera's calibration over."""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.http import HttpRequest
from django.http.response import HttpResponseBase
from django.shortcuts import redirect
from django.urls import reverse
from django.views.decorators.http import require_POST

from video_ingest.footage import calibration_carry_over
from video_ingest.footage_jobs import footage_check_start
from video_ingest.selectors import clip_get, study_get


def _back(study_id: int) -> HttpResponseBase:
    return redirect(reverse("study-detail", args=[study_id]) + "#footage-card")


@require_POST
def study_footage_check(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """Queue a footage-check job for every clip whose result is missing or stale (its bar is in the Jobs card)."""
    study = study_get(user=request.user, study_id=study_id)
    job = footage_check_start(study=study, user=request.user if request.user.is_authenticated else None)
    if job is not None:
        messages.success(request, f"Checking the footage (job #{job.pk}); its progress is in the Jobs card.")
    else:
        messages.info(request, "Every clip's footage check is up to date.")
    return _back(study.pk)


@require_POST
def clip_carry_over(request: HttpRequest, clip_id: int) -> HttpResponseBase:
    """Make the moved camera's carried-over calibration and move the clip (and its likes) onto it."""
    clip = clip_get(user=request.user, clip_id=clip_id)
    try:
        camera = calibration_carry_over(clip=clip)
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
    else:
        messages.success(
            request,
            f"Calibration carried over: {camera.name} has {len(camera.point_pairs)} point pairs re-fitted "
            f"(error {camera.homography_rms_m or 0:.3f} m); {clip.original_name} is now its clip. Check it in the "
            "workbench, then analyse again.",
        )
    return _back(clip.study_id)
