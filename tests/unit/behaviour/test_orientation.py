"""Body and head orientation from keypoints: known analytic yaws, unknown cases, fusion, smoothing."""

from __future__ import annotations

import numpy as np
import pytest

from core.behaviour.attention import angle_diff_deg
from core.behaviour.orientation import (
    CameraKeypoints,
    Orientation,
    estimate_orientation,
    fuse_circular,
    smooth_circular,
    track_orientation,
)
from tests.orientation_factory import person_keypoints, rigs_and_mappings

RIGS, MAPPINGS = rigs_and_mappings()


@pytest.mark.parametrize("camera", [0, 1, 2])
@pytest.mark.parametrize("body", [0.0, 45.0, 90.0, 180.0, 250.0])
def test_body_and_head_yaw_of_constructed_keypoints(camera: int, body: float) -> None:
    """Front, back and side views of each camera give the constructed yaw back (noise-free keypoints)."""
    rig = RIGS[camera]
    kp, box, ground = person_keypoints(rig, (2.0, 3.0), body, head_deg=40.0)
    est = estimate_orientation(MAPPINGS[rig.name], kp[None], ground[None], box[None])
    assert angle_diff_deg(est.body_deg, np.array([body]))[0] < 0.5
    assert angle_diff_deg(est.head_deg, np.array([body + 40.0]))[0] < 0.5
    assert 0 < est.body_conf[0] <= 1 and 0 < est.head_conf[0] <= 1


def test_swapped_left_right_labels_are_corrected_by_the_nose() -> None:
    """A pose model that swaps left and right (seen from behind) still gives the body's front."""
    rig = RIGS[0]
    kp, box, ground = person_keypoints(rig, (0.0, 0.0), 120.0)
    swapped = kp.copy()
    for a, b in ((1, 2), (3, 4), (5, 6)):
        swapped[[a, b]] = swapped[[b, a]]
    est = estimate_orientation(MAPPINGS[rig.name], swapped[None], ground[None], box[None])
    assert angle_diff_deg(est.body_deg, np.array([120.0]))[0] < 0.5


def test_low_confidence_keypoints_give_no_estimate() -> None:
    rig = RIGS[2]
    kp, box, ground = person_keypoints(rig, (1.0, 1.0), 30.0, score=0.1)
    est = estimate_orientation(MAPPINGS[rig.name], kp[None], ground[None], box[None])
    assert np.isnan(est.body_deg[0]) and np.isnan(est.head_deg[0])
    assert est.body_conf[0] == 0 and est.head_conf[0] == 0


def test_empty_input() -> None:
    est = estimate_orientation(MAPPINGS[RIGS[0].name], np.zeros((0, 17, 3)), np.zeros((0, 2)), np.zeros((0, 4)))
    assert len(est) == 0
    assert len(Orientation.unknown(3)) == 3
    d, c = fuse_circular(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), 2)
    assert np.isnan(d).all() and (c == 0).all()


def test_fusion_of_two_cameras_is_a_weighted_circular_mean() -> None:
    # 350° and 20° with equal weight average to 5°, not 185°; the weight pulls toward the surer camera.
    d, c = fuse_circular(np.array([0, 0, 1]), np.array([350.0, 20.0, 90.0]), np.array([0.5, 0.5, 0.8]), 2)
    assert d[0] == pytest.approx(5.0) and d[1] == pytest.approx(90.0)
    assert c[1] == pytest.approx(0.8) and c[0] == pytest.approx(np.cos(np.radians(15)) * 0.75)
    d, _ = fuse_circular(np.array([0, 0]), np.array([0.0, 90.0]), np.array([0.9, 0.3]), 1)
    assert d[0] == pytest.approx(np.degrees(np.arctan2(0.3, 0.9)))


def test_smoothing_wraps_and_fills_short_gaps() -> None:
    t = np.arange(10) / 10.0
    deg = np.array([359.0, 1.0, np.nan, 359.0, 1.0, 359.0, 1.0, 359.0, 1.0, 359.0])
    d, c = smooth_circular(t, deg, np.ones(10), 0.2)
    assert (angle_diff_deg(d, np.zeros(10)) < 1.0).all()
    assert (c > 0.9).all()


def test_track_orientation_fuses_cameras_per_track_step() -> None:
    """Two cameras see a pedestrian walking east; the track's rows get ~0°, a vehicle row gets NaN."""
    times = np.arange(5) / 15.0
    cams = []
    for rig in RIGS[:2]:
        rows = [person_keypoints(rig, (1.0 + 1.4 * t, 2.0), 0.0, head_deg=-30.0) for t in times]
        cams.append(CameraKeypoints(rig.name, times, np.array([r[1] for r in rows]), np.array([r[0] for r in rows])))
    ids = np.r_[np.full(5, 7), [8]]
    xy = np.column_stack([np.r_[1.0 + 1.4 * times, 1.0], np.r_[np.full(5, 2.0), 20.0]])
    out = track_orientation(ids, ids == 7, np.r_[times, 0.0], xy, cams, MAPPINGS)
    assert (angle_diff_deg(out[:5, 0], np.zeros(5)) < 1.0).all()
    assert (angle_diff_deg(out[:5, 1], np.full(5, 330.0)) < 1.0).all()
    assert (out[:5, 2] > 0.5).all() and np.isnan(out[5]).all()
