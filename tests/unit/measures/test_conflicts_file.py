"""The conflicts file (contract columns, round trip) and the summary by period and day type."""

from __future__ import annotations

import datetime as dt
import io

import pandas as pd
import pytest

from core.measures import (
    ALL_COLUMNS,
    CONFLICT_COLUMNS,
    find_conflicts,
    period_of,
    read_conflicts,
    read_conflicts_table,
    summarize,
    write_conflicts,
    write_summary,
)

from .scenes import three_rear_ends

# The columns as design.md lists them.
CONTRACT = [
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
]


def test_the_conflicts_file_starts_with_the_contract_columns_in_the_contract_order() -> None:
    assert list(CONFLICT_COLUMNS) == CONTRACT
    buf = io.StringIO()
    write_conflicts(find_conflicts(three_rear_ends()).conflicts, buf)
    header = buf.getvalue().splitlines()[0].split(",")
    assert header[: len(CONTRACT)] == CONTRACT
    assert header == list(ALL_COLUMNS)


def test_the_conflicts_file_round_trips() -> None:
    conflicts = find_conflicts(three_rear_ends()).conflicts
    buf = io.StringIO()
    write_conflicts(conflicts, buf)
    buf.seek(0)
    back = read_conflicts(buf)
    assert list(back.columns) == list(ALL_COLUMNS)
    assert back["conflict_id"].tolist() == conflicts["conflict_id"].tolist()
    assert back["first_id"].tolist() == [str(v) for v in conflicts["first_id"]]
    assert back["review_status"].tolist() == ["pending"] * len(conflicts)
    for col in ("t_min_ttc", "x", "y", "ttc", "pet", "max_s", "delta_s", "dr", "max_d", "drac"):
        assert back[col].tolist() == pytest.approx(conflicts[col].tolist(), abs=1e-4), col
    assert back["zone"].tolist() == [""] * len(conflicts)  # empty text stays text, not NaN


def test_an_empty_conflicts_table_writes_just_the_header() -> None:
    buf = io.StringIO()
    write_conflicts(pd.DataFrame(columns=list(ALL_COLUMNS)), buf)
    assert buf.getvalue() == ",".join(ALL_COLUMNS) + "\n"


def test_a_file_missing_a_contract_column_is_not_a_conflicts_file() -> None:
    with pytest.raises(ValueError, match="severity"):
        read_conflicts(io.StringIO("t_min_ttc,x,y\n1,2,3\n"))


def test_the_table_reader_parses_any_conflicts_columns_with_the_files_types() -> None:
    table = read_conflicts_table(io.StringIO("conflict_id,first_id,drac,first_speed\n007,12,,3.5\n"))
    assert list(table.columns) == ["conflict_id", "first_id", "drac", "first_speed"]
    assert table["conflict_id"].tolist() == ["007"]
    assert table["first_id"].tolist() == ["12"]
    assert pd.isna(table["drac"][0])
    assert table["first_speed"][0] == 3.5


FRIDAY_6AM = dt.datetime(2025, 3, 7, 6, 0)  # a Friday


@pytest.mark.parametrize(
    ("hours_after", "expected"),
    [
        (1.0, ("weekday", "morning peak")),  # Fri 07:00: a period starts at its first minute
        (2.99, ("weekday", "morning peak")),
        (3.0, ("weekday", "off-peak")),  # Fri 09:00: and ends before its last
        (10.5, ("weekday", "evening peak")),  # Fri 16:30
        (12.5, ("weekday", "off-peak")),  # Fri 18:30
        (25.0, ("weekend", "morning peak")),  # Sat 07:00
        (72.0, ("weekday", "off-peak")),  # Mon 06:00
    ],
)
def test_periods_are_morning_and_evening_peaks_of_the_local_clock(hours_after: float, expected) -> None:
    assert period_of(FRIDAY_6AM + dt.timedelta(hours=hours_after)) == expected


def test_the_summary_counts_conflicts_by_day_type_period_type_and_severity_with_hours_observed() -> None:
    h = 3600.0
    conflicts = pd.DataFrame(
        {
            "t_min_ttc": [1 * h, 1.5 * h, 10.5 * h, 12.5 * h, 25 * h],
            "conflict_type": ["pedestrian", "rear_end", "pedestrian", "crossing", "head_on"],
            "severity": ["serious", "conflict", "conflict", "serious", "serious"],
        }
    )
    summary = summarize(conflicts, start=FRIDAY_6AM, span_s=(0.0, 26 * h)).set_index(["day_type", "period"])
    assert summary.loc[
        ("weekday", "morning peak"), ["total", "serious", "conflict", "pedestrian", "rear_end"]
    ].tolist() == [2, 1, 1, 1, 1]
    assert summary.loc[("weekday", "evening peak"), "pedestrian"] == 1
    assert summary.loc[("weekday", "off-peak"), "crossing"] == 1
    assert summary.loc[("weekend", "morning peak"), "head_on"] == 1
    assert summary.loc[("all", "all"), "total"] == 5
    # Friday 06:00 to Saturday 08:00: 2 h morning peak, 2 h evening peak, 14 h off-peak on the
    # weekday; 1 h morning peak (07:00-08:00) and 7 h off-peak on the weekend.
    assert summary["hours"].to_dict() == pytest.approx(
        {
            ("weekday", "morning peak"): 2,
            ("weekday", "evening peak"): 2,
            ("weekday", "off-peak"): 14,
            ("weekend", "morning peak"): 1,
            ("weekend", "evening peak"): 0,
            ("weekend", "off-peak"): 7,
            ("all", "all"): 26,
        }
    )


def test_without_a_study_start_the_summary_has_one_unknown_period() -> None:
    conflicts = find_conflicts(three_rear_ends()).conflicts
    summary = summarize(conflicts, start=None)
    assert summary[["day_type", "period", "total"]].values.tolist() == [["unknown", "unknown", 2], ["all", "all", 2]]
    buf = io.StringIO()
    write_summary(summary, buf)
    assert buf.getvalue().startswith("day_type,period,hours,total,serious,conflict,pedestrian,rear_end")
