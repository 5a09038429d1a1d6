"""The clip validation job's service, run in-process on real files against the database."""

from __future__ import annotations

from pathlib import Path

import pytest

from jobs.models import Job
from jobs.runner import run_job
from tests.video_factory import write_clip
from video_ingest.models import Clip, Upload
from video_ingest.services import clip_validate
from video_ingest.uploads import clip_create_from_file

pytestmark = pytest.mark.django_db


def _import(study, path: Path, camera: str = "cam1", owner=None) -> tuple[Clip, Job]:
    return clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name=camera),
        source=path,
        original_name=path.name,
        start_offset_s=0.0,
        user=owner,
        move=False,
        enqueue=False,
    )


def _validate(job: Job) -> Job:
    run_job(job_id=job.pk, service=clip_validate)
    job.refresh_from_db()
    return job


def test_a_good_clip_gets_its_measurements_checksum_and_thumbnail(study, demo_clip: Path) -> None:
    import hashlib

    clip, job = _import(study, demo_clip)
    job = _validate(job)
    clip.refresh_from_db()
    assert (job.state, job.progress, job.error) == (Job.State.SUCCEEDED, 100, "")
    assert job.attempts == 1
    assert job.started_at
    assert job.finished_at
    assert (clip.status, clip.fps, clip.frame_count, clip.width, clip.height) == (
        Clip.Status.VALID,
        10.0,
        300,
        768,
        576,
    )
    assert clip.duration_s == pytest.approx(30.0)
    assert clip.sha256 == hashlib.sha256(demo_clip.read_bytes()).hexdigest()
    assert Path(clip.thumbnail.path).read_bytes()[:2] == b"\xff\xd8"
    clip.camera.refresh_from_db()
    assert (clip.camera.image_width, clip.camera.image_height) == (768, 576)


def test_validating_twice_leaves_the_same_result_and_one_thumbnail(study, demo_clip: Path) -> None:
    clip, job = _import(study, demo_clip)
    _validate(job)
    clip.refresh_from_db()
    first = (clip.fps, clip.frame_count, clip.sha256, clip.thumbnail.name)
    Job.objects.filter(pk=job.pk).update(state=Job.State.QUEUED)  # as a redelivered task would find it
    _validate(job)
    clip.refresh_from_db()
    assert (clip.fps, clip.frame_count, clip.sha256, clip.thumbnail.name) == first
    assert len(list(Path(clip.thumbnail.path).parent.iterdir())) == 1


def test_a_finished_job_is_not_run_again(study, demo_clip: Path) -> None:
    _clip, job = _import(study, demo_clip)
    _validate(job)
    _validate(job)
    assert job.attempts == 1


@pytest.mark.parametrize(
    ("fixture", "words"),
    [
        ("text_as_mp4", "is not a video"),
        ("truncated_clip", "truncated or corrupt"),
    ],
)
def test_a_bad_clip_is_rejected_with_its_reason_and_leaves_no_row_or_file(
    request, study, fixture: str, words: str, django_capture_on_commit_callbacks
) -> None:
    path = request.getfixturevalue(fixture)
    clip, job = _import(study, path)
    stored = Path(clip.file.path)
    assert stored.exists()
    with django_capture_on_commit_callbacks(execute=True):  # files go once the deletion commits
        job = _validate(job)
    assert job.state == Job.State.REJECTED
    assert f"cam1: {path.name} was rejected and removed." in job.error
    assert words in job.error
    assert not Clip.objects.filter(pk=clip.pk).exists()
    assert not Upload.objects.exists()
    assert not stored.exists()
    assert job.clip_id is None
    assert job.subject == f"cam1: {path.name}"


def test_a_zero_length_clip_is_rejected(study, tmp_path: Path) -> None:
    _clip, job = _import(study, write_clip(tmp_path / "zero.avi", frames=0))
    job = _validate(job)
    assert job.state == Job.State.REJECTED
    assert "zero-length" in job.error


def test_a_clip_whose_rate_differs_from_the_studys_others_is_rejected(study, tmp_path: Path) -> None:
    _first, first_job = _import(study, write_clip(tmp_path / "a.avi", fps=10.0), camera="cam1")
    assert _validate(first_job).state == Job.State.SUCCEEDED
    _second, job = _import(study, write_clip(tmp_path / "b.avi", fps=25.0), camera="cam2")
    job = _validate(job)
    assert job.state == Job.State.REJECTED
    assert "25 fps" in job.error
    assert "10 fps" in job.error
    assert "Re-export" in job.error
    assert Clip.objects.filter(study=study).count() == 1


def test_a_clip_of_another_size_than_its_camera_is_rejected(study, tmp_path: Path) -> None:
    _first, job = _import(study, write_clip(tmp_path / "a.avi", size=(320, 240)))
    _validate(job)
    _second, job = _import(study, write_clip(tmp_path / "b.avi", size=(640, 480)))
    job = _validate(job)
    assert job.state == Job.State.REJECTED
    assert "640×480" in job.error
    assert "320×240" in job.error


def test_an_unexpected_error_fails_the_job_so_it_can_be_retried(study, demo_clip: Path) -> None:
    from jobs.services import job_can_retry

    _clip, job = _import(study, demo_clip)

    def broken_service(**_kwargs: object) -> None:
        raise OSError("disk unplugged")

    run_job(job_id=job.pk, service=broken_service)  # type: ignore[arg-type]
    job.refresh_from_db()
    assert job.state == Job.State.FAILED
    assert "disk unplugged" in job.error
    assert "Retry" in job.error
    assert job_can_retry(job)
    assert Clip.objects.filter(pk=job.clip_id).exists(), "a failure keeps the clip for the retry"
