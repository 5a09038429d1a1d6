"""In Chromium, under the Content-Security-Policy: a study's Crossings tab draws its crossings and flows on the
plan and downloads its crossings CSV, and leads to the site's hot spots (issue 19, items 1 and 5)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.browser.actions import WATCH, log_in
from tests.crossings_factory import crossing_study

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

READY = "[...document.querySelectorAll('[data-figure]')].every(el => el.dataset.ready === '1')"


def test_the_pedestrians_tab_and_the_site_hot_spots(strict_page, owner, study) -> None:
    crossing_study(study)
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/crossings/")
    page.wait_for_function(READY)
    legend = page.evaluate("[...document.querySelectorAll('#crossings-figure .legendtext')].map(e => e.textContent)")
    assert legend == ["on a crosswalk (3)", "near a crosswalk (1)", "away from the crosswalks (4)"]
    assert page.locator("#crossings-table tbody tr").count() == 8
    assert page.locator("#od-matrix tbody tr").count() >= 3
    with page.expect_download() as download:
        page.click("#download-crossings")
    text = Path(download.value.path()).read_text(encoding="utf-8-sig")
    assert text.splitlines()[0].startswith("track_id,t_start,t_end,kind,crosswalk,direction,wait_s,speed")
    assert len(text.splitlines()) == 9
    page.click("#site-crossings-link")
    page.wait_for_url(f"**/sites/{study.site.pk}/crossings/")
    page.wait_for_function(READY)
    assert page.locator("#hot-spot-table tbody tr").count() == 1
    texts = "[...document.querySelectorAll('#hot-spots-figure .textpoint text')].map(t => t.textContent)"
    labels = page.evaluate(texts)
    assert "#1: 3" in labels
    assert page.evaluate("window.__violations") == []
    assert errors == []
