"""The calibration workbench: one camera's frame beside the site's plan (pages and JSON API).

Thin: each view parses, calls a service in ``calibration.workbench_services`` or
``calibration.services``, and renders or answers JSON. Every lookup is team-scoped (404 outside).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from django.contrib import messages
from django.core.exceptions import RequestDataTooBig, ValidationError
from django.http import HttpRequest, HttpResponse, JsonResponse
from django.http.response import HttpResponseBase
from django.shortcuts import get_object_or_404, redirect, render
from django.utils.http import content_disposition_header, url_has_allowed_host_and_scheme
from django.views.decorators.http import require_GET, require_http_methods, require_POST

from accounts.selectors import signed_in_user, teams_of
from calibration import limits
from calibration import workbench_services as cams
from calibration.checklist import camera_checklist
from calibration.forms import CheckerboardForm, IntrinsicsFileForm, IntrinsicsValuesForm, PlanImageForm, SiteImportForm
from calibration.input_errors import as_validation_error
from calibration.models import Camera, Zone
from calibration.plan_view import plan_view
from calibration.selectors import camera_get, site_get, sites_visible_to
from calibration.services import (
    camera_model_of,
    site_export,
    site_import,
    site_plan_image_set,
    site_plan_rotation_set,
    site_plan_scale_set,
    zone_delete,
    zone_save,
)


def _json_body(request: HttpRequest) -> dict[str, Any]:
    """The request's JSON object (an empty body is ``{}``); a ``ValidationError`` for anything else: not
    JSON, not an object, nested too deep, a number that is not finite (:func:`calibration.limits.parse_json`)."""
    try:
        with as_validation_error():
            data = limits.parse_json(request.body)
    except RequestDataTooBig as exc:
        raise ValidationError("The body is too large.") from exc
    if not isinstance(data, dict):
        raise ValidationError("Send a JSON object {...}.")
    return data


def _problem(exc: ValidationError, status: int = 400) -> JsonResponse:
    return JsonResponse({"error": " ".join(exc.messages)}, status=status)


def _zones(site_id: int) -> list[dict[str, Any]]:
    return [
        {"id": z.pk, "name": z.name, "kind": z.kind, "polygon": z.polygon} for z in Zone.objects.filter(site_id=site_id)
    ]


def workbench(request: HttpRequest, camera_id: int) -> HttpResponseBase:
    camera = camera_get(user=request.user, camera_id=camera_id)
    site = camera.site
    has_clip = camera.clips.filter(status="valid").exists()
    fit = cams.camera_pairs_state(camera=camera)
    checklist = camera_checklist(camera=camera, fit=fit)
    view = plan_view(site)
    data = {
        "camera": {
            "id": camera.pk,
            "name": camera.name,
            "lens": camera.lens,
            "image_size": [camera.image_width, camera.image_height] if camera.image_width else None,
            "has_frame": has_clip,
            "rois": camera.rois,
            "has_intrinsics": camera.K is not None,
        },
        "site": {
            "id": site.pk,
            "has_plan": bool(site.plan_image),
            "pixel_to_plan": site.plan_pixel_to_plan,
            "zones": _zones(site.pk),
            "zone_kinds": Zone.Kind.choices,
            "view": view.as_dict(),
        },
        "fit": fit.as_dict(),
        "checklist": checklist.as_dict(),
    }
    return render(
        request,
        "calibration/workbench.html",
        {
            "camera": camera,
            "site": site,
            "has_clip": has_clip,
            "workbench_data": data,
            "checkerboard_form": CheckerboardForm(),
            "file_form": IntrinsicsFileForm(),
            "values_form": IntrinsicsValuesForm(initial=_values_initial(camera)),
            "plan_form": PlanImageForm(),
            "other_cameras": site.cameras.exclude(pk=camera.pk),
            "intrinsics_summary": camera_model_summary(camera),
            "checklist": checklist,
            "plan_view": view,
            # The lens forms are folded away once nothing is to be done about the lens.
            "lens_open": checklist.step("lens").state in ("todo", "check"),
        },
    )


def _values_initial(camera: Camera) -> dict[str, Any]:
    """The "by hand" form filled with the camera's current values, so a change starts from them."""
    initial: dict[str, Any] = {"kind": camera.lens}
    if camera.K is not None:
        initial["K"] = json.dumps(camera.K)
        initial["dist"] = json.dumps(list(camera.dist or []))
    return initial


@require_GET
def camera_frame_image(request: HttpRequest, camera_id: int) -> HttpResponseBase:
    camera = camera_get(user=request.user, camera_id=camera_id)
    try:
        frame = cams.camera_frame(camera=camera, undistorted=request.GET.get("undistorted") == "1")
    except ValidationError as exc:
        return HttpResponse(" ".join(exc.messages), status=404, content_type="text/plain")
    return HttpResponse(cams.encode_jpeg(frame), content_type="image/jpeg")


@require_GET
def camera_overlay_image(request: HttpRequest, camera_id: int) -> HttpResponseBase:
    camera = camera_get(user=request.user, camera_id=camera_id)
    try:
        overlay = cams.camera_overlay(camera=camera)
    except ValidationError as exc:
        return HttpResponse(" ".join(exc.messages), status=409, content_type="text/plain")
    return HttpResponse(cams.encode_png(overlay), content_type="image/png")


@require_http_methods(["GET", "POST"])
def camera_pairs_api(request: HttpRequest, camera_id: int) -> JsonResponse:
    """GET: the fits. POST ``{"pairs": [...], "regions": [{name, polygon}]}`` (either may be left
    out to keep the saved ones): save and refit; 400 with ``{"error"}`` and nothing saved when unusable."""
    camera = camera_get(user=request.user, camera_id=camera_id)
    if request.method == "GET":
        return JsonResponse(cams.camera_pairs_state(camera=camera).as_dict())
    try:
        body = _json_body(request)
        pairs = body.get("pairs", camera.point_pairs)  # left out: keep the saved ones; null is refused
        if "regions" in body and body["regions"] is None:
            raise ValidationError("regions: send a list of {name, polygon}, or leave it out to keep the saved ones.")
        outcome = cams.camera_pairs_update(camera=camera, pairs=pairs, regions=body.get("regions"))
    except ValidationError as exc:
        return _problem(exc)
    return JsonResponse(outcome.as_dict())


@require_POST
def camera_rois_api(request: HttpRequest, camera_id: int) -> JsonResponse:
    camera = camera_get(user=request.user, camera_id=camera_id)
    try:
        body = _json_body(request)
        if "rois" not in body:
            raise ValidationError('Send {"rois": [[[u, v], ...], ...]} (an empty list clears them).')
        camera = cams.camera_rois_set(camera=camera, rois=body["rois"])
    except ValidationError as exc:
        return _problem(exc)
    return JsonResponse({"rois": camera.rois})


@require_POST
def camera_plumb_lines_api(request: HttpRequest, camera_id: int) -> JsonResponse:
    camera = camera_get(user=request.user, camera_id=camera_id)
    try:
        body = _json_body(request)
        with as_validation_error():
            hfov = limits.optional_number(body.get("hfov_deg"), "hfov_deg")
        fit = cams.camera_intrinsics_from_plumb_lines(camera=camera, lines=body.get("lines", []), hfov_deg=hfov)
    except ValidationError as exc:
        return _problem(exc)
    return JsonResponse(
        {
            "rms_before_px": fit.rms_before_px,
            "rms_after_px": fit.rms_after_px,
            "line_rms_after_px": [float(v) for v in fit.line_rms_after_px],
            "warnings": list(fit.warnings),
            "summary": camera_model_summary(camera),
        }
    )


@require_GET
def camera_zones_api(request: HttpRequest, camera_id: int) -> JsonResponse:
    camera = camera_get(user=request.user, camera_id=camera_id)
    return JsonResponse({"zones": cams.zones_in_camera(camera=camera)})


@require_POST
def camera_intrinsics(request: HttpRequest, camera_id: int) -> HttpResponseBase:
    """One form post per source: checkerboard photos, a file, typed values, or clear."""
    camera = camera_get(user=request.user, camera_id=camera_id)
    method = request.POST.get("method")
    try:
        if method == "checkerboard":
            board_form = CheckerboardForm(request.POST, request.FILES)
            if not board_form.is_valid():
                raise ValidationError(_form_errors(board_form))
            report = cams.camera_intrinsics_from_checkerboard(
                camera=camera,
                images=board_form.cleaned_data["images"],
                board=board_form.board_size(),
                square_m=board_form.cleaned_data["square_mm"] / 1000.0,
                fisheye=camera.lens == "fisheye",
            )
            dropped = len(report.dropped_views)
            messages.success(
                request,
                f"Calibrated from {len(report.used_views)} photos: RMS {report.rms_px:.2f} px"
                + (f"; {dropped} photo(s) left out." if dropped else "."),
            )
        elif method == "file":
            file_form = IntrinsicsFileForm(request.POST, request.FILES)
            if not file_form.is_valid():
                raise ValidationError(_form_errors(file_form))
            cams.camera_intrinsics_from_file(camera=camera, upload=file_form.cleaned_data["file"])
            messages.success(request, "Intrinsics imported.")
        elif method == "values":
            values_form = IntrinsicsValuesForm(request.POST)
            if not values_form.is_valid():
                raise ValidationError(_form_errors(values_form))
            cams.camera_intrinsics_from_values(
                camera=camera,
                K=values_form.cleaned_data["K"],
                dist=values_form.cleaned_data["dist"],
                kind=values_form.cleaned_data["kind"],
            )
            messages.success(request, "Intrinsics saved.")
        elif method == "clear":
            cams.camera_intrinsics_clear(camera=camera)
            messages.info(request, "Intrinsics cleared: the camera is treated as an ideal pinhole.")
        else:
            raise ValidationError("Choose how to set the intrinsics.")
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages) + " Nothing was saved.")
    return redirect("camera-workbench", camera_id=camera.pk)


def _form_errors(form: Any) -> str:
    return " ".join(f"{field}: {' '.join(errors)}" for field, errors in form.errors.items())


@require_POST
def site_plan_scale_api(request: HttpRequest, site_id: int) -> JsonResponse:
    site = site_get(user=request.user, site_id=site_id)
    try:
        body = _json_body(request)
        site = site_plan_scale_set(
            site=site,
            p1_px=body.get("p1"),
            p2_px=body.get("p2"),
            distance_m=body.get("distance_m"),
            latlon1=body.get("latlon1"),
            latlon2=body.get("latlon2"),
        )
    except ValidationError as exc:
        return _problem(exc)
    return JsonResponse({"pixel_to_plan": site.plan_pixel_to_plan, "note": site.plan_scale_note})


@require_POST
def site_zones_api(request: HttpRequest, site_id: int) -> JsonResponse:
    site = site_get(user=request.user, site_id=site_id)
    try:
        body = _json_body(request)
        zone = zone_save(
            site=site,
            name=body.get("name", ""),
            kind=body.get("kind", ""),
            polygon=body.get("polygon", []),
            zone_id=body.get("id"),
        )
    except ValidationError as exc:
        return _problem(exc)
    return JsonResponse({"id": zone.pk, "zones": _zones(site.pk)})


@require_http_methods(["DELETE"])
def zone_api(request: HttpRequest, zone_id: int) -> JsonResponse:
    zone = get_object_or_404(Zone.objects.filter(site__in=sites_visible_to(user=request.user)), pk=zone_id)
    site_id = zone.site_id
    zone_delete(zone=zone)
    return JsonResponse({"zones": _zones(site_id)})


@require_POST
def site_plan_image_upload(request: HttpRequest, site_id: int) -> HttpResponseBase:
    site = site_get(user=request.user, site_id=site_id)
    form = PlanImageForm(request.POST, request.FILES)
    try:
        if not form.is_valid():
            raise ValidationError(_form_errors(form))
        site_plan_image_set(site=site, plan_image=form.cleaned_data["plan_image"])
        messages.success(request, "Plan image saved; now give its scale (two points on it).")
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages))
    return _back(request, site.pk)


@require_POST
def site_plan_rotation(request: HttpRequest, site_id: int) -> HttpResponseBase:
    """The form that turns the plan on the pages: ``rotation_deg``, or ``north_up`` to put north up."""
    site = site_get(user=request.user, site_id=site_id)
    try:
        site_plan_rotation_set(
            site=site, rotation_deg=request.POST.get("rotation_deg"), north_up=bool(request.POST.get("north_up"))
        )
        messages.success(request, f"The plan is shown turned {site.plan_rotation_deg:g}° clockwise.")
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages) + " Nothing was saved.")
    return _back(request, site.pk)


def _back(request: HttpRequest, site_id: int) -> HttpResponseBase:
    """Back to the page the form was on (``back``, this host only), else the site page."""
    back = request.POST.get("back", "")
    if url_has_allowed_host_and_scheme(back, allowed_hosts={request.get_host()}):
        return redirect(back)
    return redirect("site-detail", site_id=site_id)


@require_GET
def camera_checklist_api(request: HttpRequest, camera_id: int) -> JsonResponse:
    """The camera's calibration checklist (:mod:`calibration.checklist`), for the workbench to redraw."""
    camera = camera_get(user=request.user, camera_id=camera_id)
    return JsonResponse(camera_checklist(camera=camera).as_dict())


@require_GET
def site_file_download(request: HttpRequest, site_id: int) -> HttpResponseBase:
    site = site_get(user=request.user, site_id=site_id)
    response = JsonResponse(site_export(site=site), json_dumps_params={"indent": 2})
    # Django's helper quotes the name and encodes what is not plain ASCII (RFC 6266), so no name
    # can break the header; the control characters an old name may hold are dropped first.
    filename = "".join(c for c in site.name if c.isprintable()) or "site"
    response["Content-Disposition"] = content_disposition_header(as_attachment=True, filename=f"{filename}.site.json")
    return response


@require_POST
def site_file_import(request: HttpRequest) -> HttpResponseBase:
    teams = list(teams_of(user=request.user))
    form = SiteImportForm(request.POST, request.FILES, teams=teams)
    try:
        if not teams:
            raise ValidationError("You are not in a team yet; ask an administrator to add you.")
        if not form.is_valid():
            raise ValidationError(_form_errors(form))
        team = form.team()
        if team is None:
            raise ValidationError("Choose the team the site is for.")
        with as_validation_error():
            data = limits.parse_json(form.cleaned_data["site_file"].read(), root="The site file", numbers=False)
        site = site_import(
            team=team,
            data=data,
            plan_image=form.cleaned_data.get("plan_image"),
            created_by=signed_in_user(request),
            name=form.cleaned_data.get("name") or None,
        )
    except ValidationError as exc:
        messages.error(request, " ".join(exc.messages) + " Nothing was imported.")
        return redirect("home")
    messages.success(request, f"Imported {site.name} with {site.cameras.count()} cameras.")
    return redirect("site-detail", site_id=site.pk)


def camera_model_summary(camera: Camera) -> str:
    model = camera_model_of(camera)
    if model is None:
        return "not calibrated (ideal pinhole)"
    K = np.asarray(model.K)
    return f"{model.kind}: fx {K[0, 0]:.1f}, fy {K[1, 1]:.1f}, cx {K[0, 2]:.1f}, cy {K[1, 2]:.1f}"
