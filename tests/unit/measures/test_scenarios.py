"""Analytic scenes: TTC, PET and the SSAM set computed by hand in each test.

Cars are 4 m x 2 m rectangles, pedestrians discs of radius 0.3 m, sampled at 15 Hz. A road user
that "brakes" or "stops" at a tick changes velocity at that tick (``scenes.piecewise``): the file's
velocity at a tick is the one it keeps until the next tick, as a tracker's smoother reports it.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from core.measures import (
    ConflictSettings,
    find_conflicts,
    interaction_indicators,
    post_encroachment_time,
    zones_from_site,
)
from core.measures.interactions import find_interactions
from core.measures.trajectories import trajectories_from_frame

from .scenes import CAR, DT, PED, piecewise, rows, scene, square, straight, ticks


def only_conflict(table) -> pd.Series:
    assert len(table.conflicts) == 1, table.conflicts
    return table.conflicts.iloc[0]


def test_cars_crossing_at_right_angles_have_the_hand_computed_min_ttc_and_are_a_crossing_conflict() -> None:
    t = ticks(0, 8)
    # A drives east along y = 0 at 10 m/s: x = -50 + 10 t.
    a = straight(1, "car", at=(-50, 0), velocity=(10, 0), t=t, size=CAR)
    # B drives north along x = 0 at 10 m/s, y = -52 + 10 t, and stops dead after the tick t = 3.6
    # (at y = -16, its front at -14: it never reaches A's lane |y| <= 1).
    b = piecewise(
        2,
        "car",
        t=t,
        start=(0, -52),
        size=CAR,
        velocity=lambda t: (np.zeros_like(t), np.where(t <= 3.6 + 1e-9, 10.0, 0.0)),
    )
    table = find_conflicts(scene(a, b))
    row = only_conflict(table)
    # At t = 3.6: A at (-14, 0), B at (0, -16); p = B - A = (14, -16), v = (-10, 10).
    # Slab along x: |14 - 10τ| <= 2 + 1 -> τ in [1.1, 1.7]; along y: |-16 + 10τ| <= 1 + 2 -> [1.3, 1.9].
    # First contact: τ = max(1.1, 1.3) = 1.3 s. Earlier ticks are 1.3 s + (3.6 - t) away; after it B
    # stands still, so TTC is not defined.
    assert row["ttc"] == pytest.approx(1.3, abs=1e-9)
    assert row["t_min_ttc"] == pytest.approx(3.6)
    # Predicted contact at τ = 1.3: A at (-1, 0) spans y >= -1, B at (0, -3) spans y <= -1, both
    # span x in [-1, 1] there: they would meet along y = -1, around (0, -1).
    assert (row["x"], row["y"]) == pytest.approx((0.0, -1.0), abs=0.011)
    assert row["conflict_type"] == "crossing"
    assert row["severity"] == "conflict"
    assert row["conflict_angle"] == pytest.approx(90.0)
    # A reaches the crossing of the centre lines first (14 / 10 = 1.4 s vs 16 / 10 = 1.6 s).
    assert (row["first_id"], row["second_id"]) == (1, 2)
    # B never enters A's path: the swept paths do not intersect, so there is no PET.
    assert math.isnan(row["pet"])
    # DeltaS: |(10, 0) - (0, 10)| = 10 sqrt 2.
    assert row["delta_s"] == pytest.approx(10 * math.sqrt(2))
    assert row["first_movement"] == "EB through"
    assert row["second_movement"] == "NB through"


def test_pet_of_cars_crossing_one_after_the_other_is_the_gap_between_leaving_and_entering_the_square() -> None:
    t = ticks(0, 10)
    a = straight(1, "car", at=(-50, 0), velocity=(10, 0), t=t, size=CAR)  # at x = 0 at t = 5
    b = straight(2, "car", at=(0, -70), velocity=(0, 10), t=t, size=CAR)  # at y = 0 at t = 7
    traj = scene(a, b)
    # The conflict area is the square |x| <= 1, |y| <= 1 (A's lane x B's lane). A's rear (x - 2)
    # leaves it at x = 3, t = 5.3; B's front (y + 2) enters it at y = -3, t = 6.7. PET = 1.4 s.
    ind = interaction_indicators(traj, 0, 1, 0, 150, settings=ConflictSettings())
    assert ind.pet.pet == pytest.approx(1.4, abs=DT / 8)
    assert ind.pet.t_first_left == pytest.approx(5.3, abs=DT / 8)
    assert ind.pet.t_second_arrived == pytest.approx(6.7, abs=DT / 8)
    assert ind.first.track_id == 1
    # Never on a collision course: TTC is not defined at any tick, so this is no conflict.
    assert np.isinf(ind.ttc).all()
    assert len(find_conflicts(traj).conflicts) == 0


def test_pet_of_a_pedestrian_crossing_behind_a_car_is_minimised_over_the_conflict_area() -> None:
    t = ticks(0, 10)
    car = straight(1, "car", at=(-50, 0), velocity=(10, 0), t=t, size=CAR)  # x = -50 + 10 t
    ped = straight(2, "person", at=(0, 0), velocity=(0, 1.5), t=t, size=PED, t_ref=7.0)  # y = 1.5 (t - 7)
    traj = scene(car, ped)
    # A point q = (qx, qy) of the conflict area (|qx| <= 0.3, |qy| <= 1): the car's rear leaves it
    # at t = 5 + (qx + 2) / 10; the disc first covers it when its centre is at qy - sqrt(0.09 - qx²),
    # at t = 7 + (qy - sqrt(0.09 - qx²)) / 1.5. PET(q) is smallest at qy = -1 and at qx where
    # d/dqx = 0: qx / sqrt(0.09 - qx²) = 0.15, i.e. qx = 0.045 / sqrt(1.0225).
    qx = 0.045 / math.sqrt(1.0225)
    expected = 7 + (-1 - math.sqrt(0.09 - qx**2)) / 1.5 - (5 + (qx + 2) / 10)  # = 0.9311 s
    ind = interaction_indicators(traj, 0, 1, 0, 150, settings=ConflictSettings())
    assert ind.pet.pet == pytest.approx(expected, abs=DT / 8)
    assert ind.first.cls == "car"
    assert ind.second.cls == "person"


def test_a_rear_end_approach_has_the_hand_computed_ttc_pet_drac_dr_and_max_d() -> None:
    t = ticks(0, 8)
    # Leader L: 8 m/s from x = 29.2. Follower F: 14 m/s from x = 0 until t = 3, then 8 m/s.
    lead = straight(1, "car", at=(29.2, 0), velocity=(8, 0), t=t, size=CAR)
    accel = np.zeros_like(t)
    for when, value in ((41, -0.3), (42, -2.0), (43, -4.0), (44, -1.0), (45, -6.0)):  # ticks k / 15
        accel[np.isclose(t, when / 15)] = value
    follow = piecewise(
        2,
        "car",
        t=t,
        start=(0, 0),
        size=CAR,
        accel=accel,
        velocity=lambda t: (np.where(t <= 3 + 1e-9, 14.0, 8.0), np.zeros_like(t)),
    )
    row = only_conflict(find_conflicts(scene(lead, follow)))
    # Gap F front -> L rear at t: (29.2 - 2) - (14 t + 2) + 8 t = 25.2 - 6 t, closing at 6 m/s:
    # TTC(t) = 4.2 - t. The minimum is at the last tick before F slows: TTC(3) = 1.2 s.
    assert row["ttc"] == pytest.approx(1.2, abs=1e-9)
    assert row["t_min_ttc"] == pytest.approx(3.0)
    assert row["conflict_type"] == "rear_end"
    assert row["severity"] == "conflict"
    assert (row["first_id"], row["second_id"]) == (1, 2)  # the leader passes every point first
    # After t = 3 the gap is 25.2 - 18 - (14 - 8) / 15 = 6.8 m at 8 m/s for both: PET = 6.8 / 8.
    assert row["pet"] == pytest.approx(6.8 / 8, abs=DT / 8)
    # DRAC = closing speed / (2 TTC) = 6 / (2 x 1.2) = 2.5 m/s², largest at the minimum TTC.
    assert row["drac"] == pytest.approx(2.5)
    assert row["delta_s"] == pytest.approx(6.0)
    assert row["first_speed"] == 8
    assert row["second_speed"] == 14
    # Conflict period: TTC <= 1.5 from t >= 2.7, i.e. ticks 41/15 .. 45/15.
    assert row["t_start"] == pytest.approx(41 / 15)
    assert row["t_end"] == pytest.approx(3.0)
    assert row["max_s"] == pytest.approx(14.0)
    # DR: F's first acceleration <= -0.5 in the period (tick 42: -2.0); MaxD: its lowest (-6.0).
    assert row["dr"] == pytest.approx(-2.0)
    assert row["max_d"] == pytest.approx(-6.0)
    # CSP / CEP of F: x = 14 t at t = 41/15 and t = 3.
    assert (row["second_csp_x"], row["second_cep_x"]) == pytest.approx((14 * 41 / 15, 42.0))
    assert (row["first_csp_x"], row["first_cep_x"]) == pytest.approx((29.2 + 8 * 41 / 15, 29.2 + 24))


def test_a_head_on_approach_stopped_in_time_is_a_serious_head_on_conflict() -> None:
    t = ticks(0, 6)
    stop = 58 / 15  # both stop dead after this tick

    def moving(speed: float):
        return lambda t: (np.where(t <= stop + 1e-9, speed, 0.0), np.zeros_like(t))

    a = piecewise(1, "car", t=t, start=(-50, 0), velocity=moving(10.0), size=CAR)
    b = piecewise(
        2,
        "car",
        t=t,
        start=(50, 0.5),
        velocity=moving(-10.0),
        size=CAR,
    )
    b["heading_deg"] = 180.0
    row = only_conflict(find_conflicts(scene(a, b)))
    # Fronts 100 - 4 = 96 m apart at t = 0, closing at 20 m/s (lanes overlap: |0.5| < 1 + 1):
    # TTC(t) = 4.8 - t; at the last moving tick 58/15: 4.8 - 3.8667 = 0.9333 s.
    assert row["ttc"] == pytest.approx(4.8 - stop, abs=1e-9)
    assert row["conflict_type"] == "head_on"
    assert row["severity"] == "serious"
    assert abs(row["conflict_angle"]) == pytest.approx(180.0)


def right_turn_and_pedestrian(brake: float = 8.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A car turns right (east -> south) on a 10 m arc at 5 m/s, reaching (0, 0) heading south at
    t = 3, then brakes at ``brake`` m/s²; a pedestrian walks west along y = -7 at 1.5 m/s."""
    t = ticks(0, 6)
    omega, r = 0.5, 10.0  # 5 m/s on a 10 m radius
    phi = np.pi / 2 - omega * (t - 3 + np.pi / 2 / omega)  # pi/2 (heading east) ... 0 at t = 3
    arc = t <= 3 + 1e-9
    u = np.clip(t - 3, 0, 5 / brake)
    x = np.where(arc, -r + r * np.cos(phi), 0.0)
    y = np.where(arc, r * np.sin(phi), -(5 * u - brake * u * u / 2))
    vx = np.where(arc, 5 * np.sin(phi), 0.0)
    vy = np.where(arc, -5 * np.cos(phi), -(5 - brake * u))
    heading = np.where(arc, np.degrees(np.arctan2(vy, vx)), -90.0)
    accel = np.where(t > 3 + 1e-9, np.where(u < 5 / brake, -brake, 0.0), 0.0)
    car = rows(1, "car", t, x, y, vx, vy, size=CAR, heading_deg=heading, accel=accel)
    ped = straight(2, "person", at=(1.5, -7), velocity=(-1.5, 0), t=t, size=PED, t_ref=3.0)
    return car, ped


SITE = {
    "zones": [
        {"name": "Crosswalk S", "kind": "crosswalk", "polygon": square(-8, -8.5, 8, -5.5)},
        {"name": "EB", "kind": "approach", "polygon": square(-60, 5, -10.5, 15)},
    ]
}


def test_a_pedestrian_stepping_out_in_front_of_a_right_turning_car_is_typed_by_movement_and_crosswalk() -> None:
    car, ped = right_turn_and_pedestrian()
    table = find_conflicts(scene(car, ped), zones=zones_from_site(SITE))
    row = only_conflict(table)
    # At t = 3 the car is at (0, 0) heading south at 5 m/s, its front at y = -2; the pedestrian is
    # at (1.5, -7) walking west at 1.5 m/s. The front face meets the disc when -2 - 5τ = -7 + 0.3:
    # τ = 4.7 / 5 = 0.94 s, the disc then at x = 1.5 - 1.5 x 0.94 = 0.09, inside |x| <= 1 (the
    # side x = 1 + 0.3 is reached at τ = 0.133 while the car is still far north: no earlier contact).
    assert row["ttc"] == pytest.approx(0.94, abs=1e-6)
    assert row["t_min_ttc"] == pytest.approx(3.0)
    assert (row["x"], row["y"]) == pytest.approx((0.09, -6.7), abs=1e-6)
    assert row["conflict_type"] == "pedestrian"
    assert row["severity"] == "serious"
    assert row["zone"] == "Crosswalk S"
    # The pedestrian reaches the crossing of the two paths first (1.5 / 1.5 = 1 s vs 7 / 5 = 1.4 s).
    assert (row["first_class"], row["second_class"]) == ("person", "car")
    assert row["second_movement"] == "EB right"
    assert row["first_movement"] == "walk WB"
    # The car braked at 8 m/s² from the tick after t = 3: DR and MaxD are -8; it stopped 1.56 m on,
    # its front at -3.56 m, short of the pedestrian's path: no shared position, no PET.
    assert row["dr"] == pytest.approx(-8.0)
    assert row["max_d"] == pytest.approx(-8.0)
    assert math.isnan(row["pet"])


def test_road_users_side_by_side_at_the_same_speed_are_no_conflict_even_with_jitter() -> None:
    t = ticks(0, 30)
    rng = np.random.default_rng(3)
    a = straight(1, "car", at=(-150, 0), velocity=(10, 0), t=t, size=CAR)
    b = straight(2, "car", at=(-150, 3.5), velocity=(10, 0), t=t, size=CAR)
    # A cyclist riding 0.3 m beside the car's kerb side (1 + 0.3 + 0.3 m from its axis).
    bike = straight(3, "bicycle", at=(-151, -1.6), velocity=(10, 0), t=t, size=(1.8, 0.6))
    for df in (a, b, bike):
        # Tracker noise: 5 cm on positions, 0.25 m/s on each velocity component. A single tick
        # whose lateral noise closes the 0.3 m gap at 0.3 m/s would read as a 1 s TTC.
        df["x"] += rng.normal(0, 0.05, len(df))
        df["y"] += rng.normal(0, 0.05, len(df))
        df["vx"] += rng.normal(0, 0.25, len(df))
        df["vy"] += rng.normal(0, 0.25, len(df))
    traj = scene(a, b, bike)
    table = find_conflicts(traj)
    assert table.flags.empty  # on no list at all, not only off the conflict table
    assert len(table.interactions) == 3  # they do interact (within 50 m), they just never close in
    # The instantaneous relative speed would let single noisy ticks through as conflicts.
    assert len(find_conflicts(traj, settings=ConflictSettings(relative_speed_window_s=0)).conflicts) > 0


def test_stopped_and_queued_vehicles_with_overlapping_boxes_are_no_conflict() -> None:
    t = ticks(0, 30)
    still = (0.0, 0.0)
    # A queue of three cars whose (oversized) boxes overlap by 0.5 m, standing for 30 s with jitter:
    # SUMO's TTC = 0 case (#5527). No one moves, so TTC is not defined.
    queue = [straight(k + 1, "car", at=(-3.5 * k, 0), velocity=still, t=t, size=CAR) for k in range(3)]
    rng = np.random.default_rng(5)
    for df in queue:
        df["x"] += rng.normal(0, 0.03, len(df))
        df["vx"] = rng.normal(0, 0.05, len(df))
    # A pedestrian walks past the queue's head 0.1 m from its front bumper.
    ped = straight(9, "person", at=(2.4, -20), velocity=(0, 1.4), t=t, size=PED)
    table = find_conflicts(scene(*queue, ped))
    assert table.flags.empty  # on no list at all, not only off the conflict table


def test_an_overlap_that_appears_from_nowhere_is_a_tracking_artefact_not_a_ttc_of_zero() -> None:
    t = ticks(0, 10)
    a = straight(1, "car", at=(-60, 0), velocity=(10, 0), t=t, size=CAR)
    b = straight(2, "car", at=(-60, 3.5), velocity=(10, 0), t=t, size=CAR)
    # For half a second, B's track jumps into A's lane (an ID switch), then back.
    glitch = (t > 4) & (t < 4.5)
    b.loc[glitch, "y"] = 0.8
    b.loc[glitch, "vy"] = -1.0  # a smoother would show some lateral speed
    table = find_conflicts(scene(a, b))
    assert table.flags.empty  # on no list at all, not only off the conflict table
    assert sum(ind.suspect_overlap_steps for ind in table.indicators) > 0


def _crossing_with_a_car_tracked_for(seconds: float) -> pd.DataFrame:
    """A pedestrian crossing (x = 0, northbound 1.5 m/s) and a car (eastbound 10 m/s) whose track exists only for
    ``seconds`` around the moment its TTC with the pedestrian is 1.0 s (t = 4), the pedestrian tracked 10 s."""
    ped = straight(1, "person", at=(0, -1.5), velocity=(0, 1.5), t=ticks(0, 10), size=PED, t_ref=4.0)
    # The car's front reaches x = -0.3 (the disc's edge) 1.0 s after t = 4: centre at x = -12.3 at t = 4.
    car = straight(
        2, "car", at=(-12.3, 0), velocity=(10, 0), t=ticks(4 - seconds / 2, 4 + seconds / 2), size=CAR, t_ref=4.0
    )
    return scene(ped, car)


def test_a_road_user_tracked_for_less_than_a_second_is_left_out_with_a_warning_that_names_it() -> None:
    short = find_conflicts(_crossing_with_a_car_tracked_for(0.8))
    assert len(short.conflicts) == 0
    (warning,) = [w for w in short.warnings if w.code == "short_tracks"]
    assert warning.tracks == ("2",)
    assert "1 of 2 tracks last less than 1 s" in warning.message
    # The same car tracked for 1.2 s, or for 0.8 s with min_track_duration_s = 0, is analysed; its TTC falls from
    # 1.0 s at t = 4 by a second per second until its track ends, at 4 + seconds / 2. A minimum where a track ends
    # was not observed (the TTC was still falling): the flag is on "needs a look", not in the conflict table.
    for seconds, settings in ((1.2, ConflictSettings()), (0.8, ConflictSettings(min_track_duration_s=0.0))):
        table = find_conflicts(_crossing_with_a_car_tracked_for(seconds), settings=settings)
        assert table.conflicts.empty and len(table.flags) == 1
        row = table.flags.iloc[0]
        assert row["ttc"] == pytest.approx(1.0 - seconds / 2, abs=1e-6)
        assert row["t_min_ttc"] == pytest.approx(4.0 + seconds / 2)
        assert row["listing"] == "needs_look" and "its minimum was not observed" in row["reason"]
        assert not [w for w in table.warnings if w.code == "short_tracks"]


def test_a_near_miss_that_never_touches_has_no_ttc_with_extents_but_a_point_ttc_and_a_pet() -> None:
    t = ticks(0, 10)
    ped = straight(1, "person", at=(0, 0), velocity=(0, 1.5), t=t, size=PED, t_ref=4.5)  # y = 1.5 (t - 4.5)
    car = straight(2, "car", at=(-60, 0), velocity=(10, 0), t=t, size=CAR)  # front at -58 + 10 t
    traj = scene(ped, car)
    table = find_conflicts(traj)
    assert table.flags.empty  # on no list at all, not only off the conflict table
    ind = interaction_indicators(traj, 0, 1, 0, 150, settings=ConflictSettings())
    # The pedestrian is out of the car's lane (y > 1 + 0.3) at t = 4.5 + 1.3 / 1.5 = 5.37, before the
    # car's front reaches x = -0.3 at t = 5.77: at constant velocity they never touch.
    assert np.isinf(ind.ttc).all()
    # The reference points do close in, so the point-based TTC is finite.
    assert np.isfinite(ind.min_ttc_point)
    assert ind.min_ttc_point > 0
    # PET: the disc last covers q = (qx, 1) at t = 4.5 + (1 + sqrt(0.09 - qx²)) / 1.5, the front
    # arrives at t = (qx + 58) / 10; the minimum is at qx = -0.045 / sqrt(1.0225).
    qx = -0.045 / math.sqrt(1.0225)
    expected = (qx + 58) / 10 - 4.5 - (1 + math.sqrt(0.09 - qx**2)) / 1.5  # = 0.4311 s
    assert ind.pet.pet == pytest.approx(expected, abs=DT / 8)
    assert ind.first.cls == "person"


def test_no_trajectories_give_an_empty_conflicts_table_with_every_column() -> None:
    from core.measures import ALL_COLUMNS, Trajectories

    table = find_conflicts(Trajectories.empty())
    assert list(table.conflicts.columns) == list(ALL_COLUMNS)
    assert table.flags.empty  # on no list at all, not only off the conflict table
    assert len(table.interactions) == 0
    header = pd.DataFrame(columns=["track_id", "class", "t", "x", "y"])
    assert find_conflicts(trajectories_from_frame(header)).conflicts.empty


def test_a_single_road_user_has_no_interactions() -> None:
    traj = scene(straight(1, "car", at=(0, 0), velocity=(10, 0), t=ticks(0, 5), size=CAR))
    assert len(find_interactions(traj)) == 0
    assert find_conflicts(traj).conflicts.empty


def test_the_min_ttc_of_a_pedestrian_conflict_is_stable_under_position_jitter() -> None:
    car, ped = right_turn_and_pedestrian()
    clean = only_conflict(find_conflicts(scene(car, ped)))["ttc"]
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(5):
        noisy = []
        for df in (car, ped):
            df = df.drop(columns=["vx", "vy", "speed", "accel"]).copy()  # velocities from the positions
            df["x"] += rng.normal(0, 0.05, len(df))
            df["y"] += rng.normal(0, 0.05, len(df))
            noisy.append(df)
        table = find_conflicts(trajectories_from_frame(pd.concat(noisy)))
        row = only_conflict(table)
        worst = max(worst, abs(row["ttc"] - clean))
    # 5 cm of jitter, velocities by smoothed differentiation: min TTC within 0.2 s (the issue's
    # target for pedestrian conflicts).
    assert worst <= 0.2


def test_pet_is_never_negative() -> None:
    rng = np.random.default_rng(2)
    t = ticks(0, 12)
    for _ in range(20):
        a = straight(
            1,
            "car",
            at=(rng.uniform(-5, 5), 0),
            velocity=(rng.uniform(5, 15), 0),
            t=t,
            size=CAR,
            t_ref=rng.uniform(3, 9),
        )
        b = straight(
            2, "person", at=(0, 0), velocity=(0, rng.uniform(0.8, 2.0)), t=t, size=PED, t_ref=rng.uniform(3, 9)
        )
        traj = scene(a, b)
        fa, fb = (np.column_stack([traj.x[traj.rows(k)], traj.y[traj.rows(k)]]) for k in (0, 1))
        from core.measures.interactions import footprints_of

        r = post_encroachment_time(
            traj.t[traj.rows(0)],
            fa,
            footprints_of(traj, np.arange(*traj.rows(0).indices(traj.n_rows))),
            traj.t[traj.rows(1)],
            fb,
            footprints_of(traj, np.arange(*traj.rows(1).indices(traj.n_rows))),
            max_pet=10.0,
        )
        assert r.pet >= 0
