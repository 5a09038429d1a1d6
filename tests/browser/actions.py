"""What a user does in the browser, shared by the browser tests (a helper module, not a test module)."""

from __future__ import annotations

from tests.conftest import PASSWORD


def log_in(page, username: str) -> None:
    """Open the site, land on the login page, and sign in as ``username`` (every test user has PASSWORD)."""
    page.goto("/")
    assert "/login/" in page.url
    page.fill("input[name=username]", username)
    page.fill("input[name=password]", PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url("**/")
