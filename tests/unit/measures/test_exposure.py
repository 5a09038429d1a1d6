"""Exposure and breakdowns of conflicts (issue 18, items 2–3): each conflict's movement pair, the rates per
1,000 entering vehicles and crossing pedestrians, the pair exposure (turning vehicles × crossing pedestrians),
no rate below an hour, and the breakdowns by pair, interval and type × severity — on small tables with
answers worked out by hand, and the empty case."""

from __future__ import annotations

import datetime as dt
import io
import math

import numpy as np
import pandas as pd
import pytest

from core.measures.breakdowns import (
    BREAKDOWN_COLUMNS,
    PAIR_COLUMNS,
    WHOLE_COLUMNS,
    by_interval,
    by_movement_pair,
    by_type_severity,
    pair_intervals,
    table_csv,
)
from core.measures.counts import COUNT_COLUMNS
from core.measures.exposure import (
    NO_EXPOSURE,
    OFF_CROSSWALK,
    RATE_COLUMNS,
    conflict_movements,
    exposure_rates,
    movement_key,
    observed_s,
)

CROSSWALKS = ("Crosswalk East", "Crosswalk West")
CONFLICT_KEYS = ("t_min_ttc", "x", "y", "conflict_type", "first_class", "second_class", "first_movement",
                 "second_movement", "severity", "zone")  # fmt: skip
QUARTER = 900.0


def _conflicts(*rows: tuple[object, ...]) -> pd.DataFrame:
    """Conflicts from (t, type, first class, second class, first movement, second movement, severity, zone)
    at the place (t / 10, -t / 10)."""
    return pd.DataFrame(
        [(t, t / 10, -t / 10, kind, c1, c2, m1, m2, sev, zone) for t, kind, c1, c2, m1, m2, sev, zone in rows],
        columns=list(CONFLICT_KEYS),
    )


def _counts(*rows: tuple[float, str, str, str, int], observed: dict[float, float] | None = None) -> pd.DataFrame:
    """A counts table from (interval start, approach, movement, class, count); every interval a whole 900 s
    unless ``observed`` says otherwise."""
    observed = observed or {}
    return pd.DataFrame(
        [(s, observed.get(s, QUARTER), a, m, c, n) for s, a, m, c, n in rows], columns=list(COUNT_COLUMNS)
    ).astype({"interval_start": float, "interval_s": float, "count": np.int64})


def _hour_of(vehicles_per_quarter: int, *extra: tuple[float, str, str, str, int]) -> pd.DataFrame:
    """An hour: four quarters of EB through cars, plus ``extra`` rows."""
    return _counts(*((k * QUARTER, "EB", "through", "car", vehicles_per_quarter) for k in range(4)), *extra)


def _rate(table: pd.DataFrame, measure: str) -> pd.Series:
    return table.set_index("measure").loc[measure]


# --- Movement names and pairs -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "key"),
    [
        ("EB through, lane 2", ("EB", "through")),
        ("NB left", ("NB", "left")),
        ("Main St u-turn", ("Main St", "u-turn")),
        ("", ("", "unassigned")),
        ("Bus lane", ("Bus lane", "")),  # a renamed movement the site no longer has: no count matches it
    ],
)
def test_a_movement_name_is_read_as_its_approach_and_turn(name: str, key: tuple[str, str]) -> None:
    assert movement_key(name) == key


def test_the_sites_own_names_are_read_through_its_movements() -> None:
    assert movement_key("Bus lane", {"Bus lane": "SB right"}) == ("SB", "right")


def test_each_conflict_gets_its_movement_pair_and_a_pedestrian_its_crosswalk() -> None:
    conflicts = _conflicts(
        (10.0, "crossing", "car", "car", "SB through, lane 1", "NB left", "serious", "Intersection"),
        (20.0, "pedestrian", "person", "car", "walk NB", "EB right", "conflict", "Crosswalk East"),
        (30.0, "pedestrian", "car", "person", "EB right", "walk SB", "conflict", "Crosswalk East"),
        (40.0, "pedestrian", "person", "truck", "walk EB", "WB left", "serious", "Sidewalk North"),
    )
    m = conflict_movements(conflicts, crosswalks=CROSSWALKS)
    assert list(zip(m["movement_a"], m["movement_b"], strict=True)) == [
        ("NB left", "SB through"),  # sorted: the same pair whichever road user came first
        ("EB right", "Crosswalk East"),
        ("EB right", "Crosswalk East"),
        ("WB left", OFF_CROSSWALK),  # a sidewalk is no crosswalk: no crossing count is its exposure
    ]
    assert list(m["pedestrian"]) == [False, True, True, True]
    assert list(m["walk"]) == ["", "NB", "SB", "EB"]
    assert list(m["crosswalk"]) == ["", "Crosswalk East", "Crosswalk East", ""]
    assert (m.loc[1, "approach"], m.loc[1, "turn"]) == ("EB", "right")


# --- Rates -------------------------------------------------------------------------------------------


def test_three_conflicts_over_1500_entering_vehicles_in_an_hour_are_2_per_1000() -> None:
    conflicts = _conflicts(
        (10.0, "rear_end", "car", "car", "EB through", "EB through", "serious", ""),
        (1000.0, "rear_end", "car", "bicycle", "EB through", "EB through", "conflict", ""),
        (2000.0, "pedestrian", "person", "car", "walk NB", "EB through", "conflict", "Crosswalk East"),
    )
    counts = _hour_of(
        370,  # 4 × 370 = 1,480 cars, + 20 cyclists = 1,500 entering; 50 + 30 crossings
        (0.0, "EB", "through", "bicycle", 20),
        (0.0, "", "crosswalk:Crosswalk East:NB", "person", 50),
        (900.0, "", "crosswalk:Crosswalk East:unassigned", "person", 30),
    )
    rates = exposure_rates(conflict_movements(conflicts, crosswalks=CROSSWALKS), counts, min_rate_hours=1.0)
    assert list(rates.columns) == list(RATE_COLUMNS)
    every = _rate(rates, "all conflicts")
    assert (every["conflicts"], every["exposure"], every["per_1000"]) == (3, 1500.0, 2.0)
    assert every["note"] == "" and every["observed_s"] == 3600.0
    assert _rate(rates, "serious conflicts")["per_1000"] == pytest.approx(1000 / 1500)
    assert _rate(rates, "vehicle-vehicle conflicts")["per_1000"] == pytest.approx(2000 / 1500)
    walkers = _rate(rates, "pedestrian conflicts on the crosswalks")
    assert (walkers["conflicts"], walkers["exposure"], walkers["per_1000"]) == (1, 80.0, 12.5)  # 1 / 80 × 1,000
    assert _rate(rates, "pedestrian conflicts on Crosswalk East")["per_1000"] == 12.5


def test_below_an_hour_the_counts_and_exposure_are_given_and_no_rate() -> None:
    conflicts = _conflicts((10.0, "rear_end", "car", "car", "EB through", "EB through", "serious", ""))
    counts = _counts((0.0, "EB", "through", "car", 100), (900.0, "EB", "through", "car", 50), observed={900.0: 600.0})
    rates = exposure_rates(conflict_movements(conflicts, crosswalks=CROSSWALKS), counts, min_rate_hours=1.0)
    every = _rate(rates, "all conflicts")
    assert (every["conflicts"], every["exposure"], every["observed_s"]) == (1, 150.0, 1500.0)
    assert math.isnan(every["per_1000"]) and every["note"] == "observed less than 1 h: too short for a rate"
    assert observed_s(counts) == 1500.0


def test_pedestrian_conflicts_off_the_crosswalks_have_no_exposure_and_nothing_counted_gives_no_rate() -> None:
    conflicts = _conflicts((40.0, "pedestrian", "person", "car", "walk EB", "WB left", "serious", "Sidewalk"))
    rates = exposure_rates(conflict_movements(conflicts, crosswalks=CROSSWALKS), _hour_of(0))
    off = _rate(rates, "pedestrian conflicts off the crosswalks")
    assert off["conflicts"] == 1 and math.isnan(off["exposure"]) and math.isnan(off["per_1000"])
    assert _rate(rates, "all conflicts")["note"] == NO_EXPOSURE  # an hour, but no vehicle entered
    assert _rate(rates, "pedestrian conflicts on the crosswalks")["conflicts"] == 0


def test_no_conflicts_and_no_counts_give_zeros_and_no_rate() -> None:
    movements = conflict_movements(_conflicts(), crosswalks=CROSSWALKS)
    assert movements.empty
    rates = exposure_rates(movements, _counts())
    assert list(rates["measure"]) == [
        "all conflicts", "serious conflicts", "vehicle-vehicle conflicts", "pedestrian conflicts on the crosswalks",
    ]  # fmt: skip
    assert rates["conflicts"].tolist() == [0, 0, 0, 0] and rates["per_1000"].isna().all()
    # No conflicts in an hour of traffic is a rate of zero.
    assert _rate(exposure_rates(movements, _hour_of(10)), "all conflicts")["per_1000"] == 0.0


# --- Pair exposure and the breakdown ------------------------------------------------------------------


def _pedestrian_scene() -> tuple[pd.DataFrame, pd.DataFrame]:
    """Two EB right × Crosswalk East conflicts (one per quarter) and one NB left × SB through, in two quarters:
    EB right 10 then 5 vehicles, Crosswalk East 20 then 4 crossings (pair exposure 200 + 20 = 220)."""
    conflicts = _conflicts(
        (100.0, "pedestrian", "person", "car", "walk NB", "EB right", "serious", "Crosswalk East"),
        (1000.0, "pedestrian", "car", "person", "EB right, lane 1", "walk NB", "conflict", "Crosswalk East"),
        (1200.0, "left_turn", "car", "car", "SB through", "NB left", "serious", "Intersection"),
    )
    counts = _counts(
        (0.0, "EB", "right", "car", 8), (0.0, "EB", "right", "bicycle", 2), (900.0, "EB", "right", "car", 5),
        (0.0, "NB", "left", "car", 3), (900.0, "NB", "left", "car", 4),
        (0.0, "SB", "through", "car", 30), (900.0, "SB", "through", "car", 40),
        (0.0, "", "crosswalk:Crosswalk East:NB", "person", 12), (0.0, "", "crosswalk:Crosswalk East:SB", "person", 8),
        (900.0, "", "crosswalk:Crosswalk East:NB", "person", 4),
        (0.0, "", "crosswalk:Crosswalk West:NB", "person", 99),
        (900.0, "", "crosswalk:Crosswalk West:NB", "person", 99),
    )  # fmt: skip
    return conflict_movements(conflicts, crosswalks=CROSSWALKS), counts


def test_the_pair_exposure_is_turning_vehicles_times_crossing_pedestrians_per_interval() -> None:
    movements, counts = _pedestrian_scene()
    rows = pair_intervals(movements, counts, QUARTER)
    assert list(rows.columns) == list(BREAKDOWN_COLUMNS)
    ped = rows[rows["movement_b"] == "Crosswalk East"].set_index("interval_start")
    assert ped["volume_a"].tolist() == [10.0, 5.0] and ped["volume_b"].tolist() == [20.0, 4.0]
    assert ped["pair_exposure"].tolist() == [200.0, 20.0]  # 10 × 20, 5 × 4
    assert ped["serious"].tolist() == [1, 0] and ped["conflict"].tolist() == [0, 1] and ped["total"].tolist() == [1, 1]
    cars = rows[rows["movement_a"] == "NB left"].set_index("interval_start")
    assert cars["movement_b"].tolist() == ["SB through"] * 2
    assert cars["total"].tolist() == [0, 1]  # every interval, zeros included
    assert cars["volume_a"].tolist() == [3.0, 4.0] and cars["volume_b"].tolist() == [30.0, 40.0]
    assert cars["pair_exposure"].isna().all()  # a pair exposure is a pedestrian pair's


def test_by_movement_pair_sums_the_study_and_rates_a_pedestrian_pair_per_1000_of_its_exposure() -> None:
    movements, counts = _pedestrian_scene()
    pairs = by_movement_pair(movements, counts, QUARTER, min_rate_hours=0.5)  # half an hour observed: rated
    assert list(pairs.columns) == list(PAIR_COLUMNS)
    first = pairs.iloc[0]
    assert (first["conflict_type"], first["movement_a"], first["movement_b"]) == (
        "pedestrian",
        "EB right",
        "Crosswalk East",
    )
    assert (first["total"], first["volume_a"], first["volume_b"], first["pair_exposure"]) == (2, 15.0, 24.0, 220.0)
    assert first["per_1000"] == pytest.approx(2 / 220 * 1000)
    assert (first["x"], first["y"]) == pytest.approx((55.0, -55.0)) and first["walk"] == "NB"
    second = pairs.iloc[1]
    assert second["movement_a"] == "NB left" and second["total"] == 1 and math.isnan(second["per_1000"])
    # The summary's rule: half an hour is too short for a rate of one hour's threshold.
    short = by_movement_pair(movements, counts, QUARTER, min_rate_hours=1.0).iloc[0]
    assert math.isnan(short["per_1000"]) and short["pair_exposure"] == 220.0 and "too short" in short["note"]


def test_by_interval_puts_each_conflict_in_its_quarter_with_the_quarters_exposure() -> None:
    movements, counts = _pedestrian_scene()
    quarters = by_interval(movements, counts, QUARTER)
    assert quarters["interval_start"].tolist() == [0.0, 900.0]
    assert quarters["serious"].tolist() == [1, 1] and quarters["conflict"].tolist() == [0, 1]
    assert quarters["total"].tolist() == [1, 2]
    assert quarters["entering_vehicles"].tolist() == [43, 49]  # 10 + 3 + 30, 5 + 4 + 40
    assert quarters["crossing_pedestrians"].tolist() == [119, 103]


def test_by_type_severity_lists_the_types_in_order_and_all() -> None:
    movements, _ = _pedestrian_scene()
    table = by_type_severity(movements)
    assert table.values.tolist() == [["left_turn", 1, 0, 1], ["pedestrian", 1, 1, 2], ["all", 2, 1, 3]]


def test_the_breakdowns_of_no_conflicts() -> None:
    movements = conflict_movements(_conflicts(), crosswalks=CROSSWALKS)
    counts = _hour_of(10)
    assert pair_intervals(movements, counts, QUARTER).empty
    assert by_movement_pair(movements, counts, QUARTER).empty
    assert list(by_movement_pair(movements, counts, QUARTER).columns) == list(PAIR_COLUMNS)
    quarters = by_interval(movements, counts, QUARTER)
    assert quarters["total"].tolist() == [0, 0, 0, 0] and quarters["entering_vehicles"].tolist() == [10] * 4
    assert by_type_severity(movements).values.tolist() == [["all", 0, 0, 0]]
    assert by_interval(movements, _counts(), QUARTER).empty


def test_the_breakdown_csv_has_local_times_and_opens_a_hostile_name_as_text() -> None:
    conflicts = _conflicts((100.0, "pedestrian", "person", "car", "walk NB", "EB right", "serious", "=Crosswalk"))
    counts = _counts((0.0, "EB", "right", "car", 3), (0.0, "", "crosswalk:=Crosswalk:NB", "person", 2))
    rows = pair_intervals(conflict_movements(conflicts, crosswalks=["=Crosswalk"]), counts, QUARTER)
    text = table_csv(rows, BREAKDOWN_COLUMNS, start=dt.datetime(2026, 3, 10, 7, 30), whole=WHOLE_COLUMNS)
    back = pd.read_csv(io.StringIO(text), keep_default_na=False)
    assert list(back.columns) == list(BREAKDOWN_COLUMNS)
    assert back.loc[0, "interval_start"] == "2026-03-10T07:30:00"
    assert back.loc[0, "movement_b"] == "'=Crosswalk"
    assert text.splitlines()[1].endswith(",1,0,1,3,2,6")  # road users as whole numbers: 3 × 2 = 6
    conflicts_v = _conflicts((100.0, "rear_end", "car", "car", "EB right", "EB right", "serious", ""))
    rows_v = pair_intervals(conflict_movements(conflicts_v, crosswalks=[]), counts, QUARTER)
    back_v = pd.read_csv(io.StringIO(table_csv(rows_v, BREAKDOWN_COLUMNS, whole=WHOLE_COLUMNS)), keep_default_na=False)
    assert back_v.loc[0, "interval_start"] == 0.0  # no start time: seconds
    assert back_v.loc[0, "pair_exposure"] == ""  # not a pedestrian pair: an empty cell, not "nan"
