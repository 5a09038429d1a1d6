"""The conflicts file and its summary table.

Conflicts file (CSV, one row per conflict): the contract's columns in the contract's order,
:data:`CONFLICT_COLUMNS` — SSAM's ``t_min_ttc, x, y, conflict_type, first_id, second_id, ttc,
pet, max_s, delta_s, dr, max_d`` then ``conflict_id, first_class, second_class, first_movement,
second_movement, severity, zone, cameras, review_status`` — followed by :data:`EXTRA_COLUMNS`
(frame, conflict period, angle, DRAC, speeds, point TTC, CSP/CEP) and :data:`EVIDENCE_COLUMNS` (how
well the flag is supported, ``support.py``), which readers that only know the contract can ignore.
The flags that are not conflicts are written beside it in the same columns plus ``reason``
(:data:`LIST_COLUMNS`): ``needs_look.csv`` (a bridged gap or implausible kinematics) and
``overlaps.csv`` (TTC 0: a collision or a tracking error). Units: seconds, metres, m/s, m/s² (signed,
negative = braking), degrees. An empty ``pet`` means no encroachment within the PET window.

Summary (like Tables 1 and 2 of Mohamed & Ahmed 2025): conflict counts by day type (weekday
Mon–Fri, weekend Sat–Sun) and period, with a column per type and per severity, plus the hours
observed in each cell when the study span is given. Periods are local clock time of the study
(its start time plus ``t_min_ttc``): **morning peak 07:00–09:00**, **evening peak 16:30–18:30**
(the seed paper's peaks), **off-peak** every other time; a boundary belongs to the period it
starts (07:00:00 is morning peak, 09:00:00 is off-peak).
"""

from __future__ import annotations

import datetime as dt
import io
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from typing import IO

import numpy as np
import pandas as pd

from ..spreadsheet import spreadsheet_safe as safe_table

CONFLICT_COLUMNS = (
    "t_min_ttc",
    "x",
    "y",
    "conflict_type",
    "first_id",
    "second_id",
    "ttc",
    "pet",
    "max_s",
    "delta_s",
    "dr",
    "max_d",
    "conflict_id",
    "first_class",
    "second_class",
    "first_movement",
    "second_movement",
    "severity",
    "zone",
    "cameras",
    "review_status",
)
EXTRA_COLUMNS = (
    "frame",
    "t_start",
    "t_end",
    "conflict_angle",
    "drac",
    "first_speed",
    "second_speed",
    "ttc_point",
    "first_csp_x",
    "first_csp_y",
    "first_cep_x",
    "first_cep_y",
    "second_csp_x",
    "second_csp_y",
    "second_cep_x",
    "second_cep_y",
)
#: How well each flag is supported (:mod:`.support`): per road user the seconds from the minimum to the
#: nearest camera sighting, the share of its track a camera saw, the track's age, the largest |acceleration|
#: (m/s²) and yaw rate (deg/s) near the conflict; for the pair the seconds the TTC stayed under the threshold.
EVIDENCE_COLUMNS = (
    "first_seen_gap_s",
    "second_seen_gap_s",
    "first_seen_share",
    "second_seen_share",
    "first_age_s",
    "second_age_s",
    "first_max_accel",
    "second_max_accel",
    "first_max_yaw_rate",
    "second_max_yaw_rate",
    "under_threshold_s",
)
#: The conflicts file's columns: the contract's, the extras, the evidence.
ALL_COLUMNS = CONFLICT_COLUMNS + EXTRA_COLUMNS + EVIDENCE_COLUMNS
#: The "needs a look" and "overlaps" files (``needs_look.csv``, ``overlaps.csv``): the same columns plus why.
LIST_COLUMNS = (*ALL_COLUMNS, "reason")
#: In memory, every flag of an analysis: the list it is on (``listing``: conflict, needs_look, overlap) too.
FLAG_COLUMNS = (*LIST_COLUMNS, "listing")
#: The columns that hold text (ids and labels); every other column is a number.
TEXT_COLUMNS = (
    "conflict_type",
    "first_id",
    "second_id",
    "conflict_id",
    "first_class",
    "second_class",
    "first_movement",
    "second_movement",
    "severity",
    "zone",
    "cameras",
    "review_status",
    "reason",
    "listing",
)
_TYPES = (
    "pedestrian",
    "rear_end",
    "crossing",
    "lane_change",
    "head_on",
    "left_turn",
    "sideswipe_opposite",
    "unclassified",
)


@dataclass(frozen=True)
class Period:
    """A named time-of-day period ``[start, end)`` (local clock)."""

    name: str
    start: dt.time
    end: dt.time

    def contains(self, when: dt.time) -> bool:
        return self.start <= when < self.end


DEFAULT_PERIODS = (
    Period("morning peak", dt.time(7, 0), dt.time(9, 0)),
    Period("evening peak", dt.time(16, 30), dt.time(18, 30)),
)
OFF_PEAK = "off-peak"


def write_conflicts(
    conflicts: pd.DataFrame,
    target: str | PathLike[str] | IO[str],
    columns: Sequence[str] = ALL_COLUMNS,
    *,
    spreadsheet_safe: bool = False,
) -> None:
    """Write the conflicts CSV (columns in :data:`ALL_COLUMNS` order, 4 decimals); ``columns``
    :data:`LIST_COLUMNS` writes a "needs a look" or "overlaps" file (:func:`write_flag_list`).

    ``spreadsheet_safe``: a file for a person, whose text cells are escaped against formula injection
    (:mod:`core.spreadsheet`); the analysis's own stored file is written as it is, to read back unchanged.
    """
    df = conflicts.reindex(columns=list(columns))
    if spreadsheet_safe:
        df = safe_table(df)
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.4f", lineterminator="\n")
    if hasattr(target, "write"):
        target.write(buf.getvalue())
    else:
        with open(target, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())


def write_flag_list(
    flags: pd.DataFrame, target: str | PathLike[str] | IO[str], *, spreadsheet_safe: bool = False
) -> None:
    """Write ``needs_look.csv`` or ``overlaps.csv``: the conflicts file's columns, then ``reason``."""
    write_conflicts(flags, target, LIST_COLUMNS, spreadsheet_safe=spreadsheet_safe)


def read_conflicts_table(source: str | PathLike[str] | IO[str] | IO[bytes]) -> pd.DataFrame:
    """Parse a conflicts CSV as it is (the file's columns, nothing checked or added).

    Ids and labels (:data:`TEXT_COLUMNS`) stay text, an empty cell ``""``; in the other columns of
    :data:`ALL_COLUMNS` an empty cell is NaN (a column with text in it stays text).
    """
    return pd.read_csv(
        source,
        dtype=dict.fromkeys(TEXT_COLUMNS, str),
        keep_default_na=False,
        na_values={c: [""] for c in ALL_COLUMNS if c not in TEXT_COLUMNS},
    )


def read_conflicts(source: str | PathLike[str] | IO[str] | IO[bytes]) -> pd.DataFrame:
    """Read a conflicts CSV (:func:`read_conflicts_table`); missing extra columns are added empty.

    Raises:
        ValueError: a contract column is missing.
    """
    df = read_conflicts_table(source)
    missing = [c for c in CONFLICT_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"Not a conflicts file: missing column(s) {', '.join(missing)}.")
    return df.reindex(columns=list(ALL_COLUMNS) + [c for c in df.columns if c not in ALL_COLUMNS])


def period_of(when: dt.datetime, periods: Sequence[Period] = DEFAULT_PERIODS) -> tuple[str, str]:
    """``(day_type, period)`` of a local time: ``("weekday" | "weekend", period name)``."""
    day = "weekend" if when.weekday() >= 5 else "weekday"
    name = next((p.name for p in periods if p.contains(when.time())), OFF_PEAK)
    return day, name


def overlap_s(start: float, end: float, periods: Sequence[tuple[float, float]]) -> float:
    """Seconds of ``[start, end)`` inside the union of ``periods`` (``(start, end)`` pairs, s; they may overlap)."""
    total, reach = 0.0, start
    for a, b in sorted((max(float(a), start), min(float(b), end)) for a, b in periods):
        a = max(a, reach)
        if b > a:
            total, reach = total + b - a, b
    return total


def summarize(
    conflicts: pd.DataFrame,
    *,
    start: dt.datetime | None,
    periods: Sequence[Period] = DEFAULT_PERIODS,
    span_s: tuple[float, float] | None = None,
    excluded_s: Sequence[tuple[float, float]] = (),
) -> pd.DataFrame:
    """Counts by day type and period (see the module docstring).

    Args:
        conflicts: a conflicts table (at least ``t_min_ttc``, ``conflict_type``, ``severity``).
        start: local date and time of the study clock's 0; None: day type and period "unknown".
        periods: the named periods; other times are off-peak.
        span_s: ``(t_first, t_last)`` of the study clock that was observed, to report hours.
        excluded_s: ``(start, end)`` periods of the study clock (s) that count in no cell's hours (the footage
            checks' unusable time, ``core.measures.exposure.overlap_s``); the conflicts in them are the caller's.

    Returns:
        One row per (day_type, period) with ``hours`` (NaN without ``span_s``), ``total``, a
        column per severity and per conflict type, then an ``all`` row.
    """
    names = [p.name for p in periods] + [OFF_PEAK]
    cells = [(d, n) for d in ("weekday", "weekend") for n in names] if start else [("unknown", "unknown")]
    t = conflicts["t_min_ttc"].to_numpy(dtype=float) if len(conflicts) else np.zeros(0)
    if start is not None:
        keys = [period_of(start + dt.timedelta(seconds=float(s)), periods) for s in t]
    else:
        keys = [("unknown", "unknown")] * len(t)
    hours = dict.fromkeys(cells, np.nan)
    if span_s is not None:
        hours = dict.fromkeys(cells, 0.0)
        # One-minute steps are exact for period boundaries on the minute.
        edges = np.arange(span_s[0], span_s[1], 60.0)
        for s in edges:
            key = period_of(start + dt.timedelta(seconds=float(s)), periods) if start else ("unknown", "unknown")
            end = min(s + 60.0, span_s[1])
            hours[key] += (end - s - overlap_s(s, end, excluded_s)) / 3600.0
    df = conflicts.assign(day_type=[k[0] for k in keys], period=[k[1] for k in keys])
    rows = []
    for cell in [*cells, ("all", "all")]:
        sub = df if cell == ("all", "all") else df[(df["day_type"] == cell[0]) & (df["period"] == cell[1])]
        row: dict[str, object] = {
            "day_type": cell[0],
            "period": cell[1],
            "hours": sum(hours.values()) if cell == ("all", "all") else hours[cell],
            "total": len(sub),
        }
        row.update({sev: int((sub["severity"] == sev).sum()) for sev in ("serious", "conflict")})
        row.update({typ: int((sub["conflict_type"] == typ).sum()) for typ in _TYPES})
        rows.append(row)
    return pd.DataFrame(rows)


def write_summary(
    summary: pd.DataFrame, target: str | PathLike[str] | IO[str], *, spreadsheet_safe: bool = False
) -> None:
    """Write the summary CSV (hours with 2 decimals); ``spreadsheet_safe`` as :func:`write_conflicts`."""
    buf = io.StringIO()
    (safe_table(summary) if spreadsheet_safe else summary).to_csv(
        buf, index=False, float_format="%.2f", lineterminator="\n"
    )
    if hasattr(target, "write"):
        target.write(buf.getvalue())
    else:
        with open(target, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
