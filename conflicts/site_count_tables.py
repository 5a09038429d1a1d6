"""A site's counts and conflicts over all its analysed studies, as its counts page and CSV show them (pure:
pandas only; the tables come from :func:`conflicts.site_summaries.site_study_tables`).

The site's studies are laid **end to end on one clock** (:func:`end_to_end`): study ``k``'s intervals are
shifted by ``k × stride`` seconds, ``stride`` a whole number of intervals longer than any study, so no two
studies share an interval. On that clock the site is one long study, and every number is the study's
definition unchanged (``core.measures.exposure``, ``core.measures.breakdowns``, the Counts tab's
:func:`conflicts.exposure_tables.exposure_page`): the observation time is the sum of the studies', the entering
vehicles and crossings their sums, a pedestrian pair's exposure the sum over every study's intervals of
turning vehicles × crossings, and the rule of no rate from less than an hour (``MIN_RATE_HOURS``) applies to
the whole site's observation — and, in the per-study table, to each study's own.

A study without usable counts (analysed before the counts, or whose counts file cannot be read) is listed with
its conflicts and why, and is left out of the totals and the rates: they need its exposure.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from conflicts.count_tables import CROSSWALK, crosswalk_parts
from conflicts.exposure_tables import ExposurePage, exposure_page
from conflicts.rates import MIN_RATE_HOURS, observed_words
from conflicts.site_summaries import CONFLICT_GROUP_COLUMNS, StudyTables
from core.classes import CLASSES
from core.measures.breakdowns import table_csv
from core.measures.classify import SEVERITIES
from core.measures.counts import COUNT_COLUMNS, DEFAULT_INTERVAL_S, TURNS
from core.measures.exposure import conflict_movements, rate_of

#: The site CSV's columns (:func:`site_csv`): one row per study, then ``all studies``.
SITE_CSV_COLUMNS = (
    "study", "recorded_on", "start_time", "observed_s", "entering_vehicles", "crossing_pedestrians", "conflicts",
    "serious", "pedestrian_conflicts_on_crosswalks", "conflicts_per_1000_entering",
    "pedestrian_conflicts_per_1000_crossings", "note",
)  # fmt: skip
_WHOLE = ("entering_vehicles", "crossing_pedestrians")
#: The order of the pedestrians' directions in the crossings table.
DIRECTIONS = ("NB", "SB", "EB", "WB", "unassigned")
#: The study clock's zero for the end-to-end clock (its times are never shown).
_EPOCH = dt.datetime(2000, 1, 1)


def end_to_end(tables: Sequence[StudyTables]) -> tuple[pd.DataFrame, pd.DataFrame, float]:
    """The counted studies of ``tables`` on one clock (module docstring).

    Returns:
        ``(counts, conflicts, stride)``: the counts tables concatenated (:data:`COUNT_COLUMNS`, each study's
        ``interval_start`` shifted by its ``k × stride`` s) and the conflicts, one row per conflict, in the
        conflicts file's columns that the exposure reads (``t_min_ttc`` the start of its interval, shifted the
        same; ``x``, ``y`` its group's mean place).
    """
    counted = [t for t in tables if t.counts is not None]
    interval = DEFAULT_INTERVAL_S
    starts = [float(s) for t in counted for s in (*t.counts["interval_start"], *t.conflicts["interval_start"])]  # type: ignore[union-attr]
    low = min([0.0, *starts])
    span = max([0.0, *starts]) - low + interval
    stride = math.ceil(span / interval) * interval + interval
    counts, conflicts = [], []
    for k, t in enumerate(counted):
        assert t.counts is not None
        shift = k * stride - low
        counts.append(t.counts.assign(interval_start=t.counts["interval_start"] + shift))
        groups = t.conflicts
        rows = groups.loc[groups.index.repeat(groups["n"].to_numpy())]
        conflicts.append(rows.assign(t_min_ttc=rows["interval_start"] + shift))
    count_table = pd.concat(counts, ignore_index=True) if counts else _empty_counts()
    columns = ["t_min_ttc", *CONFLICT_GROUP_COLUMNS[1:-1]]
    conflict_table = pd.concat(conflicts, ignore_index=True)[columns] if conflicts else pd.DataFrame(columns=columns)
    return count_table[list(COUNT_COLUMNS)], conflict_table, stride


def _empty_counts() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=float if c.startswith("interval") else object) for c in COUNT_COLUMNS})


def _is_crossing(counts: pd.DataFrame) -> pd.Series:
    return counts["movement"].astype(str).str.startswith(CROSSWALK)


def _number(value: float) -> str:
    return f"{value:,.0f}" if math.isfinite(value) else "–"


def _rate_text(value: float) -> str:
    return f"{value:,.2f}" if math.isfinite(value) else ""


@dataclass(frozen=True)
class StudyRow:
    """One study of the per-study table. Counts are None for a study without usable counts (``problem``);
    ``rate``/``pedestrian_rate`` are text ("" when not given, ``note`` says why)."""

    study_id: int
    name: str
    recorded_on: dt.date
    start_time: dt.time
    observed_s: float
    observed: str
    entering: int | None
    crossings: int | None
    conflicts: int
    serious: int
    pedestrian_on: int
    rate: float
    pedestrian_rate: float
    note: str
    problem: str

    @property
    def rate_text(self) -> str:
        return _rate_text(self.rate)

    @property
    def pedestrian_rate_text(self) -> str:
        return _rate_text(self.pedestrian_rate)


@dataclass(frozen=True)
class VolumeRow:
    """One row of the entering vehicles (approach × movement, a cell per class) or of the crossings
    (crosswalk, a cell per direction); ``kind`` ``series``, ``subtotal`` (an approach's) or ``total``."""

    name: str
    movement: str
    cells: tuple[int, ...]
    total: int
    kind: str = "series"


@dataclass(frozen=True)
class SitePage:
    """What the site's counts page shows (module docstring)."""

    studies: tuple[StudyRow, ...]
    counted: int
    observed_s: float
    observed: str
    entering: int
    crossing: int
    classes: tuple[str, ...]
    vehicles: tuple[VolumeRow, ...]
    directions: tuple[str, ...]
    crossings: tuple[VolumeRow, ...]
    exposure: ExposurePage | None  # None when nothing was counted (no exposure to rate against)
    total_rate: float
    total_pedestrian_rate: float
    total_note: str

    @property
    def uncounted(self) -> tuple[StudyRow, ...]:
        """The studies left out of the totals (no usable counts)."""
        return tuple(s for s in self.studies if s.problem)

    @property
    def total_conflicts(self) -> int:
        """The conflicts of the studies with counts (those the rates count)."""
        return sum(s.conflicts for s in self.studies if not s.problem)

    @property
    def total_serious(self) -> int:
        return sum(s.serious for s in self.studies if not s.problem)

    @property
    def total_pedestrian_on(self) -> int:
        return sum(s.pedestrian_on for s in self.studies if not s.problem)

    @property
    def total_rate_text(self) -> str:
        return _rate_text(self.total_rate)

    @property
    def total_pedestrian_rate_text(self) -> str:
        return _rate_text(self.total_pedestrian_rate)


def _movements(groups: pd.DataFrame, crosswalks: Collection[str], labels: Mapping[str, str] | None) -> pd.DataFrame:
    """The conflict groups' movements (``core.measures.exposure.conflict_movements``), one row per group."""
    return conflict_movements(groups.rename(columns={"interval_start": "t_min_ttc"}), crosswalks=crosswalks,
                              labels=labels)  # fmt: skip


def _study_row(t: StudyTables, crosswalks: Collection[str], labels: Mapping[str, str] | None) -> StudyRow:
    groups = t.conflicts
    n = groups["n"].to_numpy(dtype=np.int64)
    moves = _movements(groups, crosswalks, labels)
    on = (moves["pedestrian"] & (moves["crosswalk"] != "")).to_numpy(dtype=bool) if len(moves) else np.zeros(0, bool)
    serious = int(n[(groups["severity"] == SEVERITIES[0]).to_numpy(dtype=bool)].sum()) if len(groups) else 0
    total, pedestrian_on = int(n.sum()), int(n[on].sum())
    study = t.study
    if t.counts is None:
        return StudyRow(study.pk, study.name, study.recorded_on, study.start_time, 0.0, "–", None, None, total,
                        serious, pedestrian_on, math.nan, math.nan, "", t.problem)  # fmt: skip
    crossing = _is_crossing(t.counts)
    entering, crossings = int(t.counts.loc[~crossing, "count"].sum()), int(t.counts.loc[crossing, "count"].sum())
    hours = t.observed_s / 3600.0
    rate, note = rate_of(total, entering, hours, min_rate_hours=MIN_RATE_HOURS)
    pedestrian_rate, pedestrian_note = rate_of(pedestrian_on, crossings, hours, min_rate_hours=MIN_RATE_HOURS)
    return StudyRow(study.pk, study.name, study.recorded_on, study.start_time, t.observed_s,
                    observed_words(hours), entering, crossings, total, serious, pedestrian_on, rate, pedestrian_rate,
                    note or pedestrian_note, "")  # fmt: skip


def _class_order(classes: Collection[str]) -> tuple[str, ...]:
    known = [c for c in CLASSES if c in classes]
    return (*known, *sorted(c for c in classes if c not in CLASSES))


def _turn_order(movement: str) -> int:
    return TURNS.index(movement) if movement in TURNS else len(TURNS)


def _vehicle_rows(counts: pd.DataFrame) -> tuple[tuple[str, ...], tuple[VolumeRow, ...]]:
    """Entering vehicles by approach × movement, a column per class; a subtotal per approach, then the total."""
    vehicles = counts[~_is_crossing(counts)]
    if not len(vehicles):
        return (), ()
    classes = _class_order(set(vehicles["class"].astype(str)))
    wide = vehicles.pivot_table(index=["approach", "movement"], columns="class", values="count", aggfunc="sum")
    wide = wide.reindex(columns=list(classes)).fillna(0).astype(np.int64)
    keys = sorted(wide.index, key=lambda k: (str(k[0]), _turn_order(str(k[1])), str(k[1])))
    rows: list[VolumeRow] = []
    for approach in dict.fromkeys(str(k[0]) for k in keys):
        mine = [k for k in keys if str(k[0]) == approach]
        for key in mine:
            cells = tuple(int(v) for v in wide.loc[key])
            rows.append(VolumeRow(approach, str(key[1]), cells, sum(cells)))
        cells = tuple(int(v) for v in wide.loc[mine].sum())
        rows.append(VolumeRow(approach, "all", cells, sum(cells), "subtotal"))
    cells = tuple(int(v) for v in wide.sum())
    rows.append(VolumeRow("", "all", cells, sum(cells), "total"))
    return classes, tuple(rows)


def _crossing_rows(counts: pd.DataFrame) -> tuple[tuple[str, ...], tuple[VolumeRow, ...]]:
    """Crossings per crosswalk, a column per direction of walking, then the total."""
    crossings = counts[_is_crossing(counts)]
    if not len(crossings):
        return (), ()
    parts = [crosswalk_parts(str(m)) for m in crossings["movement"]]
    table = crossings.assign(crosswalk=[p[0] for p in parts], direction=[p[1] for p in parts])
    seen = set(table["direction"])
    directions = (*(d for d in DIRECTIONS if d in seen), *sorted(seen - set(DIRECTIONS)))
    wide = table.pivot_table(index="crosswalk", columns="direction", values="count", aggfunc="sum")
    wide = wide.reindex(columns=list(directions)).fillna(0).astype(np.int64).sort_index()
    rows = [VolumeRow(str(name), "", tuple(int(v) for v in values), int(values.sum()))
            for name, values in zip(wide.index, wide.to_numpy(), strict=True)]  # fmt: skip
    cells = tuple(int(v) for v in wide.sum())
    rows.append(VolumeRow("All crosswalks", "", cells, sum(cells), "total"))
    return directions, tuple(rows)


def site_page(
    tables: Sequence[StudyTables],
    *,
    crosswalks: Collection[str],
    labels: Mapping[str, str] | None = None,
    words: Callable[[str], str] = lambda kind: kind,
) -> SitePage:
    """The page of a site's ``tables`` (one per study with results); ``crosswalks``: the site's crosswalk
    zones' names; ``labels``: its movements' name → label; ``words``: a conflict type as the page says it."""
    studies = tuple(_study_row(t, crosswalks, labels) for t in tables)
    counts, conflicts, _ = end_to_end(tables)
    exposure = (
        exposure_page(conflicts, counts, start=_EPOCH, crosswalks=crosswalks, labels=labels, words=words)
        if len(counts)
        else None
    )
    seconds = float(sum(t.observed_s for t in tables if t.counts is not None))
    crossing = _is_crossing(counts)
    entering, crossed = int(counts.loc[~crossing, "count"].sum()), int(counts.loc[crossing, "count"].sum())
    classes, vehicles = _vehicle_rows(counts)
    directions, crossings = _crossing_rows(counts)
    on = sum(s.pedestrian_on for s in studies if not s.problem)
    total = sum(s.conflicts for s in studies if not s.problem)  # = exposure.total: the same conflicts
    rate, note = rate_of(total, entering, seconds / 3600.0, min_rate_hours=MIN_RATE_HOURS)
    pedestrian_rate, pedestrian_note = rate_of(on, crossed, seconds / 3600.0, min_rate_hours=MIN_RATE_HOURS)
    return SitePage(
        studies=studies, counted=sum(1 for s in studies if not s.problem), observed_s=seconds,
        observed=observed_words(seconds / 3600.0), entering=entering, crossing=crossed, classes=classes,
        vehicles=vehicles, directions=directions, crossings=crossings, exposure=exposure, total_rate=rate,
        total_pedestrian_rate=pedestrian_rate, total_note=note or pedestrian_note,
    )  # fmt: skip


def _csv_row(name: str, on: Any, at: Any, row: StudyRow | SitePage) -> dict[str, Any]:
    if isinstance(row, SitePage):
        values = (row.observed_s, row.entering, row.crossing, row.total_conflicts, row.total_serious,
                  row.total_pedestrian_on, row.total_rate, row.total_pedestrian_rate, row.total_note)  # fmt: skip
    else:
        values = (row.observed_s if not row.problem else math.nan, row.entering, row.crossings, row.conflicts,
                  row.serious, row.pedestrian_on, row.rate, row.pedestrian_rate, row.problem or row.note)  # fmt: skip
    return dict(zip(SITE_CSV_COLUMNS, (name, on, at, *values), strict=True))


def site_csv(page: SitePage) -> str:
    """The per-study table as a CSV (:data:`SITE_CSV_COLUMNS`), then an ``all studies`` row (the totals over
    the counted studies), as the counts files are written: floats with 3 decimals, an empty cell for a number
    not given (and ``note`` saying why), road-user counts whole, text cells spreadsheet-safe."""
    rows = [_csv_row(s.name, s.recorded_on.isoformat(), s.start_time.strftime("%H:%M:%S"), s) for s in page.studies]
    rows.append(_csv_row("all studies", "", "", page))
    table = pd.DataFrame(rows, columns=list(SITE_CSV_COLUMNS))
    table[list(_WHOLE)] = table[list(_WHOLE)].astype(float)
    return table_csv(table, SITE_CSV_COLUMNS, whole=_WHOLE)
