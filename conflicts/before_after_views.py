"""The before / after page of a site and its CSV: two studies (or two groups of studies) of the site compared,
group by group (all conflicts, each type, the pedestrian conflicts on the crosswalks, each movement pair).

Thin: each chosen study's conflicts (the review ``?scope=``, all but rejected by default, as on the Counts tab)
and its stored counts are read as the Counts tab reads them; :func:`core.measures.before_after.compare` does
the statistics and :mod:`conflicts.before_after_tables` the layout. The studies are chosen by
``?before=<id>&before=<id>&after=<id>``; a study that is not one of this site's (another site, another team's,
no such study, not a number) is a 404 like every object URL, and the site is the team's only
(``site_get``). A chosen study without counts is left out, and the page says so.
"""

from __future__ import annotations

from dataclasses import dataclass

from django.http import Http404, HttpRequest, HttpResponse
from django.shortcuts import render
from django.utils.text import slugify
from django.views.decorators.http import require_GET

from calibration.models import Site
from calibration.selectors import site_get
from conflicts import selectors as sel
from conflicts.before_after_tables import compare_csv, compare_rows, rates_figure, ratios_figure
from conflicts.downloads import csv_response
from conflicts.models import type_words
from conflicts.rates import MIN_RATE_HOURS, observed_words
from conflicts.results_files import ResultsFileError, study_counts
from conflicts.summary_context import SCOPE_WORDS
from conflicts.views import PLOTLY_VERSION, scope_of
from core.measures.before_after import ALPHA, StudyInput, compare
from core.measures.exposure import conflict_movements, observed_s
from video_ingest.models import Study

#: At most this many studies a side (a request names each by id).
MAX_STUDIES = 50
SIDES = ("before", "after")


@dataclass(frozen=True)
class Chosen:
    """The studies of one side that can be compared (``inputs``, ``used``) and why the others cannot."""

    studies: tuple[Study, ...]
    used: tuple[Study, ...]
    inputs: tuple[StudyInput, ...]
    left_out: tuple[str, ...]
    observed_s: float

    @property
    def observed(self) -> str:
        return observed_words(self.observed_s / 3600.0)

    @property
    def short(self) -> bool:
        return self.observed_s / 3600.0 < MIN_RATE_HOURS


def _ids(request: HttpRequest, side: str) -> list[int]:
    """The study ids of ``side`` in the query; anything but ids of this site is a 404 (module docstring)."""
    values = request.GET.getlist(side)
    if len(values) > MAX_STUDIES:
        raise Http404(f"at most {MAX_STUDIES} studies a side")
    try:
        return list(dict.fromkeys(int(v) for v in values))
    except ValueError as exc:
        raise Http404("no such study") from exc


def _studies(site: Site, ids: list[int]) -> tuple[Study, ...]:
    found = {s.pk: s for s in site.studies.filter(pk__in=ids)}
    if len(found) != len(ids):
        raise Http404("no such study of this site")
    return tuple(found[i] for i in ids)


def _input(study: Study, scope: str, crosswalks: list[str], labels: dict[str, str]) -> StudyInput | str:
    """One study's conflicts and counts, or why it cannot be compared."""
    try:
        counts = study_counts(results=sel.results_of(study=study), start=sel.study_start(study))
    except ResultsFileError as exc:
        return f"{study.name}: {exc}"
    if counts is None:
        return f"{study.name}: no counts (not analysed, or analysed before the counts existed: re-run the analysis)"
    conflicts = sel.conflicts_frame(sel.conflicts_in_scope(study=study, scope=scope))
    return StudyInput(conflict_movements(conflicts, crosswalks=crosswalks, labels=labels), counts)


def _side(site: Site, studies: tuple[Study, ...], scope: str) -> Chosen:
    crosswalks = [z.name for z in site.zones.all() if z.kind == "crosswalk"]
    labels = dict(site.movements.values_list("name", "label"))
    used, inputs, left_out = [], [], []
    for study in studies:
        got = _input(study, scope, crosswalks, labels)
        if isinstance(got, str):
            left_out.append(got)
        else:
            used.append(study)
            inputs.append(got)
    seconds = sum(observed_s(i.counts) for i in inputs)
    return Chosen(studies, tuple(used), tuple(inputs), tuple(left_out), seconds)


def _chosen(request: HttpRequest, site: Site, scope: str) -> dict[str, Chosen]:
    ids = {side: _ids(request, side) for side in SIDES}
    return {side: _side(site, _studies(site, ids[side]), scope) for side in SIDES}


@require_GET
def site_before_after(request: HttpRequest, site_id: int) -> HttpResponse:
    """The page: the form that picks the studies and, once both sides have one, the comparison."""
    site = site_get(user=request.user, site_id=site_id)
    scope = scope_of(request)
    chosen = _chosen(request, site, scope)
    overlap = {s.pk for s in chosen["before"].studies} & {s.pk for s in chosen["after"].studies}
    context: dict[str, object] = {
        "site": site,
        "studies": site.studies.order_by("recorded_on", "start_time", "name"),
        "chosen": chosen,
        "picked": {side: {s.pk for s in chosen[side].studies} for side in SIDES},
        "scope": scope,
        "scopes": sel.SCOPES,
        "scope_words": SCOPE_WORDS.get(scope, scope),
        "alpha_percent": f"{100 * ALPHA:g}",
        "min_hours": MIN_RATE_HOURS,
        "plotly_version": PLOTLY_VERSION,
        "query": request.GET.urlencode(),
    }
    if overlap:
        context["problem"] = "A study cannot be on both sides: pick different studies before and after."
        return render(request, "conflicts/before_after.html", context, status=400)
    if all(chosen[side].inputs for side in SIDES):
        table = compare(list(chosen["before"].inputs), list(chosen["after"].inputs))
        context.update(
            rows=compare_rows(table, type_words),
            rates_figure=rates_figure(table, type_words),
            ratios_figure=ratios_figure(table, type_words),
            several=any(len(chosen[side].inputs) > 1 for side in SIDES),
        )
    return render(request, "conflicts/before_after.html", context)


@require_GET
def site_before_after_csv(request: HttpRequest, site_id: int) -> HttpResponse:
    """The comparison as a CSV (:func:`conflicts.before_after_tables.compare_csv`), same query as the page; a
    side with no study that can be compared is a 404 that says so."""
    site = site_get(user=request.user, site_id=site_id)
    chosen = _chosen(request, site, scope_of(request))
    if {s.pk for s in chosen["before"].studies} & {s.pk for s in chosen["after"].studies}:
        raise Http404("a study cannot be on both sides")
    if not all(chosen[side].inputs for side in SIDES):
        raise Http404("pick at least one analysed study with counts on each side")
    table = compare(list(chosen["before"].inputs), list(chosen["after"].inputs))
    return csv_response(compare_csv(table, type_words), f"{slugify(site.name)}-before-after.csv")
