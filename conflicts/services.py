"""Writes for analysis results: store a run's tracks and conflicts, and review decisions."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.db import transaction
from django.forms.models import model_to_dict

from conflicts.models import Conflict, ReviewDecision, Track
from jobs.models import Job
from jobs.services import job_create, job_enqueue
from video_ingest.models import Study

#: A decision made on a conflict of an earlier run is re-attached to a conflict of the new run
#: between the same classes of road user whose minimum TTC is this close in time and place.
REATTACH_WITHIN_S = 1.0
REATTACH_WITHIN_M = 3.0

CONFLICT_FIELDS = [
    "conflict_id",
    "t_min_ttc",
    "x",
    "y",
    "conflict_type",
    "first_id",
    "second_id",
    "first_class",
    "second_class",
    "first_movement",
    "second_movement",
    "ttc",
    "pet",
    "max_s",
    "delta_s",
    "dr",
    "max_d",
    "severity",
    "zone",
    "cameras",
    "listing",
    "reason",
]
OPTIONAL_FLOATS = {"ttc", "pet", "max_s", "delta_s", "dr", "max_d"}


def _value(row: Mapping[str, Any], name: str) -> Any:
    value = row.get(name)
    if name in ("first_id", "second_id", "conflict_id") and isinstance(value, float) and value.is_integer():
        value = int(value)
    if name in ("first_id", "second_id", "conflict_id"):
        return str(value)
    if name in OPTIONAL_FLOATS:
        return None if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)
    if isinstance(value, float) and math.isnan(value):
        return ""
    return value if value is not None else ""


@transaction.atomic
def results_store(
    *, study: Study, tracks: Iterable[Mapping[str, Any]], conflicts: Iterable[Mapping[str, Any]]
) -> tuple[int, int]:
    """Replace the study's tracks and conflicts with a new run's, keeping every review decision."""
    return tracks_store(study=study, tracks=tracks), conflicts_store(study=study, conflicts=conflicts)


@transaction.atomic
def tracks_store(*, study: Study, tracks: Iterable[Mapping[str, Any]]) -> int:
    """Replace the study's per-track summary rows."""
    Track.objects.filter(study=study).delete()
    Track.objects.bulk_create(
        [
            Track(
                study=study,
                track_id=str(t["track_id"]),
                road_user_class=str(t["class"]),
                t_first=float(t["t_first"]),
                t_last=float(t["t_last"]),
                length_m=float(t["length_m"]),
                mean_speed=float(t["mean_speed"]),
                cameras=str(t.get("cameras") or ""),
            )
            for t in tracks
        ],
        batch_size=2000,
    )
    return Track.objects.filter(study=study).count()


@transaction.atomic
def conflicts_store(*, study: Study, conflicts: Iterable[Mapping[str, Any]]) -> int:
    """Replace the study's flags (every list: conflicts, needs a look, overlaps; a row without ``listing``
    is a conflict); review decisions are kept and re-attached to the new rows.

    Returns the number of rows in the conflict table (the ``conflict`` list).
    """
    Conflict.objects.filter(study=study).delete()  # decisions stay (SET_NULL) and are re-attached below
    new = [
        Conflict(study=study, **{name: _value(c, name) for name in CONFLICT_FIELDS})
        for c in conflicts
        if c.get("severity")  # rows below the conflict threshold are interactions, not conflicts
    ]
    for conflict in new:
        conflict.listing = conflict.listing or Conflict.Listing.CONFLICT
        if conflict.severity not in Conflict.Severity.values:
            raise ValidationError(f"Conflict {conflict.conflict_id} has an unknown severity {conflict.severity!r}.")
        if conflict.listing not in Conflict.Listing.values:
            raise ValidationError(f"Conflict {conflict.conflict_id} has an unknown list {conflict.listing!r}.")
    Conflict.objects.bulk_create(new, batch_size=2000)
    _reattach_decisions(study)
    return Conflict.objects.filter(study=study, listing=Conflict.Listing.CONFLICT).count()


def _reattach_decisions(study: Study) -> None:
    orphans = ReviewDecision.objects.filter(study=study, conflict__isnull=True).order_by("decided_at", "id")
    candidates = list(Conflict.objects.filter(study=study))
    for decision in orphans:
        snap = decision.snapshot
        best, best_distance = None, math.inf
        for conflict in candidates:
            if {conflict.first_class, conflict.second_class} != {snap.get("first_class"), snap.get("second_class")}:
                continue
            dt = abs(conflict.t_min_ttc - float(snap.get("t_min_ttc", math.inf)))
            dxy = math.hypot(conflict.x - float(snap.get("x", math.inf)), conflict.y - float(snap.get("y", math.inf)))
            if dt <= REATTACH_WITHIN_S and dxy <= REATTACH_WITHIN_M and dt + dxy < best_distance:
                best, best_distance = conflict, dt + dxy
        if best is not None:
            decision.conflict = best
            decision.save(update_fields=["conflict"])
            _apply(best, decision)


def _apply(conflict: Conflict, decision: ReviewDecision) -> None:
    if decision.decision == ReviewDecision.Decision.CONFIRM:
        conflict.review_status = Conflict.Review.CONFIRMED
    elif decision.decision == ReviewDecision.Decision.REJECT:
        conflict.review_status = Conflict.Review.REJECTED
    elif decision.decision == ReviewDecision.Decision.RETYPE:
        conflict.conflict_type = decision.new_type
    conflict.save(update_fields=["review_status", "conflict_type"])


@transaction.atomic
def conflict_review(
    *, conflict: Conflict, user: User, decision: str, note: str = "", new_type: str = ""
) -> ReviewDecision:
    """Record a reviewer's decision (confirm, reject, change type, or a note) and apply it."""
    if decision not in ReviewDecision.Decision.values:
        raise ValidationError(f"Unknown decision {decision!r}.")
    if decision == ReviewDecision.Decision.RETYPE and not new_type.strip():
        raise ValidationError("Choose the new conflict type.")
    if decision == ReviewDecision.Decision.NOTE and not note.strip():
        raise ValidationError("Write the note first.")
    snapshot = model_to_dict(conflict, fields=[*CONFLICT_FIELDS, "review_status"])
    record = ReviewDecision.objects.create(
        study_id=conflict.study_id,
        conflict=conflict,
        decision=decision,
        note=note.strip(),
        new_type=new_type.strip(),
        snapshot=snapshot,
        decided_by=user,
    )
    _apply(conflict, record)
    return record


@transaction.atomic
def evidence_request(*, conflict: Conflict, user: User) -> Job:
    """Queue the rendering of a conflict's video evidence (or return the job already doing it)."""
    active = Job.objects.filter(
        study=conflict.study,
        kind=Job.Kind.EVIDENCE_STUDY,
        conflict_key=conflict.conflict_id,
        state__in=[Job.State.QUEUED, Job.State.RUNNING],
    ).first()
    if active is not None:
        return active
    if not conflict.study.clips.exists():
        raise ValidationError("This study has no clips, so there is no video to show.")
    job = job_create(
        kind=Job.Kind.EVIDENCE_STUDY,
        site=conflict.study.site,
        study=conflict.study,
        subject=f"{conflict.study}: evidence of conflict {conflict.conflict_id}",
        created_by=user,
        conflict_key=conflict.conflict_id,
    )
    return job_enqueue(job=job)
