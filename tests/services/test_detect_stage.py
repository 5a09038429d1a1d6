"""The detection stage on the real demo clip with the real models, against the database."""

from __future__ import annotations

import json
from io import StringIO
from pathlib import Path

import numpy as np
import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from core.clock import stamp_times
from core.fusion.detections import table_from_records
from core.perception import read_detections
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from video_ingest.models import Clip, DetectionsFile, Study
from video_ingest.services import clip_validate
from video_ingest.uploads import clip_create_from_file
from worker.stages.detect import clip_detect
from worker.stages.track import on_study_clock

pytestmark = pytest.mark.django_db


@pytest.fixture
def valid_clip(study: Study, demo_clip: Path) -> Clip:
    Study.objects.filter(pk=study.pk).update(detection_stride=60)  # 5 frames of the 300: a quick test
    clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=2.5,
        user=None,
        move=False,
        enqueue=False,
    )
    run_job(job_id=job.pk, service=clip_validate)
    clip.refresh_from_db()
    return clip


def _detect(clip: Clip) -> Job:
    job = job_create(kind=Job.Kind.DETECT_CLIP, site=clip.study.site, study=clip.study, clip=clip, subject="d")
    run_job(job_id=job.pk, service=clip_detect)
    job.refresh_from_db()
    return job


def test_detection_writes_the_clips_detections_file_with_people_on_the_study_clock(valid_clip: Clip) -> None:
    job = _detect(valid_clip)
    assert job.state == Job.State.SUCCEEDED, job.error
    stored = DetectionsFile.objects.get(clip=valid_clip)
    records = list(read_detections(stored.file.path))
    assert [r["frame"] for r in records] == [0, 60, 120, 180, 240]
    assert stored.frame_count == 5
    assert [r["t"] for r in records] == pytest.approx([2.5, 8.5, 14.5, 20.5, 26.5])  # offset + frame / 10 fps
    people = [o for r in records for o in r["objects"] if o["class"] == "person"]
    assert len(people) >= 10, "vtest.avi shows several pedestrians in every frame"
    assert all(len(p["keypoints"]) == 17 for p in people)
    assert stored.object_count >= len(people)


def test_detection_stamps_with_the_clips_drift_and_a_corrected_drift_re_stamps_without_the_models(
    valid_clip: Clip,
) -> None:
    Clip.objects.filter(pk=valid_clip.pk).update(clock_drift_s_per_h=36.0)  # 1 % : 0.24 s by frame 240
    valid_clip.refresh_from_db()
    assert _detect(valid_clip).state == Job.State.SUCCEEDED
    stored = DetectionsFile.objects.get(clip=valid_clip)
    records = list(read_detections(stored.file.path))
    assert [r["t"] for r in records] == pytest.approx([2.5, 8.56, 14.62, 20.68, 26.74])  # stamp_times, 10 fps
    table = table_from_records(records, camera="cam1")
    assert on_study_clock(table, valid_clip) is table  # tracking recognises the file's drift: not applied twice
    Clip.objects.filter(pk=valid_clip.pk).update(clock_drift_s_per_h=-12.0)  # corrected since
    valid_clip.refresh_from_db()
    assert "Re-used" in _detect(valid_clip).stage  # the models do not run again for a drift
    np.testing.assert_allclose(
        on_study_clock(table, valid_clip).frame_t, stamp_times(table.frame_number, 2.5, 10.0, -12.0), atol=2e-6
    )


def test_detection_is_reused_when_nothing_changed_and_rerun_when_the_rois_change(valid_clip: Clip) -> None:
    _detect(valid_clip)
    first = DetectionsFile.objects.get(clip=valid_clip).fingerprint
    assert "Re-used" in _detect(valid_clip).stage
    camera = valid_clip.camera
    camera.rois = [[[0, 300], [768, 300], [768, 576], [0, 576]]]  # only the lower half of the frame
    camera.save()
    job = _detect(valid_clip)
    stored = DetectionsFile.objects.get(clip=valid_clip)
    assert "Re-used" not in job.stage
    assert stored.fingerprint != first
    grounds = [o["ground"][1] for r in read_detections(stored.file.path) for o in r["objects"]]
    assert grounds, "what is kept stands inside the region"
    assert min(grounds) >= 300 * 0.8, "what is kept stands inside the region"


def test_the_detect_command_writes_a_detections_file(demo_clip: Path, tmp_path: Path) -> None:
    out = tmp_path / "cam1.jsonl"
    stdout = StringIO()
    call_command(
        "detect",
        "--video",
        str(demo_clip),
        "--camera",
        "cam1",
        "--frames",
        "0,150",
        "--out",
        str(out),
        stdout=stdout,
        stderr=StringIO(),
    )
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["frame"] for r in lines] == [0, 150]
    assert "wrote 2 frames" in stdout.getvalue()
    with pytest.raises(CommandError, match=r"(?i)not a video|cannot|could not|missing|no such"):
        call_command(
            "detect", "--video", str(tmp_path / "missing.avi"), "--camera", "c", "--out", str(out), stderr=StringIO()
        )


def _detect_command(demo_clip: Path, out: Path, *extra: str) -> list[dict]:
    call_command(
        "detect", "--video", str(demo_clip), "--camera", "cam1", "--frames", "0,150", "--out", str(out), *extra,
        stdout=StringIO(), stderr=StringIO(),
    )  # fmt: skip
    return [json.loads(line) for line in out.read_text().splitlines()]


def test_detect_with_a_site_file_uses_the_cameras_regions_as_the_analysis_does(demo_clip: Path, tmp_path: Path) -> None:
    roi = [[0.0, 300.0], [768.0, 300.0], [768.0, 576.0], [0.0, 576.0]]
    site = tmp_path / "site.json"
    site.write_text(json.dumps({"name": "Campus", "cameras": [{"name": "cam1", "image_size": [768, 576], "roi": roi}]}))
    whole = _detect_command(demo_clip, tmp_path / "whole.jsonl")
    by_site = _detect_command(demo_clip, tmp_path / "site.jsonl", "--site", str(site))
    by_roi = _detect_command(demo_clip, tmp_path / "roi.jsonl", "--roi", ",".join(f"{v:g}" for p in roi for v in p))
    assert by_site == by_roi  # the same detections as the region given by hand
    kept = [o["ground"][1] for r in by_site for o in r["objects"]]
    assert kept and min(kept) >= 300 * 0.8  # what is kept stands inside the region
    assert sum(len(r["objects"]) for r in whole) > len(kept)  # without it, the whole frame
    with pytest.raises(CommandError, match=r"no camera 'cam9'; it has: cam1"):
        call_command(
            "detect", "--video", str(demo_clip), "--camera", "cam9", "--site", str(site), "--out", str(tmp_path / "x")
        )
    with pytest.raises(CommandError, match="--roi and --site"):
        _detect_command(demo_clip, tmp_path / "both.jsonl", "--site", str(site), "--roi", "0,0,10,0,10,10")


def test_a_calibrated_fisheye_gets_its_lens_and_pose_for_views_only_when_they_are_on() -> None:
    from dataclasses import replace

    from simulation.cameras import default_rigs
    from worker.stages.detect import lens_for_views, perception_config

    rig = next(r for r in default_rigs() if r.model.kind == "fisheye")
    config = perception_config()
    args = ("fisheye", rig.model.K.tolist(), rig.model.dist.tolist(), rig.homography().tolist(), rig.model.image_size)
    assert lens_for_views(replace(config, fisheye_views=False), *args) is None
    lens, pose = lens_for_views(replace(config, fisheye_views=True), *args)
    assert lens.kind == "fisheye"
    assert abs(pose.centre[2] - rig.centre[2]) < 1e-6  # the camera's height recovered from K and H
    assert lens_for_views(replace(config, fisheye_views=True), "pinhole", *args[1:]) is None
    assert lens_for_views(replace(config, fisheye_views=True), "fisheye", None, [], None, (800, 600)) is None


def test_the_motion_gate_setting_reaches_the_stages_pipeline(settings) -> None:
    from worker.stages.detect import perception_config

    settings.PERCEPTION_MOTION_GATE = False
    assert perception_config().motion_gate is False
    settings.PERCEPTION_MOTION_GATE = True
    assert perception_config().motion_gate is True
