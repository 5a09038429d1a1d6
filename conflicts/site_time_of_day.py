"""A site's conflicts and entering vehicles by local clock time of day over all its counted studies, as its
counts page and its time-of-day CSV show them (pure: pandas only; the tables come from
:func:`conflicts.site_summaries.site_study_tables`, the numbers from :func:`core.measures.time_of_day.time_of_day`).

The clock is the site's local time: each study's ``start_time`` (local time at the site, as typed with the
study) plus the offset within the study, every study's day folded onto one; the placement of each study's
15-minute counts intervals on it is the core module's. The stored per-study summaries hold the analysis's
15-minute intervals and nothing finer, so the page offers the clock intervals that are whole multiples of them:
:data:`INTERVAL_MINUTES`.

A study without usable counts is left out (as of the site's rates: its conflicts have no exposure).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from conflicts.rates import observed_words
from conflicts.site_summaries import StudyTables
from core.measures.breakdowns import table_csv
from core.measures.classify import SEVERITIES
from core.measures.counts import COUNT_COLUMNS, DEFAULT_INTERVAL_S
from core.measures.time_of_day import CONFLICT_COLUMNS, DAY_S, day_seconds, off_grid, time_of_day

#: The clock intervals the page offers (minutes): whole multiples of the stored 15-minute counts intervals.
INTERVAL_MINUTES = (15, 30, 60)
DEFAULT_MINUTES = INTERVAL_MINUTES[0]
#: The time-of-day CSV's columns (:func:`time_of_day_csv`): one row per clock interval filmed.
TIME_OF_DAY_CSV_COLUMNS = (
    "clock_start", "interval_s", "studies", "observed_s", *SEVERITIES, "total", "entering_vehicles",
    "crossing_pedestrians", "conflicts_per_1000_entering", "note",
)  # fmt: skip
_WHOLE = ("entering_vehicles", "crossing_pedestrians")


def minutes_of(value: str | None) -> int:
    """The clock interval (minutes) asked for by ``?interval=``; :data:`DEFAULT_MINUTES` for anything else."""
    try:
        minutes = int(str(value))
    except ValueError:
        return DEFAULT_MINUTES
    return minutes if minutes in INTERVAL_MINUTES else DEFAULT_MINUTES


def clock_label(seconds: float) -> str:
    """``HH:MM`` of ``seconds`` after midnight."""
    minutes = round(seconds / 60) % (24 * 60)
    return f"{minutes // 60:02d}:{minutes % 60:02d}"


def _rate_text(value: float) -> str:
    return f"{value:,.2f}" if math.isfinite(value) else ""


@dataclass(frozen=True)
class ClockRow:
    """One clock interval of the page's table: its start and end (``HH:MM``), the studies filmed in it and how
    long (words), the conflicts by severity and in all, the entering vehicles and crossings, and the rate per
    1,000 entering vehicles as text ("" when not given: ``note`` says why)."""

    start: str
    end: str
    studies: int
    observed: str
    severities: tuple[int, ...]
    total: int
    entering: int
    crossings: int
    rate: str
    note: str


@dataclass(frozen=True)
class SiteTimeOfDay:
    """The time-of-day section (module docstring): ``table`` the core's (one row per clock interval filmed or
    holding a conflict, in order); ``axis`` (M,) every clock interval start (s after midnight) from the first
    row's to the last's, those no study filmed included (the chart's categories); ``off_grid`` the names of the
    studies that start off the quarter-hour."""

    minutes: int
    table: pd.DataFrame
    rows: tuple[ClockRow, ...]
    axis: tuple[float, ...]
    off_grid: tuple[str, ...]
    studies: int

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(clock_label(s) for s in self.axis)

    @property
    def on_axis(self) -> pd.DataFrame:
        """``table`` reindexed by :attr:`axis` (NaN rows where no study was filmed)."""
        return self.table.set_index("clock_start_s").reindex(list(self.axis))

    @property
    def severities(self) -> tuple[str, ...]:
        return SEVERITIES


def _axis(table: pd.DataFrame, interval_s: float) -> tuple[float, ...]:
    if not len(table):
        return ()
    first, last = float(table["clock_start_s"].iloc[0]), float(table["clock_start_s"].iloc[-1])
    steps = round(((last - first) % DAY_S) / interval_s)
    return tuple(float((first + k * interval_s) % DAY_S) for k in range(steps + 1))


def _stacked(counted: Sequence[StudyTables]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The counted studies' counts and conflict groups stacked, each row keyed by its study's pk."""
    counts = [t.counts.assign(study=t.study.pk) for t in counted if t.counts is not None]
    conflicts = [t.conflicts.assign(study=t.study.pk)[list(CONFLICT_COLUMNS)] for t in counted]
    empty_counts = pd.DataFrame({c: pd.Series(dtype=float if c.startswith("interval") else object)
                                 for c in ("study", *COUNT_COLUMNS)})  # fmt: skip
    stacked_counts = pd.concat(counts, ignore_index=True) if counts else empty_counts.astype({"study": np.int64})
    stacked = (
        pd.concat(conflicts, ignore_index=True)
        if conflicts
        else pd.DataFrame({c: pd.Series(dtype=np.int64) for c in CONFLICT_COLUMNS})
    )
    return stacked_counts, stacked.astype({"study": np.int64, "interval_start": float, "n": np.int64})


def _day_start(t: StudyTables) -> float:
    at = t.study.start_time
    return day_seconds(at.hour, at.minute, at.second + at.microsecond / 1e6)


def site_time_of_day(tables: Sequence[StudyTables], *, minutes: int, min_rate_hours: float) -> SiteTimeOfDay:
    """The section over the studies of ``tables`` with counts, in clock intervals of ``minutes`` (one of
    :data:`INTERVAL_MINUTES`); no rate from under ``min_rate_hours`` filmed in a clock interval."""
    counted = [t for t in tables if t.counts is not None]
    starts: dict[int, float] = {t.study.pk: _day_start(t) for t in counted}
    counts, conflicts = _stacked(counted)
    interval_s = minutes * 60.0
    table = time_of_day(counts, conflicts, day_starts=starts, interval_s=interval_s,
                        counts_interval_s=DEFAULT_INTERVAL_S, min_rate_hours=min_rate_hours)  # fmt: skip
    rows = tuple(
        ClockRow(
            start=clock_label(r["clock_start_s"]), end=clock_label(r["clock_start_s"] + interval_s),
            studies=int(r["studies"]), observed=observed_words(r["observed_s"] / 3600.0),
            severities=tuple(int(r[s]) for s in SEVERITIES), total=int(r["total"]),
            entering=int(r["entering_vehicles"]), crossings=int(r["crossing_pedestrians"]),
            rate=_rate_text(float(r["per_1000_entering"])), note=str(r["note"]),
        )
        for r in table.to_dict("records")
    )  # fmt: skip
    off = set(off_grid(starts, DEFAULT_INTERVAL_S))
    return SiteTimeOfDay(
        minutes=minutes, table=table, rows=rows, axis=_axis(table, interval_s),
        off_grid=tuple(t.study.name for t in counted if t.study.pk in off),
        studies=len(counted),
    )  # fmt: skip


def time_of_day_csv(section: SiteTimeOfDay) -> str:
    """The section's table as a CSV (:data:`TIME_OF_DAY_CSV_COLUMNS`), as the counts files are written:
    ``clock_start`` local ``HH:MM:SS``, floats with 3 decimals, an empty cell for a rate not given (``note``
    says why), road-user counts whole, text cells spreadsheet-safe."""
    table = section.table.assign(
        clock_start=[f"{clock_label(s)}:00" for s in section.table["clock_start_s"]],
        conflicts_per_1000_entering=section.table["per_1000_entering"],
    )
    table[list(_WHOLE)] = table[list(_WHOLE)].astype(float)
    return table_csv(table, TIME_OF_DAY_CSV_COLUMNS, whole=_WHOLE)
