"""The fusion-and-tracking stage: every clip's detections + the site's calibration → trajectories.

Reads the stored detections files (the models never run again here), so a new calibration or
new tracking settings re-run only this stage and the conflicts after it. Long recordings are
tracked in overlapping chunks and stitched (worker/tracking/pipeline.py, ``run_chunked``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, cast

from django.core.files import File

from calibration.services import site_export
from conflicts.models import StudyResults
from conflicts.services import tracks_store
from video_ingest.models import Clip, Study
from video_ingest.storage import local_path
from worker.fusion.detections import DetectionsError, concat_tables, table_from_records
from worker.fusion.mapping import CalibrationError, GroundMapping, mappings_from_site
from worker.models import DetectionsFile, Job
from worker.perception import DetectionsFileError, read_detections
from worker.runner import JobOutcome
from worker.services import ProgressReporter
from worker.tracking.pipeline import PipelineConfig, run_chunked
from worker.tracking.trajectories import write_trajectories

log = logging.getLogger(__name__)

TRACK_STAGES = {"Reading detections": (0, 25), "Fusing and tracking": (25, 90), "Saving trajectories": (90, 100)}
CHUNK_S, OVERLAP_S = 300.0, 10.0


def tracking_fingerprint(
    detections: list[DetectionsFile], cameras: list[dict[str, Any]], config: PipelineConfig
) -> str:
    """SHA-256 of what the trajectories depend on: the detections, the calibration, the settings."""
    keys = ("name", "model", "image_size", "K", "dist", "H", "roi", "rois", "regions", "ground_model")
    calibration = [{k: camera.get(k) for k in keys} for camera in cameras]
    payload = {
        "detections": sorted(d.fingerprint for d in detections), "cameras": calibration, "config": repr(config),
        "chunk": [CHUNK_S, OVERLAP_S],
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


#: For a camera with a homography but no lens calibration: an ideal pinhole with its principal
#: point at the centre and a focal length of one image width (about a 53° horizontal view, a
#: typical CCTV zoom). Fusion needs some K to recover the camera's pose from H; the stage says
#: when it used this, and calibrating the lens in the workbench replaces it.
NOMINAL_FOCAL_IN_WIDTHS = 1.0


def with_nominal_lens(camera: dict[str, Any]) -> dict[str, Any]:
    if camera.get("K") is not None or not camera.get("image_size") or camera.get("H") is None:
        return camera
    width, height = camera["image_size"]
    focal = NOMINAL_FOCAL_IN_WIDTHS * width
    return {
        **camera, "model": "pinhole", "dist": [0.0, 0.0, 0.0, 0.0, 0.0], "nominal_lens": True,
        "K": [[focal, 0.0, width / 2.0], [0.0, focal, height / 2.0], [0.0, 0.0, 1.0]],
    }


def study_track(
    *, job: Job, make_reporter: Callable[[dict[str, tuple[int, int]]], ProgressReporter]
) -> JobOutcome:
    report = make_reporter(TRACK_STAGES)
    if job.study_id is None:
        return JobOutcome(Job.State.REJECTED, "This job belongs to no study.")
    study = Study.objects.select_related("site").get(pk=job.study_id)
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
    fingerprint = tracking_fingerprint(list(files.values()), cameras, config)
    results, _ = StudyResults.objects.get_or_create(study=study)
    if fingerprint == results.tracking_fingerprint and results.trajectories:
        return JobOutcome(Job.State.SUCCEEDED, stage="Nothing changed since the last run: trajectories kept")
    tables = []
    for done, clip in enumerate(clips):
        report("Reading detections", done / len(clips))
        stored = files[clip.pk]
        try:
            with local_path(stored.file) as path:
                tables.append(
                    table_from_records(read_detections(path), source=Path(stored.file.name or "").name,
                                       camera=clip.camera.name)
                )
        except (DetectionsError, DetectionsFileError) as problem:
            return JobOutcome(Job.State.REJECTED, f"The detections of {clip.original_name} cannot be used: {problem}")
    report("Fusing and tracking", 0.0)
    trajectories, summary, _cameras = run_chunked(
        concat_tables(tables), mappings, config, chunk_s=CHUNK_S, overlap_s=OVERLAP_S
    )
    report("Saving trajectories", 0.0)
    # A road user that never moved has no direction of travel (the tracker leaves its heading
    # NaN); the trajectories file needs a number, so it gets 0° (east) and the stage says so.
    unknown_heading = trajectories["heading_deg"].isna()
    never_moved = int(trajectories.loc[unknown_heading, "track_id"].nunique())
    trajectories.loc[unknown_heading, "heading_deg"] = 0.0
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
            {"track_id": row["track_id"], "class": row["class"], "t_first": row["first_t"], "t_last": row["last_t"],
             "length_m": row["length_travelled_m"], "mean_speed": row["mean_speed_mps"], "cameras": row["cameras"]}
            for row in summary.to_dict("records")
        ],
    )
    results.tracking_fingerprint = fingerprint
    results.conflicts_fingerprint = ""  # the conflicts of the old trajectories no longer hold
    results.save()
    try:  # build the pages' columnar cache now, not on the first visit (on this machine)
        from conflicts.selectors import trajectory_store

        trajectory_store(results=results)
    except Exception:  # the pages rebuild it on demand; the stage's result stands
        log.warning("could not build the trajectories cache of study %s", study.pk, exc_info=True)
    note = f"; {never_moved} never moved (heading unknown, written as 0°)" if never_moved else ""
    if nominal:
        note += f"; no lens calibration for {', '.join(nominal)}: a nominal lens was assumed (see the workbench)"
    return JobOutcome(
        Job.State.SUCCEEDED, stage=f"{len(summary)} road users tracked over {len(trajectories)} steps{note}"
    )
