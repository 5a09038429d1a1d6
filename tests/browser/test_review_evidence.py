"""In Chromium at 1440×900: the evidence and the decision above the fold, a camera enlarged with one click,
and the keyboard plays, pauses and steps the videos (issue 17, item 2)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile

from conflicts.evidence import current_fingerprints, evidence_fps
from conflicts.models import Conflict, ConflictEvidence
from tests.browser.actions import log_in
from tests.evidence_factory import evidence_inputs
from tests.results_factory import CID

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

VIDEOS = "Array.from(document.querySelectorAll('video.evidence-video'))"


def _webm(frames: int = 61, size: tuple[int, int] = (384, 288), fps: float = 10.0) -> bytes:
    """A small WebM (VP8) with a moving bar: real video the browser decodes, drawn here in milliseconds."""
    with tempfile.TemporaryDirectory() as folder:
        path = str(Path(folder) / "e.webm")
        writer = cv2.VideoWriter(path, cv2.VideoWriter.fourcc(*"VP80"), fps, size)
        assert writer.isOpened(), "OpenCV cannot write WebM here"
        for k in range(frames):
            image = np.full((size[1], size[0], 3), 60, np.uint8)
            cv2.rectangle(image, (5 * k, 100), (5 * k + 20, 180), (0, 160, 255), -1)
            writer.write(image)
        writer.release()
        return Path(path).read_bytes()


@pytest.fixture
def with_evidence(study, owner, demo_clip: Path) -> Conflict:
    """Conflict 1 with current evidence from cam1 and cam2 (as the evidence stage would store it)."""
    clips = evidence_inputs(study, demo_clip, user=owner)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    prints = current_fingerprints(conflict, clips)
    video = _webm()
    for clip in clips:
        evidence = ConflictEvidence(
            study=study, conflict_key=conflict.conflict_id, camera=clip.camera.name, clip=clip,
            t_from=conflict.t_min_ttc - 3, t_to=conflict.t_min_ttc + 3, fps=evidence_fps(clips), frames=61,
            frames_with_video=61, frames_with_detections=30, fingerprint=prints[clip.pk],
        )  # fmt: skip
        evidence.video.save(f"{clip.camera.name}.webm", ContentFile(video), save=True)
    return conflict


@pytest.fixture
def screen(browser, live_server):
    """A 1440×900 page under the app's Content-Security-Policy (the user's laptop screen)."""
    context = browser.new_context(base_url=live_server.url, viewport={"width": 1440, "height": 900})
    page = context.new_page()
    page.set_default_timeout(30_000)
    found: list[str] = []
    page.on("pageerror", lambda error: found.append(str(error)))
    page.errors = found
    yield page
    context.close()


def _box(page, selector: str) -> dict[str, float]:
    box = page.locator(selector).first.bounding_box()
    assert box is not None, f"{selector} is not shown"
    return box


def _ready(page) -> None:
    for _ in range(300):
        if page.evaluate(f"{VIDEOS}.length === 2 && {VIDEOS}.every(v => v.readyState >= 2)"):
            return
        page.wait_for_timeout(100)
    raise AssertionError("the evidence videos did not load")


def _times(page) -> list[float]:
    return page.evaluate(f"{VIDEOS}.map(v => v.currentTime)")


def test_the_evidence_and_the_decision_are_above_the_fold_and_a_camera_enlarges(screen, owner, with_evidence) -> None:
    page = screen
    log_in(page, owner.username)
    page.goto(f"/conflicts/{with_evidence.pk}/")
    _ready(page)
    fold = 900
    for selector in ("video.evidence-video", "#evidence-play", "#review-confirm", "#review-reject", "#review-then"):
        box = _box(page, selector)
        assert box["y"] >= 0 and box["y"] + box["height"] <= fold, f"{selector} is below the fold: {box}"
    second = page.locator("video.evidence-video").nth(1).bounding_box()
    assert second is not None and second["y"] + second["height"] <= fold, "both cameras are above the fold"
    tile = _box(page, "video.evidence-video")
    assert tile["width"] >= 440, f"the tiles are {tile['width']:.0f} px wide"
    # One click on a camera enlarges it to the evidence column's width; another click makes it small again.
    page.locator("video.evidence-video").nth(1).click()
    big = page.locator("video.evidence-video").nth(1).bounding_box()
    assert big is not None and big["width"] >= 1.8 * tile["width"], f"not enlarged: {big}"
    assert page.locator(".evidence-camera.enlarged").get_attribute("data-camera") == "cam2"
    assert page.locator(".evidence-camera.enlarged .evidence-enlarge").get_attribute("aria-pressed") == "true"
    page.locator("video.evidence-video").nth(1).click()
    assert page.locator(".evidence-camera.enlarged").count() == 0
    page.keyboard.press("f")
    assert page.locator(".evidence-camera.enlarged").get_attribute("data-camera") == "cam1"
    page.keyboard.press("Escape")
    assert page.locator(".evidence-camera.enlarged").count() == 0
    assert page.errors == []


def test_space_plays_and_pauses_and_the_arrows_step_one_frame(screen, owner, with_evidence) -> None:
    page = screen
    log_in(page, owner.username)
    page.goto(f"/conflicts/{with_evidence.pk}/")
    _ready(page)
    for _ in range(100):  # the page opens at the minimum TTC, 3 s into the window
        if all(abs(t - 3.0) < 0.06 for t in _times(page)):
            break
        page.wait_for_timeout(50)
    page.keyboard.press("ArrowRight")
    page.wait_for_timeout(200)
    assert all(abs(t - 3.1) < 0.02 for t in _times(page)), _times(page)
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    page.wait_for_timeout(200)
    assert all(abs(t - 2.9) < 0.02 for t in _times(page)), _times(page)
    page.keyboard.press(" ")
    assert page.locator("#evidence-play").inner_text() == "❚❚ Pause"
    page.wait_for_timeout(700)
    assert page.evaluate(f"{VIDEOS}[0].paused") is False
    page.keyboard.press(" ")
    assert page.evaluate(f"{VIDEOS}.every(v => v.paused)")
    assert _times(page)[0] > 3.0, "it played"
    assert page.evaluate("window.scrollY") == 0, "space did not scroll the page"
    assert page.errors == []
