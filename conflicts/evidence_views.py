"""The conflict page's video evidence: ask for it to be rendered, and stream the files.

Evidence files are served with HTTP range support (``206 Partial Content``), which browsers use
to seek in a ``<video>``; every lookup is scoped to the user's teams (404 otherwise).
"""

from __future__ import annotations

import re
from collections.abc import Iterator

from django.contrib import messages
from django.core.exceptions import ValidationError
from django.db.models.fields.files import FieldFile
from django.http import Http404, HttpRequest, HttpResponse, JsonResponse, StreamingHttpResponse
from django.http.response import HttpResponseBase
from django.shortcuts import get_object_or_404, redirect
from django.urls import reverse
from django.views.decorators.http import require_GET, require_POST

from accounts.selectors import signed_in_user
from config.http_cache import REVALIDATE, conditional_response
from conflicts import selectors as sel
from conflicts.models import ConflictEvidence
from conflicts.services import evidence_request
from video_ingest.selectors import studies_visible_to

RANGE = re.compile(r"^bytes=(\d*)-(\d*)$")
CHUNK = 256 * 1024


@require_POST
def conflict_evidence_request(request: HttpRequest, conflict_pk: int) -> HttpResponseBase:
    """Queue the conflict's evidence (or find the job already at it).

    A form post is redirected back to the page with a message; a request that accepts JSON (the
    conflict page asks by itself when it is first opened with evidence missing, static/js/jobs.js) gets
    ``{"status": "coming", "job_id", "message"}``, or 400 with ``{"error"}``.
    """
    conflict = sel.conflict_get(user=request.user, pk=conflict_pk)
    wants_json = "application/json" in request.headers.get("Accept", "")
    try:
        job = evidence_request(conflict=conflict, user=signed_in_user(request))
    except ValidationError as exc:
        if wants_json:
            return JsonResponse({"error": " ".join(exc.messages)}, status=400)
        messages.error(request, " ".join(exc.messages))
        return redirect(reverse("conflict-detail", args=[conflict_pk]) + "#evidence")
    message = f"Coming: the video evidence is being rendered (job #{job.pk}); it appears here when it is ready."
    if wants_json:
        return JsonResponse({"status": "coming", "job_id": job.pk, "message": message})
    messages.info(request, message)
    return redirect(reverse("conflict-detail", args=[conflict_pk]) + "#evidence")


@require_GET
def evidence_file(request: HttpRequest, evidence_pk: int) -> HttpResponseBase:
    evidence = get_object_or_404(
        ConflictEvidence.objects.filter(study__in=studies_visible_to(user=request.user)), pk=evidence_pk
    )
    if not evidence.video:
        raise Http404("This evidence has no video.")
    # Revalidated by its ETag (what it was rendered from, and the file): a reviewer coming back to a conflict
    # gets a 304, not the megabytes again; a re-render changes the tag.
    return conditional_response(
        request,
        etag=f'"{evidence.fingerprint[:16]}-{evidence.video.size}"',
        cache_control=REVALIDATE,
        respond=lambda: ranged_file_response(request, evidence.video, content_type="video/webm"),
    )


def _chunks(field: FieldFile, start: int, length: int) -> Iterator[bytes]:
    with field.open("rb") as handle:
        handle.seek(start)
        left = length
        while left > 0:
            data = handle.read(min(CHUNK, left))
            if not data:
                return
            left -= len(data)
            yield data


def ranged_file_response(request: HttpRequest, field: FieldFile, *, content_type: str) -> HttpResponseBase:
    """The whole file (200) or the single byte range the ``Range`` header asks for (206, or 416)."""
    size = field.size
    match = RANGE.match(request.headers.get("Range", "").strip())
    if not match or not (match[1] or match[2]):
        whole = StreamingHttpResponse(_chunks(field, 0, size), content_type=content_type)
        whole["Content-Length"] = str(size)
        whole["Accept-Ranges"] = "bytes"
        return whole
    if match[1]:
        start, end = int(match[1]), min(int(match[2]) if match[2] else size - 1, size - 1)
    else:  # "bytes=-N": the last N bytes
        start, end = max(0, size - int(match[2])), size - 1
    if start >= size or start > end:
        refused = HttpResponse(status=416)
        refused["Content-Range"] = f"bytes */{size}"
        return refused
    length = end - start + 1
    response = StreamingHttpResponse(_chunks(field, start, length), status=206, content_type=content_type)
    response["Content-Range"] = f"bytes {start}-{end}/{size}"
    response["Content-Length"] = str(length)
    response["Accept-Ranges"] = "bytes"
    return response
