"""In Chromium, under the Content-Security-Policy: a user switches speeds to km/h from the conflict table and
the page comes back labelled in km/h (issue 17, item 7)."""

from __future__ import annotations

import pytest

from tests.browser.actions import log_in
from tests.results_factory import build_results

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_speed_unit_control_relabels_the_conflict_table(strict_page, owner, north_team, study) -> None:
    build_results(study)
    page = strict_page
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/conflicts/?sort=ttc")
    headers = "#conflict-table thead"
    assert "MaxS (m/s)" in page.inner_text(headers)
    page.select_option("#speed-unit", "km_h")
    with page.expect_navigation():
        page.click("#speed-unit-form button[type=submit]")
    assert page.url.endswith(f"/studies/{study.pk}/conflicts/?sort=ttc"), "back on the same page"
    assert "MaxS (km/h)" in page.inner_text(headers) and "Speeds (km/h)" in page.inner_text(headers)
    assert page.inner_text("#conflict-table tbody tr:first-child .conflict-max-s") == "28.8"
