"""Pages and the upload API through Django's test client (the browser tests cover the JS)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from django.test import Client

from calibration.models import Site
from jobs.models import Job
from video_ingest.models import Clip, Study
from video_ingest.uploads import content_fingerprint

pytestmark = pytest.mark.django_db


def test_creating_a_site_with_cameras_leads_to_its_page(client_of) -> None:
    response = client_of.post("/", {"name": "Elm & Oak", "cameras": "NW pole, SE pole, Fisheye"})
    site = Site.objects.get(name="Elm & Oak")
    assert response.status_code == 302
    assert response["Location"] == f"/sites/{site.pk}/"
    assert sorted(site.cameras.values_list("name", flat=True)) == ["Fisheye", "NW pole", "SE pole"]
    assert "NW pole" in client_of.get(response["Location"]).content.decode()


def test_a_duplicate_site_name_is_shown_as_a_form_error(client_of, site) -> None:
    response = client_of.post("/", {"name": site.name})
    assert response.status_code == 200
    assert "already has a site called" in response.content.decode()


def test_a_plan_image_that_is_not_a_picture_is_refused(client_of) -> None:
    from django.core.files.uploadedfile import SimpleUploadedFile

    fake = SimpleUploadedFile("plan.png", b"not a png at all")
    response = client_of.post("/", {"name": "Plan test", "plan_image": fake})
    assert "not a picture" in response.content.decode()
    assert not Site.objects.filter(name="Plan test").exists()


def test_a_user_without_a_team_is_told_to_ask_for_one(outsider) -> None:
    client = Client()
    client.force_login(outsider)
    response = client.post("/", {"name": "Lonely"})
    assert "not in a team" in response.content.decode()


def test_adding_a_camera_and_a_study_from_the_site_page(client_of, site) -> None:
    assert client_of.post(f"/sites/{site.pk}/cameras/", {"name": "cam4", "lens": "fisheye"}).status_code == 302
    assert site.cameras.get(name="cam4").lens == "fisheye"
    response = client_of.post(
        f"/sites/{site.pk}/studies/", {"name": "Saturday", "recorded_on": "2026-03-14", "start_time": "10:00"}
    )
    study = Study.objects.get(name="Saturday")
    assert response["Location"] == f"/studies/{study.pk}/"
    page = client_of.get(response["Location"]).content.decode()
    assert "Upload clips" in page
    assert "cam4" in page


def test_a_study_without_a_date_is_refused_with_the_form_shown_again(client_of, site) -> None:
    response = client_of.post(f"/sites/{site.pk}/studies/", {"name": "No date"})
    assert response.status_code == 400
    assert "This field is required" in response.content.decode()


def _put_chunk(client: Client, upload_id: str, data: bytes, offset: int, size: int) -> object:
    chunk = data[offset : offset + size]
    return client.generic(
        "PUT",
        f"/api/uploads/{upload_id}/chunk?offset={offset}",
        chunk,
        content_type="application/octet-stream",
        HTTP_X_CHUNK_SHA256=hashlib.sha256(chunk).hexdigest(),
    )


def test_an_upload_over_http_survives_a_dropped_connection_and_resumes(client_of, study, demo_clip: Path) -> None:
    data = demo_clip.read_bytes()
    camera = study.site.cameras.get(name="cam2")
    fingerprint = content_fingerprint(data)  # a resume must be of the same file (issue 16, item 6)
    start = {
        "camera_id": camera.pk,
        "filename": "cam2.avi",
        "size": len(data),
        "start_offset_s": 1.5,
        "fingerprint": fingerprint,
    }
    state = client_of.post(f"/api/studies/{study.pk}/uploads/", start, content_type="application/json").json()
    chunk = state["chunk_bytes"]
    assert _put_chunk(client_of, state["id"], data, 0, chunk).status_code == 200
    # The connection drops in the middle of the second chunk: only part of it arrives.
    partial = client_of.generic(
        "PUT",
        f"/api/uploads/{state['id']}/chunk?offset={chunk}",
        data[chunk : chunk + 1000],
        content_type="application/octet-stream",
        HTTP_X_CHUNK_SHA256=hashlib.sha256(data[chunk : 2 * chunk]).hexdigest(),
    )
    assert partial.status_code == 400
    assert partial.json()["received_bytes"] == chunk
    # The page reloads and asks to start the same file: the server says where to go on.
    resumed = client_of.post(f"/api/studies/{study.pk}/uploads/", start, content_type="application/json").json()
    assert resumed["id"] == state["id"]
    assert resumed["received_bytes"] == chunk
    offset = chunk
    while offset < len(data):
        response = _put_chunk(client_of, state["id"], data, offset, chunk)
        assert response.status_code == 200, response.content
        offset = response.json()["received_bytes"]
    done = client_of.post(f"/api/uploads/{state['id']}/complete").json()
    clip = Clip.objects.get(pk=done["clip_id"])
    assert Path(clip.file.path).read_bytes() == data
    assert clip.camera == camera
    assert clip.start_offset_s == 1.5
    assert Job.objects.get(pk=done["job_id"]).state == Job.State.QUEUED


def test_a_chunk_at_the_wrong_offset_answers_409_with_the_right_one(client_of, study) -> None:
    camera = study.site.cameras.get(name="cam1")
    start = {"camera_id": camera.pk, "filename": "a.avi", "size": 1000}
    state = client_of.post(f"/api/studies/{study.pk}/uploads/", start, content_type="application/json").json()
    response = _put_chunk(client_of, state["id"], b"a" * 1000, 500, 500)
    assert response.status_code == 409
    assert response.json()["received_bytes"] == 0


def test_starting_an_upload_for_a_camera_of_another_site_is_refused(client_of, study, south_team) -> None:
    from calibration.services import site_create

    far = site_create(team=south_team, name="Far", camera_names=["far"]).cameras.get()
    start = {"camera_id": far.pk, "filename": "a.avi", "size": 1000}
    response = client_of.post(f"/api/studies/{study.pk}/uploads/", start, content_type="application/json")
    assert response.status_code == 400
    assert "Choose one of this site's cameras" in response.json()["error"]


def test_a_failed_job_can_be_retried_from_its_page(
    client_of, study, demo_clip: Path, django_capture_on_commit_callbacks
) -> None:
    from video_ingest.uploads import clip_create_from_file

    _clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=None,
        move=False,
        enqueue=False,
    )
    Job.objects.filter(pk=job.pk).update(state=Job.State.FAILED, error="The worker hit an internal error")
    page = client_of.get(f"/jobs/{job.pk}/").content.decode()
    assert "internal error" in page
    assert "Retry" in page
    with django_capture_on_commit_callbacks(execute=False) as callbacks:
        response = client_of.post(f"/jobs/{job.pk}/retry/")
    assert response.status_code == 302
    job.refresh_from_db()
    assert (job.state, job.error) == (Job.State.QUEUED, "")
    assert len(callbacks) == 1, "the retry sends the task once the transaction commits"


def test_a_succeeded_job_cannot_be_retried(client_of, study, demo_clip: Path) -> None:
    from video_ingest.uploads import clip_create_from_file

    _clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=None,
        move=False,
        enqueue=False,
    )
    Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED)
    response = client_of.post(f"/api/jobs/{job.pk}/retry/")
    assert response.status_code == 409
    assert "only failed or stalled" in response.json()["error"]


def test_retry_returns_to_the_page_it_came_from_but_never_to_another_site(client_of, study, demo_clip: Path) -> None:
    from video_ingest.uploads import clip_create_from_file

    _clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=None,
        move=False,
        enqueue=False,
    )
    Job.objects.filter(pk=job.pk).update(state=Job.State.FAILED)
    response = client_of.post(f"/jobs/{job.pk}/retry/", {"next": f"/studies/{study.pk}/"})
    assert response["Location"] == f"/studies/{study.pk}/"
    Job.objects.filter(pk=job.pk).update(state=Job.State.FAILED)
    response = client_of.post(f"/jobs/{job.pk}/retry/", {"next": "https://evil.example/"})
    assert response["Location"] == f"/jobs/{job.pk}/"


def test_a_downloaded_site_file_imports_as_a_new_site(client_of, site) -> None:
    from django.core.files.uploadedfile import SimpleUploadedFile

    download = client_of.get(f"/sites/{site.pk}/site.json")
    assert download["Content-Disposition"].startswith("attachment;")
    upload = SimpleUploadedFile("site.json", download.content, content_type="application/json")
    response = client_of.post("/sites/import/", {"site_file": upload, "name": "Copy of Main"}, follow=True)
    copy = Site.objects.get(name="Copy of Main")
    assert sorted(copy.cameras.values_list("name", flat=True)) == ["cam1", "cam2", "cam3"]
    assert "Imported Copy of Main with 3 cameras" in response.content.decode()


def test_a_bad_site_file_shows_its_problems_and_imports_nothing(client_of) -> None:
    from django.core.files.uploadedfile import SimpleUploadedFile

    bad = b'{"name": "Bad", "cameras": [{"name": "c", "K": [[1, 2], [3, 4]]}]}'
    response = client_of.post("/sites/import/", {"site_file": SimpleUploadedFile("s.json", bad)}, follow=True)
    page = response.content.decode()
    assert "cameras[0] (c).K: must be a 3×3 matrix" in page
    assert "Nothing was imported" in page
    assert not Site.objects.filter(name="Bad").exists()
    response = client_of.post("/sites/import/", {"site_file": SimpleUploadedFile("s.json", b"{not json")}, follow=True)
    assert "not valid JSON" in response.content.decode()
