"""The plan image as the pages load it: a versioned, cacheable URL, and a display-sized copy behind it.

A site's plan can be a 5 MB PNG; the results pages draw it under every plan plot. They ask for
``/sites/<id>/plan/?v=<hash>`` — the WebP copy of :func:`calibration.plan_image.display_copy`, at most
1600 pixels a side (a tenth of the bytes), with an ETag, so a second page gets a 304 (the hash is of the
original's bytes, so a new plan is a new URL; ``&r=<degrees>`` is the site's ``plan_rotation_deg``, the turn
the copy is drawn with, so a new turn is a new URL too). The plain URL (the site page, the calibration
workbench) is the original, unturned, with an ETag too.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

from django.http import FileResponse, HttpRequest, HttpResponse
from django.http.response import HttpResponseBase
from django.urls import reverse

from calibration.models import Site
from calibration.plan_image import display_copy
from calibration.plan_view import plan_view
from config.http_cache import REVALIDATE, conditional_response

_LOCK = threading.Lock()
#: (file name, size) → version hash; (version, turn) → display copy. A re-uploaded plan has a new name or size.
_VERSIONS: OrderedDict[tuple[str, int], str] = OrderedDict()
_COPIES: OrderedDict[tuple[str, float], bytes] = OrderedDict()
_KEEP = 16


def _remember(store: OrderedDict, key: object, value: object) -> None:
    with _LOCK:
        store[key] = value
        store.move_to_end(key)
        while len(store) > _KEEP:
            store.popitem(last=False)


def _original(site: Site) -> bytes:
    with site.plan_image.open("rb") as handle:
        return handle.read()


def plan_version(site: Site) -> str:
    """The first 16 hex digits of the SHA-256 of the site's plan image (read once per name and size)."""
    key = (site.plan_image.name or "", site.plan_image.size)
    with _LOCK:
        found = _VERSIONS.get(key)
    if found is None:
        found = hashlib.sha256(_original(site)).hexdigest()[:16]
        _remember(_VERSIONS, key, found)
    return found


def display_rotation(site: Site) -> float:
    """The clockwise turn the results plots draw the site's plan with: the pages' (:func:`plan_view`)."""
    return plan_view(site).rotation_deg


def plan_display_url(site: Site) -> str:
    """The URL of the display copy of the site's plan, versioned by its content and by its turn."""
    turn = display_rotation(site)
    return f"{reverse('site-plan', args=[site.pk])}?v={plan_version(site)}" + (f"&r={turn:g}" if turn else "")


def plan_response(request: HttpRequest, site: Site) -> HttpResponseBase:
    """The display copy (turned as the site's plan is shown) when the request names a version (``?v=``), else
    the original; both with an ETag and revalidated on each use (an old version's or turn's URL gets today's
    copy: the turn is the site's, never the query's, so no URL makes the server turn a plan another way)."""
    version = plan_version(site)
    if "v" not in request.GET:  # the original, streamed (it may be tens of megabytes): opened only for a 200
        return conditional_response(
            request,
            etag=f'"{version}"',
            cache_control=REVALIDATE,
            respond=lambda: FileResponse(site.plan_image.open("rb")),
        )
    turn = display_rotation(site)
    # Revalidated (a 304 of a few hundred bytes), not kept without asking: with the plan fresh in Chromium's
    # cache, the conflict page never reached "network idle" (the browser tests' wait; seen with plotly's
    # layout image, Chromium 156), and the saving over a 304 is one round trip. The copy is made only for a
    # 200: a browser holding it costs no decoding of the original.
    return conditional_response(
        request,
        etag=f'"{version}-display"' if not turn else f'"{version}-display-r{turn:g}"',
        cache_control=REVALIDATE,
        respond=lambda: HttpResponse(_display_copy(site, version, turn), content_type="image/webp"),
    )


def _display_copy(site: Site, version: str, turn: float) -> bytes:
    """The display copy of ``site``'s plan at ``version`` turned by ``turn`` degrees (made once, then kept)."""
    with _LOCK:
        copy = _COPIES.get((version, turn))
    if copy is None:
        copy = display_copy(_original(site), rotation_deg=turn)
        _remember(_COPIES, (version, turn), copy)
    return copy
