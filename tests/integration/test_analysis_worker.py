"""One action from a clip to conflicts on a real worker: detection, tracking, safety measures."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.db import transaction

from calibration import workbench_services as cams
from conflicts.models import StudyResults, Track
from jobs.models import Job
from tests.conftest import wait_for_job
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project
from video_ingest.footage import check_fingerprint
from video_ingest.footage_models import ClipCheck
from video_ingest.models import DetectionsFile, Study
from video_ingest.uploads import clip_create_from_file
from worker.analysis import analysis_start

pytestmark = [pytest.mark.worker, pytest.mark.django_db(transaction=True)]


def test_the_analysis_runs_every_stage_on_the_worker_from_pixels_to_tracks(
    celery_worker_process, study, owner, demo_clip: Path
) -> None:
    Study.objects.filter(pk=study.pk).update(detection_stride=10)  # 30 of the 300 frames: 3 frames/s
    camera = study.site.cameras.get(name="cam1")
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    pairs = [
        {"image": list(map(float, i)), "plan": list(map(float, p))}
        for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
    ]
    cams.camera_pairs_update(camera=camera, pairs=pairs)  # a plausible ground plane for the campus road
    _clip, validation = clip_create_from_file(
        study=study,
        camera=camera,
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=owner,
        move=False,
    )
    assert wait_for_job(validation.pk).state == Job.State.SUCCEEDED
    with transaction.atomic():
        parent = analysis_start(study=study, user=owner)
    parent = wait_for_job(parent.pk, timeout_s=240)
    stages = {job.kind: job for job in parent.children.all()}
    assert parent.state == Job.State.SUCCEEDED, (parent.error, {k: (j.state, j.error) for k, j in stages.items()})
    assert set(stages) == {
        Job.Kind.DETECT_CLIP,
        Job.Kind.TRACK_STUDY,
        Job.Kind.CONFLICTS_STUDY,
        Job.Kind.FOOTAGE_CHECK,
        Job.Kind.EVIDENCE_STUDY,
    }
    assert all(job.state == Job.State.SUCCEEDED and job.progress == 100 for job in stages.values())
    assert DetectionsFile.objects.get(clip__study=study).frame_count == 30
    results = StudyResults.objects.get(study=study)
    assert results.trajectories
    assert results.conflicts_csv
    assert results.summary_csv
    assert Track.objects.filter(study=study, road_user_class="person").count() >= 3, "vtest.avi's pedestrians"
    # Issue 20: the analysis checked the footage, after detection, with the stored detections' confidences.
    check = ClipCheck.objects.get(clip__study=study)
    assert check.state == ClipCheck.State.DONE and check.quality["score_median"] is not None
    assert check.fingerprint == check_fingerprint(check.clip)

    # Analysing again without changes re-uses every stage's output.
    with transaction.atomic():
        again = analysis_start(study=study, user=owner)
    again = wait_for_job(again.pk, timeout_s=120)
    assert again.state == Job.State.SUCCEEDED
    assert "Re-used" in again.children.get(kind=Job.Kind.DETECT_CLIP).stage
    assert "Nothing changed" in again.children.get(kind=Job.Kind.TRACK_STUDY).stage
    assert again.children.get(kind=Job.Kind.FOOTAGE_CHECK).stage == "Every clip's footage check was up to date"
