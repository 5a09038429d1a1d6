"""In Chromium, under the Content-Security-Policy: the demo-like study's counts page shows its counts table and
draws the intersection diagram (issue 18)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from jobs.models import Job
from tests.browser.actions import WATCH, _until, log_in
from tests.counts_factory import analyse_demo_like

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_demo_like_study_shows_its_counts_table_and_draws_the_diagram(strict_page, owner, study) -> None:
    assert analyse_demo_like(study).state == Job.State.SUCCEEDED
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    page.set_viewport_size({"width": 1440, "height": 900})  # the screen
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/results/")
    page.click("#tab-counts")
    page.wait_for_url(f"**/studies/{study.pk}/counts/")
    _until(page, "document.querySelector('#counts-plot').dataset.ready === '1'")
    # The table: every approach's movements with their counts, the totals, the pedestrians per crosswalk.
    approaches = page.locator("#vehicle-table tbody tr.series td:first-child").all_inner_texts()
    assert set(approaches) == {"EB", "NB", "WB", "SB"}
    assert page.locator("#vehicle-table tbody tr.total").count() == 2
    assert page.locator("#pedestrian-table tbody tr.series").count() >= 2
    assert "less than an hour" in page.locator("#peak-hour").inner_text()  # two minutes observed
    # The diagram: drawn on the plan image, an arrow per approach × movement labelled with its count, wider
    # for more, and the pedestrians' arrows.
    plot = "document.querySelector('#counts-plot')"
    assert page.evaluate(f"{plot}._fullLayout.images.length") == 1
    arrows = page.evaluate(
        f"{plot}.data.filter(t => t.meta && t.meta.role === 'count-movement')"
        ".map(t => [t.meta.count, t.line.width, t.text.join('')])"
    )
    assert len(arrows) >= 8
    assert all(label == str(n) for n, _, label in arrows)
    arrows.sort()
    assert arrows[-1][1] > arrows[0][1], "the busiest movement's arrow is the widest"
    assert page.evaluate(f"{plot}.data.filter(t => t.meta && t.meta.role === 'count-crossing').length") >= 2
    if folder := os.environ.get("COUNTS_SCREENSHOT_DIR"):  # for a person to look at the page
        page.screenshot(path=str(Path(folder) / "counts-page.png"), full_page=True)
    drawn = page.locator("#counts-plot .scatterlayer .trace path.js-line").count()
    labels = page.evaluate("[...document.querySelectorAll('#counts-plot .textpoint text')].map(e => e.textContent)")
    assert drawn >= len(arrows) and set(map(str, (n for n, _, _ in arrows))) <= set(labels)
    assert page.evaluate("window.__violations") == []
    assert errors == []
