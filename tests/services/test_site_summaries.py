"""Each study's counts stored in the database when its results are written (issue 18, item 5): the real measures
stage stores the summary with its files, a re-analysis replaces it, a failed swap leaves the old one, a stale or
missing one is built from the counts file once, and the tables read back per study (the counts as the file
has them, the conflicts grouped in the review scope, a review seen at once)."""

from __future__ import annotations

import datetime as dt

import pandas as pd
import pytest
from django.core.files.base import ContentFile

from config.storage import delete_stored
from conflicts import results_files
from conflicts import selectors as sel
from conflicts.models import Conflict, StudyCountRow, StudyCountSummary, StudyResults
from conflicts.results_files import results_files_swap, study_counts
from conflicts.site_count_tables import end_to_end, site_page
from conflicts.site_summaries import NO_COUNTS, conflict_groups, site_study_tables, summary_store
from core.measures.counts import COUNT_COLUMNS
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.counts_factory import analyse_demo_like
from tests.site_counts_factory import HALF_B, HOUR_A, counted_study, counts_of, counts_text, two_studies
from worker.stages.measures import study_conflicts

pytestmark = pytest.mark.django_db


def _stored_table(study) -> pd.DataFrame:
    rows = StudyCountRow.objects.filter(summary__study=study).order_by("id")
    values = rows.values_list("interval_start", "interval_s", "approach", "movement", "road_user_class", "count")
    return pd.DataFrame(list(values), columns=list(COUNT_COLUMNS))


def _file_table(study) -> pd.DataFrame:
    study.results.refresh_from_db()
    return study_counts(results=study.results, start=sel.study_start(study))


def test_the_measures_stage_stores_the_counts_summary_with_its_files(study) -> None:
    job = analyse_demo_like(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    summary = StudyCountSummary.objects.get(study=study)
    results = StudyResults.objects.get(study=study)
    assert summary.counts_file == results.counts_csv.name
    file_table = _file_table(study)
    assert len(file_table) > 0 and file_table["count"].sum() > 0
    pd.testing.assert_frame_equal(_stored_table(study), file_table, check_dtype=False)
    assert summary.observed_s == pytest.approx(file_table.drop_duplicates("interval_start")["interval_s"].sum())
    assert summary.interval_s == 900.0

    # Analysed again (its conflicts recomputed): the summary is replaced, not added to, and names the new file.
    StudyResults.objects.filter(study=study).update(conflicts_fingerprint="")
    again = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=study.site, study=study, subject="again")
    run_job(job_id=again.pk, service=study_conflicts)
    results.refresh_from_db()
    assert StudyCountSummary.objects.filter(study=study).count() == 1
    assert StudyCountSummary.objects.get(study=study).counts_file == results.counts_csv.name
    assert StudyCountRow.objects.filter(summary__study=study).count() == len(file_table)


def test_a_swap_that_fails_leaves_the_old_summary(site, owner) -> None:
    study = counted_study(site, owner, "A", dt.date(2026, 3, 10), HOUR_A, (0.0, 3600.0))
    old = StudyCountSummary.objects.get(study=study)
    results = StudyResults.objects.get(study=study)
    other = counts_of(HALF_B, (0.0, 1800.0))
    with (
        pytest.raises(RuntimeError),
        results_files_swap(results=results, files={"counts_csv": ("counts.csv", counts_text(other, study))}),
    ):
        summary_store(study=study, counts=other, counts_file=results.counts_csv.name)
        raise RuntimeError("the conflicts could not be stored")
    kept = StudyCountSummary.objects.get(study=study)
    assert (kept.pk, kept.counts_file, kept.observed_s) == (old.pk, old.counts_file, 3600.0)
    assert StudyCountRow.objects.filter(summary=kept).count() == 8


def test_a_missing_or_stale_summary_is_built_from_the_counts_file_once(site, owner) -> None:
    study = counted_study(site, owner, "A", dt.date(2026, 3, 10), HOUR_A, (0.0, 3600.0), summary=False)
    [tables] = site_study_tables(site=site)
    assert tables.problem == "" and tables.observed_s == 3600.0 and tables.counts["count"].sum() == 50
    summary = StudyCountSummary.objects.get(study=study)
    # Another counts file since (results written by something that did not store a summary): built again.
    results = StudyResults.objects.get(study=study)
    results.counts_csv.save("counts.csv", ContentFile(counts_text(counts_of(HALF_B, (0.0, 1800.0)), study)))
    [tables] = site_study_tables(site=site)
    rebuilt = StudyCountSummary.objects.get(study=study)
    assert rebuilt.counts_file == results.counts_csv.name != summary.counts_file
    assert tables.observed_s == 1800.0 and tables.counts["count"].sum() == 30
    # From then on the file is not read.
    delete_stored(results.counts_csv.name)
    results_files._MEMO.clear()
    [again] = site_study_tables(site=site)
    pd.testing.assert_frame_equal(again.counts, tables.counts)


def test_a_study_without_counts_has_its_problem_and_no_summary(site, owner, study) -> None:
    old = counted_study(site, owner, "Old", dt.date(2026, 3, 1), HOUR_A, (0.0, 3600.0), summary=False)
    StudyResults.objects.filter(study=old).update(counts_csv="")
    tables = site_study_tables(site=site)
    assert [(t.study.name, t.counts, t.problem) for t in tables] == [("Old", None, NO_COUNTS)]  # study: no results
    assert not StudyCountSummary.objects.exists()
    assert site_study_tables(site=site.__class__.objects.create(team=site.team, name="Empty")) == []


def test_the_conflicts_are_grouped_in_the_review_scope_and_follow_a_review_at_once(site, owner) -> None:
    a, b = two_studies(site, owner)
    for scope in sel.SCOPES:
        groups = conflict_groups(study_ids=[a.pk, b.pk], scope=scope)
        for study in (a, b):
            assert (
                groups[groups["study_id"] == study.pk]["n"].sum()
                == sel.conflicts_in_scope(study=study, scope=scope).count()
            )
    groups = conflict_groups(study_ids=[a.pk], scope="all")
    # A's two pedestrian conflicts in its first quarter are two groups (their movement names differ), its
    # rear-end is in the second quarter; the needs-a-look flag is in none.
    assert sorted(zip(groups["interval_start"], groups["conflict_type"], groups["n"], strict=True)) == [
        (0.0, "pedestrian", 1), (0.0, "pedestrian", 1), (900.0, "rear_end", 1),
    ]  # fmt: skip
    Conflict.objects.filter(study=a, conflict_type="rear_end").update(conflict_type="crossing")  # a retype
    [tables_a, _] = site_study_tables(site=site)
    assert "crossing" in set(tables_a.conflicts["conflict_type"])


def test_the_studies_are_laid_end_to_end_on_one_clock(site, owner) -> None:
    two_studies(site, owner)
    tables = site_study_tables(site=site)
    counts, conflicts, stride = end_to_end(tables)
    # A has four quarters and B two: no interval of B falls on one of A's.
    assert stride % 900 == 0 and stride > 3600
    starts = sorted(set(counts["interval_start"]))
    assert starts == [0.0, 900.0, 1800.0, 2700.0, stride, stride + 900.0]
    assert counts["count"].sum() == 50 + 30
    assert sorted(conflicts["t_min_ttc"]) == [0.0, 0.0, 900.0, stride]


def test_the_site_page_of_no_study_is_empty() -> None:
    page = site_page([], crosswalks=[])
    assert (page.counted, page.entering, page.observed, page.exposure, page.studies) == (0, 0, "none", None, ())
