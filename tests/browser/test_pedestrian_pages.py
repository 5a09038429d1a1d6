"""In Chromium, under the Content-Security-Policy: a pedestrian conflict shows its orientation track and "looked
toward the vehicle n s before stepping out"; the study's pedestrians page and the site's activity map draw."""

from __future__ import annotations

import pytest

from conflicts.models import Conflict
from tests.attention_factory import build_attention_results
from tests.browser.actions import WATCH, _until, log_in
from tests.results_factory import CID

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_pedestrian_conflict_and_the_activity_maps(strict_page, owner, study) -> None:
    build_attention_results(study)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    log_in(page, owner.username)
    page.goto(f"/conflicts/{conflict.pk}/")
    _until(page, "document.querySelector('#attention-plot').dataset.ready === '1'")
    assert page.locator("#attention-sentence").inner_text() == "looked toward the vehicle 0.8 s before stepping out"
    assert page.locator("#attention-level").inner_text() == "Risk"
    names = page.evaluate("document.querySelector('#attention-plot').data.map(t => t.name)")
    assert names[:3] == ["bearing to the vehicle", "body heading", "head heading"]
    page.click("#tab-pedestrians")
    page.wait_for_url(f"**/studies/{study.pk}/pedestrians/")
    _until(page, "document.querySelector('#activity-plot').dataset.ready === '1'")
    assert "looked before stepping out: 100%" in page.locator("#crosswalk-attention").inner_text()
    kinds = page.evaluate("document.querySelector('#activity-plot').data.map(t => t.type)")
    assert kinds == ["heatmap", "scatter"]
    page.click("#site-activity-link")
    page.wait_for_url(f"**/sites/{study.site_id}/activity/")
    _until(page, "document.querySelector('#activity-plot').dataset.ready === '1'")
    assert "All 1 analysed study" in page.locator("#site-activity-intro").inner_text()
    assert page.evaluate("window.__violations") == []
    assert errors == []
