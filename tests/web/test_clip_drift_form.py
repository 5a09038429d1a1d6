"""A clip's clock drift typed by hand on the study page: checked with a clear error that keeps what was typed and
stores nothing; saved, it re-runs what "Apply" re-runs (tracking onward, the detections re-used)."""

from __future__ import annotations

import html as html_lib
from pathlib import Path

import pytest
from django.core.files.base import ContentFile
from django.test import Client

from jobs.models import Job
from jobs.runner import run_job
from tests.preflight_factory import add_clip, calibrate
from video_ingest.models import Clip, DetectionsFile
from video_ingest.services import study_create
from worker.stages.detect import clip_detect, detection_fingerprint, perception_config
from worker.stages.track import tracking_inputs

pytestmark = pytest.mark.django_db


@pytest.fixture
def detected(study, demo_clip: Path) -> list[Clip]:
    """Two calibrated cameras' clips whose stored detections are those the detection stage would make now."""
    clips = [add_clip(study, name, demo_clip) for name in ("cam1", "cam2")]
    config = perception_config()
    for clip in clips:
        calibrate(study, clip.camera.name)
        clip = Clip.objects.select_related("camera", "study").get(pk=clip.pk)
        stored = DetectionsFile(clip=clip, fingerprint=detection_fingerprint(clip, config), frame_count=1,
                                object_count=0, seconds=0.0)  # fmt: skip
        line = f'{{"camera": "{clip.camera.name}", "frame": 0, "t": 0.0, "objects": []}}\n'
        stored.file.save(f"{clip.camera.name}.jsonl", ContentFile(line.encode()), save=True)
    return clips


def _page(response) -> str:
    return html_lib.unescape(response.content.decode())


@pytest.mark.parametrize(
    ("typed", "error"),
    [
        ("nan", "Give the drift as a number of seconds per hour with a decimal point"),
        ("inf", "Give the drift as a number of seconds per hour with a decimal point"),
        ("1,5", "Give the drift as a number of seconds per hour with a decimal point"),
        ("fast", "Give the drift as a number of seconds per hour with a decimal point"),
        ("61", "A clock drift is within ±60 s/h"),
        ("-1e6", "A clock drift is within ±60 s/h"),
        ("", "Type the clip's clock drift in seconds per hour"),
    ],
)
def test_a_bad_drift_is_refused_with_what_is_wrong_and_what_was_typed_and_nothing_stored(
    client_of: Client, study, detected, typed: str, error: str
) -> None:
    clip = detected[1]
    response = client_of.post(f"/studies/{study.pk}/offsets/drift/", {"clip": clip.pk, "drift_s_per_h": typed})
    assert response.status_code == 400
    page = _page(response)
    assert 'id="drift-errors"' in page and error in page
    assert f'value="{typed}"' in page if typed else 'name="drift_s_per_h"' in page  # what was typed, to correct
    assert f'<option value="{clip.pk}" selected>' in page  # and the clip chosen
    assert set(Clip.objects.filter(study=study).values_list("clock_drift_s_per_h", flat=True)) == {0.0}
    assert not Job.objects.filter(kind=Job.Kind.ANALYZE_STUDY).exists()


def test_a_clip_of_another_study_is_refused(client_of: Client, study, site, owner, detected) -> None:
    other = study_create(site=site, name="Other", recorded_on=study.recorded_on, start_time=study.start_time)
    response = client_of.post(f"/studies/{other.pk}/offsets/drift/", {"clip": detected[0].pk, "drift_s_per_h": "2"})
    assert response.status_code == 400 and "Choose one of this study's clips" in _page(response)
    assert Clip.objects.get(pk=detected[0].pk).clock_drift_s_per_h == 0.0


def test_an_outsider_cannot_type_a_drift(outsider, study, detected) -> None:
    client = Client()
    client.force_login(outsider)
    response = client.post(f"/studies/{study.pk}/offsets/drift/", {"clip": detected[0].pk, "drift_s_per_h": "2"})
    assert response.status_code == 404
    assert Clip.objects.get(pk=detected[0].pk).clock_drift_s_per_h == 0.0


def test_a_typed_drift_is_stored_and_re_analyses_from_tracking_on_as_apply_does(
    client_of: Client, study, detected, django_capture_on_commit_callbacks
) -> None:
    page = _page(client_of.get(f"/studies/{study.pk}/"))
    assert 'id="drift-form"' in page and "No estimate from the data yet" in page
    assert f'<option value="{detected[1].pk}">cam2: cam2.avi (now 0 s/h)</option>' in page
    tracking_before = tracking_inputs(study).fingerprint
    with django_capture_on_commit_callbacks(execute=False):
        response = client_of.post(
            f"/studies/{study.pk}/offsets/drift/", {"clip": detected[1].pk, "drift_s_per_h": " -1.25 "}, follow=True
        )
    text = _page(response)
    assert "Clock drift of cam2: cam2.avi set to -1.250 s/h (was +0.000); analysing again" in text
    assert "the detections are re-used, fusion, tracking and the conflicts run again" in text
    assert Clip.objects.get(pk=detected[1].pk).clock_drift_s_per_h == -1.25
    assert Clip.objects.get(pk=detected[0].pk).clock_drift_s_per_h == 0.0
    assert "(drift -1.250 s/h)" in text  # the clip table shows it beside the offset
    assert tracking_inputs(study).fingerprint != tracking_before  # tracking and what follows run again
    analysis = Job.objects.get(kind=Job.Kind.ANALYZE_STUDY, study=study)
    detections = list(analysis.children.filter(kind=Job.Kind.DETECT_CLIP))
    assert len(detections) == 2
    for job in detections:  # the models do not: the detection fingerprint holds no drift
        run_job(job_id=job.pk, service=clip_detect)
        job.refresh_from_db()
        assert (job.state, job.stage) == (Job.State.SUCCEEDED, "Re-used the detections of an identical earlier run")

    # While that analysis runs, a drift is refused as "Apply" is; the same drift again changes nothing.
    response = client_of.post(
        f"/studies/{study.pk}/offsets/drift/", {"clip": detected[1].pk, "drift_s_per_h": "3"}, follow=True
    )
    assert "An analysis of this study is running; type the drift when it ends." in _page(response)
    assert Clip.objects.get(pk=detected[1].pk).clock_drift_s_per_h == -1.25
    Job.objects.filter(pk=analysis.pk).update(state=Job.State.SUCCEEDED)
    response = client_of.post(
        f"/studies/{study.pk}/offsets/drift/", {"clip": detected[1].pk, "drift_s_per_h": "-1.25"}, follow=True
    )
    assert "cam2: cam2.avi already has a clock drift of -1.250 s/h: nothing changed." in _page(response)
    assert Job.objects.filter(kind=Job.Kind.ANALYZE_STUDY, study=study).count() == 1
