"""The fusion-and-tracking stage against the database, on a generated scene with known truth.

The scene generator (simulation) writes a site file, one detections file per camera and the
true trajectories; the stage must turn the stored detections into tracks close to the truth,
and then the conflicts stage must run on its output.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conflicts.models import StudyResults, Track
from core.fusion.detections import concat_tables, table_from_records
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from simulation import Scene, congested, evaluate, generate_scene, write_scene
from tests.offsets_study_factory import offsets_study
from video_ingest.models import DetectionsFile
from worker.stages.measures import study_conflicts
from worker.stages.track import study_track

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: tracks generated scenes


@pytest.fixture(scope="module")
def scene() -> Scene:
    return generate_scene(congested(seed=11, duration_s=20.0))


@pytest.fixture(scope="module")
def scene_files(scene: Scene, tmp_path_factory) -> dict[str, Path]:
    return write_scene(scene, tmp_path_factory.mktemp("scene"))


@pytest.fixture
def scene_study(north_team, scene: Scene, scene_files: dict[str, Path], demo_clip: Path):
    # Each clip typed with the offset its detections were stamped with (tracking stamps them with the clip's).
    typed = {rig.name: rig.start_s + rig.clock_error_s for rig in scene.rigs}
    return offsets_study(north_team, scene_files, demo_clip, typed=typed, seconds=20.0)


def _run(study, kind: str, service) -> Job:
    job = job_create(kind=kind, site=study.site, study=study, subject=str(study))
    run_job(job_id=job.pk, service=service)
    job.refresh_from_db()
    return job


def test_tracking_turns_stored_detections_into_trajectories_close_to_the_truth(
    scene_study, scene_files, scene: Scene
) -> None:
    job = _run(scene_study, Job.Kind.TRACK_STUDY, study_track)
    assert job.state == Job.State.SUCCEEDED, job.error
    results = StudyResults.objects.get(study=scene_study)
    tracks = pd.read_csv(results.trajectories.path)
    assert set(tracks.columns) >= {
        "track_id",
        "class",
        "t",
        "frame",
        "x",
        "y",
        "vx",
        "vy",
        "speed",
        "accel",
        "heading_deg",
        "length",
        "width",
    }
    # Scored against the truth by the harness (docs/accuracy.md), through the stored files.
    lines = {rig.name: scene_files[rig.name].read_text().splitlines() for rig in scene.rigs}
    table = concat_tables([table_from_records(map(json.loads, lines[name]), camera=name) for name in lines])
    report = evaluate(scene.truth, table, None, None, tracks, scene.layout.study_area)
    assert report.level("tracks").f1 >= 0.9
    assert report.level("tracks").rmse_person_m <= 0.3
    assert Track.objects.filter(study=scene_study).count() == tracks["track_id"].nunique()
    assert "Nothing changed" in _run(scene_study, Job.Kind.TRACK_STUDY, study_track).stage
    # The conflicts stage runs on what tracking wrote.
    conflicts_job = _run(scene_study, Job.Kind.CONFLICTS_STUDY, study_conflicts)
    assert conflicts_job.state == Job.State.SUCCEEDED, conflicts_job.error


def test_tracking_refuses_a_camera_without_calibration(scene_study) -> None:
    camera = scene_study.site.cameras.first()
    camera.H, camera.point_pairs = None, []
    camera.save()
    job = _run(scene_study, Job.Kind.TRACK_STUDY, study_track)
    assert job.state == Job.State.REJECTED
    assert "Calibrate the cameras first" in job.error
    assert camera.name in job.error
    assert not StudyResults.objects.filter(study=scene_study).exclude(trajectories="").exists()


def test_tracking_waits_for_every_clips_detections(scene_study) -> None:
    DetectionsFile.objects.filter(clip__study=scene_study).first().delete()
    job = _run(scene_study, Job.Kind.TRACK_STUDY, study_track)
    assert job.state == Job.State.REJECTED
    assert "Run detection first" in job.error


def test_a_long_recording_is_tracked_in_parallel_chunks_that_stitch_to_what_one_process_gives(
    scene_study, settings
) -> None:
    from core.fusion.detections import concat_tables as concat
    from core.tracking.pipeline import run_chunked
    from worker.models import TrackingRun
    from worker.stages.track import chunk_track, tracking_inputs

    settings.TRACKING_CHUNK_SECONDS, settings.TRACKING_OVERLAP_SECONDS = 8.0, 2.0  # 20 s: 3 chunks
    plan = _run(scene_study, Job.Kind.TRACK_STUDY, study_track)
    assert plan.state == Job.State.SUCCEEDED, plan.error
    assert "Split into 3 chunks" in plan.stage, plan.error
    chunks = list(Job.objects.filter(kind=Job.Kind.TRACK_CHUNK, study=scene_study).order_by("chunk_index"))
    assert [c.chunk_index for c in chunks] == [0, 1, 2]
    assert all(c.state == Job.State.QUEUED for c in chunks)
    assert not StudyResults.objects.filter(study=scene_study).exclude(trajectories="").exists()
    for job in (chunks[2], chunks[0]):  # workers take them in any order
        run_job(job_id=job.pk, service=chunk_track)
        job.refresh_from_db()
        assert job.state == Job.State.SUCCEEDED, job.error
        assert "tracked" in job.stage, job.error
        assert not StudyResults.objects.filter(study=scene_study).exclude(trajectories="").exists()
    run_job(job_id=chunks[1].pk, service=chunk_track)
    chunks[1].refresh_from_db()
    assert chunks[1].state == Job.State.SUCCEEDED, chunks[1].error
    assert "Stitched 3 chunks" in chunks[1].stage, chunks[1].error
    assert not TrackingRun.objects.exists(), "the run and its files are gone once stitched"
    stitched = pd.read_csv(StudyResults.objects.get(study=scene_study).trajectories.path)
    # The same chunks in one process (run_chunked) give the same trajectories.
    inputs = tracking_inputs(scene_study)
    tables = [
        table_from_records(map(json.loads, Path(d.file.path).read_text().splitlines()), camera=d.clip.camera.name)
        for d in DetectionsFile.objects.filter(clip__study=scene_study).select_related("clip__camera")
    ]
    serial, _summary, _ = run_chunked(concat(tables), inputs.mappings, inputs.config, chunk_s=8.0, overlap_s=2.0)
    serial["heading_deg"] = serial["heading_deg"].fillna(0.0)
    assert len(stitched) == len(serial)
    assert stitched["track_id"].nunique() == serial["track_id"].nunique()
    np.testing.assert_allclose(
        stitched[["t", "x", "y", "speed"]].to_numpy(),
        serial.sort_values(["track_id", "t"])[["t", "x", "y", "speed"]].to_numpy(),
        atol=1e-4,
    )
    assert Track.objects.filter(study=scene_study).count() == stitched["track_id"].nunique()
