"""HTTP caching of the files the pages load again and again: an ETag, a Cache-Control, and 304 on a match.

Two kinds of URL (issue 17: a reviewer over a VPN downloaded the 4.7 MB plan on every conflict page):

* **immutable** (plotly.js, whose URL carries its version): kept a year, the browser does not even ask again;
* **revalidated** (the plan, the overview's data, evidence videos): ``private, no-cache`` with the ETag, so the
  browser asks each time and a match is a bodyless 304.

``private`` because every file is behind the log-in: a shared proxy must not keep one team's plan for another.

:func:`conditional_response` is the one place that answers a conditional GET; :func:`cached_response` is it for
a body already in memory. A file that is streamed (the original plan, an evidence video with its byte ranges)
passes a function that opens it, so a 304 never opens the file.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from django.http import HttpRequest, HttpResponse, HttpResponseNotModified
from django.http.response import HttpResponseBase

IMMUTABLE = "private, max-age=31536000, immutable"
REVALIDATE = "private, no-cache"

Response = TypeVar("Response", bound=HttpResponseBase)


def _opaque(tag: str) -> str:
    """The tag without its weak marker: ``W/"x"`` → ``"x"`` (If-None-Match compares tags weakly)."""
    return tag.strip().removeprefix("W/")


def etag_matches(request: HttpRequest, etag: str) -> bool:
    """Whether the request's ``If-None-Match`` (one tag, a comma-separated list, or ``*``) names ``etag`` (a
    quoted tag, strong or weak): compared weakly, as RFC 9110 §13.1.2 asks, so ``W/"x"`` and ``"x"`` match."""
    header = request.headers.get("If-None-Match", "")
    tags = {_opaque(tag) for tag in header.split(",")}
    return "*" in tags or _opaque(etag) in tags


def conditional_response(
    request: HttpRequest, *, etag: str, cache_control: str, respond: Callable[[], Response]
) -> Response | HttpResponse:
    """A bodyless 304 when the browser already holds ``etag`` (see :func:`etag_matches`), else ``respond()``
    (called only then: it may open, read or render the body); both with the ``ETag`` and ``cache_control``.

    The 304 has no ``Content-Type`` (Django's ``HttpResponseNotModified``): a browser updates its stored
    headers from a 304's, and the default ``text/html`` would stand for a stored video or image."""
    response: Response | HttpResponse = HttpResponseNotModified() if etag_matches(request, etag) else respond()
    response["ETag"] = etag
    response["Cache-Control"] = cache_control
    return response


def cached_response(
    request: HttpRequest, body: bytes, *, etag: str, content_type: str, immutable: bool, **headers: str
) -> HttpResponse:
    """``body`` as ``content_type`` (200) or, when the browser already holds this ``etag`` (a quoted string), a
    304 without it; ``headers`` (``Vary="Accept-Encoding"``; ``_`` for ``-`` in names) on both."""
    response = conditional_response(
        request,
        etag=etag,
        cache_control=IMMUTABLE if immutable else REVALIDATE,
        respond=lambda: HttpResponse(body, content_type=content_type),
    )
    for name, value in headers.items():
        response[name.replace("_", "-")] = value
    return response
