"""Exposure and conflict rates: conflicts per 1,000 entering vehicles, pedestrian conflicts per 1,000 crossing
pedestrians and per turning vehicles × crossing pedestrians of one movement pair (pure pandas; no Django).

The inputs are two tables of one study, on one clock (seconds):

* **conflicts**: the conflicts file's columns (``t_min_ttc, x, y, conflict_type, first_class, second_class,
  first_movement, second_movement, severity, zone``); which rows count (the conflict list, a review scope) is
  the caller's choice: every row given is counted.
* **counts**: the counts file's rows (:data:`.counts.COUNT_COLUMNS`, ``interval_start`` in seconds): the
  exposure. Both come from the same trajectories, so the counts' observed time is the conflicts' too.

Definitions (docs/measures.md, "Exposure and breakdowns"):

* **Entering vehicles**: every vehicle and cyclist the counts counted (the rows that are not crosswalk
  crossings, ``unassigned`` included) — the road users of the conflicts other than pedestrians.
* **Crossing pedestrians** of a crosswalk: its crossings in the counts (``crosswalk:<name>:<direction>``,
  every direction and ``unassigned``).
* **A conflict's movements** (:func:`conflict_movements`). A vehicle's or cyclist's movement name
  (``EB through, lane 2``, or the engineer's name of a site movement) is read as its movement label
  ``<approach> <turn>`` (``labels``: name → label, the site's movements; else the name without its
  ``, lane n``), which is the counts' approach × movement. A pedestrian conflict's crosswalk is the
  conflict's ``zone`` when that is a crosswalk (the zone of the conflict point, crosswalk first, else the
  zone the pedestrian was in at the minimum TTC: ``classify.conflict_row``); otherwise the conflict is
  *off the crosswalks*, and no crossing count is its exposure. Its pedestrian's direction is the ``walk NB``
  of its movement.
* **Movement pair**: for a pedestrian conflict the vehicle's movement (``movement_a``) and the crosswalk
  (``movement_b``); for two vehicles their two movements in alphabetical order (``NB left`` × ``SB through``
  whichever came first).
* **Pair exposure** of a pedestrian pair in an interval: the vehicles of its movement counted in that
  interval × the crossings of its crosswalk counted in it (10 turning × 20 crossing = 200); over a study,
  the sum over its intervals. Its rate is conflicts per 1,000 of that sum.
* **No rate from a short observation**: below ``min_rate_hours`` (the summary's rule,
  ``conflicts.rates.MIN_RATE_HOURS``, 1 hour) of counts, no rate is given (``per_1000`` NaN): the conflicts
  and the exposure are, with the note :data:`TOO_SHORT`. A rate with no exposure (nothing counted) is not
  given either (:data:`NO_EXPOSURE`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping, Sequence
from typing import Final

import numpy as np
import pandas as pd

from ._types import CLASS_CATEGORY, PEDESTRIAN
from .classify import SEVERITIES
from .conflicts_file import overlap_s
from .counts import TURNS, UNASSIGNED

#: Rates are per this many road users (or vehicle × pedestrian pairs).
PER: Final[float] = 1000.0
#: The prefix of a pedestrian movement in the counts (``crosswalk:<name>:<direction>``).
CROSSWALK_PREFIX: Final[str] = "crosswalk:"
#: ``movement_b`` of a pedestrian conflict whose zone is no crosswalk.
OFF_CROSSWALK: Final[str] = "off the crosswalks"
#: One row per conflict (:func:`conflict_movements`).
MOVEMENT_COLUMNS: Final[tuple[str, ...]] = (
    "t", "x", "y", "conflict_type", "severity", "pedestrian", "movement_a", "movement_b", "approach", "turn",
    "crosswalk", "walk",
)  # fmt: skip
#: The rates table (:func:`exposure_rates`).
RATE_COLUMNS: Final[tuple[str, ...]] = (
    "measure", "conflicts", "exposure", "exposure_of", "per_1000", "observed_s", "note",
)  # fmt: skip
#: The notes of a rate that is not given.
TOO_SHORT: Final[str] = "observed less than {hours:g} h: too short for a rate"
NO_EXPOSURE: Final[str] = "no exposure counted"
_LANE = re.compile(r",\s*lane\s+\d+\s*$")


def crosswalk_parts(movement: str) -> tuple[str, str]:
    """``("Crosswalk N", "EB")`` of a counts movement ``crosswalk:Crosswalk N:EB`` (a name may hold colons)."""
    name, _, direction = movement.removeprefix(CROSSWALK_PREFIX).rpartition(":")
    return name, direction


def movement_key(name: str, labels: Mapping[str, str] | None = None) -> tuple[str, str]:
    """``(approach, turn)`` of a vehicle's movement name in the conflicts (module docstring): ``("EB",
    "through")`` of ``EB through, lane 2``; ``("", "unassigned")`` of no name; ``(name, "")`` of a name that
    is no movement label (a renamed movement the site no longer has)."""
    text = (labels or {}).get(name) or _LANE.sub("", name.strip())
    approach, _, turn = text.strip().rpartition(" ")
    if not text.strip():
        return "", UNASSIGNED
    if approach and turn in TURNS:
        return approach.strip(), turn
    return text.strip(), ""


def _is_pedestrian(cls: object) -> bool:
    return CLASS_CATEGORY.get(str(cls)) == PEDESTRIAN


def _walk(movement: object) -> str:
    """``NB`` of a pedestrian's movement ``walk NB`` ("" if it is not one)."""
    text = str(movement or "")
    return text.removeprefix("walk ").strip() if text.startswith("walk ") else ""


def conflict_movements(
    conflicts: pd.DataFrame, *, crosswalks: Collection[str], labels: Mapping[str, str] | None = None
) -> pd.DataFrame:
    """One row per conflict (:data:`MOVEMENT_COLUMNS`, the conflicts' order) with its movement pair.

    Args:
        conflicts: the conflicts (module docstring).
        crosswalks: the names of the site's crosswalk zones.
        labels: movement name → movement label (``"EB through, lane 2"`` → ``"EB through"``; the site's
            movements); a name not in it is read as a label without its lane.

    Returns:
        ``t`` (s), ``x, y`` (plan m), ``conflict_type``, ``severity``, ``pedestrian`` (bool), ``movement_a``,
        ``movement_b`` (module docstring), and for a pedestrian conflict its vehicle's ``approach``, ``turn``,
        its ``crosswalk`` ("" off the crosswalks) and the pedestrian's ``walk`` (``NB``; "" otherwise).
    """
    names = set(crosswalks)
    rows: list[tuple[object, ...]] = []
    for c in conflicts.to_dict("records"):
        first_ped, second_ped = _is_pedestrian(c["first_class"]), _is_pedestrian(c["second_class"])
        if first_ped or second_ped:
            vehicle = c["second_movement"] if first_ped else c["first_movement"]
            walker = c["first_movement"] if first_ped else c["second_movement"]
            approach, turn = movement_key(str(vehicle or ""), labels) if not (first_ped and second_ped) else ("", "")
            zone = str(c.get("zone") or "")
            crosswalk = zone if zone in names else ""
            a = f"{approach} {turn}".strip() if approach or turn else "pedestrian"
            rows.append((c["t_min_ttc"], c["x"], c["y"], c["conflict_type"], c["severity"], True, a,
                         crosswalk or OFF_CROSSWALK, approach, turn, crosswalk, _walk(walker)))  # fmt: skip
            continue
        a, b = sorted(" ".join(p for p in movement_key(str(m or ""), labels) if p) for m in
                      (c["first_movement"], c["second_movement"]))  # fmt: skip
        rows.append((c["t_min_ttc"], c["x"], c["y"], c["conflict_type"], c["severity"], False, a, b, "", "", "", ""))
    table = pd.DataFrame(rows, columns=list(MOVEMENT_COLUMNS))
    return table.astype({"t": float, "x": float, "y": float, "pedestrian": bool})


def intervals(counts: pd.DataFrame) -> pd.Series:
    """The counts' intervals: observed seconds (``interval_s``) indexed by ``interval_start`` (s), in order."""
    grid = counts.drop_duplicates("interval_start").set_index("interval_start")["interval_s"].astype(float)
    return grid.sort_index()


def less_excluded(counts: pd.DataFrame, excluded_s: Sequence[tuple[float, float]]) -> pd.DataFrame:
    """``counts`` with each interval's observed seconds (``interval_s``) less its seconds inside ``excluded_s``
    (``(start, end)`` periods of the study clock, s: the footage checks' unusable time), so every rate per hour
    of them uses the usable time. The counts themselves are kept: a road user counted in a dark minute was there.
    Nothing excluded, or no counts: ``counts`` itself."""
    if not len(excluded_s) or not len(counts):
        return counts
    start = counts["interval_start"].to_numpy(dtype=float)
    length = counts["interval_s"].to_numpy(dtype=float)
    usable = [max(0.0, n - overlap_s(s, s + n, excluded_s)) for s, n in zip(start, length, strict=True)]
    return counts.assign(interval_s=np.asarray(usable, dtype=float))


def observed_s(counts: pd.DataFrame) -> float:
    """Seconds observed: the sum of the counts' intervals' observed seconds (0 for an empty table)."""
    return float(intervals(counts).sum()) if len(counts) else 0.0


def _is_crossing(counts: pd.DataFrame) -> pd.Series:
    return counts["movement"].astype(str).str.startswith(CROSSWALK_PREFIX)


def vehicle_volumes(counts: pd.DataFrame) -> pd.Series:
    """Entering vehicles and cyclists per ``(interval_start, approach, turn)`` (all classes summed)."""
    vehicles = counts[~_is_crossing(counts)]
    return vehicles.groupby(["interval_start", "approach", "movement"])["count"].sum().astype(np.int64)


def crossing_volumes(counts: pd.DataFrame) -> pd.Series:
    """Pedestrian crossings per ``(interval_start, crosswalk)`` (every direction summed)."""
    crossings = counts[_is_crossing(counts)]
    names = crossings["movement"].astype(str).map(lambda m: crosswalk_parts(m)[0])
    return crossings.assign(crosswalk=names).groupby(["interval_start", "crosswalk"])["count"].sum().astype(np.int64)


def crosswalk_names(counts: pd.DataFrame) -> list[str]:
    """The crosswalks in the counts, sorted."""
    return sorted({crosswalk_parts(str(m))[0] for m in counts["movement"] if str(m).startswith(CROSSWALK_PREFIX)})


def rate_of(conflicts: int, exposure: float, hours: float, *, min_rate_hours: float) -> tuple[float, str]:
    """``(conflicts per 1,000 of exposure, "")``, or ``(nan, why not)`` (module docstring)."""
    if not (math.isfinite(hours) and hours >= min_rate_hours):
        return float("nan"), TOO_SHORT.format(hours=min_rate_hours)
    if not (math.isfinite(exposure) and exposure > 0):
        return float("nan"), NO_EXPOSURE
    return PER * conflicts / exposure, ""


def exposure_rates(movements: pd.DataFrame, counts: pd.DataFrame, *, min_rate_hours: float = 1.0) -> pd.DataFrame:
    """The study's rates (:data:`RATE_COLUMNS`): all, serious and vehicle–vehicle conflicts per 1,000 entering
    vehicles; pedestrian conflicts on the crosswalks per 1,000 crossing pedestrians, in all and per
    crosswalk; and, when there are any, the pedestrian conflicts off the crosswalks (no exposure).

    Args:
        movements: the conflicts as :func:`conflict_movements` gives them.
        counts: the counts table (module docstring).
        min_rate_hours: no rate from fewer hours of counts (the summary's rule).

    Returns:
        one row per measure: ``measure`` (words), ``conflicts``, ``exposure`` (road users; NaN when none is
        counted for it), ``exposure_of`` (words), ``per_1000`` (NaN when not given), ``observed_s`` and
        ``note`` (why no rate; "" when one is given).
    """
    seconds = observed_s(counts)
    hours = seconds / 3600.0
    entering = float(vehicle_volumes(counts).sum())
    crossings = crossing_volumes(counts).groupby(level="crosswalk").sum()
    ped = movements[movements["pedestrian"]]
    on = ped[ped["crosswalk"] != ""]
    rows: list[tuple[object, ...]] = []

    def add(measure: str, n: int, exposure: float, of: str) -> None:
        rate, note = rate_of(n, exposure, hours, min_rate_hours=min_rate_hours)
        rows.append((measure, n, exposure, of, rate, seconds, note))

    add("all conflicts", len(movements), entering, "entering vehicles")
    add("serious conflicts", int((movements["severity"] == SEVERITIES[0]).sum()), entering, "entering vehicles")
    add("vehicle-vehicle conflicts", int((~movements["pedestrian"]).sum()), entering, "entering vehicles")
    add("pedestrian conflicts on the crosswalks", len(on), float(crossings.sum()), "crossing pedestrians")
    for name in sorted({*crossings.index.astype(str), *on["crosswalk"].astype(str)}):
        n = int((on["crosswalk"] == name).sum())
        add(f"pedestrian conflicts on {name}", n, float(crossings.get(name, 0)), f"crossings of {name}")
    off = len(ped) - len(on)
    if off:
        rows.append(("pedestrian conflicts off the crosswalks", off, float("nan"), "", float("nan"), seconds,
                     "pedestrians off the crosswalks are not counted: no exposure"))  # fmt: skip
    table = pd.DataFrame(rows, columns=list(RATE_COLUMNS))
    return table.astype({"conflicts": np.int64, "exposure": float, "per_1000": float, "observed_s": float})


def interval_of(t: pd.Series, interval_s: float) -> pd.Series:
    """The start (s) of the interval ``[k·I, (k+1)·I)`` each time ``t`` (s) falls in."""
    return np.floor(t.astype(float) / interval_s) * interval_s
