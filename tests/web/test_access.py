"""Login is required everywhere, and a user of another team gets 404 for everything of ours."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.test import Client

from calibration.services import zone_save
from jobs.runner import run_job
from video_ingest.services import clip_validate
from video_ingest.uploads import clip_create_from_file, upload_start

pytestmark = pytest.mark.django_db


@pytest.fixture
def validated_clip(study, owner, demo_clip: Path):
    clip, job = clip_create_from_file(
        study=study,
        camera=study.site.cameras.get(name="cam1"),
        source=demo_clip,
        original_name="cam1.avi",
        start_offset_s=0.0,
        user=owner,
        move=False,
        enqueue=False,
    )
    run_job(job_id=job.pk, service=clip_validate)
    clip.refresh_from_db()
    return clip, job


@pytest.fixture
def north_urls(validated_clip, owner):
    clip, job = validated_clip
    study, site = clip.study, clip.study.site
    upload = upload_start(study=study, camera=clip.camera, filename="x.avi", size_bytes=10, user=owner)
    zone = zone_save(site=site, name="Crosswalk", kind="crosswalk", polygon=[[0, 0], [3, 0], [3, 2]])
    return {
        "site page": ("get", f"/sites/{site.pk}/"),
        "site plan": ("get", f"/sites/{site.pk}/plan/"),
        "add camera": ("post", f"/sites/{site.pk}/cameras/"),
        "add study": ("post", f"/sites/{site.pk}/studies/"),
        "study page": ("get", f"/studies/{study.pk}/"),
        "clip thumbnail": ("get", f"/clips/{clip.pk}/thumbnail/"),
        "clip file": ("get", f"/clips/{clip.pk}/file/"),
        "clip delete": ("post", f"/clips/{clip.pk}/delete/"),
        "job page": ("get", f"/jobs/{job.pk}/"),
        "job retry": ("post", f"/jobs/{job.pk}/retry/"),
        "job api": ("get", f"/api/jobs/{job.pk}/"),
        "study jobs api": ("get", f"/api/studies/{study.pk}/jobs/"),
        "study clips api": ("get", f"/api/studies/{study.pk}/clips/"),
        "upload start api": ("post", f"/api/studies/{study.pk}/uploads/"),
        "upload api": ("get", f"/api/uploads/{upload.pk}/"),
        "upload complete api": ("post", f"/api/uploads/{upload.pk}/complete"),
        "site file": ("get", f"/sites/{site.pk}/site.json"),
        "plan image upload": ("post", f"/sites/{site.pk}/plan-image/"),
        "study analyse": ("post", f"/studies/{study.pk}/analyse/"),
        "camera workbench": ("get", f"/cameras/{clip.camera_id}/calibrate/"),
        "camera frame": ("get", f"/cameras/{clip.camera_id}/frame.jpg"),
        "camera overlay": ("get", f"/cameras/{clip.camera_id}/overlay.png"),
        "camera intrinsics": ("post", f"/cameras/{clip.camera_id}/intrinsics/"),
        "camera pairs api": ("get", f"/api/cameras/{clip.camera_id}/pairs"),
        "camera pairs save api": ("post", f"/api/cameras/{clip.camera_id}/pairs"),
        "camera rois api": ("post", f"/api/cameras/{clip.camera_id}/rois"),
        "camera zones api": ("get", f"/api/cameras/{clip.camera_id}/zones"),
        "plumb lines api": ("post", f"/api/cameras/{clip.camera_id}/plumb-lines"),
        "plan scale api": ("post", f"/api/sites/{site.pk}/plan-scale"),
        "site zones api": ("post", f"/api/sites/{site.pk}/zones"),
        "zone api": ("delete", f"/api/zones/{zone.pk}/"),
    }


def test_an_outsider_gets_404_for_every_page_api_and_file_of_another_team(north_urls, outsider, south_team) -> None:
    client = Client()
    client.force_login(outsider)
    for name, (method, url) in north_urls.items():
        response = getattr(client, method)(url)
        assert response.status_code == 404, f"{name} ({url}) gave {response.status_code}"


def test_an_outsider_does_not_see_our_site_or_jobs_in_lists(north_urls, outsider, south_team, site) -> None:
    client = Client()
    client.force_login(outsider)
    assert site.name not in client.get("/").content.decode()
    assert "cam1.avi" not in client.get("/jobs/").content.decode()


def test_a_teammate_sees_the_same_site_study_clip_and_job(north_urls, teammate) -> None:
    client = Client()
    client.force_login(teammate)
    for name in [
        "site page",
        "study page",
        "clip thumbnail",
        "clip file",
        "job page",
        "job api",
        "site file",
        "camera workbench",
        "camera frame",
        "camera pairs api",
        "camera zones api",
    ]:
        method, url = north_urls[name]
        assert getattr(client, method)(url).status_code == 200, name


def test_an_anonymous_visitor_is_sent_to_log_in_and_apis_answer_401(north_urls) -> None:
    client = Client()
    for name, (method, url) in north_urls.items():
        response = getattr(client, method)(url)
        if url.startswith("/api/"):
            assert response.status_code == 401, name
            assert "Log in" in response.json()["error"]
        else:
            assert response.status_code == 302, name
            assert response["Location"].startswith("/login/"), name


def test_an_upload_is_private_to_the_person_sending_it(north_urls, teammate) -> None:
    client = Client()
    client.force_login(teammate)
    assert client.get(north_urls["upload api"][1]).status_code == 404
