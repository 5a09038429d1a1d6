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
        # The face's scores are drawn the same too; only a face point that the turn takes out of the picture (or
        # brings into it) scores 0 on the side where it is out.
        width, height = plain.rigs[[r.name for r in plain.rigs].index(name)].image_size

        out_a, out_b = (
            (kp[..., 0] < 0) | (kp[..., 0] > width) | (kp[..., 1] < 0) | (kp[..., 1] > height)
            for kp in (a.keypoints, b.keypoints)
        )
        kept = ~out_a & ~out_b
        np.testing.assert_array_equal(a.keypoints[..., 2][kept], b.keypoints[..., 2][kept])
        face_a, face_b = a.keypoints[:, :5, 2], b.keypoints[:, :5, 2]
        assert np.all(face_a[out_a[:, :5]] == 0.0) and np.all(face_b[out_b[:, :5]] == 0.0)
        moved |= bool(np.any(a.keypoints[:, :5, :2] != b.keypoints[:, :5, :2]))
    assert moved, "some pedestrian turned their head"
    head = true_head_yaw(turned.population)
    pop = turned.population
    offset = np.angle(np.exp(1j * (head - pop.heading)))
    assert np.all(np.abs(offset) <= MAX_TURN_RAD + 1e-9)
    turning = np.abs(offset) > 0
    assert turning.any() and is_looker(pop.user[turning]).all()
