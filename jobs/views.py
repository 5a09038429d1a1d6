"""Job pages and their JSON twins, polled by static/js/jobs.js for live progress."""

from __future__ import annotations

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.http import HttpRequest, JsonResponse
from django.http.response import HttpResponseBase
from django.shortcuts import redirect, render
from django.utils.http import url_has_allowed_host_and_scheme
from django.views.decorators.http import require_GET, require_POST

from jobs.progress import live_progress
from jobs.selectors import job_as_dict, job_get, jobs_visible_to
from jobs.services import job_retry


def job_list(request: HttpRequest) -> HttpResponseBase:
    return render(
        request, "jobs/job_list.html", {"jobs": live_progress(list(jobs_visible_to(user=request.user)[:200]))}
    )


def job_detail(request: HttpRequest, job_id: int) -> HttpResponseBase:
    job = job_get(user=request.user, job_id=job_id)
    return render(request, "jobs/job_detail.html", {"job": job, "single_job": live_progress([job])})


@require_POST
def job_retry_view(request: HttpRequest, job_id: int) -> HttpResponseBase:
    job = job_get(user=request.user, job_id=job_id)
    wants_json = request.path.startswith("/api/")
    try:
        job = job_retry(job=job)
    except ValidationError as exc:
        if wants_json:
            return JsonResponse({"error": " ".join(exc.messages)}, status=409)
        messages.error(request, " ".join(exc.messages))
        return redirect("job-detail", job_id=job.pk)
    if wants_json:
        return JsonResponse(job_as_dict(job))
    messages.info(request, f"Job {job.pk} is queued again.")
    back = request.POST.get("next", "")
    if not url_has_allowed_host_and_scheme(back, allowed_hosts={request.get_host()}):
        back = f"/jobs/{job.pk}/"
    return redirect(back)


@require_GET
def job_api(request: HttpRequest, job_id: int) -> JsonResponse:
    return JsonResponse(job_as_dict(job_get(user=request.user, job_id=job_id)))
