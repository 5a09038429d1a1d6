"""Reads for the results pages, scoped to the user's teams: another team's rows are a 404.

The database holds one row per road user (Track) and per conflict; the time steps are in the
study's trajectories file (StudyResults). Parsing that CSV for every page would cost seconds on a
long study, so the first read converts it into a local cache — one memory-mapped column block
sorted by track and time, the tracks' offsets, and a downsampled copy for the overview — that
later reads slice in milliseconds. The cache is keyed by the file's name and the results' save
time, so a new analysis is read afresh; ``RESULTS_CACHE_DIR`` (default ``<VAR_DIR>/cache/results``)
says where it lives. Calling :func:`trajectory_store` once after an analysis warms it.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import pandas as pd
from django.db.models import Case, Count, F, IntegerField, Max, Min, Q, QuerySet, Value, When
from django.shortcuts import get_object_or_404

from calibration.models import Site
from calibration.plan_serving import display_rotation, plan_display_url
from conflicts.clock import clock_text
from conflicts.evidence import cameras_of, clip_covering, current_fingerprints
from conflicts.footage_marks import excluded_spans
from conflicts.models import (
    Conflict,
    ConflictAlias,
    ConflictEvidence,
    ReviewDecision,
    StudyResults,
    Track,
    type_words,
)
from conflicts.plots import PlanBackdrop
from conflicts.results_files import (  # noqa: F401 - the views use them through this module
    ResultsFileError,
    TrackSeries,
    TrajectoryStore,
    _memo,
    conflict_curves,
    conflict_extras,
    movement_paths,
    trajectory_store,
    trajectory_store_warm,
)
from core.measures import (
    CONFLICT_COLUMNS,
    DEFAULT_PERIODS,
    summarize,
)
from jobs.models import Job
from video_ingest.models import Clip, Study
from video_ingest.selectors import Viewer, studies_visible_to

OFF_PEAK = "off-peak"
PERIOD_NAMES = (*(p.name for p in DEFAULT_PERIODS), OFF_PEAK)
DAY_TYPES = ("weekday", "weekend")
SCOPES = {"not_rejected": "All but rejected", "confirmed": "Confirmed only", "all": "All flagged"}
SEVERITY_ORDER = ("serious", "conflict", "interaction")


# --- Scoped lookups ------------------------------------------------------------------------------


def conflict_get(*, user: Viewer, pk: int) -> Conflict:
    """A conflict by its database key (the analysis's text ``conflict_id`` changes with each run)."""
    return get_object_or_404(
        Conflict.objects.filter(study__in=studies_visible_to(user=user)).select_related("study", "study__site"), pk=pk
    )


def conflict_alias_get(*, user: Viewer, pk: int) -> ConflictAlias | None:
    """What became of a conflict key that a re-analysis retired (None: no such key the user may see)."""
    aliases = ConflictAlias.objects.filter(study__in=studies_visible_to(user=user), old_pk=pk)
    return aliases.select_related("conflict", "conflict__study", "conflict__study__site", "study").first()


def gone_words(alias: ConflictAlias, *, posting: bool = False) -> str:
    """What the study page says to someone who opened (or sent a review to) a conflict that is gone."""
    was = alias.snapshot
    when = clock_label(alias.study, float(was.get("t_min_ttc") or 0.0))
    kind = type_words(str(was.get("conflict_type") or ""))
    return (
        f"Conflict {was.get('conflict_id')} ({kind}, {was.get('first_class')}–"
        f"{was.get('second_class')} at {when}) is gone: the latest analysis found no event like it."
        + (" Your decision was not recorded." if posting else "")
        + " Any reviews of it are listed under “Reviews that no longer match a conflict”."
    )


def unmatched_review_get(*, user: Viewer, pk: int) -> ReviewDecision:
    """A review decision of a study the user may see, that matches no conflict of the current analysis."""
    decisions = ReviewDecision.objects.filter(study__in=studies_visible_to(user=user), conflict__isnull=True)
    return get_object_or_404(decisions, pk=pk)


def track_get(*, study: Study, track_id: str) -> Track:
    return get_object_or_404(Track, study=study, track_id=track_id)


def results_of(*, study: Study) -> StudyResults | None:
    return StudyResults.objects.filter(study=study).first()


def has_results(*, study: Study, results: StudyResults | None) -> bool:
    return results is not None or Track.objects.filter(study=study).exists() or study.conflicts.exists()


def class_counts(*, study: Study) -> list[dict[str, Any]]:
    rows = Track.objects.filter(study=study).values("road_user_class").annotate(n=Count("id")).order_by("-n")
    return [{"road_user_class": r["road_user_class"], "n": r["n"]} for r in rows]


def plan_backdrop(*, site: Site) -> PlanBackdrop | None:
    """The plan image placed in metres, or None without an image or a scale."""
    if not site.plan_image or not site.plan_pixel_to_plan:
        return None
    size = _memo(("plan-size", site.plan_image.name), lambda: _image_size(site))
    if size is None:
        return None
    matrix = tuple((float(row[0]), float(row[1]), float(row[2])) for row in site.plan_pixel_to_plan)
    # The display copy at a versioned URL: the browser keeps it for a year instead of downloading megabytes
    # on every page (calibration.plan_serving).
    try:
        url = plan_display_url(site)
    except OSError:  # the file went missing after its size was read
        return None
    turn = display_rotation(site)  # the turn the plan is shown with; the served copy at ``url`` is turned by it
    return PlanBackdrop(url=url, width_px=size[0], height_px=size[1], pixel_to_plan=matrix, rotation_deg=turn)


def _image_size(site: Site) -> tuple[int, int] | None:
    from django.core.exceptions import ValidationError

    from calibration.services import plan_image_size

    try:
        return plan_image_size(site)
    except (OSError, ValidationError):
        return None


def site_zones(*, site: Site) -> list[tuple[str, list[list[float]]]]:
    return [(z.name, z.polygon) for z in site.zones.all()]


# --- Clock -------------------------------------------------------------------------------------


def study_start(study: Study) -> dt.datetime:
    return dt.datetime.combine(study.recorded_on, study.start_time)


def clock_label(study: Study, t: float) -> str:
    """Local clock time of study time ``t`` (s); the date is added after the first day."""
    when = study_start(study) + dt.timedelta(seconds=float(t))
    return clock_text(when, study.recorded_on)


# --- The conflict table ----------------------------------------------------------------------

SORTS = {
    "time": "t_min_ttc",
    "type": "conflict_type",
    "movement": "first_movement",
    "zone": "zone",
    "ttc": "ttc",
    "pet": "pet",
    "max_s": "max_s",
    "delta_s": "delta_s",
    "severity": "severity_rank",
    "review": "review_status",
}


@dataclass(frozen=True)
class ConflictQuery:
    """Filters and order of the conflict table (every field optional)."""

    conflict_type: str = ""
    severity: str = ""
    zone: str = ""
    review_status: str = ""
    day_type: str = ""
    period: str = ""
    time_from: dt.time | None = None
    time_to: dt.time | None = None
    sort: str = "time"
    descending: bool = False
    listing: str = Conflict.Listing.CONFLICT
    # SSAM-style ranges (inclusive; None: no bound). A bound leaves out the rows without a value.
    ttc_min: float | None = None
    ttc_max: float | None = None
    pet_min: float | None = None
    pet_max: float | None = None
    max_s_min: float | None = None
    max_s_max: float | None = None
    delta_s_min: float | None = None
    delta_s_max: float | None = None
    angle_min: float | None = None  # the conflict angle's size, 0–180° (the conflicts file's column)
    angle_max: float | None = None


#: The range filters: the query's field prefix → the conflict's column (the angle is read from the file).
RANGES = {"ttc": "ttc", "pet": "pet", "max_s": "max_s", "delta_s": "delta_s"}


def _seconds(when: dt.time) -> int:
    return when.hour * 3600 + when.minute * 60 + when.second


def _day_windows(query: ConflictQuery) -> list[tuple[int, int]]:
    """Seconds-of-day windows ``[from, to)`` the query keeps (all day without a time filter)."""
    windows = [(0, 86400)]
    if query.period in PERIOD_NAMES:
        named = [(_seconds(p.start), _seconds(p.end)) for p in DEFAULT_PERIODS]
        if query.period == OFF_PEAK:
            edges = sorted(named)
            windows, cursor = [], 0
            for a, b in edges:
                windows.append((cursor, a))
                cursor = b
            windows.append((cursor, 86400))
        else:
            windows = [named[PERIOD_NAMES.index(query.period)]]
    if query.time_from or query.time_to:
        a = _seconds(query.time_from) if query.time_from else 0
        b = _seconds(query.time_to) if query.time_to else 86400
        wanted = [(a, b)] if a <= b else [(0, b), (a, 86400)]
        windows = [(max(a1, a2), min(b1, b2)) for a1, b1 in windows for a2, b2 in wanted if max(a1, a2) < min(b1, b2)]
    return windows


def _clock_filter(study: Study, query: ConflictQuery) -> Q | None:
    """The study-time ranges of a time-of-day / period / day-type filter, for every day of the study."""
    if not (query.period or query.time_from or query.time_to or query.day_type):
        return None
    windows = _day_windows(query)
    start_s = _seconds(study.start_time)
    last = Conflict.objects.filter(study=study).aggregate(t=Max("t_min_ttc"))["t"] or 0.0
    ranges = Q(pk__in=[])
    for day in range(int((start_s + last) // 86400) + 1):
        weekend = (study.recorded_on + dt.timedelta(days=day)).weekday() >= 5
        if query.day_type and (query.day_type == "weekend") != weekend:
            continue
        for a, b in windows:
            lo, hi = day * 86400 + a - start_s, day * 86400 + b - start_s
            ranges |= Q(t_min_ttc__gte=lo, t_min_ttc__lt=hi)
    return ranges


def _angle_filter(study: Study, query: ConflictQuery) -> Q | None:
    """The conflicts whose angle (its size, from the conflicts file's ``conflict_angle``) is in range."""
    if query.angle_min is None and query.angle_max is None:
        return None
    try:
        extras = conflict_extras(results=results_of(study=study))
    except ResultsFileError:
        extras = {}
    lo = query.angle_min if query.angle_min is not None else -1.0
    hi = query.angle_max if query.angle_max is not None else 361.0
    keep = [
        cid
        for cid, row in extras.items()
        if isinstance(angle := row.get("conflict_angle"), float) and lo <= abs(angle) <= hi
    ]
    return Q(conflict_id__in=keep)


def _filters(study: Study, query: ConflictQuery) -> Q:
    """Every filter of the query but its list, as one condition."""
    exact = {
        "conflict_type": query.conflict_type,
        "severity": query.severity,
        "zone": query.zone,
        "review_status": query.review_status,
    }
    found = Q(**{name: value for name, value in exact.items() if value})
    for prefix, column in RANGES.items():
        lo, hi = getattr(query, f"{prefix}_min"), getattr(query, f"{prefix}_max")
        if lo is not None:
            found &= Q(**{f"{column}__gte": lo})
        if hi is not None:
            found &= Q(**{f"{column}__lte": hi})
    for extra in (_clock_filter(study, query), _angle_filter(study, query)):
        if extra is not None:
            found &= extra
    return found


def conflicts_matching(*, study: Study, query: ConflictQuery, also_pk: int | None = None) -> QuerySet[Conflict]:
    """The study's flags on the query's list that pass its filters, in its order (ties by time and id).

    ``also_pk``: that flag too, in its place, whether it passes or not (the conflict page's neighbours in the
    table: a conflict just reviewed out of an "unreviewed" filter still has a next one).
    """
    conflicts = Conflict.objects.filter(study=study, listing=query.listing)
    wanted = _filters(study, query)
    if wanted and also_pk is not None:  # (an empty Q or'd with another is that other alone: no filter, no "also")
        wanted |= Q(pk=also_pk)
    conflicts = conflicts.filter(wanted)
    rank = Case(
        *(When(severity=s, then=Value(k)) for k, s in enumerate(SEVERITY_ORDER)),
        default=Value(len(SEVERITY_ORDER)),
        output_field=IntegerField(),
    )
    field = SORTS.get(query.sort, "t_min_ttc")
    key = F(field).desc(nulls_last=True) if query.descending else F(field).asc(nulls_last=True)
    return conflicts.annotate(severity_rank=rank).order_by(key, "t_min_ttc", "conflict_id")


def listing_counts(*, study: Study) -> dict[str, int]:
    """How many flags each list holds (every list named, 0 when empty)."""
    counts = dict(Conflict.objects.filter(study=study).values_list("listing").annotate(n=Count("pk")))
    return {value: int(counts.get(value, 0)) for value in Conflict.Listing.values}


def conflict_filter_choices(*, study: Study) -> dict[str, list[str]]:
    conflicts = Conflict.objects.filter(study=study)
    types = sorted({*conflicts.values_list("conflict_type", flat=True).distinct()})
    zones = sorted({z for z in conflicts.values_list("zone", flat=True).distinct() if z})
    return {"types": types, "zones": zones}


@dataclass(frozen=True)
class ConflictRow:
    """A row of the conflict table: the conflict, its clock time, and the flag files' numbers for it
    (``extra``: speeds, evidence; a missing value is None)."""

    conflict: Conflict
    clock: str
    first_speed: float | None
    second_speed: float | None
    extra: dict[str, float | None]


def conflict_rows(*, study: Study, conflicts: Iterable[Conflict], results: StudyResults | None) -> list[ConflictRow]:
    """The table's rows: each conflict with its clock time and the two speeds of the conflicts file."""
    try:
        extras = conflict_extras(results=results)
    except ResultsFileError:
        extras = {}
    rows = []
    for c in conflicts:
        extra = extras.get(str(c.conflict_id), {})
        speeds = extra.get("first_speed"), extra.get("second_speed")
        rows.append(ConflictRow(c, clock_label(study, c.t_min_ttc), *speeds, extra))
    return rows


# --- One conflict ----------------------------------------------------------------------------


def conflict_history(*, conflict: Conflict) -> QuerySet[ReviewDecision]:
    return conflict.decisions.select_related("decided_by").order_by("-decided_at", "-id")


def conflict_neighbours(*, conflict: Conflict, query: ConflictQuery | None = None) -> dict[str, int | None]:
    """Primary keys of the previous and next flags of the table the conflict was opened from (its filters and
    order; without one, the whole list in time), of the next one not reviewed after it, and where it is.

    The conflict keeps its place even when it no longer passes the filters (just reviewed out of them).
    """
    query = dataclasses.replace(query or ConflictQuery(), listing=conflict.listing)
    rows = list(
        conflicts_matching(study=conflict.study, query=query, also_pk=conflict.pk).values_list("pk", "review_status")
    )
    at = next(k for k, (pk, _) in enumerate(rows) if pk == conflict.pk)
    pending = [pk for pk, status in rows[at + 1 :] if status == Conflict.Review.UNREVIEWED]
    return {
        "previous": rows[at - 1][0] if at > 0 else None,
        "next": rows[at + 1][0] if at + 1 < len(rows) else None,
        "next_unreviewed": pending[0] if pending else None,
        "position": at + 1,
        "count": len(rows),
    }


def selection_digest(pks: Iterable[int]) -> str:
    """A short fingerprint of a set of conflicts: a bulk review confirms it, so a changed selection is refused."""
    text = ",".join(str(pk) for pk in sorted(pks))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def type_choices(*, study: Study) -> list[str]:
    """Conflict types a reviewer may choose: the known ones only (the service refuses any other)."""
    return sorted(Conflict.KNOWN_TYPES)


@dataclass(frozen=True)
class CameraEvidence:
    """What the conflict page shows for one camera: its current evidence video, if rendered.

    ``clip`` is the camera's clip that covers the moment (None: no video of it); ``evidence`` the
    rendered video when it matches the current analysis (None: not rendered yet, or stale).
    """

    camera: str
    clip: Clip | None
    evidence: ConflictEvidence | None


def conflict_evidence(*, conflict: Conflict) -> list[CameraEvidence]:
    """One entry per camera that saw the conflict (every camera of the site when unknown)."""
    clips = list(conflict.study.clips.filter(status=Clip.Status.VALID).select_related("camera"))
    stored = {
        e.camera: e for e in ConflictEvidence.objects.filter(study=conflict.study, conflict_key=conflict.conflict_id)
    }
    covering = {name: clip_covering(clips, name, conflict.t_min_ttc) for name in cameras_of(conflict)}
    fingerprints = current_fingerprints(conflict, [c for c in covering.values() if c is not None])
    out = []
    for name, clip in covering.items():
        evidence = stored.get(name)
        if evidence is not None and (clip is None or evidence.fingerprint != fingerprints.get(clip.pk)):
            evidence = None
        out.append(CameraEvidence(name, clip, evidence))
    return out


def evidence_jobs(*, conflict: Conflict) -> list[Job]:
    """Evidence jobs that concern this conflict: its own, and the study's evidence stage while it runs."""
    jobs = Job.objects.filter(study=conflict.study, kind=Job.Kind.EVIDENCE_STUDY)
    own = list(jobs.filter(conflict_key=conflict.conflict_id)[:3])
    running = list(jobs.filter(conflict_key="", state__in=[Job.State.QUEUED, Job.State.RUNNING])[:1])
    return running + own


# --- Summary -----------------------------------------------------------------------------------


def conflicts_in_scope(*, study: Study, scope: str) -> QuerySet[Conflict]:
    """The conflict table's rows (never the needs-a-look or overlap lists: they count in no rate) in a scope."""
    conflicts = Conflict.objects.filter(study=study, listing=Conflict.Listing.CONFLICT)
    if scope == "confirmed":
        return conflicts.filter(review_status=Conflict.Review.CONFIRMED)
    if scope == "not_rejected":
        return conflicts.exclude(review_status=Conflict.Review.REJECTED)
    return conflicts


def conflicts_frame(conflicts: QuerySet[Conflict]) -> pd.DataFrame:
    """The conflicts (as stored, with reviews applied) in the conflicts file's contract columns."""
    rows = list(conflicts.order_by("t_min_ttc", "conflict_id").values(*CONFLICT_COLUMNS))
    return pd.DataFrame(rows, columns=list(CONFLICT_COLUMNS))


def observed_span(*, study: Study) -> tuple[float, float] | None:
    """Study-clock span recorded: the clips' (``Clip.study_span``, with their drift; else the tracks') first and
    last second."""
    clips = [found for c in study.clips.all() if (found := c.study_span()) is not None]
    if clips:
        return min(a for a, _ in clips), max(b for _, b in clips)
    span = Track.objects.filter(study=study).aggregate(a=Min("t_first"), b=Max("t_last"))
    return (span["a"], span["b"]) if span["a"] is not None else None


@dataclass(frozen=True)
class StudySummary:
    by_type: list[dict[str, Any]]
    by_period: list[dict[str, Any]]
    ttc_by_type: dict[str, list[float]]
    total: int


def study_summary(*, study: Study, scope: str) -> StudySummary:
    """Counts by type × severity and by day type × period (measures' periods), min TTC by type."""
    df = conflicts_frame(conflicts_in_scope(study=study, scope=scope))
    by_type = []
    for name, group in sorted(df.groupby("conflict_type"), key=lambda item: str(item[0])) if len(df) else []:
        row: dict[str, Any] = {"conflict_type": name, "total": len(group)}
        row.update({s: int((group["severity"] == s).sum()) for s in SEVERITY_ORDER[:2]})
        by_type.append(row)
    totals = {"conflict_type": "all", "total": len(df), **{s: sum(r[s] for r in by_type) for s in SEVERITY_ORDER[:2]}}
    # The footage checks' unusable time counts in no hours (its conflicts are under needs a look).
    periods = summarize(
        df, start=study_start(study), span_s=observed_span(study=study), excluded_s=excluded_spans(study=study)
    )
    by_period = [
        {
            "day_type": r["day_type"],
            "period": r["period"],
            "hours": None if pd.isna(r["hours"]) else float(r["hours"]),
            "total": int(r["total"]),
            "serious": int(r["serious"]),
            "conflict": int(r["conflict"]),
            "per_hour": float(r["total"]) / float(r["hours"]) if not pd.isna(r["hours"]) and r["hours"] > 0 else None,
        }
        for r in periods.to_dict("records")
    ]
    ttc = df.dropna(subset=["ttc"]) if len(df) else df
    groups = {str(k): [float(v) for v in g["ttc"]] for k, g in ttc.groupby("conflict_type")} if len(ttc) else {}
    return StudySummary([*by_type, totals], by_period, groups, len(df))


def period_labels() -> dict[str, str]:
    """Period name → its clock times, for headings ("morning peak 07:00–09:00")."""
    labels = {p.name: f"{p.name} {p.start:%H:%M}–{p.end:%H:%M}" for p in DEFAULT_PERIODS}
    return {**labels, OFF_PEAK: "off-peak (other times)"}


# --- One road user -----------------------------------------------------------------------------


def track_conflicts(*, track: Track) -> QuerySet[Conflict]:
    return (
        Conflict.objects.filter(study_id=track.study_id)
        .filter(Q(first_id=track.track_id) | Q(second_id=track.track_id))
        .order_by("t_min_ttc")
    )
