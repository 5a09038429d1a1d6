"""The site's counts and rates over all its analysed studies, and their CSV. Thin: the studies' counts and
conflicts are read from the stored summaries by :func:`conflicts.site_summaries.site_study_tables` (no
trajectories or counts file per view), laid out by :mod:`conflicts.site_count_tables`; ``?scope=`` as on a
study's pages (all but rejected by default); only the site's team sees them (``site_get``)."""

from __future__ import annotations

from django.http import HttpRequest, HttpResponse
from django.shortcuts import render
from django.utils.http import content_disposition_header
from django.utils.text import slugify
from django.views.decorators.http import require_GET

from calibration.models import Site
from calibration.selectors import site_get
from conflicts import selectors as sel
from conflicts.models import type_words
from conflicts.rates import MIN_RATE_HOURS
from conflicts.site_count_tables import SitePage, site_csv, site_page
from conflicts.site_summaries import review_progress_of, site_study_tables
from conflicts.summary_context import SCOPE_WORDS
from conflicts.views import scope_of
from core.spreadsheet import BOM


def _page(site: Site, scope: str, *, with_exposure: bool = True) -> tuple[SitePage, list[int]]:
    tables = site_study_tables(site=site, scope=scope)
    crosswalks = list(site.zones.filter(kind="crosswalk").values_list("name", flat=True))
    labels = dict(site.movements.values_list("name", "label"))
    page = site_page(tables, crosswalks=crosswalks, labels=labels, words=type_words, with_exposure=with_exposure)
    return page, [t.study.pk for t in tables if t.counts is not None]


@require_GET
def site_counts_view(request: HttpRequest, site_id: int) -> HttpResponse:
    site = site_get(user=request.user, site_id=site_id)
    scope = scope_of(request)
    page, counted = _page(site, scope)
    progress = review_progress_of(study_ids=counted)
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
    }
    return render(request, "conflicts/site_counts.html", context)


@require_GET
def export_site_counts(request: HttpRequest, site_id: int) -> HttpResponse:
    """The per-study table and the site's totals (``conflicts.site_count_tables.SITE_CSV_COLUMNS``)."""
    site = site_get(user=request.user, site_id=site_id)
    page, _ = _page(site, scope_of(request), with_exposure=False)
    response = HttpResponse(BOM + site_csv(page), content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = content_disposition_header(True, f"{slugify(site.name) or 'site'}-counts.csv")
    return response
