"""Across-camera association: Hungarian, gating in metres and Mahalanobis, weighted fusion."""

from __future__ import annotations

import numpy as np
import pytest

from core.classes import CLASS_INDEX, PERSON
from core.fusion.associate import AssociationConfig, _pairs, _resolve, associate, infer_rate
from core.fusion.detections import table_from_arrays
from core.fusion.projection import PlanDetections

CAR = CLASS_INDEX["car"]


def scene(rows: list[tuple[int, float, int, float, float, float]]):  # type: ignore[no-untyped-def]
    """rows of (camera, t, class, x, y, sigma) -> (table, plan) with isotropic covariances."""
    cams = np.array([r[0] for r in rows], int)
    t = np.array([r[1] for r in rows])
    frames = [(c, tt) for c, tt in sorted({(r[0], r[1]) for r in rows})]
    table = table_from_arrays(
        cameras=["cam1", "cam2", "cam3"],
        frame_camera=[f[0] for f in frames],
        frame_number=[round(f[1] * 15) for f in frames],
        frame_t=[f[1] for f in frames],
        camera=cams,
        frame=np.rint(t * 15).astype(int),
        t=t,
        cls=[r[2] for r in rows],
        score=np.full(len(rows), 0.8),
        box=np.zeros((len(rows), 4)),
        ground_px=np.zeros((len(rows), 2)),
        from_ankles=np.ones(len(rows), bool),
    )
    order = np.lexsort((np.rint(t * 15), cams))
    xy = np.array([[r[3], r[4]] for r in rows]).reshape(-1, 2)[order]
    cov = np.array([np.eye(2) * r[5] ** 2 for r in rows]).reshape(-1, 2, 2)[order]
    return table, PlanDetections(xy=xy, cov=cov, valid=np.ones(len(rows), bool))


def test_no_detections_give_no_observations() -> None:
    table, plan = scene([])
    fused = associate(table, plan, AssociationConfig(rate_hz=15.0))
    assert len(fused) == 0
    assert fused.member_cluster.shape == (0,)


def test_pairs_lists_every_match_of_equal_keys() -> None:
    i, j = _pairs(np.array([1, 1, 2, 5]), np.array([1, 2, 2, 3]))
    assert sorted(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 0), (1, 0), (2, 1), (2, 2)]


def test_the_hungarian_step_finds_the_global_optimum_of_a_hand_made_cost_matrix() -> None:
    # Greedy would take (0, 0) = 1 and then be left with (1, 1) = 10; the optimum is 2 + 3.
    ci = np.array([0, 0, 1, 1])
    dj = np.array([0, 1, 0, 1])
    cost = np.array([1.0, 2.0, 3.0, 10.0])
    keep = _resolve(ci, dj, cost, 2, 2, np.zeros(4, np.int64))
    assert sorted(zip(ci[keep].tolist(), dj[keep].tolist(), strict=True)) == [(0, 1), (1, 0)]


def test_the_same_person_seen_by_two_cameras_is_one_inverse_covariance_weighted_observation() -> None:
    table, plan = scene([(0, 0.0, PERSON, 1.0, 0.0, 0.1), (1, 0.02, PERSON, 1.3, 0.0, 0.2)])
    fused = associate(table, plan, AssociationConfig(rate_hz=15.0))
    assert len(fused) == 1
    w1, w2 = 1 / 0.1**2, 1 / 0.2**2
    np.testing.assert_allclose(fused.xy[0], [(w1 * 1.0 + w2 * 1.3) / (w1 + w2), 0.0])
    np.testing.assert_allclose(fused.cov[0], np.eye(2) / (w1 + w2))
    assert fused.cameras[0] == 0b011
    assert fused.n_members[0] == 2
    np.testing.assert_allclose(fused.t[0], 0.01)


def test_two_cameras_two_people_are_paired_correctly_not_greedily() -> None:
    rows = [
        (0, 0.0, PERSON, 0.0, 0.0, 0.1),
        (0, 0.0, PERSON, 0.8, 0.0, 0.1),
        (1, 0.0, PERSON, 0.45, 0.0, 0.1),
        (1, 0.0, PERSON, 1.2, 0.0, 0.1),
    ]
    table, plan = scene(rows)
    fused = associate(table, plan, AssociationConfig(rate_hz=15.0))
    assert len(fused) == 2
    np.testing.assert_allclose(sorted(fused.xy[:, 0]), [0.225, 1.0])


@pytest.mark.parametrize(("dx", "sigma", "n"), [(0.9, 0.3, 1), (1.2, 0.5, 2), (0.6, 0.05, 2)])
def test_gates_in_metres_and_mahalanobis_both_apply(dx: float, sigma: float, n: int) -> None:
    # 0.9 m with 0.3 m noise: merged; 1.2 m is beyond the 1 m person gate; 0.6 m with 5 cm noise
    # is 8.5 sigma apart, beyond the chi-square gate.
    table, plan = scene([(0, 0.0, PERSON, 0.0, 0.0, sigma), (1, 0.0, PERSON, dx, 0.0, sigma)])
    assert len(associate(table, plan, AssociationConfig(rate_hz=15.0))) == n


def test_a_person_and_a_car_at_the_same_place_are_not_fused() -> None:
    table, plan = scene([(0, 0.0, PERSON, 0.0, 0.0, 0.2), (1, 0.0, CAR, 0.1, 0.0, 0.4)])
    fused = associate(table, plan, AssociationConfig(rate_hz=15.0))
    assert len(fused) == 2
    assert sorted(fused.cls.tolist()) == [PERSON, CAR]


def test_the_vehicle_gate_is_wider_than_the_pedestrian_gate() -> None:
    table, plan = scene([(0, 0.0, CAR, 0.0, 0.0, 1.0), (1, 0.0, CAR, 2.0, 0.0, 1.0)])
    assert len(associate(table, plan, AssociationConfig(rate_hz=15.0))) == 1


def test_three_cameras_fuse_into_one_and_different_slots_stay_apart() -> None:
    rows = [
        (0, 0.0, PERSON, 0.0, 0.0, 0.1),
        (1, 0.0, PERSON, 0.1, 0.0, 0.1),
        (2, 0.0, PERSON, 0.0, 0.1, 0.1),
        (0, 1 / 15, PERSON, 0.1, 0.0, 0.1),
    ]
    table, plan = scene(rows)
    fused = associate(table, plan, AssociationConfig(rate_hz=15.0))
    assert fused.n_members.tolist() == [3, 1]
    assert fused.slot.tolist() == [0, 1]
    assert fused.cameras[0] == 0b111


def _frames_only(stamps: dict[str, np.ndarray], numbers: dict[str, np.ndarray] | None = None):
    """A table of empty frames: per camera its stamps (s) and frame numbers (0, 1, ... unless given)."""
    names = list(stamps)
    fc = np.concatenate([np.full(len(stamps[c]), i) for i, c in enumerate(names)])
    fn = np.concatenate([numbers[c] if numbers else np.arange(len(stamps[c])) for c in names])
    empty = np.zeros(0)
    return table_from_arrays(
        cameras=names,
        frame_camera=fc,
        frame_number=fn,
        frame_t=np.concatenate([stamps[c] for c in names]),
        camera=empty,
        frame=empty,
        t=empty,
        cls=empty,
        score=empty,
        box=np.zeros((0, 4)),
        ground_px=np.zeros((0, 2)),
        from_ankles=empty,
    )


def test_the_rate_of_stamps_rounded_to_4_decimals_is_the_true_rate() -> None:
    # 15 fps stamped 0.0667, 0.1333, 0.2, ...: the median step 0.0667 s alone gave 14.9925 Hz.
    stamps = np.round(np.arange(2700) / 15.0, 4)
    assert infer_rate(_frames_only({"cam1": stamps})) == pytest.approx(15.0, abs=1e-5)


def test_the_rate_skips_dropped_frames_and_takes_the_fastest_camera() -> None:
    numbers = np.r_[0:100, 103:400]  # three frames dropped
    table = _frames_only(
        {"slow": np.round(np.arange(300) / 10.0 + 0.37, 6), "fast": np.round(numbers / 30.0, 6)},
        {"slow": np.arange(300), "fast": numbers},
    )
    assert infer_rate(table) == pytest.approx(30.0, abs=1e-4)


def test_a_jump_in_the_stamps_falls_back_to_the_median_step() -> None:
    # Two clips of one camera, numbered on, the second starting a minute after the first ended.
    stamps = np.r_[np.arange(200) / 25.0, 68.0 + np.arange(200) / 25.0]
    assert infer_rate(_frames_only({"cam1": stamps})) == pytest.approx(25.0)


def test_no_camera_with_two_frames_gives_15_hz() -> None:
    assert infer_rate(_frames_only({"cam1": np.array([0.5])})) == 15.0
