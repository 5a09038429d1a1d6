"""A long clip's detection in chunks, one job each: together they give what one run over the clip gives."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from django.core.files.base import ContentFile

from calibration.pairs_services import camera_pairs_update
from core.clock import stamp_times
from core.perception import read_detections
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.scene_factory import PLAN_POINTS, project
from video_ingest.models import Clip, DetectionsChunk, DetectionsFile, Study
from video_ingest.services import clip_validate
from video_ingest.uploads import clip_create_from_file
from worker.analysis import analysis_start
from worker.chunks import chunk_ranges
from worker.stages.detect import chunks_merge, clip_detect

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: real models on every chunk of a clip


def test_chunks_cover_the_clip_on_the_stride_grid() -> None:
    assert chunk_ranges(0, 1, 100) == []
    assert chunk_ranges(300, 10, 130) == [(0, 130), (130, 260), (260, 300)]
    assert chunk_ranges(300, 7, 100) == [(0, 105), (105, 210), (210, 300)]  # 100 rounded up to 15 × 7
    assert chunk_ranges(50, 1, 100) == [(0, 50)]
    for count, stride, size in [(1000, 3, 97), (999, 10, 10), (10, 4, 1)]:
        ranges = chunk_ranges(count, stride, size)
        assert ranges[0][0] == 0
        assert ranges[-1][1] == count
        assert all(a[1] == b[0] for a, b in itertools.pairwise(ranges))
        assert all(start % stride == 0 for start, _ in ranges)


@pytest.fixture
def valid_clip(study: Study, demo_clip: Path) -> Clip:
    Study.objects.filter(pk=study.pk).update(detection_stride=10)  # 30 of the 300 frames
    clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=1.0,
        user=None,
        move=False,
        enqueue=False,
    )
    run_job(job_id=job.pk, service=clip_validate)
    clip.refresh_from_db()
    camera_pairs_update(  # the analysis's pre-flight check refuses an uncalibrated camera
        camera=clip.camera,
        pairs=[
            {"image": list(map(float, i)), "plan": list(map(float, p))}
            for i, p in zip(project(PLAN_POINTS), PLAN_POINTS, strict=True)
        ],
    )
    return clip


def _run(job: Job) -> Job:
    run_job(job_id=job.pk, service=clip_detect)
    job.refresh_from_db()
    return job


def test_an_analysis_cuts_a_long_clip_into_chunk_jobs_whose_detections_join_into_the_clips(
    valid_clip: Clip, owner, settings
) -> None:
    settings.DETECTION_CHUNK_FRAMES = 130  # the last chunk starts at frame 260: it seeks there
    parent = analysis_start(study=valid_clip.study, user=owner)
    chunks = list(parent.children.order_by("frame_start"))
    assert [(j.frame_start, j.frame_end) for j in chunks] == [(0, 130), (130, 260), (260, 300)]
    assert chunks[2].subject == "cam1: cam1.avi, frames 260–299"
    # Workers take the chunks in any order; the clip's file appears only when the last one is in.
    for job in (chunks[2], chunks[0]):
        assert _run(job).state == Job.State.SUCCEEDED, job.error
        assert not DetectionsFile.objects.filter(clip=valid_clip).exists()
    last = _run(chunks[1])
    assert last.state == Job.State.SUCCEEDED
    assert "complete" in last.stage
    joined = DetectionsFile.objects.get(clip=valid_clip)
    assert not DetectionsChunk.objects.exists(), "the chunk files are gone once joined"
    records = list(read_detections(joined.file.path))
    assert [r["frame"] for r in records] == list(range(0, 300, 10))
    assert joined.frame_count == 30
    # One job over the whole clip gives the same detections.
    whole_job = job_create(
        kind=Job.Kind.DETECT_CLIP, site=valid_clip.study.site, study=valid_clip.study, clip=valid_clip, subject="whole"
    )
    DetectionsFile.objects.filter(clip=valid_clip).update(fingerprint="force a fresh run")
    assert _run(whole_job).state == Job.State.SUCCEEDED
    whole = list(read_detections(DetectionsFile.objects.get(clip=valid_clip).file.path))
    assert [r["t"] for r in whole] == [r["t"] for r in records]
    for a, b in zip(records, whole, strict=True):
        assert [o["class"] for o in a["objects"]] == [o["class"] for o in b["objects"]], a["frame"]
        np.testing.assert_allclose([o["box"] for o in a["objects"]], [o["box"] for o in b["objects"]], atol=1e-3)


def test_a_chunk_run_again_reuses_its_file_and_a_joined_clip_reuses_everything(
    valid_clip: Clip, owner, settings
) -> None:
    settings.DETECTION_CHUNK_FRAMES = 150
    parent = analysis_start(study=valid_clip.study, user=owner)
    first, second = parent.children.order_by("frame_start")
    _run(first)
    Job.objects.filter(pk=first.pk).update(state=Job.State.QUEUED)  # redelivered after its worker died
    assert "Re-used the detections of frames 0–149" in _run(first).stage
    _run(second)
    Job.objects.filter(pk=second.pk).update(state=Job.State.QUEUED)
    assert "Re-used the detections of an identical earlier run" in _run(second).stage


def test_chunks_detected_on_both_sides_of_a_corrected_drift_join_on_the_clips_clock_now(valid_clip: Clip) -> None:
    """A failed analysis leaves its finished chunks; the clip's drift is typed before the retry: the chunks detected
    before it are re-stamped as they join (one file, one clock), the others are copied as they are."""
    Clip.objects.filter(pk=valid_clip.pk).update(clock_drift_s_per_h=36.0)
    valid_clip.refresh_from_db()

    def chunk(start: int, end: int, drift: float) -> list[str]:
        stamps = {f: round(float(stamp_times(f, 1.0, 10.0, drift)), 6) for f in range(start, end, 10)}
        lines = [json.dumps({"camera": "cam1", "frame": f, "t": t, "objects": []}) for f, t in stamps.items()]
        row = DetectionsChunk(clip=valid_clip, frame_start=start, frame_end=end, fingerprint="fp",
                              frame_count=len(lines), object_count=0, seconds=0.0)  # fmt: skip
        row.file.save(f"chunk-{start}.jsonl", ContentFile(("\n".join(lines) + "\n").encode()), save=True)
        return lines

    chunk(0, 150, 0.0)  # detected before the drift was typed
    after = chunk(150, 300, 36.0)
    assert chunks_merge(clip=valid_clip, fingerprint="fp", ranges=[(0, 150), (150, 300)])
    merged = DetectionsFile.objects.get(clip=valid_clip)
    lines = Path(merged.file.path).read_text().splitlines()
    assert lines[15:] == after  # already on the clip's clock: byte for byte
    records = list(read_detections(merged.file.path))
    assert [r["frame"] for r in records] == list(range(0, 300, 10))
    assert [r["t"] for r in records] == [round(float(stamp_times(f, 1.0, 10.0, 36.0)), 6) for f in range(0, 300, 10)]
