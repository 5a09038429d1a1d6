"""Constant-velocity Kalman filter, RTS smoother (loop and banded), resampling."""

from __future__ import annotations

import numpy as np
import pytest

from core.tracking import kalman
from core.tracking.smooth import resample, rts_smooth, smooth_batch, track_ends


def test_predict_equals_the_textbook_matrices() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3, 4, 4))
    p = a @ np.swapaxes(a, 1, 2)
    x = rng.normal(size=(3, 4))
    dt, q = np.array([0.1, 0.5, 0.0]), np.array([0.5, 2.0, 1.0])
    xp, pp = kalman.predict(x, p, dt, q)
    f = kalman.transition(dt)
    np.testing.assert_allclose(xp, np.einsum("nij,nj->ni", f, x))
    np.testing.assert_allclose(pp, f @ p @ np.swapaxes(f, 1, 2) + kalman.process_noise(dt, q))


def test_an_update_pulls_the_state_to_the_measurement_and_shrinks_the_covariance() -> None:
    x, p = kalman.initial_state(np.zeros((1, 2)), np.eye(2)[None], np.array([1.0]))
    xn, pn, nis = kalman.update(x, p, np.array([[1.0, 0.0]]), np.eye(2)[None])
    np.testing.assert_allclose(xn[0, :2], [0.5, 0.0])
    assert pn[0, 0, 0] == pytest.approx(0.5)
    assert nis[0] == pytest.approx(0.5)


def test_the_filter_on_a_straight_line_learns_the_known_velocity() -> None:
    t = np.arange(60) / 15.0
    z = np.column_stack([2.0 + 1.2 * t, -1.0 + 0.5 * t])
    x, p = kalman.initial_state(z[:1], np.eye(2)[None] * 0.01, np.array([2.0]))
    for k in range(1, t.size):
        x, p = kalman.predict(x, p, np.array([t[k] - t[k - 1]]), np.array([0.5]))
        x, p, _ = kalman.update(x, p, z[k : k + 1], np.eye(2)[None] * 0.01)
    np.testing.assert_allclose(x[0, 2:], [1.2, 0.5], atol=0.02)
    np.testing.assert_allclose(x[0, :2], z[-1], atol=0.01)


def _noisy_tracks(seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    tr, t, z, truth = [], [], [], []
    for k in range(6):
        n = int(rng.integers(20, 120))
        tt = np.cumsum(rng.uniform(0.03, 0.08, n))
        v = rng.normal(0, 1.5, 2)
        pos = np.column_stack([v[0] * tt + np.sin(tt), v[1] * tt])
        tr.append(np.full(n, k))
        t.append(tt)
        truth.append(pos)
        z.append(pos + rng.normal(0, 0.2, (n, 2)))
    return np.concatenate(tr), np.concatenate(t), np.concatenate(z), np.concatenate(truth)


def test_rts_smoothing_reduces_the_error_of_the_causal_filter() -> None:
    tr, t, z, truth = _noisy_tracks()
    R = np.tile(np.eye(2) * 0.04, (t.size, 1, 1))
    sm = rts_smooth(tr, t, z, R, np.full(6, 1.0), np.full(6, 2.0))
    err_s = np.sqrt(np.mean(np.sum((sm.x[:, :2] - truth[sm.order]) ** 2, axis=1)))
    err_f = np.sqrt(np.mean(np.sum((sm.x_filt[:, :2] - truth[sm.order]) ** 2, axis=1)))
    err_z = np.sqrt(np.mean(np.sum((z - truth) ** 2, axis=1)))
    assert err_s < 0.8 * err_f < 0.8 * err_z


def test_the_banded_smoother_equals_the_rts_recursion() -> None:
    tr, t, z, _ = _noisy_tracks(3)
    R = np.tile(np.diag([0.04, 0.09]), (t.size, 1, 1))
    q, v0 = np.full(6, 0.7), np.full(6, 3.0)
    a = rts_smooth(tr, t, z, R, q, v0, outlier_nis=1e12)
    b = smooth_batch(tr, t, z, R, q, v0, robust_passes=0)
    np.testing.assert_allclose(b.x[b.order[a.order]], a.x, atol=1e-7)
    p_end, _, x_end, _ = track_ends(b, q, v0)
    np.testing.assert_allclose(p_end, a.P[a.starts[1:] - 1], atol=1e-3)
    np.testing.assert_allclose(x_end, a.x[a.starts[1:] - 1], atol=1e-7)


def test_smoothers_accept_no_measurements() -> None:
    empty = (np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0))
    assert rts_smooth(*empty).x.shape == (0, 4)
    assert smooth_batch(*empty).x.shape == (0, 4)


def test_a_robust_pass_resists_one_wild_measurement() -> None:
    t = np.arange(40) / 15.0
    z = np.column_stack([t, np.zeros_like(t)])
    z[20] += [0.0, 3.0]
    R = np.tile(np.eye(2) * 0.01, (40, 1, 1))
    args = (np.zeros(40, np.int64), t, z, R, np.array([0.5]), np.array([2.0]))
    plain = smooth_batch(*args, robust_passes=0)
    robust = smooth_batch(*args, robust_passes=2)
    assert abs(robust.x[20, 1]) < 0.3 * abs(plain.x[20, 1])


def test_resampling_on_the_slot_grid_is_exact_for_straight_motion_across_a_gap() -> None:
    t = np.r_[np.arange(0, 10) / 15.0, np.arange(25, 30) / 15.0] + 0.01  # a one-second gap
    z = np.column_stack([3.0 * t, 1.0 - t])
    sm = smooth_batch(
        np.zeros(t.size, np.int64), t, z, np.tile(np.eye(2) * 1e-6, (t.size, 1, 1)), np.array([0.1]), np.array([5.0])
    )
    _, slot, tau, state = resample(sm, 15.0, 0.0)
    assert slot[0] == 1
    assert slot[-1] == 29
    assert np.all(np.diff(slot) == 1)
    np.testing.assert_allclose(state[:, :2], np.column_stack([3.0 * tau, 1.0 - tau]), atol=2e-3)
    np.testing.assert_allclose(state[:, 2:], np.tile([3.0, -1.0], (tau.size, 1)), atol=2e-2)


def test_robust_weights_from_a_given_first_pass_equal_those_of_a_fresh_unweighted_solve() -> None:
    tr, t, z, _ = _noisy_tracks(4)
    z[7] += [2.0, -1.5]  # an outlier, so the weights differ from the information matrices
    R = np.tile(np.diag([0.04, 0.09]), (t.size, 1, 1))
    q, v0 = np.full(6, 0.7), np.full(6, 3.0)
    first = smooth_batch(tr, t, z, R, q, v0, robust_passes=0)
    fresh = smooth_batch(tr, t, z, R, q, v0, robust_passes=1)
    reused = smooth_batch(tr, t, z, R, q, v0, robust_passes=1, x_init=first.x[first.order, :2])
    np.testing.assert_allclose(reused.x, fresh.x, atol=1e-9)
    assert not np.allclose(fresh.x, first.x, atol=1e-3)
