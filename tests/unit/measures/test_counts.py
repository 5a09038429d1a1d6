"""Turning-movement counts: who is counted, when, under which movement; intervals, peak hour and PHF."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest

from core.measures import MovementPath, Trajectories, Zone, assign_movements, trajectories_from_frame
from core.measures.counts import COUNT_COLUMNS, count_study, count_table, peak_hour, read_counts, write_counts
from core.measures.crosswalks import CrosswalkAxis, track_crossings

from .scenes import CAR, PED, rows, straight, ticks

#: The EB approach (inbound lanes west of the stop line at x = -14.5) and the west crosswalk (x -13.5..-10.5).
EB = Zone("EB", "approach", np.array([[-40.0, -7.0], [-14.5, -7.0], [-14.5, 0.0], [-40.0, 0.0]]))
WEST = Zone("Crosswalk West", "crosswalk", np.array([[-13.5, -7.0], [-10.5, -7.0], [-10.5, 7.0], [-13.5, 7.0]]))
ZONES = (EB, WEST)
EB_THROUGH = MovementPath(
    "EB through", "EB through", np.column_stack([np.arange(-40.0, 41.0), np.full(81, -1.75)]), 2.0, 5
)


def _car(track_id: int, start: float, y: float = -1.75, cls: str = "car") -> pd.DataFrame:
    """A car driving east at 10 m/s from x = -30 at ``start`` for 5 s: it crosses the stop line (x = -14.5) at
    ``start + 1.55`` s; its last row in the approach is at ``start + 23/15`` s."""
    return straight(
        track_id, cls, at=(-30.0, y), velocity=(10.0, 0.0), t=ticks(start, start + 5), size=CAR, t_ref=start
    )


def _walker(
    track_id: int, at: tuple[float, float], velocity: tuple[float, float], t0: float, t1: float
) -> pd.DataFrame:
    return straight(track_id, "person", at=at, velocity=velocity, t=ticks(t0, t1), size=PED, t_ref=t0)


def _scene() -> Trajectories:
    return trajectories_from_frame(
        pd.concat(
            [
                _car(1, 0.0),  # enters at 1.53 s: interval 0
                _car(2, 58.0),  # 59.53 s: interval 0
                _car(3, 59.0),  # 60.53 s: interval 60, the next one
                _car(4, 10.0, y=-5.25, cls="truck"),  # 3.5 m off the only movement path: its own turn
                # Lost 4.5 m past the stop line, on no movement path: which way it went is not known.
                straight(9, "car", at=(-30.0, -5.25), velocity=(10.0, 0.0), t=ticks(30, 32), size=CAR, t_ref=30),
                straight(5, "car", at=(-20.0, -1.75), velocity=(0.0, 0.0), t=ticks(0, 30), size=CAR),  # queued
                _walker(6, (-12.0, -9.0), (0.0, 1.5), 20.0, 32.0),  # kerb to kerb northbound
                _walker(7, (-30.0, -9.0), (1.5, 0.0), 0.0, 30.0),  # along the sidewalk, past the crosswalk's end
                _walker(8, (-12.0, 0.0), (0.0, 1.5), 70.0, 76.0),  # first seen in the middle of the crosswalk
            ],
            ignore_index=True,
        )
    )


def test_each_road_user_is_counted_once_in_the_interval_it_enters_and_none_is_dropped() -> None:
    traj = _scene()
    counts = count_study(traj, ZONES, assign_movements(traj, (EB_THROUGH,), ZONES), interval_s=60.0, span=(0.0, 120.0))
    table = counts.table[counts.table["count"] > 0]
    got = {(r.interval_start, r.approach, r.movement, r["class"]): r["count"] for _, r in table.iterrows()}
    assert got == {
        (0.0, "EB", "through", "car"): 2,
        (60.0, "EB", "through", "car"): 1,
        (0.0, "EB", "through", "truck"): 1,
        (0.0, "EB", "unassigned", "car"): 1,
        (0.0, "", "crosswalk:Crosswalk West:NB", "person"): 1,
        (60.0, "", "crosswalk:Crosswalk West:unassigned", "person"): 1,
    }
    assert counts.not_entered == 1  # the queued car never crossed the stop line
    assert list(counts.table.columns) == list(COUNT_COLUMNS)
    # Every series in every interval: the zeros are rows too (2 intervals × 5 series).
    assert len(counts.table) == 2 * 5 and set(counts.table["interval_s"]) == {60.0}
    assert counts.unassigned_share("vehicle") == pytest.approx(0.2)
    by = counts.users.set_index("track_id")["assigned_by"]
    assert (by[1], by[4], by[9], by[6], by[8]) == ("path", "turn", "", "crossing", "")
    assert counts.unassigned_share("pedestrian") == pytest.approx(0.5)
    pedestrian = counts.users[counts.users["kind"] == "pedestrian"].iloc[0]
    assert pedestrian["t"] == pytest.approx(20.0 + 2.0 / 1.5, abs=1 / 15)  # stepped onto the crosswalk at y = -7


def test_without_movements_a_vehicle_has_its_own_turn_once_the_turn_is_over() -> None:
    t = ticks(0, 6)
    # Straight east to the stop line, then a quarter circle (radius 8 m) to the left, then north.
    s = 10.0 * t
    arc = np.clip((s - 15.0) / 8.0, 0.0, np.pi / 2)
    x = np.where(s < 15.0, -30.0 + s, -15.0 + 8.0 * np.sin(arc) + np.clip(s - 15.0 - 8.0 * np.pi / 2, 0, None) * 0)
    y = np.where(s < 15.0, -1.75, -1.75 + 8.0 * (1 - np.cos(arc)) + np.clip(s - 15.0 - 8.0 * np.pi / 2, 0, None))
    vx, vy = np.gradient(x, t), np.gradient(y, t)
    left = rows(1, "car", t, x, y, vx, vy, size=CAR)
    counts = count_study(trajectories_from_frame(left), ZONES, None, interval_s=60.0, span=(0.0, 60.0))
    assert counts.table[["approach", "movement", "count"]].values.tolist() == [["EB", "left", 1]]
    mid_turn = trajectories_from_frame(left[left["t"] <= 2.2])  # lost in the turn: unknown
    counts = count_study(mid_turn, ZONES, None, interval_s=60.0, span=(0.0, 60.0))
    assert counts.table[["approach", "movement", "count"]].values.tolist() == [["EB", "unassigned", 1]]


def test_interval_edges_and_a_cut_last_interval() -> None:
    users = pd.DataFrame(
        {
            "track_id": [1, 2, 3, 4],
            "class": "car",
            "kind": "vehicle",
            "t": [0.0, 899.999, 900.0, 1000.0],
            "approach": "EB",
            "movement": "left",
        }
    )
    table = count_table(users, span=(0.0, 1200.0), interval_s=900.0)
    assert table[["interval_start", "interval_s", "count"]].values.tolist() == [[0.0, 900.0, 2], [900.0, 300.0, 2]]
    assert count_table(users, span=(0.0, 950.0), interval_s=900.0)["count"].tolist() == [2, 1]  # 1000 s is after
    for bad in (0.0, -900.0, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="positive number of seconds"):
            count_table(users, span=(0.0, 1200.0), interval_s=bad)


def test_the_empty_study_has_no_counts_and_says_there_is_no_peak_hour() -> None:
    counts = count_study(Trajectories.empty(), ZONES, None)
    assert counts.table.empty and list(counts.table.columns) == list(COUNT_COLUMNS)
    assert counts.users.empty and counts.peak_hour is None
    assert any("no peak hour" in n for n in counts.notes)


def _hourly(volumes: list[int], interval_s: float = 900.0, cls: str = "car") -> pd.DataFrame:
    t = np.concatenate([np.full(v, i * interval_s + 1.0) for i, v in enumerate(volumes)])
    users = pd.DataFrame({"track_id": np.arange(len(t)), "class": cls, "kind": "vehicle", "t": t, "approach": "EB",
                          "movement": "through"})  # fmt: skip
    return count_table(users, span=(0.0, len(volumes) * interval_s), interval_s=interval_s)


def test_the_peak_hour_and_its_factor_by_hand() -> None:
    peak, why = peak_hour(_hourly([10, 20, 30, 40, 5]), 900.0)
    # 0-3600 s: 100 vehicles, busiest quarter 40: PHF = 100 / (4 × 40); 900-4500 s has 95.
    assert why is None and peak is not None
    assert (peak.start_s, peak.end_s, peak.volume, peak.peak_interval_volume) == (0.0, 3600.0, 100, 40)
    assert peak.phf == pytest.approx(0.625)
    later, _ = peak_hour(_hourly([5, 20, 30, 40, 10]), 900.0)
    assert later is not None and later.start_s == 900.0 and later.phf == pytest.approx(100 / 160)


def test_no_peak_hour_under_an_hour_or_with_an_interval_that_does_not_divide_it() -> None:
    peak, why = peak_hour(_hourly([10, 20, 30]), 900.0)
    assert peak is None and why is not None and "45.0 min observed" in why
    peak, why = peak_hour(_hourly([10] * 8, interval_s=700.0), 700.0)
    assert peak is None and why is not None and "does not divide the hour" in why


def test_cyclists_and_pedestrians_are_not_in_the_peak_hour_volume() -> None:
    bikes = _hourly([10, 10, 10, 10], cls="bicycle")
    peak, _ = peak_hour(pd.concat([_hourly([1, 2, 3, 4]), bikes], ignore_index=True), 900.0)
    assert peak is not None and peak.volume == 10


@pytest.mark.parametrize(
    ("zone", "start", "velocity", "direction"),
    [
        (WEST, (-12.0, -9.0), (0.0, 1.5), "NB"),
        (WEST, (-12.0, 9.0), (0.0, -1.5), "SB"),
        # The north leg's crosswalk (across x), walked west: the axis is taken from the polygon, whatever its order.
        (
            Zone("N", "crosswalk", np.array([[7.0, 13.5], [-7.0, 13.5], [-7.0, 10.5], [7.0, 10.5]])),
            (9.0, 12.0),
            (-1.5, 0.0),
            "WB",
        ),
    ],
)
def test_a_crossing_s_direction_is_the_compass_direction_walked(
    zone: Zone, start: tuple[float, float], velocity: tuple[float, float], direction: str
) -> None:
    t = ticks(0, 14)
    xy = np.asarray(start) + np.outer(t, velocity)
    (crossing,) = track_crossings(xy, t, [CrosswalkAxis.of(zone)])
    assert (crossing.crosswalk, crossing.direction) == (zone.name, direction)


def test_there_and_back_is_two_crossings() -> None:
    t = ticks(0, 24)
    y = np.where(t < 12, -9.0 + 1.5 * t, 9.0 - 1.5 * (t - 12))
    crossings = track_crossings(np.column_stack([np.full(len(t), -12.0), y]), t, [CrosswalkAxis.of(WEST)])
    assert [c.direction for c in crossings] == ["NB", "SB"]


def _seen(frame: pd.DataFrame, seen: np.ndarray) -> pd.DataFrame:
    """``frame`` with a ``cameras`` column: ``cam1`` where ``seen``, empty (bridged by the tracker) elsewhere."""
    return frame.assign(cameras=np.where(seen, "cam1", None))


def test_a_track_a_camera_saw_for_under_a_second_is_noise_however_long_the_tracker_bridged_it() -> None:
    """Harness seeds 21 and 7 (docs/measures.md, "Counts"): three and five stray detections 6 s apart joined
    into one 6 s pedestrian track that starts in the middle of a crosswalk: an ``unassigned`` crossing of nobody.
    The same track seen throughout is a pedestrian first seen mid-crosswalk; without a ``cameras`` column nothing
    is known and it counts as before; a car seen 0.4 s in its 5 s is not counted either."""
    ghost = _walker(1, (-12.0, 0.0), (0.0, 1.0), 30.0, 36.0)  # 91 rows, 6 s, from the middle to the north kerb
    stray = np.zeros(len(ghost), dtype=bool)
    stray[:3] = stray[-5:] = True  # 8 rows at 15 Hz: 0.53 s seen
    car = _car(2, 0.0)
    car_stray = np.zeros(len(car), dtype=bool)
    car_stray[:6] = True  # 0.4 s
    walker = _walker(3, (-12.0, -9.0), (0.0, 1.5), 0.0, 12.0)
    kerb_to_kerb = np.ones(len(walker), dtype=bool)
    kerb_to_kerb[20:] = False  # seen at 21 rows (1.4 s) of 181, then bridged across: still a crossing
    frames = [_seen(ghost, stray), _seen(car, car_stray), _seen(walker, kerb_to_kerb)]

    def counted(*parts: pd.DataFrame) -> list[tuple[object, str]]:
        counts = count_study(trajectories_from_frame(pd.concat(parts, ignore_index=True)), ZONES, None,
                             interval_s=60.0, span=(0.0, 60.0))  # fmt: skip
        return sorted(zip(counts.users["track_id"], counts.users["movement"], strict=True))

    assert counted(*frames) == [(3, "crosswalk:Crosswalk West:NB")]
    assert counted(_seen(ghost, ~stray | stray), frames[2]) == [
        (1, "crosswalk:Crosswalk West:unassigned"), (3, "crosswalk:Crosswalk West:NB"),
    ]  # fmt: skip
    assert counted(ghost, car, walker) == [
        (1, "crosswalk:Crosswalk West:unassigned"), (2, "through"), (3, "crosswalk:Crosswalk West:NB"),
    ]  # fmt: skip


def test_the_counts_file_round_trips_and_is_spreadsheet_safe() -> None:
    hostile = Zone('=HYPERLINK("http://evil.example")', "approach", EB.polygon)
    traj = trajectories_from_frame(_car(1, 0.0))
    counts = count_study(traj, (hostile,), None, interval_s=60.0, span=(0.0, 60.0))
    buffer = io.StringIO()
    write_counts(counts.table, buffer, spreadsheet_safe=True)
    back = read_counts(io.StringIO(buffer.getvalue()))
    assert back["approach"].tolist() == ["'" + hostile.name]
    assert back[["interval_start", "interval_s", "count"]].values.tolist() == [[0.0, 60.0, 1]]
    import datetime as dt

    buffer = io.StringIO()
    write_counts(counts.table, buffer, start=dt.datetime(2026, 3, 2, 7, 0))
    assert read_counts(io.StringIO(buffer.getvalue()))["interval_start"].tolist() == ["2026-03-02T07:00:00"]
