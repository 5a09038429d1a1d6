"""Activity summaries as results files (one per study, kept) and a site's map as their sum, against the DB."""

from __future__ import annotations

import numpy as np
import pytest
from django.core.files.storage import default_storage

from conflicts.activity_files import activity_name, compute_study_activity, site_activity, study_activity
from conflicts.models import StudyResults
from tests.attention_factory import build_attention_results
from tests.results_factory import analysed_study, trajectories_frame

pytestmark = pytest.mark.django_db

#: Two pedestrians of a second study: one waits 20 s at (5, 5), one walks east.
WAITING = [("1", "person", 0.0, 20.0, 5.0, 5.0, 0.0, 0.0), ("2", "person", 0.0, 10.0, -5.0, 0.0, 1.5, 0.0)]


def test_a_studys_summary_is_stored_once_and_read_back(study) -> None:
    results = build_attention_results(study)
    name = activity_name(results)
    assert not default_storage.exists(name)
    first = study_activity(results=results)
    assert first is not None and default_storage.exists(name)
    # Pedestrians 1 (14 s) and 5 (10 s) at 10 Hz: 24.2 person-seconds (a step stands for 0.1 s).
    assert first.sums[0].sum() == pytest.approx(24.2, rel=1e-3)
    again = compute_study_activity(results)
    assert again is not None
    np.testing.assert_allclose(first.sums, again.sums, rtol=1e-5, atol=1e-6)


def test_a_new_analysis_replaces_the_old_summary(study) -> None:
    results = build_attention_results(study)
    old = activity_name(results)
    study_activity(results=results)
    build_attention_results(study, orientation=False)  # a new trajectories file: another key
    results.refresh_from_db()
    assert activity_name(results) != old
    study_activity(results=results)
    assert default_storage.exists(activity_name(results)) and not default_storage.exists(old)


def test_the_sites_map_is_the_sum_of_its_studies(study, site, owner) -> None:
    build_attention_results(study)
    analysed_study(site, owner, "Wednesday", trajectories_frame(WAITING, cameras=False))
    all_results = list(StudyResults.objects.filter(study__site=site))
    parts = [study_activity(results=r) for r in all_results]
    total = site_activity(results=all_results)
    assert total.studies == 2
    assert total.sums[0].sum() == pytest.approx(sum(p.sums[0].sum() for p in parts if p is not None))
    # The waiting pedestrian's 20 s are dwell time at (5, 5).
    assert total.sums[1].sum() == pytest.approx(20.1, rel=1e-3)
    dwell = total.fields()["dwell_per_h"]
    xs, ys = total.centres()
    iy, ix = np.unravel_index(np.argmax(dwell), dwell.shape)
    assert (xs[ix], ys[iy]) == (5.5, 5.5)


def test_no_trajectories_no_summary(study) -> None:
    assert study_activity(results=None) is None
    assert site_activity(results=[]).studies == 0
