"""Analysis stages run by the worker: each reads its inputs, writes one output, atomically.

Detection: the clip's frames through the ONNX models (core/perception) into the clip's
detections file. Re-running with the same fingerprint re-uses the file. A long clip is cut into
chunks (``DETECTION_CHUNK_FRAMES``), one job each, so its chunks run on every worker at once;
each chunk writes its own file and the last one in joins them into the clip's.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

from django.conf import settings
from django.db import transaction

from config.storage import delete_stored, local_path, store_file
from core.clock import stamp_times
from core.fingerprint import fingerprint_of
from core.fusion.mapping import camera_pose
from core.fusion.stamps import STAMP_TOLERANCE_S
from core.geometry import CameraModel, GeometryError
from core.perception import (
    ClipError,
    GroundPose,
    ModelFileError,
    PipelineConfig,
    RoiError,
    SessionConfig,
    detect_clip,
    detector_min_scores,
    read_detections,
    read_manifest,
    write_detections,
)
from core.perception.io import end_records
from jobs.models import Job
from jobs.runner import JobOutcome
from jobs.services import ProgressReporter
from video_ingest.models import Clip, DetectionsChunk, DetectionsFile
from worker.chunks import chunk_ranges
from worker.perception_settings import models_dir

DETECTION_STAGES = {"Loading models": (0, 3), "Detecting": (3, 97), "Saving detections": (97, 100)}


def perception_config() -> PipelineConfig:
    """The stage's pipeline: ``PERCEPTION_DETECTOR`` with its thresholds, ``PERCEPTION_DETECTOR_PIXELS``,
    ``PERCEPTION_TILES`` (with
    ``PERCEPTION_TILE_OVERLAP``, ``PERCEPTION_TILE_WHOLE``), ``PERCEPTION_FISHEYE_VIEWS``,
    ``PERCEPTION_MOTION_GATE`` and ``PERCEPTION_THREADS`` intra-op threads."""
    return PipelineConfig(
        detector=settings.PERCEPTION_DETECTOR,
        min_scores=detector_min_scores(settings.PERCEPTION_DETECTOR),
        detector_pixels=settings.PERCEPTION_DETECTOR_PIXELS or None,
        tiles=settings.PERCEPTION_TILES,
        tile_overlap=settings.PERCEPTION_TILE_OVERLAP,
        tile_whole=settings.PERCEPTION_TILE_WHOLE,
        fisheye_views=settings.PERCEPTION_FISHEYE_VIEWS,
        motion_gate=settings.PERCEPTION_MOTION_GATE,
        session=SessionConfig(intra_op_threads=settings.PERCEPTION_THREADS),
        models_dir=models_dir(),
    )


def lens_for_views(
    config: PipelineConfig, kind: str, K: Any, dist: Any, H: Any, image_size: tuple[int, int] | None
) -> tuple[CameraModel, GroundPose] | None:
    """The lens model and ground pose of a calibrated fisheye camera when ``config.fisheye_views`` is on, for its
    virtual views; ``None`` otherwise (or when K, H or the image size are missing or unusable: tiles then).

    One rule for the analysis (:func:`fisheye_lens`, from the database) and the command line (``manage.py detect
    --site``, ``analyze --video``, from a site file), so both detect alike."""
    if not config.fisheye_views or kind != "fisheye" or K is None or H is None or not image_size:
        return None
    try:
        lens = CameraModel.create("fisheye", K, dist, (int(image_size[0]), int(image_size[1])))
        pose = camera_pose(lens.K, H)
    except (GeometryError, TypeError, ValueError):
        return None
    return lens, GroundPose(pose.R, pose.centre)


def fisheye_lens(clip: Clip, config: PipelineConfig) -> tuple[CameraModel, GroundPose] | None:
    """:func:`lens_for_views` of the clip's camera (its stored image size, else the clip's frame size)."""
    camera = clip.camera
    size = (int(camera.image_width or clip.width or 0), int(camera.image_height or clip.height or 0))
    return lens_for_views(config, camera.lens, camera.K, camera.dist, camera.H, size if all(size) else None)


def detection_fingerprint(clip: Clip, config: PipelineConfig) -> str:
    """SHA-256 of everything a clip's detections depend on (not the thread count: it changes the speed only, nor the
    clip's start offset or clock drift: they only stamp the times, and tracking re-stamps them)."""
    checksums = {name: spec.sha256 for name, spec in read_manifest(models_dir()).items()}
    used = [config.detector, config.pose, config.vehicle_keypoints]
    payload = {
        "clip_sha256": clip.sha256,
        "fps": clip.fps,
        # Not the clip's offset nor its drift: the tracking stage puts each file on the study clock with the clip's
        # offset and drift of the day (``core.fusion.stamps.restamp``, which reads the clock a file was stamped
        # with and leaves a file stamped so as it is), so a corrected offset or drift re-runs tracking onward,
        # never the models. Held at 0, the value every file detected at offset 0 was hashed with (those keep
        # their fingerprint; a file detected at another offset is detected once more, then never for an offset).
        "start_offset_s": 0.0,
        "stride": clip.study.detection_stride,
        "rois": clip.camera.rois,
        "models": {name: checksums.get(name) for name in used if name},
        "min_scores": dict(config.min_scores),
        "keypoint_min_score": config.keypoint_min_score,
        "min_person_keypoints": config.min_person_keypoints,
        "nms_iou": config.nms_iou,
        "detector_pixels": config.detector_pixels,
        "tiles": list(config.tiles) if config.tiles else None,
        "tile_overlap": config.tile_overlap if config.tiles else None,
        "tile_whole": config.tile_whole if config.tiles else None,
    }
    if config.motion_gate:  # only when on (files detected without it keep their fingerprint)
        payload["motion_gate"] = {
            "method": config.motion_method,
            "refresh_s": config.motion_refresh_s,
            "hold_s": config.motion_hold_s,
        }
    if fisheye_lens(clip, config) is not None:  # only then do the views change anything (older files stay valid)
        camera = clip.camera
        payload["fisheye_views"] = {
            "K": camera.K,
            "dist": camera.dist,
            "H": camera.H,
            "person_px": config.view_person_px,
        }
    return fingerprint_of(payload)


def _detect(
    clip: Clip, config: PipelineConfig, out: Path, report: ProgressReporter, frames: range | None
) -> tuple[int, int] | JobOutcome:
    """Run the models on the clip (every ``stride``-th frame, or ``frames``) into ``out``: (frames, objects)."""
    label = f"{clip.camera.name}: {clip.original_name}"
    lens, pose = fisheye_lens(clip, config) or (None, None)
    try:
        with local_path(clip.file) as path:
            records = detect_clip(
                path,
                clip.camera.name,
                stride=clip.study.detection_stride,
                frames=frames,
                rois=clip.camera.rois or None,
                # Stamped on the study clock as the clip's clock reads today (core.clock.stamp_times): its offset
                # and drift. Neither is in the fingerprint: a later correction re-stamps the file (tracking).
                t_offset=float(clip.start_offset_s),
                drift_s_per_h=float(clip.clock_drift_s_per_h),
                fps=clip.fps,
                config=config,
                on_progress=lambda done, total: report("Detecting", done / max(total, 1)),
                lens=lens,
                pose=pose,
            )
            objects = 0

            def counted() -> Iterator[dict[str, Any]]:
                nonlocal objects
                for record in records:
                    objects += len(record["objects"])
                    yield record

            return write_detections(out, counted()), objects
    except (ClipError, RoiError) as problem:
        return JobOutcome(Job.State.REJECTED, f"{label}: {problem} Nothing was saved.", stage="Rejected")
    except ModelFileError as problem:
        return JobOutcome(
            Job.State.FAILED,
            f"{problem} Reinstall the models (models/ in the repository) and press Retry.",
            stage="Model files",
        )


def clip_detect(*, job: Job, make_reporter: Callable[[dict[str, tuple[int, int]]], ProgressReporter]) -> JobOutcome:
    """Detect road users in every ``detection_stride``-th frame of the job's clip (or of its chunk)."""
    report = make_reporter(DETECTION_STAGES)
    clip = Clip.objects.select_related("camera", "study").filter(pk=job.clip_id).first() if job.clip_id else None
    if clip is None or clip.status != Clip.Status.VALID:
        return JobOutcome(Job.State.REJECTED, "The clip is gone or not validated; validate it and run again.")
    config = perception_config()
    fingerprint = detection_fingerprint(clip, config)
    existing = DetectionsFile.objects.filter(clip=clip).first()
    if (
        existing is not None
        and existing.fingerprint == fingerprint
        and existing.file.storage.exists(existing.file.name or "")
    ):
        return JobOutcome(Job.State.SUCCEEDED, stage="Re-used the detections of an identical earlier run")
    if job.frame_start is not None and job.frame_end is not None:
        return _detect_chunk(job, clip, config, fingerprint, report)
    report("Loading models", 0.0)
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"clip-{clip.pk}.jsonl"
        counts = _detect(clip, config, out, report, None)
        if isinstance(counts, JobOutcome):
            return counts
        report("Saving detections", 0.0)
        stored = store_file(source=out, name=f"studies/{clip.study_id}/detections/clip-{clip.pk}.jsonl", move=True)
    seconds = time.monotonic() - started
    _replace_detections(clip, stored, fingerprint, counts, seconds)
    frames, objects = counts
    return JobOutcome(
        Job.State.SUCCEEDED,
        stage=f"{frames} frames, {objects} road-user detections in {seconds:.0f} s "
        f"({frames / max(seconds, 1e-9):.1f} frames/s)",
    )


def _replace_detections(clip: Clip, stored: str, fingerprint: str, counts: tuple[int, int], seconds: float) -> None:
    old = DetectionsFile.objects.filter(clip=clip).values_list("file", flat=True).first()
    DetectionsFile.objects.update_or_create(
        clip=clip,
        defaults={
            "file": stored,
            "fingerprint": fingerprint,
            "frame_count": counts[0],
            "object_count": counts[1],
            "seconds": seconds,
        },
    )
    if old and old != stored:
        delete_stored(old)


def _detect_chunk(
    job: Job, clip: Clip, config: PipelineConfig, fingerprint: str, report: ProgressReporter
) -> JobOutcome:
    """One chunk of a long clip: its own detections file, then the clip's when every chunk is in."""
    start, end = int(job.frame_start or 0), int(job.frame_end or 0)
    span = f"frames {start}–{end - 1}"
    done = DetectionsChunk.objects.filter(clip=clip, frame_start=start, frame_end=end, fingerprint=fingerprint).first()
    if done is not None and done.file.storage.exists(done.file.name or ""):
        stage = f"Re-used the detections of {span}"
    else:
        report("Loading models", 0.0)
        started = time.monotonic()
        stride = clip.study.detection_stride
        first = -(-start // stride) * stride  # the first frame of the whole-clip grid in this chunk
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / f"clip-{clip.pk}-{start}.jsonl"
            counts = _detect(clip, config, out, report, range(first, end, stride))
            if isinstance(counts, JobOutcome):
                return counts
            report("Saving detections", 0.0)
            stored = store_file(
                source=out, name=f"studies/{clip.study_id}/detections/clip-{clip.pk}-{start}.jsonl", move=True
            )
        seconds = time.monotonic() - started
        old = (
            DetectionsChunk.objects.filter(clip=clip, frame_start=start, frame_end=end)
            .values_list("file", flat=True)
            .first()
        )
        DetectionsChunk.objects.update_or_create(
            clip=clip,
            frame_start=start,
            frame_end=end,
            defaults={
                "file": stored,
                "fingerprint": fingerprint,
                "frame_count": counts[0],
                "object_count": counts[1],
                "seconds": seconds,
            },
        )
        if old and old != stored:
            delete_stored(old)
        stage = f"{span}: {counts[0]} frames, {counts[1]} road-user detections in {seconds:.0f} s"
    ranges = _expected_chunks(job, clip)
    merged = chunks_merge(clip=clip, fingerprint=fingerprint, ranges=ranges)
    return JobOutcome(Job.State.SUCCEEDED, stage=stage + ("; the clip's detections are complete" if merged else ""))


def _expected_chunks(job: Job, clip: Clip) -> list[tuple[int, int]]:
    """The chunks the clip was cut into: those of this job's analysis, else the current setting's."""
    if job.parent_id is not None:
        siblings = Job.objects.filter(
            parent_id=job.parent_id, clip=clip, kind=Job.Kind.DETECT_CLIP, frame_start__isnull=False
        )
        found = sorted(
            {
                (int(a), int(b))
                for a, b in siblings.values_list("frame_start", "frame_end")
                if a is not None and b is not None
            }
        )
        if found:
            return found
    return chunk_ranges(int(clip.frame_count or 0), clip.study.detection_stride, settings.DETECTION_CHUNK_FRAMES)


def _stamped_as_clip(path: Path, clip: Clip) -> bool:
    """Whether a chunk file's stamps are the clip's clock now (its offset and drift, ``core.clock.stamp_times``)
    within ``STAMP_TOLERANCE_S``: one detection run stamps along one line in the frame number, so its first and last
    records tell (a chunk detected before the clip's offset or drift was corrected is not)."""
    ends = end_records(path)
    if ends is None or not clip.fps:
        return True
    for record in ends:
        want = float(stamp_times(int(record["frame"]), float(clip.start_offset_s), float(clip.fps),
                                 float(clip.clock_drift_s_per_h)))  # fmt: skip
        if abs(float(record["t"]) - want) >= STAMP_TOLERANCE_S:
            return False
    return True


def _append_on_clip_clock(target: BinaryIO, path: Path, clip: Clip) -> None:
    """Append a chunk file to the clip's file being merged: byte for byte when it is stamped with the clip's clock
    now, else each record re-stamped with it (so the merged file has one clock: chunks detected on both sides of a
    corrected offset or drift would otherwise join two lines that no re-stamping can read as one)."""
    if _stamped_as_clip(path, clip):
        with open(path, "rb") as part:
            shutil.copyfileobj(part, target, length=8 * 1024 * 1024)
        return
    offset_s, fps, drift = float(clip.start_offset_s), float(clip.fps or 0), float(clip.clock_drift_s_per_h)
    for record in read_detections(path):
        record["t"] = round(float(stamp_times(int(record["frame"]), offset_s, fps, drift)), 6)
        target.write(json.dumps(record, separators=(",", ":"), allow_nan=False).encode("utf-8") + b"\n")


def chunks_merge(*, clip: Clip, fingerprint: str, ranges: list[tuple[int, int]]) -> bool:
    """Join the clip's chunk files into its detections file once every chunk in ``ranges`` is in.

    Runs in one transaction holding the clip's row, so two chunks finishing together merge once.
    Returns True when the clip's detections file with ``fingerprint`` exists afterwards.
    """
    with transaction.atomic():
        Clip.objects.select_for_update().filter(pk=clip.pk).first()
        existing = DetectionsFile.objects.filter(clip=clip, fingerprint=fingerprint).first()
        if existing is not None:
            return True
        chunks = {
            (c.frame_start, c.frame_end): c for c in DetectionsChunk.objects.filter(clip=clip, fingerprint=fingerprint)
        }
        if not ranges or any(r not in chunks for r in ranges):
            return False
        ordered = [chunks[r] for r in ranges]
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / f"clip-{clip.pk}.jsonl"
            with open(out, "wb") as target:
                for chunk in ordered:
                    with local_path(chunk.file) as path:
                        _append_on_clip_clock(target, Path(path), clip)
            stored = store_file(source=out, name=f"studies/{clip.study_id}/detections/clip-{clip.pk}.jsonl", move=True)
        counts = (sum(c.frame_count for c in ordered), sum(c.object_count for c in ordered))
        _replace_detections(clip, stored, fingerprint, counts, sum(c.seconds for c in ordered))
        leftovers = list(DetectionsChunk.objects.filter(clip=clip).values_list("file", flat=True))
        DetectionsChunk.objects.filter(clip=clip).delete()
    for name in leftovers:
        delete_stored(name)
    return True
