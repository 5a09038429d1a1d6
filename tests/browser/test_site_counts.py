"""In Chromium, under the Content-Security-Policy: from the site's page to its counts and rates over all its
studies, a change of the review scope, and the CSV download (issue 18, item 5); the time of day by the local
clock over studies of three days, drawn, its interval changed and its CSV downloaded."""

from __future__ import annotations

import datetime as dt
import os
from pathlib import Path

import pytest

from tests.browser.actions import WATCH, _until, log_in
from tests.site_counts_factory import HOUR_A, add_conflict, counted_study, two_studies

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
    page.wait_for_url("**/counts/?scope=confirmed&interval=15")  # the time of day's interval is kept
    assert page.locator("#site-total-row td").nth(5).inner_text() == "0"
    with page.expect_download() as download:
        page.click("#download-site-counts")
    text = Path(download.value.path()).read_text(encoding="utf-8-sig")
    assert text.splitlines()[0].startswith("study,recorded_on,start_time,observed_s")
    assert len(text.splitlines()) == 4  # two studies and the site's row
    assert page.evaluate("window.__violations") == []
    assert errors == []


def test_the_time_of_day_chart_by_the_local_clock(strict_page, owner, site) -> None:
    """Studies of Tuesday and Wednesday at 07:00 and Thursday at 16:10: conflicts stacked by severity above the
    entering vehicles on one clock axis; 60-minute intervals; the CSV of what is shown."""
    two_studies(site, owner)
    c = counted_study(site, owner, "C Thursday", dt.date(2026, 3, 12), HOUR_A, (0.0, 3600.0), start=dt.time(16, 10))
    add_conflict(c, 9, 1000.0, "rear_end", ("car", "car"), ("EB through", "EB through"), severity="conflict")
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    page.set_viewport_size({"width": 1280, "height": 900})
    log_in(page, owner.username)
    page.goto(f"/sites/{site.pk}/counts/")
    plot = "document.querySelector('#site-time-of-day-plot')"
    _until(page, f"{plot}.dataset.ready === '1'")
    traces = page.evaluate(f"{plot}.data.map(t => [t.name, t.yaxis || 'y', t.x.length])")
    assert traces == [["serious", "y", 41], ["conflict", "y", 41], ["entering vehicles", "y2", 41]]
    assert page.evaluate(f"{plot}._fullLayout.barmode") == "stack"
    # Two panels on one clock axis: the conflicts above the entering vehicles.
    top, bottom = page.evaluate(f"[{plot}._fullLayout.yaxis.domain, {plot}._fullLayout.yaxis2.domain]")
    assert bottom[1] < top[0]
    drawn = page.evaluate(f"{plot}.querySelectorAll('.barlayer .point path').length")
    assert drawn >= 8, "bars are drawn"  # 07:00 serious + conflict, 07:15 conflict, 16:30, the vehicles' bars
    assert page.locator("#site-time-of-day-table tbody tr").count() == 8
    assert "C Thursday starts off the quarter-hour" in page.locator("#time-of-day-off-grid").inner_text()
    if folder := os.environ.get("SITE_COUNTS_SCREENSHOT_DIR"):  # for a person to look at the chart
        page.locator("#site-time-of-day").screenshot(path=str(Path(folder) / "site-time-of-day.png"))
    page.select_option("#interval", "60")
    page.click("#interval-form button[type=submit]")
    page.wait_for_url("**/counts/?scope=not_rejected&interval=60")
    _until(page, f"{plot}.dataset.ready === '1'")
    first = page.locator("#site-time-of-day-table tbody tr").first.locator("td").all_inner_texts()
    assert first == ["07:00–08:00", "2", "1 h 30 min", "2", "2", "4", "60", "20", "66.67"]
    assert page.evaluate(f"{plot}.data[0].x") == [f"{h:02d}:00" for h in range(7, 18)]
    with page.expect_download() as download:
        page.click("#download-site-time-of-day")
    assert download.value.suggested_filename.endswith("time-of-day-60min.csv")
    lines = Path(download.value.path()).read_text(encoding="utf-8-sig").splitlines()
    assert lines[0].startswith("clock_start,interval_s,studies,observed_s,serious,conflict,total")
    assert [line[:8] for line in lines[1:]] == ["07:00:00", "16:00:00", "17:00:00"]
    assert page.evaluate("window.__violations") == []
    assert errors == []
