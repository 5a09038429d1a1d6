"""The tracking stage fills the trajectories file's orientation columns from the stored detections' keypoints."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from django.core.files.base import ContentFile

from calibration.services import site_import
from conflicts.models import StudyResults
from conflicts.selectors import trajectory_store
from core.behaviour.attention import angle_diff_deg
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from simulation import DetectorModel, congested, generate_scene, write_scene
from video_ingest.models import Clip, DetectionsFile
from video_ingest.services import study_create
from video_ingest.uploads import clip_create_from_file
from worker.stages.track import study_track

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: tracks a generated scene


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory) -> dict[str, Path]:
    scene = generate_scene(congested(seed=11, duration_s=15.0, detector=DetectorModel(head_turns=True)))
    return write_scene(scene, tmp_path_factory.mktemp("scene"))


def _study(team, scene_files, demo_clip, typed: dict[str, float], late_s: dict[str, float], name: str):  # type: ignore[no-untyped-def]
    """A study of the scene's clips typed with ``typed`` offsets, each file's times ``late_s`` later than the
    harness stamped them (as if detected while the clip was typed that much later)."""
    site = site_import(team=team, data=json.loads(scene_files["site"].read_text()), name=name)
    study = study_create(site=site, name="Synthetic", recorded_on=dt.date(2026, 3, 10), start_time=dt.time(8, 0))
    for camera in site.cameras.all():
        clip, _ = clip_create_from_file(
            study=study, camera=camera, source=demo_clip, original_name=f"{camera.name}.avi",
            start_offset_s=typed.get(camera.name, 0.0), user=None, move=False, enqueue=False,
        )  # fmt: skip
        Clip.objects.filter(pk=clip.pk).update(status=Clip.Status.VALID, fps=15.0)
        records = [json.loads(line) for line in scene_files[camera.name].read_text().splitlines()]
        for record in records:
            record["t"] = round(record["t"] + late_s.get(camera.name, 0.0), 6)
        body = "\n".join(json.dumps(r) for r in records) + "\n"
        stored = DetectionsFile(clip=clip, fingerprint=f"s-{camera.name}", frame_count=0, object_count=0, seconds=0)
        stored.file.save(f"{camera.name}.jsonl", ContentFile(body.encode()), save=True)
    return site, study


def _orientation_of(site, study) -> pd.DataFrame:  # type: ignore[no-untyped-def]
    job = job_create(kind=Job.Kind.TRACK_STUDY, site=site, study=study, subject=str(study))
    run_job(job_id=job.pk, service=study_track)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED, job.error
    return pd.read_csv(StudyResults.objects.get(study=study).trajectories.path)


def test_the_stage_writes_each_pedestrians_body_and_head_heading(north_team, scene_files, demo_clip) -> None:
    site = site_import(team=north_team, data=json.loads(scene_files["site"].read_text()))
    study = study_create(site=site, name="Synthetic", recorded_on=dt.date(2026, 3, 10), start_time=dt.time(8, 0))
    for camera in site.cameras.all():
        clip, _ = clip_create_from_file(
            study=study, camera=camera, source=demo_clip, original_name=f"{camera.name}.avi", start_offset_s=0.0,
            user=None, move=False, enqueue=False,
        )  # fmt: skip
        Clip.objects.filter(pk=clip.pk).update(status=Clip.Status.VALID)
        stored = DetectionsFile(clip=clip, fingerprint=f"s-{camera.name}", frame_count=0, object_count=0, seconds=0)
        stored.file.save(f"{camera.name}.jsonl", ContentFile(scene_files[camera.name].read_bytes()), save=True)
    job = job_create(kind=Job.Kind.TRACK_STUDY, site=site, study=study, subject=str(study))
    run_job(job_id=job.pk, service=study_track)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED, job.error
    results = StudyResults.objects.get(study=study)
    tracks = pd.read_csv(results.trajectories.path)
    assert list(tracks.columns[-3:]) == ["body_heading_deg", "head_heading_deg", "orientation_conf"]
    people = tracks[tracks["class"] == "person"]
    assert tracks.loc[tracks["class"] != "person", "body_heading_deg"].isna().all()
    walking = people[people["speed"] > 0.8].dropna(subset=["body_heading_deg"])
    assert len(walking) > 0.5 * (people["speed"] > 0.8).sum()  # most walking steps have an estimate
    err = angle_diff_deg(walking["body_heading_deg"].to_numpy(), walking["heading_deg"].to_numpy())
    assert np.median(err) < 20.0  # the body faces the walking direction
    # The pages' columnar cache carries the columns too.
    store = trajectory_store(results=results)
    series = store.series(str(walking["track_id"].iloc[0]))
    assert series is not None and np.isfinite(series.columns["body_heading_deg"]).any()


def test_keypoints_detected_under_an_older_offset_are_read_on_the_clip_s_clock_now(
    north_team, scene_files, demo_clip
) -> None:
    # The harness stamped cam2 0.39 s and cam3 1.02 s in (their typed offsets). Files written 0.6 s and 0.8 s
    # later (detected while the clips were typed wrongly), clips typed right now: the tracking re-stamps the
    # detections, and the orientation must re-stamp the keypoints the same way or it looks at the wrong people.
    typed = {"cam1": 0.0, "cam2": 0.39, "cam3": 1.02}
    right = _orientation_of(*_study(north_team, scene_files, demo_clip, typed, {}, "As stamped"))
    late = _orientation_of(*_study(north_team, scene_files, demo_clip, typed, {"cam2": 0.6, "cam3": 0.8}, "Late"))
    pd.testing.assert_frame_equal(late, right)
