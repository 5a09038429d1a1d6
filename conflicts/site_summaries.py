"""Each study's counts kept in the database, and a site's studies read back from it (tables per study).

A site accumulates studies (the seed paper analysed 72 hours); its counts page adds them all up. Reading every
study's counts file (or its trajectories) for each page view would grow with the site, so the measures stage
stores each study's counts as rows (:class:`conflicts.models.StudyCountSummary` and its
:class:`~conflicts.models.StudyCountRow` — one per interval × approach × movement × class, as in the counts
file) in the transaction that swaps in the analysis's files (:func:`summary_store`): a half-written result
never leaves a summary of another run.

The conflicts are not copied. Review changes them (a rejection, a new type), and they are rows of the database
already: :func:`site_study_tables` adds them up with one aggregate query per page, grouped by study, counts
interval, type, severity, the road users' classes and movements and the zone, in the page's review scope — so
a review is on the site page at once and there is no copy to go stale.

A summary knows the counts file it was built from (``counts_file``); one that is missing (an analysis made
before the summaries) or whose results have another counts file since is built from that file the first time
a site page needs it (:func:`summaries_ensure`: the backfill is lazy, once per analysis), and from then on
read from the database only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from django.db import IntegrityError, transaction
from django.db.models import Avg, Count, F, FloatField, Q, QuerySet, Value
from django.db.models.functions import Floor

from calibration.models import Site
from conflicts.count_tables import nominal_interval
from conflicts.models import Conflict, StudyCountRow, StudyCountSummary, StudyResults
from conflicts.rates import ReviewProgress
from conflicts.results_files import ResultsFileError, study_counts
from conflicts.selectors import study_start
from core.measures.counts import COUNT_COLUMNS, DEFAULT_INTERVAL_S
from core.measures.exposure import less_excluded, observed_s
from video_ingest.footage_coverage import study_coverages
from video_ingest.models import Study

#: One row per group of a study's conflicts (:attr:`StudyTables.conflicts`): ``interval_start`` (s on the
#: study clock, the start of the 15-minute counts interval of the minimum TTC), the columns the exposure
#: definitions read (``core.measures.exposure.conflict_movements``), ``x``, ``y`` (the group's mean place,
#: plan m) and ``n`` (its conflicts).
CONFLICT_GROUP_COLUMNS = (
    "interval_start", "conflict_type", "severity", "first_class", "second_class", "first_movement",
    "second_movement", "zone", "x", "y", "n",
)  # fmt: skip
_GROUP_BY = CONFLICT_GROUP_COLUMNS[1:8]
#: Why a study with results has no counts on the site page.
NO_COUNTS = "made before the counts: analyse it again to count it"
OTHER_INTERVAL = "counted in {minutes:g}-minute intervals, not the site's {site:g}: analyse it again"


def summary_store(*, study: Study, counts: pd.DataFrame, counts_file: str) -> StudyCountSummary:
    """Store ``counts`` (the counts table, :data:`core.measures.counts.COUNT_COLUMNS`, ``interval_start`` in
    seconds on the study clock) as ``study``'s summary, replacing any it had, built from the counts file named
    ``counts_file`` (``StudyResults.counts_csv.name``). Call it inside the transaction that stores that file."""
    table = counts[list(COUNT_COLUMNS)]
    with transaction.atomic():
        StudyCountSummary.objects.filter(study=study).delete()
        summary = StudyCountSummary.objects.create(
            study=study,
            counts_file=counts_file,
            interval_s=nominal_interval(table) if len(table) else DEFAULT_INTERVAL_S,
            observed_s=observed_s(table),
        )
        rows = [
            StudyCountRow(
                summary=summary,
                interval_start=float(start),
                interval_s=float(seconds),
                approach=str(approach),
                movement=str(movement),
                road_user_class=str(cls),
                count=int(n),
            )
            for start, seconds, approach, movement, cls, n in table.itertuples(index=False, name=None)
        ]
        StudyCountRow.objects.bulk_create(rows, batch_size=2000)
    return summary


def is_current(results: StudyResults | None, summary: StudyCountSummary | None) -> bool:
    """Whether ``summary`` was built from the counts file ``results`` have now."""
    return bool(results and results.counts_csv and summary and summary.counts_file == results.counts_csv.name)


def summaries_ensure(studies: Sequence[Study]) -> dict[int, str]:
    """Build the summary of each of ``studies`` (with ``results`` and ``count_summary`` selected) whose counts
    file has none, or a stale one, from that file; the studies' ``count_summary`` are updated in place.

    Returns:
        study pk → why it has no usable summary (no counts file, a file that cannot be read), for the others.
    """
    problems: dict[int, str] = {}
    for study in studies:
        results = getattr(study, "results", None)
        summary = getattr(study, "count_summary", None)
        if results is None or not results.counts_csv:
            problems[study.pk] = NO_COUNTS
            continue
        if is_current(results, summary):
            continue
        try:
            table = study_counts(results=results, start=study_start(study))
        except ResultsFileError as exc:
            problems[study.pk] = str(exc)
            continue
        if table is None:
            problems[study.pk] = NO_COUNTS
            continue
        try:
            study.count_summary = summary_store(study=study, counts=table, counts_file=results.counts_csv.name)
        except IntegrityError:  # another request built it at the same moment: read theirs
            study.count_summary = StudyCountSummary.objects.get(study=study)
    return problems


@dataclass(frozen=True)
class StudyTables:
    """One study of a site with results, as the database holds it.

    ``counts``: its counts table (:data:`core.measures.counts.COUNT_COLUMNS`, ``interval_start`` in seconds on
    the study clock), None when it has no usable counts (``problem`` says why); ``conflicts``: its conflict list
    in the review scope asked for, grouped (:data:`CONFLICT_GROUP_COLUMNS`); ``observed_s``: seconds observed
    by the counts (0 without); ``interval_s``: their interval length (s).
    """

    study: Study
    counts: pd.DataFrame | None
    conflicts: pd.DataFrame
    observed_s: float
    interval_s: float
    problem: str = ""

    @property
    def n_conflicts(self) -> int:
        return int(self.conflicts["n"].sum())


def conflicts_in_scope(conflicts: QuerySet[Conflict], scope: str) -> QuerySet[Conflict]:
    """The conflict list (never needs a look or overlaps) of ``conflicts`` in a review scope, as
    ``conflicts.selectors.conflicts_in_scope`` says it for one study."""
    conflicts = conflicts.filter(listing=Conflict.Listing.CONFLICT)
    if scope == "confirmed":
        return conflicts.filter(review_status=Conflict.Review.CONFIRMED)
    if scope == "not_rejected":
        return conflicts.exclude(review_status=Conflict.Review.REJECTED)
    return conflicts


def conflict_groups(*, study_ids: Sequence[int], scope: str, interval_s: float = DEFAULT_INTERVAL_S) -> pd.DataFrame:
    """The conflict lists of ``study_ids`` in ``scope``, grouped (one aggregate query): ``study_id`` and
    :data:`CONFLICT_GROUP_COLUMNS`, the conflicts of a group in the interval ``floor(t / interval_s) ·
    interval_s`` of their minimum TTC ``t`` (s)."""
    width = Value(float(interval_s), output_field=FloatField())
    rows = (
        conflicts_in_scope(Conflict.objects.filter(study_id__in=list(study_ids)), scope)
        .order_by()  # no default ordering in the GROUP BY
        .annotate(interval_start=Floor(F("t_min_ttc") / width) * width)
        .values("study_id", "interval_start", *_GROUP_BY)
        .annotate(n=Count("id"), x=Avg("x"), y=Avg("y"))
        .values_list("study_id", *CONFLICT_GROUP_COLUMNS)
    )
    table = pd.DataFrame(list(rows), columns=["study_id", *CONFLICT_GROUP_COLUMNS])
    return table.astype({"study_id": np.int64, "interval_start": float, "x": float, "y": float, "n": np.int64})


def _count_rows(summary_ids: Sequence[int]) -> pd.DataFrame:
    rows = (
        StudyCountRow.objects.filter(summary_id__in=list(summary_ids))
        .values_list("summary_id", "interval_start", "interval_s", "approach", "movement", "road_user_class", "count")
        .order_by("summary_id", "id")
    )  # the file's order (left to unassigned) within a study
    table = pd.DataFrame(list(rows), columns=["summary_id", *COUNT_COLUMNS])
    return table.astype({"summary_id": np.int64, "interval_start": float, "interval_s": float, "count": np.int64})


def site_study_tables(*, site: Site, scope: str = "not_rejected") -> list[StudyTables]:
    """Every study of ``site`` with results, oldest first, with its counts and its conflicts in ``scope``
    (``conflicts.selectors.SCOPES``), read from the stored summaries (built first where missing or stale).

    Queries: the studies, their count rows and their conflicts — three, however many studies the site has
    (plus, once per analysis, the backfill of a missing summary).
    """
    studies = list(
        Study.objects.filter(site=site, results__isnull=False)
        .select_related("results", "count_summary")
        .order_by("recorded_on", "start_time", "name", "pk")
    )
    problems = summaries_ensure(studies)
    for study in studies:
        summary = study.count_summary if study.pk not in problems else None
        if summary is not None and not np.isclose(summary.interval_s, DEFAULT_INTERVAL_S):
            minutes = summary.interval_s / 60
            problems[study.pk] = OTHER_INTERVAL.format(minutes=minutes, site=DEFAULT_INTERVAL_S / 60)
    summaries = {s.count_summary.pk: s.pk for s in studies if s.pk not in problems}
    rows = _count_rows(list(summaries))
    by_study = {pk: part.drop(columns="summary_id") for pk, part in rows.groupby("summary_id")}
    groups = conflict_groups(study_ids=[s.pk for s in studies], scope=scope)
    conflicts = {int(pk): part.drop(columns="study_id") for pk, part in groups.groupby("study_id")}
    empty_counts = pd.DataFrame({c: pd.Series(dtype=float if c.startswith("interval") else object)
                                 for c in COUNT_COLUMNS}).astype({"count": np.int64})  # fmt: skip
    empty_conflicts = groups.drop(columns="study_id").iloc[:0]
    coverages = study_coverages([s.pk for s in studies])
    out = []
    for study in studies:
        of_study = conflicts.get(study.pk, empty_conflicts).reset_index(drop=True)
        if study.pk in problems:
            out.append(StudyTables(study, None, of_study, 0.0, DEFAULT_INTERVAL_S, problems[study.pk]))
            continue
        summary = study.count_summary
        counts = by_study.get(summary.pk, empty_counts).reset_index(drop=True)
        # The footage checks' excluded time counts in no study's hours (conflicts.footage_marks; its conflicts are
        # under needs a look already): the stored summary was made at the analysis, before its footage stage.
        usable = less_excluded(counts, coverages[study.pk].spans)
        observed = float(summary.observed_s) - (observed_s(counts) - observed_s(usable))
        out.append(StudyTables(study, usable, of_study, observed, float(summary.interval_s)))
    return out


def review_progress_of(*, study_ids: Sequence[int]) -> ReviewProgress:
    """How far the review of the conflict lists of ``study_ids`` has got (one aggregate query)."""
    counts = Conflict.objects.filter(study_id__in=list(study_ids), listing=Conflict.Listing.CONFLICT).aggregate(
        total=Count("id"),
        confirmed=Count("id", filter=Q(review_status=Conflict.Review.CONFIRMED)),
        rejected=Count("id", filter=Q(review_status=Conflict.Review.REJECTED)),
    )
    return ReviewProgress(counts["total"], counts["confirmed"], counts["rejected"])
