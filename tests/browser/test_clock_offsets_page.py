"""The study page's clock offsets under the app's Content-Security-Policy: the warning, then the one-click fix."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.browser.actions import _open, log_in
from tests.offsets_study_factory import FPS, HARNESS_TRUE, offsets_study, scene_files, with_fitted_drift
from video_ingest.clock_offsets import study_offsets_refresh
from video_ingest.models import Clip

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True), pytest.mark.slow]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    return scene_files(tmp_path_factory.mktemp("scene"))


def test_a_wrong_typed_offset_is_warned_about_and_one_click_applies_the_estimate(
    strict_page, owner, north_team, files, demo_clip
) -> None:
    study = offsets_study(north_team, files, demo_clip, typed={"cam1": 0.0, "cam2": 0.89, "cam3": 1.02})
    study_offsets_refresh(study=study)  # what the tracking stage does after detection
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    log_in(page, owner.username)
    _open(page, f"/studies/{study.pk}/")
    warning = page.locator(".offsets-warning")
    assert warning.count() == 1
    text = warning.inner_text()
    assert "cam2" in text and "ms off the estimate" in text and "more than one frame" in text
    assert page.locator("#offsets-table tr.disagrees").get_attribute("data-camera") == "cam2"
    asked: list[str] = []
    page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.accept()))
    with page.expect_navigation():
        page.click("#offsets-apply")
    assert asked and "analyse again" in asked[0]
    assert "Offsets applied (cam2 by -5" in page.content()
    assert page.locator(".offsets-warning").count() == 0
    cam2 = Clip.objects.get(study=study, camera__name="cam2").start_offset_s
    assert cam2 == pytest.approx(HARNESS_TRUE["cam2"], abs=1 / FPS)
    row = page.locator("#clip-table tr.clip", has_text="cam2").inner_text()
    assert "0.89 s" not in row and f"{cam2:.3f}".rstrip("0") in row
    assert page.evaluate("window.__violations") == [] and errors == []


def test_a_drifting_clock_is_warned_about_and_one_click_applies_its_drift(
    strict_page, owner, north_team, files, demo_clip
) -> None:
    study = offsets_study(north_team, files, demo_clip, typed=dict(HARNESS_TRUE), site_name="Drifting")
    Clip.objects.filter(study=study).update(frame_count=int(600 * FPS))  # ten minutes: 2 s/h is 333 ms at the end
    with_fitted_drift(study, "cam2", 2.0)
    page = strict_page
    log_in(page, owner.username)
    _open(page, f"/studies/{study.pk}/")
    warning = page.locator(".drift-warning")
    assert warning.count() == 1 and "drifts 2.000 s/h" in warning.inner_text()
    assert "2.000 s/h" in page.locator("#offsets-table tr.disagrees td.offset-drift").inner_text()
    page.once("dialog", lambda dialog: dialog.accept())
    with page.expect_navigation():
        page.click("#offsets-apply")
    assert "Offsets applied (cam2 drift +2.000 s/h)" in page.content()
    assert page.locator(".offsets-warning").count() == 0
    assert Clip.objects.get(study=study, camera__name="cam2").clock_drift_s_per_h == 2.0
    assert "(drift 2 s/h)" in page.locator("#clip-table tr.clip", has_text="cam2").inner_text()
    assert page.evaluate("window.__violations") == []


def test_a_drift_typed_by_hand_is_checked_then_saved_and_analysed_again(
    strict_page, owner, north_team, files, demo_clip
) -> None:
    study = offsets_study(north_team, files, demo_clip, typed=dict(HARNESS_TRUE), site_name="Typed drift")
    study_offsets_refresh(study=study)
    cam3 = Clip.objects.get(study=study, camera__name="cam3")
    page = strict_page
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    log_in(page, owner.username)
    _open(page, f"/studies/{study.pk}/")
    assert page.locator(".offsets-warning").count() == 0  # the typed clocks are right: nothing to apply
    page.select_option("#drift-form select[name=clip]", str(cam3.pk))
    page.fill("#drift-form input[name=drift_s_per_h]", "NaN")
    page.once("dialog", lambda dialog: dialog.accept())
    with page.expect_navigation():
        page.click("#drift-save")
    assert "with a decimal point" in page.locator("#drift-errors").inner_text()  # the server's words
    assert page.input_value("#drift-form input[name=drift_s_per_h]") == "NaN"  # what was typed, to correct
    assert page.input_value("#drift-form select[name=clip]") == str(cam3.pk)
    assert Clip.objects.get(pk=cam3.pk).clock_drift_s_per_h == 0.0  # nothing stored
    page.fill("#drift-form input[name=drift_s_per_h]", "1.5")
    asked: list[str] = []
    page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.accept()))
    with page.expect_navigation():
        page.click("#drift-save")
    assert asked and "analyse again" in asked[0]
    assert "Clock drift of cam3: cam3.avi set to +1.500 s/h (was +0.000)" in page.content()
    assert page.locator("#drift-errors").count() == 0
    assert Clip.objects.get(pk=cam3.pk).clock_drift_s_per_h == 1.5
    assert "(drift 1.500 s/h)" in page.locator("#clip-table tr.clip", has_text="cam3").inner_text()
    assert page.evaluate("window.__violations") == [] and errors == []
