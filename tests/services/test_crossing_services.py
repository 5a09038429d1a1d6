"""A study's pedestrian crossings computed from its trajectories file once, kept in the database, built again
when the analysis or the zones change; a site's over all its studies (conflicts.crossing_services)."""

from __future__ import annotations

import datetime as dt

import pytest

from calibration.services import zone_save
from conflicts.crossing_services import site_crossing_table, study_crossing_table
from conflicts.models import StudyCrossings
from core.behaviour import ALL_COLUMNS, hot_spots
from tests.crossings_factory import crossing_study
from video_ingest.services import study_create

pytestmark = pytest.mark.django_db


def test_a_study_without_results_has_no_crossings(study) -> None:
    assert study_crossing_table(study=study) is None
    assert not StudyCrossings.objects.exists()


def test_the_crossings_are_computed_once_and_kept(study) -> None:
    crossing_study(study)
    table = study_crossing_table(study=study)
    assert list(table.columns) == list(ALL_COLUMNS)
    by_track = table.set_index("track_id")
    assert sorted(by_track.index) == ["1", "2", "3", "4", "5", "6", "7", "8"]
    assert by_track.loc["1", ["kind", "crosswalk", "direction"]].tolist() == ["crosswalk", "Crosswalk West", "NB"]
    assert by_track.loc["3", "direction"] == "SB" and by_track.loc["4", "kind"] == "near"
    assert set(by_track.loc[["5", "6", "7", "8"], "kind"]) == {"away"}
    assert by_track.loc["1", "wait_s"] == pytest.approx(4.0)
    kept = StudyCrossings.objects.get(study=study)
    assert kept.trajectories_file == study.results.trajectories.name and len(kept.rows) == 8
    # The second read is the kept rows, not the file again: a change to them shows.
    kept.rows[0][3] = "away"
    kept.save()
    again = study_crossing_table(study=study)
    assert again.loc[0, "kind"] == "away" and again.loc[0, "track_id"] == table.loc[0, "track_id"]


def test_new_zones_make_the_kept_crossings_stale(study) -> None:
    crossing_study(study)
    study_crossing_table(study=study)
    built = StudyCrossings.objects.get(study=study).zones_digest
    # A crosswalk drawn where people crossed mid-block: those crossings are now on it.
    zone_save(site=study.site, name="Crosswalk Mid", kind="crosswalk",
              polygon=[[-26.5, -7.0], [-23.0, -7.0], [-23.0, 7.0], [-26.5, 7.0]])  # fmt: skip
    table = study_crossing_table(study=study).set_index("track_id")
    assert StudyCrossings.objects.get(study=study).zones_digest != built
    assert table.loc[["5", "6", "7"], "crosswalk"].tolist() == ["Crosswalk Mid"] * 3


def test_the_site_adds_up_its_studies_and_their_hot_spots(study, site, owner) -> None:
    crossing_study(study)
    other = study_create(site=site, name="Wednesday", recorded_on=dt.date(2026, 3, 11), start_time=dt.time(7, 30),
                         created_by=owner)  # fmt: skip
    crossing_study(other, t0=100.0)
    study_create(site=site, name="Not analysed", recorded_on=dt.date(2026, 3, 12), start_time=dt.time(7, 30),
                 created_by=owner)  # fmt: skip
    everything = site_crossing_table(site=site)
    assert [s.name for s in everything.studies] == ["Tuesday AM peak", "Wednesday"]
    assert len(everything.table) == 16 and set(everything.table["study"]) == {study.pk, other.pk}
    spots, _ = hot_spots(everything.table)
    # Mid-block at x = -25 (3 a study), near the West crosswalk and the diagonal (1 a study: 2 in all, under 3).
    assert [(s.count, s.studies) for s in spots] == [(6, 2)]
    assert StudyCrossings.objects.count() == 2
