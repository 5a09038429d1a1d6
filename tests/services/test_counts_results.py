"""The measures stage stores the study's counts (counts.csv) with its other results, whole or not at all."""

from __future__ import annotations

import datetime as dt

import pandas as pd
import pytest
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage

from conflicts.models import StudyResults
from conflicts.results_files import results_files_swap, study_counts
from core.measures import ConflictSettings, find_conflicts, read_trajectories, zones_from_site
from core.measures.counts import COUNT_COLUMNS, count_study, read_counts
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.counts_factory import analyse_demo_like
from worker.stages.measures import study_conflicts

pytestmark = pytest.mark.django_db

START = dt.datetime(2026, 3, 10, 7, 30)  # the study fixture's start


def _run(study) -> Job:
    job = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=study.site, study=study, subject=f"{study}: conflicts")
    run_job(job_id=job.pk, service=study_conflicts)
    job.refresh_from_db()
    return job


def test_the_stage_writes_the_counts_of_the_same_trajectories_zones_and_movements(study) -> None:
    job = analyse_demo_like(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    results = StudyResults.objects.get(study=study)
    assert results.counts_csv.name.endswith(".csv")
    with results.counts_csv.open("rb") as handle:
        stored = read_counts(handle)
    assert list(stored.columns) == list(COUNT_COLUMNS)
    # design.md's layout with the study's start time: ISO local interval starts from 07:30.
    assert set(stored["interval_start"]) == {"2026-03-10T07:30:00"}
    # The same counts as the core function gives on the same inputs (the analysis's zones and movements).
    with results.trajectories.open("rb") as handle:
        trajectories = read_trajectories(handle)
    zones = zones_from_site(
        {"zones": [{"name": z.name, "kind": z.kind, "polygon": z.polygon} for z in study.site.zones.all()]}
    )
    table = find_conflicts(trajectories, settings=ConflictSettings(), zones=zones)
    expected = count_study(trajectories, zones, table.movements).table
    assert stored["count"].tolist() == expected["count"].tolist()
    assert stored["movement"].tolist() == expected["movement"].tolist()
    movements = set(zip(stored["approach"], stored["movement"], strict=True))
    assert {("EB", "through"), ("WB", "through"), ("SB", "through"), ("NB", "through")} <= movements
    assert any(m.startswith("crosswalk:Crosswalk ") for m in stored["movement"])
    # Read back for the pages: the interval starts in seconds on the study clock again.
    back = study_counts(results=results, start=START)
    assert back is not None
    assert back["interval_start"].tolist() == expected["interval_start"].tolist() == [0.0] * len(expected)
    assert back["count"].sum() == expected["count"].sum() > 50


def test_an_analysis_stored_before_the_counts_is_run_again_not_kept(study) -> None:
    assert analyse_demo_like(study).state == Job.State.SUCCEEDED
    results = StudyResults.objects.get(study=study)
    results.counts_csv.delete(save=True)  # what an analysis of the version before the counts left
    assert study_counts(results=results, start=START) is None
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    assert "Nothing changed" not in job.stage
    results.refresh_from_db()
    assert study_counts(results=results, start=START)["count"].sum() > 50
    assert "Nothing changed" in _run(study).stage  # with its counts it is kept


def test_a_failed_swap_leaves_the_old_files_and_row_and_deletes_the_new_ones(study) -> None:
    results = StudyResults.objects.create(study=study)
    results.counts_csv.save("counts.csv", ContentFile(b"old counts"), save=False)
    results.summary_csv.save("summary.csv", ContentFile(b"old summary"), save=True)
    before = (results.counts_csv.name, results.summary_csv.name)
    files_seen: list[str] = []
    with (
        pytest.raises(RuntimeError),
        results_files_swap(
            results=results, files={"counts_csv": ("counts.csv", "new counts"), "summary_csv": ("summary.csv", "new")}
        ),
    ):
        files_seen = [results.counts_csv.name, results.summary_csv.name]
        raise RuntimeError("the conflict rows could not be stored")
    assert len(set(files_seen) - set(before)) == 2, "the new files were written under names of their own"
    assert not any(default_storage.exists(name) for name in files_seen)
    assert (results.counts_csv.name, results.summary_csv.name) == before
    results.refresh_from_db()
    assert (results.counts_csv.name, results.summary_csv.name) == before
    assert results.counts_csv.read() == b"old counts"


def test_a_swap_points_the_row_at_every_new_file_in_one_save(study) -> None:
    results = StudyResults.objects.create(study=study)
    results.counts_csv.save("counts.csv", ContentFile(b"old"), save=True)
    with results_files_swap(results=results, files={"counts_csv": ("counts.csv", "a,b\n1,2\n")}):
        results.conflicts_fingerprint = "new"
    results.refresh_from_db()
    assert results.conflicts_fingerprint == "new"
    assert pd.read_csv(results.counts_csv.open("rb")).to_dict("list") == {"a": [1], "b": [2]}
