"""Each camera's clock offset estimated from the study's stored detections, kept as the study's offsets file.

The estimate (``core.fusion.clock_offsets``, docs/clock-offsets.md) runs after detection, at the start of the
tracking stage (:func:`study_offsets_refresh`), on every clip's stored detections put on the study clock with
the clips' typed offsets, through the site's calibration. It is stored as ``studies/<id>/offsets.json`` in
media storage (the offsets file of ``shared/design.md``, with the fingerprint of its inputs: detections,
calibration, typed offsets and drifts; an unchanged study is not estimated again). The study page shows it beside the
typed offsets (:func:`offsets_panel`) and warns when a confident estimate disagrees by more than a frame (its
start, or its drift over the camera's recording); :func:`study_offsets_apply` moves the clips' offsets and drifts
to the estimate (the analysis then re-runs from tracking: the detections' fingerprint holds neither).

A camera with several clips gets one correction, applied to each of its clips (one camera, one clock: a later
clip's start also moves by the drift's correction at that time).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

from django.core.exceptions import ValidationError
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage
from django.db import transaction

from calibration.nominal import with_nominal_lens
from calibration.services import site_export
from config.storage import local_path
from core.fingerprint import fingerprint_of
from core.fusion.clock_offsets import (
    OffsetConfig,
    camera_points,
    estimate_offsets,
)
from core.fusion.detections import DetectionsError, DetectionTable, concat_tables, table_from_records
from core.fusion.mapping import CalibrationError, GroundMapping, mappings_from_site
from core.fusion.offsets_file import (
    OffsetsFile,
    OffsetsFileError,
    offsets_document,
    offsets_from_dict,
    offsets_to_dict,
)
from core.fusion.projection import project_detections
from core.fusion.stamps import restamp
from core.perception import DetectionsFileError, read_detections
from jobs.models import Job
from video_ingest.inputs import MAX_DRIFT_S_PER_H, BadInput, finite_float
from video_ingest.models import Clip, DetectionsFile, Study

log = logging.getLogger(__name__)


def offsets_name(study: Study) -> str:
    """Where the study's offsets file is stored (media storage)."""
    return f"studies/{study.pk}/offsets.json"


def _first_clips(clips: list[Clip]) -> dict[str, Clip]:
    """Each camera's earliest clip: its typed offset is the camera's in the offsets file."""
    out: dict[str, Clip] = {}
    for clip in sorted(clips, key=lambda c: (c.start_offset_s, c.pk)):
        out.setdefault(clip.camera.name, clip)
    return out


def _inputs(study: Study) -> tuple[list[Clip], dict[int, DetectionsFile], list[dict[str, object]], str] | None:
    clips = list(Clip.objects.filter(study=study, status=Clip.Status.VALID).select_related("camera"))
    files = {d.clip_id: d for d in DetectionsFile.objects.filter(clip__in=clips)}
    clips = [c for c in clips if c.pk in files]
    if len({c.camera.name for c in clips}) < 2:
        return None
    used = {c.camera.name for c in clips}
    cameras = [with_nominal_lens(c) for c in site_export(site=study.site)["cameras"] if c["name"] in used]
    keys = ("name", "model", "image_size", "K", "dist", "H", "roi", "rois", "regions", "ground_model")
    inputs = fingerprint_of(
        {
            # A clip's drift only when it has one: the stored estimates of clips without keep their fingerprint.
            "clips": sorted(
                [c.pk, files[c.pk].fingerprint, float(c.start_offset_s), c.fps]
                + ([float(c.clock_drift_s_per_h)] if c.clock_drift_s_per_h else [])
                for c in clips
            ),
            "cameras": [{k: camera.get(k) for k in keys} for camera in cameras],
            "config": repr(OffsetConfig()),
        }
    )
    return clips, files, cameras, inputs


def _table(clip: Clip, stored: DetectionsFile) -> DetectionTable:
    with local_path(stored.file) as path:
        table = table_from_records(read_detections(path), source=Path(stored.file.name or "").name,
                                   camera=clip.camera.name)  # fmt: skip
    return restamp(
        table, float(clip.start_offset_s), float(clip.fps) if clip.fps else None, float(clip.clock_drift_s_per_h)
    )


def study_offsets_estimate(*, study: Study) -> OffsetsFile | None:
    """Estimate the study's clock offsets from its stored detections (nothing is written).

    None when fewer than two cameras have detections, or when they cannot be read or mapped (logged: the
    tracking stage reports those problems in its own words).
    """
    found = _inputs(study)
    if found is None:
        return None
    clips, files, cameras, inputs = found
    try:
        table = concat_tables([_table(clip, files[clip.pk]) for clip in clips])
        mappings = cast(dict[str, GroundMapping], mappings_from_site({"cameras": cameras}))
        plan = project_detections(table, mappings)
    except (DetectionsError, DetectionsFileError, CalibrationError, OSError) as problem:
        log.info("no clock offsets for study %s: %s", study.pk, problem)
        return None
    first = _first_clips(clips)
    reference = min(first)
    estimate = estimate_offsets(camera_points(table, plan), reference=reference)
    typed = {name: float(clip.start_offset_s) for name, clip in first.items()}
    drifts = {name: float(clip.clock_drift_s_per_h) for name, clip in first.items()}
    return offsets_document(estimate, typed, inputs=inputs, typed_drift=drifts)


def study_offsets_read(*, study: Study) -> OffsetsFile | None:
    """The study's stored offsets file, or None (none yet, or unreadable: it is then estimated again)."""
    name = offsets_name(study)
    if not default_storage.exists(name):
        return None
    try:
        with default_storage.open(name, "rb") as handle:
            return offsets_from_dict(json.loads(handle.read().decode("utf-8")))
    except (OSError, ValueError, OffsetsFileError) as problem:
        log.warning("the offsets file of study %s cannot be read: %s", study.pk, problem)
        return None


def _store(study: Study, doc: OffsetsFile) -> OffsetsFile:
    """Store ``doc`` as the study's offsets file; returns it as read back (rounded as the file keeps it)."""
    name = offsets_name(study)
    data = offsets_to_dict(doc)
    if default_storage.exists(name):
        default_storage.delete(name)
    default_storage.save(name, ContentFile((json.dumps(data, indent=1) + "\n").encode("utf-8")))
    return offsets_from_dict(data)


def study_offsets_refresh(*, study: Study) -> OffsetsFile | None:
    """The study's offsets file, estimated and stored again when its inputs changed; None without an estimate."""
    found = _inputs(study)
    if found is None:
        return None
    stored = study_offsets_read(study=study)
    if stored is not None and stored.inputs == found[3]:
        return stored
    doc = study_offsets_estimate(study=study)
    return None if doc is None else _store(study, doc)


# ---------------------------------------------------------------------------------------------------------------
# The study page's panel and the one-click apply


@dataclass(frozen=True)
class OffsetRow:
    """One camera on the study page: its typed offset (each clip's) and drift, the estimate and whether they
    disagree (seconds; drifts s/h)."""

    camera: str
    typed_s: list[float]
    estimate_s: float | None
    correction_s: float | None
    drift_s_per_h: float
    confidence: float
    frame_s: float
    reference: bool
    confident: bool
    disagrees: bool
    reason: str
    typed_drift_s_per_h: float = 0.0
    drift_correction_s_per_h: float = 0.0
    recording_s: float = 0.0
    offset_disagrees: bool = False
    drift_disagrees: bool = False

    @property
    def correction_ms(self) -> float | None:
        return None if self.correction_s is None else 1000.0 * self.correction_s

    @property
    def drift_over_recording_ms(self) -> float:
        """How far the drift's correction moves the camera's last frame, ms."""
        return 1000.0 * self.drift_correction_s_per_h * self.recording_s / 3600.0


@dataclass(frozen=True)
class OffsetsPanel:
    """What the study page shows of the estimate (``rows`` empty: no estimate yet)."""

    reference: str
    rows: list[OffsetRow] = field(default_factory=list)

    @property
    def warnings(self) -> list[OffsetRow]:
        return [r for r in self.rows if r.disagrees]

    @property
    def can_apply(self) -> bool:
        """A confident estimate differs from a typed offset or drift by more than a frame (what "Apply" moves)."""
        return any(r.disagrees for r in self.rows)


@dataclass(frozen=True)
class _Correction:
    """A camera's correction now: of its first clip's offset (s) and of its drift (s/h), and its clips."""

    offset_s: float
    drift_s_per_h: float
    clips: list[Clip]


def _corrections(study: Study, doc: OffsetsFile) -> dict[str, _Correction]:
    """Each estimated camera's correction of its clips' offsets and drift now: the estimate against the typed
    offset and drift of its first clip today, moved with the reference camera's if those changed since."""
    clips = list(Clip.objects.filter(study=study).select_related("camera"))
    first = _first_clips(clips)
    ref = doc.cameras.get(doc.reference)
    ref_clip = first.get(doc.reference)
    moved, moved_drift = 0.0, 0.0
    if ref is not None and ref.typed_offset_s is not None and ref_clip is not None:
        moved = float(ref_clip.start_offset_s) - ref.typed_offset_s
        moved_drift = float(ref_clip.clock_drift_s_per_h) - ref.typed_drift_s_per_h
    out: dict[str, _Correction] = {}
    for name, clock in doc.cameras.items():
        if name == doc.reference or clock.offset_s is None or name not in first:
            continue
        out[name] = _Correction(
            clock.offset_s + moved - float(first[name].start_offset_s),
            clock.drift_s_per_h + moved_drift - float(first[name].clock_drift_s_per_h),
            [c for c in clips if c.camera.name == name],
        )
    return out


def _recording_s(clips: list[Clip]) -> float:
    """A camera's recording from its first clip's start to its last one's end (``Clip.study_span``, with each
    clip's drift), seconds (0 when unknown)."""
    ends = [span[1] for c in clips if (span := c.study_span()) is not None]
    return max(ends) - min(float(c.start_offset_s) for c in clips) if ends else 0.0


def offsets_panel(*, study: Study) -> OffsetsPanel | None:
    """The study page's clock-offsets panel from the stored estimate; None when there is none.

    A confident estimate disagrees when its start is more than a frame from the typed offset, or when its drift
    moves the camera's last frame by more than a frame against the typed drift (the same rule: within a frame is
    within the estimate's own error)."""
    doc = study_offsets_read(study=study)
    if doc is None:
        return None
    config = OffsetConfig()
    corrections = _corrections(study, doc)
    clips = list(Clip.objects.filter(study=study).select_related("camera").order_by("start_offset_s", "pk"))
    rows = []
    for name in sorted({c.camera.name for c in clips} | set(doc.cameras)):
        clock = doc.cameras.get(name)
        own = [c for c in clips if c.camera.name == name]
        fps = next((float(c.fps) for c in own if c.fps), 0.0)
        frame_s = 1.0 / fps if fps > 0 else 0.1
        found = corrections.get(name)
        correction = None if found is None else found.offset_s
        drift_correction = 0.0 if found is None else found.drift_s_per_h
        estimate = None if correction is None or not own else float(own[0].start_offset_s) + correction
        confident = clock is not None and clock.confidence >= config.confident
        reference = name == doc.reference
        recording_s = _recording_s(own)
        trusted = confident and not reference and correction is not None
        offset_off = bool(trusted and correction is not None and abs(correction) > frame_s * (1 + 1e-9))
        drift_off = bool(trusted and abs(drift_correction) * recording_s / 3600.0 > frame_s * (1 + 1e-9))
        typed_drift = float(own[0].clock_drift_s_per_h) if own else 0.0
        rows.append(
            OffsetRow(
                camera=name,
                typed_s=[float(c.start_offset_s) for c in own],
                estimate_s=float(own[0].start_offset_s) if reference and own else estimate,
                correction_s=correction,
                drift_s_per_h=typed_drift + drift_correction,
                confidence=clock.confidence if clock else 0.0,
                frame_s=frame_s,
                reference=reference,
                confident=confident and not reference,
                disagrees=offset_off or drift_off,
                reason="" if clock is None or reference else clock.reason,
                typed_drift_s_per_h=typed_drift,
                drift_correction_s_per_h=drift_correction,
                recording_s=recording_s,
                offset_disagrees=offset_off,
                drift_disagrees=drift_off,
            )
        )
    return OffsetsPanel(doc.reference, rows)


@dataclass(frozen=True)
class Applied:
    """What "Apply" moved on one camera: its offset by ``offset_s`` (0: left as typed) and its drift by
    ``drift_s_per_h`` (0: left as typed)."""

    offset_s: float
    drift_s_per_h: float

    def __str__(self) -> str:
        parts = [f"by {1000 * self.offset_s:+.0f} ms"] if self.offset_s else []
        if self.drift_s_per_h:
            parts.append(f"drift {self.drift_s_per_h:+.3f} s/h")
        return ", ".join(parts)


def _refuse_while_analysing(study: Study, what: str) -> None:
    """ValidationError while an analysis of the study is queued or running (its stages read the clips' clocks)."""
    if Job.objects.filter(study=study, kind=Job.Kind.ANALYZE_STUDY,
                          state__in=[Job.State.QUEUED, Job.State.RUNNING]).exists():  # fmt: skip
        raise ValidationError(f"An analysis of this study is running; {what} when it ends.")


@transaction.atomic
def clip_drift_set(*, study: Study, clip: Clip, drift_s_per_h: float) -> float | None:
    """Store ``drift_s_per_h`` (s/h, typed by hand: a finite number within ±``MAX_DRIFT_S_PER_H``, checked by the
    form and again here) as the clip's clock drift; returns the drift it had, or None when it already had that one
    (nothing stored).

    Refused (ValidationError) while an analysis of the study is queued or running, as "Apply" is. Like "Apply", the
    caller starts the analysis again: the tracking fingerprint holds each clip's drift, the detection fingerprint
    does not, so it re-runs fusion, tracking and what follows, never the models."""
    Study.objects.select_for_update().filter(pk=study.pk).first()
    _refuse_while_analysing(study, "type the drift")
    if clip.study_id != study.pk:
        raise ValidationError("That clip is not in this study.")
    try:
        drift = finite_float(drift_s_per_h, "The clip's clock drift (s/h)", limit=MAX_DRIFT_S_PER_H)
    except BadInput as exc:
        raise ValidationError(str(exc)) from None
    before = float(Clip.objects.filter(pk=clip.pk).values_list("clock_drift_s_per_h", flat=True).get())
    if before == drift:
        return None
    Clip.objects.filter(pk=clip.pk).update(clock_drift_s_per_h=drift)
    return before


@transaction.atomic
def study_offsets_apply(*, study: Study) -> dict[str, Applied]:
    """Move the clips' offsets and drifts of each camera whose confident estimate differs from them by more than a
    frame (:func:`offsets_panel`) by its correction; returns what moved, by camera.

    A difference within a frame is left as typed: it is within what the estimate itself is off on the demo
    (up to 31 ms at 10 fps, docs/clock-offsets.md), so applying it would move a right offset as often as a wrong
    one. A drift is applied when it moves the camera's last frame by more than a frame; each later clip of the
    camera then also starts ``drift * (its start - the first clip's start) / 3600`` later (one clock, one line).

    Refused (ValidationError) while an analysis of the study is queued or running, or with no estimate to apply.
    The caller starts the analysis again (it re-uses the detections: their fingerprint holds no offset or drift).
    """
    Study.objects.select_for_update().filter(pk=study.pk).first()
    _refuse_while_analysing(study, "apply the estimated offsets")
    doc = study_offsets_refresh(study=study) or study_offsets_read(study=study)
    if doc is None:
        raise ValidationError("There is no estimate of the clock offsets yet: it is made once the clips are detected.")
    panel = offsets_panel(study=study)
    rows = {r.camera: r for r in panel.warnings} if panel is not None else {}
    applied: dict[str, Applied] = {}
    for name, found in _corrections(study, doc).items():
        row = rows.get(name)
        if row is None:
            continue
        offset = found.offset_s if row.offset_disagrees else 0.0
        drift = found.drift_s_per_h if row.drift_disagrees else 0.0
        start = min(float(c.start_offset_s) for c in found.clips)
        for clip in found.clips:
            later = drift * (float(clip.start_offset_s) - start) / 3600.0
            Clip.objects.filter(pk=clip.pk).update(
                start_offset_s=round(float(clip.start_offset_s) + offset + later, 4),
                clock_drift_s_per_h=round(float(clip.clock_drift_s_per_h) + drift, 4),
            )
        applied[name] = Applied(offset, drift)
    if not applied:
        raise ValidationError(
            "No confident estimate differs from the typed offsets or drifts by more than a frame: nothing to apply."
        )
    return applied
