"""Building blocks of test scenes: tracks sampled at 15 Hz on plan metres.

Every helper returns rows of the trajectories file (a DataFrame) so that tests go through the
same validation as real files.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from core.measures import Trajectories, trajectories_from_frame

HZ = 15
DT = 1.0 / HZ
CAR = (4.0, 2.0)  # length, width in metres: round numbers keep the hand arithmetic short
PED = (0.6, 0.6)  # a disc of radius 0.3 m


def ticks(t0: float, t1: float) -> np.ndarray:
    """Clock ticks k / 15 s with t0 <= t <= t1 (inclusive, exact multiples)."""
    return np.arange(round(t0 * HZ), round(t1 * HZ) + 1) / HZ


def rows(
    track_id: int,
    cls: str,
    t: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    *,
    size: tuple[float, float],
    heading_deg: np.ndarray | None = None,
    accel: np.ndarray | None = None,
) -> pd.DataFrame:
    """Rows of one track; the heading defaults to the direction of travel (held when stopped)."""
    n = len(t)
    if heading_deg is None:
        speed = np.hypot(vx, vy)
        h = np.degrees(np.arctan2(vy, vx))
        moving = np.flatnonzero(speed > 0.1)
        idx = np.maximum.accumulate(np.where(speed > 0.1, np.arange(n), 0))
        idx = np.where(idx == 0, moving[0] if len(moving) else 0, idx)
        heading_deg = h[idx]
    return pd.DataFrame(
        {
            "track_id": track_id,
            "class": cls,
            "t": t,
            "frame": np.rint(t * HZ).astype(int),
            "x": x,
            "y": y,
            "vx": vx,
            "vy": vy,
            "speed": np.hypot(vx, vy),
            "accel": np.zeros(n) if accel is None else accel,
            "heading_deg": heading_deg,
            "length": size[0],
            "width": size[1],
        }
    )


def straight(
    track_id: int,
    cls: str,
    *,
    at: tuple[float, float],
    velocity: tuple[float, float],
    t: np.ndarray,
    size: tuple[float, float],
    t_ref: float = 0.0,
) -> pd.DataFrame:
    """Constant velocity, passing ``at`` at time ``t_ref``."""
    vx, vy = velocity
    n = len(t)
    return rows(
        track_id, cls, t, at[0] + vx * (t - t_ref), at[1] + vy * (t - t_ref), np.full(n, vx), np.full(n, vy), size=size
    )


def piecewise(
    track_id: int,
    cls: str,
    *,
    t: np.ndarray,
    start: tuple[float, float],
    velocity: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    size: tuple[float, float],
    accel: np.ndarray | None = None,
) -> pd.DataFrame:
    """Positions integrated exactly from a velocity that is constant between ticks.

    ``velocity(t)`` gives (vx, vy) at each tick; the position advances by ``v(t_k) * dt`` from tick
    k to k + 1, so the file's velocity at a tick is the one the road user keeps until the next.
    """
    vx, vy = velocity(t)
    x = start[0] + np.concatenate([[0.0], np.cumsum(vx[:-1] * np.diff(t))])
    y = start[1] + np.concatenate([[0.0], np.cumsum(vy[:-1] * np.diff(t))])
    return rows(track_id, cls, t, x, y, vx, vy, size=size, accel=accel)


def scene(*tracks: pd.DataFrame) -> Trajectories:
    """Validated trajectories of the given tracks."""
    return trajectories_from_frame(pd.concat(tracks, ignore_index=True))


def square(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    """A rectangle polygon (counter-clockwise)."""
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def rear_end(leader_id: int, lane_y: float, min_ttc: float, t_switch: float = 3.0):
    """A follower at 14 m/s behind a leader at 8 m/s slows to 8 m/s after ``t_switch``.

    Gap front-to-rear at t: g0 - 6 t, so TTC(t) = g0 / 6 - t and the minimum, at t_switch, is
    ``min_ttc`` when g0 = 6 (t_switch + min_ttc); the leader's centre starts at g0 + 4 (two half
    lengths of 2 m).
    """
    t = ticks(0, 8)
    g0 = 6 * (t_switch + min_ttc)
    lead = straight(leader_id, "car", at=(g0 + 4, lane_y), velocity=(8, 0), t=t, size=CAR)
    follow = piecewise(
        leader_id + 1,
        "car",
        t=t,
        start=(0, lane_y),
        size=CAR,
        velocity=lambda t: (np.where(t <= t_switch + 1e-9, 14.0, 8.0), np.zeros_like(t)),
    )
    return lead, follow


def three_rear_ends():
    # Lanes 10 m apart: the cars of different lanes pass each other side by side (no TTC).
    return scene(*rear_end(1, 0.0, 0.8), *rear_end(3, 10.0, 1.25), *rear_end(5, 20.0, 2.0))


def braking_near_miss(brake_at_s: float, decel_mps2: float) -> pd.DataFrame:
    """A car at 10 m/s, 34 m west of a pedestrian crossing its lane northwards (at the origin at 2.5 s), brakes
    at ``decel_mps2`` from ``brake_at_s`` and stops short of the pedestrian's path (rows of both, 0–8 s).

    Brake at 2.0 s with 6 m/s²: min TTC about 1.1 s (a conflict); at 2.4 s with 7 m/s²: about 0.6 s (serious).
    """
    t = ticks(0.0, 8.0)

    def braking(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        speed = np.where(tt < brake_at_s, 10.0, np.maximum(0.0, 10.0 - decel_mps2 * (tt - brake_at_s)))
        return speed, np.zeros_like(tt)

    accel = np.where((t >= brake_at_s) & (t < brake_at_s + 10.0 / decel_mps2), -decel_mps2, 0.0)
    car = piecewise(1, "car", t=t, start=(-34.0, 0.0), velocity=braking, size=(4.5, 1.8), accel=accel)
    person = straight(2, "person", at=(0.0, 0.0), velocity=(0.0, 1.4), t=t, t_ref=2.5, size=(0.6, 0.6))
    return pd.concat([car, person], ignore_index=True)


def queued_car_turned_off_its_lane() -> pd.DataFrame:
    """Three cars drive the eastbound lane y = 0 (4 x 2 m, 10 m/s, from x = -40 m at t = 1, 2, 3 s: enough for a
    learned movement path); then, from 12 to 16 s, a queued car (id 4) stands in that lane at the origin with a
    tracked heading 75 degrees off it, and a car (id 5) passes in the next lane, 3 m to its left, at 5 m/s from
    x = -15 m. The turned footprint's corner is in the passing car's way; along the lane nothing is."""
    drive = ticks(0.0, 8.0)
    through = [straight(k, "car", at=(-40.0, 0.0), velocity=(10.0, 0.0), t=drive + k, size=CAR) for k in (1, 2, 3)]
    later = ticks(12.0, 16.0)
    queued = straight(4, "car", at=(0.0, 0.0), velocity=(0.0, 0.0), t=later, size=CAR).assign(heading_deg=75.0)
    passing = straight(5, "car", at=(-15.0, 3.0), velocity=(5.0, 0.0), t=later, size=CAR, t_ref=12.0)
    return pd.concat([*through, queued, passing], ignore_index=True)
