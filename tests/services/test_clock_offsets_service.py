"""The study's clock offsets from its stored detections: estimate, stored file, page panel, one-click apply."""

from __future__ import annotations

from pathlib import Path

import pytest
from django.core.exceptions import ValidationError
from django.core.files.storage import default_storage

from core.fusion.detections import table_from_records
from core.perception import read_detections
from jobs.models import Job
from jobs.runner import run_job
from tests.offsets_study_factory import FPS, HARNESS_TRUE, offsets_study, scene_files
from video_ingest.clock_offsets import (
    offsets_name,
    offsets_panel,
    study_offsets_apply,
    study_offsets_read,
    study_offsets_refresh,
)
from video_ingest.models import Clip, DetectionsFile
from worker.stages.detect import clip_detect, detection_fingerprint, perception_config
from worker.stages.track import on_study_clock, tracking_inputs

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: generates a scene

WRONG = {"cam1": 0.0, "cam2": 0.89, "cam3": 1.02}  # cam2 typed half a second late


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    return scene_files(tmp_path_factory.mktemp("scene"))


@pytest.fixture
def wrong_study(north_team, files, demo_clip):
    return offsets_study(north_team, files, demo_clip, typed=WRONG)


def _offsets(study) -> dict[str, float]:
    return {c.camera.name: c.start_offset_s for c in Clip.objects.filter(study=study).select_related("camera")}


def test_the_estimate_is_stored_as_the_studys_offsets_file_and_made_again_only_when_its_inputs_change(
    wrong_study,
) -> None:
    assert study_offsets_read(study=wrong_study) is None
    doc = study_offsets_refresh(study=wrong_study)
    assert doc is not None and default_storage.exists(offsets_name(wrong_study))
    assert doc.reference == "cam1"
    cam2 = doc.cameras["cam2"]
    assert cam2.typed_offset_s == pytest.approx(0.89)
    assert cam2.offset_s == pytest.approx(HARNESS_TRUE["cam2"], abs=1 / FPS)
    assert cam2.confidence >= 0.5
    assert study_offsets_read(study=wrong_study) == doc
    assert study_offsets_refresh(study=wrong_study) == doc  # nothing changed: the stored file
    Clip.objects.filter(study=wrong_study, camera__name="cam3").update(start_offset_s=1.5)
    again = study_offsets_refresh(study=wrong_study)
    assert again is not None and again.inputs != doc.inputs
    assert again.cameras["cam3"].typed_offset_s == pytest.approx(1.5)
    assert again.cameras["cam3"].offset_s == pytest.approx(1.02, abs=1 / FPS)  # the truth, whatever was typed


def test_the_panel_warns_of_the_typed_offset_off_by_more_than_a_frame_and_apply_fixes_it(wrong_study) -> None:
    assert offsets_panel(study=wrong_study) is None  # no estimate yet: no panel
    study_offsets_refresh(study=wrong_study)
    panel = offsets_panel(study=wrong_study)
    assert panel is not None
    assert [r.camera for r in panel.warnings] == ["cam2"]
    rows = {r.camera: r for r in panel.rows}
    assert rows["cam1"].reference and not rows["cam1"].disagrees
    assert rows["cam2"].correction_s == pytest.approx(-0.52, abs=1 / FPS)
    assert panel.can_apply
    applied = study_offsets_apply(study=wrong_study)
    assert applied["cam2"].offset_s == pytest.approx(-0.52, abs=1 / FPS)
    assert applied["cam2"].drift_s_per_h == 0.0  # 15 s: no drift fitted, none applied
    assert set(applied) == {"cam2"}  # cam3's estimate is within a frame of its typed offset: left as typed
    assert _offsets(wrong_study)["cam2"] == pytest.approx(HARNESS_TRUE["cam2"], abs=1 / FPS)
    assert _offsets(wrong_study)["cam3"] == WRONG["cam3"]
    assert offsets_panel(study=wrong_study).warnings == []
    after = study_offsets_refresh(study=wrong_study)  # estimated again on the corrected offsets: no warning
    assert after is not None
    assert abs(after.cameras["cam2"].correction_s or 0.0) < 1 / FPS


def test_differences_within_a_frame_are_left_as_typed(north_team, files, demo_clip) -> None:
    # The true offsets typed, each a few milliseconds from its estimate: no warning, nothing to apply.
    right = offsets_study(north_team, files, demo_clip, typed=dict(HARNESS_TRUE), site_name="Right")
    study_offsets_refresh(study=right)
    panel = offsets_panel(study=right)
    assert panel is not None and panel.warnings == [] and not panel.can_apply
    assert any(r.correction_s for r in panel.rows if not r.reference)  # the estimates do differ, by under a frame
    with pytest.raises(ValidationError, match="more than a frame: nothing to apply"):
        study_offsets_apply(study=right)
    assert _offsets(right) == pytest.approx(HARNESS_TRUE)


def test_the_apply_is_refused_while_an_analysis_runs_and_without_an_estimate(
    wrong_study, north_team, files, demo_clip
) -> None:
    study_offsets_refresh(study=wrong_study)
    Job.objects.create(kind=Job.Kind.ANALYZE_STUDY, site=wrong_study.site, study=wrong_study, state=Job.State.RUNNING)
    with pytest.raises(ValidationError, match="analysis of this study is running"):
        study_offsets_apply(study=wrong_study)
    assert _offsets(wrong_study) == pytest.approx(WRONG)
    alone = offsets_study(north_team, files, demo_clip, typed={"cam1": 0.0}, site_name="Alone")
    assert study_offsets_refresh(study=alone) is None  # one camera: nothing to align
    with pytest.raises(ValidationError, match="no estimate"):
        study_offsets_apply(study=alone)


def test_tracking_stamps_the_stored_detections_with_the_clips_offset_of_the_day(wrong_study) -> None:
    clip = Clip.objects.select_related("camera").get(study=wrong_study, camera__name="cam2")
    stored = DetectionsFile.objects.get(clip=clip)
    with stored.file.open("rb"):
        table = table_from_records(read_detections(stored.file.path), camera="cam2")
    assert table.frame_t[0] == pytest.approx(0.39)  # as the file was stamped
    assert on_study_clock(table, clip).frame_t[0] == pytest.approx(0.89)  # as the clip is typed now
    before = tracking_inputs(wrong_study).fingerprint
    Clip.objects.filter(pk=clip.pk).update(start_offset_s=0.37)
    assert tracking_inputs(wrong_study).fingerprint != before  # a new offset: tracking runs again


def test_applying_the_estimate_in_the_page_re_analyses_without_running_the_models(
    wrong_study, client_of, django_capture_on_commit_callbacks
) -> None:
    config = perception_config()
    for clip in Clip.objects.filter(study=wrong_study).select_related("camera", "study"):
        # The stored detections are those the detection stage would make now: it re-uses them while that holds.
        DetectionsFile.objects.filter(clip=clip).update(fingerprint=detection_fingerprint(clip, config))
    study_offsets_refresh(study=wrong_study)
    page = client_of.get(f"/studies/{wrong_study.pk}/").content.decode()
    assert "offsets-warning" in page and "offsets-apply" in page
    with django_capture_on_commit_callbacks(execute=False):
        response = client_of.post(f"/studies/{wrong_study.pk}/offsets/apply/", follow=True)
    text = response.content.decode()
    assert "Offsets applied (cam2 by -5" in text and "analysing again" in text
    assert _offsets(wrong_study)["cam2"] == pytest.approx(HARNESS_TRUE["cam2"], abs=1 / FPS)
    analysis = Job.objects.get(study=wrong_study, kind=Job.Kind.ANALYZE_STUDY)
    detections = list(analysis.children.filter(kind=Job.Kind.DETECT_CLIP))
    assert len(detections) == 3
    for job in detections:
        run_job(job_id=job.pk, service=clip_detect)
        job.refresh_from_db()
        assert job.state == Job.State.SUCCEEDED
        assert job.stage == "Re-used the detections of an identical earlier run"
    assert "offsets-warning" not in client_of.get(f"/studies/{wrong_study.pk}/").content.decode()
