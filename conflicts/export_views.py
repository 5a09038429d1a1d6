"""The downloads of a study's results: the conflict table and its other two lists, trajectories and summary as CSV
(spreadsheet-safe: conflicts/exports.py, core/spreadsheet.py), and the Traffic Intelligence SQLite file."""

from __future__ import annotations

import dataclasses
import io
import tempfile
from pathlib import Path

from django.http import FileResponse, Http404, HttpRequest, HttpResponse, StreamingHttpResponse
from django.http.response import HttpResponseBase
from django.utils.http import content_disposition_header
from django.utils.text import slugify

from conflicts import selectors as sel
from conflicts.exports import write_conflicts_csv, write_summary_csv, write_traffic_intelligence
from conflicts.filters import ConflictFilterForm, listing_of
from conflicts.models import Conflict
from conflicts.views import scope_of
from core.measures import LIST_FILES
from core.spreadsheet import safe_csv_chunks
from video_ingest.models import Study
from video_ingest.selectors import study_get


def _filename(study: Study, what: str) -> str:
    return f"{slugify(study.site.name)}-{slugify(study.name)}-{what}"


def export_conflicts_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    """The conflict table, confirmed ones (``scope=confirmed``), or the table's filters (same query string);
    ``listing=needs_look`` / ``overlap``: that list instead, with its ``reason`` column."""
    study = study_get(user=request.user, study_id=study_id)
    form = ConflictFilterForm(request.GET, **sel.conflict_filter_choices(study=study))
    listing = listing_of(request)
    query = dataclasses.replace(form.query("time"), listing=listing)
    if request.GET.get("scope") == "confirmed":
        query = dataclasses.replace(query, review_status=Conflict.Review.CONFIRMED)
    conflicts = sel.conflicts_matching(study=study, query=query)
    buffer = io.StringIO()
    write_conflicts_csv(
        study=study,
        conflicts=conflicts,
        results=sel.results_of(study=study),
        target=buffer,
        with_reason=listing != Conflict.Listing.CONFLICT,
    )
    what = LIST_FILES.get(listing, "conflicts.csv")
    name = _filename(study, ("confirmed-" if request.GET.get("scope") == "confirmed" else "") + what)
    response = HttpResponse(buffer.getvalue(), content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = content_disposition_header(True, name)
    return response


def export_trajectories_csv(request: HttpRequest, study_id: int) -> HttpResponseBase:
    study = study_get(user=request.user, study_id=study_id)
    results = sel.results_of(study=study)
    if results is None or not results.trajectories:
        raise Http404("This study has no trajectories file yet.")
    # The stored file is the analysis's own (camera names as they are); the download is escaped for
    # spreadsheets row by row as it streams (core.spreadsheet), in constant memory.
    stored = io.TextIOWrapper(results.trajectories.open("rb"), encoding="utf-8", newline="")
    response = StreamingHttpResponse(safe_csv_chunks(stored), content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = content_disposition_header(True, _filename(study, "trajectories.csv"))
    return response


def export_summary_csv(request: HttpRequest, study_id: int) -> HttpResponse:
    study = study_get(user=request.user, study_id=study_id)
    scope = scope_of(request)
    buffer = io.StringIO()
    write_summary_csv(study=study, scope=scope, target=buffer)
    response = HttpResponse(buffer.getvalue(), content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = content_disposition_header(True, _filename(study, f"summary-{scope}.csv"))
    return response


def export_traffic_intelligence(request: HttpRequest, study_id: int) -> HttpResponseBase:
    """The Traffic Intelligence SQLite file: every road user, or (``scope=confirmed``) confirmed conflicts only."""
    study = study_get(user=request.user, study_id=study_id)
    confirmed = request.GET.get("scope") == "confirmed"
    conflicts = sel.conflicts_in_scope(study=study, scope="confirmed" if confirmed else "all")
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
    name = _filename(study, "confirmed-traffic-intelligence.sqlite" if confirmed else "traffic-intelligence.sqlite")
    return FileResponse(handle, as_attachment=True, filename=name, content_type="application/vnd.sqlite3")
