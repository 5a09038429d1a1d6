"""A study's counts file as the counts page shows it, and its Excel-friendly summary sheet (pure: pandas only).

The counts file (``core.measures.counts``, design.md) has one row per interval × approach × movement × class.
The page and the summary put the intervals side by side: one row per approach × movement × class (vehicles
and cyclists, grouped by approach), one per crosswalk × direction (pedestrians), a column per interval, the
total and the peak hour's count. The peak hour and its PHF are :func:`core.measures.counts.peak_hour`'s, on
the same table, so the page says what ``manage.py counts`` says.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from conflicts.clock import clock_text
from core.classes import CLASS_CATEGORY, VEHICLE
from core.measures.counts import DEFAULT_INTERVAL_S, TURNS, UNASSIGNED, PeakHour, peak_hour
from core.spreadsheet import BOM, neutral_cell

#: The prefix of a pedestrian movement in the counts file (``crosswalk:<name>:<direction>``).
CROSSWALK = "crosswalk:"


@dataclass(frozen=True)
class CountRow:
    """One row of the page's tables: its series, the count per interval, the total and the peak hour's."""

    approach: str
    movement: str
    road_user_class: str
    cells: tuple[int, ...]
    total: int
    peak: int | None
    kind: str = "series"  # "series", "subtotal" (an approach's) or "total"

    @property
    def crosswalk(self) -> str:
        """A pedestrian row's crosswalk (its movement is ``crosswalk:<name>:<direction>``)."""
        return crosswalk_parts(self.movement)[0] if self.movement.startswith(CROSSWALK) else ""

    @property
    def direction(self) -> str:
        """A pedestrian row's direction of walking (``NB``, …, ``unassigned``)."""
        return crosswalk_parts(self.movement)[1] if self.movement.startswith(CROSSWALK) else ""


@dataclass(frozen=True)
class Share:
    """How many of ``of`` road users (or crossings) are unassigned."""

    unassigned: int
    of: int

    @property
    def percent(self) -> float | None:
        return 100.0 * self.unassigned / self.of if self.of else None


@dataclass(frozen=True)
class CountsPage:
    """What the counts page shows (see the module docstring)."""

    starts: tuple[float, ...]
    intervals: tuple[str, ...]
    cut: tuple[bool, ...]
    vehicles: tuple[CountRow, ...]
    pedestrians: tuple[CountRow, ...]
    interval_s: float
    peak: PeakHour | None
    peak_label: str
    notes: tuple[str, ...]
    vehicle_share: Share
    pedestrian_share: Share
    motor_total: int
    crossings: dict[tuple[str, str], int] = field(default_factory=dict)
    movements: dict[tuple[str, str], dict[str, int]] = field(default_factory=dict)

    @property
    def interval_minutes(self) -> str:
        """The interval length in minutes, as the page says it (``15``)."""
        return f"{self.interval_s / 60:g}"

    @property
    def phf_text(self) -> str:
        """The peak-hour factor to two decimals, as the summary sheet writes it ("" without a peak hour)."""
        return f"{self.peak.phf:.2f}" if self.peak is not None else ""

    @property
    def headers(self) -> tuple[str, ...]:
        """The interval columns' headings: the start time, with ``*`` for an interval only partly observed."""
        return tuple(f"{label} *" if cut else label for label, cut in zip(self.intervals, self.cut, strict=True))


def nominal_interval(table: pd.DataFrame) -> float:
    """The interval length of a counts table: the spacing of its interval starts (the stage's 15 minutes when
    it has only one interval)."""
    starts = np.unique(table["interval_start"].to_numpy(dtype=np.float64))
    return float(np.min(np.diff(starts))) if len(starts) > 1 else DEFAULT_INTERVAL_S


def clock(start: dt.datetime, seconds: float, *, first_day: dt.date) -> str:
    """``HH:MM`` of study time ``seconds``; the day is added after the first."""
    return clock_text(start + dt.timedelta(seconds=float(seconds)), first_day, seconds=False)


def crosswalk_parts(movement: str) -> tuple[str, str]:
    """``("Crosswalk N", "EB")`` of ``crosswalk:Crosswalk N:EB`` (a crosswalk's name may hold colons)."""
    name, _, direction = movement.removeprefix(CROSSWALK).rpartition(":")
    return name, direction


def _is_motor(cls: str) -> bool:
    return CLASS_CATEGORY.get(str(cls)) == VEHICLE


def _rows(table: pd.DataFrame, starts: np.ndarray, peak: PeakHour | None) -> list[CountRow]:
    """One row per (approach, movement, class) of ``table``, in its order (the file's: left to unassigned)."""
    wide = table.pivot_table(
        index=["approach", "movement", "class"], columns="interval_start", values="count", aggfunc="sum", sort=False
    ).reindex(columns=starts, fill_value=0)
    wide = wide.fillna(0).astype(np.int64)
    in_peak = (starts >= peak.start_s) & (starts < peak.end_s) if peak is not None else None
    rows = []
    for (approach, movement, cls), values in zip(wide.index, wide.to_numpy(), strict=True):
        rows.append(
            CountRow(
                str(approach), str(movement), str(cls), tuple(int(v) for v in values), int(values.sum()),
                int(values[in_peak].sum()) if in_peak is not None else None,
            )
        )  # fmt: skip
    return rows


def _sum(rows: Sequence[CountRow], approach: str, movement: str, cls: str, kind: str) -> CountRow:
    cells = tuple(int(sum(col)) for col in zip(*(r.cells for r in rows), strict=True)) if rows else ()
    peaks = [r.peak for r in rows if r.peak is not None]
    peak = sum(peaks) if rows and len(peaks) == len(rows) else None
    return CountRow(approach, movement, cls, cells, sum(r.total for r in rows), peak, kind)


def _turn_order(movement: str) -> int:
    return TURNS.index(movement) if movement in TURNS else len(TURNS)


def counts_page(table: pd.DataFrame, *, start: dt.datetime) -> CountsPage:
    """The page's tables of a counts ``table`` (``interval_start`` in seconds on the study clock from ``start``)."""
    interval_s = nominal_interval(table) if len(table) else DEFAULT_INTERVAL_S
    peak, why = peak_hour(table, interval_s)
    frame = table.drop_duplicates("interval_start").sort_values("interval_start")
    starts = frame["interval_start"].to_numpy(dtype=np.float64)
    cut = tuple(bool(not np.isclose(s, interval_s)) for s in frame["interval_s"].to_numpy(dtype=np.float64))
    labels = tuple(clock(start, s, first_day=start.date()) for s in starts)
    is_ped = table["movement"].astype(str).str.startswith(CROSSWALK)
    vehicle_rows = _rows(table[~is_ped], starts, peak)
    vehicle_rows.sort(key=lambda r: (r.approach, _turn_order(r.movement), r.movement, r.road_user_class))
    vehicles: list[CountRow] = []
    for approach in dict.fromkeys(r.approach for r in vehicle_rows):
        of_approach = [r for r in vehicle_rows if r.approach == approach]
        vehicles += of_approach
        vehicles.append(_sum(of_approach, approach, "all", "all classes", "subtotal"))
    motor = [r for r in vehicle_rows if _is_motor(r.road_user_class)]
    if vehicle_rows:
        vehicles.append(_sum(vehicle_rows, "", "all", "vehicles and cyclists", "total"))
        vehicles.append(_sum(motor, "", "all", "motor vehicles", "total"))
    ped_rows = _rows(table[is_ped], starts, peak)
    ped_rows.sort(key=lambda r: (crosswalk_parts(r.movement), r.road_user_class))
    pedestrians = [*ped_rows, _sum(ped_rows, "", "all", "crossings", "total")] if ped_rows else []
    movements: dict[tuple[str, str], dict[str, int]] = {}
    for r in vehicle_rows:
        movements.setdefault((r.approach, r.movement), {})[r.road_user_class] = r.total
    crossings: dict[tuple[str, str], int] = {}
    for r in ped_rows:
        key = crosswalk_parts(r.movement)
        crossings[key] = crossings.get(key, 0) + r.total
    peak_label = (
        f"{clock(start, peak.start_s, first_day=start.date())}–{clock(start, peak.end_s, first_day=start.date())}"
        if peak is not None
        else ""
    )
    return CountsPage(
        starts=tuple(float(s) for s in starts),
        intervals=labels,
        cut=cut,
        vehicles=tuple(vehicles),
        pedestrians=tuple(pedestrians),
        interval_s=interval_s,
        peak=peak,
        peak_label=peak_label,
        notes=(why,) if why else (),
        vehicle_share=Share(
            sum(r.total for r in vehicle_rows if r.movement == UNASSIGNED), sum(r.total for r in vehicle_rows)
        ),
        pedestrian_share=Share(
            sum(r.total for r in ped_rows if r.movement.endswith(":" + UNASSIGNED)), sum(r.total for r in ped_rows)
        ),
        motor_total=sum(r.total for r in motor),
        crossings=crossings,
        movements=movements,
    )


def summary_sheet(page: CountsPage, *, start: dt.datetime) -> str:
    """The Excel-friendly summary (CSV with a UTF-8 byte-order mark): one row per approach × movement × class
    and per crosswalk × direction, a column per interval (its local start time), the total, and the count in
    the peak hour (its times and PHF in the column's name); the subtotal and total rows as on the page. Text
    cells are spreadsheet-safe (``core.spreadsheet``)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n")
    times = [f"{start + dt.timedelta(seconds=float(s)):%Y-%m-%d %H:%M}" for s in page.starts]
    if page.peak is not None:
        peak = f"peak hour {page.peak_label} (PHF {page.phf_text})"
    else:
        peak = "peak hour (none: less than an hour observed)" if page.notes else "peak hour"
    writer.writerow(["approach", "movement", "class", *times, "total", peak])
    for row in (*page.vehicles, *page.pedestrians):
        text = [neutral_cell(row.approach), neutral_cell(row.movement), neutral_cell(row.road_user_class)]
        writer.writerow([*text, *row.cells, row.total, "" if row.peak is None else row.peak])
    return BOM + buffer.getvalue()
