"""In Chromium, under the app's Content-Security-Policy: the Analyse button waits for the pre-flight check and turns
on when the uploads are validated, without a reload; a rejected upload's row says it was rejected (issue 17)."""

from __future__ import annotations

from pathlib import Path

import pytest

from calibration.pairs_services import camera_pairs_update
from tests.browser.actions import log_in
from tests.scene_factory import PLAN_POINTS, project

pytestmark = [pytest.mark.browser, pytest.mark.worker, pytest.mark.django_db(transaction=True)]


def test_the_analyse_button_turns_on_when_the_uploads_are_validated_and_a_rejected_upload_says_so(
    strict_page, owner, study, celery_worker_process, demo_clip: Path, text_as_mp4: Path, tmp_path: Path
) -> None:
    page = strict_page
    camera_pairs_update(
        camera=study.site.cameras.get(name="cam1"),
        pairs=[
            {"image": list(map(float, i)), "plan": list(map(float, p))}
            for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
        ],
    )
    good = tmp_path / "cam1-0730.avi"
    good.write_bytes(demo_clip.read_bytes())
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/")
    assert page.locator("#analyse-button").is_disabled()
    assert page.locator("#preflight li").all_inner_texts() == ["Upload the study's clips first."]
    page.set_input_files("#clip-files", [str(good), str(text_as_mp4)])
    rows = page.locator("#upload-table tr.upload-row")
    assert rows.nth(1).locator("select.upload-camera").evaluate("s => s.selectedOptions[0].text") == "cam2"
    page.click("#upload-start")
    rows.nth(0).locator(".upload-status:text-is('Uploaded and valid')").wait_for(timeout=120_000)
    rejected = rows.nth(1).locator(".upload-status.error")
    rejected.wait_for(timeout=120_000)
    assert rejected.inner_text().startswith("Rejected: cam2: notes.mp4 was rejected and removed. notes.mp4 is not")
    # No reload: the job table's re-render brings the Analyse button on, and cam2 (its clip rejected) is left out.
    page.locator("#analyse-button:not([disabled])").wait_for(timeout=30_000)
    assert page.locator("#preflight").count() == 0
    assert "cam2: no clip in this study" in page.locator("#analyse-wrap").inner_text()
