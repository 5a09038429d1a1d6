"""The counts page's exposure section: conflicts per exposure, by movement pair, by interval and by type ×
severity, as the page and its two CSVs show them (pure: pandas only; the numbers are
:mod:`core.measures.exposure`'s and :mod:`core.measures.breakdowns`').

Which conflicts: the caller's (the conflict list in the page's review scope, all but rejected by default, as
the summary page). The rule for a rate is the summary's (:data:`conflicts.rates.MIN_RATE_HOURS`): below an
hour of observation the page shows the conflicts and the exposure, and says the observation is too short.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

import pandas as pd

from conflicts.count_tables import clock, nominal_interval
from conflicts.rates import MIN_RATE_HOURS, observed_words
from core.measures.breakdowns import (
    BREAKDOWN_COLUMNS,
    WHOLE_COLUMNS,
    by_interval,
    by_movement_pair,
    by_type_severity,
    pair_intervals,
    table_csv,
)
from core.measures.classify import SEVERITIES
from core.measures.counts import DEFAULT_INTERVAL_S
from core.measures.exposure import RATE_COLUMNS, conflict_movements, exposure_rates, observed_s

#: What the page says instead of a rate when the observation is too short.
TOO_SHORT_WORDS = (
    "{observed} observed: less than {hours:g} hour, too short for a rate. The conflicts and their exposure are "
    "shown; one conflict more or less would change a rate from so little traffic by a lot."
)


def _number(value: float) -> str:
    """``1,500`` (a count), ``–`` when missing."""
    return f"{value:,.0f}" if math.isfinite(value) else "–"


def _rate(value: float) -> str:
    return f"{value:,.2f}" if math.isfinite(value) else ""


@dataclass(frozen=True)
class RateRow:
    """One rate of the page: its words, conflicts, exposure and rate as text ("" when not given), and why not."""

    measure: str
    conflicts: int
    exposure: str
    exposure_of: str
    rate: str
    note: str


@dataclass(frozen=True)
class PairRow:
    """One movement pair: type (words), the two movements, the conflicts by severity, the volumes, the pair
    exposure and its rate (text; "" where they do not apply)."""

    conflict_type: str
    movement_a: str
    movement_b: str
    pedestrian: bool
    severities: tuple[int, ...]
    total: int
    volume_a: str
    volume_b: str
    pair_exposure: str
    rate: str
    note: str


@dataclass(frozen=True)
class ExposurePage:
    """What the exposure section shows (module docstring)."""

    rates: tuple[RateRow, ...]
    pairs: tuple[PairRow, ...]
    pair_table: pd.DataFrame
    types: tuple[tuple[str, tuple[int, ...], int], ...]
    interval_labels: tuple[str, ...]
    intervals: pd.DataFrame
    observed: str
    too_short: str
    total: int
    interval_minutes: str
    uncounted: tuple[str, ...] = ()

    @property
    def severities(self) -> tuple[str, ...]:
        return SEVERITIES


def _movements(conflicts: pd.DataFrame, crosswalks: Collection[str], labels: Mapping[str, str] | None) -> pd.DataFrame:
    return conflict_movements(conflicts, crosswalks=crosswalks, labels=labels)


def _interval(counts: pd.DataFrame) -> float:
    return nominal_interval(counts) if len(counts) else DEFAULT_INTERVAL_S


def rate_row(r: Mapping[str, Any]) -> RateRow:
    return RateRow(
        str(r["measure"]),
        int(r["conflicts"]),
        _number(float(r["exposure"])),
        str(r["exposure_of"]),
        _rate(float(r["per_1000"])),
        str(r["note"]),
    )


def pair_row(p: Mapping[str, Any], words: Callable[[str], str]) -> PairRow:
    return PairRow(
        conflict_type=words(str(p["conflict_type"])),
        movement_a=str(p["movement_a"]),
        movement_b=str(p["movement_b"]),
        pedestrian=bool(p["pedestrian"]),
        severities=tuple(int(p[s]) for s in SEVERITIES),
        total=int(p["total"]),
        volume_a=_number(float(p["volume_a"])),
        volume_b=_number(float(p["volume_b"])),
        pair_exposure=_number(float(p["pair_exposure"])) if p["pedestrian"] else "",
        rate=_rate(float(p["per_1000"])),
        note=str(p["note"]),
    )


def type_row(t: Mapping[str, Any], words: Callable[[str], str]) -> tuple[str, tuple[int, ...], int]:
    kind = str(t["conflict_type"])
    return (words(kind) if kind != "all" else "all types", tuple(int(t[s]) for s in SEVERITIES), int(t["total"]))


def uncounted_movements(pairs: pd.DataFrame) -> tuple[str, ...]:
    """The vehicle movements of the pairs that no vehicle counted in the counts (their volume is 0): the
    counts could not tell those vehicles' movement (they are among the unassigned)."""
    if not len(pairs):
        return ()
    zero = pairs[pairs["volume_a"].astype(float) == 0]["movement_a"].astype(str).tolist()
    vehicles_b = pairs[~pairs["pedestrian"].astype(bool) & (pairs["volume_b"].astype(float) == 0)]
    return tuple(sorted({*zero, *vehicles_b["movement_b"].astype(str)}))


def exposure_page(
    conflicts: pd.DataFrame,
    counts: pd.DataFrame,
    *,
    start: dt.datetime,
    crosswalks: Collection[str],
    labels: Mapping[str, str] | None = None,
    words: Callable[[str], str] = lambda kind: kind,
    min_rate_hours: float = MIN_RATE_HOURS,
) -> ExposurePage:
    """The section's tables of ``conflicts`` (the conflicts file's columns) over ``counts`` (the counts table,
    ``interval_start`` in seconds on the study clock from ``start``); ``crosswalks``: the site's crosswalk
    zones' names; ``labels``: its movements' name → label; ``words``: a conflict type as the page says it."""
    movements = _movements(conflicts, crosswalks, labels)
    interval_s = _interval(counts)
    quarters = by_interval(movements, counts, interval_s)
    return page_of(
        movements,
        counts,
        interval_s=interval_s,
        words=words,
        min_rate_hours=min_rate_hours,
        interval_labels=tuple(clock(start, s, first_day=start.date()) for s in quarters["interval_start"]),
        intervals=quarters,
    )


def page_of(
    movements: pd.DataFrame,
    counts: pd.DataFrame,
    *,
    interval_s: float,
    words: Callable[[str], str],
    min_rate_hours: float,
    interval_labels: tuple[str, ...] = (),
    intervals: pd.DataFrame | None = None,
) -> ExposurePage:
    """The section of conflicts already given their movements (``movements``, one row per conflict) over
    ``counts``: a study's (:func:`exposure_page`, with its time of day) or a site's studies laid end to end
    (``conflicts.site_count_tables``, without one)."""
    rates = exposure_rates(movements, counts, min_rate_hours=min_rate_hours)
    pairs = by_movement_pair(movements, counts, interval_s, min_rate_hours=min_rate_hours)
    hours = observed_s(counts) / 3600.0
    return ExposurePage(
        rates=tuple(rate_row(r) for r in rates.to_dict("records")),
        pairs=tuple(pair_row(p, words) for p in pairs.to_dict("records")),
        pair_table=pairs,
        types=tuple(type_row(t, words) for t in by_type_severity(movements).to_dict("records")),
        interval_labels=interval_labels,
        intervals=pd.DataFrame() if intervals is None else intervals,
        observed=observed_words(hours),
        too_short=(
            TOO_SHORT_WORDS.format(observed=observed_words(hours), hours=min_rate_hours)
            if hours < min_rate_hours
            else ""
        ),
        total=len(movements),
        interval_minutes=f"{interval_s / 60:g}",
        uncounted=uncounted_movements(pairs),
    )


def breakdown_csv(
    conflicts: pd.DataFrame,
    counts: pd.DataFrame,
    *,
    start: dt.datetime,
    crosswalks: Collection[str],
    labels: Mapping[str, str] | None = None,
) -> str:
    """The breakdown file (``core.measures.breakdowns.BREAKDOWN_COLUMNS``: one row per interval × movement
    pair, zeros included), as the counts CSV is written (ISO local interval starts, spreadsheet-safe)."""
    movements = _movements(conflicts, crosswalks, labels)
    rows = pair_intervals(movements, counts, _interval(counts))
    return table_csv(rows, BREAKDOWN_COLUMNS, start=start, whole=WHOLE_COLUMNS)


def rates_csv(
    conflicts: pd.DataFrame,
    counts: pd.DataFrame,
    *,
    crosswalks: Collection[str],
    labels: Mapping[str, str] | None = None,
    min_rate_hours: float = MIN_RATE_HOURS,
) -> str:
    """The study's rates (``core.measures.exposure.RATE_COLUMNS``: measure, conflicts, exposure and what it
    counts, per 1,000 — empty where not given —, observed seconds, why not), as the counts CSV is written."""
    movements = _movements(conflicts, crosswalks, labels)
    rates = exposure_rates(movements, counts, min_rate_hours=min_rate_hours)
    return table_csv(rates, RATE_COLUMNS, whole=WHOLE_COLUMNS)
