"""The site's counts and rates over all its analysed studies, their time of day, and their CSVs. Thin: the
studies' counts and conflicts are read once per request from the stored summaries by
:func:`conflicts.site_summaries.site_study_tables` (no trajectories or counts file per view), laid out by
:mod:`conflicts.site_count_tables` and :mod:`conflicts.site_time_of_day` and drawn by
:func:`conflicts.exposure_plots.site_time_of_day_figure`; ``?scope=`` as on a study's pages (all but rejected
by default), ``?interval=`` the time of day's clock interval in minutes (15, 30 or 60); only the site's team
sees them (``site_get``)."""

from __future__ import annotations

from django.http import HttpRequest, HttpResponse
from django.shortcuts import render
from django.utils.text import slugify
from django.views.decorators.http import require_GET

from calibration.models import Site
from calibration.selectors import site_get
from conflicts import selectors as sel
from conflicts.downloads import csv_response
from conflicts.exposure_plots import site_time_of_day_figure
from conflicts.models import type_words
from conflicts.rates import MIN_RATE_HOURS
from conflicts.site_count_tables import SitePage, site_csv, site_page
from conflicts.site_summaries import StudyTables, review_progress_of, site_study_tables
from conflicts.site_time_of_day import INTERVAL_MINUTES, minutes_of, site_time_of_day, time_of_day_csv
from conflicts.summary_context import SCOPE_WORDS
from conflicts.views import PLOTLY_VERSION, scope_of


def _page(site: Site, tables: list[StudyTables], *, with_exposure: bool = True) -> tuple[SitePage, list[int]]:
    crosswalks = list(site.zones.filter(kind="crosswalk").values_list("name", flat=True))
    labels = dict(site.movements.values_list("name", "label"))
    page = site_page(tables, crosswalks=crosswalks, labels=labels, words=type_words, with_exposure=with_exposure)
    return page, [t.study.pk for t in tables if t.counts is not None]


def _csv(site: Site, text: str, what: str) -> HttpResponse:
    return csv_response(text, f"{slugify(site.name) or 'site'}-{what}")


@require_GET
def site_counts_view(request: HttpRequest, site_id: int) -> HttpResponse:
    site = site_get(user=request.user, site_id=site_id)
    scope, minutes = scope_of(request), minutes_of(request.GET.get("interval"))
    tables = site_study_tables(site=site, scope=scope)
    page, counted = _page(site, tables)
    progress = review_progress_of(study_ids=counted)
    clock = site_time_of_day(tables, minutes=minutes, min_rate_hours=MIN_RATE_HOURS)
    context = {
        "site": site,
        "page": page,
        "exposure": page.exposure,
        "scope": scope,
        "scopes": sel.SCOPES,
        "scope_words": SCOPE_WORDS.get(scope, scope),
        "progress": progress,
        "includes_unreviewed": scope != "confirmed" and progress.unreviewed > 0,
        "min_rate_hours": MIN_RATE_HOURS,
        "not_analysed": site.studies.filter(results__isnull=True).count(),
        "clock": clock,
        "clock_figure": site_time_of_day_figure(labels=clock.labels, table=clock.on_axis, interval_minutes=minutes),
        "interval_choices": INTERVAL_MINUTES,
        "plotly_version": PLOTLY_VERSION,
    }
    return render(request, "conflicts/site_counts.html", context)


@require_GET
def export_site_counts(request: HttpRequest, site_id: int) -> HttpResponse:
    """The per-study table and the site's totals (``conflicts.site_count_tables.SITE_CSV_COLUMNS``)."""
    site = site_get(user=request.user, site_id=site_id)
    page, _ = _page(site, site_study_tables(site=site, scope=scope_of(request)), with_exposure=False)
    return _csv(site, site_csv(page), "counts.csv")


@require_GET
def export_site_time_of_day(request: HttpRequest, site_id: int) -> HttpResponse:
    """The site's conflicts and entering vehicles per local clock interval
    (``conflicts.site_time_of_day.TIME_OF_DAY_CSV_COLUMNS``), in the page's scope and interval."""
    site = site_get(user=request.user, site_id=site_id)
    minutes = minutes_of(request.GET.get("interval"))
    tables = site_study_tables(site=site, scope=scope_of(request))
    clock = site_time_of_day(tables, minutes=minutes, min_rate_hours=MIN_RATE_HOURS)
    return _csv(site, time_of_day_csv(clock), f"time-of-day-{minutes}min.csv")
