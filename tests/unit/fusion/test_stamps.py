"""A clip's time stamps with a clock drift: one stamping function, recognised in a stored file, applied once."""

from __future__ import annotations

import numpy as np
import pytest

from core.behaviour.orientation import CameraKeypoints
from core.classes import PERSON
from core.clock import clip_seconds_on_study_clock, clip_span
from core.fusion.detections import DetectionTable, table_from_arrays
from core.fusion.stamps import (
    STAMP_TOLERANCE_S,
    clock_of_stamps,
    frame_of_time,
    restamp,
    stamp_shift,
    stamp_times,
    stamped_clock,
)

FPS = 15.0


def _table(frames: np.ndarray, times: np.ndarray, per_frame: int = 2) -> DetectionTable:
    """One camera's table: the frames (M,) at ``times`` (M,), ``per_frame`` objects in each."""
    obj = np.repeat(np.arange(frames.size), per_frame)
    n = obj.size
    return table_from_arrays(
        cameras=["cam2"],
        frame_camera=np.zeros(frames.size, int),
        frame_number=frames,
        frame_t=times,
        camera=np.zeros(n, int),
        frame=frames[obj],
        t=times[obj],
        cls=np.full(n, PERSON),
        score=np.full(n, 0.9),
        box=np.zeros((n, 4)),
        ground_px=np.zeros((n, 2)),
        from_ankles=np.ones(n, bool),
    )


def _old_restamp(table: DetectionTable, offset_s: float, fps: float) -> DetectionTable:
    """The re-stamping before drift (session 13), for one camera: moved by ``offset - median(t - frame / fps)``
    when that is at least the tolerance."""
    delta = offset_s - float(np.median(table.frame_t - table.frame_number / fps))
    if abs(delta) < STAMP_TOLERANCE_S:
        return table
    return _table(table.frame_number, table.frame_t + delta, per_frame=len(table) // max(table.n_frames, 1))


def test_the_stamp_of_a_drifting_clock_after_an_hour_is_its_drift_late() -> None:
    frames = np.array([0, 9000, 54000])  # 0, 10 min, 1 h at 15 fps
    assert stamp_times(frames, 0.4, FPS, 2.0) == pytest.approx([0.4, 0.4 + 600 + 2 / 6, 0.4 + 3600 + 2.0])
    assert stamp_times(frames, 0.4, FPS, -3.6) == pytest.approx([0.4, 0.4 + 600 - 0.6, 0.4 + 3600 - 3.6])
    back = frame_of_time(stamp_times(frames, 0.4, FPS, 2.0), 0.4, FPS, 2.0)
    assert back == pytest.approx(frames, abs=1e-6)


def test_drift_0_stamps_exactly_offset_plus_frame_over_fps() -> None:
    frames = np.arange(0, 9000, 7)
    assert np.array_equal(stamp_times(frames, 0.39, FPS), 0.39 + frames / FPS)
    assert np.array_equal(frame_of_time(0.39 + frames / FPS, 0.39, FPS), (0.39 + frames / FPS - 0.39) * FPS)


@pytest.mark.parametrize("decimals", [6, 4])
def test_a_file_stamped_with_a_drift_is_read_back_with_it(decimals: int) -> None:
    frames = np.arange(0, 9000, 3)  # 10 minutes at 15 fps, every third frame
    times = np.round(stamp_times(frames, 0.39, FPS, 2.0), decimals)
    offset, drift = clock_of_stamps(frames, times, FPS)
    assert offset == pytest.approx(0.39, abs=1e-4)
    assert drift == pytest.approx(2.0, abs=1e-3)
    # Rounded stamps without a drift: no drift is read into their rounding, and the offset is today's median.
    plain = np.round(0.39 + frames / FPS, decimals)
    assert clock_of_stamps(frames, plain, FPS) == (float(np.median(plain - frames / FPS)), 0.0)


def test_one_odd_frame_does_not_tilt_the_stamped_drift() -> None:
    frames = np.arange(0, 9000)
    times = 0.39 + frames / FPS
    times[-1] += 0.05  # the last frame's stamp 50 ms late (a decoder's jitter)
    assert clock_of_stamps(frames, times, FPS)[1] == 0.0


def test_restamping_with_a_drift_then_again_changes_nothing_more() -> None:
    frames = np.arange(0, 9000, 5)
    table = _table(frames, np.round(0.39 + frames / FPS, 6))  # as the detection stage stamps (no drift)
    drifting = restamp(table, 0.37, FPS, 2.0)
    want = stamp_times(frames, 0.37, FPS, 2.0)
    np.testing.assert_allclose(drifting.frame_t, want, atol=2e-6)
    np.testing.assert_allclose(drifting.t, np.repeat(want, 2), atol=2e-6)  # each object with its frame
    assert drifting.frame_t[-1] - table.frame_t[-1] == pytest.approx(-0.02 + 2.0 * frames[-1] / FPS / 3600, abs=1e-5)
    assert stamped_clock(drifting, 0, FPS) == pytest.approx((0.37, 2.0), abs=1e-5)
    assert restamp(drifting, 0.37, FPS, 2.0) is drifting  # already stamped so: not applied twice
    undone = restamp(drifting, 0.39, FPS, 0.0)
    np.testing.assert_allclose(undone.frame_t, table.frame_t, atol=2e-6)


@pytest.mark.parametrize(
    ("offset", "decimals", "jitter"), [(0.89, 6, 0.0), (0.3904, 6, 0.0), (1.5, 4, 0.0), (-0.2, 6, 0.004)]
)
def test_zero_drift_re_stamps_exactly_as_before(offset: float, decimals: int, jitter: float) -> None:
    frames = np.arange(0, 900, 2)
    noise = np.random.default_rng(3).uniform(-jitter, jitter, frames.size)
    table = _table(frames, np.round(0.39 + frames / FPS + noise, decimals))
    new, old = restamp(table, offset, FPS), _old_restamp(table, offset, FPS)
    assert (new is table) == (old is table)
    assert np.array_equal(new.frame_t, old.frame_t) and np.array_equal(new.t, old.t)  # to the last bit


def test_a_drift_that_moves_no_frame_by_the_tolerance_leaves_the_table() -> None:
    frames = np.arange(0, 150)  # 10 s: 0.3 s/h moves the last frame 0.8 ms
    table = _table(frames, np.round(0.39 + frames / FPS, 6))
    assert restamp(table, 0.39, FPS, 0.3) is table
    assert restamp(table, 0.39, FPS, 0.4) is not table  # 1.1 ms: moved


def test_the_empty_cases() -> None:
    empty = _table(np.zeros(0, np.int64), np.zeros(0))
    assert restamp(empty, 0.5, FPS, 2.0) is empty
    assert clock_of_stamps(np.zeros(0, np.int64), np.zeros(0), FPS) == (0.0, 0.0)
    assert stamp_shift(np.zeros(0, np.int64), np.zeros(0), 0.5, FPS, 2.0).shape == (0,)
    assert stamp_times(np.zeros(0, np.int64), 0.5, FPS, 2.0).shape == (0,)
    one = _table(np.array([30]), np.array([2.39]))
    assert stamped_clock(one, 0, FPS) == pytest.approx((0.39, 0.0))  # one frame: no drift to read


def test_the_key_points_are_re_stamped_as_the_detections_are() -> None:
    frames = np.arange(0, 9000, 15)
    person = {"class": "person", "box": [10.0, 10.0, 30.0, 80.0], "keypoints": [[20.0, 40.0, 0.9]] * 17}
    records = [{"frame": int(f), "t": round(0.39 + f / FPS, 6), "objects": [person]} for f in frames]
    cam = CameraKeypoints.from_records("cam2", records, offset_s=0.37, fps=FPS, drift_s_per_h=2.0)
    table = restamp(_table(frames, np.array([r["t"] for r in records]), per_frame=1), 0.37, FPS, 2.0)
    assert np.array_equal(cam.t, table.t)


def test_a_clips_end_is_where_its_drifting_clock_stamps_the_frame_after_its_last() -> None:
    # 10 minutes at 15 fps, 2 s/h: the end 333 ms (five frames) later than offset + frames / fps.
    assert clip_span(9000, 0.4, FPS, 2.0) == pytest.approx((0.4, 0.4 + 600 + 1 / 3))
    assert clip_span(9000, 0.4, FPS) == (0.4, 0.4 + 9000 / FPS)  # drift 0: exactly as before
    assert clip_span(9000, 0.4, FPS, -2.0)[1] == pytest.approx(0.4 + 600 - 1 / 3)
    # A clip's own seconds (frame / fps) on the study clock: the same line.
    on_study = clip_seconds_on_study_clock([0.0, 300.0, 600.0], 0.4, 2.0)
    assert on_study == pytest.approx(stamp_times([0, 4500, 9000], 0.4, FPS, 2.0))
    assert np.array_equal(clip_seconds_on_study_clock([0.0, 600.0], 0.4), [0.4, 600.4])


@pytest.mark.parametrize("drift", [2.0, -3.5, 0.0])
def test_a_file_the_detection_stage_stamped_with_the_drift_is_never_stamped_again(drift: float) -> None:
    # The detection stage stamps each frame stamp_times(frame, offset, fps, drift), rounded to 1 µs; tracking, the
    # offsets estimate and the key points re-stamp with the clip's clock of the day: the same clock moves nothing.
    frames = np.arange(0, 9000, 3)
    times = np.round(stamp_times(frames, 0.37, FPS, drift), 6)
    table = _table(frames, times)
    assert restamp(table, 0.37, FPS, drift) is table
    assert not np.any(stamp_shift(frames, times, 0.37, FPS, drift))
    person = {"class": "person", "box": [10.0, 10.0, 30.0, 80.0], "keypoints": [[20.0, 40.0, 0.9]] * 17}
    records = [{"frame": int(f), "t": float(t), "objects": [person]} for f, t in zip(frames, times, strict=True)]
    cam = CameraKeypoints.from_records("cam2", records, offset_s=0.37, fps=FPS, drift_s_per_h=drift)
    assert np.array_equal(cam.t, times)
    # A drift corrected since: the file moves to the new clock once, from the one it was stamped with.
    moved = restamp(table, 0.37, FPS, drift + 1.0)
    np.testing.assert_allclose(moved.frame_t, stamp_times(frames, 0.37, FPS, drift + 1.0), atol=2e-6)
    assert restamp(moved, 0.37, FPS, drift + 1.0) is moved
