"""The study page's footage checks through Django's test client (issue 20 items 2–3): the section, the check
action, and the carry-over action (POST, CSRF, refused for a clip that did not move)."""

from __future__ import annotations

import html as html_lib
from pathlib import Path

import pytest
from django.test import Client

from calibration.models import Camera
from calibration.pairs_services import camera_pairs_update
from jobs.models import Job
from tests.footage_factory import motion, moved, scene_pairs, validated_clip, write_variant
from tests.scene_factory import HEIGHT, WIDTH
from video_ingest.footage import footage_check_clip
from video_ingest.footage_models import ClipCheck

pytestmark = pytest.mark.django_db


def _client(user, **kwargs) -> Client:
    client = Client(**kwargs)
    client.force_login(user)
    return client


def test_the_study_page_shows_the_section_and_the_check_action_queues_the_clips(owner, study, demo_clip) -> None:
    client = _client(owner)
    page = client.get(f"/studies/{study.pk}/").content.decode()
    assert 'id="footage-card"' in page and "Upload the study&#x27;s clips first." in page
    clip = validated_clip(study, demo_clip, user=owner)
    page = client.get(f"/studies/{study.pk}/").content.decode()
    assert "Check the footage" in page and "not checked" in page and "footage-timeline" not in page
    response = client.post(f"/studies/{study.pk}/footage/check/")
    assert response.status_code == 302 and response["Location"] == f"/studies/{study.pk}/#footage-card"
    job = Job.objects.get(study=study, kind=Job.Kind.FOOTAGE_CHECK)
    assert job.state == Job.State.QUEUED and not ClipCheck.objects.exists()
    page = html_lib.unescape(client.get(f"/studies/{study.pk}/").content.decode())
    assert f"Checking (job #{job.pk}, 0%" in page and f'data-job-id="{job.pk}"' in page
    footage_check_clip(clip=clip)
    Job.objects.filter(pk=job.pk).update(state=Job.State.SUCCEEDED)
    page = html_lib.unescape(client.get(f"/studies/{study.pk}/").content.decode())
    assert "Counts and conflicts cover 30 s of 30 s" in page
    assert "as calibrated (shift 0.0" in page
    assert 'id="footage-timeline"' in page and "/static/js/results.js" in page and "Carry over" not in page


def test_the_carry_over_refuses_a_still_clip_needs_csrf_and_carries_a_moved_one(
    owner, study, demo_clip: Path, tmp_path: Path
) -> None:
    first = validated_clip(study, demo_clip, user=owner)
    camera_pairs_update(camera=first.camera, pairs=scene_pairs())
    footage_check_clip(clip=first)
    client = _client(owner)
    response = client.post(f"/clips/{first.pk}/carry-over/", follow=True)
    assert "Only a clip whose whole length shows the camera moved" in response.content.decode()
    assert Camera.objects.filter(site=study.site).count() == 3
    bump = motion((WIDTH, HEIGHT), 3.0, 2.0)
    second = validated_clip(study, write_variant(demo_clip, tmp_path / "bumped.avi", lambda i, f: moved(f, bump)),
                            user=owner)  # fmt: skip
    footage_check_clip(clip=second)
    page = html_lib.unescape(client.get(f"/studies/{study.pk}/").content.decode())
    assert "Moved since its calibration: 3.6 px" in page and "Carry over calibration" in page
    strict = _client(owner, enforce_csrf_checks=True)
    assert strict.post(f"/clips/{second.pk}/carry-over/").status_code == 403
    response = client.post(f"/clips/{second.pk}/carry-over/", follow=True)
    assert "Calibration carried over: cam1 moved (Tuesday AM peak)" in html_lib.unescape(response.content.decode())
    second.refresh_from_db()
    assert second.camera.name == "cam1 moved (Tuesday AM peak)" and len(second.camera.point_pairs) == 8


def test_the_counts_summary_and_conflicts_pages_say_the_time_they_cover_and_use_it(owner, study) -> None:
    from conflicts.footage_marks import conflicts_footage_apply
    from conflicts.models import Conflict
    from tests.counts_factory import analyse_demo_like
    from video_ingest.models import Clip

    assert analyse_demo_like(study, seconds=120.0).state == Job.State.SUCCEEDED
    client = _client(owner)
    before = client.get(f"/studies/{study.pk}/counts/").content.decode()
    assert "footage-coverage-note" not in before, "nothing said before the footage is checked"
    clip = Clip.objects.create(study=study, camera=study.site.cameras.get(name="cam1"), file="clips/x.avi",
                               original_name="cam1.avi", size_bytes=1, status=Clip.Status.VALID, fps=10.0,
                               frame_count=1200, duration_s=120.0)  # fmt: skip
    glare = ["glare (9% of the picture saturated)"]
    windows = [{"start_s": 0.0, "end_s": 60.0, "usable": True, "reasons": []},
               {"start_s": 60.0, "end_s": 120.0, "usable": False, "reasons": glare}]  # fmt: skip
    ClipCheck.objects.create(clip=clip, state=ClipCheck.State.DONE, quality={"windows": windows})
    late = Conflict.objects.filter(study=study, listing=Conflict.Listing.CONFLICT, t_min_ttc__gte=60).count()
    conflicts_footage_apply(study=study)
    sentence = "these counts and conflicts cover 60 s of 2.0 min (excluded: glare 60 s)"
    for page in ("counts", "summary", "conflicts"):
        text = html_lib.unescape(client.get(f"/studies/{study.pk}/{page}/").content.decode())
        assert sentence in text, page
    needs_look = html_lib.unescape(client.get(f"/studies/{study.pk}/conflicts/?listing=needs_look").content.decode())
    assert late > 0 and needs_look.count("footage not usable here: glare") >= late
    counts = html_lib.unescape(client.get(f"/studies/{study.pk}/counts/").content.decode())
    assert "observed 1 min, less than an hour" in counts, "the rates' observed time is the usable minute"
    assert "observed 2 min, less than an hour" in html_lib.unescape(before)
    # The camera found moved at 90 s instead, its picture usable throughout: the pages say so, the same way.
    windows = [{"start_s": 0.0, "end_s": 120.0, "usable": True, "reasons": []}]
    moved_at_90 = {"verdict": "moved_mid_clip", "shift_px": 3.1, "shift_m": 0.4,
                   "segments": [{"first": 0, "moved": False}, {"first": 900, "moved": True}]}  # fmt: skip
    ClipCheck.objects.filter(clip=clip).update(quality={"windows": windows}, motion=moved_at_90)
    conflicts_footage_apply(study=study)
    text = html_lib.unescape(client.get(f"/studies/{study.pk}/counts/").content.decode())
    assert "these counts and conflicts cover 90 s of 2.0 min (excluded: camera moved 30 s)" in text
    study_page = html_lib.unescape(client.get(f"/studies/{study.pk}/").content.decode())
    assert "90–120 s: cam1 camera moved" in study_page
