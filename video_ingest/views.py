"""Pages for studies and clips. Thin: parse, call a service or selector, render."""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.http import FileResponse, Http404, HttpRequest, HttpResponse
from django.http.response import HttpResponseBase
from django.shortcuts import redirect, render
from django.views.decorators.http import require_POST

from accounts.selectors import signed_in_user
from calibration.checklist import site_checklists
from calibration.forms import CameraForm
from calibration.models import Site
from calibration.plan_view import plan_view
from calibration.selectors import site_get
from calibration.services import camera_create
from config.form_errors import attach_errors
from jobs.models import Job
from jobs.progress import live_progress
from video_ingest.forms import ClipDriftForm, StudyForm
from video_ingest.inputs import clean_display_name
from video_ingest.models import Study
from video_ingest.preflight import analysis_preflight
from video_ingest.selectors import clip_get, clips_of, study_get
from video_ingest.services import clip_delete, study_create


def site_page(
    request: HttpRequest,
    site: Site,
    *,
    camera_form: CameraForm | None = None,
    study_form: StudyForm | None = None,
    status: int = 200,
) -> HttpResponse:
    """The site page, with the forms given (bound, showing their errors) or empty ones."""
    return render(
        request,
        "calibration/site_detail.html",
        {
            "site": site,
            "cameras": site.cameras.all(),
            "checklists": site_checklists(site=site),  # one per camera, in the camera table too
            "view": plan_view(site),  # how the plan is turned on the page, and where north is
            "studies": site.studies.all(),
            "camera_form": camera_form or CameraForm(),
            "study_form": study_form or StudyForm(),
        },
        status=status,
    )


def site_detail(request: HttpRequest, site_id: int) -> HttpResponseBase:
    return site_page(request, site_get(user=request.user, site_id=site_id))


@require_POST
def camera_add(request: HttpRequest, site_id: int) -> HttpResponseBase:
    site = site_get(user=request.user, site_id=site_id)
    form = CameraForm(request.POST)
    if form.is_valid():
        try:
            camera_create(site=site, name=form.cleaned_data["name"], lens=form.cleaned_data["lens"])
        except ValidationError as exc:
            attach_errors(form, exc)
    if form.errors:
        return site_page(request, site, camera_form=form, status=400)
    return redirect("site-detail", site_id=site.pk)


@require_POST
def study_add(request: HttpRequest, site_id: int) -> HttpResponseBase:
    site = site_get(user=request.user, site_id=site_id)
    form = StudyForm(request.POST)
    if form.is_valid():
        try:
            study = study_create(site=site, created_by=signed_in_user(request), **form.cleaned_data)
        except ValidationError as exc:
            attach_errors(form, exc)
        else:
            return redirect("study-detail", study_id=study.pk)
    return site_page(request, site, study_form=form, status=400)


def study_page(
    request: HttpRequest, study: Study, *, drift_form: ClipDriftForm | None = None, status: int = 200
) -> HttpResponse:
    """The study page, with the typed-drift form given (bound, showing its errors and what was typed) or an empty
    one."""
    return render(
        request,
        "video_ingest/study_detail.html",
        {
            "study": study,
            "site": study.site,
            "cameras": study.site.cameras.all(),
            "camera_choices": [{"id": camera.pk, "name": camera.name} for camera in study.site.cameras.all()],
            "clips": clips_of(study=study),
            "jobs": live_progress(list(Job.objects.filter(study=study)[:50])),
            # The Analyse button is enabled only when the analysis would start (the same check refuses it).
            "preflight": analysis_preflight(study=study),
            "drift_form": drift_form or ClipDriftForm(study=study),
        },
        status=status,
    )


def study_detail(request: HttpRequest, study_id: int) -> HttpResponseBase:
    return study_page(request, study_get(user=request.user, study_id=study_id))


def clip_thumbnail(request: HttpRequest, clip_id: int) -> HttpResponseBase:
    clip = clip_get(user=request.user, clip_id=clip_id)
    if not clip.thumbnail:
        raise Http404("This clip has no thumbnail yet.")
    return FileResponse(clip.thumbnail.open("rb"), content_type="image/jpeg")


def clip_file(request: HttpRequest, clip_id: int) -> HttpResponseBase:
    clip = clip_get(user=request.user, clip_id=clip_id)
    # FileResponse builds the header with django.utils.http.content_disposition_header (RFC 6266
    # quoting); the name is cleaned again for clips stored before names were cleaned on the way in.
    return FileResponse(clip.file.open("rb"), as_attachment=True, filename=clean_display_name(clip.original_name))


@require_POST
def clip_remove(request: HttpRequest, clip_id: int) -> HttpResponseBase:
    clip = clip_get(user=request.user, clip_id=clip_id)
    study_id = clip.study_id
    clip_delete(clip=clip)
    return redirect("study-detail", study_id=study_id)
