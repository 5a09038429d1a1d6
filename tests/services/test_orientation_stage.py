"""The tracking stage fills the trajectories file's orientation columns from the stored detections' keypoints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conflicts.models import StudyResults
from conflicts.selectors import trajectory_store
from core.behaviour.attention import angle_diff_deg
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from simulation import DetectorModel, congested, generate_scene, write_scene
from tests.offsets_study_factory import offsets_study
from video_ingest.models import Study
from worker.stages.track import study_track

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: tracks a generated scene

CAMERAS = ("cam1", "cam2", "cam3")


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory) -> dict[str, Path]:
    scene = generate_scene(congested(seed=11, duration_s=15.0, detector=DetectorModel(head_turns=True)))
    return write_scene(scene, tmp_path_factory.mktemp("scene"))


def _late(files: dict[str, Path], folder: Path, late_s: dict[str, float]) -> dict[str, Path]:
    """``files`` with each named camera's detection times ``late_s`` later (as if detected while its clip was
    typed that much later)."""
    out = dict(files)
    for camera, late in late_s.items():
        records = [json.loads(line) for line in files[camera].read_text().splitlines()]
        for record in records:
            record["t"] = round(record["t"] + late, 6)
        out[camera] = folder / f"{camera}.jsonl"
        out[camera].write_text("".join(json.dumps(r) + "\n" for r in records))
    return out


def _trajectories(study: Study) -> pd.DataFrame:
    job = job_create(kind=Job.Kind.TRACK_STUDY, site=study.site, study=study, subject=str(study))
    run_job(job_id=job.pk, service=study_track)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED, job.error
    return pd.read_csv(StudyResults.objects.get(study=study).trajectories.path)


def test_the_stage_writes_each_pedestrians_body_and_head_heading(north_team, scene_files, demo_clip) -> None:
    study = offsets_study(north_team, scene_files, demo_clip, typed=dict.fromkeys(CAMERAS, 0.0))
    tracks = _trajectories(study)
    assert list(tracks.columns[-3:]) == ["body_heading_deg", "head_heading_deg", "orientation_conf"]
    people = tracks[tracks["class"] == "person"]
    assert tracks.loc[tracks["class"] != "person", "body_heading_deg"].isna().all()
    walking = people[people["speed"] > 0.8].dropna(subset=["body_heading_deg"])
    assert len(walking) > 0.5 * (people["speed"] > 0.8).sum()  # most walking steps have an estimate
    err = angle_diff_deg(walking["body_heading_deg"].to_numpy(), walking["heading_deg"].to_numpy())
    assert np.median(err) < 20.0  # the body faces the walking direction
    # The pages' columnar cache carries the columns too.
    store = trajectory_store(results=StudyResults.objects.get(study=study))
    assert store is not None
    series = store.series(str(walking["track_id"].iloc[0]))
    assert series is not None and np.isfinite(series.columns["body_heading_deg"]).any()


def test_keypoints_detected_under_an_older_offset_are_read_on_the_clip_s_clock_now(
    north_team, scene_files, demo_clip, tmp_path
) -> None:
    # The harness stamped cam2 0.39 s and cam3 1.02 s in (their typed offsets). Files written 0.6 s and 0.8 s
    # later (detected while the clips were typed wrongly), clips typed right now: the tracking re-stamps the
    # detections, and the orientation must re-stamp the keypoints the same way or it looks at the wrong people.
    typed = {"cam1": 0.0, "cam2": 0.39, "cam3": 1.02}
    right = _trajectories(offsets_study(north_team, scene_files, demo_clip, typed=typed, site_name="As stamped"))
    late_files = _late(scene_files, tmp_path, {"cam2": 0.6, "cam3": 0.8})
    late = _trajectories(offsets_study(north_team, late_files, demo_clip, typed=typed, site_name="Late"))
    # The same tracks and orientations; a slot's time may differ in its 4th decimal (the file's rounding of
    # k / 15 s from an origin moved by the re-stamping's microseconds).
    pd.testing.assert_frame_equal(late, right, check_exact=False, atol=1.5e-4, rtol=0.0)
    orientation = ["body_heading_deg", "head_heading_deg", "orientation_conf"]
    pd.testing.assert_frame_equal(late[orientation], right[orientation])
