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


def test_the_demo_like_study_shows_its_conflicts_per_exposure_and_the_conflict_diagram(
    strict_page, owner, study
) -> None:
    """Issue 18, items 2–3: the rates with the short-observation note, the movement-pair table, the conflict
    diagram on the plan (two arrows per pair meeting at its conflicts, labelled with the count), the
    time-of-day chart stacked by severity, and the downloads."""
    assert analyse_demo_like(study).state == Job.State.SUCCEEDED
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    page.set_viewport_size({"width": 1440, "height": 900})
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/counts/")
    for plot in ("conflict-diagram", "time-of-day-plot"):
        _until(page, f"document.querySelector('#{plot}').dataset.ready === '1'")
    # Two minutes of video: the conflicts and the exposure, no rate, and the page says why.
    assert "too short for a rate" in page.locator("#rates-too-short").inner_text()
    first = page.locator("#rates-table tbody tr").first.locator("td").all_inner_texts()
    assert first[0] == "all conflicts" and int(first[1]) > 0 and int(first[2]) > 0 and first[4] == "not given*"
    # The movement pairs, a pedestrian pair with its crosswalk among them.
    pairs = page.locator("#pair-table tbody tr")
    assert pairs.count() >= 2
    assert page.locator("#pair-table tbody tr.pedestrian td:nth-child(3)").first.inner_text().startswith("Crosswalk")
    # The diagram: on the plan image, per pair a meeting point labelled with its count and its arrows.
    plot = "document.querySelector('#conflict-diagram')"
    assert page.evaluate(f"{plot}._fullLayout.images.length") == 1
    points = page.evaluate(
        f"{plot}.data.filter(t => t.meta && t.meta.role === 'conflict-pair').map(t => [t.meta.count, t.text[0]])"
    )
    assert points and all(label == str(n) for n, label in points)
    assert sum(n for n, _ in points) == sum(
        int(r) for r in page.locator("#pair-table tbody td:nth-child(6)").all_inner_texts()
    )
    arrows = page.evaluate(f"{plot}.data.filter(t => t.meta && t.meta.role === 'conflict-arrow').length")
    assert arrows >= len(points) + 1, "the two movements' arrows of the pairs"
    labels = page.evaluate(
        "[...document.querySelectorAll('#conflict-diagram .textpoint text')].map(e => e.textContent)"
    )
    assert {label for _, label in points} <= set(labels), "the counts are drawn"
    # Time of day: a bar per severity, stacked; the type × severity table ends with all types.
    bars = page.evaluate("document.querySelector('#time-of-day-plot').data.map(t => [t.type, t.name])")
    assert bars == [["bar", "serious"], ["bar", "conflict"]]
    assert page.evaluate("document.querySelector('#time-of-day-plot')._fullLayout.barmode") == "stack"
    assert page.locator("#type-table tbody tr.total td").first.inner_text() == "all types"
    if folder := os.environ.get("COUNTS_SCREENSHOT_DIR"):  # for a person to look at the diagram
        page.locator("#conflict-diagram-card").screenshot(path=str(Path(folder) / "conflict-diagram.png"))
        page.screenshot(path=str(Path(folder) / "counts-exposure-page.png"), full_page=True)
    # The downloads answer with CSV in the page's selection.
    for link in ("#download-conflict-rates", "#download-conflict-breakdown"):
        href = page.get_attribute(link, "href")
        assert href.endswith("?scope=not_rejected")
        response = page.request.get(href)
        assert response.status == 200 and response.headers["content-type"].startswith("text/csv")
    assert page.evaluate("window.__violations") == []
    assert errors == []
