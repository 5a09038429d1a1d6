"""A camera's clock drift from the estimate: "Apply" stores it on the clips; tracking stamps the detections with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.fusion.detections import table_from_records
from core.fusion.stamps import stamp_times
from core.perception import read_detections
from tests.offsets_study_factory import FPS, HARNESS_TRUE, offsets_study, scene_files, with_fitted_drift
from video_ingest.clock_offsets import (
    Applied,
    offsets_panel,
    study_offsets_apply,
    study_offsets_refresh,
)
from video_ingest.models import Clip, DetectionsFile
from worker.stages.detect import detection_fingerprint, perception_config
from worker.stages.track import on_study_clock, tracking_inputs

pytestmark = [pytest.mark.django_db, pytest.mark.slow]  # slow: generates a scene

DRIFT = 2.0  # s/h: over a 10-minute recording, cam2's last frame 333 ms late (five frames at 15 fps)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    return scene_files(tmp_path_factory.mktemp("scene"))


def test_apply_stores_a_confident_drift_and_tracking_stamps_the_detections_with_it(
    north_team, files, demo_clip
) -> None:
    study = offsets_study(north_team, files, demo_clip, typed=dict(HARNESS_TRUE))  # the starts are right
    clip = Clip.objects.select_related("camera", "study").get(study=study, camera__name="cam2")
    Clip.objects.filter(study=study).update(frame_count=int(600 * FPS))  # ten minutes of recording
    with_fitted_drift(study, "cam2", DRIFT)
    row = {r.camera: r for r in offsets_panel(study=study).rows}["cam2"]  # type: ignore[union-attr]
    assert row.drift_disagrees and not row.offset_disagrees
    assert row.drift_over_recording_ms == pytest.approx(1000 * DRIFT / 6, abs=1.0)
    tracking_before = tracking_inputs(study).fingerprint
    detection_before = detection_fingerprint(clip, perception_config())

    assert study_offsets_apply(study=study) == {"cam2": Applied(0.0, DRIFT)}  # the start left as typed
    clip.refresh_from_db()
    assert clip.clock_drift_s_per_h == DRIFT and clip.start_offset_s == HARNESS_TRUE["cam2"]
    others = Clip.objects.filter(study=study).exclude(pk=clip.pk)
    assert set(others.values_list("clock_drift_s_per_h", flat=True)) == {0.0}
    assert tracking_inputs(study).fingerprint != tracking_before  # tracking and the stages after it run again
    assert detection_fingerprint(clip, perception_config()) == detection_before  # the models do not

    stored = DetectionsFile.objects.get(clip=clip)
    table = table_from_records(read_detections(stored.file.path), camera="cam2")
    stamped = on_study_clock(table, clip)
    # The file's own rounding (4 decimals in the harness) is kept: its stamps move along a line.
    np.testing.assert_allclose(stamped.frame_t, stamp_times(table.frame_number, 0.37, FPS, DRIFT), atol=1e-4)
    late = stamped.frame_t - on_study_clock(table, Clip(start_offset_s=0.37, fps=FPS)).frame_t
    assert late[-1] == pytest.approx(DRIFT * table.frame_number[-1] / FPS / 3600, abs=1e-6)

    again = study_offsets_refresh(study=study)  # estimated anew on the drifting stamps: nothing left to apply
    assert again is not None and again.cameras["cam2"].typed_drift_s_per_h == DRIFT
    assert again.cameras["cam2"].drift_s_per_h == DRIFT
    assert offsets_panel(study=study).warnings == []  # type: ignore[union-attr]


def test_a_drift_that_moves_the_last_frame_by_less_than_a_frame_is_left_as_typed(north_team, files, demo_clip) -> None:
    study = offsets_study(north_team, files, demo_clip, typed=dict(HARNESS_TRUE), site_name="Short")
    # 15 s of recording: 2 s/h moves the last frame 8 ms, well within a frame (67 ms)
    with_fitted_drift(study, "cam2", DRIFT)
    panel = offsets_panel(study=study)
    assert panel is not None and not panel.can_apply
    assert {r.camera: r.drift_s_per_h for r in panel.rows}["cam2"] == DRIFT  # shown, not applied
