"""The one page action of the worker side: start a study's analysis."""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.http import HttpRequest
from django.http.response import HttpResponseBase
from django.shortcuts import redirect
from django.views.decorators.http import require_POST

from accounts.selectors import signed_in_user
from video_ingest.selectors import study_get
from worker.analysis import analysis_start


@require_POST
def study_analyse(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """Start the analysis: detection of every clip, fusion and tracking, then conflicts."""
    study = study_get(user=request.user, study_id=study_id)
    try:
        job = analysis_start(study=study, user=signed_in_user(request))
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
    else:
        messages.success(request, f"Analysis started (job {job.pk}); each stage's progress is shown below.")
    return redirect("study-detail", study_id=study.pk)
