"""Pages for sites: the list of sites and a site's plan image. Thin: parse, call a service or selector, render.

The site page itself (cameras and studies) is in :mod:`video_ingest.views`, the app above this one.
"""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.http import Http404, HttpRequest
from django.http.response import HttpResponseBase
from django.shortcuts import redirect, render

from accounts.selectors import signed_in_user, teams_of
from calibration.forms import SiteForm, SiteImportForm
from calibration.plan_serving import plan_response
from calibration.selectors import site_get, site_list
from calibration.services import site_create
from config.form_errors import attach_errors


def home(request: HttpRequest) -> HttpResponseBase:
    """The sites list, and the forms that create a site or import one (for the chosen team)."""
    teams = list(teams_of(user=request.user))
    form = SiteForm(request.POST or None, request.FILES or None, teams=teams)
    if request.method == "POST" and form.is_valid():
        team = form.team()
        if team is None:
            form.add_error(None, "You are not in a team yet; ask an administrator to add you.")
        else:
            try:
                site = site_create(
                    team=team,
                    name=form.cleaned_data["name"],
                    description=form.cleaned_data["description"],
                    camera_names=form.camera_names(),
                    plan_image=form.cleaned_data.get("plan_image"),
                    created_by=signed_in_user(request),
                )
            except ValidationError as exc:
                attach_errors(form, exc)
            else:
                return redirect("site-detail", site_id=site.pk)
    return render(
        request,
        "calibration/home.html",
        {"sites": site_list(user=request.user), "form": form, "import_form": SiteImportForm(teams=teams)},
    )


def site_plan_image(request: HttpRequest, site_id: int) -> HttpResponseBase:
    """The plan image: with ``?v=`` its display copy, cached for a year; else the original (see plan_serving)."""
    site = site_get(user=request.user, site_id=site_id)
    if not site.plan_image:
        raise Http404("This site has no plan image.")
    return plan_response(request, site)
