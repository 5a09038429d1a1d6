"""The counts page of a study and its downloads. Thin: the counts file is read by
:func:`conflicts.results_files.study_counts`, laid out by :mod:`conflicts.count_tables` and drawn by
:mod:`conflicts.count_plots`; the conflicts per exposure and their breakdowns (the same page's lower half,
``?scope=`` as on the summary page, all but rejected by default) by :mod:`conflicts.exposure_tables` and
:mod:`conflicts.exposure_plots`; like every study page, only the study's team sees them (``study_get``)."""

from __future__ import annotations

import pandas as pd
from django.http import Http404, HttpRequest, HttpResponse
from django.http.response import HttpResponseBase
from django.shortcuts import render
from django.utils.text import slugify
from django.views.decorators.http import require_GET

from conflicts import plots
from conflicts import selectors as sel
from conflicts.count_plots import ZoneRow, counts_figure
from conflicts.count_tables import counts_page, summary_sheet
from conflicts.downloads import csv_response
from conflicts.exposure_plots import conflict_diagram_figure, time_of_day_figure
from conflicts.exposure_tables import breakdown_csv, exposure_page, rates_csv
from conflicts.footage_marks import usable_counts
from conflicts.models import type_words
from conflicts.results_files import ResultsFileError, study_counts
from conflicts.summary_context import SCOPE_WORDS, review_progress
from conflicts.views import PLOTLY_VERSION, scope_of
from core.measures.counts import counts_csv
from video_ingest.models import Study
from video_ingest.selectors import study_get

#: What the page and the downloads say when the analysis was made before the counts existed.
RERUN = "This analysis was made before the counts: re-run the analysis to get counts."


def _zones(study: Study) -> list[ZoneRow]:
    return [(z.name, z.kind, z.polygon) for z in study.site.zones.all()]


def _crosswalks(study: Study) -> list[str]:
    return [name for name, kind, _ in _zones(study) if kind == "crosswalk"]


def _labels(study: Study) -> dict[str, str]:
    """The site's movements: name (the conflicts' first_movement / second_movement) → label (``EB left``)."""
    return dict(study.site.movements.values_list("name", "label"))


def _conflicts(study: Study, scope: str) -> pd.DataFrame:
    """The conflict list (never needs a look or overlaps) in the review ``scope``."""
    return sel.conflicts_frame(sel.conflicts_in_scope(study=study, scope=scope))


def _exposure_context(study: Study, table: pd.DataFrame, scope: str, zones: list[ZoneRow]) -> dict[str, object]:
    """The page's exposure section: rates, breakdowns, the conflict diagram and the time-of-day chart."""
    exposure = exposure_page(
        _conflicts(study, scope),
        table,
        start=sel.study_start(study),
        crosswalks=_crosswalks(study),
        labels=_labels(study),
        words=type_words,
    )
    progress = review_progress(study=study)
    frame = plots.plot_frame(sel.plan_backdrop(site=study.site))
    return {
        "exposure": exposure,
        "scope": scope,
        "scopes": sel.SCOPES,
        "scope_words": SCOPE_WORDS.get(scope, scope),
        "progress": progress,
        "includes_unreviewed": scope != "confirmed" and progress.unreviewed > 0,
        "conflict_diagram": conflict_diagram_figure(
            frame=frame, zones=zones, pairs=exposure.pair_table, words=type_words
        ),
        "time_of_day": time_of_day_figure(
            labels=exposure.interval_labels, intervals=exposure.intervals, interval_minutes=exposure.interval_minutes
        ),
    }


@require_GET
def study_counts_view(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    context = {"study": study, "site": study.site, "results": results, "plotly_version": PLOTLY_VERSION}
    if not sel.has_results(study=study, results=results):
        return render(request, "conflicts/no_results.html", context)
    try:
        table = study_counts(results=results, start=sel.study_start(study))
        table = usable_counts(study=study, counts=table) if table is not None else None  # footage checks
    except ResultsFileError as exc:
        return render(request, "conflicts/counts.html", {**context, "problem": str(exc)})
    if table is None:
        return render(request, "conflicts/counts.html", {**context, "problem": RERUN, "rerun": True})
    page = counts_page(table, start=sel.study_start(study))
    zones = _zones(study)
    figure = counts_figure(
        frame=plots.plot_frame(sel.plan_backdrop(site=study.site)),
        zones=zones,
        movements=page.movements,
        crossings=page.crossings,
    )
    exposure = _exposure_context(study, table, scope_of(request), zones)
    return render(request, "conflicts/counts.html", {**context, "page": page, "diagram": figure, **exposure})


def _download(study: Study, text: str, what: str) -> HttpResponse:
    """A CSV attachment of the study (:func:`conflicts.downloads.csv_response`)."""
    return csv_response(text, f"{slugify(study.site.name)}-{slugify(study.name)}-{what}")


def _stored(study: Study) -> pd.DataFrame:
    """The study's counts table, or a 404 that says why there is none."""
    try:
        table = study_counts(results=sel.results_of(study=study), start=sel.study_start(study))
    except ResultsFileError as exc:
        raise Http404(str(exc)) from exc
    if table is None:
        raise Http404(RERUN)
    return usable_counts(study=study, counts=table)  # the downloads say what the page says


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


@require_GET
def export_conflict_breakdown(request: HttpRequest, study_id: int) -> HttpResponse:
    """The conflicts by interval × movement pair with each pair's volumes and exposure
    (``core.measures.breakdowns.BREAKDOWN_COLUMNS``), in the page's review scope (``?scope=``)."""
    study = study_get(user=request.user, study_id=study_id)
    text = breakdown_csv(
        _conflicts(study, scope_of(request)), _stored(study), start=sel.study_start(study),
        crosswalks=_crosswalks(study), labels=_labels(study),
    )  # fmt: skip
    return _download(study, text, "conflict-breakdown.csv")


@require_GET
def export_conflict_rates(request: HttpRequest, study_id: int) -> HttpResponse:
    """The conflicts per exposure (``core.measures.exposure.RATE_COLUMNS``), in the page's review scope."""
    study = study_get(user=request.user, study_id=study_id)
    text = rates_csv(
        _conflicts(study, scope_of(request)), _stored(study), crosswalks=_crosswalks(study), labels=_labels(study)
    )
    return _download(study, text, "conflict-rates.csv")
