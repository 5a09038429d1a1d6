"""Site zones (crosswalks, approaches, …) and the movement of each road user.

Zones come from the site file's ``zones`` list (plan metres). A road user's *movement* is where
it came from and how it turned:

* approach: the name of the first ``approach`` zone that contains one of its positions (in time
  order), else the compass direction of travel at entry: ``EB`` (heading within 45° of east),
  ``NB``, ``WB``, ``SB``.
* turn: the net change of its direction of travel, ``exit - entry`` in degrees, counter-clockwise
  positive (so a left turn is positive). The direction of travel is unwrapped over the rows moving
  at >= 1 m/s (all rows if fewer than two move); entry and exit are its means over the first and
  the last second of those rows. Classified by :func:`movement_label` with the study's turn
  thresholds.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.geometry import points_in_polygon as geometry_points_in_polygon

from ._types import PEDESTRIAN, BoolArray, FloatArray
from .kinematics import hold_heading, wrap_deg
from .trajectories import Trajectories

ZONE_KINDS = ("crosswalk", "sidewalk", "roadway", "approach")
#: Which zone names a conflict point that lies in several: the first kind in this order wins.
ZONE_PRIORITY = ("crosswalk", "roadway", "approach", "sidewalk")
#: Rows slower than this (m/s) do not count for the entry and exit directions.
MOVEMENT_MIN_SPEED = 1.0


@dataclass(frozen=True, eq=False)
class Zone:
    """A named polygon of the site. ``polygon`` is (M, 2) plan metres, M >= 3."""

    name: str
    kind: str
    polygon: FloatArray

    def __post_init__(self) -> None:
        if self.kind not in ZONE_KINDS:
            raise ValueError(f"Zone {self.name!r}: kind must be one of {', '.join(ZONE_KINDS)}, not {self.kind!r}.")
        if np.asarray(self.polygon).ndim != 2 or len(self.polygon) < 3:
            raise ValueError(f"Zone {self.name!r}: a polygon needs at least 3 [x, y] points.")

    def contains(self, points: FloatArray) -> BoolArray:
        """(N,) whether each of ``points`` (N, 2) lies inside (even–odd rule)."""
        return points_in_polygon(points, self.polygon)


def zones_from_site(site: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> tuple[Zone, ...]:
    """Zones of a site file (its parsed JSON, or just its ``zones`` list)."""
    items: Iterable[Mapping[str, Any]] = site.get("zones", []) if isinstance(site, Mapping) else site
    return tuple(Zone(str(z["name"]), str(z["kind"]), np.asarray(z["polygon"], dtype=np.float64)) for z in items)


def points_in_polygon(points: FloatArray, polygon: FloatArray) -> BoolArray:
    """(N,) even–odd test of ``points`` (N, 2) against ``polygon`` (M, 2), edges inside (the calibration core's)."""
    return geometry_points_in_polygon(polygon, np.asarray(points, dtype=np.float64).reshape(-1, 2))


def zone_at(x: float, y: float, zones: Sequence[Zone]) -> str:
    """Name of the zone containing ``(x, y)`` (by :data:`ZONE_PRIORITY`), or ``""``."""
    if not np.isfinite(x) or not np.isfinite(y):
        return ""
    point = np.array([[x, y]])
    for kind in ZONE_PRIORITY:
        for zone in zones:
            if zone.kind == kind and zone.contains(point)[0]:
                return zone.name
    return ""


def compass(heading_deg: float) -> str:
    """``EB``, ``NB``, ``WB`` or ``SB``: the direction of travel (0° = east, counter-clockwise)."""
    return ("EB", "NB", "WB", "SB")[int(np.mod(heading_deg + 45.0, 360.0) // 90.0) % 4]


@dataclass(frozen=True)
class Movement:
    """How a road user moved through the site (see the module docstring).

    Attributes:
        approach: approach zone name, or compass direction of entry (``EB``, …).
        entry_heading_deg, exit_heading_deg: directions of travel at entry and exit.
        turn_deg: net heading change ``exit - entry`` (unwrapped), counter-clockwise positive.
    """

    approach: str
    entry_heading_deg: float
    exit_heading_deg: float
    turn_deg: float


def track_movement(traj: Trajectories, k: int, zones: Sequence[Zone]) -> Movement:
    """The movement of track ``k``."""
    rows = traj.rows(k)
    vx, vy = traj.vx[rows], traj.vy[rows]
    direction = hold_heading(vx, vy, np.array([0, len(vx)]), fallback=traj.heading_rad[rows])
    moving = np.flatnonzero(np.hypot(vx, vy) >= MOVEMENT_MIN_SPEED)
    use = moving if len(moving) >= 2 else np.arange(len(vx))
    unwrapped = np.degrees(np.unwrap(direction[use]))
    span = max(1, round(1.0 / traj.dt))
    entry = float(np.mean(unwrapped[:span]))
    exit_ = float(np.mean(unwrapped[-span:]))
    approach = ""
    approaches = [z for z in zones if z.kind == "approach"]
    if approaches:
        pts = np.column_stack([traj.x[rows], traj.y[rows]])
        first = {z.name: np.flatnonzero(z.contains(pts)) for z in approaches}
        hits = [(int(idx[0]), name) for name, idx in first.items() if len(idx)]
        approach = min(hits)[1] if hits else ""
    entry_w = float(wrap_deg(entry))
    return Movement(approach or compass(entry_w), entry_w, float(wrap_deg(exit_)), exit_ - entry)


def movement_label(movement: Movement, category: int, *, turn_min_deg: float, u_turn_min_deg: float) -> str:
    """``"EB right"``, ``"NB through"``, ``"WB left"``, ``"SB u-turn"``; pedestrians ``"walk NB"``."""
    if category == PEDESTRIAN:
        return f"walk {compass(movement.entry_heading_deg)}"
    turn = movement.turn_deg
    if abs(turn) >= u_turn_min_deg:
        kind = "u-turn"
    elif abs(turn) < turn_min_deg:
        kind = "through"
    else:
        kind = "left" if turn > 0 else "right"
    return f"{movement.approach} {kind}"
