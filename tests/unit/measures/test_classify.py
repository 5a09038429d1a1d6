"""Severity, type, movements and zones: thresholds only, re-classified without recomputation."""

from __future__ import annotations

import math

import pytest

import core.measures.pipeline as pipeline
from core.measures import (
    CYCLIST,
    PEDESTRIAN,
    VEHICLE,
    ConflictSettings,
    Movement,
    conflict_type,
    find_conflicts,
    movement_label,
    severity,
    zone_at,
    zones_from_site,
)

from .scenes import CAR, scene, square, straight, three_rear_ends, ticks


def by_follower(table) -> dict[int, str]:
    return dict(zip(table.conflicts["second_id"], table.conflicts["severity"], strict=True))


def test_severity_follows_the_ssam_thresholds_by_default() -> None:
    table = find_conflicts(three_rear_ends())
    # min TTC 0.8 <= 1.0: serious; 1.25 <= 1.5: conflict; 2.0 > 1.5: not a conflict.
    assert by_follower(table) == {2: "serious", 4: "conflict"}
    assert table.conflicts["ttc"].tolist() == pytest.approx([0.8, 1.25])


def test_new_thresholds_reclassify_without_recomputing_anything(monkeypatch) -> None:
    table = find_conflicts(three_rear_ends())

    def forbidden(*args, **kwargs):
        raise AssertionError("re-classification must not recompute")

    monkeypatch.setattr(pipeline, "find_interactions", forbidden)
    monkeypatch.setattr(pipeline, "compute_indicators", forbidden)
    looser = table.reclassify(ttc_conflict_s=2.5, ttc_serious_s=1.3)
    assert by_follower(looser) == {2: "serious", 4: "serious", 6: "conflict"}
    stricter = looser.reclassify(ttc_conflict_s=1.0, ttc_serious_s=0.5)
    assert by_follower(stricter) == {2: "conflict"}
    assert by_follower(stricter.reclassify(ConflictSettings())) == by_follower(table)


def test_the_pet_window_only_blanks_pets_above_it() -> None:
    table = find_conflicts(three_rear_ends())
    pets = table.conflicts["pet"]
    assert pets.notna().all()
    narrow = table.reclassify(pet_window_s=float(pets.min()) + 1e-6)
    assert narrow.conflicts["pet"].notna().sum() == 1
    assert len(narrow) == len(table)


def test_reclassifying_with_a_changed_compute_setting_is_refused() -> None:
    table = find_conflicts(three_rear_ends())
    with pytest.raises(ValueError, match="max_distance_m"):
        table.reclassify(max_distance_m=30.0)


@pytest.mark.parametrize(
    "changes",
    [
        {"ttc_serious_s": 2.0},  # serious above conflict
        {"ttc_conflict_s": 4.0},  # above what the candidates were screened for
        {"pet_window_s": 20.0},
        {"rear_end_max_deg": 90.0},
        {"max_distance_m": 0.0},
        {"min_relative_speed_mps": -1.0},
        {"pair_kinds": (("pedestrian", "tram"),)},
    ],
)
def test_settings_that_make_no_sense_are_refused(changes) -> None:
    with pytest.raises(ValueError, match="Invalid conflict settings"):
        ConflictSettings(**changes)


def test_severity_boundaries_are_inclusive() -> None:
    s = ConflictSettings()
    assert [severity(v, s) for v in (0.0, 1.0, 1.0001, 1.5, 1.5001, math.inf)] == [
        "serious",
        "serious",
        "conflict",
        "conflict",
        "",
        "",
    ]


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, "rear_end"),
        (29.9, "rear_end"),
        (-29.9, "rear_end"),
        (30.0, "lane_change"),
        (60.0, "lane_change"),
        (85.0, "lane_change"),
        (-45.0, "lane_change"),
        (85.1, "crossing"),
        (90.0, "crossing"),
        (-120.0, "crossing"),
        (149.9, "crossing"),
        (150.0, "head_on"),
        (180.0, "head_on"),
        (-170.0, "head_on"),
        (float("nan"), "unclassified"),
    ],
)
def test_vehicle_pairs_are_typed_by_conflict_angle(angle: float, expected: str) -> None:
    assert conflict_type(angle, VEHICLE, VEHICLE, ConflictSettings()) == expected
    assert conflict_type(angle, CYCLIST, VEHICLE, ConflictSettings()) == expected


def test_any_pair_with_a_pedestrian_is_a_pedestrian_conflict() -> None:
    assert conflict_type(0.0, PEDESTRIAN, VEHICLE, ConflictSettings()) == "pedestrian"
    assert conflict_type(90.0, VEHICLE, PEDESTRIAN, ConflictSettings()) == "pedestrian"


def test_angle_limits_are_study_settings() -> None:
    wide = ConflictSettings(rear_end_max_deg=45.0, crossing_min_deg=60.0, head_on_min_deg=170.0)
    assert [conflict_type(a, VEHICLE, VEHICLE, wide) for a in (40, 50, 65, 160, 175)] == [
        "rear_end",
        "lane_change",
        "crossing",
        "crossing",
        "head_on",
    ]


@pytest.mark.parametrize(
    ("turn", "expected"),
    [
        (0.0, "EB through"),
        (44.0, "EB through"),
        (-44.0, "EB through"),
        (45.0, "EB left"),
        (90.0, "EB left"),
        (-90.0, "EB right"),
        (-134.0, "EB right"),
        (135.0, "EB u-turn"),
        (-180.0, "EB u-turn"),
    ],
)
def test_a_vehicle_movement_is_its_approach_and_its_turn(turn: float, expected: str) -> None:
    movement = Movement("EB", 0.0, turn, turn)
    assert movement_label(movement, VEHICLE, turn_min_deg=45.0, u_turn_min_deg=135.0) == expected


def test_a_pedestrian_movement_is_its_walking_direction() -> None:
    assert movement_label(Movement("NB", 95.0, 95.0, 0.0), PEDESTRIAN, turn_min_deg=45, u_turn_min_deg=135) == (
        "walk NB"
    )


def test_the_approach_comes_from_the_first_approach_zone_a_vehicle_is_in_else_the_compass() -> None:
    t = ticks(0, 8)
    zones = zones_from_site({"zones": [{"name": "West leg", "kind": "approach", "polygon": square(-80, -5, -10, 5)}]})
    car_in_zone = straight(1, "car", at=(-60, 0), velocity=(10, 0), t=t, size=CAR)
    car_elsewhere = straight(2, "car", at=(20, -60), velocity=(0, 10), t=t, size=CAR)
    traj = scene(car_in_zone, car_elsewhere)
    from core.measures import track_movement

    assert track_movement(traj, 0, zones).approach == "West leg"
    assert track_movement(traj, 1, zones).approach == "NB"
    assert track_movement(traj, 1, zones).turn_deg == pytest.approx(0.0, abs=1e-6)


def test_a_conflict_point_in_a_crosswalk_inside_an_approach_is_named_after_the_crosswalk() -> None:
    zones = zones_from_site(
        [
            {"name": "EB", "kind": "approach", "polygon": square(-30, -10, 0, 10)},
            {"name": "Crosswalk W", "kind": "crosswalk", "polygon": square(-15, -8, -12, 8)},
        ]
    )
    assert zone_at(-13.5, 0.0, zones) == "Crosswalk W"
    assert zone_at(-20.0, 0.0, zones) == "EB"
    assert zone_at(50.0, 0.0, zones) == ""
    assert zone_at(float("nan"), 0.0, zones) == ""


def test_a_zone_of_an_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="kind"):
        zones_from_site([{"name": "Z", "kind": "parking", "polygon": square(0, 0, 1, 1)}])
