"""Did a pedestrian look toward the approaching vehicle before entering its path, and how risky was it.

For one pedestrian–vehicle interaction, on their common time steps (T):

* **The vehicle's path** at step i is the polyline of the vehicle's positions from step i on (where it
  is going; the interaction's later steps), continued ``path_ahead_m`` (10 m) straight on along its last
  direction of travel: a vehicle that yields stops short of the crosswalk and the interaction may end before
  it drives on, yet the crosswalk in front of it is where it is going. The pedestrian **enters the path** at
  the first step whose distance to that polyline is at most the vehicle's half width plus ``path_margin_m``.
* **Looking.** The bearing from the pedestrian to the vehicle is compared with the head heading
  (:mod:`.orientation`); the pedestrian *looks toward the vehicle* at a step where the two are within
  ``look_within_deg`` (45°: the eyes and the near periphery cover it) and the head's confidence is at least
  ``min_conf``. *Looked before stepping out* is any such step in the ``lookback_s`` before entering
  the path; the seconds reported are from the last such step to the entry. With no head estimate in that
  window the answer is *unknown*, never "did not look".
* **Safe / Watch / Risk** per step, after the crossing-intention paper's levels (a pedestrian on the
  kerb parallel to the car path is Safe; one on the kerb who turned toward the car path shows an
  intention to cross: Watch; one in the car path: Risk), with time to the vehicle added so that a
  pedestrian far ahead of a slow vehicle is not a risk:

  - **Risk**: the pedestrian is in the vehicle's path and the vehicle reaches them within ``risk_s``
    (3 s: the paper's "driver attention or action is required"; the time is the TTC when given, else the
    distance along the path over the vehicle's speed).
  - **Watch**: not Risk, the vehicle could reach the pedestrian's point of the path within ``watch_s``
    (8 s): at its speed, or from rest if the driver pulled away at ``pull_away_mps2`` (1.5 m/s², a car's
    ordinary start: ``sqrt(2 d / a)``), whichever is sooner, so that a pedestrian in front of a stopped or
    yielding vehicle is Watch whatever a few cm/s of speed noise say; and the pedestrian is in the path,
    or within ``watch_distance_m`` (3 m) of it and *facing it*: the walking direction of a pedestrian
    moving at ``moving_mps`` (0.3 m/s) or more, else the body heading, within ``facing_deg`` (60°) of the
    direction to the path's nearest point (a standing pedestrian without an orientation is not facing it).
  - **Safe**: otherwise (parallel to the path or facing away, far from it, or the vehicle far away).

  The interaction's level is the worst level held for at least ``hold_s`` (0.5 s) in a row: a single step
  across a threshold (a position's jitter at the 3 m line) does not make an interaction Watch.

Angles are plan degrees (0 = east, counter-clockwise), positions plan metres, times seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SAFE, WATCH, RISK = 0, 1, 2
LEVEL_NAMES: Final[tuple[str, str, str]] = ("Safe", "Watch", "Risk")


@dataclass(frozen=True)
class AttentionConfig:
    """Thresholds of the attention analysis (see the module docstring)."""

    look_within_deg: float = 45.0
    min_conf: float = 0.15
    lookback_s: float = 10.0
    path_margin_m: float = 0.5
    risk_s: float = 3.0
    watch_s: float = 8.0
    watch_distance_m: float = 3.0
    facing_deg: float = 60.0
    moving_mps: float = 0.3
    hold_s: float = 0.5
    pull_away_mps2: float = 1.5
    path_ahead_m: float = 10.0


@dataclass(frozen=True, eq=False)
class Attention:
    """The attention analysis of one interaction (T common steps).

    Attributes:
        bearing_deg: (T,) bearing from the pedestrian to the vehicle.
        looking: (T,) bool, the head within the look angle of that bearing (False where unknown).
        level: (T,) int64 :data:`SAFE`, :data:`WATCH` or :data:`RISK`.
        path_distance: (T,) metres from the pedestrian to the vehicle's path ahead.
        entry: index of the step entering the vehicle's path, or None when the pedestrian never does.
        looked: True / False before the entry; None when unknown (no head estimate, or no entry).
        seconds_before: seconds from the last look to the entry (None unless ``looked``).
        worst: the interaction's level (the worst held for ``hold_s``; :data:`SAFE` without steps).
    """

    bearing_deg: FloatArray
    looking: npt.NDArray[np.bool_]
    level: IntArray
    path_distance: FloatArray
    entry: int | None
    looked: bool | None
    seconds_before: float | None
    worst: int = SAFE

    def sentence(self) -> str:
        """What the conflict page says."""
        if self.entry is None:
            return "did not enter the vehicle's path"
        if self.looked is None:
            return "orientation unknown before stepping out"
        if not self.looked:
            return "did not look toward the vehicle before stepping out"
        return f"looked toward the vehicle {self.seconds_before:.1f} s before stepping out"


def angle_diff_deg(a: FloatArray, b: FloatArray) -> FloatArray:
    """(N,) the smallest absolute difference of two plan angles in degrees, 0–180 (NaN in, NaN out)."""
    d: FloatArray = np.abs((np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0)
    return d


def path_geometry(
    ped_xy: FloatArray, veh_xy: FloatArray, ahead_m: float = 0.0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """At each step i, the pedestrian's distance to the vehicle's path ahead: the polyline ``veh_xy[i:]``, then
    ``ahead_m`` metres straight on along the vehicle's last direction of travel (its last displacement of 0.5 m
    or more; none if it never moved that far).

    Args:
        ped_xy, veh_xy: (T, 2) plan metres on common steps. ahead_m: metres.

    Returns:
        ``(distance (T,) m, along (T,) m of path from the vehicle to the nearest point, nearest (T, 2))``.
        A vehicle that stands (its path ahead is one point) has the distance to it.
    """
    n = ped_xy.shape[0]
    dist, along, nearest = np.full(n, np.inf), np.zeros(n), veh_xy.copy()
    if n == 0:
        return dist, along, nearest
    path = veh_xy
    if ahead_m > 0:
        step = veh_xy[-1] - veh_xy
        moved = np.flatnonzero(np.hypot(step[:, 0], step[:, 1]) >= 0.5)
        if moved.size:
            direction = step[moved[-1]] / np.hypot(*step[moved[-1]])
            path = np.vstack([veh_xy, veh_xy[-1] + ahead_m * direction])
    seg_a, seg_b = path[:-1], path[1:]
    seg = seg_b - seg_a
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    for i in range(n):
        p = ped_xy[i]
        best, best_s, best_q = float(np.hypot(*(p - veh_xy[i]))), 0.0, veh_xy[i]
        if i < len(seg_a):
            a, d, length = seg_a[i:], seg[i:], seg_len[i:]
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.clip(np.einsum("ki,ki->k", p - a, d) / np.maximum(length**2, 1e-12), 0.0, 1.0)
            q = a + u[:, None] * d
            r = np.hypot(*(q - p).T)
            k = int(np.argmin(r))
            if r[k] < best:
                best, best_s, best_q = float(r[k]), float(cum[i + k] - cum[i] + u[k] * length[k]), q[k]
        dist[i], along[i], nearest[i] = best, best_s, best_q
    return dist, along, nearest


def analyse(
    t: FloatArray,
    ped_xy: FloatArray,
    ped_velocity: FloatArray,
    body_deg: FloatArray,
    head_deg: FloatArray,
    head_conf: FloatArray,
    veh_xy: FloatArray,
    veh_speed: FloatArray,
    veh_half_width: float,
    ttc: FloatArray | None = None,
    config: AttentionConfig | None = None,
) -> Attention:
    """The attention analysis of one pedestrian–vehicle interaction (see the module docstring).

    Args:
        t: (T,) seconds, increasing. ped_xy, veh_xy: (T, 2) metres. ped_velocity: (T, 2) m/s.
        body_deg, head_deg: (T,) the pedestrian's orientation (NaN: unknown); head_conf: (T,) 0–1.
        veh_speed: (T,) m/s. veh_half_width: metres. ttc: (T,) seconds (inf: none) or None.
    """
    cfg = config or AttentionConfig()
    n = t.shape[0]
    d = veh_xy - ped_xy
    bearing = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360.0 if n else np.zeros(0)
    with np.errstate(invalid="ignore"):
        known = np.isfinite(head_deg) & (np.nan_to_num(head_conf) >= cfg.min_conf)
        looking = known & (angle_diff_deg(head_deg, bearing) <= cfg.look_within_deg)
    dist, along, nearest = path_geometry(ped_xy, veh_xy, cfg.path_ahead_m)
    in_path = dist <= veh_half_width + cfg.path_margin_m
    with np.errstate(divide="ignore"):
        reach = along / np.maximum(veh_speed, 0.1)
    if ttc is not None:
        reach = np.minimum(reach, np.where(np.isfinite(ttc), ttc, np.inf))
    to_path = nearest - ped_xy
    to_path_deg = np.degrees(np.arctan2(to_path[:, 1], to_path[:, 0])) if n else np.zeros(0)
    walking = np.hypot(ped_velocity[:, 0], ped_velocity[:, 1]) >= cfg.moving_mps if n else np.zeros(0, bool)
    walk_deg = np.degrees(np.arctan2(ped_velocity[:, 1], ped_velocity[:, 0])) if n else np.zeros(0)
    # Walking, the track's direction of travel says where the pedestrian is going (and is steadier than the
    # shoulders' normal, p90 error about 60 degrees); standing, only the body's orientation can.
    facing_deg = np.where(walking, walk_deg, body_deg)
    with np.errstate(invalid="ignore"):
        facing = angle_diff_deg(facing_deg, to_path_deg) <= cfg.facing_deg
    level = np.full(n, SAFE, np.int64)
    near = (dist <= cfg.watch_distance_m) & facing
    # Watch: at its speed, or from rest if the driver pulled away (a stopped or yielding vehicle's time at its
    # speed is along / 0.1 m/s, decided by a few cm/s of speed noise); Risk keeps the time at its speed.
    watch_reach = np.minimum(reach, np.sqrt(2.0 * along / cfg.pull_away_mps2))
    level[(in_path | near) & (watch_reach <= cfg.watch_s)] = WATCH
    level[in_path & (reach <= cfg.risk_s)] = RISK
    entry = int(np.argmax(in_path)) if in_path.any() else None
    looked: bool | None = None
    seconds: float | None = None
    if entry is not None:
        window = (t >= t[entry] - cfg.lookback_s) & (np.arange(n) <= entry)
        if looking[window].any():
            last = int(np.flatnonzero(window & looking)[-1])
            looked, seconds = True, float(t[entry] - t[last])
        elif known[window].any():
            looked = False
    return Attention(bearing, looking, level, dist, entry, looked, seconds, held_level(t, level, cfg.hold_s))


def held_level(t: FloatArray, level: IntArray, hold_s: float) -> int:
    """The highest level L such that the steps at level L or above include a run lasting at least ``hold_s``
    (first to last step of the run, plus one step); a series shorter than ``hold_s`` takes its worst step."""
    if not level.size:
        return SAFE
    step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if t.size < 2 or float(t[-1] - t[0]) + step < hold_s:
        return int(level.max())
    for value in (RISK, WATCH):
        above = np.r_[False, level >= value, False].astype(np.int8)
        starts, ends = np.flatnonzero(np.diff(above) == 1), np.flatnonzero(np.diff(above) == -1) - 1
        if any(float(t[b] - t[a]) + step >= hold_s - 1e-9 for a, b in zip(starts, ends, strict=True)):
            return value
    return SAFE
