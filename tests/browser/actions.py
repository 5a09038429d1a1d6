"""What a user does in the browser, shared by the browser tests (a helper module, not a test module)."""

from __future__ import annotations

import time

from tests.conftest import PASSWORD


def log_in(page, username: str) -> None:
    """Open the site, land on the login page, and sign in as ``username`` (every test user has PASSWORD)."""
    page.goto("/")
    assert "/login/" in page.url
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url("**/")


WATCH = """() => { window.__violations = [];
  document.addEventListener('securitypolicyviolation',
    e => window.__violations.push(e.violatedDirective + ' ' + e.blockedURI)); }"""


def _open(page, url: str) -> None:
    page.add_init_script(f"({WATCH})()")
    page.goto(url)
    page.wait_for_load_state("networkidle")


def _until(page, expression: str, timeout_s: float = 30.0) -> None:
    """Wait until ``expression`` is true, asked from outside the page (Playwright's own polling wait compiles its
    predicate inside the page, which the policy under test forbids)."""
    deadline = time.monotonic() + timeout_s
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, f"timed out waiting for {expression}"
        time.sleep(0.1)
