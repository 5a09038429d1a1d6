"""The app's CSV downloads: one response for all of them."""

from __future__ import annotations

from django.http import HttpResponse
from django.utils.http import content_disposition_header

from core.spreadsheet import BOM


def csv_response(text: str, name: str) -> HttpResponse:
    """``text`` as a CSV attachment named ``name``; every CSV the app serves starts with UTF-8's byte-order mark
    (core/spreadsheet.py), added here unless ``text`` has it."""
    body = text if text.startswith(BOM) else BOM + text
    response = HttpResponse(body, content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = content_disposition_header(True, name)
    return response
