"""Speed, acceleration and heading per time step, from smoothed states on the slot grid.

Heading is 0 degrees east, counter-clockwise, in [0, 360). A road user standing still has no
direction of travel: below ``hold_speed`` the heading of the last moving step is held (and
before the first moving step, the first moving heading is used), so a vehicle waiting at a red
light keeps pointing the way it came. A track that never moves has NaN heading.
Acceleration is the time derivative of the speed (signed: braking is negative), by central
differences within each track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Kinematics:
    """Per-row kinematics (K rows, aligned with the input).

    Attributes:
        speed: (K,) m/s. accel: (K,) m/s^2. heading_deg: (K,) degrees, NaN if never moving.
    """

    speed: FloatArray
    accel: FloatArray
    heading_deg: FloatArray


def _group_bounds(track: IntArray) -> tuple[IntArray, IntArray]:
    """Start row of each row's group, and start rows of all groups (+ end), for contiguous groups."""
    n = track.shape[0]
    starts = np.r_[0, np.nonzero(np.diff(track))[0] + 1]
    bounds = np.r_[starts, n]
    row_start = np.repeat(starts, np.diff(bounds))
    return row_start, bounds


def hold_fill(values: FloatArray, valid: npt.NDArray[np.bool_], track: IntArray) -> FloatArray:
    """Forward-fill ``values`` (K,) over rows where ``valid`` is False, within each track, then
    back-fill the rows before a track's first valid row; rows of tracks with no valid row are NaN.
    ``track`` (K,) must be grouped (contiguous)."""
    n = values.shape[0]
    if n == 0:
        return values.copy()
    row_start, bounds = _group_bounds(track)
    idx = np.where(valid, np.arange(n), -1)
    fwd = np.maximum.accumulate(idx)
    has_fwd = fwd >= row_start
    # Backward: the next valid row at or after each row, within the track.
    row_end = np.repeat(bounds[1:], np.diff(bounds))
    idx_b = np.where(valid, np.arange(n), n)
    bwd = np.minimum.accumulate(idx_b[::-1])[::-1]
    has_bwd = bwd < row_end
    out = np.full(n, np.nan)
    out[has_fwd] = values[fwd[has_fwd]]
    lead = ~has_fwd & has_bwd
    out[lead] = values[bwd[lead]]
    return out


def kinematics(
    track: IntArray, t: FloatArray, velocity: FloatArray, hold_speed: FloatArray | float = 0.3
) -> Kinematics:
    """Speed, acceleration and held heading.

    Args:
        track: (K,) track of each row; rows of a track contiguous and in time order.
        t: (K,) seconds.
        velocity: (K, 2) smoothed ``vx, vy`` in m/s.
        hold_speed: (K,) or scalar speed below which the heading is held, m/s.
    """
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    n = speed.shape[0]
    accel = np.zeros(n)
    if n:
        row_start, bounds = _group_bounds(track)
        prev = np.maximum(np.arange(n) - 1, row_start)
        nxt = np.minimum(np.arange(n) + 1, np.repeat(bounds[1:], np.diff(bounds)) - 1)
        dt = t[nxt] - t[prev]
        with np.errstate(invalid="ignore", divide="ignore"):
            accel = np.where(dt > 0, (speed[nxt] - speed[prev]) / np.where(dt > 0, dt, 1.0), 0.0)
    raw = np.degrees(np.arctan2(velocity[:, 1], velocity[:, 0])) % 360.0
    heading = hold_fill(raw, speed >= hold_speed, track)
    return Kinematics(speed=speed, accel=accel, heading_deg=heading)
