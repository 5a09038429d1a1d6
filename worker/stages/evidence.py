"""The video-evidence stage: annotated, synchronized clips of each conflict from every camera.

The analysis ends with this stage for the study's most severe conflicts (``EVIDENCE_AUTO_CONFLICTS``
of them, serious first, then by min TTC); a reviewer asks for any other conflict's evidence from
its page (a job with ``conflict_key``). The drawing is the pure core in :mod:`core.evidence`;
this module finds the clips, the detections and the tracks, and stores the files.

Each clip is rendered whole into a temporary file and renamed; the row is written after the file
is stored, and the old file deleted after that, so a killed worker never leaves a row pointing at
a half-written video. Evidence whose inputs have not changed (its fingerprint) is kept.
"""

from __future__ import annotations

import bisect
import datetime as dt
import logging
import tempfile
from collections.abc import Callable, Mapping
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import pandas as pd
from django.conf import settings
from django.core.files import File
from django.db import transaction
from django.db.models import Case, IntegerField, Value, When

from calibration.nominal import with_nominal_lens
from calibration.services import site_export
from config.storage import local_path
from conflicts.evidence import (
    AROUND_MIN_TTC_S,
    EVIDENCE_WIDTH,
    cameras_of,
    clip_covering,
    current_fingerprints,
    evidence_fps,
)
from conflicts.models import Conflict, ConflictEvidence, StudyResults
from core.evidence import ClipSource, EvidenceSpec, TrackWindow, render_evidence
from core.evidence.render import HOLD_S
from core.fusion.mapping import CalibrationError, GroundMapping, mapping_from_site_camera
from core.fusion.stamps import frame_of_time
from core.perception import DetectionsFileError, read_detections
from core.perception.errors import ClipError
from core.tracking.trajectories import read_trajectories_table
from jobs.models import Job
from jobs.runner import JobOutcome
from jobs.services import ProgressReporter
from video_ingest.models import Clip, DetectionsFile, Study

log = logging.getLogger(__name__)

EVIDENCE_STAGES = {"Reading detections": (0, 15), "Rendering clips": (15, 100)}


@dataclass(frozen=True)
class Target:
    """One evidence clip to make: a conflict seen from one camera's clip."""

    conflict: Conflict
    clip: Clip
    fps: float


def conflicts_for(job: Job, study: Study) -> list[Conflict] | str:
    """The conflicts this job renders, or a message when its conflict no longer exists."""
    conflicts = Conflict.objects.filter(study=study).select_related("study__site")
    if job.conflict_key:
        found = list(conflicts.filter(conflict_id=job.conflict_key))
        return found or (
            f"Conflict {job.conflict_key} is no longer in the study (the analysis ran again); "
            "open the conflict table and choose the conflict there."
        )
    # The conflict table first (serious first), then the flags that need a look, then the overlaps.
    rank = Case(
        When(listing=Conflict.Listing.CONFLICT, severity=Conflict.Severity.SERIOUS, then=Value(0)),
        When(listing=Conflict.Listing.CONFLICT, then=Value(1)),
        When(listing=Conflict.Listing.NEEDS_LOOK, then=Value(2)),
        default=Value(3),
        output_field=IntegerField(),
    )
    return list(conflicts.annotate(rank=rank).order_by("rank", "ttc", "t_min_ttc")[: settings.EVIDENCE_AUTO_CONFLICTS])


def _read_windows(path: Path, windows: list[tuple[int, int]]) -> dict[int, dict[str, Any]]:
    """The records of a detections file whose frame lies in one of ``windows`` (sorted, inclusive)."""
    starts = [w[0] for w in windows]
    out: dict[int, dict[str, Any]] = {}
    for record in read_detections(path):
        k = bisect.bisect_right(starts, record["frame"]) - 1
        if k >= 0 and record["frame"] <= windows[k][1]:
            out[int(record["frame"])] = record
    return out


def _merge(windows: list[tuple[int, int]]) -> list[tuple[int, int]]:
    merged: list[tuple[int, int]] = []
    for lo, hi in sorted(windows):
        if merged and lo <= merged[-1][1] + 1:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _clock(study: Study) -> Callable[[float], str]:
    start = dt.datetime.combine(study.recorded_on, study.start_time)

    def label(t: float) -> str:
        when = start + dt.timedelta(seconds=t)
        return f"{when:%H:%M:%S}.{when.microsecond // 100000}"

    return label


def study_evidence(*, job: Job, make_reporter: Callable[[dict[str, tuple[int, int]]], ProgressReporter]) -> JobOutcome:
    report = make_reporter(EVIDENCE_STAGES)
    if job.study_id is None:
        return JobOutcome(Job.State.REJECTED, "This job belongs to no study.")
    study = Study.objects.select_related("site").get(pk=job.study_id)
    results = StudyResults.objects.filter(study=study).first()
    if results is None or not results.trajectories:
        return JobOutcome(Job.State.REJECTED, "There are no trajectories yet: run the analysis first.")
    chosen = conflicts_for(job, study)
    if isinstance(chosen, str):
        return JobOutcome(Job.State.REJECTED, chosen)
    if not job.conflict_key:  # the study-wide stage also drops the evidence of conflicts that are gone
        _discard(
            ConflictEvidence.objects.filter(study=study).exclude(
                conflict_key__in=Conflict.objects.filter(study=study).values("conflict_id")
            )
        )
    clips = list(Clip.objects.filter(study=study, status=Clip.Status.VALID).select_related("camera"))
    detections = {d.clip_id: d for d in DetectionsFile.objects.filter(clip__in=clips)}
    todo = _out_of_date(study, chosen, clips, detections, results.tracking_fingerprint)
    if not todo:
        return JobOutcome(Job.State.SUCCEEDED, stage=f"Evidence of {len(chosen)} conflict(s) is up to date")
    report("Reading detections", 0.0)
    with local_path(results.trajectories) as path:
        trajectories = read_trajectories_table(
            path, columns=["track_id", "class", "t", "x", "y", "heading_deg", "length", "width"], integer_ids=False
        )
    records = _records_by_clip(todo, detections, report)
    if isinstance(records, str):
        return JobOutcome(Job.State.REJECTED, records)
    mappings = _mappings(study, {t.clip.camera.name for t, _ in todo})
    rendered, problems = _render_all(todo, records, mappings, trajectories, _clock(study), report)
    if problems:
        return JobOutcome(Job.State.REJECTED, "Some evidence could not be rendered: " + "; ".join(problems))
    return JobOutcome(Job.State.SUCCEEDED, stage=f"{rendered} evidence clip(s) of {len(chosen)} conflict(s)")


def _out_of_date(
    study: Study,
    chosen: list[Conflict],
    clips: list[Clip],
    detections: Mapping[int, DetectionsFile],
    tracking: str,
) -> list[tuple[Target, str]]:
    """The evidence clips to render, each with its fingerprint: those missing, or stored with another fingerprint."""
    existing = {(e.conflict_key, e.camera): e for e in ConflictEvidence.objects.filter(study=study)}
    todo: list[tuple[Target, str]] = []
    for conflict in chosen:
        found = [c for c in (clip_covering(clips, name, conflict.t_min_ttc) for name in cameras_of(conflict)) if c]
        fps = evidence_fps(found)
        fingerprints = current_fingerprints(
            conflict, found, tracking=tracking, detections={pk: d.fingerprint for pk, d in detections.items()}
        )
        for clip in found:
            fingerprint = fingerprints[clip.pk]
            old = existing.get((conflict.conflict_id, clip.camera.name))
            if old is None or old.fingerprint != fingerprint or not old.video:
                todo.append((Target(conflict, clip, fps), fingerprint))
    return todo


def _render_all(
    todo: list[tuple[Target, str]],
    records: Mapping[int, Mapping[int, Mapping[str, Any]]],
    mappings: Mapping[str, GroundMapping],
    trajectories: pd.DataFrame,
    clock: Callable[[float], str],
    report: ProgressReporter,
) -> tuple[int, list[str]]:
    """Render every clip of ``todo`` in its order (the most severe conflict's cameras first, so the evidence a
    reviewer opens first is ready first): how many were rendered, and the problems."""
    rendered, problems = 0, []
    broken: set[int] = set()  # clips that stopped decoding: the rest of them would fail the same way
    with ExitStack() as stack:
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        sources: dict[int, ClipSource] = {}
        for target, fingerprint in todo:
            clip = target.clip
            if clip.pk in broken:
                continue
            if clip.pk not in sources:
                sources[clip.pk] = ClipSource(
                    Path(stack.enter_context(local_path(clip.file))),
                    clip.start_offset_s,
                    float(clip.fps or 0),
                    int(clip.frame_count or 0),
                    int(clip.width or 0),
                    int(clip.height or 0),
                    drift_s_per_h=float(clip.clock_drift_s_per_h),
                )
            report("Rendering clips", rendered / len(todo))
            try:
                _render_one(
                    target,
                    fingerprint,
                    sources[clip.pk],
                    records[clip.pk],
                    mappings.get(clip.camera.name),
                    trajectories,
                    tmp,
                    clock,
                )
            except ClipError as problem:
                problems.append(f"{clip.camera.name}: {problem}")
                broken.add(clip.pk)
                continue
            rendered += 1
    return rendered, problems


def _records_by_clip(
    todo: list[tuple[Target, str]], detections: Mapping[int, DetectionsFile], report: ProgressReporter
) -> dict[int, dict[int, dict[str, Any]]] | str:
    windows: dict[int, list[tuple[int, int]]] = {}
    for target, _ in todo:
        clip, fps = target.clip, float(target.clip.fps or 0)
        lo, hi = frame_of_time(
            [target.conflict.t_min_ttc - AROUND_MIN_TTC_S - HOLD_S, target.conflict.t_min_ttc + AROUND_MIN_TTC_S],
            clip.start_offset_s,
            fps,
            clip.clock_drift_s_per_h,
        )
        lo, hi = int(lo) - 1, int(hi) + 1
        windows.setdefault(clip.pk, []).append((max(0, lo), hi))
    out: dict[int, dict[int, dict[str, Any]]] = {}
    for done, (clip_pk, spans) in enumerate(windows.items()):
        report("Reading detections", done / len(windows))
        stored = detections.get(clip_pk)
        if stored is None:
            out[clip_pk] = {}  # no detections: the evidence shows the video and the fused positions
            continue
        try:
            with local_path(stored.file) as path:
                out[clip_pk] = _read_windows(path, _merge(spans))
        except DetectionsFileError as problem:
            return f"The detections of {stored.clip} cannot be read: {problem}"
    return out


def _mappings(study: Study, cameras: set[str]) -> dict[str, GroundMapping]:
    out: dict[str, GroundMapping] = {}
    for camera in site_export(site=study.site)["cameras"]:
        if camera["name"] not in cameras:
            continue
        try:
            out[camera["name"]] = cast(GroundMapping, mapping_from_site_camera(with_nominal_lens(camera)))
        except CalibrationError as problem:  # evidence still shows the detections, without track ids
            log.info("evidence without track ids for %s: %s", camera["name"], problem)
    return out


def _render_one(
    target: Target,
    fingerprint: str,
    source: ClipSource,
    records: Mapping[int, Mapping[str, Any]],
    mapping: GroundMapping | None,
    trajectories: pd.DataFrame,
    tmp: Path,
    clock: Callable[[float], str],
) -> None:
    conflict, clip = target.conflict, target.clip
    spec = EvidenceSpec(
        clip.camera.name,
        conflict.t_min_ttc,
        conflict.first_id,
        conflict.second_id,
        window_s=AROUND_MIN_TTC_S,
        fps=target.fps,
        max_width=EVIDENCE_WIDTH,
    )
    tracks = TrackWindow(trajectories, conflict.t_min_ttc - AROUND_MIN_TTC_S, conflict.t_min_ttc + AROUND_MIN_TTC_S)
    out = tmp / f"{conflict.conflict_id}-{clip.camera.pk}.webm"
    info = render_evidence(
        spec=spec,
        clip=source,
        records=records,
        mapping=mapping,
        tracks=tracks,
        out_path=out,
        clock=clock,
        labels={
            conflict.first_id: f"{conflict.first_class} {conflict.first_id}",
            conflict.second_id: f"{conflict.second_class} {conflict.second_id}",
        },
    )
    evidence = ConflictEvidence(
        study=conflict.study, conflict_key=conflict.conflict_id, camera=clip.camera.name, clip=clip
    )
    with open(out, "rb") as handle:
        evidence.video.save(f"{conflict.conflict_id}/{clip.camera.pk}.webm", File(handle), save=False)
    with transaction.atomic():
        old = (
            ConflictEvidence.objects.select_for_update()
            .filter(study=conflict.study, conflict_key=conflict.conflict_id, camera=clip.camera.name)
            .first()
        )
        old_name = old.video.name if old is not None else ""
        row = old or evidence
        row.clip, row.video = clip, evidence.video
        row.t_from, row.t_to = conflict.t_min_ttc - AROUND_MIN_TTC_S, conflict.t_min_ttc + AROUND_MIN_TTC_S
        row.fps, row.frames = info.fps, info.frames
        row.frames_with_video, row.frames_with_detections = info.frames_with_video, info.frames_with_detections
        row.fingerprint = fingerprint
        row.save()
    if old_name and old_name != row.video.name:
        row.video.storage.delete(old_name)


def _discard(rows: Any) -> None:
    for row in list(rows):
        if row.video:
            row.video.delete(save=False)
        row.delete()
