"""In Chromium, the issue's "done when": the demo user opens the demo study, its analysis runs on a
real worker from the rendered clips to conflicts, and a conflict shows its video evidence, TTC
curve and speed profiles."""

from __future__ import annotations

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
