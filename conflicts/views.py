"""Review and reporting pages. Thin: parse the request, call a selector or service, render.

Figures are built by :mod:`conflicts.plots` (pure) from what the selectors read, and drawn in the
browser by plotly.js, which this app serves itself (:func:`plotly_js`): nothing comes from a CDN.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import threading
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

import numpy as np
import plotly
from django.contrib import messages
from django.contrib.auth.decorators import login_not_required
from django.core.paginator import Paginator
from django.http import (
    Http404,
    HttpRequest,
    HttpResponse,
    JsonResponse,
    QueryDict,
)
from django.http.response import HttpResponseBase
from django.shortcuts import redirect, render
from django.urls import reverse
from django.views.decorators.http import require_GET, require_POST

from accounts.selectors import request_speed_unit, signed_in_user
from config.http_cache import cached_response, etag_matches
from conflicts import plots
from conflicts import selectors as sel
from conflicts.conflict_figures import conflict_figures
from conflicts.filters import (
    selection_query,
    sort_of,
    table_query,
)
from conflicts.models import Conflict, StudyResults, type_words
from conflicts.review_context import BULK_BUTTONS, review_context
from conflicts.services import review_dismiss
from conflicts.summary_context import REPORT_SCOPE, summary_extras
from video_ingest.models import Study
from video_ingest.selectors import study_get

PLOTLY_JS = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
PLOTLY_VERSION = plotly.__version__
REPORT_ROWS = 500
_PLOTLY_BODY: dict[bool, bytes] = {}
_PLOTLY_LOCK = threading.Lock()


@login_not_required
@require_GET
def plotly_js(request: HttpRequest) -> HttpResponse:
    """plotly.min.js from the installed plotly package, gzipped when the browser takes it, cached a year."""
    zipped = "gzip" in request.headers.get("Accept-Encoding", "")
    with _PLOTLY_LOCK:
        if zipped not in _PLOTLY_BODY:
            raw = PLOTLY_JS.read_bytes()
            _PLOTLY_BODY[zipped] = gzip.compress(raw, compresslevel=6) if zipped else raw
    # The URL carries plotly's version (``?v=``): kept a year, and a 304 when the browser asks again anyway.
    etag = f'"plotly-{PLOTLY_VERSION}{"-gzip" if zipped else ""}"'
    response = cached_response(
        request,
        _PLOTLY_BODY[zipped],
        etag=etag,
        content_type="text/javascript; charset=utf-8",
        immutable=True,
        Vary="Accept-Encoding",
    )
    if zipped and response.status_code == 200:
        response["Content-Encoding"] = "gzip"
    response["Cache-Control"] = "public, max-age=31536000, immutable"  # the same file for everyone
    return response


def _context(study: Study, results: StudyResults | None, **extra: Any) -> dict[str, Any]:
    return {"study": study, "site": study.site, "results": results, "plotly_version": PLOTLY_VERSION, **extra}


def _no_results(request: HttpRequest, study: Study, results: StudyResults | None) -> HttpResponseBase | None:
    if sel.has_results(study=study, results=results):
        return None
    return render(request, "conflicts/no_results.html", _context(study, results))


def _frame(study: Study) -> plots.PlotFrame:
    return plots.plot_frame(sel.plan_backdrop(site=study.site))


def _heatmap(study: Study, conflicts: Any) -> dict[str, Any]:
    rows = list(conflicts.values("pk", "x", "y", "conflict_type", "ttc", "severity", "t_min_ttc"))
    labels = [
        f"{plots.plot_text(type_words(r['conflict_type']))} · {r['severity']}<br>"
        f"TTC {r['ttc'] if r['ttc'] is not None else '–'} s · {sel.clock_label(study, r['t_min_ttc'])}"
        for r in rows
    ]
    return plots.conflict_heatmap_figure(
        frame=_frame(study),
        x=np.array([r["x"] for r in rows], dtype=float),
        y=np.array([r["y"] for r in rows], dtype=float),
        labels=labels,
        links=[reverse("conflict-detail", args=[r["pk"]]) for r in rows],
        zones=sel.site_zones(site=study.site),
        types=[type_words(r["conflict_type"]) for r in rows],
        severities=[r["severity"] for r in rows],
    )


# --- 1. Overview -------------------------------------------------------------------------------


def study_results(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    if (empty := _no_results(request, study, results)) is not None:
        return empty
    sel.trajectory_store_warm(results=results)  # built while the browser loads plotly.js
    counts = sel.class_counts(study=study)
    return render(
        request,
        "conflicts/results.html",
        _context(
            study,
            results,
            counts=counts,
            n_tracks=sum(c["n"] for c in counts),
            lists=sel.listing_counts(study=study),
            plan=sel.plan_backdrop(site=study.site),
            heatmap=_heatmap(study, sel.conflicts_in_scope(study=study, scope="not_rejected")),
        ),
    )


def _gzipped_json(request: HttpRequest, payload: dict[str, Any]) -> HttpResponse:
    """JSON, gzipped when the browser takes it (the overview is megabytes of base64 arrays), with an ETag of its
    content: a browser that has it gets a 304 instead of the megabytes again."""
    body = json.dumps(payload, separators=(",", ":")).encode()
    zipped = "gzip" in request.headers.get("Accept-Encoding", "") and len(body) > 1_000
    etag = f'"{hashlib.sha256(body).hexdigest()[:20]}{"-gzip" if zipped else ""}"'
    if etag_matches(request, etag):
        return cached_response(request, b"", etag=etag, content_type="application/json", immutable=False)
    response = cached_response(
        request,
        gzip.compress(body, compresslevel=1) if zipped else body,
        etag=etag,
        content_type="application/json",
        immutable=False,
        Vary="Accept-Encoding",
    )
    if zipped:
        response["Content-Encoding"] = "gzip"
    return response


def study_results_data(request: HttpRequest, study_id: int) -> HttpResponse:
    """The overview figure (downsampled trajectories) and what the replay slider needs."""
    study = study_get(user=request.user, study_id=study_id)
    try:
        store = sel.trajectory_store(results=sel.results_of(study=study))
    except sel.ResultsFileError as exc:
        return JsonResponse({"figure": None, "message": str(exc)})
    if store is None or not len(store.overview["t"]):
        return JsonResponse({"figure": None, "message": "This study has no trajectories file yet."})
    ov = store.overview
    try:
        movements = sel.movement_paths(results=sel.results_of(study=study))
    except sel.ResultsFileError:
        movements = ()  # the trajectories are still worth drawing
    figure = plots.overview_figure(
        movements=movements,
        frame=_frame(study),
        track=ov["track"],
        track_ids=store.track_ids,
        track_class=store.track_class,
        t=ov["t"],
        x=ov["x"],
        y=ov["y"],
        speed=ov["speed"],
        **request_speed_unit(request).plot_args(),
    )
    t = ov["t"]
    step = float(np.median(np.diff(t)[ov["track"][1:] == ov["track"][:-1]])) if len(t) > 1 else 0.5
    start = sel.study_start(study)
    return _gzipped_json(
        request,
        {
            "figure": figure,
            "points": len(t),
            "tracks": len(store.track_ids),
            "replay": {
                "t_min": float(t.min()),
                "t_max": float(t.max()),
                "step": max(step, 0.1),
                "start_s": start.hour * 3600 + start.minute * 60 + start.second,
            },
        },
    )


# --- 2. Conflict table -------------------------------------------------------------------------


def _query_with(params: QueryDict, **changes: Any) -> str:
    query = params.copy()
    for key, value in changes.items():
        query.pop(key, None)
        if value not in (None, ""):
            query[key] = str(value)
    return "?" + urlencode(sorted((k, v) for k, v in query.items() if v != ""))


#: The conflict page's three lists, in ``Conflict.Listing`` order, as its tabs name them.
LIST_TABS = (("conflict", "Conflicts"), ("needs_look", "Needs a look"), ("overlap", "Overlaps"))


def conflict_table(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    if (empty := _no_results(request, study, results)) is not None:
        return empty
    form, query = table_query(request, study)
    sort, listing = sort_of(request.GET), query.listing
    conflicts = sel.conflicts_matching(study=study, query=query)
    counts = sel.listing_counts(study=study)
    per_page = form.cleaned_data.get("per_page") or 50
    page = Paginator(conflicts, per_page).get_page(request.GET.get("page"))
    unit = request_speed_unit(request)  # the reader's unit of speed; the filters stay in m/s
    headers = [
        (
            key,
            label,
            _query_with(request.GET, sort=("-" if sort == key else "") + key, page=None),
            "▲" if sort == key else "▼" if sort == "-" + key else "",
        )
        for key, label in (
            ("time", "Time"),
            ("type", "Type"),
            ("movement", "Movements"),
            ("zone", "Zone"),
            ("ttc", "Min TTC (s)"),
            ("pet", "PET (s)"),
            ("max_s", f"MaxS ({unit.label})"),
            ("delta_s", f"ΔS ({unit.label})"),
            ("severity", "Severity"),
            ("review", "Review"),
        )
    ]
    return render(
        request,
        "conflicts/conflict_table.html",
        _context(
            study,
            results,
            form=form,
            page=page,
            headers=headers,
            listing=listing,
            lists=[
                (value, label, counts[value], _query_with(request.GET, listing=value, page=None))
                for value, label in LIST_TABS
            ],
            total=counts[listing],
            rows=sel.conflict_rows(study=study, conflicts=page.object_list, results=results),
            page_links={
                "first": _query_with(request.GET, page=1),
                "last": _query_with(request.GET, page=page.paginator.num_pages),
                "previous": _query_with(request.GET, page=page.previous_page_number()) if page.has_previous() else "",
                "next": _query_with(request.GET, page=page.next_page_number()) if page.has_next() else "",
            },
            export_query=_query_with(request.GET, page=None, sort=None, per_page=None, scope="all"),  # the rows shown
            nav_query=selection_query(request.GET),
            table_link=selection_query(request.GET, listing=listing),
            bulk_decisions=BULK_BUTTONS,
        ),
    )


# --- 3. One conflict ---------------------------------------------------------------------------


def conflict_or_alias(request: HttpRequest, pk: int, *, posting: bool = False) -> Conflict | HttpResponseBase:
    """The conflict; for a key a re-analysis retired, the event it became (a redirect, or for a review POST the
    conflict itself) or, when the event is gone, the study page saying so (another team's key: 404)."""
    try:
        return sel.conflict_get(user=request.user, pk=pk)
    except Http404:
        alias = sel.conflict_alias_get(user=request.user, pk=pk)
        if alias is None:
            raise
    if alias.conflict is not None:
        if not posting:
            return redirect("conflict-detail", conflict_pk=alias.conflict.pk)
        messages.info(request, f"The study was re-analysed: this is now conflict {alias.conflict.conflict_id}.")
        return alias.conflict
    messages.warning(request, sel.gone_words(alias, posting=posting))
    return redirect("study-detail", study_id=alias.study_id)


def conflict_detail(request: HttpRequest, conflict_pk: int) -> HttpResponseBase:
    conflict = conflict_or_alias(request, conflict_pk)
    if not isinstance(conflict, Conflict):
        return conflict
    study = conflict.study
    results = sel.results_of(study=study)
    types = sel.type_choices(study=study)
    try:
        extras = sel.conflict_extras(results=results).get(str(conflict.conflict_id), {})
    except sel.ResultsFileError:
        extras = {}
    return render(
        request,
        "conflicts/conflict_detail.html",
        _context(
            study,
            results,
            conflict=conflict,
            clock=sel.clock_label(study, conflict.t_min_ttc),
            extras=extras,
            figures=conflict_figures(conflict, results, frame=_frame(study), unit=request_speed_unit(request)),
            history=sel.conflict_history(conflict=conflict),
            neighbours=sel.conflict_neighbours(conflict=conflict, query=table_query(request, study)[1]),
            nav_query=selection_query(request.GET),
            table_link=selection_query(request.GET, listing=conflict.listing),
            types=types,  # the choices the type form offers (what the review service accepts)
            type_options=[(t, type_words(t)) for t in types],
            **review_context(request, conflict),
            **_evidence_context(conflict),
        ),
    )


def _evidence_context(conflict: Conflict) -> dict[str, Any]:
    evidence, jobs = sel.conflict_evidence(conflict=conflict), sel.evidence_jobs(conflict=conflict)
    ready = [e.evidence for e in evidence if e.evidence is not None]
    window = (ready[0].t_to - ready[0].t_from) / 2 if ready else 0.0
    return {
        "evidence": evidence,
        "evidence_jobs": jobs,
        "evidence_ready": bool(ready),
        "evidence_missing": any(e.clip is not None and e.evidence is None for e in evidence),
        "evidence_running": any(not j.is_finished for j in jobs),
        "evidence_window": f"{window:.3f}",
        "evidence_span": f"{2 * window:.3f}",
        "evidence_fps": f"{ready[0].fps:g}" if ready else "10",
    }


@require_POST
def unmatched_review_dismiss(request: HttpRequest, decision_pk: int) -> HttpResponseBase:
    """Take a review that matches no conflict any more off the study page (the decision itself is kept)."""
    decision = sel.unmatched_review_get(user=request.user, pk=decision_pk)
    review_dismiss(decision=decision, user=signed_in_user(request))
    messages.success(request, f"Dismissed: {decision.get_decision_display()} of {decision.snapshot_clock} (kept).")
    return redirect("study-detail", study_id=decision.study_id)


# --- 4. One road user --------------------------------------------------------------------------


def track_detail(request: HttpRequest, study_id: int, track_id: str) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    track = sel.track_get(study=study, track_id=track_id)
    results = sel.results_of(study=study)
    figures: dict[str, Any] = {}
    problem, series = "", None
    unit = request_speed_unit(request)
    try:
        store = sel.trajectory_store(results=results)
        series = store.series(track.track_id) if store is not None else None
    except sel.ResultsFileError as exc:
        problem = str(exc)
    if series is not None and len(series):
        figures["path"] = plots.track_path_figure(
            frame=_frame(study),
            t=series.t,
            x=series.x,
            y=series.y,
            speed=series.speed,
            road_user_class=track.road_user_class,
            **unit.plot_args(),
        )
        figures["profiles"] = plots.track_profiles_figure(
            t=series.t, speed=series.speed, accel=series.accel, **unit.plot_args()
        )
        if series.cameras is not None:
            figures["cameras"] = plots.camera_timeline_figure(t=series.t, cameras=series.cameras)
    return render(
        request,
        "conflicts/track_detail.html",
        _context(
            study,
            results,
            track=track,
            figures=figures,
            problem=problem,
            steps=len(series) if series else 0,
            cameras=[c for c in track.cameras.replace(";", ",").split(",") if c.strip()],
            conflicts=sel.track_conflicts(track=track),
        ),
    )


# --- 5. Summary and the printable report -------------------------------------------------------


def scope_of(request: HttpRequest, default: str = "not_rejected") -> str:
    scope = request.GET.get("scope", default)
    return scope if scope in sel.SCOPES else default


def _summary_context(study: Study, scope: str) -> dict[str, Any]:
    summary = sel.study_summary(study=study, scope=scope)
    return {
        **summary_extras(study=study, summary=summary, scope=scope),
        "summary": summary,
        "scope": scope,
        "scopes": sel.SCOPES,
        "period_labels": sel.period_labels(),
        "boxplot": (
            plots.ttc_boxplot_figure(groups={type_words(k): v for k, v in summary.ttc_by_type.items()})
            if summary.ttc_by_type
            else None
        ),
    }


def study_summary_view(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    if (empty := _no_results(request, study, results)) is not None:
        return empty
    context = _context(study, results, **_summary_context(study, scope_of(request)))
    return render(request, "conflicts/summary.html", context)


def study_report(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    if (empty := _no_results(request, study, results)) is not None:
        return empty
    scope = scope_of(request, default=REPORT_SCOPE)  # what an engineer confirmed, unless asked otherwise
    conflicts = sel.conflicts_in_scope(study=study, scope=scope).order_by("t_min_ttc", "conflict_id")
    counts = sel.class_counts(study=study)
    return render(
        request,
        "conflicts/report.html",
        _context(
            study,
            results,
            **_summary_context(study, scope),
            counts=counts,
            n_tracks=sum(c["n"] for c in counts),
            rows=sel.conflict_rows(study=study, conflicts=conflicts[:REPORT_ROWS], results=results),
            n_rows=conflicts.count(),
            report_rows=REPORT_ROWS,
            heatmap=_heatmap(study, conflicts),
        ),
    )


# --- 6. Downloads ------------------------------------------------------------------------------
