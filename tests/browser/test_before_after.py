"""In Chromium, under the Content-Security-Policy: two demo-like analysed studies of one site compared on the
before / after page (issue 18, item 4), reached from the site page, the studies picked with its form; the
table, the rates with their intervals and the ratios drawn."""

from __future__ import annotations

import datetime as dt
import os
from pathlib import Path

import pytest
from django.core.files.base import ContentFile

from conflicts.models import StudyResults
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.browser.actions import WATCH, _until, log_in
from tests.counts_factory import analyse_demo_like, demo_like_trajectories
from video_ingest.services import study_create
from worker.stages.measures import study_conflicts

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def _second_study(site, owner):
    """Another demo-like study of the same site (its zones already drawn): other traffic, the real measures."""
    study = study_create(
        site=site, name="After the change", recorded_on=dt.date(2026, 6, 2), start_time=dt.time(7, 30), created_by=owner
    )
    results = StudyResults.objects.create(study=study, tracking_fingerprint="truth-after")
    results.trajectories.save("trajectories.csv", ContentFile(demo_like_trajectories(seed=22)), save=True)
    job = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=site, study=study, subject=f"{study}: conflicts")
    run_job(job_id=job.pk, service=study_conflicts)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED
    return study


def test_a_before_after_page_compares_two_studies(strict_page, owner, study) -> None:
    assert analyse_demo_like(study).state == Job.State.SUCCEEDED
    after = _second_study(study.site, owner)
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.add_init_script(f"({WATCH})()")
    page.set_viewport_size({"width": 1440, "height": 900})
    log_in(page, owner.username)
    page.goto(f"/sites/{study.site.pk}/")
    page.click("#site-before-after-link")
    page.wait_for_url(f"**/sites/{study.site.pk}/before-after/")
    assert page.locator("#before-after-hint").is_visible()
    page.select_option("#pick-before", str(study.pk))
    page.select_option("#pick-after", str(after.pk))
    page.click("#compare-button")
    page.wait_for_url(f"**/before-after/?before={study.pk}&after={after.pk}&scope=not_rejected")
    for plot in ("before-after-rates-plot", "before-after-ratios-plot"):
        _until(page, f"document.querySelector('#{plot}').dataset.ready === '1'")
    # The table: all conflicts first, per 1,000 entering vehicles, with both sides, a ratio, a p-value and a verdict.
    first = page.locator("#before-after-table tbody tr").first.locator("td").all_inner_texts()
    assert first[0] == "all conflicts" and first[1] == "entering vehicles"
    assert int(first[2]) > 0 and int(first[5]) > 0 and "[" in first[4] and "[" in first[7]
    assert float(first[10].lstrip("< ")) <= 1.0 and first[11] in ("yes", "no")
    assert page.locator("#before-after-table tr.group-pair").count() >= 1
    assert page.locator("#side-before").inner_text().startswith("Before: Tuesday AM peak")
    assert "After the change" in page.locator("#side-after").inner_text()
    assert page.get_attribute("#download-before-after", "href").startswith(
        f"/sites/{study.site.pk}/before-after.csv?before={study.pk}&after={after.pk}"
    )
    # The rates: a marker per side and group, with its interval drawn as an error bar.
    rates = "document.querySelector('#before-after-rates-plot')"
    assert page.evaluate(f"{rates}.data.map(t => t.meta.side)") == ["before", "after"]
    assert page.evaluate(f"{rates}.querySelectorAll('.errorbar').length") >= 2
    ratios = "document.querySelector('#before-after-ratios-plot')"
    assert page.evaluate(f"{ratios}._fullLayout.xaxis.type") == "log"
    assert page.evaluate(f"{ratios}.querySelectorAll('.point').length") >= 1
    if folder := os.environ.get("BEFORE_AFTER_SCREENSHOT_DIR"):  # for a person to look at the page
        page.screenshot(path=str(Path(folder) / "before-after.png"), full_page=True)
    assert page.evaluate("window.__violations") == []
    assert errors == []
