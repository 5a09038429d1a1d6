"""A clip's end on the study clock is where its clock stamps the frame after its last (``core.clock.clip_span``,
with its drift) everywhere: the footage coverage and its windows, the pre-flight's overlaps, the recorded span,
the evidence's clip, and the offsets card's recording. Each case has a drift that moves the end by far more than a
frame."""

from __future__ import annotations

from pathlib import Path

import pytest

from calibration.models import Camera
from conflicts.evidence import clip_covering
from conflicts.selectors import observed_span
from tests.preflight_factory import add_clip, calibrate
from video_ingest.clock_offsets import _recording_s
from video_ingest.footage import study_footage
from video_ingest.footage_coverage import study_coverage
from video_ingest.footage_models import ClipCheck
from video_ingest.models import Clip
from video_ingest.preflight import analysis_preflight

pytestmark = pytest.mark.django_db

DRIFT = 36.0  # s/h: 1 %, an hour's clip ends 36 s later (360 frames at 10 fps)


def _hour_clip(study, camera: str, *, drift: float, windows: list[dict[str, object]] | None = None) -> Clip:
    clip = Clip.objects.create(
        study=study, camera=study.site.cameras.get(name=camera), file=f"clips/{camera}.avi",
        original_name=f"{camera}.avi", size_bytes=1, start_offset_s=10.0, clock_drift_s_per_h=drift,
        status=Clip.Status.VALID, fps=10.0, frame_count=36000, duration_s=3600.0,
    )  # fmt: skip
    if windows is not None:
        ClipCheck.objects.create(clip=clip, state=ClipCheck.State.DONE, quality={"windows": windows})
    return clip


def test_a_clips_span_ends_where_its_drifting_clock_stamps_its_end() -> None:
    clip = Clip(start_offset_s=10.0, fps=10.0, frame_count=36000, clock_drift_s_per_h=DRIFT)
    assert clip.study_span() == pytest.approx((10.0, 10.0 + 3636.0))
    assert Clip(start_offset_s=10.0, fps=10.0, frame_count=36000).study_span() == (10.0, 3610.0)
    assert Clip(start_offset_s=10.0, fps=None, frame_count=36000).study_span() is None  # not validated yet
    assert _recording_s([clip]) == pytest.approx(3636.0)


def test_the_coverage_and_the_recorded_span_end_with_the_drift(study) -> None:
    dark = {"start_s": 1800.0, "end_s": 3600.0, "usable": False, "reasons": ["dark (mean luminance 9 of 255)"]}
    light = {"start_s": 0.0, "end_s": 1800.0, "usable": True, "reasons": []}
    _hour_clip(study, "cam1", drift=DRIFT, windows=[light, dark])
    coverage = study_coverage(study=study)
    assert coverage.recorded_s == pytest.approx(3636.0)  # not 3600: the clock ran 1 % slow
    # The window's clip seconds go onto the study clock along the same line: 1800 s in is 1818 s after the start.
    ((start, end),) = coverage.spans
    assert (start, end) == pytest.approx((10.0 + 1818.0, 10.0 + 3636.0))
    assert coverage.covered_s == pytest.approx(1818.0)
    assert observed_span(study=study) == pytest.approx((10.0, 3646.0))
    timeline = study_footage(study=study).timeline
    assert [v for w in timeline for v in (w["start_s"], w["end_s"])] == pytest.approx([10.0, 1828.0, 1828.0, 3646.0])


def test_the_preflight_finds_clips_that_overlap_only_through_the_drift(study, demo_clip: Path) -> None:
    # The first clip is 300 s of frames; with 36 s/h it runs to 303 s, over the second's start at 301.5 s.
    first = add_clip(study, "cam1", demo_clip, name="north-0730.avi")
    add_clip(study, "cam1", demo_clip, offset=301.5, name="north-0735.avi")
    Clip.objects.filter(study=study).update(frame_count=3000)
    calibrate(study, "cam1")
    assert analysis_preflight(study=study).ok  # without a drift: 300 s, no overlap
    Clip.objects.filter(pk=first.pk).update(clock_drift_s_per_h=DRIFT)
    (cam1,) = analysis_preflight(study=study).blocking_cameras
    assert cam1.problems[0].startswith(
        "clips north-0730.avi (to 303.0 s) and north-0735.avi (from 301.5 s) overlap by 1.5 s on the study clock"
    )


def test_the_evidence_finds_the_clip_that_runs_until_a_time_only_with_its_drift() -> None:
    camera = Camera(name="cam1")
    clip = Clip(camera=camera, start_offset_s=10.0, fps=10.0, frame_count=36000, clock_drift_s_per_h=DRIFT)
    later = Clip(camera=camera, start_offset_s=3642.0, fps=10.0, frame_count=36000)
    assert clip_covering([clip, later], "cam1", 3640.0) is clip  # it runs to 3646 s: 3640 s is inside it
    assert clip_covering([Clip(camera=camera, start_offset_s=10.0, fps=10.0, frame_count=36000), later], "cam1",
                         3640.0) is later  # fmt: skip  # without the drift it ends at 3610 s
