"""In Chromium, the issues' "done when" on the demo study itself (its real-model analysis, not a factory's):
the demo user opens the demo study, its analysis runs on a real worker from the rendered clips to conflicts,
and a conflict shows its video evidence, TTC curve and speed profiles (issues 14, 17); the study's counts
table and diagram, its conflicts per exposure with the short-observation note, the movement-pair breakdown
and the conflict diagram (issue 18); its pedestrian crossings and flows on the plan, the activity map and,
on the pedestrian conflict, the orientation track with its attention sentence (issue 19)."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from jobs.models import Job
from worker.demo import DEMO_PASSWORD, DEMO_USERNAME, demo_analyse, demo_load

pytestmark = [pytest.mark.browser, pytest.mark.worker, pytest.mark.django_db(transaction=True)]

VIDEOS = "Array.from(document.querySelectorAll('video.evidence-video'))"


@pytest.fixture(scope="session")
def demo_scene_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("demo-scene")


def test_the_demo_user_watches_the_analysis_and_reviews_a_conflict_with_its_evidence(
    page, demo_scene_dir: Path, celery_worker_process
) -> None:
    study = demo_load(work_dir=demo_scene_dir).study
    analysis = demo_analyse(study)
    assert analysis is not None
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto("/")
    page.fill("input[name=username]", DEMO_USERNAME)
    page.fill("input[name=password]", DEMO_PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url("**/")
    page.goto(f"/studies/{study.pk}/")
    row = f"#job-table tr.job[data-job-id='{analysis.pk}']"
    page.wait_for_selector(row)
    # The stages appear and finish while the page is open (it polls and re-renders the job table).
    deadline = time.monotonic() + 1200
    while not Job.objects.get(pk=analysis.pk).is_finished:
        assert time.monotonic() < deadline, "the analysis did not finish in 20 min: " + "; ".join(
            f"{j.get_kind_display()} {j.state} {j.progress}% {j.stage}" for j in Job.objects.filter(parent=analysis)
        )
        time.sleep(2)
    final = Job.objects.get(pk=analysis.pk)
    assert final.state == Job.State.SUCCEEDED, final.error
    page.wait_for_function(f"document.querySelector(\"{row}\")?.dataset.state === 'succeeded'", timeout=30_000)
    elapsed = {
        j.get_kind_display(): round((j.finished_at - j.started_at).total_seconds())
        for j in Job.objects.filter(parent=analysis)
    }
    print("demo analysis stage seconds:", elapsed)
    stages = {job.kind: job.state for job in Job.objects.get(pk=analysis.pk).children.all()}
    assert set(stages) >= {
        Job.Kind.DETECT_CLIP,
        Job.Kind.TRACK_STUDY,
        Job.Kind.CONFLICTS_STUDY,
        Job.Kind.EVIDENCE_STUDY,
    }
    assert set(stages.values()) == {Job.State.SUCCEEDED}
    # The conflict table holds no overlap (TTC 0) and names the cameras of every row; the two other lists
    # say why each of their rows is not a conflict.
    page.goto(f"/studies/{study.pk}/conflicts/?sort=ttc")
    ttcs = [float(t) for t in page.locator("#conflict-table td.conflict-ttc").all_inner_texts()]
    assert ttcs, "the demo's true conflict is not in the table"
    assert min(ttcs) > 0.0
    assert all(
        c.strip() not in ("", "–") for c in page.locator("#conflict-table td.conflict-cameras").all_inner_texts()
    )
    for listing in ("needs_look", "overlap"):
        page.click(f"#list-{listing}")
        page.wait_for_url(f"**listing={listing}**")
        reasons = page.locator("#conflict-table td.conflict-reason").all_inner_texts()
        assert all(r.strip() for r in reasons), f"a row of the {listing} list does not say why"
    page.goto(f"/studies/{study.pk}/conflicts/?sort=ttc")
    first = page.locator("#conflict-table tr.conflict-row a").first
    first.click()
    page.wait_for_url("**/conflicts/*/?sort=ttc")  # the conflict page keeps the table's order (issue 17)
    page.wait_for_function(f"{VIDEOS}.length >= 1 && {VIDEOS}.every(v => v.readyState >= 2)", timeout=30_000)
    page.wait_for_selector("#ttc-plot[data-ready='1']")
    page.wait_for_selector("#speed-plot[data-ready='1']")
    assert page.evaluate("document.querySelector('#ttc-plot').data.length") >= 2
    assert errors == []
    _counts_and_exposure(page, study.pk)
    _crossings_and_activity(page, study.pk)
    assert errors == []


def _ready(page, selector: str) -> None:
    page.wait_for_function(f"document.querySelector('{selector}')?.dataset.ready === '1'", timeout=30_000)


def _counts_and_exposure(page, study_pk: int) -> None:
    """Issue 18 on the demo: 24 s of video, so counts and exposure with the note, and no rate."""
    page.goto(f"/studies/{study_pk}/counts/")
    _ready(page, "#counts-plot")
    approaches = set(page.locator("#vehicle-table tbody tr.series td:first-child").all_inner_texts())
    assert approaches and approaches <= {"EB", "NB", "WB", "SB", "unassigned"}, approaches
    assert "less than an hour" in page.locator("#peak-hour").inner_text()
    arrows = page.evaluate(
        "document.querySelector('#counts-plot').data.filter(t => t.meta && t.meta.role === 'count-movement').length"
    )
    assert arrows >= 1, "the turning-movement diagram draws the demo's movements"
    for plot in ("#conflict-diagram", "#time-of-day-plot"):
        _ready(page, plot)
    assert "too short for a rate" in page.locator("#rates-too-short").inner_text()
    first = page.locator("#rates-table tbody tr").first.locator("td").all_inner_texts()
    assert first[0] == "all conflicts" and int(first[1]) >= 1 and first[4] == "not given*", first
    # The true conflict is a right-turning truck against a pedestrian on a crosswalk: its pair is listed with
    # the crosswalk, and the diagram's labelled counts add up to the table's.
    assert page.locator("#pair-table tbody tr.pedestrian td:nth-child(3)").first.inner_text().startswith("Crosswalk")
    plot = "document.querySelector('#conflict-diagram')"
    points = page.evaluate(f"{plot}.data.filter(t => t.meta && t.meta.role === 'conflict-pair').map(t => t.meta.count)")
    assert points and sum(points) == sum(
        int(r) for r in page.locator("#pair-table tbody td:nth-child(6)").all_inner_texts()
    )


def _crossings_and_activity(page, study_pk: int) -> None:
    """Issue 19 on the demo: its crossings on the plan with the CSV, the activity map, and the pedestrian
    conflict's orientation track (the demo's people are flat cut-outs, so what it says is not checked, only
    that it says it from the key points)."""
    page.goto(f"/studies/{study_pk}/crossings/")
    page.wait_for_function(
        "[...document.querySelectorAll('[data-figure]')].every(el => el.dataset.ready === '1')", timeout=30_000
    )
    crossings = page.locator("#crossings-table tbody tr").count()
    assert crossings >= 1, "the demo's pedestrians cross on its crosswalks"
    legend = page.evaluate("[...document.querySelectorAll('#crossings-figure .legendtext')].map(e => e.textContent)")
    assert any(text.startswith("on a crosswalk") for text in legend), legend
    assert page.locator("#od-matrix tbody tr").count() >= 1
    flows = "document.querySelector('#crossings-figure').data.filter(t => t.meta && t.meta.role === 'flow').length"
    assert page.evaluate(flows) >= 1, "the flows between the corners are drawn as arrows on the plan"
    with page.expect_download() as download:
        page.click("#download-crossings")
    lines = Path(download.value.path()).read_text(encoding="utf-8-sig").splitlines()
    assert lines[0].startswith("track_id,t_start,t_end,kind,crosswalk,direction") and len(lines) == crossings + 1
    page.click("#tab-pedestrians")
    page.wait_for_url(f"**/studies/{study_pk}/pedestrians/")
    _ready(page, "#activity-plot")
    assert page.evaluate("document.querySelector('#activity-plot').data.map(t => t.type)")[0] == "heatmap"
    page.goto(f"/studies/{study_pk}/conflicts/?sort=ttc&conflict_type=pedestrian")
    page.locator("#conflict-table tr.conflict-row a").first.click()
    page.wait_for_url("**/conflicts/*/**")
    _ready(page, "#attention-plot")
    # One of the four things core.behaviour.attention says (the demo's people are flat cut-outs mirrored by
    # direction, so which one is not a measure of anything: docs/pedestrian-attention.md).
    sentence = page.locator("#attention-sentence").inner_text()
    assert re.fullmatch(
        r"did not enter the vehicle's path|orientation unknown before stepping out|did not look toward the vehicle "
        r"before stepping out|looked toward the vehicle \d+\.\d s before stepping out",
        sentence,
    ), sentence
    names = page.evaluate("document.querySelector('#attention-plot').data.map(t => t.name)")
    assert names[:2] == ["bearing to the vehicle", "body heading"], names
