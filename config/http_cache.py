"""HTTP caching of the files the pages load again and again: an ETag, a Cache-Control, and 304 on a match.

Two kinds of URL (issue 17: a reviewer over a VPN downloaded the 4.7 MB plan on every conflict page):

* **immutable** (plotly.js, whose URL carries its version): kept a year, the browser does not even ask again;
* **revalidated** (the plan, the overview's data, evidence videos): ``private, no-cache`` with the ETag, so the
  browser asks each time and a match is a bodyless 304.

``private`` because every file is behind the log-in: a shared proxy must not keep one team's plan for another.
"""

from __future__ import annotations

from django.http import HttpRequest, HttpResponse

IMMUTABLE = "private, max-age=31536000, immutable"
REVALIDATE = "private, no-cache"


def etag_matches(request: HttpRequest, etag: str) -> bool:
    """Whether the request's ``If-None-Match`` names ``etag`` (a quoted strong or weak tag, or ``*``)."""
    header = request.headers.get("If-None-Match", "")
    tags = {tag.strip().removeprefix("W/") for tag in header.split(",")}
    return "*" in tags or etag in tags


def cached_response(
    request: HttpRequest, body: bytes, *, etag: str, content_type: str, immutable: bool, **headers: str
) -> HttpResponse:
    """``body`` (200) or, when the browser already holds this ``etag`` (a quoted string), a 304 without it."""
    response = HttpResponse(status=304) if etag_matches(request, etag) else HttpResponse(body)
    response["Content-Type"] = content_type
    response["ETag"] = etag
    response["Cache-Control"] = IMMUTABLE if immutable else REVALIDATE
    for name, value in headers.items():
        response[name.replace("_", "-")] = value
    return response
