"""The conflict page's evidence section and the evidence files, through Django's test client."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.test import Client

from conflicts.models import Conflict, ConflictEvidence
from jobs.models import Job
from tests.evidence_factory import evidence_inputs, run_evidence
from tests.results_factory import CID

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: renders and encodes evidence video


@pytest.fixture
def rendered(study, demo_clip: Path) -> ConflictEvidence:
    evidence_inputs(study, demo_clip)
    assert run_evidence(study).state == Job.State.SUCCEEDED
    return ConflictEvidence.objects.get(study=study, camera="cam1")


def _client(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def test_the_conflict_page_shows_a_player_per_camera_with_its_download(owner, rendered) -> None:
    conflict = Conflict.objects.get(study=rendered.study, conflict_id=CID[1])
    html = _client(owner).get(f"/conflicts/{conflict.pk}/").content.decode()
    assert html.count('class="evidence-video"') == 2
    assert f'src="/evidence/{rendered.pk}/video.webm"' in html
    assert 'id="evidence-controls" data-window="3.000" data-fps="10"' in html
    assert "evidence-render" not in html, "nothing left to render"


def test_the_evidence_file_serves_whole_and_in_byte_ranges(owner, rendered) -> None:
    client, url = _client(owner), f"/evidence/{rendered.pk}/video.webm"
    data = Path(rendered.video.path).read_bytes()
    whole = client.get(url)
    assert whole.status_code == 200
    assert whole["Content-Type"] == "video/webm"
    assert whole["Accept-Ranges"] == "bytes"
    assert b"".join(whole.streaming_content) == data
    part = client.get(url, headers={"Range": "bytes=100-199"})
    assert part.status_code == 206
    assert part["Content-Range"] == f"bytes 100-199/{len(data)}"
    assert b"".join(part.streaming_content) == data[100:200]
    tail = client.get(url, headers={"Range": "bytes=-50"})
    assert b"".join(tail.streaming_content) == data[-50:]
    open_ended = client.get(url, headers={"Range": f"bytes={len(data) - 10}-"})
    assert b"".join(open_ended.streaming_content) == data[-10:]
    beyond = client.get(url, headers={"Range": f"bytes={len(data)}-"})
    assert beyond.status_code == 416
    assert beyond["Content-Range"] == f"bytes */{len(data)}"


def test_outsiders_get_404_for_evidence_files_and_render_requests(outsider, south_team, rendered) -> None:
    conflict = Conflict.objects.get(study=rendered.study, conflict_id=CID[1])
    client = _client(outsider)
    assert client.get(f"/evidence/{rendered.pk}/video.webm").status_code == 404
    assert client.post(f"/conflicts/{conflict.pk}/evidence/").status_code == 404
    assert not Job.objects.filter(kind=Job.Kind.EVIDENCE_STUDY, conflict_key=CID[1]).exclude(conflict_key="").exists()
    anonymous = Client().get(f"/evidence/{rendered.pk}/video.webm")
    assert anonymous.status_code == 302
    assert anonymous["Location"].startswith("/login/")


def test_a_render_request_queues_one_job_and_the_page_shows_its_progress(owner, study, demo_clip: Path) -> None:
    evidence_inputs(study, demo_clip)
    conflict = Conflict.objects.get(study=study, conflict_id=CID[1])
    client = _client(owner)
    html = client.get(f"/conflicts/{conflict.pk}/").content.decode()
    assert 'id="evidence-render"' in html
    assert html.count("Not rendered yet.") == 2
    response = client.post(f"/conflicts/{conflict.pk}/evidence/")
    assert response.status_code == 302
    assert response["Location"] == f"/conflicts/{conflict.pk}/#evidence"
    client.post(f"/conflicts/{conflict.pk}/evidence/")
    job = Job.objects.get(kind=Job.Kind.EVIDENCE_STUDY, conflict_key=CID[1])
    html = client.get(f"/conflicts/{conflict.pk}/").content.decode()
    assert f'data-job-id="{job.pk}"' in html
    assert 'id="evidence-render"' not in html
