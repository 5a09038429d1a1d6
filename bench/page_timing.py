"""Timing one page request through Django's test client, shared by the page benchmarks.

Imported as a sibling module (``bench/`` is the first entry of ``sys.path`` when a benchmark runs as
``python bench/<name>.py``); it imports nothing from Django itself, so importing it sets nothing up.
"""

from __future__ import annotations

import time
from typing import Any


def timed_get(client: Any, url: str) -> tuple[float, bytes]:
    """Wall seconds of one GET of ``url`` (the whole request: view, queries, template) and its body.

    Raises AssertionError when the page does not answer 200, so a broken page is never timed as fast."""
    start = time.perf_counter()
    response = client.get(url)
    body = response.content
    assert response.status_code == 200, (url, response.status_code)
    return time.perf_counter() - start, body
