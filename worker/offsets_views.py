"""The study page's clock fixes: apply the estimated offsets, or type a clip's drift, then analyse again (from
tracking on: the detections' fingerprint holds neither offset nor drift, the tracking's holds both).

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
from video_ingest.clock_offsets import clip_drift_set, study_offsets_apply
from video_ingest.forms import ClipDriftForm
from video_ingest.models import Study
from video_ingest.selectors import study_get
from video_ingest.views import study_page
from worker.analysis import analysis_start

#: What analysing again after a changed clock runs, in the message of both fixes.
AGAIN = "the detections are re-used, fusion, tracking and the conflicts run again."


def _analyse_again(request: HttpRequest, study: Study, done: str) -> None:
    """Start the study's analysis again after ``done`` (a sentence's start: "Offsets applied (...)"), with the
    message that says so, or why it cannot start yet."""
    try:
        job = analysis_start(study=study, user=signed_in_user(request))
    except ValidationError as exc:
        messages.warning(request, f"{done}; the analysis cannot start yet: {' '.join(exc.messages)}")
    else:
        messages.success(request, f"{done}; analysing again (job {job.pk}): {AGAIN}")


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
    _analyse_again(request, study, f"Offsets applied ({moved})")
    return redirect("study-detail", study_id=study.pk)


@require_POST
def study_drift_view(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """Store a clip's clock drift typed by hand and start the analysis again, as "Apply" does; a bad value shows the
    study page again with the form, what was typed and what is wrong with it (400; nothing stored)."""
    study = study_get(user=request.user, study_id=study_id)
    form = ClipDriftForm(request.POST, study=study)
    if not form.is_valid():
        return study_page(request, study, drift_form=form, status=400)
    clip, drift = form.cleaned_data["clip"], form.cleaned_data["drift_s_per_h"]
    try:
        before = clip_drift_set(study=study, clip=clip, drift_s_per_h=drift)  # atomic itself
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
        return redirect("study-detail", study_id=study.pk)
    name = f"{clip.camera.name}: {clip.original_name}"
    if before is None:
        messages.info(request, f"{name} already has a clock drift of {drift:+.3f} s/h: nothing changed.")
    else:
        _analyse_again(request, study, f"Clock drift of {name} set to {drift:+.3f} s/h (was {before:+.3f})")
    return redirect("study-detail", study_id=study.pk)
