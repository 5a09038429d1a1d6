"""The counts page of a study and its two downloads. Thin: the counts file is read by
:func:`conflicts.results_files.study_counts`, laid out by :mod:`conflicts.count_tables` and drawn by
:mod:`conflicts.count_plots`; like every study page, only the study's team sees them (``study_get``)."""

from __future__ import annotations

import pandas as pd
from django.http import Http404, HttpRequest, HttpResponse
from django.http.response import HttpResponseBase
from django.shortcuts import render
from django.utils.http import content_disposition_header
from django.utils.text import slugify
from django.views.decorators.http import require_GET

from conflicts import plots
from conflicts import selectors as sel
from conflicts.count_plots import ZoneRow, counts_figure
from conflicts.count_tables import CountsPage, counts_page, summary_sheet
from conflicts.models import StudyResults
from conflicts.results_files import ResultsFileError, study_counts
from conflicts.views import PLOTLY_VERSION
from core.measures.counts import counts_csv
from video_ingest.models import Study
from video_ingest.selectors import study_get

#: What the page and the downloads say when the analysis was made before the counts existed.
RERUN = "This analysis was made before the counts: re-run the analysis to get counts."


def _zones(study: Study) -> list[ZoneRow]:
    return [(z.name, z.kind, z.polygon) for z in study.site.zones.all()]


def _counts(study: Study, results: StudyResults | None) -> CountsPage | None:
    table = study_counts(results=results, start=sel.study_start(study))
    return None if table is None else counts_page(table, start=sel.study_start(study))


@require_GET
def study_counts_view(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    context = {"study": study, "site": study.site, "results": results, "plotly_version": PLOTLY_VERSION}
    if not sel.has_results(study=study, results=results):
        return render(request, "conflicts/no_results.html", context)
    try:
        page = _counts(study, results)
    except ResultsFileError as exc:
        return render(request, "conflicts/counts.html", {**context, "problem": str(exc)})
    if page is None:
        return render(request, "conflicts/counts.html", {**context, "problem": RERUN, "rerun": True})
    figure = counts_figure(
        frame=plots.plot_frame(sel.plan_backdrop(site=study.site)),
        zones=_zones(study),
        movements=page.movements,
        crossings=page.crossings,
    )
    return render(request, "conflicts/counts.html", {**context, "page": page, "diagram": figure})


def _download(study: Study, text: str, what: str) -> HttpResponse:
    response = HttpResponse(text, content_type="text/csv; charset=utf-8")
    name = f"{slugify(study.site.name)}-{slugify(study.name)}-{what}"
    response["Content-Disposition"] = content_disposition_header(True, name)
    return response


def _stored(study: Study) -> pd.DataFrame:
    """The study's counts table, or a 404 that says why there is none."""
    try:
        table = study_counts(results=sel.results_of(study=study), start=sel.study_start(study))
    except ResultsFileError as exc:
        raise Http404(str(exc)) from exc
    if table is None:
        raise Http404(RERUN)
    return table


@require_GET
def export_counts_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    """The counts file (design.md: interval start as local time, approach, movement, class, count), its text
    cells spreadsheet-safe."""
    study = study_get(user=request.user, study_id=study_id)
    return _download(study, counts_csv(_stored(study), start=sel.study_start(study)), "counts.csv")


@require_GET
def export_counts_summary(request: HttpRequest, study_id: int) -> HttpResponse:
    """The Excel-friendly summary sheet (:func:`conflicts.count_tables.summary_sheet`)."""
    study = study_get(user=request.user, study_id=study_id)
    page = counts_page(_stored(study), start=sel.study_start(study))
    return _download(study, summary_sheet(page, start=sel.study_start(study)), "counts-summary.csv")
