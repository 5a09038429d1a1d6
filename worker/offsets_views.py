"""The study page's one-click fix of the clock offsets: apply the estimate, then analyse again (from tracking on).

Here, on top of the layers, because it starts the analysis (``worker.analysis``); the estimate and the change
of the offsets are ``video_ingest.clock_offsets``'s."""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.db import transaction
from django.http import HttpRequest
from django.http.response import HttpResponseBase
from django.shortcuts import redirect
from django.views.decorators.http import require_POST

from accounts.selectors import signed_in_user
from video_ingest.clock_offsets import study_offsets_apply
from video_ingest.selectors import study_get
from worker.analysis import analysis_start


@require_POST
def study_offsets_apply_view(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """Move the clips' offsets (and drifts) to the estimate and start the analysis again (it re-uses the
    detections)."""
    study = study_get(user=request.user, study_id=study_id)
    try:
        with transaction.atomic():
            applied = study_offsets_apply(study=study)
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
        return redirect("study-detail", study_id=study.pk)
    moved = "; ".join(f"{name} {change}" for name, change in sorted(applied.items()))
    try:
        job = analysis_start(study=study, user=signed_in_user(request))
    except ValidationError as exc:
        messages.warning(request, f"Offsets applied ({moved}); the analysis cannot start yet: {' '.join(exc.messages)}")
    else:
        messages.success(
            request, f"Offsets applied ({moved}); analysing again (job {job.pk}): the detections are re-used, "
            "fusion, tracking and the conflicts run again."
        )  # fmt: skip
    return redirect("study-detail", study_id=study.pk)
