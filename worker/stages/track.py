"""The fusion-and-tracking stage: every clip's detections + the site's calibration → trajectories.

Reads the stored detections files (the models never run again here), so a new calibration or
new tracking settings re-run only this stage and the conflicts after it.

A recording longer than one chunk (``TRACKING_CHUNK_SECONDS``) is tracked in overlapping time
chunks on every worker at once: this job reads the detections once into a columnar file (a
:class:`~worker.models.TrackingRun`) and queues one ``track_chunk`` job per chunk; each chunk job
tracks its time window (the same ``core.tracking.pipeline.run`` as ``run_chunked`` calls, on the
same rate) and stores its part; the last one in stitches the parts (``stitch_chunks``) and stores
the trajectories, exactly what ``run_chunked`` gives in one process.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

from django.conf import settings
from django.core.files import File
from django.db import transaction

from calibration.nominal import with_nominal_lens
from calibration.services import site_export
from config.storage import delete_stored, local_path, store_file
from conflicts.models import StudyResults
from conflicts.services import tracks_store
from core.fingerprint import fingerprint_of
from core.fusion.associate import infer_rate
from core.fusion.detections import DetectionsError, DetectionTable, concat_tables, table_from_records
from core.fusion.mapping import CalibrationError, GroundMapping, mappings_from_site
from core.fusion.stamps import restamp
from core.perception import DetectionsFileError, read_detections
from core.tracking.pipeline import PipelineConfig, run, run_chunked, select_time
from core.tracking.stitch import chunk_bounds, stitch_chunks
from core.tracking.trajectories import summarise, write_trajectories
from jobs.models import Job
from jobs.runner import JobOutcome
from jobs.services import ProgressReporter, job_create, job_enqueue
from video_ingest.clock_offsets import study_offsets_refresh
from video_ingest.models import Clip, DetectionsFile, Study
from worker.chunks import load_frame_times, load_part, load_table, save_part, save_table
from worker.models import TrackingChunk, TrackingRun
from worker.stages.orientation import with_orientation

log = logging.getLogger(__name__)

TRACK_STAGES = {"Reading detections": (0, 25), "Fusing and tracking": (25, 90), "Saving trajectories": (90, 100)}
CHUNK_STAGES = {"Loading detections": (0, 10), "Fusing and tracking": (10, 90), "Stitching": (90, 100)}


def tracking_fingerprint(
    detections: list[DetectionsFile],
    cameras: list[dict[str, Any]],
    config: PipelineConfig,
    offsets: Mapping[str, float] | None = None,
    drifts: Mapping[str, float] | None = None,
) -> str:
    """SHA-256 of what the trajectories depend on: the detections, the calibration, the settings, and each
    detections file's start offset (``offsets``) and clock drift (``drifts``) on the study clock, by detections
    fingerprint; the detections' own fingerprint holds neither."""
    keys = ("name", "model", "image_size", "K", "dist", "H", "roi", "rois", "regions", "ground_model")
    calibration = [{k: camera.get(k) for k in keys} for camera in cameras]
    payload = {
        "detections": sorted(d.fingerprint for d in detections),
        "cameras": calibration,
        "config": repr(config),
        "chunk": [settings.TRACKING_CHUNK_SECONDS, settings.TRACKING_OVERLAP_SECONDS],
    }
    if offsets:
        payload["offsets"] = sorted([fp, float(offset)] for fp, offset in offsets.items())
    drifting = sorted([fp, float(d)] for fp, d in (drifts or {}).items() if d)
    if drifting:  # only a drift: a study without one keeps its fingerprint (and its trajectories)
        payload["drifts"] = drifting
    return fingerprint_of(payload)


@dataclass(frozen=True)
class TrackingInputs:
    """What tracking a study needs, gathered and checked (the same for the whole run and its chunks)."""

    study: Study
    clips: list[Clip]
    files: dict[int, DetectionsFile]
    mappings: Mapping[str, GroundMapping]
    nominal: list[str]
    config: PipelineConfig
    fingerprint: str


def tracking_inputs(study: Study) -> TrackingInputs | JobOutcome:
    clips = list(Clip.objects.filter(study=study, status=Clip.Status.VALID).select_related("camera"))
    files = {d.clip_id: d for d in DetectionsFile.objects.filter(clip__in=clips)}
    missing = [f"{c.camera.name}: {c.original_name}" for c in clips if c.pk not in files]
    if not clips or missing:
        return JobOutcome(
            Job.State.REJECTED,
            "Run detection first: no detections for " + (", ".join(missing) if missing else "any clip") + ".",
        )
    site = site_export(site=study.site)
    used = {c.camera.name for c in clips}
    cameras = [with_nominal_lens(camera) for camera in site["cameras"] if camera["name"] in used]
    nominal = sorted(c["name"] for c in cameras if c.get("nominal_lens"))
    try:
        mappings = cast(Mapping[str, GroundMapping], mappings_from_site({"cameras": cameras}))
    except CalibrationError as problem:
        return JobOutcome(Job.State.REJECTED, f"Calibrate the cameras first: {problem}.")
    config = PipelineConfig()
    offsets = {files[c.pk].fingerprint + f"/{c.pk}": float(c.start_offset_s) for c in clips}
    drifts = {files[c.pk].fingerprint + f"/{c.pk}": float(c.clock_drift_s_per_h) for c in clips}
    fingerprint = tracking_fingerprint(list(files.values()), cameras, config, offsets, drifts)
    return TrackingInputs(study, clips, files, mappings, nominal, config, fingerprint)


def study_track(*, job: Job, make_reporter: Callable[[dict[str, tuple[int, int]]], ProgressReporter]) -> JobOutcome:
    report = make_reporter(TRACK_STAGES)
    if job.study_id is None:
        return JobOutcome(Job.State.REJECTED, "This job belongs to no study.")
    study = Study.objects.select_related("site").get(pk=job.study_id)
    inputs = tracking_inputs(study)
    if isinstance(inputs, JobOutcome):
        return inputs
    try:  # the clocks estimated from the detections, for the study page (never stops the tracking)
        study_offsets_refresh(study=study)
    except Exception:
        log.exception("the clock offsets of study %s could not be estimated", study.pk)
    results, _ = StudyResults.objects.get_or_create(study=study)
    if inputs.fingerprint == results.tracking_fingerprint and results.trajectories:
        return JobOutcome(Job.State.SUCCEEDED, stage="Nothing changed since the last run: trajectories kept")
    tables = []
    for done, clip in enumerate(inputs.clips):
        report("Reading detections", done / len(inputs.clips))
        stored = inputs.files[clip.pk]
        try:
            with local_path(stored.file) as path:
                tables.append(
                    on_study_clock(
                        table_from_records(
                            read_detections(path), source=Path(stored.file.name or "").name, camera=clip.camera.name
                        ),
                        clip,
                    )
                )
        except (DetectionsError, DetectionsFileError) as problem:
            return JobOutcome(Job.State.REJECTED, f"The detections of {clip.original_name} cannot be used: {problem}")
    table = concat_tables(tables)
    bounds = tracking_bounds(table)
    if len(bounds) > 1:
        return _plan_chunks(job, inputs, table, len(bounds))
    report("Fusing and tracking", 0.0)
    trajectories, summary, _cameras = run_chunked(
        table,
        inputs.mappings,
        inputs.config,
        chunk_s=settings.TRACKING_CHUNK_SECONDS,
        overlap_s=settings.TRACKING_OVERLAP_SECONDS,
    )
    report("Saving trajectories", 0.0)
    return _store(inputs, results, trajectories, summary)


def on_study_clock(table: DetectionTable, clip: Clip) -> DetectionTable:
    """A clip's detections with its frames stamped with its start offset and clock drift now
    (``core.fusion.stamps.stamp_times``): the file's times carry the offset the clip had when it was detected
    (and no drift), which may since have been corrected."""
    return restamp(
        table, float(clip.start_offset_s), float(clip.fps) if clip.fps else None, float(clip.clock_drift_s_per_h)
    )


def tracking_bounds(table: DetectionTable) -> list[tuple[float, float]]:
    """The time chunks ``run_chunked`` would cut the table into (none for an empty table)."""
    return bounds_of_frame_times(table.frame_t)


def bounds_of_frame_times(frame_t: Any) -> list[tuple[float, float]]:
    """:func:`tracking_bounds` from the (M,) frame times alone (seconds, study clock)."""
    if len(frame_t) == 0:
        return []
    return chunk_bounds(
        float(frame_t.min()),
        float(frame_t.max()) + 1e-6,
        settings.TRACKING_CHUNK_SECONDS,
        settings.TRACKING_OVERLAP_SECONDS,
    )


def _plan_chunks(job: Job, inputs: TrackingInputs, table: DetectionTable, count: int) -> JobOutcome:
    """Store the table once and queue one chunk job per time chunk (in the job's analysis)."""
    study = inputs.study
    for stale in TrackingRun.objects.filter(study=study).exclude(fingerprint=inputs.fingerprint):
        _discard(stale)
    run_row = TrackingRun.objects.filter(study=study, fingerprint=inputs.fingerprint).first()
    if run_row is None:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "detections.npz"
            save_table(table, path)
            name = store_file(source=path, name=f"studies/{study.pk}/tracking/{inputs.fingerprint[:16]}.npz", move=True)
        run_row = TrackingRun.objects.create(study=study, fingerprint=inputs.fingerprint, table=name, chunk_count=count)
    with transaction.atomic():
        # A plan job that runs again (its worker was killed after queueing) queues nothing twice.
        queued = set(
            Job.objects.filter(
                kind=Job.Kind.TRACK_CHUNK, study=study, parent_id=job.parent_id, created_at__gte=job.created_at
            )
            .exclude(state=Job.State.FAILED)
            .values_list("chunk_index", flat=True)
        )
        for index in range(count):
            if index in queued:
                continue
            chunk = job_create(
                kind=Job.Kind.TRACK_CHUNK,
                site=study.site,
                study=study,
                created_by=job.created_by,
                subject=f"{study}: fusion and tracking, chunk {index + 1} of {count}",
                queue=job.queue,
                parent=job.parent,
                chunk_index=index,
            )
            job_enqueue(job=chunk)
    minutes = settings.TRACKING_CHUNK_SECONDS / 60
    return JobOutcome(Job.State.SUCCEEDED, stage=f"Split into {count} chunks of {minutes:g} min, tracked in parallel")


def chunk_track(*, job: Job, make_reporter: Callable[[dict[str, tuple[int, int]]], ProgressReporter]) -> JobOutcome:
    """Track one time chunk of a :class:`TrackingRun`; the last chunk in stitches the run."""
    report = make_reporter(CHUNK_STAGES)
    if job.study_id is None or job.chunk_index is None:
        return JobOutcome(Job.State.REJECTED, "This job names no study or chunk.")
    study = Study.objects.select_related("site").get(pk=job.study_id)
    inputs = tracking_inputs(study)
    if isinstance(inputs, JobOutcome):
        return inputs
    run_row = TrackingRun.objects.filter(study=study, fingerprint=inputs.fingerprint).first()
    if run_row is None:
        results = StudyResults.objects.filter(study=study).first()
        if results is not None and results.tracking_fingerprint == inputs.fingerprint:
            return JobOutcome(Job.State.SUCCEEDED, stage="Already stitched into the trajectories")
        return JobOutcome(
            Job.State.REJECTED,
            "The detections or the calibration changed since this tracking run was planned; run the analysis again.",
        )
    index = int(job.chunk_index)
    if not run_row.chunks.filter(index=index).exists():
        report("Loading detections", 0.0)
        with local_path(run_row.table) as path:
            table = load_table(path)
        bounds = tracking_bounds(table)
        report("Fusing and tracking", 0.0)
        # The association rate comes from the whole recording, as run_chunked does.
        rate = inputs.config.association.rate_hz or infer_rate(table)
        config = replace(inputs.config, association=replace(inputs.config.association, rate_hz=rate))
        result = run(select_time(table, *bounds[index]), inputs.mappings, config)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "part.npz"
            save_part(result.trajectories, result.cameras, path)
            name = store_file(
                source=path, name=f"studies/{study.pk}/tracking/{run_row.fingerprint[:16]}-{index}.npz", move=True
            )
        TrackingChunk.objects.get_or_create(run=run_row, index=index, defaults={"file": name})
    report("Stitching", 0.0)
    stitched = _stitch_if_complete(inputs, run_row.pk)
    return stitched or JobOutcome(Job.State.SUCCEEDED, stage=f"Chunk {index + 1} of {run_row.chunk_count} tracked")


def _stitch_if_complete(inputs: TrackingInputs, run_pk: int) -> JobOutcome | None:
    """Stitch the run's parts into the study's trajectories once all are in (once, under a lock)."""
    with transaction.atomic():
        run_row = TrackingRun.objects.select_for_update().filter(pk=run_pk).first()
        if run_row is None:
            return None  # another chunk stitched it
        chunks = list(run_row.chunks.order_by("index"))
        if len(chunks) < run_row.chunk_count:
            return None
        with local_path(run_row.table) as path:
            bounds = bounds_of_frame_times(load_frame_times(path))  # not the whole table: its times
        parts, cameras = [], []
        for chunk in chunks:
            with local_path(chunk.file) as path:
                frame, seen = load_part(path)
            parts.append(frame)
            cameras.append(seen)
        trajectories, joined = stitch_chunks(parts, bounds, inputs.config.stitch, cameras)
        summary = summarise(trajectories, {k: sorted(v) for k, v in joined.items()})
        results, _ = StudyResults.objects.get_or_create(study=inputs.study)
        outcome = _store(inputs, results, trajectories, summary)
        names = [run_row.table.name, *[c.file.name for c in chunks]]
        run_row.delete()
    for name in names:
        delete_stored(name)
    return JobOutcome(outcome.state, outcome.message, f"Stitched {len(chunks)} chunks: {outcome.stage}")


def _discard(run_row: TrackingRun) -> None:
    names = [run_row.table.name, *run_row.chunks.values_list("file", flat=True)]
    run_row.delete()
    for name in names:
        delete_stored(name)


def _store(inputs: TrackingInputs, results: StudyResults, trajectories: Any, summary: Any) -> JobOutcome:
    study = inputs.study
    # A road user that never moved has no direction of travel (the tracker leaves its heading
    # NaN); the trajectories file needs a number, so it gets 0° (east) and the stage says so.
    unknown_heading = trajectories["heading_deg"].isna()
    never_moved = int(trajectories.loc[unknown_heading, "track_id"].nunique())
    trajectories.loc[unknown_heading, "heading_deg"] = 0.0
    trajectories = with_orientation(trajectories, inputs.clips, inputs.files, inputs.mappings)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "trajectories.csv"
        write_trajectories(trajectories, out)
        if results.trajectories:
            results.trajectories.delete(save=False)
        with open(out, "rb") as handle:
            results.trajectories.save("trajectories.csv", File(handle), save=False)
    tracks_store(
        study=study,
        tracks=[
            {
                "track_id": row["track_id"],
                "class": row["class"],
                "t_first": row["first_t"],
                "t_last": row["last_t"],
                "length_m": row["length_travelled_m"],
                "mean_speed": row["mean_speed_mps"],
                "cameras": row["cameras"],
            }
            for row in summary.to_dict("records")
        ],
    )
    results.tracking_fingerprint = inputs.fingerprint
    results.conflicts_fingerprint = ""  # the conflicts of the old trajectories no longer hold
    results.save()
    try:  # build the pages' columnar cache now, not on the first visit (on this machine)
        from conflicts.selectors import trajectory_store

        trajectory_store(results=results)
    except Exception:  # the pages rebuild it on demand; the stage's result stands
        log.warning("could not build the trajectories cache of study %s", study.pk, exc_info=True)
    note = f"; {never_moved} never moved (heading unknown, written as 0°)" if never_moved else ""
    if inputs.nominal:
        note += f"; no lens calibration for {', '.join(inputs.nominal)}: a nominal lens was assumed (see the workbench)"
    return JobOutcome(
        Job.State.SUCCEEDED, stage=f"{len(summary)} road users tracked over {len(trajectories)} steps{note}"
    )
