"""The recent velocity (ConflictSettings.recent_velocity_s): causal, exact up to a change, and what it does to a TTC
that a tracker's smoothed velocity makes too long."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from core.measures import TRACKED_VELOCITY_WINDOW_S, ConflictSettings, find_conflicts
from core.measures.kinematics import recent_velocity

from .scenes import HZ, rear_end, scene


def test_no_rows_give_no_velocities() -> None:
    vx, vy, ok = recent_velocity(np.zeros(0), np.zeros(0), np.zeros(0), np.array([0]), 0.3)
    assert vx.shape == vy.shape == ok.shape == (0,)


def test_a_step_in_speed_is_exact_before_it_and_the_mean_of_the_window_after() -> None:
    # 14 m/s until t = 3 s, then 8 m/s (positions exact), sampled at 15 Hz; window 0.3 s.
    t = np.arange(0, 91) / HZ
    x = np.where(t <= 3.0, 14.0 * t, 42.0 + 8.0 * (t - 3.0))
    vx, vy, ok = recent_velocity(t, x, np.zeros_like(t), np.array([0, t.size]), 0.3)
    assert not ok[t < 0.15 - 1e-9].any() and ok[t >= 0.15].all()  # less than half the window behind: not known
    assert np.all(np.isnan(vx[~ok]))
    np.testing.assert_allclose(vx[ok & (t <= 3.0 + 1e-9)], 14.0)  # no later position enters
    after = (t > 3.0) & (t < 3.3 - 1e-9)
    expected = (14.0 * (0.3 - (t[after] - 3.0)) + 8.0 * (t[after] - 3.0)) / 0.3
    np.testing.assert_allclose(vx[after], expected)
    np.testing.assert_allclose(vx[t >= 3.3], 8.0)
    np.testing.assert_allclose(vy[ok], 0.0)


def test_the_window_never_reaches_into_the_track_before() -> None:
    # Two tracks, rows grouped: the second's first rows have nothing of the first behind them.
    t1 = np.arange(0, 30) / HZ
    t2 = np.arange(10, 40) / HZ
    t = np.concatenate([t1, t2])
    x = np.concatenate([5.0 * t1, 100.0 - 2.0 * t2])
    vx, _, ok = recent_velocity(t, x, np.zeros_like(t), np.array([0, 30, 60]), 0.3)
    np.testing.assert_allclose(vx[:30][ok[:30]], 5.0)
    np.testing.assert_allclose(vx[30:][ok[30:]], -2.0)
    assert not ok[30:33].any()  # the second track's first 0.13 s


def _smoothed(frame: pd.DataFrame, track_id: int, width_s: float) -> pd.DataFrame:
    """``frame`` with one track's ``vx`` replaced by its centred moving average over ``width_s`` (what a two-sided
    smoother does to a step: it starts to slow before the braking does)."""
    out = frame.copy()
    rows = out["track_id"] == track_id
    k = round(width_s * HZ) | 1
    v = out.loc[rows, "vx"].to_numpy()
    padded = np.concatenate([np.full(k // 2, v[0]), v, np.full(k // 2, v[-1])])
    out.loc[rows, "vx"] = np.convolve(padded, np.ones(k) / k, mode="valid")
    out.loc[rows, "speed"] = out.loc[rows, "vx"].abs()
    return out


def test_a_smoothed_velocity_makes_the_min_ttc_long_and_the_recent_velocity_gives_it_back() -> None:
    # A follower at 14 m/s closes on a leader at 8 m/s and slows to 8 m/s at 3 s, when the TTC is 0.8 s (exact).
    lead, follow = rear_end(1, 0.0, 0.8)
    exact = pd.concat([lead, follow], ignore_index=True)
    tracked = _smoothed(exact, 2, 1.0)
    as_filed = find_conflicts(scene(tracked)).conflicts["ttc"].iloc[0]
    recent = find_conflicts(scene(tracked), settings=ConflictSettings(recent_velocity_s=TRACKED_VELOCITY_WINDOW_S))
    assert as_filed > 0.8 + 0.2  # the smoothed follower "slows" half a second early
    # The scene's follower keeps a tick's velocity until the next tick, so its positions show 14 m/s until 3 s +
    # 1/15 s, where the gap is 6 * (0.8 - 1/15) m: the recent velocity's TTC there is 0.8 - 1/15 s, the file's
    # velocity (8 m/s from the 3-s tick on) says 0.8 s at 3 s. Either way the smoothing's 0.2+ s are gone.
    assert recent.conflicts["ttc"].iloc[0] == pytest.approx(0.8 - 1 / HZ, abs=1e-6)
    exact_recent = find_conflicts(scene(exact), settings=ConflictSettings(recent_velocity_s=0.3)).conflicts
    assert exact_recent["ttc"].iloc[0] == pytest.approx(0.8 - 1 / HZ, abs=1e-6)


def test_the_window_is_a_compute_setting_and_must_not_be_negative() -> None:
    assert "recent_velocity_s" in ConflictSettings.COMPUTE_FIELDS
    assert ConflictSettings().recent_velocity_s == 0.0  # the file's velocities: SSAM's definition
    with pytest.raises(ValueError, match="recent_velocity_s"):
        ConflictSettings(recent_velocity_s=-0.1)
