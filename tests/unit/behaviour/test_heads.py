"""The harness's turning heads: opt-in, they move only the face keypoints, and their truth is recorded."""

from __future__ import annotations

import numpy as np

from simulation import DetectorModel, generate_scene
from simulation.attention_eval import true_head_yaw
from simulation.generate import conflict_scenario
from simulation.heads import MAX_TURN_RAD, is_looker


def test_turning_heads_move_only_the_face_keypoints_and_draw_no_random_numbers() -> None:
    plain = generate_scene(conflict_scenario(seed=21, duration_s=12.0))
    turned = generate_scene(conflict_scenario(seed=21, duration_s=12.0, detector=DetectorModel(head_turns=True)))
    assert DetectorModel().head_turns is False  # the harness's figures are made without them
    moved = False
    for name, a in plain.rendered.items():
        b = turned.rendered[name]
        assert a.keypoints is not None and b.keypoints is not None
        np.testing.assert_array_equal(a.score, b.score)  # the same random draws, in the same order
        np.testing.assert_array_equal(a.keypoints[:, 5:], b.keypoints[:, 5:])  # shoulders down: unchanged
        np.testing.assert_array_equal(a.keypoints[..., 2], b.keypoints[..., 2])
        moved |= bool(np.any(a.keypoints[:, :5, :2] != b.keypoints[:, :5, :2]))
    assert moved, "some pedestrian turned their head"
    head = true_head_yaw(turned.population)
    pop = turned.population
    offset = np.angle(np.exp(1j * (head - pop.heading)))
    assert np.all(np.abs(offset) <= MAX_TURN_RAD + 1e-9)
    turning = np.abs(offset) > 0
    assert turning.any() and is_looker(pop.user[turning]).all()
