"""The pedestrians' pages: a study's activity map with its crosswalks' attention, and a site's activity map
over all its analysed studies. Thin: the summaries come from :mod:`conflicts.activity_files`, the figure from
:mod:`conflicts.activity_plots`; only the site's team sees them (``study_get``, ``site_get``)."""

from __future__ import annotations

from django.http import HttpRequest, HttpResponse
from django.shortcuts import render
from django.views.decorators.http import require_GET

from calibration.selectors import site_get
from conflicts import plots
from conflicts import selectors as sel
from conflicts.activity_files import activity_kept, site_activity, study_activity
from conflicts.activity_plots import LAYERS, activity_figure
from conflicts.attention_summary import crosswalk_attention
from conflicts.models import StudyResults
from conflicts.views import PLOTLY_VERSION
from video_ingest.selectors import study_get


def _layer(request: HttpRequest) -> str:
    layer = request.GET.get("layer", "occupancy")
    return layer if layer in LAYERS else "occupancy"


@require_GET
def study_activity_view(request: HttpRequest, study_id: int) -> HttpResponse:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    context = {"study": study, "site": study.site, "results": results, "plotly_version": PLOTLY_VERSION}
    if not sel.has_results(study=study, results=results):
        return render(request, "conflicts/no_results.html", context)
    layer = _layer(request)
    computed_now = not activity_kept(results=results)
    try:
        summary = study_activity(results=results)
        rows, left_out = crosswalk_attention(study=study, results=results)
    except sel.ResultsFileError as exc:
        return render(request, "conflicts/activity.html", {**context, "problem": str(exc), "layer": layer})
    frame = plots.plot_frame(sel.plan_backdrop(site=study.site))
    figure = activity_figure(summary, frame=frame, layer=layer) if summary is not None else None
    context |= {"figure": figure, "layer": layer, "layers": LAYERS, "attention_rows": rows, "left_out": left_out}
    return render(request, "conflicts/activity.html", {**context, "computed_now": computed_now})


@require_GET
def site_activity_view(request: HttpRequest, site_id: int) -> HttpResponse:
    site = site_get(user=request.user, site_id=site_id)
    results = list(StudyResults.objects.filter(study__site=site).exclude(trajectories="").select_related("study"))
    layer = _layer(request)
    computed_now = [r.study.name for r in results if not activity_kept(results=r)]
    try:
        summary = site_activity(results=results)
    except sel.ResultsFileError as exc:
        return render(request, "conflicts/activity.html", {"site": site, "problem": str(exc), "layer": layer})
    frame = plots.plot_frame(sel.plan_backdrop(site=site))
    context = {
        "site": site,
        "figure": activity_figure(summary, frame=frame, layer=layer),
        "layer": layer,
        "layers": LAYERS,
        "summary": summary,
        "plotly_version": PLOTLY_VERSION,
        "computed_now": bool(computed_now),
        "computed_now_names": computed_now,
    }
    return render(request, "conflicts/activity.html", context)
