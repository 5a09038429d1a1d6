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
from conflicts.exposure_tables import ExposurePage, page_of  # the Counts tab's section, so the site's reads alike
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


def _shifts(counted: Sequence[StudyTables]) -> tuple[list[float], float]:
    """Each counted study's shift onto the end-to-end clock (s; module docstring), and the stride."""
    interval = DEFAULT_INTERVAL_S
    parts = [np.asarray(t.counts["interval_start"], dtype=np.float64) for t in counted if t.counts is not None]
    parts += [np.asarray(t.conflicts["interval_start"], dtype=np.float64) for t in counted]
    starts = np.concatenate([np.zeros(1), *parts])
    low = float(starts.min())
    stride = math.ceil((float(starts.max()) - low + interval) / interval) * interval + interval
    return [k * stride - low for k in range(len(counted))], stride


def _site_counts(counted: Sequence[StudyTables], shifts: Sequence[float]) -> pd.DataFrame:
    counts = [t.counts.assign(interval_start=t.counts["interval_start"] + shift)
              for t, shift in zip(counted, shifts, strict=True) if t.counts is not None]  # fmt: skip
    return pd.concat(counts, ignore_index=True)[list(COUNT_COLUMNS)] if counts else _empty_counts()


def end_to_end(tables: Sequence[StudyTables]) -> tuple[pd.DataFrame, pd.DataFrame, float]:
    """The counted studies of ``tables`` on one clock (module docstring).

    Returns:
        ``(counts, conflicts, stride)``: the counts tables concatenated (:data:`COUNT_COLUMNS`, each study's
        ``interval_start`` shifted by its ``k × stride`` s) and the conflicts, one row per conflict, in the
        conflicts file's columns that the exposure reads (``t_min_ttc`` the start of its interval, shifted the
        same; ``x``, ``y`` its group's mean place).
    """
    counted = [t for t in tables if t.counts is not None]
    shifts, stride = _shifts(counted)
    columns = ["t_min_ttc", *CONFLICT_GROUP_COLUMNS[1:-1]]
    conflicts = []
    for t, shift in zip(counted, shifts, strict=True):
        rows = t.conflicts.loc[t.conflicts.index.repeat(t.conflicts["n"].to_numpy())]
        conflicts.append(rows.assign(t_min_ttc=rows["interval_start"] + shift)[columns])
    table = pd.concat(conflicts, ignore_index=True) if conflicts else pd.DataFrame(columns=columns)
    return _site_counts(counted, shifts), table, stride


def _empty_counts() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=float if c.startswith("interval") else object) for c in COUNT_COLUMNS})


def _is_crossing(counts: pd.DataFrame) -> pd.Series:
    return counts["movement"].astype(str).str.startswith(CROSSWALK)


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
    """The conflict groups' movements (``core.measures.exposure.conflict_movements``), one row per group, ``t``
    the start of its interval on its study's clock."""
    return conflict_movements(groups.rename(columns={"interval_start": "t_min_ttc"}), crosswalks=crosswalks,
                              labels=labels)  # fmt: skip


def _study_row(t: StudyTables, tally: Mapping[str, int]) -> StudyRow:
    """The study's row; ``tally``: its conflicts (``n``), serious ones and pedestrian ones on a crosswalk."""
    total, serious, pedestrian_on = int(tally.get("n", 0)), int(tally.get("serious", 0)), int(tally.get("on", 0))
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


def _exposure(movements: pd.DataFrame, counts: pd.DataFrame, words: Callable[[str], str]) -> ExposurePage:
    """The Counts tab's exposure section (``conflicts.exposure_tables.exposure_page``) of the site on its
    end-to-end clock, from its conflicts' movements (one row per conflict); no time of day (the studies' clocks
    are not one day's)."""
    return page_of(movements, counts, interval_s=DEFAULT_INTERVAL_S, words=words, min_rate_hours=MIN_RATE_HOURS)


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
    with_exposure: bool = True,
) -> SitePage:
    """The page of a site's ``tables`` (one per study with results); ``crosswalks``: the site's crosswalk
    zones' names; ``labels``: its movements' name → label; ``words``: a conflict type as the page says it;
    ``with_exposure``: also the rates, pairs and types over the site (the CSV needs only the per-study table).

    Each conflict group's movements are worked out once (``conflict_movements``, the costly step), then
    weighted by its number of conflicts: per study, and over the site on the end-to-end clock.
    """
    counted = [t for t in tables if t.counts is not None]
    shifts, _ = _shifts(counted)
    counts = _site_counts(counted, shifts)
    frames = [t.conflicts.assign(study_id=t.study.pk) for t in tables if len(t.conflicts)]
    groups = (
        pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=[*CONFLICT_GROUP_COLUMNS, "study_id"])
    )
    moves = _movements(groups[list(CONFLICT_GROUP_COLUMNS[:-1])], crosswalks, labels)
    n = groups["n"].to_numpy(dtype=np.int64)
    on = moves["pedestrian"].to_numpy(dtype=bool) & (moves["crosswalk"] != "").to_numpy(dtype=bool)
    serious = (groups["severity"] == SEVERITIES[0]).to_numpy(dtype=bool)
    tally = pd.DataFrame({"study_id": groups["study_id"].to_numpy(dtype=np.int64), "n": n, "serious": n * serious,
                          "on": n * on}).groupby("study_id").sum()  # fmt: skip
    per_study = {int(k): {c: int(v) for c, v in row.items()} for k, row in tally.iterrows()}
    studies = tuple(_study_row(t, per_study.get(t.study.pk, {})) for t in tables)
    exposure = None
    if with_exposure and len(counts):
        shift = {t.study.pk: s for t, s in zip(counted, shifts, strict=True)}
        mine = groups["study_id"].map(shift)
        keep = mine.notna().to_numpy(dtype=bool)
        placed = moves[keep].assign(t=moves["t"][keep] + mine[keep])
        exposure = _exposure(placed.loc[placed.index.repeat(n[keep])].reset_index(drop=True), counts, words)
    seconds = float(sum(t.observed_s for t in counted))
    crossing = _is_crossing(counts)
    entering, crossed = int(counts.loc[~crossing, "count"].sum()), int(counts.loc[crossing, "count"].sum())
    classes, vehicles = _vehicle_rows(counts)
    directions, crossings = _crossing_rows(counts)
    total = sum(s.conflicts for s in studies if not s.problem)  # = exposure.total: the same conflicts
    on_total = sum(s.pedestrian_on for s in studies if not s.problem)
    rate, note = rate_of(total, entering, seconds / 3600.0, min_rate_hours=MIN_RATE_HOURS)
    pedestrian_rate, pedestrian_note = rate_of(on_total, crossed, seconds / 3600.0, min_rate_hours=MIN_RATE_HOURS)
    return SitePage(
        studies=studies, counted=len(counted), observed_s=seconds,
        observed=observed_words(seconds / 3600.0), entering=entering, crossing=crossed, classes=classes,
        vehicles=vehicles, directions=directions, crossings=crossings, exposure=exposure, total_rate=rate,
        total_pedestrian_rate=pedestrian_rate, total_note=note or pedestrian_note,
    )  # fmt: skip


def _csv_row(name: str, on: Any, at: Any, row: StudyRow | SitePage) -> dict[str, Any]:
    values: tuple[Any, ...]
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
