"""SSAM 3.0's conflict listing (core.measures.ssam_listing): SSAM's own formulas (SSAMDLL/src/Event.cpp,
Event::CalcMeasures) on known answers, and the empty table."""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest

from core.measures.ssam_listing import (
    LISTING_LABELS,
    SSAM_LABELS,
    clock_angle,
    conflict_angle_deg,
    crash_velocities,
    heading_deg,
    integer_ids,
    ssam_listing,
    ssam_type,
    write_ssam_listing,
)


@pytest.mark.parametrize(
    ("angle", "clock"),
    [(0.0, "6:00"), (90.0, "3:00"), (-90.0, "9:00"), (180.0, "12:00"), (-180.0, "12:00"), (45.0, "4:30")],
)
def test_the_clock_angle_is_six_minus_the_angle_over_thirty(angle: float, clock: str) -> None:
    assert clock_angle(angle) == clock


def test_the_clock_angle_keeps_one_to_twelve_and_never_sixty_minutes() -> None:
    assert clock_angle(170.0) == "12:20"  # 6 − 170/30 = 0.33 → 12.33
    assert clock_angle(-179.99) == "11:59"  # 11.9997 o'clock: 60 minutes rounded, capped at 59 as SSAM does
    assert clock_angle(math.nan) == ""


def test_the_conflict_angle_wraps_into_minus_180_to_180() -> None:
    assert conflict_angle_deg(350.0, 10.0) == 20.0
    assert conflict_angle_deg(10.0, 350.0) == -20.0
    assert conflict_angle_deg(90.0, 0.0) == -90.0
    assert conflict_angle_deg(0.0, 180.0) == 180.0


def test_the_heading_is_the_csp_to_cep_direction_else_the_footprints() -> None:
    assert heading_deg(0.0, 2.0, 45.0) == 90.0
    assert heading_deg(-1.0, 0.0, 45.0) == 180.0
    assert heading_deg(0.0, -3.0, 45.0) == 270.0
    assert heading_deg(0.0, 0.0, 45.0) == 45.0, "did not move: its footprint's heading, as SSAM's rear → front"
    assert heading_deg(math.nan, math.nan, -90.0) == 270.0
    assert math.isnan(heading_deg(math.nan, 0.0, math.nan))


def test_ssams_type_is_ours_where_it_has_it_else_its_angle_rule() -> None:
    assert [ssam_type(t, 0.0) for t in ("rear_end", "crossing", "lane_change", "unclassified")] == [
        "rear end",
        "crossing",
        "lane change",
        "unclassified",
    ]
    assert [ssam_type("pedestrian", a) for a in (10.0, -29.9, 30.0, 80.0, 80.1, -170.0)] == [
        "rear end",
        "rear end",
        "lane change",
        "lane change",
        "crossing",
        "crossing",
    ]
    assert ssam_type("head_on", 179.0) == "crossing"
    assert ssam_type("pedestrian", math.nan) == "unclassified"


def test_the_crash_of_two_equal_road_users_head_on_stops_both() -> None:
    post_v, _, first_dv, second_dv = crash_velocities((10.0, 10.0), (0.0, 180.0), (8.0, 8.0))
    assert post_v == pytest.approx(0.0, abs=1e-12)
    assert (first_dv, second_dv) == (pytest.approx(10.0), pytest.approx(10.0))


def test_a_light_road_user_takes_the_larger_change_of_velocity() -> None:
    # A 1 m² pedestrian at rest hit by an 8 m² car at 9 m/s east: v_pc = 8 × 9 / 9 = 8 m/s east.
    post_v, post_heading, first_dv, second_dv = crash_velocities((0.0, 9.0), (90.0, 0.0), (1.0, 8.0))
    assert post_v == pytest.approx(8.0)
    assert post_heading == pytest.approx(0.0, abs=1e-9)
    assert (first_dv, second_dv) == (pytest.approx(8.0), pytest.approx(1.0))
    assert crash_velocities((1.0, 2.0), (0.0, 0.0), (0.0, 0.0))[0] == 0.0, "no masses: SSAM's zero"


def test_integer_ids_keep_ours_when_they_are_integers_else_number_them() -> None:
    assert integer_ids(["3", "11", "-2"]) == {"3": 3, "11": 11, "-2": -2}
    assert integer_ids(["ped-1", "7"]) == {"ped-1": 1, "7": 2}
    assert integer_ids(["01", "1"]) == {"01": 1, "1": 2}, "two that read as one integer are numbered"
    assert integer_ids([]) == {}


def test_the_listing_of_no_conflicts_is_ssams_header_and_ours() -> None:
    listing = ssam_listing(pd.DataFrame(columns=["first_id", "second_id"]), trj_file="x.csv")
    assert tuple(listing.columns) == LISTING_LABELS
    assert LISTING_LABELS[: len(SSAM_LABELS)] == SSAM_LABELS and len(SSAM_LABELS) == 44
    buffer = io.StringIO()
    write_ssam_listing(listing, buffer)
    assert buffer.getvalue() == ",".join(LISTING_LABELS) + "\n"


def test_a_rear_end_row_by_hand() -> None:
    # Two 4 × 2 m cars going east along y = 0: the first at 10 m/s from x = 20, the second at 15 m/s from x = 0;
    # over the conflict period each moves east (CSP → CEP), so both headings are 0° and the angle 0°.
    row = {
        "t_min_ttc": 2.0,
        "x": 24.0,
        "y": 0.0,
        "conflict_type": "rear_end",
        "first_id": "8",
        "second_id": "9",
        "first_class": "car",
        "second_class": "car",
        "ttc": 1.2,
        "pet": np.nan,
        "max_s": 15.0,
        "delta_s": 5.0,
        "dr": -1.0,
        "max_d": -2.5,
        "conflict_id": "8-9-20",
        "first_speed": 10.0,
        "second_speed": 15.0,
        "first_csp_x": 20.0,
        "first_csp_y": 0.0,
        "first_cep_x": 30.0,
        "first_cep_y": 0.0,
        "second_csp_x": 0.0,
        "second_csp_y": 0.0,
        "second_cep_x": 15.0,
        "second_cep_y": 0.0,
        "first_length": 4.0,
        "first_width": 2.0,
        "first_heading_deg": 0.0,
        "second_length": 4.0,
        "second_width": 2.0,
        "second_heading_deg": 0.0,
    }
    out = ssam_listing(pd.DataFrame([row]), trj_file="a.csv").iloc[0]
    assert (out["FirstVID"], out["SecondVID"], out["ConflictType"], out["ClockAngle"]) == (8, 9, "rear end", "6:00")
    assert (out["ConflictAngle"], out["FirstHeading"], out["SecondHeading"]) == (0.0, 0.0, 0.0)
    assert out["PostCrashV"] == pytest.approx(12.5)  # equal masses: the mean velocity
    assert (out["FirstDeltaV"], out["SecondDeltaV"], out["MaxDeltaV"]) == (2.5, 2.5, 2.5)
    assert (out["FirstLink"], out["FirstLane"], out["Pedestrian"]) == (0, 0, 0)
    assert math.isnan(out["PET"]) and math.isnan(out["mTTC"]) and math.isnan(out["P(UEA)"])
    buffer = io.StringIO()
    write_ssam_listing(pd.DataFrame([out]), buffer)
    cells = dict(zip(LISTING_LABELS, buffer.getvalue().splitlines()[1].split(","), strict=True))
    assert (cells["TTC"], cells["PET"], cells["ConflictID"], cells["FirstVID"]) == ("1.20", "", "C8-9-20", "8")
