"""The safety-measures stage keeps each study's pedestrian crossings (a StudyCrossings row) and activity summary
(an .npz results file), so the pages only read them; an unchanged re-run fills in what an older analysis lacks."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from django.core.files.storage import default_storage

from conflicts.activity_files import activity_kept, activity_name, compute_study_activity, study_activity
from conflicts.crossing_services import load_study_crossings, site_crossing_table
from conflicts.models import StudyCrossings, StudyResults
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.crossings_factory import crossing_study
from worker.stages.measures import study_conflicts

pytestmark = pytest.mark.django_db


def _run(study) -> Job:
    job = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=study.site, study=study, subject=f"{study}: conflicts")
    run_job(job_id=job.pk, service=study_conflicts)
    job.refresh_from_db()
    return job


def test_the_stage_keeps_the_crossings_and_the_activity_summary_the_pages_would_build(study) -> None:
    crossing_study(study)
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    assert "not kept" not in job.stage
    results = StudyResults.objects.get(study=study)
    kept = StudyCrossings.objects.get(study=study)
    assert kept.trajectories_file == results.trajectories.name
    assert len(kept.rows) == 8  # the factory's tracks 1-8 cross; 9 walks along the sidewalk
    assert activity_kept(results=results)
    assert default_storage.exists(activity_name(results))
    # A page now only reads them: nothing is built on the way.
    table, built = load_study_crossings(study=study)
    assert not built and table is not None
    assert site_crossing_table(site=study.site).computed_now == []
    # ... and they are what the page's own build from the stored trajectories gives.
    kept_table = table.copy()
    StudyCrossings.objects.filter(study=study).delete()
    rebuilt, built = load_study_crossings(study=study)
    assert built and rebuilt is not None
    pd.testing.assert_frame_equal(kept_table, rebuilt, check_dtype=False, atol=1e-3)
    stored = study_activity(results=results)
    fresh = compute_study_activity(results)
    assert stored is not None and fresh is not None
    assert stored.studies == fresh.studies == 1 and stored.seconds == pytest.approx(fresh.seconds)
    np.testing.assert_allclose(stored.sums, fresh.sums, rtol=1e-6, atol=1e-9)  # dt: the clock tick, or the median step
    assert (stored.ix0, stored.iy0) == (fresh.ix0, fresh.iy0)


def test_an_unchanged_run_fills_in_what_an_older_analysis_did_not_keep(study) -> None:
    crossing_study(study)
    assert _run(study).state == Job.State.SUCCEEDED
    results = StudyResults.objects.get(study=study)
    StudyCrossings.objects.filter(study=study).delete()
    default_storage.delete(activity_name(results))
    assert not activity_kept(results=results)
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    assert job.stage.startswith("Nothing changed since the last run")
    results.refresh_from_db()
    assert activity_kept(results=results)
    assert len(StudyCrossings.objects.get(study=study).rows) == 8
    assert load_study_crossings(study=study)[1] is False


def test_a_study_analysed_before_the_stage_kept_them_is_built_on_the_page_and_says_so(study) -> None:
    crossing_study(study)  # stored as an older analysis: trajectories only
    results = StudyResults.objects.get(study=study)
    assert not activity_kept(results=results)
    everything = site_crossing_table(site=study.site)
    assert everything.computed_now == [study.name]
    assert site_crossing_table(site=study.site).computed_now == []  # kept from then on
