"""Per-track kinematics: smoothed derivatives, headings, resampling onto a common clock.

Every function works on the *row arrays* of :class:`~.trajectories.Trajectories`: rows sorted by
track then time, with ``starts`` (K + 1,) the offsets of the K tracks (track ``k`` is rows
``starts[k]:starts[k + 1]``). Units: metres, seconds, m/s, m/s², radians unless a name ends
in ``_deg``.

Derivatives are taken from a Savitzky–Golay fit (local quadratic over a window of about one
second), never from raw finite differences: differencing positions that jitter by a few
centimetres at 15 Hz gives velocity noise of about a metre per second, enough to invent or hide a
conflict.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

from ._types import FloatArray, IntArray

#: Below this speed (m/s) the direction of travel is noise; headings are held instead.
HEADING_MIN_SPEED = 0.5


def _window(n_rows: int, window_steps: int, polyorder: int) -> int:
    """The largest odd window <= ``window_steps`` that fits ``n_rows`` and exceeds ``polyorder``."""
    w = min(window_steps, n_rows if n_rows % 2 else n_rows - 1)
    w = w if w % 2 else w - 1
    return w if w > polyorder else 0


def smooth_derivative(
    values: FloatArray, starts: IntArray, *, dt: float, window_s: float = 1.0, deriv: int = 0
) -> FloatArray:
    """Savitzky–Golay smoothing (``deriv=0``) or derivative (``deriv=1``) of each track.

    Args:
        values: (N,) one quantity per row (e.g. x in metres), rows grouped by track.
        starts: (K + 1,) track offsets.
        dt: sampling interval in seconds (rows are on a common clock).
        window_s: window length in seconds; a quadratic is fitted over it.
        deriv: 0 for the smoothed value, 1 for its time derivative (units per second).

    Returns:
        (N,) new array. Tracks too short for a quadratic fit fall back to ``np.gradient``
        (two points: their difference quotient; one point: 0 for the derivative).
    """
    out = np.empty_like(values, dtype=np.float64)
    window_steps = max(3, round(window_s / dt) | 1)
    for k in range(len(starts) - 1):
        lo, hi = int(starts[k]), int(starts[k + 1])
        seg = values[lo:hi]
        w = _window(hi - lo, window_steps, 2)
        if w:
            out[lo:hi] = savgol_filter(seg, w, 2, deriv=deriv, delta=dt, mode="interp")
        elif deriv == 0 or hi - lo < 2:
            out[lo:hi] = seg if deriv == 0 else 0.0
        else:
            out[lo:hi] = np.gradient(seg, dt)
    return out


def hold_heading(vx: FloatArray, vy: FloatArray, starts: IntArray, *, fallback: FloatArray | None = None) -> FloatArray:
    """Direction of travel (radians, 0 = east, counter-clockwise), held while slow.

    Rows slower than :data:`HEADING_MIN_SPEED` take the heading of the last faster row of the same
    track (the first ones take the first faster row's), because a stopped road user keeps its
    orientation. A track that is never faster takes ``fallback`` (N,) when given, else 0.

    Returns:
        (N,) radians in (-pi, pi].
    """
    n = len(vx)
    heading = np.arctan2(vy, vx)
    moving = np.hypot(vx, vy) >= HEADING_MIN_SPEED
    track = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    idx = np.where(moving, np.arange(n), -1)
    # Forward fill the index of the last moving row, then back fill the start of each track.
    last = np.maximum.accumulate(idx)
    ok = (last >= 0) & (last >= starts[track])
    nxt = np.where(moving, np.arange(n), n)[::-1]
    first_next = np.minimum.accumulate(nxt)[::-1]
    ok_next = first_next < starts[track + 1]
    src = np.where(ok, last, np.where(ok_next, first_next, -1))
    out = np.where(src >= 0, heading[np.clip(src, 0, n - 1)], 0.0 if fallback is None else fallback)
    return np.asarray(out, dtype=np.float64)


def wrap_deg(angle: FloatArray | float) -> FloatArray:
    """Wrap degrees into (-180, 180]."""
    a = np.mod(np.asarray(angle, dtype=np.float64) + 180.0, 360.0) - 180.0
    return np.asarray(np.where(a == -180.0, 180.0, a), dtype=np.float64)


def _nearest(tk: FloatArray, tt: FloatArray) -> IntArray:
    """Index into sorted ``tk`` (n,) of the sample nearest to each of ``tt`` (m,)."""
    if len(tk) == 1:
        return np.zeros(len(tt), dtype=np.int64)
    j = np.clip(np.searchsorted(tk, tt), 1, len(tk) - 1)
    return np.where(tt - tk[j - 1] <= tk[j] - tt, j - 1, j).astype(np.int64)


def resample_tracks(
    t: FloatArray, columns: dict[str, FloatArray], starts: IntArray, *, t0: float, dt: float
) -> tuple[IntArray, IntArray, IntArray, dict[str, FloatArray]]:
    """Linear interpolation of every track onto the common clock ``t0 + k * dt``.

    Only clock ticks inside a track's own time span are produced (no extrapolation). Columns whose
    name starts with ``heading`` are interpolated on the unwrapped angle (degrees).

    Args:
        t: (N,) seconds, increasing within each track.
        columns: name -> (N,) values to interpolate.
        starts: (K + 1,) track offsets.

    Returns:
        ``(step, new_starts, source_row, new_columns)``: (M,) integer clock ticks, (K + 1,) new
        offsets, (M,) index of the nearest original row (for error messages), and name -> (M,).
    """
    steps: list[IntArray] = []
    sources: list[IntArray] = []
    out: dict[str, list[FloatArray]] = {name: [] for name in columns}
    counts = []
    for k in range(len(starts) - 1):
        lo, hi = int(starts[k]), int(starts[k + 1])
        tk = t[lo:hi]
        first = int(np.ceil((tk[0] - t0) / dt - 1e-9))
        last = int(np.floor((tk[-1] - t0) / dt + 1e-9))
        ks = np.arange(first, last + 1, dtype=np.int64)
        tt = (t0 + ks * dt).astype(np.float64)
        steps.append(ks)
        counts.append(len(ks))
        sources.append(lo + _nearest(tk, tt))
        for name, values in columns.items():
            seg = values[lo:hi]
            if name.startswith("heading"):
                seg = np.degrees(np.unwrap(np.radians(seg)))
                out[name].append(wrap_deg(np.interp(tt, tk, seg)))
            else:
                out[name].append(np.interp(tt, tk, seg))
    new_starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    empty_i = np.zeros(0, dtype=np.int64)
    return (
        np.concatenate(steps) if steps else empty_i,
        new_starts,
        np.concatenate(sources) if sources else empty_i,
        {name: np.concatenate(v) if v else np.zeros(0) for name, v in out.items()},
    )


def runs(mask: np.ndarray, starts: IntArray) -> tuple[IntArray, IntArray]:
    """Maximal runs of True in ``mask`` (N,) that do not cross a track boundary.

    Returns:
        ``(run_start, run_end)``: (R,) row index of the first and the last row of each run.
    """
    m = np.asarray(mask, dtype=bool)
    n = len(m)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    boundary = np.zeros(n, dtype=bool)
    boundary[starts[:-1][starts[:-1] < n]] = True
    prev = np.concatenate([[False], m[:-1]]) & ~boundary
    nxt_boundary = np.zeros(n, dtype=bool)
    ends = starts[1:] - 1
    nxt_boundary[ends[(ends >= 0) & (ends < n)]] = True
    nxt = np.concatenate([m[1:], [False]]) & ~nxt_boundary
    run_start = np.flatnonzero(m & ~prev)
    run_end = np.flatnonzero(m & ~nxt)
    return run_start.astype(np.int64), run_end.astype(np.int64)


def recent_velocity(
    t: FloatArray, x: FloatArray, y: FloatArray, starts: IntArray, window_s: float
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Each row's mean velocity over the last ``window_s`` seconds of its track: its displacement since ``t -
    window_s`` (the position there interpolated between the track's rows) over that time. Causal: no later row
    enters, so a road user's velocity at the moment it starts to brake or to walk is the one it had then.

    Args:
        t, x, y: (N,) seconds and plan metres, rows grouped by track (``starts`` (K + 1,)) in time order.
        window_s: seconds (> 0).

    Returns:
        ``vx, vy`` (N,) m/s and ``ok`` (N,) bool: False where the track has less than half the window behind the
        row (its first moments), whose ``vx, vy`` are then NaN.
    """
    n = t.shape[0]
    if n == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0, bool)
    counts = np.diff(starts)
    track = np.repeat(np.arange(counts.size), counts)
    first = t[starts[:-1]][track]
    # One increasing key over every track (rows are grouped by track, in time order), so one np.interp
    # finds the position at ``t - window`` inside each row's own track.
    stride = float(t.max() - t.min()) + 10.0 * window_s + 1.0
    key = t + track * stride
    back = np.maximum(t - window_s, first)
    back_key = back + track * stride
    span = t - back
    ok = span >= 0.5 * window_s
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.where(ok, (x - np.interp(back_key, key, x)) / span, np.nan)
        vy = np.where(ok, (y - np.interp(back_key, key, y)) / span, np.nan)
    return vx, vy, ok
