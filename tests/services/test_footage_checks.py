"""The footage checks against the database (issue 20 items 2–3): a clip of a camera bumped since its calibration is
flagged with its shift in pixels and metres, its calibration carried over to a new camera within 0.1 m; a darkened
clip's minutes are excluded from the time the counts and conflicts cover; results are stored and go stale."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest
from django.core.exceptions import ValidationError

from calibration.pairs_services import camera_pairs_update
from core.geometry.homography import apply_homography, image_to_plan
from tests.footage_factory import motion, moved, scene_pairs, validated_clip, write_variant
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project, true_homography
from video_ingest.footage import (
    calibration_carry_over,
    footage_check_clip,
    stale_clips,
    study_footage,
    timeline_figure,
)
from video_ingest.footage_jobs import footage_check_start, study_footage_check
from video_ingest.footage_models import ClipCheck
from video_ingest.services import study_create

pytestmark = pytest.mark.django_db

BUMP = motion((WIDTH, HEIGHT), 4.0, -3.0, 0.5)


@pytest.fixture
def calibrated(study, owner, demo_clip: Path):
    """The study's cam1 clip (the camera's calibration frame), cam1 calibrated with the scene's exact pairs."""
    clip = validated_clip(study, demo_clip, user=owner, name="cam1-0730.avi")
    camera_pairs_update(camera=clip.camera, pairs=scene_pairs())
    clip.camera.refresh_from_db()
    return clip


@pytest.fixture
def later(study, owner):
    return study_create(
        site=study.site,
        name="After the storm",
        recorded_on=dt.date(2026, 4, 2),
        start_time=dt.time(8),
        created_by=owner,
    )


def test_the_calibration_clip_itself_is_still_and_usable(calibrated) -> None:
    check = footage_check_clip(clip=calibrated)
    assert check.state == ClipCheck.State.DONE and not check.moved
    assert check.motion["verdict"] == "still" and check.motion["shift_px"] < 0.05
    assert check.motion["shift_m"] < 0.01
    assert check.reference == f"cam1-0730.avi (clip {calibrated.pk}) frame 150"
    assert check.usable_s == pytest.approx(30.0) and check.duration_s == pytest.approx(30.0)
    assert stale_clips(calibrated.study) == []
    footage = study_footage(study=calibrated.study)
    assert (footage.covered_s, footage.recorded_s) == (pytest.approx(30.0), pytest.approx(30.0))
    assert footage.excluded == [] and not footage.rows[0].carry_over_possible


def test_a_bumped_camera_is_flagged_in_px_and_metres_and_its_calibration_carried_over_within_a_decimetre(
    calibrated, later, owner, demo_clip: Path, tmp_path: Path
) -> None:
    bumped = write_variant(demo_clip, tmp_path / "cam1-0800.avi", lambda i, f: moved(f, BUMP))
    clip = validated_clip(later, bumped, user=owner)
    check = footage_check_clip(clip=clip)
    points = project(PLAN_POINTS)
    true_px = np.linalg.norm(apply_homography(BUMP, points) - points, axis=1).max()
    true_m = np.linalg.norm(image_to_plan(None, true_homography(), apply_homography(BUMP, points)) - PLAN_POINTS,
                            axis=1).max()  # fmt: skip
    assert check.moved and check.motion["verdict"] == "moved"
    assert check.motion["shift_px"] == pytest.approx(true_px, abs=0.5)
    assert check.motion["shift_m"] == pytest.approx(true_m, abs=0.1) and true_m > 0.3
    row = study_footage(study=later).rows[0]
    assert row.carry_over_possible

    new = calibration_carry_over(clip=clip)
    clip.refresh_from_db()
    assert clip.camera_id == new.pk and new.name == "cam1 moved (After the storm)"
    assert calibrated.camera.point_pairs == scene_pairs()  # the old camera keeps its calibration
    assert len(new.point_pairs) == len(PLAN_POINTS) and new.H is not None
    assert (new.image_width, new.image_height) == (WIDTH, HEIGHT)
    grid = np.array([[x, y] for x in np.linspace(-6, 6, 7) for y in np.linspace(1, 14, 7)])
    seen_at = apply_homography(BUMP, project(grid))  # where the bumped camera sees each ground point
    assert np.linalg.norm(image_to_plan(None, new.H, seen_at) - grid, axis=1).max() < 0.1
    # The new camera's calibration frame is the bumped clip: checked again, it is as calibrated.
    again = footage_check_clip(clip=clip)
    assert again.motion["verdict"] == "still" and not again.moved
    with pytest.raises(ValidationError, match="Only a clip whose whole length"):
        calibration_carry_over(clip=clip)


def test_a_moved_camera_s_time_is_out_of_the_rates_until_its_calibration_is_carried_over_and_checked_again(
    calibrated, later, owner, demo_clip: Path, tmp_path: Path
) -> None:
    from conflicts.footage_marks import conflicts_footage_apply
    from conflicts.models import Conflict
    from video_ingest.footage_coverage import study_coverage
    from video_ingest.models import Clip

    # The later study: cam1 bumped for its whole 30 s clip; cam2 records its first 15 s, checked and usable.
    clip = validated_clip(later, write_variant(demo_clip, tmp_path / "cam1-0800.avi", lambda i, f: moved(f, BUMP)),
                          user=owner)  # fmt: skip
    cam2 = Clip.objects.create(study=later, camera=later.site.cameras.get(name="cam2"), file="clips/cam2.avi",
                               original_name="cam2.avi", size_bytes=1, status=Clip.Status.VALID, fps=10.0,
                               frame_count=150, duration_s=15.0)  # fmt: skip
    usable = [{"start_s": 0, "end_s": 15, "usable": True, "reasons": []}]
    still = {"verdict": "still", "segments": []}
    ClipCheck.objects.create(clip=cam2, state=ClipCheck.State.DONE, motion=still, quality={"windows": usable})
    for key, t in (("seen by cam2", 5.0), ("cam1 alone", 20.0)):
        Conflict.objects.create(study=later, conflict_id=key, t_min_ttc=t, x=0.0, y=0.0, conflict_type="crossing",
                                first_id="1", second_id="2", first_class="car", second_class="pedestrian",
                                severity="conflict", ttc=1.0)  # fmt: skip
    assert footage_check_clip(clip=clip).motion["verdict"] == "moved"
    coverage = study_coverage(study=later)
    assert (coverage.recorded_s, coverage.covered_s) == (pytest.approx(30.0), pytest.approx(15.0))
    assert [e.words for e in coverage.excluded] == ["15–30 s: cam1 camera moved"]
    assert conflicts_footage_apply(study=later) == (1, 0)
    alone = Conflict.objects.get(conflict_id="cam1 alone")
    assert (alone.listing, alone.reason) == (Conflict.Listing.NEEDS_LOOK, "footage not usable here: camera moved")
    footage = study_footage(study=later)
    row = next(r for r in footage.rows if r.clip.pk == clip.pk)
    assert row.usable_s == 0.0 and row.check.usable_s == pytest.approx(30.0), "the picture itself is fine"
    red = [w for w in footage.timeline if not w["usable"]]
    assert [(w["start_s"], w["end_s"]) for w in red] == [(0.0, 30.0)]
    assert red[0]["reasons"][0].startswith("camera moved (up to ")

    calibration_carry_over(clip=clip)
    clip.refresh_from_db()
    # Until the clip is checked against its new calibration its stale result stands: the time stays out.
    assert clip in stale_clips(later) and study_coverage(study=later).covered_s == pytest.approx(15.0)
    assert footage_check_clip(clip=clip).motion["verdict"] == "still"
    assert clip not in stale_clips(later)
    coverage = study_coverage(study=later)
    assert coverage.covered_s == pytest.approx(30.0) and coverage.excluded == []
    assert conflicts_footage_apply(study=later) == (0, 1)
    alone.refresh_from_db()
    assert (alone.listing, alone.reason) == (Conflict.Listing.CONFLICT, "")
    assert next(r for r in study_footage(study=later).rows if r.clip.pk == clip.pk).usable_s == pytest.approx(30.0)


def test_a_darkened_half_is_excluded_from_the_covered_time_with_its_reason(
    calibrated, later, owner, demo_clip: Path, tmp_path: Path, settings
) -> None:
    settings.FOOTAGE_QUALITY_WINDOW_S = 5.0
    night = write_variant(
        demo_clip, tmp_path / "cam1-2100.avi", lambda i, f: (f * (0.12 if i >= 150 else 1)).astype(np.uint8)
    )
    clip = validated_clip(later, night, user=owner)
    check = footage_check_clip(clip=clip)
    assert [w["usable"] for w in check.quality["windows"]] == [True] * 3 + [False] * 3
    assert check.usable_s == pytest.approx(15.0)
    footage = study_footage(study=later)
    assert (footage.covered_s, footage.recorded_s) == (pytest.approx(15.0), pytest.approx(30.0))
    assert footage.excluded == ["15–30 s: cam1 dark, blurred"]  # a dark picture has little contrast too
    assert footage.coverage.sentence() == "cover 15 s of 30 s (excluded: dark 15 s, blurred 15 s)"
    figure = timeline_figure(footage)
    assert [t["name"] for t in figure["data"]] == ["usable", "not usable"]
    assert figure["data"][1]["base"] == [15.0, 20.0, 25.0]
    assert "dark" in figure["data"][1]["customdata"][0][1]


def test_queued_checks_run_once_and_go_stale_when_the_calibration_changes(calibrated, owner) -> None:
    from jobs.models import Job
    from jobs.runner import run_job

    job = footage_check_start(study=calibrated.study, user=owner)
    assert job is not None and job.kind == Job.Kind.FOOTAGE_CHECK and job.state == Job.State.QUEUED
    assert not ClipCheck.objects.exists(), "no row before its result is complete"
    assert study_footage(study=calibrated.study).pending
    assert footage_check_start(study=calibrated.study, user=owner) == job, "one job at a time"
    run_job(job_id=job.pk, service=study_footage_check)
    job.refresh_from_db()
    assert (job.state, job.progress, job.stage) == (Job.State.SUCCEEDED, 100, "Checked 1 clip")
    assert ClipCheck.objects.get(clip=calibrated).state == ClipCheck.State.DONE
    assert not study_footage(study=calibrated.study).pending
    assert footage_check_start(study=calibrated.study, user=owner) is None  # up to date
    camera_pairs_update(camera=calibrated.camera, pairs=scene_pairs()[:-1])
    assert stale_clips(calibrated.study) == [calibrated]
    assert study_footage(study=calibrated.study).any_stale


def test_a_study_without_clips_has_nothing_to_show(study) -> None:
    footage = study_footage(study=study)
    assert footage.rows == [] and footage.timeline == [] and (footage.covered_s, footage.recorded_s) == (0.0, 0.0)
    assert footage_check_start(study=study, user=None) is None
