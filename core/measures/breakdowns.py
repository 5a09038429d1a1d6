"""Conflicts broken down: by movement pair (with each pair's exposure), by interval (time of day), by type ×
severity; and the breakdown file (pure pandas; no Django).

The conflicts come as :func:`.exposure.conflict_movements` gives them (one row per conflict, its movement pair)
and the exposure as the counts table (:data:`.counts.COUNT_COLUMNS`, ``interval_start`` in seconds); the
definitions are :mod:`.exposure`'s (docs/measures.md, "Exposure and breakdowns").

* **By movement pair and interval** (:func:`pair_intervals`, the breakdown file): one row per interval × pair
  (conflict type, ``movement_a``, ``movement_b``) that had a conflict in the study, in every interval of the
  counts, zeros included (as in the counts file, a missing row never stands for a zero); the conflicts by
  severity, ``volume_a`` (the vehicles of ``movement_a`` counted in the interval), ``volume_b`` (of
  ``movement_b``: its vehicles, or the crossings of its crosswalk) and, for a pedestrian pair on a
  crosswalk, ``pair_exposure = volume_a × volume_b``.
* **By movement pair** (:func:`by_movement_pair`): the same summed over the study, its rate per 1,000 of the
  pair exposure (by the rule of :func:`.exposure.rate_of`), the conflicts' mean place (plan m) and the
  pedestrians' most frequent direction, busiest pair first.
* **By interval** (:func:`by_interval`): conflicts by severity per interval of the counts, with the entering
  vehicles and crossing pedestrians of the interval.
* **By type × severity** (:func:`by_type_severity`).
"""

from __future__ import annotations

import datetime as dt
import io
from collections.abc import Sequence
from typing import Final

import numpy as np
import pandas as pd

from ..spreadsheet import spreadsheet_safe
from .classify import CONFLICT_TYPES, SEVERITIES
from .exposure import (
    OFF_CROSSWALK,
    crossing_volumes,
    interval_of,
    intervals,
    observed_s,
    rate_of,
    vehicle_volumes,
)

PAIR_KEY: Final[tuple[str, ...]] = ("conflict_type", "movement_a", "movement_b")
#: The breakdown file's columns (:func:`pair_intervals`), in order.
BREAKDOWN_COLUMNS: Final[tuple[str, ...]] = (
    "interval_start", "interval_s", *PAIR_KEY, *SEVERITIES, "total", "volume_a", "volume_b", "pair_exposure",
)  # fmt: skip
#: The movement-pair table (:func:`by_movement_pair`).
PAIR_COLUMNS: Final[tuple[str, ...]] = (
    *PAIR_KEY, "pedestrian", *SEVERITIES, "total", "volume_a", "volume_b", "pair_exposure", "per_1000", "note",
    "x", "y", "walk",
)  # fmt: skip
#: The time-of-day table (:func:`by_interval`).
INTERVAL_COLUMNS: Final[tuple[str, ...]] = (
    "interval_start", "interval_s", *SEVERITIES, "total", "entering_vehicles", "crossing_pedestrians",
)  # fmt: skip
#: The type × severity table (:func:`by_type_severity`); its last row is ``all``.
TYPE_COLUMNS: Final[tuple[str, ...]] = ("conflict_type", *SEVERITIES, "total")


def _pairs(movements: pd.DataFrame) -> pd.DataFrame:
    """Each pair of ``movements`` once, with what places it in the counts: ``pedestrian``, ``approach``,
    ``turn`` and ``crosswalk`` (of its first conflict: they are the same for every conflict of a pair)."""
    return movements.drop_duplicates(list(PAIR_KEY))[[*PAIR_KEY, "pedestrian", "approach", "turn", "crosswalk"]]


def _split(label: str) -> tuple[str, str]:
    approach, _, turn = label.rpartition(" ")
    return approach, turn


def pair_intervals(movements: pd.DataFrame, counts: pd.DataFrame, interval_s: float) -> pd.DataFrame:
    """The breakdown file's rows (:data:`BREAKDOWN_COLUMNS`; module docstring).

    Args:
        movements: the conflicts (:func:`.exposure.conflict_movements`).
        counts: the counts table (seconds).
        interval_s: the counts' interval length, seconds (> 0): a conflict at ``t`` is in the interval
            ``floor(t / I) · I``.
    """
    grid = intervals(counts)
    placed = movements.assign(interval_start=interval_of(movements["t"], interval_s))
    extra = sorted(set(placed["interval_start"]) - set(grid.index))  # outside the counts: kept, not observed
    starts = pd.DataFrame({"interval_start": sorted([*grid.index, *extra])}, dtype=float)
    starts["interval_s"] = starts["interval_start"].map(grid.to_dict()).astype(float)
    pairs = _pairs(movements).reset_index(drop=True)
    ped = pairs["pedestrian"].astype(bool)
    a_keys = [_split(str(m)) for m in pairs["movement_a"]]
    b_keys = [_split(str(m)) for m in pairs["movement_b"]]
    lookup = pairs[list(PAIR_KEY)].assign(
        a_approach=[k[0] for k in a_keys], a_turn=[k[1] for k in a_keys],
        b_approach=[k[0] for k in b_keys], b_turn=[k[1] for k in b_keys],
        crosswalk=pairs["crosswalk"], pedestrian=ped,
        a_known=~ped | (pairs["turn"] != ""), b_known=~ped | (pairs["crosswalk"] != ""),
    )  # fmt: skip
    grid_rows = starts.merge(lookup, how="cross")
    vehicles = vehicle_volumes(counts).rename("v").reset_index()
    vehicles.columns = ["interval_start", "approach", "turn", "v"]
    crossings = crossing_volumes(counts).rename("p").reset_index()
    for side, name in (("a", "volume_a"), ("b", "volume_b_vehicles")):
        renamed = vehicles.rename(columns={"approach": f"{side}_approach", "turn": f"{side}_turn", "v": name})
        grid_rows = grid_rows.merge(renamed, on=["interval_start", f"{side}_approach", f"{side}_turn"], how="left")
    crossings = crossings.rename(columns={"p": "volume_b_crossings"})
    grid_rows = grid_rows.merge(crossings, on=["interval_start", "crosswalk"], how="left")
    volume_a = grid_rows["volume_a"].astype(float).fillna(0.0)
    volume_b = np.where(grid_rows["pedestrian"], grid_rows["volume_b_crossings"], grid_rows["volume_b_vehicles"])
    volume_b = pd.Series(volume_b, index=grid_rows.index, dtype=float).fillna(0.0)
    grid_rows["volume_a"] = volume_a.where(grid_rows["a_known"])
    grid_rows["volume_b"] = volume_b.where(grid_rows["b_known"])
    known = grid_rows["pedestrian"] & grid_rows["a_known"] & grid_rows["b_known"]
    grid_rows["pair_exposure"] = (grid_rows["volume_a"] * grid_rows["volume_b"]).where(known)
    tally = placed.groupby(["interval_start", *PAIR_KEY, "severity"]).size().unstack("severity")
    tally = tally.reindex(columns=list(SEVERITIES)).fillna(0)
    tally["total"] = placed.groupby(["interval_start", *PAIR_KEY]).size()
    table = grid_rows.merge(tally.reset_index(), on=["interval_start", *PAIR_KEY], how="left")
    ints = {s: np.int64 for s in (*SEVERITIES, "total")}
    table[list(ints)] = table[list(ints)].fillna(0)
    floats = {c: float for c in ("interval_start", "interval_s", "volume_a", "volume_b", "pair_exposure")}
    return table[list(BREAKDOWN_COLUMNS)].astype({**floats, **ints})


def _common(values: pd.Series) -> str:
    """The most frequent non-empty text of ``values`` (the first of ties), "" when none."""
    texts = [str(v) for v in values if str(v)]
    return max(dict.fromkeys(texts), key=texts.count) if texts else ""


def by_movement_pair(
    movements: pd.DataFrame, counts: pd.DataFrame, interval_s: float, *, min_rate_hours: float = 1.0
) -> pd.DataFrame:
    """The conflicts by movement pair over the study (:data:`PAIR_COLUMNS`; module docstring): most conflicts
    first, then by type and movements. ``volume_a``, ``volume_b`` and ``pair_exposure`` are the sums of
    :func:`pair_intervals`' (NaN where they do not apply); ``per_1000`` is the pair rate, NaN with a ``note``
    where it is not given; ``x``, ``y`` the conflicts' mean place."""
    per_interval = pair_intervals(movements, counts, interval_s)
    if not len(movements):
        return pd.DataFrame({c: pd.Series(dtype=object) for c in PAIR_COLUMNS})
    hours = observed_s(counts) / 3600.0
    sums = per_interval.groupby(list(PAIR_KEY), sort=False)[[*SEVERITIES, "total"]].sum()
    volumes = per_interval.groupby(list(PAIR_KEY), sort=False)[["volume_a", "volume_b", "pair_exposure"]].sum(
        min_count=1
    )
    places = movements.groupby(list(PAIR_KEY), sort=False).agg(
        pedestrian=("pedestrian", "first"), x=("x", "mean"), y=("y", "mean"), walk=("walk", _common)
    )
    table = sums.join(volumes).join(places).reset_index()
    rated = [
        rate_of(int(n), float(e), hours, min_rate_hours=min_rate_hours) if ped and b != OFF_CROSSWALK else
        (float("nan"), "")
        for n, e, ped, b in zip(table["total"], table["pair_exposure"], table["pedestrian"], table["movement_b"],
                                strict=True)
    ]  # fmt: skip
    table["per_1000"] = [r for r, _ in rated]
    table["note"] = [n for _, n in rated]
    table = table.sort_values(["total", *PAIR_KEY], ascending=[False, True, True, True], ignore_index=True)
    return table[list(PAIR_COLUMNS)].astype({"pedestrian": bool, "per_1000": float})


def by_interval(movements: pd.DataFrame, counts: pd.DataFrame, interval_s: float) -> pd.DataFrame:
    """Conflicts per interval by severity, with the interval's exposure (:data:`INTERVAL_COLUMNS`): every
    interval of the counts, zeros included, and the interval of any conflict outside them (``interval_s``
    NaN: not observed by the counts)."""
    grid = intervals(counts)
    at = interval_of(movements["t"], interval_s)
    starts = sorted({*grid.index, *at})
    tally = movements.assign(interval_start=at).groupby(["interval_start", "severity"]).size()
    vehicles = vehicle_volumes(counts).groupby(level="interval_start").sum()
    crossings = crossing_volumes(counts).groupby(level="interval_start").sum()
    rows = []
    for s in starts:
        levels = [int(tally.get((s, level), 0)) for level in SEVERITIES]
        total = int((at == s).sum())
        rows.append((s, float(grid.get(s, np.nan)), *levels, total, int(vehicles.get(s, 0)), int(crossings.get(s, 0))))
    table = pd.DataFrame(rows, columns=list(INTERVAL_COLUMNS))
    ints = {c: np.int64 for c in INTERVAL_COLUMNS[2:]}
    return table.astype({"interval_start": float, "interval_s": float, **ints})


def by_type_severity(movements: pd.DataFrame) -> pd.DataFrame:
    """Conflicts by type (the measures' order of types, then any other) and severity (:data:`TYPE_COLUMNS`),
    then an ``all`` row; types with no conflict are left out."""
    seen = [str(t) for t in dict.fromkeys(movements["conflict_type"])]
    types = [t for t in CONFLICT_TYPES if t in seen] + sorted(t for t in seen if t not in CONFLICT_TYPES)
    rows: list[tuple[object, ...]] = []
    for kind in [*types, "all"]:
        of = movements if kind == "all" else movements[movements["conflict_type"] == kind]
        rows.append((kind, *(int((of["severity"] == s).sum()) for s in SEVERITIES), len(of)))
    return pd.DataFrame(rows, columns=list(TYPE_COLUMNS)).astype({c: np.int64 for c in TYPE_COLUMNS[1:]})


def _iso(table: pd.DataFrame, start: dt.datetime | None) -> pd.DataFrame:
    if start is None or "interval_start" not in table.columns:
        return table
    iso = [(start + dt.timedelta(seconds=float(s))).isoformat(timespec="seconds") for s in table["interval_start"]]
    return table.assign(interval_start=iso)


def table_csv(
    table: pd.DataFrame, columns: Sequence[str], start: dt.datetime | None = None, *, whole: Sequence[str] = ()
) -> str:
    """``table``'s ``columns`` as a CSV for a person, as the counts file is written: ``interval_start`` as
    ISO 8601 local time when the study has a ``start`` (else seconds), floats with 3 decimals, an empty cell
    for a missing number, text cells spreadsheet-safe (:mod:`core.spreadsheet`). The ``whole`` columns
    (counts of road users, held as floats for their missing values) are written as whole numbers."""
    out = _iso(table[list(columns)], start)
    out = out.astype({c: "Int64" for c in whole if c in out.columns})
    buffer = io.StringIO()
    spreadsheet_safe(out).to_csv(buffer, index=False, float_format="%.3f")
    return buffer.getvalue()


#: The breakdown file's columns that count road users (written as whole numbers).
WHOLE_COLUMNS: Final[tuple[str, ...]] = ("volume_a", "volume_b", "pair_exposure", "exposure")


__all__ = [
    "BREAKDOWN_COLUMNS",
    "INTERVAL_COLUMNS",
    "PAIR_COLUMNS",
    "TYPE_COLUMNS",
    "WHOLE_COLUMNS",
    "by_interval",
    "by_movement_pair",
    "by_type_severity",
    "pair_intervals",
    "table_csv",
]
