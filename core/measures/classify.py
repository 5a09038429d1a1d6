"""Which interactions are conflicts, how severe, of which type: thresholds only, no recomputation.

Severity (SSAM): ``serious`` when min TTC <= ``ttc_serious_s`` (1.0 s), ``conflict`` when
<= ``ttc_conflict_s`` (1.5 s); above that the interaction is not a conflict.

Conflict period: the maximal run of consecutive valid ticks with TTC <= ``ttc_conflict_s`` that
contains the min-TTC tick (SSAM: from TTC first falling below the threshold until it rises above
it). On it:

* CSP / CEP: each road user's position at the first / last tick of the period.
* MaxS: the larger of the two road users' maximum speeds over the period (m/s).
* DR: the second road user's first acceleration <= ``-braking_threshold_mps2`` in the period (its
  initial braking); if it did not brake that hard, its lowest acceleration in the period. Signed
  m/s², negative = deceleration (SSAM).
* MaxD: the second road user's lowest acceleration in the period (signed m/s²).
* cameras: the cameras that saw either road user during the period.

PET is reported when at most ``pet_window_s`` (5 s) and empty otherwise.

Type: ``pedestrian`` when a pedestrian is involved. Two vehicles (or cyclists) that both follow learned
movements (:mod:`.movements`) — or, on no learned path, whose tracks both travel 15 m or more, so that their
movements (entry and turn, :func:`~.zones.track_movement`) are known — are typed from their movements
(:func:`movement_conflict_type`): by how
their entry directions relate — the same approach (within 45°): ``rear_end`` when, at the minimum, the
second is within half a lane (:data:`SAME_LANE_M`) of the first's line of travel, else ``lane_change``;
opposite approaches (over 135° apart): ``left_turn`` when either turns left (left turn against opposing
traffic), else ``head_on`` when, at the minimum, the second is within half a lane of the first's line of
entry (one of them is in the other's lane), else ``sideswipe_opposite`` (each in its own lane: the
straight-line paths meet only where a velocity swung across the centre line; MMUCC's "sideswipe, opposite
direction"); crossing approaches: ``crossing``, unless at the minimum they travel within
``rear_end_max_deg`` of each other (one has turned into the other's street: ``rear_end`` or
``lane_change`` as for one approach). The movements type the pair whatever the TTC's prediction.
Otherwise (a road user whose movement is not known) SSAM's angle rule (:func:`angle_conflict_type`): by the absolute
conflict angle ``|a|``, opposing directions when ``|a| >= head_on_min_deg`` (150°: ``head_on`` when, at the
minimum, the second is within half a lane of the first's line of entry, else ``sideswipe_opposite``, as for the
movements; SSAM itself calls every such pair head-on), ``crossing`` when ``|a| > crossing_min_deg`` (85°),
``rear_end`` when ``|a| < rear_end_max_deg`` (30°), ``lane_change`` in between.
Movements: :func:`~.zones.movement_label`.
Zone: the zone containing the conflict point (:func:`~.zones.zone_at`); for pedestrian conflicts
outside every zone, the zone containing the pedestrian at the min-TTC tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from ._types import PEDESTRIAN
from .conflicts_file import FLAG_COLUMNS
from .indicators import InteractionIndicators, RoadUserSeries
from .kinematics import wrap_deg
from .settings import ConflictSettings
from .support import flag_support
from .zones import Zone, movement_label, zone_at

CONFLICT_TYPES = ("rear_end", "crossing", "lane_change", "head_on", "left_turn", "sideswipe_opposite", "pedestrian")
#: Half a lane (m): a road user this close to another's line of travel is in its lane.
SAME_LANE_M = 1.75
SEVERITIES = ("serious", "conflict")


def severity(min_ttc: float, settings: ConflictSettings) -> str:
    """``"serious"``, ``"conflict"`` or ``""`` (not a conflict) for a minimum TTC in seconds."""
    if min_ttc <= settings.ttc_serious_s:
        return "serious"
    if min_ttc <= settings.ttc_conflict_s:
        return "conflict"
    return ""


def conflict_type(angle_deg: float, first_category: int, second_category: int, settings: ConflictSettings) -> str:
    """The conflict type (see the module docstring); ``"unclassified"`` without an angle."""
    if PEDESTRIAN in (first_category, second_category):
        return "pedestrian"
    if not np.isfinite(angle_deg):
        return "unclassified"
    a = abs(angle_deg)
    if a >= settings.head_on_min_deg:
        return "head_on"
    if a > settings.crossing_min_deg:
        return "crossing"
    if a < settings.rear_end_max_deg:
        return "rear_end"
    return "lane_change"


def movement_conflict_type(ind: InteractionIndicators, settings: ConflictSettings) -> str | None:
    """The type of a vehicle pair from the movements both follow (module docstring): learned movement paths, or
    without them the movements (entry and turn) of two tracks that each travel 15 m or more; None otherwise (the
    angle rule applies) or when the pair has no minimum."""
    first, second = ind.first, ind.second
    on_paths = first.path >= 0 and second.path >= 0
    if not (on_paths or (first.travels and second.travels)) or ind.i_min < 0:
        return None
    entries = abs(float(wrap_deg(second.movement.entry_heading_deg - first.movement.entry_heading_deg)))
    if entries > 135.0:
        if max(first.movement.turn_deg, second.movement.turn_deg) >= settings.turn_min_deg:
            return "left_turn"
        # Across the first's direction of entry, not of travel: a swung velocity is what brought them together.
        lateral = _lateral_m(ind, np.radians(first.movement.entry_heading_deg))
        return "head_on" if lateral <= SAME_LANE_M else "sideswipe_opposite"
    if entries >= 45.0 and abs(ind.conflict_angle_deg) >= settings.rear_end_max_deg:
        return "crossing"
    lateral = _lateral_m(ind, np.radians(first.direction_deg[ind.i_min]))
    return "rear_end" if lateral <= SAME_LANE_M else "lane_change"


def angle_conflict_type(ind: InteractionIndicators, settings: ConflictSettings) -> str:
    """SSAM's angle rule (:func:`conflict_type`), except that an opposing pair is ``head_on`` only when, at the
    minimum, the second is within half a lane of the first's line of entry; else ``sideswipe_opposite`` (each in
    its own lane, as for the movements: only a swung velocity brought them together)."""
    kind = conflict_type(ind.conflict_angle_deg, ind.first.category, ind.second.category, settings)
    entry = ind.first.movement.entry_heading_deg
    if kind == "head_on" and ind.i_min >= 0 and np.isfinite(entry):
        return "head_on" if _lateral_m(ind, np.radians(entry)) <= SAME_LANE_M else "sideswipe_opposite"
    return kind


def _lateral_m(ind: InteractionIndicators, heading_rad: float) -> float:
    """How far (m) the second road user is from the first's line along ``heading_rad``, at the minimum."""
    i = ind.i_min
    dx, dy = ind.second.x[i] - ind.first.x[i], ind.second.y[i] - ind.first.y[i]
    return float(abs(np.cos(heading_rad) * dy - np.sin(heading_rad) * dx))


def _label(user: RoadUserSeries, settings: ConflictSettings) -> str:
    """The name of the movement path the road user follows, else its movement label (entry and turn)."""
    return user.path_name or movement_label(
        user.movement, user.category, turn_min_deg=settings.turn_min_deg, u_turn_min_deg=settings.u_turn_min_deg
    )


def _cameras(users: Sequence[RoadUserSeries], sl: slice) -> str:
    names: set[str] = set()
    for user in users:
        if user.cameras is not None:
            for cell in user.cameras[sl]:
                if isinstance(cell, str):
                    names.update(n.strip() for n in cell.split(";") if n.strip())
    return ";".join(sorted(names))


def conflict_row(
    ind: InteractionIndicators, settings: ConflictSettings, zones: Sequence[Zone]
) -> dict[str, Any] | None:
    """The row of a flagged interaction under ``settings`` (:data:`~.conflicts_file.FLAG_COLUMNS`: the conflicts
    file's columns, its evidence, ``listing`` and ``reason`` of :mod:`.support`), or None if it is no flag."""
    level = severity(ind.min_ttc, settings)
    period = ind.conflict_period(settings.ttc_conflict_s)
    if not level or period is None:
        return None
    sl = slice(period[0], period[1] + 1)
    first, second = ind.first, ind.second
    accel = second.accel[sl]
    braking = np.flatnonzero(accel <= -settings.braking_threshold_mps2)
    zone = zone_at(ind.x, ind.y, zones)
    if not zone:
        for user in (first, second):
            if user.category == PEDESTRIAN:
                zone = zone or zone_at(float(user.x[ind.i_min]), float(user.y[ind.i_min]), zones)
    frame = int(ind.frame[ind.i_min])
    return {
        "t_min_ttc": ind.t_min_ttc,
        "x": ind.x,
        "y": ind.y,
        "conflict_type": ("pedestrian" if PEDESTRIAN in (first.category, second.category) else None)
        or movement_conflict_type(ind, settings)
        or angle_conflict_type(ind, settings),
        "first_id": first.track_id,
        "second_id": second.track_id,
        "ttc": ind.min_ttc,
        "pet": ind.pet.pet if ind.pet.pet <= settings.pet_window_s else np.nan,
        "max_s": float(max(first.speed[sl].max(), second.speed[sl].max())),
        "delta_s": ind.delta_s,
        "dr": float(accel[braking[0]] if len(braking) else accel.min()),
        "max_d": float(accel.min()),
        "conflict_id": f"{first.track_id}-{second.track_id}-{frame}",
        "first_class": first.cls,
        "second_class": second.cls,
        "first_movement": _label(first, settings),
        "second_movement": _label(second, settings),
        "severity": level,
        "zone": zone,
        "cameras": _cameras((first, second), sl),
        "review_status": "pending",
        "frame": frame,
        "t_start": float(ind.t[period[0]]),
        "t_end": float(ind.t[period[1]]),
        "conflict_angle": ind.conflict_angle_deg,
        "drac": ind.max_drac,
        "first_speed": ind.speed_first,
        "second_speed": ind.speed_second,
        "ttc_point": ind.min_ttc_point,
        "first_csp_x": float(first.x[period[0]]),
        "first_csp_y": float(first.y[period[0]]),
        "first_cep_x": float(first.x[period[1]]),
        "first_cep_y": float(first.y[period[1]]),
        "second_csp_x": float(second.x[period[0]]),
        "second_csp_y": float(second.y[period[0]]),
        "second_cep_x": float(second.x[period[1]]),
        "second_cep_y": float(second.y[period[1]]),
    } | flag_support(ind, period, settings)


def classify(
    indicators: Sequence[InteractionIndicators], settings: ConflictSettings, zones: Sequence[Zone] = ()
) -> pd.DataFrame:
    """Every flag (columns :data:`~.conflicts_file.FLAG_COLUMNS`), ordered by time; ``listing`` says which list."""
    rows = [row for ind in indicators if (row := conflict_row(ind, settings, zones)) is not None]
    df = pd.DataFrame(rows, columns=list(FLAG_COLUMNS))
    return df.sort_values(["t_min_ttc", "conflict_id"], kind="stable").reset_index(drop=True)
