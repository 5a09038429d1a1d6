"""Detection and tracking metrics of the evaluation harness, on hand-made frames."""

from __future__ import annotations

import numpy as np
import pytest

from simulation.metrics import Frame, clear_mot, detection_scores, hota, idf1


def frame(gt: list[tuple[int, float]], pr: list[tuple[int, float]], gt_out: tuple[int, ...] = ()) -> Frame:
    """People on a line: (id, x) for truth and predictions; ``gt_out`` ids are outside the area."""
    return Frame(
        gt_id=np.array([g for g, _ in gt], np.int64),
        gt_xy=np.array([[x, 0.0] for _, x in gt]).reshape(-1, 2),
        gt_kind=np.zeros(len(gt), np.int64),
        gt_in=np.array([g not in gt_out for g, _ in gt], bool),
        pr_id=np.array([p for p, _ in pr], np.int64),
        pr_xy=np.array([[x, 0.0] for _, x in pr]).reshape(-1, 2),
        pr_kind=np.zeros(len(pr), np.int64),
        pr_in=np.ones(len(pr), bool),
    )


def test_perfect_tracking_scores_one_everywhere() -> None:
    frames = [frame([(1, 0.0 + k), (2, 5.0)], [(10, 0.1 + k), (20, 5.1)]) for k in range(5)]
    s = detection_scores(frames)
    m = clear_mot(frames)
    assert (s.precision, s.recall, s.f1) == (1.0, 1.0, 1.0)
    assert m.mota == 1.0
    assert m.id_switches == 0
    assert idf1(frames) == pytest.approx(1.0)
    exact = [frame([(1, 0.0 + k), (2, 5.0)], [(10, 0.0 + k), (20, 5.0)]) for k in range(5)]
    assert hota(exact)["HOTA"] == pytest.approx(1.0)
    # 10 cm off: the strictest localisation thresholds (alpha > 0.9) no longer match.
    assert hota(frames)["DetA"] == pytest.approx(18 / 19)


def test_no_frames_score_zero_without_errors() -> None:
    assert detection_scores([]).f1 == 0.0
    assert clear_mot([]).mota == 1.0
    assert idf1([]) == 0.0


def test_counts_of_a_hand_made_sequence() -> None:
    frames = [
        frame([(1, 0.0)], [(10, 0.2)]),
        frame([(1, 0.0)], [(10, 0.2), (11, 4.0)]),  # a false positive
        frame([(1, 0.0)], []),  # a miss
        frame([(1, 0.0)], [(12, 0.1)]),  # the same person under a new id: one switch
    ]
    m = clear_mot(frames)
    assert (m.tp, m.fp, m.fn, m.id_switches, m.n_gt) == (3, 1, 1, 1, 4)
    assert m.mota == pytest.approx(1 - 3 / 4)
    # IDF1: the best id (10) agrees on 2 of 4 truth frames; 4 predictions in all.
    assert idf1(frames) == pytest.approx(2 * 2 / (4 + 4))


def test_a_prediction_beyond_the_gate_is_a_false_positive_and_a_miss() -> None:
    s = detection_scores([frame([(1, 0.0)], [(10, 1.5)])], gates=(1.0, 2.0))
    assert (s.tp, s.fp, s.fn) == (0, 1, 1)


def test_road_users_outside_the_study_area_count_neither_way() -> None:
    s = detection_scores([frame([(1, 0.0), (2, 9.0)], [(10, 0.1), (20, 9.2)], gt_out=(2,))])
    assert (s.tp, s.fp, s.fn) == (1, 0, 0)


def _random_frames(seed: int) -> list[Frame]:
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(40):
        gts = [(g, g * 2.0 + 0.02 * k) for g in range(5) if rng.random() > 0.1]
        prs = [(p + 10 * (k > 20 and p == 2), x + rng.normal(0, 0.3)) for p, x in gts if rng.random() > 0.1]
        prs += [(99, float(rng.uniform(0, 10)))] if rng.random() < 0.2 else []
        frames.append(frame(gts, prs))
    return frames


def test_hota_and_idf1_agree_with_trackeval() -> None:
    # TrackEval is a dev requirement (requirements-dev-nodeps.txt): this cross-check runs everywhere, CI included.
    from trackeval.metrics import HOTA, Identity

    frames = _random_frames(3)
    g_ids = sorted({int(v) for f in frames for v in f.gt_id})
    p_ids = sorted({int(v) for f in frames for v in f.pr_id})
    gl, pl = {g: i for i, g in enumerate(g_ids)}, {p: i for i, p in enumerate(p_ids)}

    def data(scale: float) -> dict:
        sims = [np.clip(1 - np.abs(f.gt_xy[:, None, 0] - f.pr_xy[None, :, 0]) / scale, 0, 1) for f in frames]
        return {
            "num_tracker_dets": sum(f.pr_id.size for f in frames),
            "num_gt_dets": sum(f.gt_id.size for f in frames),
            "num_gt_ids": len(g_ids),
            "num_tracker_ids": len(p_ids),
            "num_timesteps": len(frames),
            "gt_ids": [np.array([gl[int(v)] for v in f.gt_id], int) for f in frames],
            "tracker_ids": [np.array([pl[int(v)] for v in f.pr_id], int) for f in frames],
            "similarity_scores": sims,
        }

    theirs = HOTA().eval_sequence(data(1.0))
    ours = hota(frames, gates=(1.0, 2.0))
    assert ours["HOTA"] == pytest.approx(float(np.mean(theirs["HOTA"])), abs=1e-6)
    # TrackEval's Identity matches at similarity >= 0.5, i.e. within 1 m when the scale is 2 m.
    assert idf1(frames, gates=(1.0, 2.0)) == pytest.approx(Identity().eval_sequence(data(2.0))["IDF1"], abs=1e-6)


def test_id_switches_of_vehicles_are_counted_apart() -> None:
    import dataclasses

    def vehicles(f: Frame) -> Frame:
        return dataclasses.replace(f, gt_kind=np.ones_like(f.gt_kind), pr_kind=np.ones_like(f.pr_kind))

    # Two road users swap their tracks in the second frame: two switches, of vehicles or of people.
    seq = [frame([(1, 0.0), (2, 5.0)], [(10, 0.0), (20, 5.0)]), frame([(1, 0.0), (2, 5.0)], [(20, 0.0), (10, 5.0)])]
    people = clear_mot(seq)
    assert (people.id_switches, people.vehicle_id_switches) == (2, 0)
    cars = clear_mot([vehicles(f) for f in seq])
    assert (cars.id_switches, cars.vehicle_id_switches) == (2, 2)
