"""In Chromium, under the Content-Security-Policy: from the site's page to its counts and rates over all its
studies, a change of the review scope, and the CSV download (issue 18, item 5)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.browser.actions import WATCH, log_in
from tests.site_counts_factory import two_studies

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_site_page_leads_to_the_counts_of_all_its_studies(strict_page, owner, site) -> None:
    two_studies(site, owner)
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    log_in(page, owner.username)
    page.goto(f"/sites/{site.pk}/")
    page.click("#site-counts-link")
    page.wait_for_url(f"**/sites/{site.pk}/counts/")
    rows = page.locator("#site-study-table tbody tr")
    assert rows.count() == 3
    total = rows.nth(2).locator("td").all_inner_texts()
    assert total[:8] == ["All studies with counts", "", "1 h 30 min", "60", "20", "4", "2", "66.67"]
    assert page.locator("#rates-table").is_visible() and page.locator("#pair-table tbody tr").count() == 2
    page.select_option("#scope", "confirmed")
    page.click("#scope-form button[type=submit]")
    page.wait_for_url("**/counts/?scope=confirmed")
    assert page.locator("#site-total-row td").nth(5).inner_text() == "0"
    with page.expect_download() as download:
        page.click("#download-site-counts")
    text = Path(download.value.path()).read_text(encoding="utf-8-sig")
    assert text.splitlines()[0].startswith("study,recorded_on,start_time,observed_s")
    assert len(text.splitlines()) == 4  # two studies and the site's row
    assert page.evaluate("window.__violations") == []
    assert errors == []
