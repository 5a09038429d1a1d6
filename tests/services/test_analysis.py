"""The analysis job's fan-out and fan-in, on the Job rows (the stages themselves are tested apart)."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.core.exceptions import ValidationError

from calibration.pairs_services import camera_pairs_update
from jobs.models import Job
from jobs.services import job_create, job_retry
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project
from video_ingest.models import Clip
from video_ingest.uploads import clip_create_from_file
from worker.analysis import analysis_advance, analysis_start

pytestmark = pytest.mark.django_db


@pytest.fixture
def two_valid_clips(study, demo_clip: Path) -> list[Clip]:
    clips = []
    for camera in ("cam1", "cam2"):
        clip, job = clip_create_from_file(
            study=study,
            camera=study.site.cameras.get(name=camera),
            source=demo_clip,
            original_name=f"{camera}.avi",
            start_offset_s=0.0,
            user=None,
            move=False,
            enqueue=False,
        )
        Clip.objects.filter(pk=clip.pk).update(status=Clip.Status.VALID, fps=10.0, frame_count=300)
        Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED)
        calibrate(study.site.cameras.get(name=camera))  # the pre-flight check refuses an uncalibrated camera
        clips.append(clip)
    return clips


def calibrate(camera) -> None:
    """Give ``camera`` its image size and point pairs of the scene factory's ground plane (no lens model)."""
    camera.image_width, camera.image_height = WIDTH, HEIGHT
    camera.save()
    pairs = [
        {"image": list(map(float, i)), "plan": list(map(float, p))}
        for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
    ]
    camera_pairs_update(camera=camera, pairs=pairs)


def _finish(job: Job, state: str = Job.State.SUCCEEDED, error: str = "") -> None:
    Job.objects.filter(pk=job.pk).update(state=state, progress=100 if state == Job.State.SUCCEEDED else 40, error=error)
    assert job.parent_id is not None
    analysis_advance(parent_id=job.parent_id)


def test_analysis_detects_every_clip_then_tracks_then_computes_conflicts_then_checks_footage_then_renders_evidence(
    study, owner, two_valid_clips, django_capture_on_commit_callbacks
) -> None:
    with django_capture_on_commit_callbacks() as sent:
        parent = analysis_start(study=study, user=owner)
    assert len(sent) == 1, "the detection jobs go out together, as one Celery group"
    detect = list(parent.children.order_by("pk"))
    assert [j.kind for j in detect] == [Job.Kind.DETECT_CLIP] * 2
    assert {j.clip for j in detect} == set(two_valid_clips)
    _finish(detect[0])
    assert not parent.children.filter(kind=Job.Kind.TRACK_STUDY).exists(), "tracking waits for every clip"
    parent.refresh_from_db()
    assert parent.state == Job.State.RUNNING
    assert parent.progress == 36  # half of detection's 68 % of the 93 % this analysis's stages (no chunks) weigh
    _finish(detect[1])
    track = parent.children.get(kind=Job.Kind.TRACK_STUDY)
    assert track.state == Job.State.QUEUED
    assert track.celery_task_id
    _finish(track)
    conflicts = parent.children.get(kind=Job.Kind.CONFLICTS_STUDY)
    _finish(conflicts)
    parent.refresh_from_db()
    assert (parent.state, parent.stage) == (Job.State.RUNNING, "Footage checks")
    footage = parent.children.get(kind=Job.Kind.FOOTAGE_CHECK)  # issue 20: every analysed study has its checks
    assert footage.state == Job.State.QUEUED and footage.study_id == study.pk
    assert not parent.children.filter(kind=Job.Kind.EVIDENCE_STUDY).exists(), "the evidence waits for the marks"
    _finish(footage)
    parent.refresh_from_db()
    assert (parent.state, parent.stage) == (Job.State.RUNNING, "Video evidence")
    evidence = parent.children.get(kind=Job.Kind.EVIDENCE_STUDY)
    assert evidence.state == Job.State.QUEUED
    assert evidence.conflict_key == ""
    _finish(evidence)
    parent.refresh_from_db()
    assert (parent.state, parent.progress, parent.stage) == (Job.State.SUCCEEDED, 100, "Done")


def test_a_failed_stage_stops_the_analysis_and_its_retry_carries_it_on(study, owner, two_valid_clips) -> None:
    parent = analysis_start(study=study, user=owner)
    first, second = parent.children.order_by("pk")
    _finish(first)
    _finish(second, Job.State.REJECTED, "cam2: the clip stops decoding at 0:00:12.")
    parent.refresh_from_db()
    assert parent.state == Job.State.FAILED
    assert "stops decoding" in parent.error
    assert "press Retry on this analysis" in parent.error  # the button its row has (a rejected stage has none)
    job_retry(job=parent)  # retries the stage that failed
    second.refresh_from_db()
    assert second.state == Job.State.QUEUED
    _finish(second)
    parent.refresh_from_db()
    assert parent.state == Job.State.RUNNING
    assert parent.children.filter(kind=Job.Kind.TRACK_STUDY).exists()


def test_an_analysis_needs_validated_clips_and_only_runs_once_at_a_time(study, owner, two_valid_clips) -> None:
    analysis_start(study=study, user=owner)
    with pytest.raises(ValidationError, match="already running"):
        analysis_start(study=study, user=owner)
    Job.objects.filter(kind=Job.Kind.ANALYZE_STUDY).update(state=Job.State.SUCCEEDED)
    Clip.objects.filter(pk=two_valid_clips[0].pk).update(status=Clip.Status.PENDING)
    with pytest.raises(ValidationError, match="Wait until every clip is validated"):
        analysis_start(study=study, user=owner)


def test_the_safety_measures_wait_for_every_tracking_chunk_of_a_long_recording(study, owner, two_valid_clips) -> None:
    parent = analysis_start(study=study, user=owner)
    for job in parent.children.all():
        _finish(job)
    track = parent.children.get(kind=Job.Kind.TRACK_STUDY)
    chunks = []
    for index in range(2):  # what the tracking job queues for a recording of two chunks
        chunk = job_create(
            kind=Job.Kind.TRACK_CHUNK,
            site=study.site,
            study=study,
            subject=f"chunk {index}",
            parent=parent,
            chunk_index=index,
        )
        chunks.append(Job.objects.get(pk=chunk.pk))
    _finish(track)
    _finish(chunks[0])
    assert not parent.children.filter(kind=Job.Kind.CONFLICTS_STUDY).exists(), "chunk 2 is still tracking"
    _finish(chunks[1])
    assert parent.children.filter(kind=Job.Kind.CONFLICTS_STUDY).exists()
