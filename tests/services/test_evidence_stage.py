"""The video-evidence stage against the database, with real clips, detections and trajectories.

Its inputs are ``tests/evidence_factory.evidence_inputs`` on ``tests/results_factory.build_results``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conflicts.models import Conflict, ConflictEvidence, StudyResults
from conflicts.selectors import conflict_evidence
from conflicts.services import evidence_request
from jobs.models import Job
from jobs.runner import run_job
from tests.evidence_factory import evidence_inputs, frames_of, run_evidence
from tests.results_factory import CID
from video_ingest.models import Clip
from worker.stages.evidence import study_evidence

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: renders and encodes evidence video


def test_the_stage_renders_each_camera_that_saw_a_conflict_in_step_and_keeps_what_is_current(
    study, demo_clip: Path
) -> None:
    evidence_inputs(study, demo_clip)
    job = run_evidence(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    # Conflict 1 (t = 7 s, cam1 + cam2) is covered by both clips; conflicts 2 and 3 by none.
    rows = list(ConflictEvidence.objects.filter(study=study).order_by("camera"))
    assert [(r.conflict_key, r.camera) for r in rows] == [(CID[1], "cam1"), (CID[1], "cam2")]
    assert "2 evidence clip(s)" in job.stage
    for row in rows:
        assert (row.t_from, row.t_to, row.fps, row.frames, row.frames_with_video) == (4.0, 10.0, 10.0, 61, 61)
        assert len(frames_of(row.video.path)) == 61
    assert rows[0].frames_with_detections == 61
    assert rows[1].frames_with_detections == 0  # cam2 has no detections
    shown = {e.camera: e for e in conflict_evidence(conflict=Conflict.objects.get(study=study, conflict_id=CID[1]))}
    assert set(shown) == {"cam1", "cam2"}, "the cameras that saw it"
    assert shown["cam1"].evidence == rows[0]
    assert shown["cam2"].evidence == rows[1]
    # Conflict 3 names no cameras: every camera of the site is listed, and no clip covers 17:00.
    late = conflict_evidence(conflict=Conflict.objects.get(study=study, conflict_id=CID[3]))
    assert [(e.camera, e.clip, e.evidence) for e in late] == [
        ("cam1", None, None),
        ("cam2", None, None),
        ("cam3", None, None),
    ]
    again = run_evidence(study)
    assert again.state == Job.State.SUCCEEDED
    assert "up to date" in again.stage


def test_new_trajectories_make_the_old_evidence_stale_and_the_stage_replaces_its_files(study, demo_clip: Path) -> None:
    evidence_inputs(study, demo_clip)
    run_evidence(study)
    old = ConflictEvidence.objects.get(study=study, camera="cam1")
    old_path = Path(old.video.path)
    StudyResults.objects.filter(study=study).update(tracking_fingerprint="a new tracking run")
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    assert all(e.evidence is None for e in conflict_evidence(conflict=conflict)), "stale evidence is not shown"
    assert run_evidence(study).state == Job.State.SUCCEEDED
    new = ConflictEvidence.objects.get(study=study, camera="cam1")
    assert new.pk == old.pk
    assert new.video.name != old.video.name
    assert Path(new.video.path).is_file()
    assert not old_path.exists()
    assert all(e.evidence is not None for e in conflict_evidence(conflict=conflict) if e.clip is not None)


def test_a_reviewer_asks_for_one_conflicts_evidence_and_a_gone_conflict_is_explained(
    study, owner, demo_clip: Path
) -> None:
    evidence_inputs(study, demo_clip)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    job = evidence_request(conflict=conflict, user=owner)
    assert job.conflict_key == CID[1]
    assert job.state == Job.State.QUEUED
    assert job.celery_task_id
    assert evidence_request(conflict=conflict, user=owner) == job, "one job at a time per conflict"
    run_job(job_id=job.pk, service=study_evidence)
    job.refresh_from_db()
    assert job.state == Job.State.SUCCEEDED
    assert ConflictEvidence.objects.filter(conflict_key=CID[1]).count() == 2
    gone = run_evidence(study, conflict_key="9-9-999")
    assert gone.state == Job.State.REJECTED
    assert "no longer in the study" in gone.error


def test_a_clip_that_stops_decoding_rejects_the_job_and_stores_no_evidence(
    study, demo_clip: Path, truncated_clip: Path
) -> None:
    evidence_inputs(study, truncated_clip)  # half the bytes: decodes to about 15 s, then stops
    Clip.objects.filter(study=study).update(frame_count=300)
    # Conflict 1 at 7 s decodes; put it at 25 s, past where the file stops.
    Conflict.objects.filter(study=study, conflict_id=CID[1]).update(t_min_ttc=25.0)
    job = run_evidence(study)
    assert job.state == Job.State.REJECTED
    assert "stops decoding" in job.error
    assert "upload a complete copy" in job.error
    assert not ConflictEvidence.objects.filter(study=study).exists()
    evidence_dir = Path(study.clips.first().file.path).parents[2] / "evidence"
    assert not evidence_dir.exists() or not any(p.is_file() for p in evidence_dir.rglob("*"))


def test_evidence_of_conflicts_that_no_longer_exist_is_deleted_with_its_files(study, demo_clip: Path) -> None:
    evidence_inputs(study, demo_clip)
    run_evidence(study)
    paths = [Path(e.video.path) for e in ConflictEvidence.objects.filter(study=study)]
    Conflict.objects.filter(study=study, conflict_id=CID[1]).delete()
    assert run_evidence(study).state == Job.State.SUCCEEDED
    assert not ConflictEvidence.objects.filter(study=study).exists()
    assert not any(p.exists() for p in paths)
