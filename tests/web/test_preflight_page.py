"""The study page's Analyse button and its pre-flight list, the job rows' Message column, and the conflict page's
request for missing evidence as JSON, through Django's test client (issue 17, items 4, 7 and 9)."""

from __future__ import annotations

import html as html_lib
from pathlib import Path

import pytest
from django.test import Client

from conflicts.models import Conflict
from jobs.models import Job
from jobs.services import job_create
from tests.evidence_factory import evidence_inputs
from tests.preflight_factory import add_clip, calibrate
from tests.results_factory import CID

pytestmark = pytest.mark.django_db


def _client(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def test_the_analyse_button_is_disabled_with_what_each_camera_lacks_and_a_link_to_fix_it(
    owner, study, demo_clip: Path
) -> None:
    add_clip(study, "cam1", demo_clip)
    add_clip(study, "cam2", demo_clip)
    calibrate(study, "cam1")
    cam2 = study.site.cameras.get(name="cam2")
    client = _client(owner)
    page = html_lib.unescape(client.get(f"/studies/{study.pk}/").content.decode())
    assert '<button type="submit" id="analyse-button" disabled aria-describedby="preflight">Analyse</button>' in page
    assert '<li class="preflight-camera" data-camera="cam2"><strong>cam2</strong>: no ground calibration' in page
    assert f'<a href="/cameras/{cam2.pk}/calibrate/">Calibrate cam2</a>' in page
    assert 'data-camera="cam1"><strong>' not in page, "cam1 is calibrated"
    # Pressed anyway (an old tab): refused with the same words, and no job.
    response = client.post(f"/studies/{study.pk}/analyse/", follow=True)
    assert "cam2: no ground calibration: click at least 4 points" in html_lib.unescape(response.content.decode())
    assert not Job.objects.filter(kind=Job.Kind.ANALYZE_STUDY).exists()
    calibrate(study, "cam2")
    page = client.get(f"/studies/{study.pk}/").content.decode()
    assert '<button type="submit" id="analyse-button">Analyse</button>' in page
    assert 'id="preflight"' not in page


def test_a_study_without_clips_shows_the_button_disabled_with_why(owner, study) -> None:
    page = html_lib.unescape(_client(owner).get(f"/studies/{study.pk}/").content.decode())
    assert 'id="analyse-button" disabled' in page
    assert '<li class="preflight-study">Upload the study\'s clips first.</li>' in page


def test_a_finished_jobs_message_is_in_the_message_column(owner, study) -> None:
    job = job_create(kind=Job.Kind.TRACK_STUDY, site=study.site, study=study, subject="tracking")
    note = "34 road users tracked; no lens calibration for cam2: a nominal lens was assumed (see the workbench)"
    Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED, progress=100, stage=note)
    page = _client(owner).get(f"/jobs/{job.pk}/").content.decode()
    assert f'<td class="job-error muted">{note}</td>' in page
    assert '<span class="job-stage muted"></span>' in page, "the progress column does not say it twice"


@pytest.mark.slow  # builds the analysed study of the results factory
def test_the_conflict_page_asks_for_missing_evidence_as_json_and_hears_it_is_coming(
    owner, outsider, south_team, study, demo_clip: Path
) -> None:
    evidence_inputs(study, demo_clip)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    url = f"/conflicts/{conflict.pk}/evidence/"
    answer = _client(owner).post(url, headers={"Accept": "application/json"})
    assert answer.status_code == 200
    job = Job.objects.get(kind=Job.Kind.EVIDENCE_STUDY, conflict_key=CID[1])
    assert answer.json() == {
        "status": "coming",
        "job_id": job.pk,
        "message": f"Coming: the video evidence is being rendered (job #{job.pk}); it appears here when it is ready.",
    }
    assert _client(owner).post(url, headers={"Accept": "application/json"}).json()["job_id"] == job.pk
    assert _client(outsider).post(url, headers={"Accept": "application/json"}).status_code == 404
