"""The safety-measures stage on a stored trajectories file: rows, files, re-use, re-classification."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from django.core.files.base import ContentFile

from conflicts.models import Conflict, StudyResults
from core.measures import TRACKED_VELOCITY_WINDOW_S, ConflictSettings, find_conflicts, trajectories_from_frame
from jobs.models import Job
from jobs.runner import run_job
from jobs.services import job_create
from tests.unit.measures.scenes import braking_near_miss, queued_car_turned_off_its_lane, straight, ticks
from worker.stages.measures import study_conflicts

pytestmark = pytest.mark.django_db


def _near_miss_csv() -> bytes:
    """A car brakes at 6 m/s² from t = 2 s and stops short of a crossing pedestrian: exact min TTC about 1.1 s,
    and no contact."""
    return braking_near_miss(2.0, 6.0).to_csv(index=False).encode()


@pytest.fixture
def results(study) -> StudyResults:
    results = StudyResults.objects.create(study=study, tracking_fingerprint="tracks-v1")
    results.trajectories.save("trajectories.csv", ContentFile(_near_miss_csv()), save=True)
    return results


def _run(study) -> Job:
    job = job_create(kind=Job.Kind.CONFLICTS_STUDY, site=study.site, study=study, subject=f"{study}: conflicts")
    run_job(job_id=job.pk, service=study_conflicts)
    job.refresh_from_db()
    return job


def test_the_stage_stores_conflicts_and_writes_the_csv_summary_and_curves(study, results) -> None:
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    conflict = Conflict.objects.get(study=study)
    assert conflict.conflict_type == "pedestrian"
    # The stage measures a study's trajectories as tracked ones: each road user at its mean speed over the last
    # 0.3 s (TRACKED_VELOCITY_WINDOW_S). On this exactly braking car that is the speed of up to 0.3 s ago, so
    # the TTC is the core's with that window (serious, 0.9 s), not the exact one (1.1 s, a conflict).
    traj = trajectories_from_frame(braking_near_miss(2.0, 6.0))
    exact = find_conflicts(traj).conflicts["ttc"].iloc[0]
    tracked = find_conflicts(traj, settings=ConflictSettings(recent_velocity_s=TRACKED_VELOCITY_WINDOW_S))
    assert exact == pytest.approx(1.1, abs=0.15) and tracked.conflicts["ttc"].iloc[0] < exact - 0.05
    assert conflict.ttc == pytest.approx(tracked.conflicts["ttc"].iloc[0], abs=1e-6)
    assert conflict.severity == tracked.conflicts["severity"].iloc[0]
    assert conflict.dr == pytest.approx(-6.0)
    results.refresh_from_db()
    csv = pd.read_csv(results.conflicts_csv.path)
    assert list(csv["conflict_id"]) == [conflict.conflict_id]
    curves = json.loads(results.curves.read())["conflicts"][conflict.conflict_id]
    assert len(curves["t"]) == len(curves["ttc"]) == len(curves["first_speed"]) > 10
    assert min(v for v in curves["ttc"] if v is not None) == pytest.approx(conflict.ttc, abs=1e-3)
    assert "pedestrian" in results.summary_csv.read().decode()
    # The two other lists are files of their own (empty here: no camera column, no overlap).
    assert pd.read_csv(results.needs_look_csv.path).empty
    assert pd.read_csv(results.overlaps_csv.path).columns[-1] == "reason"


def test_an_overlap_is_stored_apart_and_counts_in_no_rate(study) -> None:
    t = ticks(0.0, 6.0)
    lead = straight(1, "car", at=(20.0, 0.0), velocity=(5.0, 0.0), t=t, size=(4.5, 1.8))
    follow = straight(2, "car", at=(0.0, 0.0), velocity=(10.0, 0.0), t=t, size=(4.5, 1.8))  # drives into it
    results = StudyResults.objects.create(study=study, tracking_fingerprint="tracks-v1")
    csv = pd.concat([lead, follow], ignore_index=True).to_csv(index=False).encode()
    results.trajectories.save("trajectories.csv", ContentFile(csv), save=True)
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    assert "0 conflicts (0 more need a look, 1 overlaps)" in job.stage
    flag = Conflict.objects.get(study=study)
    assert flag.listing == Conflict.Listing.OVERLAP
    assert "collision or a tracking error" in flag.reason
    results.refresh_from_db()
    assert pd.read_csv(results.conflicts_csv.path).empty
    assert list(pd.read_csv(results.overlaps_csv.path)["conflict_id"]) == [flag.conflict_id]
    assert "0," in results.summary_csv.read().decode().splitlines()[-1]  # the "all" row counts no conflict


def test_the_stage_measures_a_queued_car_turned_off_its_lane_along_the_lane(study) -> None:
    # scenes.queued_car_turned_off_its_lane: the core with the file's headings flags the queued car and the car
    # passing beside it; the stage measures the trajectories as tracked ones (ConflictSettings.for_tracked: the
    # queued car along its lane) and flags nothing.
    frame = queued_car_turned_off_its_lane()
    as_filed = find_conflicts(trajectories_from_frame(frame))
    assert list(zip(as_filed.flags["first_id"], as_filed.flags["second_id"], strict=True)) in ([(4, 5)], [(5, 4)])
    results = StudyResults.objects.create(study=study, tracking_fingerprint="tracks-v1")
    results.trajectories.save("trajectories.csv", ContentFile(frame.to_csv(index=False).encode()), save=True)
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    assert not Conflict.objects.filter(study=study).exists()


def test_an_unchanged_run_keeps_its_conflicts_and_a_new_threshold_reclassifies(study, results) -> None:
    _run(study)
    assert "Nothing changed" in _run(study).stage
    ttc = Conflict.objects.get(study=study).ttc
    study.ttc_conflict_s, study.ttc_serious_s = 0.5, 0.2  # stricter than this near miss
    study.save()
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED
    assert ttc > 0.5
    assert not Conflict.objects.filter(study=study).exists()


def test_a_trajectories_file_with_bad_rows_is_rejected_with_its_lines(study, results) -> None:
    bad = _near_miss_csv().decode().splitlines()
    bad[3] = ",".join("nan" if i == 4 else v for i, v in enumerate(bad[3].split(",")))
    results.trajectories.save("trajectories.csv", ContentFile("\n".join(bad).encode()), save=True)
    job = _run(study)
    assert job.state == Job.State.REJECTED
    assert "line 4" in job.error
    assert not Conflict.objects.filter(study=study).exists()


def test_the_stage_writes_the_movements_it_learned_and_the_overview_draws_them(study, owner, north_team) -> None:
    from django.test import Client

    t = ticks(0.0, 6.0)
    # Four cars in one eastbound lane, 15 m apart: one movement; a pedestrian far away follows none.
    cars = [
        straight(k + 1, "car", at=(-40.0 - 15 * k, 0.0), velocity=(10.0, 0.0), t=t, size=(4.5, 1.8)) for k in range(4)
    ]
    person = straight(9, "person", at=(0.0, 30.0), velocity=(0.0, 1.4), t=t, size=(0.6, 0.6))
    results = StudyResults.objects.create(study=study, tracking_fingerprint="tracks-v1")
    csv = pd.concat([*cars, person], ignore_index=True).to_csv(index=False).encode()
    results.trajectories.save("trajectories.csv", ContentFile(csv), save=True)
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    results.refresh_from_db()
    data = json.loads(results.movements.read())
    assert [m["name"] for m in data["movements"]] == ["EB through"]
    assert data["tracks"] == {"1": "EB through", "2": "EB through", "3": "EB through", "4": "EB through"}
    client = Client()
    client.force_login(owner)
    figure = client.get(f"/studies/{study.pk}/results/overview.json").json()["figure"]
    drawn = [trace["meta"]["name"] for trace in figure["data"] if trace["meta"]["role"] == "movements"]
    assert drawn == ["EB through"]


def test_reviews_survive_re_analysis_a_zone_edit_and_re_run_keeps_each_conflict_its_url_and_decisions(
    study, results, owner, north_team
) -> None:
    """Reviews survive re-analysis: zone edit + re-run → no orphaned decision, old conflict URLs lead to it."""
    from django.test import Client

    from calibration.services import zone_save
    from conflicts.models import ReviewDecision
    from conflicts.services import conflict_review

    assert _run(study).state == Job.State.SUCCEEDED
    before = Conflict.objects.get(study=study)
    assert before.zone == ""
    conflict_review(conflict=before, user=owner, decision="confirm", note="driver brakes late")
    x, y = before.x, before.y
    zone_save(
        site=study.site, name="Crosswalk N", kind="crosswalk", polygon=[[x - 5, y - 5], [x + 5, y - 5], [x, y + 5]]
    )
    job = _run(study)
    assert job.state == Job.State.SUCCEEDED, job.error
    assert "Nothing changed" not in job.stage
    after = Conflict.objects.get(study=study)
    assert (after.pk, after.zone, after.review_status) == (before.pk, "Crosswalk N", "confirmed")
    assert ReviewDecision.objects.get().conflict == after
    assert not ReviewDecision.objects.filter(study=study).unmatched().exists(), "no orphaned decision"
    client = Client()
    client.force_login(owner)
    page = client.get(f"/conflicts/{before.pk}/", follow=True)
    assert page.status_code == 200
    assert page.context["conflict"] == after
    assert "driver brakes late" in page.content.decode()
    assert "no longer match a conflict" not in client.get(f"/studies/{study.pk}/").content.decode()
