"""In Chromium, under the app's Content-Security-Policy (issue 20 items 2–3): a study with a bumped camera's clip
shows the moved-camera flag with its shift in metres and the picture-quality timeline; "Carry over calibration"
makes the new camera, and the clip's row then says so."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from calibration.pairs_services import camera_pairs_update
from tests.browser.actions import log_in
from tests.footage_factory import motion, moved, scene_pairs, validated_clip, write_variant
from tests.scene_factory import HEIGHT, WIDTH
from video_ingest.footage import footage_check_clip

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_study_page_shows_the_flag_the_timeline_and_carries_the_calibration_over(
    strict_page, owner, study, demo_clip: Path, tmp_path: Path, settings
) -> None:
    settings.FOOTAGE_QUALITY_WINDOW_S = 10.0
    first = validated_clip(study, demo_clip, user=owner)
    camera_pairs_update(camera=first.camera, pairs=scene_pairs())
    bump = motion((WIDTH, HEIGHT), 5.0, 0.0)

    def bumped_and_dark(i: int, frame: np.ndarray) -> np.ndarray:
        out = moved(frame, bump)
        return (out * 0.1).astype(np.uint8) if i >= 200 else out

    second = validated_clip(study, write_variant(demo_clip, tmp_path / "cam1-b.avi", bumped_and_dark), user=owner)
    type(second).objects.filter(pk=second.pk).update(start_offset_s=30.0)  # the next 30 s of the recording
    footage_check_clip(clip=first)
    footage_check_clip(clip=second)
    page = strict_page
    violations: list[str] = []
    page.on("console", lambda m: violations.append(m.text) if "Content Security Policy" in m.text else None)
    log_in(page, owner.username)
    page.goto(f"/studies/{study.pk}/")
    flag = page.locator(f'tr.footage-row[data-clip-id="{second.pk}"] .footage-flag')
    assert flag.inner_text().startswith("Moved since its calibration: 5.0 px,")
    assert " m on the plan" in flag.inner_text()
    coverage = page.locator("#footage-coverage").inner_text()
    # 0–30 s and 30–60 s, the second moved throughout and dark from its 20th s: no camera sees 30–60 s usably.
    assert coverage.startswith("Counts and conflicts cover 30 s of 60 s (excluded: camera moved 30 s, dark 10 s")
    page.locator("#footage-timeline[data-ready='1']").wait_for(timeout=30_000)
    assert page.locator("#footage-timeline .bars path").count() == 7  # 3 windows of each clip, the second's move
    assert "dark" in page.locator("#footage-excluded").inner_text()
    page.once("dialog", lambda dialog: dialog.accept())
    page.click(f'tr.footage-row[data-clip-id="{second.pk}"] .carry-over-button')
    page.wait_for_url(f"**/studies/{study.pk}/#footage-card")
    assert "Calibration carried over: cam1 moved (Tuesday AM peak)" in page.locator("body").inner_text()
    row = page.locator(f'tr.footage-row[data-clip-id="{second.pk}"]')
    assert row.locator("td").first.inner_text() == "cam1 moved (Tuesday AM peak)"
    assert violations == []
