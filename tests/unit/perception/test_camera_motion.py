"""Moved cameras (issue 20): a real frame moved by a known homography is found to a fraction of a pixel, the
calibration carried over through it stays within centimetres, and a move mid-clip is found at its frame."""

from __future__ import annotations

import numpy as np
import pytest

from core.geometry.homography import apply_homography, fit_homography, image_to_plan
from core.perception.camera_motion import (
    MOVE_THRESHOLD_PX,
    carry_over_points,
    check_clip_motion,
    displacement_px,
    estimate_image_shift,
    frame_corners,
    homography_distance_px,
    moved_windows,
    sample_frames,
)
from tests.footage_factory import frame_of, motion, moved, through_lens
from tests.scene_factory import HEIGHT, PLAN_POINTS, WIDTH, project, true_homography


@pytest.fixture(scope="module")
def reference(request) -> np.ndarray:
    from tests.conftest import DEMO_CLIP

    frame = frame_of(DEMO_CLIP, 150)
    assert frame.shape[:2] == (HEIGHT, WIDTH)
    return frame


POINTS = frame_corners(WIDTH, HEIGHT)


def test_identical_frames_have_no_shift_and_no_flag(reference) -> None:
    shift = estimate_image_shift(reference, reference.copy(), POINTS)
    assert shift.known and shift.shift_px < 0.05
    report = check_clip_motion(reference, lambda i: reference, frame_count=300, fps=10.0, points=POINTS)
    assert report.verdict == "still" and not report.flagged
    assert report.shift_px < 0.05 and len(report.segments) == 1


@pytest.mark.parametrize(
    ("dx", "dy", "deg"),
    [(1.0, 0.0, 0.0), (0.0, -2.5, 0.0), (3.3, -1.2, 0.3), (6.0, 4.0, -0.5), (10.0, 0.0, 0.0), (0.0, 0.0, 1.0)],
)
def test_a_shift_or_rotation_of_1_to_10_px_is_recovered_within_half_a_pixel(reference, dx, dy, deg) -> None:
    truth = motion((WIDTH, HEIGHT), dx, dy, deg)
    shift = estimate_image_shift(reference, moved(reference, truth), POINTS)
    assert shift.known, shift.reason
    assert homography_distance_px(shift.H, truth, POINTS) < 0.5
    true_px = float(np.max(np.linalg.norm(apply_homography(truth, POINTS) - POINTS, axis=1)))
    assert abs(shift.shift_px - true_px) < 0.5
    assert shift.shift_px > MOVE_THRESHOLD_PX * 0.99


def test_the_carried_over_calibration_is_within_a_tenth_of_a_metre(reference) -> None:
    """Pairs of the known scene camera, carried through the estimated image homography and re-fitted: a ground
    point the moved camera sees maps to within 0.1 m of where it is (the old calibration is metres off)."""
    H_plan = true_homography()
    truth = motion((WIDTH, HEIGHT), 4.0, -3.0, 0.6)
    shift = estimate_image_shift(reference, moved(reference, truth), POINTS)
    carried = carry_over_points(shift.H, project(PLAN_POINTS))
    refit = fit_homography(carried, PLAN_POINTS, None).H
    grid = np.array([[x, y] for x in np.linspace(-6, 6, 7) for y in np.linspace(1, 14, 7)])
    seen_at = apply_homography(truth, project(grid))  # where the moved camera sees each ground point
    error = np.linalg.norm(image_to_plan(None, refit, seen_at) - grid, axis=1)
    stale = np.linalg.norm(image_to_plan(None, H_plan, seen_at) - grid, axis=1)
    assert error.max() < 0.1
    assert stale.max() > 0.3  # the move matters: the old calibration is off by more


def test_a_move_mid_clip_is_found_at_its_frame(reference) -> None:
    truth = motion((WIDTH, HEIGHT), 5.0, 2.0, 0.2)
    after = moved(reference, truth)
    rng = np.random.default_rng(3)
    noise = [rng.normal(0, 1.5, reference.shape) for _ in range(2)]

    def read(index: int) -> np.ndarray:  # sensor noise on each frame, so no two are identical
        base = reference if index < 437 else after
        return np.clip(base + noise[index % 2], 0, 255).astype(np.uint8)

    report = check_clip_motion(reference, read, frame_count=600, fps=10.0, points=POINTS, every_s=20.0)
    assert report.verdict == "moved_mid_clip" and report.flagged
    assert report.move_frames == [437] and report.moves_s == [pytest.approx(43.7)]
    first, second = report.segments
    assert (first.first, first.last, second.first, second.last) == (0, 436, 437, 599)
    assert first.shift_px < 0.2 and not first.moved
    assert homography_distance_px(second.H, truth, POINTS) < 0.5 and second.moved
    stored = [(g["first"], g["moved"]) for g in report.as_dict()["segments"]]
    assert moved_windows(stored, frame_count=600, fps=10.0) == [(pytest.approx(43.7), 60.0)]


def test_the_time_away_from_the_calibration_is_each_moved_position_to_the_next_move() -> None:
    # A move at frame k to a moved position: from k / fps to the clip's end.
    assert moved_windows([(0, False), (437, True)], frame_count=600, fps=10.0) == [(43.7, 60.0)]
    assert moved_windows([(0, True)], frame_count=600, fps=10.0) == [(0.0, 60.0)], "moved: the whole clip"
    assert moved_windows([(0, False)], frame_count=600, fps=10.0) == [], "still"
    # Moved, moved again elsewhere (one window), then back within the threshold of the calibration: usable again.
    segments = [(0, False), (100, True), (250, True), (400, False)]
    assert moved_windows(segments, frame_count=600, fps=10.0) == [(10.0, 40.0)]
    assert moved_windows([(0, True), (300, False)], frame_count=600, fps=12.5) == [(0.0, 24.0)]
    # Cannot tell (no positions), an empty clip, no frame rate: nothing known against the time.
    assert moved_windows([], frame_count=600, fps=10.0) == []
    assert moved_windows([(0, True)], frame_count=0, fps=10.0) == []
    assert moved_windows([(0, True)], frame_count=600, fps=0.0) == []


def test_the_plan_shift_is_in_metres_through_the_calibration(reference) -> None:
    truth = motion((WIDTH, HEIGHT), 3.0, 0.0)
    points = project(PLAN_POINTS)
    report = check_clip_motion(
        reference, lambda i: moved(reference, truth), frame_count=10, fps=10.0, points=points,
        to_plan=lambda p: image_to_plan(None, true_homography(), p),
    )  # fmt: skip
    expected = np.linalg.norm(
        image_to_plan(None, true_homography(), points + np.array([3.0, 0.0])) - PLAN_POINTS, axis=1
    ).max()
    assert report.verdict == "moved"
    assert report.shift_m == pytest.approx(expected, abs=0.02)
    assert report.as_dict()["segments"][0]["moved"] is True


def test_a_fisheye_turned_on_its_pole_is_measured_on_its_raw_frames_through_the_lens(reference) -> None:
    """The demo frame taken as a fisheye's raw picture; the camera turns (a homography of the undistorted picture):
    features found raw and undistorted point by point recover the raw shift of the study area within 0.5 px."""
    from core.geometry import CameraModel

    K = [[300.0, 0.0, WIDTH / 2], [0.0, 300.0, HEIGHT / 2], [0.0, 0.0, 1.0]]
    lens = CameraModel.create("fisheye", K, [0.05, -0.01, 0.0, 0.0], (WIDTH, HEIGHT))
    truth = motion((WIDTH, HEIGHT), 3.0, -2.0, 0.4)
    turned = through_lens(reference, lens, truth)
    shift = estimate_image_shift(reference, turned, POINTS, lens=lens)
    assert shift.known and shift.refined  # re-fitted on the raw pixel error
    assert homography_distance_px(shift.H, truth, POINTS, lens) < 0.5
    assert abs(shift.shift_px - displacement_px(truth, POINTS, lens)) < 0.5
    report = check_clip_motion(reference, lambda i: turned, frame_count=20, fps=10.0, points=POINTS, lens=lens)
    assert report.verdict == "moved"
    still = check_clip_motion(reference, lambda i: reference, frame_count=20, fps=10.0, points=POINTS, lens=lens)
    assert still.verdict == "still" and still.shift_px < 0.1


def test_a_flat_frame_is_cannot_tell_with_its_reason_not_a_crash(reference) -> None:
    flat = np.full_like(reference, 128)
    shift = estimate_image_shift(reference, flat, POINTS)
    assert not shift.known and "flat" in shift.reason
    report = check_clip_motion(reference, lambda i: flat, frame_count=100, fps=10.0)
    assert report.verdict == "cannot_tell" and not report.flagged and "flat" in report.reason
    noise = np.random.default_rng(1).integers(0, 255, reference.shape, dtype=np.uint8)  # texture, nothing shared
    assert not estimate_image_shift(reference, noise, POINTS).known
    assert check_clip_motion(reference, lambda i: None, frame_count=5, fps=10.0).verdict == "cannot_tell"


def test_an_empty_clip_and_the_samples() -> None:
    blank = np.zeros((10, 10, 3), np.uint8)
    report = check_clip_motion(blank, lambda i: blank, frame_count=0, fps=10.0)
    assert report.verdict == "cannot_tell" and report.reason == "the clip has no frames"
    assert sample_frames(0, 10.0) == []
    assert sample_frames(1, 10.0) == [0]
    assert sample_frames(3000, 10.0, every_s=120.0) == [0, 1200, 1499, 2400, 2999]
