"""Image quality over time (issue 20): dark, glare, blur, frozen, dropped and duplicated frames and the detector's
confidence, per window, on synthetic frame sequences with known answers and on a real clip."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from core.perception.errors import ClipError
from core.perception.image_quality import (
    FrameMeter,
    FrameStats,
    QualitySettings,
    assess_quality,
    covered_seconds,
    measure_video,
    unusable_spans,
)
from tests.footage_factory import frame_of, write_variant

FPS = 10.0


@pytest.fixture(scope="module")
def scene() -> np.ndarray:
    from tests.conftest import DEMO_CLIP

    return frame_of(DEMO_CLIP, 100)


def _sequence(scene: np.ndarray, n: int, change=lambda i, f: f, *, seed: int = 0) -> list[FrameStats]:
    """``n`` frames of the scene with sensor noise and a road user walking across (a live picture), each through
    ``change(i, frame)``, at 10 fps with regular timestamps."""
    rng = np.random.default_rng(seed)
    noisy = [np.clip(scene + rng.normal(0, 2.0, scene.shape), 0, 255).astype(np.uint8) for _ in range(3)]
    meter = FrameMeter()
    out = []
    for i in range(n):
        frame = noisy[i % 3].copy()
        x = 40 + (i * 3) % 600
        frame[300:360, x : x + 24] = (40, 60, 200)
        out.append(meter.measure(change(i, frame), i, i / FPS))
    return out


def test_a_clean_clip_is_usable_in_every_window(scene) -> None:
    report = assess_quality(_sequence(scene, 300), fps=FPS, settings=QualitySettings(window_s=10))
    assert [w.usable for w in report.windows] == [True, True, True]
    assert report.usable_s == pytest.approx(30.0) and report.duration_s == pytest.approx(30.0)
    assert all(w.frames == 100 and w.frozen == w.dropped == w.duplicated == 0 for w in report.windows)


def test_dark_glare_and_blurred_windows_are_flagged_with_their_reasons(scene) -> None:
    def change(i: int, frame: np.ndarray) -> np.ndarray:
        if 100 <= i < 200:
            return (frame * 0.12).astype(np.uint8)  # night
        if 200 <= i < 300:
            return cv2.GaussianBlur(frame, (0, 0), 4.0)  # rain on the lens
        if 300 <= i < 400:
            out = frame.copy()
            out[: frame.shape[0] // 3] = 255  # low sun: a third of the picture white
            return out
        return frame

    report = assess_quality(_sequence(scene, 500, change), fps=FPS, settings=QualitySettings(window_s=10))
    verdicts = [(w.usable, [r.split(" ")[0] for r in w.reasons]) for w in report.windows]
    assert verdicts[0] == (True, []) and verdicts[4] == (True, [])
    assert verdicts[1][0] is False and "dark" in verdicts[1][1]
    assert verdicts[2] == (False, ["blurred"])
    assert verdicts[3][0] is False and "glare" in verdicts[3][1]
    assert report.usable_s == pytest.approx(20.0)
    assert unusable_spans([w.as_dict() for w in report.windows], offset_s=5.0)[0][:2] == (15.0, 25.0)


def test_a_frozen_picture_is_found_and_a_still_live_one_is_not(scene) -> None:
    held = {}

    def change(i: int, frame: np.ndarray) -> np.ndarray:
        if 120 <= i < 190:  # the recorder repeats frame 120 for 7 s
            return held.setdefault("f", frame)
        return frame

    report = assess_quality(_sequence(scene, 200, change), fps=FPS, settings=QualitySettings(window_s=10))
    assert report.windows[0].usable and report.windows[0].frozen == 0
    assert report.windows[1].frozen == 70 and not report.windows[1].usable
    assert report.windows[1].reasons[0].startswith("frozen picture")


def test_dropped_and_duplicated_frames_come_from_the_timestamps() -> None:
    stats = []
    t = 0.0
    for i in range(100):
        stats.append(FrameStats(i, t, 120.0, 0.0, 500.0, 5.0 if i else None))
        t += 0.3 if i in (40, 41, 42) else (0.0 if i == 70 else 0.1)  # 6 frames dropped, then one repeated
    report = assess_quality(stats, fps=FPS, settings=QualitySettings(window_s=5))
    assert [(w.dropped, w.duplicated) for w in report.windows] == [(6, 0), (0, 1)]
    assert not report.windows[0].usable and "6 dropped" in report.windows[0].reasons[0]
    assert report.windows[1].usable  # 1 of 50 is under the 5 % allowed
    no_clock = [FrameStats(i, 0.0, 120.0, 0.0, 500.0, 5.0) for i in range(20)]  # an image sequence: no timestamps
    assert assess_quality(no_clock, fps=FPS).windows[0].dropped == 0


def test_the_detector_confidence_per_window_and_a_low_one_flagged() -> None:
    stats = [FrameStats(i, i / FPS, 120.0, 0.0, 500.0, 5.0 if i else None) for i in range(200)]
    scores = [(i / 10, 0.8) for i in range(100)] + [(10 + i / 10, 0.3) for i in range(30)]
    report = assess_quality(stats, fps=FPS, scores=scores, settings=QualitySettings(window_s=10))
    first, second = report.windows
    assert (first.detections, first.score_median, first.usable) == (100, 0.8, True)
    assert (second.detections, second.score_median) == (30, 0.3)
    assert not second.usable and second.reasons[0].startswith("low detector confidence")


def test_empty_and_single_frame_clips(scene) -> None:
    empty = assess_quality([], fps=FPS)
    assert empty.windows == [] and empty.usable_s == 0 and empty.reason == "no frames were decoded"
    one = assess_quality(_sequence(scene, 1), fps=FPS)
    assert len(one.windows) == 1 and one.windows[0].usable and one.duration_s == pytest.approx(0.1)
    assert covered_seconds([], []) == (0.0, 0.0)
    assert covered_seconds([(0, 60), (30, 90)], [(10, 20), (80, 200)]) == (70.0, 90.0)


def test_a_real_clip_vtest_is_usable_and_its_darkened_copy_is_not(vtest_avi: Path, tmp_path: Path) -> None:
    stats, fps = measure_video(vtest_avi)
    assert fps == 10.0 and len(stats) == 795
    report = assess_quality(stats, fps=fps)
    assert [w.usable for w in report.windows] == [True, True]
    assert sum(w.dropped + w.duplicated + w.frozen for w in report.windows) == 0
    night = write_variant(
        vtest_avi, tmp_path / "night.avi", lambda i, f: (f * (0.15 if i >= 300 else 1)).astype(np.uint8), frames=600
    )
    windows = assess_quality(*measure_video(night)[:1], fps=10.0, settings=QualitySettings(window_s=10)).windows
    assert [w.usable for w in windows] == [True] * 3 + [False] * 3
    assert all("dark" in w.reasons[0] for w in windows[3:])


def test_a_clip_that_cannot_be_opened_raises_the_clip_error(tmp_path: Path) -> None:
    bad = tmp_path / "notes.mp4"
    bad.write_text("not a video")
    with pytest.raises(ClipError):
        measure_video(bad)
