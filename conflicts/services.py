"""Writes for analysis results: store a run's tracks and conflicts, and review decisions.

A new run's conflicts are matched one-to-one to the stored ones (``core.measures.identity``): a match keeps
the stored row and its primary key and takes the new run's values, so links, open pages and reviews in
flight stay on the event; in-place update was chosen over new rows with a redirect table because nothing
(URL, review POST, evidence job, decision) then has to be moved. An old conflict without a match leaves a
``ConflictAlias`` (its URL says the event is gone); its decisions are kept, listed on the study page, and
re-attached when a later run finds the event again.
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.db import transaction
from django.db.models import CharField, Value
from django.db.models.functions import Cast, Concat
from django.forms.models import model_to_dict
from django.utils import timezone

from conflicts.models import Conflict, ConflictAlias, ReviewDecision, Track
from core.measures.identity import EventTable, match_events
from jobs.models import Job
from jobs.services import job_create, job_enqueue
from video_ingest.models import Study

#: A conflict of the new run is the same event as one of the earlier run (same row, same reviews) when it is
#: between the same classes of road user and its minimum TTC is this close in time and place
#: (``core.measures.identity``); so is a conflict that a gone conflict's decisions are re-attached to.
REATTACH_WITHIN_S = 1.0
REATTACH_WITHIN_M = 3.0
#: What the identity of a stored conflict is made of.
IDENTITY_FIELDS = ["t_min_ttc", "x", "y", "first_class", "second_class", "first_id", "second_id"]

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
    """Store a run's flags (every list: conflicts, needs a look, overlaps; a row without ``listing`` is a
    conflict), keeping each event's row, primary key and reviews across runs (module docstring of
    ``conflicts.models``).

    Returns the number of rows in the conflict table (the ``conflict`` list).
    """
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
    old = list(Conflict.objects.filter(study=study).order_by("pk"))
    pairs = dict(match_events(_events(old), _events(new), within_s=REATTACH_WITHIN_S, within_m=REATTACH_WITHIN_M))
    _retire(study, [c for k, c in enumerate(old) if k not in pairs])
    kept = []
    for k, j in pairs.items():
        row = old[k]
        for name in CONFLICT_FIELDS:
            setattr(row, name, getattr(new[j], name))
        row.review_status = Conflict.Review.UNREVIEWED  # the decisions are applied again below
        kept.append(row)
    # The analysis's text ids may trade places between kept rows and the unique constraint is checked row by
    # row: park every kept row on an id the analysis never writes ("~<pk>") before giving it its new one.
    Conflict.objects.filter(study=study).update(conflict_id=Concat(Value("~"), Cast("pk", CharField())))
    Conflict.objects.bulk_update(kept, [*CONFLICT_FIELDS, "review_status"], batch_size=500)
    matched = set(pairs.values())
    created = Conflict.objects.bulk_create([c for j, c in enumerate(new) if j not in matched], batch_size=2000)
    _reattach_orphans(study, created)
    _apply_all(study)
    return Conflict.objects.filter(study=study, listing=Conflict.Listing.CONFLICT).count()


def _events(rows: Sequence[Conflict] | Sequence[Mapping[str, Any]]) -> EventTable:
    return EventTable.of([r if isinstance(r, Mapping) else model_to_dict(r, fields=IDENTITY_FIELDS) for r in rows])


def _snapshot(conflict: Conflict) -> dict[str, Any]:
    return model_to_dict(conflict, fields=[*CONFLICT_FIELDS, "review_status"])


def _retire(study: Study, gone: list[Conflict]) -> None:
    """Old rows that are no event of the new run: an alias says the event is gone, then the row goes (its
    decisions stay, unattached: SET_NULL, and so do aliases that led to it)."""
    ConflictAlias.objects.bulk_create(
        [ConflictAlias(study=study, old_pk=c.pk, last_pk=c.pk, snapshot=_snapshot(c)) for c in gone], batch_size=500
    )
    for at in range(0, len(gone), 500):
        Conflict.objects.filter(pk__in=[c.pk for c in gone[at : at + 500]]).delete()


def _reattach_orphans(study: Study, created: list[Conflict]) -> None:
    """Decisions of a gone conflict (not dismissed) move to the event of the new run that matches it.

    The decisions of one gone conflict move together (grouped by ``last_conflict_pk``), placed where the
    conflict was when it went (its alias) or else where it was when last decided; only rows new to this run
    are candidates, since a kept row is already its own event. Old URLs that led to it follow.
    """
    orphans = list(ReviewDecision.objects.filter(study=study, conflict__isnull=True, dismissed_at__isnull=True))
    if not orphans or not created:
        return
    groups: dict[int | str, list[ReviewDecision]] = {}
    for d in sorted(orphans, key=lambda d: (d.decided_at, d.pk)):
        groups.setdefault(d.last_conflict_pk or f"decision {d.pk}", []).append(d)
    last_seen = dict(
        ConflictAlias.objects.filter(study=study, old_pk__in=[k for k in groups if isinstance(k, int)]).values_list(
            "old_pk", "snapshot"
        )
    )
    keys = list(groups)
    places = [(last_seen.get(k) if isinstance(k, int) else None) or groups[k][-1].snapshot for k in keys]
    pairs = match_events(_events(places), _events(created), within_s=REATTACH_WITHIN_S, within_m=REATTACH_WITHIN_M)
    for g, j in pairs:
        key, target = keys[g], created[j]
        ids = [d.pk for d in groups[key]]
        ReviewDecision.objects.filter(pk__in=ids).update(conflict=target, last_conflict_pk=target.pk)
        if isinstance(key, int):
            ConflictAlias.objects.filter(study=study, last_pk=key, conflict__isnull=True).update(
                conflict=target, last_pk=target.pk
            )


def _apply_all(study: Study) -> None:
    """Each conflict's review status and type from the analysis's type and its decisions, in order."""
    rows = {c.pk: c for c in Conflict.objects.filter(study=study, decisions__isnull=False).distinct()}
    for decision in ReviewDecision.objects.filter(study=study, conflict__isnull=False).order_by("decided_at", "id"):
        if decision.conflict_id is not None:  # always (the filter); said for the type checker
            _apply(rows[decision.conflict_id], decision)
    Conflict.objects.bulk_update(list(rows.values()), ["review_status", "conflict_type"], batch_size=500)


def _apply(conflict: Conflict, decision: ReviewDecision) -> None:
    if decision.decision == ReviewDecision.Decision.CONFIRM:
        conflict.review_status = Conflict.Review.CONFIRMED
    elif decision.decision == ReviewDecision.Decision.REJECT:
        conflict.review_status = Conflict.Review.REJECTED
    elif decision.decision == ReviewDecision.Decision.RESET:
        conflict.review_status = Conflict.Review.UNREVIEWED
    elif decision.decision == ReviewDecision.Decision.RETYPE:
        conflict.conflict_type = decision.new_type


#: A note's longest length (characters): a paragraph or two of what the reviewer saw, not a document.
NOTE_MAX_CHARS = 2000
#: Characters a note may not hold: control characters but tab and newline (a carriage return becomes a
#: newline), and the bidirectional overrides that make text read otherwise than it is stored.
_BIDI_CONTROLS = {*(chr(c) for c in range(0x202A, 0x202F)), *(chr(c) for c in range(0x2066, 0x206A))}


def clean_note(note: str) -> str:
    """The note as stored: newlines normalised, ends stripped; a ValidationError names what is refused."""
    text = note.replace("\r\n", "\n").replace("\r", "\n").strip()
    if len(text) > NOTE_MAX_CHARS:
        raise ValidationError(f"The note is {len(text)} characters long; keep it to {NOTE_MAX_CHARS}.")
    bad = sorted({ch for ch in text if ch in _BIDI_CONTROLS or (unicodedata.category(ch) == "Cc" and ch not in "\t\n")})
    if bad:
        codes = ", ".join(f"U+{ord(ch):04X}" for ch in bad)
        raise ValidationError(f"The note holds control characters ({codes}); remove them and send it again.")
    return text


@transaction.atomic
def conflict_review(
    *, conflict: Conflict, user: User, decision: str, note: str = "", new_type: str = ""
) -> ReviewDecision:
    """Record a reviewer's decision (confirm, reject, change type, or a note) and apply it.

    ``new_type`` counts only for a change of type, and must be one of ``Conflict.KNOWN_TYPES``.
    """
    if decision not in ReviewDecision.Decision.values:
        raise ValidationError(f"Unknown decision {decision!r}.")
    note = clean_note(note)
    new_type = new_type.strip() if decision == ReviewDecision.Decision.RETYPE else ""
    if decision == ReviewDecision.Decision.RETYPE and not new_type:
        raise ValidationError("Choose the new conflict type.")
    if decision == ReviewDecision.Decision.RETYPE and new_type not in Conflict.KNOWN_TYPES:
        raise ValidationError(
            f"{new_type[:40]!r} is not a conflict type; choose one of {', '.join(Conflict.KNOWN_TYPES)}."
        )
    if decision == ReviewDecision.Decision.NOTE and not note:
        raise ValidationError("Write the note first.")
    record = ReviewDecision.objects.create(
        study_id=conflict.study_id,
        conflict=conflict,
        last_conflict_pk=conflict.pk,
        decision=decision,
        note=note,
        new_type=new_type,
        snapshot=_snapshot(conflict),
        decided_by=user,
    )
    _apply(conflict, record)
    conflict.save(update_fields=["review_status", "conflict_type"])
    return record


#: Decisions that change a conflict (a note changes nothing, so there is nothing to undo).
EFFECTIVE = (
    ReviewDecision.Decision.CONFIRM,
    ReviewDecision.Decision.REJECT,
    ReviewDecision.Decision.RETYPE,
    ReviewDecision.Decision.RESET,
)
#: The decision that puts a review status back.
_STATUS_DECISION = {
    Conflict.Review.UNREVIEWED: ReviewDecision.Decision.RESET,
    Conflict.Review.CONFIRMED: ReviewDecision.Decision.CONFIRM,
    Conflict.Review.REJECTED: ReviewDecision.Decision.REJECT,
}


def undoable(decision: ReviewDecision) -> bool:
    """Whether ``decision`` may be undone: it is the change :func:`next_undoable` takes back now (it changed its
    conflict, is no undo itself, is not undone yet, and every change of the conflict since is an undo or undone:
    undo walks back one change at a time)."""
    conflict = decision.conflict
    if conflict is None or decision.decision not in EFFECTIVE or decision.undoes_id is not None:
        return False
    latest = next_undoable(conflict)
    return latest is not None and latest.pk == decision.pk


def next_undoable(conflict: Conflict) -> ReviewDecision | None:
    """The change of ``conflict`` an undo takes back now (the newest not undone), or None."""
    changes = conflict.decisions.filter(decision__in=EFFECTIVE).select_related("conflict", "decided_by")
    undone = set(changes.exclude(undoes__isnull=True).values_list("undoes_id", flat=True))
    for decision in changes.order_by("-decided_at", "-id"):
        if decision.undoes_id is None and decision.pk not in undone:
            return decision
    return None


@transaction.atomic
def review_undo(*, decision: ReviewDecision, user: User) -> ReviewDecision:
    """Take back ``decision``: a new decision (``undoes`` it) that puts back what the conflict was before it.

    Nothing is deleted: the history shows both. Refused when the conflict was changed since (undo that first).
    """
    if decision.conflict_id is None:
        raise ValidationError("This decision is on no conflict of the current analysis; there is nothing to undo.")
    conflict = Conflict.objects.select_for_update().get(pk=decision.conflict_id)
    if not undoable(decision):
        raise ValidationError(
            f"“{decision.get_decision_display()}” of conflict {conflict.conflict_id} cannot be undone: "
            "it changed nothing, is undone already, or the conflict was decided on since."
        )
    before = decision.snapshot
    if decision.decision == ReviewDecision.Decision.RETYPE:
        kind, new_type = ReviewDecision.Decision.RETYPE, str(before.get("conflict_type") or conflict.conflict_type)
    else:
        status = before.get("review_status", Conflict.Review.UNREVIEWED)
        kind, new_type = _STATUS_DECISION.get(status, ReviewDecision.Decision.RESET), ""
    record = ReviewDecision.objects.create(
        study_id=conflict.study_id,
        conflict=conflict,
        last_conflict_pk=conflict.pk,
        decision=kind,
        new_type=new_type,
        note=f"Undo of “{decision.get_decision_display()}” by {decision.decided_by.get_username()}",
        snapshot=_snapshot(conflict),
        decided_by=user,
        undoes=decision,
    )
    _apply(conflict, record)
    conflict.save(update_fields=["review_status", "conflict_type"])
    return record


#: What a bulk review may do to a selection, and the status it gives.
BULK_DECISIONS = {
    ReviewDecision.Decision.CONFIRM: Conflict.Review.CONFIRMED,
    ReviewDecision.Decision.REJECT: Conflict.Review.REJECTED,
    ReviewDecision.Decision.RESET: Conflict.Review.UNREVIEWED,
}


@transaction.atomic
def conflicts_review_bulk(
    *, conflicts: Sequence[Conflict], user: User, decision: str, note: str = ""
) -> list[ReviewDecision]:
    """One decision per conflict of ``conflicts`` whose status it changes (the others already have it).

    Each is a decision of its own in its conflict's history, as if made one by one.
    """
    if decision not in BULK_DECISIONS:
        raise ValidationError(f"{decision[:20]!r} is not a bulk decision; choose confirm, reject or reset.")
    note = clean_note(note)
    status = BULK_DECISIONS[ReviewDecision.Decision(decision)]
    changing = [c for c in conflicts if c.review_status != status]
    records = [
        ReviewDecision(
            study_id=c.study_id,
            conflict=c,
            last_conflict_pk=c.pk,
            decision=decision,
            note=note,
            snapshot=_snapshot(c),
            decided_by=user,
        )
        for c in changing
    ]
    created = ReviewDecision.objects.bulk_create(records, batch_size=500)
    for c in changing:
        c.review_status = status
    Conflict.objects.bulk_update(changing, ["review_status"], batch_size=500)
    return created


@transaction.atomic
def review_dismiss(*, decision: ReviewDecision, user: User) -> ReviewDecision:
    """Take a decision that matches no conflict any more off the study page (it is kept, with who and when)."""
    if decision.conflict_id is not None:
        raise ValidationError("This decision is on a conflict of the current analysis; review that conflict instead.")
    if decision.dismissed_at is None:
        decision.dismissed_at, decision.dismissed_by = timezone.now(), user
        decision.save(update_fields=["dismissed_at", "dismissed_by"])
    return decision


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
