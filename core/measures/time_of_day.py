"""Conflicts and their exposure by local clock time of day, over studies recorded on different days (pure
pandas; no Django).

A site's studies come from different days and start at different times, so a site's time of day is read on
the **local clock** of the site — the study's ``recorded_on`` / ``start_time`` as the engineer typed them, local
time at the site, no time zone conversion — and not on any one study's clock: an interval ``[s, s + I)`` of a
study's counts (seconds on the study clock, ``I`` the counts' interval, 900 s) is at clock time ``day_start +
s`` seconds after local midnight of its day, ``day_start`` the study's start time of day. Every study's day is
folded onto one day (``mod 24 h``), and the clock day is cut into **clock intervals** ``[k·W, (k+1)·W)`` from
midnight, ``W`` a whole multiple of ``I`` that divides 24 h (15, 30 or 60 minutes for 15-minute counts).

* **Placement.** A study's counts interval goes, whole, into the clock interval that holds the middle of its
  observed part, ``day_start + s + interval_s / 2`` (``interval_s`` the observed seconds of the interval, the
  counts file's, so a last interval cut short by the study's end is placed by the part that was filmed). A
  study that starts on the counts' grid (its start a whole multiple of ``I`` after midnight: 07:00, 07:15)
  has every interval inside one clock interval, so the placement is exact; one that starts off it (07:10) has
  intervals that straddle two clock intervals, each placed whole in the one that holds its middle — up to
  ``I / 2`` away from where part of it was filmed (:func:`off_grid` names those studies).
* **Conflicts** go with the counts interval of their minimum TTC on their own study's clock, so a conflict is
  always in the same clock interval as the road users counted with it, and a clock interval's rate is its
  conflicts over its entering vehicles. A conflict in no interval of the counts is placed by the middle of
  its nominal interval (``s + I / 2``) and adds no observed time.
* **Per clock interval** (:data:`TIME_OF_DAY_COLUMNS`): how many studies were filmed in it, the seconds filmed
  (summed over the studies), the conflicts by severity and in all, the entering vehicles (every counted
  vehicle and cyclist, ``unassigned`` included) and the crossing pedestrians summed over the studies, and the
  conflicts per 1,000 entering vehicles by :func:`.exposure.rate_of`'s rule (no rate from less than
  ``min_rate_hours`` of footage *in that clock interval*, over all studies together).
* **Order.** The clock intervals that were filmed, in clock order starting after the longest run of clock
  intervals that none was filmed in (a site filmed 23:00–01:00 reads 23:00, 23:15, …, 00:45, not from
  midnight); clock intervals filmed by no study are not rows (no row is a zero that was not observed).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping
from typing import Final, TypeVar

import numpy as np
import pandas as pd

from .classify import SEVERITIES
from .counts import DEFAULT_INTERVAL_S
from .exposure import CROSSWALK_PREFIX, rate_of

#: Seconds in the clock day.
DAY_S: Final[float] = 86400.0
#: The time-of-day table (:func:`time_of_day`), in order: ``clock_start_s`` (s after local midnight),
#: ``interval_s`` (the clock interval's length, s), ``studies``, ``observed_s`` (s filmed, all studies),
#: conflicts per severity, ``total``, ``entering_vehicles``, ``crossing_pedestrians``, ``per_1000_entering``
#: (NaN when not given) and ``note`` (why not).
TIME_OF_DAY_COLUMNS: Final[tuple[str, ...]] = (
    "clock_start_s", "interval_s", "studies", "observed_s", *SEVERITIES, "total", "entering_vehicles",
    "crossing_pedestrians", "per_1000_entering", "note",
)  # fmt: skip
#: The conflicts :func:`time_of_day` reads: one row per group of conflicts of a study's counts interval.
CONFLICT_COLUMNS: Final[tuple[str, ...]] = ("study", "interval_start", "severity", "n")
_TOLERANCE_S: Final[float] = 1e-6
#: A study's key (its pk on the pages).
K = TypeVar("K", bound=Hashable)


def check_clock_interval(interval_s: float, counts_interval_s: float = DEFAULT_INTERVAL_S) -> None:
    """Refuse (``ValueError``) a clock interval ``interval_s`` (s) that is not a whole multiple of the counts'
    ``counts_interval_s`` (s) or does not divide the 24-hour day."""
    if not (
        math.isfinite(interval_s) and interval_s > 0 and math.isfinite(counts_interval_s) and counts_interval_s > 0
    ):
        raise ValueError("the clock interval and the counts' interval must be positive numbers of seconds")
    ratio = interval_s / counts_interval_s
    if abs(ratio - round(ratio)) > _TOLERANCE_S or round(ratio) < 1:
        raise ValueError(
            f"a clock interval of {interval_s:g} s is no whole multiple of the counts' {counts_interval_s:g} s"
        )
    days = DAY_S / interval_s
    if abs(days - round(days)) > _TOLERANCE_S:
        raise ValueError(f"a clock interval of {interval_s:g} s does not divide the day")


def day_seconds(hour: int, minute: int, second: float = 0.0) -> float:
    """Seconds after midnight of the clock time ``hour:minute:second``."""
    return hour * 3600.0 + minute * 60.0 + float(second)


def off_grid(day_starts: Mapping[K, float], counts_interval_s: float = DEFAULT_INTERVAL_S) -> list[K]:
    """The studies (keys of ``day_starts``: study → its start, s after local midnight) that do not start on the
    counts' grid (a whole multiple of ``counts_interval_s`` after midnight): their counts intervals straddle
    two clock intervals and are placed by their middle (module docstring), in the order given."""
    out = []
    for study, start in day_starts.items():
        phase = math.fmod(float(start), counts_interval_s)
        if min(phase, counts_interval_s - phase) > 1e-3:
            out.append(study)
    return out


def clock_interval_of(middle_s: np.ndarray, interval_s: float) -> np.ndarray:
    """(N,) start (s after midnight) of the clock interval ``[k·W, (k+1)·W)`` each clock time ``middle_s`` (N,
    s after midnight of its day, any number of days on) falls in, folded onto one day."""
    folded = np.mod(np.asarray(middle_s, dtype=np.float64), DAY_S)
    starts = np.floor(folded / interval_s + _TOLERANCE_S) * interval_s
    return np.where(starts >= DAY_S - _TOLERANCE_S, 0.0, starts)


def circular_order(starts: np.ndarray, interval_s: float) -> np.ndarray:
    """(M,) the distinct clock interval starts ``starts`` (s after midnight) in clock order from the one after
    the longest run of clock intervals not among them (the earliest such run of equal length)."""
    unique = np.unique(np.asarray(starts, dtype=np.float64))
    if len(unique) < 2:
        return unique
    gaps = np.diff(np.append(unique, unique[0] + DAY_S))  # after each start, to the next (around midnight)
    first = (int(np.argmax(gaps > gaps.max() - interval_s / 2)) + 1) % len(unique)
    return np.roll(unique, -first)


def _empty() -> pd.DataFrame:
    kinds = {c: (object if c == "note" else np.int64) for c in TIME_OF_DAY_COLUMNS}
    kinds.update({c: float for c in ("clock_start_s", "interval_s", "observed_s", "per_1000_entering")})
    return pd.DataFrame({c: pd.Series(dtype=k) for c, k in kinds.items()})


def time_of_day(
    counts: pd.DataFrame,
    conflicts: pd.DataFrame,
    *,
    day_starts: Mapping[K, float],
    interval_s: float,
    counts_interval_s: float = DEFAULT_INTERVAL_S,
    min_rate_hours: float = 1.0,
) -> pd.DataFrame:
    """Conflicts and exposure per local clock interval over several studies (module docstring).

    Args:
        counts: the studies' counts tables stacked, :data:`.counts.COUNT_COLUMNS` and ``study`` (its key in
            ``day_starts``); ``interval_start`` (s) on each study's own clock.
        conflicts: :data:`CONFLICT_COLUMNS`: ``study``, ``interval_start`` (the start, s on its study's clock,
            of the counts interval of the conflicts' minimum TTC), ``severity`` and ``n`` (how many conflicts).
            Every row given counts (the review scope is the caller's).
        day_starts: study → its clock's 0 as seconds after local midnight (``start_time`` of the study).
        interval_s: the clock interval ``W`` (s; :func:`check_clock_interval`).
        counts_interval_s: the counts' interval ``I`` (s).
        min_rate_hours: no rate from fewer hours filmed in a clock interval.

    Returns:
        :data:`TIME_OF_DAY_COLUMNS`, one row per clock interval filmed by a study or holding a conflict, in the
        module docstring's order; empty (typed) when there is neither.
    """
    check_clock_interval(interval_s, counts_interval_s)
    keys = ["study", "interval_start"]
    grid = counts.drop_duplicates(keys)[[*keys, "interval_s"]]
    middle = (
        day_starts_of(grid, day_starts)
        + grid["interval_start"].to_numpy(np.float64)
        + grid["interval_s"].to_numpy(np.float64) / 2
    )
    grid = grid.assign(clock=clock_interval_of(middle, interval_s))
    keyed = counts.merge(grid[[*keys, "clock"]], on=keys, how="left")
    crossing = keyed["movement"].astype(str).str.startswith(CROSSWALK_PREFIX)
    entering = keyed[~crossing].groupby("clock")["count"].sum()
    crossings = keyed[crossing].groupby("clock")["count"].sum()
    filmed = grid.groupby("clock").agg(studies=("study", "nunique"), observed_s=("interval_s", "sum"))

    placed = conflicts.merge(grid[[*keys, "clock"]], on=keys, how="left")
    nominal = day_starts_of(placed, day_starts) + placed["interval_start"].to_numpy(np.float64) + counts_interval_s / 2
    clocks = placed["clock"].fillna(pd.Series(clock_interval_of(nominal, interval_s), index=placed.index))
    placed = placed.assign(clock=clocks.to_numpy(dtype=np.float64))
    tally = placed.groupby(["clock", "severity"])["n"].sum()
    totals = placed.groupby("clock")["n"].sum()
    order = circular_order(np.array([*filmed.index, *totals.index], dtype=np.float64), interval_s)
    if not len(order):
        return _empty()
    rows = []
    for c in order:
        observed = float(filmed["observed_s"].get(c, 0.0))
        total, vehicles = int(totals.get(c, 0)), int(entering.get(c, 0))
        rate, note = rate_of(total, vehicles, observed / 3600.0, min_rate_hours=min_rate_hours)
        levels = [int(tally.get((c, level), 0)) for level in SEVERITIES]
        rows.append((float(c), float(interval_s), int(filmed["studies"].get(c, 0)), observed, *levels, total,
                     vehicles, int(crossings.get(c, 0)), rate, note))  # fmt: skip
    return pd.DataFrame(rows, columns=list(TIME_OF_DAY_COLUMNS)).astype(_empty().dtypes.to_dict())


def day_starts_of(table: pd.DataFrame, day_starts: Mapping[K, float]) -> np.ndarray:
    """(N,) the start (s after local midnight) of each row's ``study`` of ``table`` (N rows)."""
    starts: np.ndarray = table["study"].map(dict(day_starts)).to_numpy(dtype=np.float64)
    return starts


__all__ = [
    "CONFLICT_COLUMNS",
    "DAY_S",
    "TIME_OF_DAY_COLUMNS",
    "check_clock_interval",
    "circular_order",
    "clock_interval_of",
    "day_seconds",
    "day_starts_of",
    "off_grid",
    "time_of_day",
]
