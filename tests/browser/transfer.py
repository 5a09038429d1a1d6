"""Bytes a page costs the network in Chromium, first visit and repeat visit (a helper module, not a test module).

Counted as DevTools counts "transferred": each response's ``encodedDataLength`` from the Chrome DevTools
Protocol (headers and body as they came over the wire, compressed where they were; 0 for what the browser
took from its cache without asking). Shared by tests/browser/test_page_weight.py and bench/pages.py.
"""

from __future__ import annotations

from collections.abc import Callable


class Transfers:
    """Listens to one page's network through CDP; :meth:`visit` counts the bytes of one navigation."""

    def __init__(self, page) -> None:
        self.page = page
        self.cdp = page.context.new_cdp_session(page)
        self.cdp.send("Network.enable")
        self._urls: dict[str, str] = {}
        self.bytes_by_url: dict[str, int] = {}
        self.cdp.on("Network.requestWillBeSent", lambda e: self._urls.__setitem__(e["requestId"], e["request"]["url"]))
        self.cdp.on("Network.loadingFinished", self._finished)

    def _finished(self, event: dict) -> None:
        url = self._urls.get(event["requestId"], "?")
        self.bytes_by_url[url] = self.bytes_by_url.get(url, 0) + int(event.get("encodedDataLength", 0))

    def visit(self, go: Callable[[], object], settle_ms: int = 1500) -> int:
        """Bytes transferred while ``go()`` runs (a navigation and its wait for the page's own readiness), and a
        moment after for late loads (not "networkidle": a ``<video preload>`` may hold its connection open)."""
        self.bytes_by_url = {}
        go()
        self.page.wait_for_timeout(settle_ms)
        return sum(self.bytes_by_url.values())

    def clear_cache(self) -> None:
        self.cdp.send("Network.clearBrowserCache")

    def largest(self, n: int = 5) -> list[tuple[str, int]]:
        """The last visit's ``n`` heaviest URLs (for a failure message)."""
        return sorted(self.bytes_by_url.items(), key=lambda item: -item[1])[:n]
