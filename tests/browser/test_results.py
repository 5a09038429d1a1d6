"""In Chromium: the results pages draw their plots, filter, keep review decisions, and download files."""

from __future__ import annotations

import io
import sqlite3
from pathlib import Path

import pandas as pd
import pytest

from conflicts.models import Conflict
from tests.browser.actions import log_in
from tests.results_factory import CID, build_results, trajectories_frame

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


@pytest.fixture
def analysed(study, north_team):
    build_results(study)
    return study


@pytest.fixture
def errors(page) -> list[str]:
    """JavaScript errors of the page; each test checks there were none."""
    found: list[str] = []
    page.on("pageerror", lambda error: found.append(str(error)))
    return found


def _pk(study, number: int) -> int:
    return Conflict.objects.get(study=study, conflict_id=CID[number]).pk


def _traces(page, selector: str) -> int:
    page.wait_for_selector(f"{selector}[data-ready='1']")
    return page.evaluate(f"document.querySelector({selector!r}).data.length")


def test_the_overview_draws_every_trajectory_on_the_plan_and_the_slider_replays_them(
    page, owner, analysed, errors
) -> None:
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/results/")
    assert _traces(page, "#overview-plot") == 3  # one trace of paths per class
    plot = "document.querySelector('#overview-plot')"
    assert page.evaluate(f"{plot}._fullLayout.images.length") == 1
    assert page.evaluate(f"{plot}.data.map(t => t.name).sort()") == ["bicycle", "car", "person"]
    assert page.evaluate(f"{plot}.data.reduce((n, t) => n + t.x.length, 0)") > 100
    assert page.locator("#class-counts .class-row").count() == 3
    assert page.locator("#track-total").inner_text() == "6"
    markers = page.locator("#overview-plot .replay-layer circle")
    assert markers.count() == 1, "at the start only the first pedestrian is there"
    page.evaluate(
        "(() => { const s = document.getElementById('replay-time'); s.value = '7'; "
        "s.dispatchEvent(new Event('input')); })()"
    )
    page.wait_for_function("document.querySelectorAll('#overview-plot .replay-layer circle').length === 2")
    colours = sorted(markers.nth(i).get_attribute("fill") for i in range(2))
    assert colours == ["#1f77b4", "#d62728"], "the car and the pedestrian at 07:30:07"
    assert page.locator("#replay-clock").inner_text().startswith("07:30:07")
    assert _traces(page, "#heatmap-plot") >= 2
    assert not errors


def test_filters_and_sorting_change_the_rows(page, owner, analysed, errors) -> None:
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/conflicts/")
    rows = page.locator("#conflict-table tr.conflict-row")
    assert rows.count() == 3
    page.select_option("#conflict-filters select[name=severity]", "serious")
    page.click("#conflict-filters button[type=submit]")
    page.wait_for_url("**severity=serious**")
    assert rows.count() == 1
    assert rows.first.get_attribute("data-conflict-id") == CID[1]
    page.select_option("#conflict-filters select[name=severity]", "")
    page.select_option("#conflict-filters select[name=period]", "evening peak")
    page.click("#conflict-filters button[type=submit]")
    page.wait_for_url("**period=evening**")
    assert [rows.nth(i).get_attribute("data-conflict-id") for i in range(rows.count())] == [CID[3]]
    page.goto(f"/studies/{analysed.pk}/conflicts/")
    page.click("#conflict-table th a[data-sort=ttc]")
    page.click("#conflict-table th a[data-sort=ttc]")  # again: descending
    page.wait_for_url("**sort=-ttc**")
    assert page.locator("#conflict-table td.conflict-ttc").all_inner_texts() == ["1.40", "1.30", "0.80"]
    assert not errors


def test_the_flags_that_are_not_conflicts_have_their_own_lists_with_reasons(
    page, owner, study, north_team, errors
) -> None:
    build_results(study, other_lists=True)
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/results/")
    assert page.locator("#conflict-total").inner_text() == "3"
    page.click("#needs-look-total")
    page.wait_for_url("**listing=needs_look**")
    rows = page.locator("#conflict-table tr.conflict-row")
    assert rows.count() == 1
    assert "no camera saw the first road user (person 1)" in rows.first.locator("td.conflict-reason").inner_text()
    assert page.locator("#list-needs_look").get_attribute("aria-current") == "page"
    page.click("#list-overlap")
    page.wait_for_url("**listing=overlap**")
    assert rows.count() == 1
    assert rows.first.get_attribute("data-conflict-id") == "3-4-54090"
    rows.first.locator("a").first.click()
    page.wait_for_url("**/conflicts/*/")
    assert "collision or a tracking error" in page.locator("#listing-reason").inner_text()
    assert not errors


def test_a_review_decision_survives_a_reload(page, owner, analysed, errors) -> None:
    log_in(page, owner.username)
    page.goto(f"/conflicts/{_pk(analysed, 2)}/")
    assert page.locator("#review-status").inner_text() == "Not reviewed"
    page.uncheck("#review-form input[name=then]")
    page.fill("#review-note", "cyclist brakes hard")
    page.click("#review-confirm")
    page.locator("#review-status:has-text('Confirmed')").wait_for()
    page.reload()
    assert page.locator("#review-status").inner_text() == "Confirmed"
    history = page.locator("#review-history tr.decision")
    assert history.count() == 1
    assert owner.username in history.first.inner_text()
    assert "cyclist brakes hard" in history.first.inner_text()
    page.goto(f"/studies/{analysed.pk}/conflicts/?review_status=confirmed")
    assert page.locator("#conflict-table tr.conflict-row").count() == 1
    assert not errors


def test_the_conflict_page_draws_the_ttc_curve_the_speeds_and_the_replay(page, owner, analysed, errors) -> None:
    log_in(page, owner.username)
    page.goto(f"/conflicts/{_pk(analysed, 1)}/")
    assert _traces(page, "#ttc-plot") == 2  # the curve and its marked minimum
    assert _traces(page, "#speed-plot") == 2
    assert _traces(page, "#replay-plot") == 5
    assert page.evaluate("document.querySelector('#replay-plot')._transitionData._frames.length") == 61
    assert page.locator("#evidence figure.evidence-camera").count() == 2  # cam1, cam2 (no clips in this study)
    page.keyboard.press("r")  # the reviewer's shortcut: reject, then on to the next unreviewed
    page.wait_for_url(f"**/conflicts/{_pk(analysed, 2)}/")
    assert Conflict.objects.get(pk=_pk(analysed, 1)).review_status == "rejected"
    assert not errors


def test_the_road_user_and_summary_pages_draw_their_plots(page, owner, analysed, errors) -> None:
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/tracks/1/")
    assert _traces(page, "#path-plot") == 1
    assert _traces(page, "#profile-plot") == 2
    assert _traces(page, "#camera-plot") == 3  # cam1, cam2 and the bridged gap
    page.goto(f"/studies/{analysed.pk}/summary/?scope=all")
    assert _traces(page, "#boxplot-plot") == 2
    assert page.locator("#by-type tbody tr").count() == 3
    assert not errors


def _download(page, selector: str, target: Path) -> Path:
    with page.expect_download() as info:
        page.click(selector)
    info.value.save_as(target)
    return target


def test_the_exports_download_and_parse(page, owner, analysed, errors, tmp_path: Path) -> None:
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/results/")
    conflicts = pd.read_csv(_download(page, "#download-conflicts", tmp_path / "c.csv"))
    assert list(conflicts.columns[:6]) == ["t_min_ttc", "x", "y", "conflict_type", "first_id", "second_id"]
    assert sorted(conflicts["conflict_id"]) == sorted("C" + c for c in CID.values())  # C<id>: core.spreadsheet.text_id
    assert len(pd.read_csv(_download(page, "#download-confirmed", tmp_path / "cc.csv"))) == 0
    trajectories = pd.read_csv(_download(page, "#download-trajectories", tmp_path / "t.csv"))
    assert len(trajectories) == len(trajectories_frame())
    summary = pd.read_csv(_download(page, "#download-summary", tmp_path / "s.csv"))
    assert summary.iloc[-1]["total"] == 3
    db = sqlite3.connect(_download(page, "#download-ti", tmp_path / "ti.sqlite"))
    assert db.execute("SELECT COUNT(*) FROM objects").fetchone()[0] == 6
    assert db.execute("SELECT COUNT(*) FROM positions").fetchone()[0] == len(trajectories_frame())
    ssam = _download(page, "#download-ssam", tmp_path / "ssam.csv").read_bytes()
    assert ssam.startswith(b"\xef\xbb\xbftrjFile,tMinTTC,xMinPET,yMinPET,zMinPET,TTC,PET,")
    assert len(pd.read_csv(io.BytesIO(ssam))) == 3
    # Every link of the downloads card opens: a file for each, none an error page.
    links = page.locator("#downloads a[id^='download-']")
    ids = [links.nth(k).get_attribute("id") for k in range(links.count())]
    assert {"download-ssam", "download-ssam-confirmed", "download-all-flagged", "download-ti-confirmed"} <= set(ids)
    for k, name in enumerate(ids):
        body = _download(page, f"#{name}", tmp_path / f"{k}.download").read_bytes()
        assert body.startswith((b"\xef\xbb\xbf", b"SQLite format 3\x00")), name
    assert not errors


def test_the_report_prints_with_its_plots_and_without_the_page_chrome(page, owner, analysed, errors) -> None:
    log_in(page, owner.username)
    page.goto(f"/studies/{analysed.pk}/report/?scope=all")
    assert _traces(page, "#report-heatmap") >= 2
    assert _traces(page, "#report-boxplot") == 2
    assert page.locator("#report-conflicts tbody tr").count() == 3
    page.emulate_media(media="print")
    assert not page.locator("header.topbar").is_visible()
    assert not page.locator("#print-report").is_visible()
    pdf = page.pdf(format="A4")
    assert pdf[:4] == b"%PDF"
    assert len(io.BytesIO(pdf).getvalue()) > 20_000
    assert not errors
