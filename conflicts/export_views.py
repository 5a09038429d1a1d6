"""The downloads of a study's results: the conflict table and its other two lists, the SSAM listing, trajectories
and summary as CSV (spreadsheet-safe, with UTF-8's byte-order mark: conflicts/exports.py, core/spreadsheet.py),
and the Traffic Intelligence SQLite file.

One default scope for every download of conflicts: **all but rejected** (``scope=not_rejected``), as the summary
page and its CSV; ``scope=confirmed`` and ``scope=all`` (every flag, rejected too) on each. The conflict table's
own "download these rows" link says ``scope=all`` and its filters, so it gives the rows the table shows."""

from __future__ import annotations

import dataclasses
import io
import itertools
import tempfile
from pathlib import Path

from django.http import FileResponse, Http404, HttpRequest, HttpResponse, StreamingHttpResponse
from django.http.response import HttpResponseBase
from django.utils.http import content_disposition_header
from django.utils.text import slugify

from conflicts import selectors as sel
from conflicts.downloads import csv_response
from conflicts.exports import write_conflicts_csv, write_ssam_csv, write_summary_csv, write_traffic_intelligence
from conflicts.filters import ConflictFilterForm, listing_of
from conflicts.models import Conflict
from conflicts.views import scope_of
from core.measures import LIST_FILES
from core.spreadsheet import BOM, safe_csv_chunks
from video_ingest.models import Study
from video_ingest.selectors import study_get

#: What each scope adds in front of a download's name (the default, all but rejected, nothing).
SCOPE_NAMES = {"not_rejected": "", "confirmed": "confirmed-", "all": "all-flagged-"}


def _filename(study: Study, what: str) -> str:
    return f"{slugify(study.site.name)}-{slugify(study.name)}-{what}"


def export_conflicts_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    """The conflict table in a scope (default all but rejected; module docstring) and the table's filters (same
    query string); ``listing=needs_look`` / ``overlap``: that list instead, with its ``reason`` column."""
    study = study_get(user=request.user, study_id=study_id)
    form = ConflictFilterForm(request.GET, **sel.conflict_filter_choices(study=study))
    listing = listing_of(request)
    scope = scope_of(request)
    query = dataclasses.replace(form.query("time"), listing=listing)
    if scope == "confirmed":
        query = dataclasses.replace(query, review_status=Conflict.Review.CONFIRMED)
    conflicts = sel.conflicts_matching(study=study, query=query)
    if scope == "not_rejected":
        conflicts = conflicts.exclude(review_status=Conflict.Review.REJECTED)
    buffer = io.StringIO()
    write_conflicts_csv(
        study=study,
        conflicts=conflicts,
        results=sel.results_of(study=study),
        target=buffer,
        with_reason=listing != Conflict.Listing.CONFLICT,
    )
    what = LIST_FILES.get(listing, "conflicts.csv")
    return csv_response(buffer.getvalue(), _filename(study, SCOPE_NAMES[scope] + what))


def export_ssam_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    """The conflict table (in a scope, default all but rejected) as SSAM 3.0's conflict listing."""
    study = study_get(user=request.user, study_id=study_id)
    scope = scope_of(request)
    buffer = io.StringIO()
    write_ssam_csv(
        study=study,
        conflicts=sel.conflicts_in_scope(study=study, scope=scope).order_by("t_min_ttc", "conflict_id"),
        results=sel.results_of(study=study),
        trj_file=_filename(study, "trajectories.csv"),
        target=buffer,
    )
    return csv_response(buffer.getvalue(), _filename(study, SCOPE_NAMES[scope] + "ssam-conflicts.csv"))


def export_trajectories_csv(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    if results is None or not results.trajectories:
        raise Http404("This study has no trajectories file yet.")
    # The stored file is the analysis's own (camera names as they are); the download is escaped for
    # spreadsheets row by row as it streams (core.spreadsheet), in constant memory.
    stored = io.TextIOWrapper(results.trajectories.open("rb"), encoding="utf-8-sig", newline="")
    response = StreamingHttpResponse(
        itertools.chain([BOM], safe_csv_chunks(stored)), content_type="text/csv; charset=utf-8"
    )
    response["Content-Disposition"] = content_disposition_header(True, _filename(study, "trajectories.csv"))
    return response


def export_summary_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    study = study_get(user=request.user, study_id=study_id)
    scope = scope_of(request)
    buffer = io.StringIO()
    write_summary_csv(study=study, scope=scope, target=buffer)
    return csv_response(buffer.getvalue(), _filename(study, f"summary-{scope}.csv"))


def export_traffic_intelligence(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """The Traffic Intelligence SQLite file: every road user and the conflicts in a scope (default all but
    rejected), or (``scope=confirmed``) confirmed conflicts and their road users only."""
    study = study_get(user=request.user, study_id=study_id)
    scope = scope_of(request)
    confirmed = scope == "confirmed"
    conflicts = sel.conflicts_in_scope(study=study, scope=scope)
    folder = Path(tempfile.mkdtemp(prefix="ti-export-"))
    path = folder / "export.sqlite"
    try:
        write_traffic_intelligence(
            study=study, conflicts=conflicts, results=sel.results_of(study=study), path=path, all_tracks=not confirmed
        )
    except sel.ResultsFileError as exc:
        path.unlink(missing_ok=True)
        folder.rmdir()
        return HttpResponse(str(exc), status=409, content_type="text/plain; charset=utf-8")
    handle = path.open("rb")
    path.unlink()  # the open handle keeps the data until the response is sent
    folder.rmdir()
    name = _filename(study, SCOPE_NAMES[scope] + "traffic-intelligence.sqlite")
    return FileResponse(handle, as_attachment=True, filename=name, content_type="application/vnd.sqlite3")
