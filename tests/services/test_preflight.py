"""The analysis's pre-flight check (issue 17, item 4): refused before any work, per camera, with where to fix it;
a camera with point pairs and no lens calibration is enough; an analysis's progress is its stages'."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.core.exceptions import ValidationError

from calibration.models import Camera
from calibration.services import site_export
from core.fusion.mapping import mapping_from_site_camera
from jobs.models import Job
from jobs.selectors import job_as_dict
from jobs.services import job_create
from tests.preflight_factory import PAIRS, add_clip, calibrate
from tests.scene_factory import PLAN_POINTS, project
from video_ingest.models import Clip
from video_ingest.preflight import analysis_preflight
from worker.analysis import analysis_start
from worker.stages.track import with_nominal_lens

pytestmark = pytest.mark.django_db


def test_a_camera_without_calibration_refuses_the_analysis_before_any_job_and_says_where_to_fix_it(
    study, owner, demo_clip: Path
) -> None:
    add_clip(study, "cam1", demo_clip)
    add_clip(study, "cam2", demo_clip)
    calibrate(study, "cam1")
    check = analysis_preflight(study=study)
    assert not check.ok
    (cam2,) = check.blocking_cameras
    assert cam2.name == "cam2"
    assert cam2.problems[0].startswith("no ground calibration: click at least 4 points")
    assert cam2.fix_url == f"/cameras/{cam2.camera_id}/calibrate/"
    assert check.messages() == [f"cam2: {cam2.problems[0]}"]
    assert [c.notes for c in check.cameras if c.name == "cam3"] == [
        ["no clip in this study: the analysis leaves this camera out."]
    ]
    with pytest.raises(ValidationError) as refused:
        analysis_start(study=study, user=owner)
    assert refused.value.messages == check.messages(), "the same words as the study page"
    assert not Job.objects.filter(kind__in=[Job.Kind.ANALYZE_STUDY, Job.Kind.DETECT_CLIP]).exists()


def test_fewer_than_four_point_pairs_say_how_many_more(study, demo_clip: Path) -> None:
    add_clip(study, "cam1", demo_clip)
    calibrate(study, "cam1", PAIRS[:2])
    (cam1,) = analysis_preflight(study=study).blocking_cameras
    assert cam1.problems == ["2 point pair(s) so far: add 2 more (4 at least)."]


def test_point_pairs_without_a_lens_calibration_are_enough(study, owner, demo_clip: Path) -> None:
    """The K bug: pairs stored without a fitted homography (a site file imported without ``H``) and no lens were
    refused at tracking with "the camera matrix K is missing"; the camera is a pinhole without distortion."""
    add_clip(study, "cam1", demo_clip)
    Camera.objects.filter(site=study.site, name="cam1").update(point_pairs=PAIRS, H=None, K=None)
    exported = next(c for c in site_export(site=study.site)["cameras"] if c["name"] == "cam1")
    mapping = mapping_from_site_camera(with_nominal_lens(exported))  # what tracking and the evidence build
    assert mapping.to_plan(project(PLAN_POINTS[:3])) == pytest.approx(PLAN_POINTS[:3], abs=0.05)
    assert analysis_preflight(study=study).ok
    assert analysis_start(study=study, user=owner).kind == Job.Kind.ANALYZE_STUDY


def test_overlapping_clips_of_one_camera_are_refused_with_the_clip_table_to_fix(study, demo_clip: Path) -> None:
    add_clip(study, "cam1", demo_clip, name="north-0730.avi")
    add_clip(study, "cam1", demo_clip, offset=20.0, name="north-0731.avi")  # the first runs to 30 s
    calibrate(study, "cam1")
    (cam1,) = analysis_preflight(study=study).blocking_cameras
    assert cam1.problems[0].startswith(
        "clips north-0730.avi (to 30.0 s) and north-0731.avi (from 20 s) overlap by 10.0 s on the study clock"
    )
    assert cam1.fix_url == f"/studies/{study.pk}/#clips-card"


def test_a_study_without_clips_or_with_clips_validating_is_refused(study, demo_clip: Path) -> None:
    assert analysis_preflight(study=study).messages() == ["Upload the study's clips first."]
    clip = add_clip(study, "cam1", demo_clip)
    calibrate(study, "cam1")
    Clip.objects.filter(pk=clip.pk).update(status=Clip.Status.PENDING)
    assert analysis_preflight(study=study).messages() == [
        "Wait until every clip is validated (cam1.avi still pending)."
    ]


def test_a_running_analysis_shows_the_progress_of_its_stages(study, owner, demo_clip: Path) -> None:
    """The analysis's row is written only when a stage ends: its progress is read from its stages, live."""
    add_clip(study, "cam1", demo_clip)
    add_clip(study, "cam2", demo_clip)
    calibrate(study, "cam1")
    calibrate(study, "cam2")
    parent = analysis_start(study=study, user=owner)
    first, second = parent.children.order_by("pk")
    Job.objects.filter(pk=first.pk).update(state=Job.State.RUNNING, progress=96)
    Job.objects.filter(pk=second.pk).update(state=Job.State.RUNNING, progress=50)
    parent.refresh_from_db()
    assert parent.progress == 0  # the row itself, as before
    assert job_as_dict(parent)["progress"] == int(0.68 * 73 / 0.93)  # 53 %: detection's share, 73 % through it


def test_a_finished_job_has_its_last_words_as_its_message(site) -> None:
    job = job_create(kind=Job.Kind.EVIDENCE_STUDY, site=site, subject="x")
    Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED, stage="3 evidence clip(s) of 3 conflict(s)")
    job.refresh_from_db()
    assert job_as_dict(job)["message"] == "3 evidence clip(s) of 3 conflict(s)"
    Job.objects.filter(pk=job.pk).update(stage="Done")
    job.refresh_from_db()
    assert job.message == ""
