"""Reading a rendered page in the page tests: a table's cells and a figure's JSON, as the browser would get them."""

from __future__ import annotations

import json
import re
from typing import Any


def table_rows(html: str, table_id: str) -> list[list[str]]:
    """The text of each cell of each body row of the table ``table_id`` (tags removed, whitespace collapsed)."""
    match = re.search(rf'<table[^>]*id="{table_id}".*?<tbody>(.*?)</tbody>', html, re.S)
    assert match, f"no table {table_id!r} on the page"
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", match.group(1), re.S)
    cells = [re.findall(r"<td[^>]*>(.*?)</td>", row, re.S) for row in rows]
    return [[re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", c)).strip() for c in row] for row in cells]


def page_figure(html: str, name: str) -> dict[str, Any]:
    """The plotly figure the page embeds as the JSON script ``name``."""
    match = re.search(rf'<script id="{name}" type="application/json">(.*?)</script>', html, re.S)
    assert match, f"no figure {name!r} on the page"
    figure: dict[str, Any] = json.loads(match.group(1))
    return figure
