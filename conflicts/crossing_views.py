"""The pedestrians' crossings of a study (its Pedestrians tab), their CSV, and a site's crossing hot spots over
all its studies. Thin: the crossings are computed and kept by :mod:`conflicts.crossing_services`, laid out by
:mod:`conflicts.crossing_tables` and drawn by :mod:`conflicts.crossing_plots`; only the study's (or site's) team
sees them (``study_get``, ``site_get``). Definitions: docs/pedestrian-crossings.md."""

from __future__ import annotations

from django.http import Http404, HttpRequest, HttpResponse
from django.shortcuts import render
from django.utils.text import slugify
from django.views.decorators.http import require_GET

from calibration.selectors import site_get
from conflicts import plots
from conflicts import selectors as sel
from conflicts.crossing_plots import KIND_COLOURS, KIND_WORDS, crossings_figure, hot_spots_figure
from conflicts.crossing_services import (
    intersection_centre,
    load_study_crossings,
    site_crossing_table,
    site_zone_list,
    study_crossing_table,
)
from conflicts.crossing_tables import crossings_csv, crossings_page
from conflicts.downloads import csv_response
from conflicts.results_files import ResultsFileError
from conflicts.views import PLOTLY_VERSION
from core.behaviour import flow_edges, hot_spot_table, hot_spots, od_matrix, with_nodes
from core.measures import Zone
from video_ingest.selectors import study_get


def _zone_rows(zones: tuple[Zone, ...]) -> list[tuple[str, str, list[list[float]]]]:
    return [(z.name, z.kind, z.polygon.tolist()) for z in zones]


@require_GET
def study_crossings_view(request: HttpRequest, study_id: int) -> HttpResponse:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    context = {"study": study, "site": study.site, "results": results, "plotly_version": PLOTLY_VERSION,
               "kind_words": KIND_WORDS, "kind_colours": KIND_COLOURS}  # fmt: skip
    if not sel.has_results(study=study, results=results):
        return render(request, "conflicts/no_results.html", context)
    zones = site_zone_list(study.site)
    if not any(z.kind == "crosswalk" for z in zones):
        return render(request, "conflicts/crossings.html", {**context, "problem": "no-crosswalks"})
    try:
        table, computed_now = load_study_crossings(study=study)
    except ResultsFileError as exc:
        return render(request, "conflicts/crossings.html", {**context, "problem": str(exc)})
    if table is None:
        return render(request, "conflicts/no_results.html", context)
    nodes = with_nodes(table, zones, intersection_centre(zones))
    page = crossings_page(table, od_matrix(nodes))
    for row in page.listing:
        row["clock"] = sel.clock_label(study, row["t_start"])
    figure = crossings_figure(
        frame=plots.plot_frame(sel.plan_backdrop(site=study.site)),
        zones=_zone_rows(zones),
        crossings=table,
        edges=flow_edges(nodes),
    )
    context |= {"page": page, "figure": figure, "computed_now": computed_now}
    return render(request, "conflicts/crossings.html", context)


@require_GET
def export_crossings_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    """The crossings file (design.md, then ``crosswalk_m, vehicles, gap_s``), its text cells spreadsheet-safe,
    with UTF-8's byte-order mark like every CSV download."""
    study = study_get(user=request.user, study_id=study_id)
    try:
        table = study_crossing_table(study=study)
    except ResultsFileError as exc:
        raise Http404(str(exc)) from exc
    if table is None:
        raise Http404("This study has no results yet.")
    return csv_response(crossings_csv(table), f"{slugify(study.site.name)}-{slugify(study.name)}-crossings.csv")


@require_GET
def site_crossings_view(request: HttpRequest, site_id: int) -> HttpResponse:
    site = site_get(user=request.user, site_id=site_id)
    zones = site_zone_list(site)
    everything = site_crossing_table(site=site)
    spots, _ = hot_spots(everything.table)
    spot_table = hot_spot_table(spots)
    figure = hot_spots_figure(
        frame=plots.plot_frame(sel.plan_backdrop(site=site)),
        zones=_zone_rows(zones),
        crossings=everything.table,
        spots=spot_table,
    )
    kinds = everything.table["kind"].value_counts()
    context = {
        "site": site,
        "plotly_version": PLOTLY_VERSION,
        "figure": figure,
        "spots": [{**row, "number": int(row["label"]) + 1} for row in spot_table.to_dict("records")],
        "studies": everything.studies,
        "problems": everything.problems,
        "total": len(everything.table),
        "kinds": {k: int(kinds.get(k, 0)) for k in ("crosswalk", "near", "away")},
        "kind_words": KIND_WORDS,
        "has_crosswalks": any(z.kind == "crosswalk" for z in zones),
        "not_analysed": site.studies.filter(results__isnull=True).count(),
        "computed_now": bool(everything.computed_now),
        "computed_now_names": everything.computed_now,
    }
    return render(request, "conflicts/site_crossings.html", context)
