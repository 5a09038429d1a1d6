"""A site's conflicts and exposure by local clock time of day over studies of different days (issue 18, item 3
over item 5): the placement of each study's counts intervals on the clock (exact on the grid, by the middle
off it, a cut last interval by its filmed part), the conflicts with their own interval's exposure, the rate
rule per clock interval, the order around midnight, the intervals refused, and the empty case — on small tables
worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from core.measures.counts import COUNT_COLUMNS
from core.measures.time_of_day import (
    CONFLICT_COLUMNS,
    TIME_OF_DAY_COLUMNS,
    check_clock_interval,
    circular_order,
    day_seconds,
    off_grid,
    time_of_day,
)

SEVEN = day_seconds(7, 0)
#: A starts 07:00, B 07:15 (on the 15-minute grid), C 07:10 (off it).
STARTS = {1: SEVEN, 2: day_seconds(7, 15), 3: day_seconds(7, 10)}


def _counts(*rows: tuple[int, float, float, str, int]) -> pd.DataFrame:
    """Counts of (study, interval start, observed s, movement, count); a crosswalk movement is a crossing."""
    table = [
        (s, start, seen, "" if m.startswith("crosswalk:") else "EB", m, "person" if m.startswith("cross") else "car", n)
        for s, start, seen, m, n in rows
    ]
    return pd.DataFrame(table, columns=["study", *COUNT_COLUMNS]).astype({"interval_start": float, "count": np.int64})


def _conflicts(*rows: tuple[int, float, str, int]) -> pd.DataFrame:
    return pd.DataFrame(list(rows), columns=list(CONFLICT_COLUMNS)).astype({"interval_start": float, "n": np.int64})


#: A: 10 then 20 entering vehicles in two whole quarters, 5 crossings in the first; B: 4, then 6 in a last
#: quarter filmed for 10 minutes; C (07:10): 8 in one quarter.
COUNTS = _counts(
    (1, 0.0, 900.0, "through", 10), (1, 0.0, 900.0, "crosswalk:Crosswalk N:NB", 5),
    (1, 900.0, 900.0, "through", 20), (1, 900.0, 900.0, "crosswalk:Crosswalk N:NB", 0),
    (2, 0.0, 900.0, "through", 4), (2, 900.0, 600.0, "through", 6),
    (3, 0.0, 900.0, "through", 8),
)  # fmt: skip
#: 2 serious in A's first quarter, 1 in B's first, 1 serious in C's, and 1 of B's in an interval its counts do
#: not have (B's clock 1,800 s: 07:45).
CONFLICTS = _conflicts(
    (1, 0.0, "serious", 2), (2, 0.0, "conflict", 1), (3, 0.0, "serious", 1), (2, 1800.0, "conflict", 1)
)


def test_quarters_of_the_clock_by_hand() -> None:
    table = time_of_day(COUNTS, CONFLICTS, day_starts=STARTS, interval_s=900.0, min_rate_hours=0.25)
    assert list(table.columns) == list(TIME_OF_DAY_COLUMNS)
    assert table["clock_start_s"].tolist() == [day_seconds(7, m) for m in (0, 15, 30, 45)]
    # 07:00: A's first quarter. 07:15: A's second, B's first and C's (07:10–07:25, its middle 07:17:30).
    # 07:30: B's second (07:30–07:40 filmed, its middle 07:35). 07:45: B's conflict outside its counts.
    assert table["studies"].tolist() == [1, 3, 1, 0]
    assert table["observed_s"].tolist() == [900.0, 2700.0, 600.0, 0.0]
    assert table["entering_vehicles"].tolist() == [10, 32, 6, 0]
    assert table["crossing_pedestrians"].tolist() == [5, 0, 0, 0]
    assert table["serious"].tolist() == [2, 1, 0, 0] and table["conflict"].tolist() == [0, 1, 0, 1]
    assert table["total"].tolist() == [2, 2, 0, 1]
    # With a quarter of an hour enough for a rate: 2 / 10 × 1,000 = 200, 2 / 32 × 1,000 = 62.5; 07:30 had
    # 10 minutes filmed (too short), 07:45 none.
    rates = table["per_1000_entering"].tolist()
    assert rates[:2] == [200.0, 62.5] and math.isnan(rates[2]) and math.isnan(rates[3])
    assert table["note"].tolist()[:2] == ["", ""] and "too short" in table["note"][2]


def test_an_hour_of_the_clock_adds_every_study_up() -> None:
    table = time_of_day(COUNTS, CONFLICTS, day_starts=STARTS, interval_s=3600.0)
    assert len(table) == 1 and table["clock_start_s"][0] == SEVEN and table["interval_s"][0] == 3600.0
    row = table.iloc[0]
    assert (row["studies"], row["observed_s"], row["entering_vehicles"], row["total"]) == (3, 4200.0, 48, 5)
    # 4,200 s filmed (over an hour, all studies together): 5 / 48 × 1,000.
    assert row["per_1000_entering"] == pytest.approx(5 / 48 * 1000) and row["note"] == ""
    # The default rule (an hour filmed) at 15 minutes: no quarter has an hour, so no rate at all.
    quarters = time_of_day(COUNTS, CONFLICTS, day_starts=STARTS, interval_s=900.0)
    assert quarters["per_1000_entering"].isna().all()


def test_a_study_that_starts_the_same_clock_time_on_another_day_shares_its_intervals() -> None:
    counts = _counts((1, 0.0, 900.0, "through", 10), (2, 0.0, 900.0, "through", 30))
    table = time_of_day(counts, _conflicts(), day_starts={1: SEVEN, 2: SEVEN}, interval_s=1800.0)
    assert table[["clock_start_s", "studies", "entering_vehicles", "total"]].values.tolist() == [[SEVEN, 2, 40, 0]]


def test_around_midnight_the_clock_reads_on_from_the_evening() -> None:
    late = day_seconds(23, 30)
    counts = _counts(*[(1, q * 900.0, 900.0, "through", q + 1) for q in range(4)])
    table = time_of_day(counts, _conflicts((1, 2700.0, "serious", 3)), day_starts={1: late}, interval_s=900.0)
    clock = [(s // 3600, s % 3600 // 60) for s in table["clock_start_s"]]
    assert clock == [(23, 30), (23, 45), (0, 0), (0, 15)]
    assert table["entering_vehicles"].tolist() == [1, 2, 3, 4] and table["total"].tolist() == [0, 0, 0, 3]
    assert circular_order(np.array([0.0, 900.0, 3600.0]), 900.0).tolist() == [0.0, 900.0, 3600.0]


def test_studies_off_the_grid_are_named() -> None:
    assert off_grid(STARTS) == [3]
    assert off_grid({"a": day_seconds(8, 45), "b": day_seconds(8, 44, 59.9999)}) == []


@pytest.mark.parametrize("interval_s", [1200.0, 6300.0, 0.0, math.inf, 450.0])
def test_a_clock_interval_that_is_no_multiple_of_the_counts_or_does_not_divide_the_day_is_refused(
    interval_s: float,
) -> None:
    with pytest.raises(ValueError):
        check_clock_interval(interval_s, 900.0)
    for fine in (900.0, 1800.0, 3600.0, 7200.0):
        check_clock_interval(fine, 900.0)


def test_nothing_filmed_and_no_conflict_is_an_empty_table() -> None:
    empty = time_of_day(_counts(), _conflicts(), day_starts={}, interval_s=900.0)
    assert list(empty.columns) == list(TIME_OF_DAY_COLUMNS) and not len(empty)
    assert empty["total"].dtype == np.int64 and empty["per_1000_entering"].dtype == float
