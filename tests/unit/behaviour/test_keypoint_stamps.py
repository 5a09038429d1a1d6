"""The keypoints the orientation reads are on the study clock the tracks are on, whatever offset the file carries."""

from __future__ import annotations

import numpy as np
import pytest

from core.behaviour.orientation import CameraKeypoints


def _records(offset_s: float, fps: float, frames: range) -> list[dict]:
    person = {"class": "person", "box": [10.0, 10.0, 30.0, 80.0], "keypoints": [[20.0, 40.0, 0.9]] * 17}
    car = {"class": "car", "box": [0.0, 0.0, 50.0, 30.0]}
    return [{"frame": f, "t": round(offset_s + f / fps, 6), "objects": [person, car, person]} for f in frames]


def test_the_file_s_times_are_kept_without_an_offset() -> None:
    cam = CameraKeypoints.from_records("cam2", _records(0.39, 15.0, range(0, 30)))
    assert cam.t.shape == (60,) and cam.keypoints.shape == (60, 17, 3)
    assert cam.t[0] == pytest.approx(0.39) and cam.t[-1] == pytest.approx(0.39 + 29 / 15)


@pytest.mark.parametrize("fps", [15.0, None])
def test_a_corrected_offset_re_stamps_the_keypoints_as_the_tracking_re_stamps_the_detections(fps) -> None:  # type: ignore[no-untyped-def]
    # Detected while the clip was typed 0.39 s; its offset is 0.37 s now (found from the data, applied).
    cam = CameraKeypoints.from_records("cam2", _records(0.39, 15.0, range(3, 33)), offset_s=0.37, fps=fps)
    np.testing.assert_allclose(cam.t[::2], 0.37 + np.arange(3, 33) / 15.0, atol=1e-6)


def test_no_people_no_rows_whatever_the_offset() -> None:
    cam = CameraKeypoints.from_records("cam1", [{"frame": 0, "t": 0.0, "objects": []}], offset_s=1.0, fps=15.0)
    assert cam.t.shape == (0,) and cam.box.shape == (0, 4)
