"""In Chromium: open a conflict whose video evidence is missing, watch it arrive, play the cameras in step."""

from __future__ import annotations

from pathlib import Path

import pytest

from conflicts.models import Conflict
from tests.browser.actions import log_in
from tests.evidence_factory import evidence_inputs
from tests.results_factory import CID

pytestmark = [pytest.mark.browser, pytest.mark.worker, pytest.mark.django_db(transaction=True)]

VIDEOS = "Array.from(document.querySelectorAll('video.evidence-video'))"


def test_a_reviewer_opens_a_conflict_its_evidence_is_rendered_and_both_cameras_play_in_step(
    page, owner, study, demo_clip: Path, celery_worker_process
) -> None:
    evidence_inputs(study, demo_clip, user=owner)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    log_in(page, owner.username)
    page.goto(f"/conflicts/{conflict.pk}/")
    assert page.locator("#evidence .evidence-missing").count() == 2, "cam1 and cam2 have clips, nothing rendered"
    # Opened with its evidence missing, the page asks for it by itself and says it is coming (issue 17).
    # (The placeholders say so too until the job's row replaces the note, a second later; the worker may be done
    # by then, so that is not waited for.)
    page.wait_for_selector("#evidence .evidence-coming:has-text('Coming: the video evidence is being rendered')")
    # The worker renders both cameras; the page swaps the job row for the players when it is done.
    page.wait_for_function(f"{VIDEOS}.length === 2 && {VIDEOS}.every(v => v.readyState >= 2)", timeout=90_000)
    # Rendered at the 480 px the page shows them at (conflicts.evidence.EVIDENCE_WIDTH), not the clips' 768.
    assert page.evaluate(f"{VIDEOS}.map(v => [v.videoWidth, v.videoHeight])") == [[480, 360], [480, 360]]
    assert page.evaluate(f"{VIDEOS}.map(v => Math.round(v.duration))") == [6, 6]
    # Both open at the moment of the minimum TTC (3 s into the ±3 s window).
    page.wait_for_function(f"{VIDEOS}.every(v => Math.abs(v.currentTime - 3) < 0.06)")
    page.click("#evidence-play")
    page.wait_for_function(f"{VIDEOS}[0].currentTime > 4.0", timeout=10_000)
    times = page.evaluate(f"{VIDEOS}.map(v => v.currentTime)")
    assert abs(times[0] - times[1]) < 0.25, f"the cameras drifted apart: {times}"
    page.click("#evidence-play")  # pause
    page.evaluate(
        "(() => { const s = document.getElementById('evidence-seek'); s.value = '1.2'; "
        "s.dispatchEvent(new Event('input')); })()"
    )
    page.wait_for_function(f"{VIDEOS}.every(v => Math.abs(v.currentTime - 1.2) < 0.01)")
    assert page.locator("#evidence-time").inner_text() == "−1.8 s from min TTC"
    page.click("#evidence-forward")
    page.wait_for_function(f"{VIDEOS}.every(v => Math.abs(v.currentTime - 1.3) < 0.01)")
    # A reload shows the stored evidence straight away, with no button to render it again.
    page.reload()
    page.wait_for_function(f"{VIDEOS}.length === 2 && {VIDEOS}.every(v => v.readyState >= 2)")
    assert page.locator("#evidence-render").count() == 0
    assert errors == []
