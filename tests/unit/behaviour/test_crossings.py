"""Pedestrian crossings of the roadway (core.behaviour): found, classified on / near / away, kerb waits, vehicles
present, hot spots and the origin-destination matrix, on small hand-made tracks at the harness's site."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest

from core.behaviour import (
    ALL_COLUMNS,
    flow_edges,
    hot_spots,
    od_matrix,
    read_crossings,
    roadway_of,
    study_crossings,
    with_nodes,
    write_crossings,
)
from core.measures import trajectories_from_frame, zones_from_site
from simulation.layout import default_layout

ZONES = zones_from_site(list(default_layout().zones))
DT = 0.1


def _track(track_id: int, points: list[tuple[float, float]], speed: float = 1.4, cls: str = "person") -> pd.DataFrame:
    """A track walking the polyline ``points`` at ``speed`` m/s from t = 0, rows every 0.1 s; a repeated point
    ``(x, y)`` followed by a number of seconds ``(s, None)`` stands there that long."""
    xs: list[float] = []
    ys: list[float] = []
    vxs: list[float] = []
    vys: list[float] = []
    pos = np.array(points[0], dtype=float)
    for target in points[1:]:
        if target[1] is None:  # stand still for target[0] seconds
            for _ in range(round(target[0] / DT)):
                xs.append(pos[0]), ys.append(pos[1]), vxs.append(0.0), vys.append(0.0)
            continue
        goal = np.array(target, dtype=float)
        d = goal - pos
        n = max(round(float(np.hypot(*d)) / (speed * DT)), 1)
        v = d / (n * DT)
        for i in range(n):
            p = pos + d * i / n
            xs.append(p[0]), ys.append(p[1]), vxs.append(v[0]), vys.append(v[1])
        pos = goal
    xs.append(pos[0]), ys.append(pos[1]), vxs.append(vxs[-1]), vys.append(vys[-1])
    n = len(xs)
    return pd.DataFrame(
        {
            "track_id": track_id,
            "class": cls,
            "t": np.arange(n) * DT,
            "x": xs,
            "y": ys,
            "vx": vxs,
            "vy": vys,
        }
    )


def _crossings(*tracks: pd.DataFrame) -> pd.DataFrame:
    return study_crossings(trajectories_from_frame(pd.concat(tracks, ignore_index=True)), ZONES)


def test_no_tracks_no_crossings() -> None:
    empty = pd.DataFrame({c: pd.Series(dtype=float) for c in ("track_id", "t", "x", "y")}).assign(
        **{"class": pd.Series(dtype=object)}
    )
    table = study_crossings(trajectories_from_frame(empty), ZONES)
    assert list(table.columns) == list(ALL_COLUMNS) and table.empty
    spots, labels = hot_spots(table)
    assert spots == [] and len(labels) == 0
    assert od_matrix(with_nodes(table, ZONES, np.zeros(2))).empty


def test_the_harness_road_is_the_carriageways_minus_the_sidewalks() -> None:
    road = roadway_of(ZONES)
    on = np.array([[-12.0, 0.0], [-25.0, 5.0], [0.0, 0.0], [18.0, -6.5], [-6.9, 30.0]])
    off = np.array([[-9.0, -9.0], [-30.0, 8.5], [9.0, -30.0], [7.2, 7.2]])
    assert road.contains(on).all() and not road.contains(off).any()


def test_a_straight_crossing_of_the_west_crosswalk() -> None:
    table = _crossings(_track(1, [(-12.0, -12.0), (-12.0, 12.0)]))
    assert len(table) == 1
    c = table.iloc[0]
    assert (c.kind, c.crosswalk, c.direction) == ("crosswalk", "Crosswalk West", "NB")
    assert c.wait_s == 0.0 and c.speed == pytest.approx(1.4, abs=0.05)
    # On the road from the kerb at y = -7 to the kerb at y = 7 (rows every 0.14 m).
    assert c.y_start == pytest.approx(-7.0, abs=0.15) and c.y_end == pytest.approx(7.0, abs=0.15)
    assert c.t_end - c.t_start == pytest.approx(10.0, abs=0.2)


def test_a_crossing_back_the_other_way_is_southbound() -> None:
    table = _crossings(_track(1, [(-12.2, 12.0), (-12.2, -12.0)]))
    assert table["direction"].tolist() == ["SB"]


def test_a_crossing_2_m_beside_the_band_is_near_it() -> None:
    table = _crossings(_track(1, [(-15.5, -10.0), (-15.5, 10.0)]))
    assert table[["kind", "crosswalk"]].values.tolist() == [["near", "Crosswalk West"]]
    assert table["crosswalk_m"].iloc[0] == pytest.approx(2.0)


def test_mid_block_and_diagonal_crossings_are_away() -> None:
    mid = _track(1, [(-25.0, -10.0), (-25.0, 10.0)])
    diagonal = _track(2, [(-9.0, -9.0), (9.0, 9.0)])
    table = _crossings(mid, diagonal)
    assert table.sort_values("track_id")[["track_id", "kind", "crosswalk"]].values.tolist() == [
        [1, "away", ""],
        [2, "away", ""],
    ]
    # The diagonal is on the road from (-7, -7) to (7, 7).
    d = table[table["track_id"] == 2].iloc[0]
    assert (d.x_start, d.y_start, d.x_end, d.y_end) == pytest.approx((-7.0, -7.0, 7.0, 7.0), abs=0.15)


def test_the_kerb_wait_is_the_time_standing_still() -> None:
    # Walks to the kerb spot (1.5 m from the road), stands 5 s, then crosses; also stands 3 s mid-way along the
    # sidewalk 20 s earlier, which is not a kerb wait (more than 6 s before stepping out).
    waiter = _track(1, [(-40.0, -9.0), (-30.0, -9.0), (3.0, None), (-12.0, -9.0), (-12.0, -8.5), (5.0, None),
                        (-12.0, 12.0)])  # fmt: skip
    table = _crossings(waiter)
    assert len(table) == 1 and table["wait_s"].iloc[0] == pytest.approx(5.0, abs=1e-9)


def test_a_pedestrian_who_never_enters_the_road_makes_no_crossing() -> None:
    along = _track(1, [(-40.0, -9.0), (-9.0, -9.0), (-9.0, -40.0)])  # round the south-west corner
    step_in_and_back = _track(2, [(-20.0, -9.0), (-20.0, -5.0), (-20.0, -9.0)])
    starts_on_road = _track(3, [(-25.0, 0.0), (-25.0, 10.0)])  # the track begins mid-road: no kerb seen
    assert _crossings(along, step_in_and_back, starts_on_road).empty


def test_vehicles_moving_toward_the_stepping_out_point_are_counted() -> None:
    ped = _track(1, [(-12.0, -8.0), (-12.0, 12.0)])  # steps out at (-12, -6.88) at t = 0.8 s (rows 0.14 m apart)
    t = np.arange(0, 30) * DT
    toward = pd.DataFrame({"track_id": 2, "class": "car", "t": t, "x": -35.0 + 10 * t, "y": -3.5, "vx": 10.0,
                           "vy": 0.0})  # fmt: skip
    away = toward.assign(track_id=3, x=5.0 + 10 * t)
    far = toward.assign(track_id=4, x=-60.0 + 10 * t)
    c = _crossings(ped, toward, away, far).iloc[0]
    assert (c.t_start, c.y_start) == pytest.approx((0.8, -6.88), abs=0.002)
    assert c.vehicles == 1
    # The car is at x = -27 when the pedestrian steps out at (-12, -6.88): 15 m along, 3.38 m across, at 10 m/s.
    assert c.gap_s == pytest.approx(np.hypot(15.0, c.y_start + 3.5) / 10.0)


def test_the_crossings_file_reads_back_and_is_spreadsheet_safe() -> None:
    table = _crossings(_track(1, [(-12.0, -12.0), (-12.0, 12.0)]), _track(2, [(-25.0, -10.0), (-25.0, 10.0)]))
    table.loc[table["track_id"] == 1, "crosswalk"] = "=HYPERLINK(1)"
    buffer = io.StringIO()
    write_crossings(table, buffer, spreadsheet_safe=True)
    text = buffer.getvalue()
    assert text.splitlines()[0] == ",".join(ALL_COLUMNS)
    back = read_crossings(io.StringIO(text)).sort_values("track_id", ignore_index=True)
    table = table.sort_values("track_id", ignore_index=True)
    assert back["crosswalk"].tolist() == ["'=HYPERLINK(1)", ""]
    assert back["kind"].tolist() == table["kind"].tolist()
    assert back["wait_s"].tolist() == pytest.approx(table["wait_s"].tolist())
    with pytest.raises(ValueError, match="no column t_end, kind"):
        read_crossings(io.StringIO("track_id,t_start\n1,2\n"))


def _line(track_id: int, a: tuple[float, float], b: tuple[float, float]) -> dict[str, object]:
    return {"track_id": track_id, "kind": "away", "crosswalk": "", "wait_s": 0.0, "x_start": a[0], "y_start": a[1],
            "x_end": b[0], "y_end": b[1]}  # fmt: skip


def test_hot_spots_cluster_crossing_lines_either_way_round() -> None:
    rows = []
    for k, dx in enumerate((-0.5, 0.0, 0.5)):
        # Mid-block at x = -25, walked both ways; the two diagonals share a mid-point but are two hot spots.
        a, b = (-25.0 + dx, -7.0), (-25.0 + dx, 7.0)
        rows.append(_line(k, a, b) if k % 2 else _line(k, b, a))
        rows.append(_line(10 + k, (-7.0 + dx, -7.0), (7.0 + dx, 7.0)))
        rows.append(_line(20 + k, (7.0 + dx, -7.0), (-7.0 + dx, 7.0)))
    rows.append(_line(30, (20.0, -7.0), (20.0, 7.0)))  # alone: no hot spot
    rows.append({**_line(31, (-25.0, -7.0), (-25.0, 7.0)), "kind": "crosswalk"})  # on a crosswalk: left out
    table = pd.DataFrame(rows).assign(study=[1, 2] * 5 + [1])
    spots, labels = hot_spots(table)
    assert [s.count for s in spots] == [3, 3, 3] and all(s.studies == 2 for s in spots)
    centres = sorted((round(float(s.centre[0]), 1), round(float(s.centre[1]), 1)) for s in spots)
    assert centres == [(-25.0, 0.0), (0.0, 0.0), (0.0, 0.0)]
    assert labels[-1] == -1 and labels[-2] == -1 and (labels[:-2] >= 0).all()
    mid = next(s for s in spots if s.centre[0] < -20)
    assert [mid.a.tolist(), mid.b.tolist()] == [[-25.0, -7.0], [-25.0, 7.0]]


def test_the_origin_destination_matrix_counts_crossings_between_sidewalks() -> None:
    table = _crossings(
        _track(1, [(-12.0, -12.0), (-12.0, 12.0)]),  # south-west corner -> north-west corner
        _track(2, [(-12.5, -12.0), (-12.5, 12.0)]),
        _track(3, [(-12.0, 12.0), (-12.0, -12.0)]),
        _track(4, [(-9.0, -9.0), (9.0, 9.0)]),  # south-west -> north-east, diagonally
    )
    nodes = with_nodes(table, ZONES, roadway_of(ZONES).centre)
    od = od_matrix(nodes)
    sw, nw, ne = "Sidewalk West-South", "Sidewalk North-West", "Sidewalk East-North"
    assert od.loc[sw, nw] == 2 and od.loc[nw, sw] == 1 and od.loc[sw, ne] == 1 and int(od.to_numpy().sum()) == 4
    edges = flow_edges(nodes)
    assert edges.iloc[0][["origin", "destination", "count"]].tolist() == [sw, nw, 2]
    assert edges.iloc[0]["x_from"] == pytest.approx(-12.25)
    corners = with_nodes(table, [], np.zeros(2))
    assert sorted(set(corners["origin"])) == ["NW corner", "SW corner"]


def test_identical_crossings_count_each_and_a_busy_site_clusters_whole() -> None:
    same = pd.DataFrame([_line(k, (20.0, -7.0), (20.0, 7.0)) for k in range(3)])
    spots, labels = hot_spots(same)
    assert [s.count for s in spots] == [3] and labels.tolist() == [0, 0, 0]
    assert hot_spots(same.iloc[:2])[0] == []  # two are not a hot spot
    # 20,000 crossings along two lines 10 m apart, each walked both ways: two hot spots holding them all.
    rng = np.random.default_rng(5)
    x = np.where(np.arange(20_000) % 2, -25.0, -15.0) + rng.normal(0.0, 0.4, 20_000)
    flip = rng.random(20_000) < 0.5
    y0 = np.where(flip, 7.0, -7.0)
    busy = pd.DataFrame({"kind": "away", "crosswalk": "", "wait_s": 0.0, "x_start": x, "y_start": y0, "x_end": x,
                         "y_end": -y0})  # fmt: skip
    spots, labels = hot_spots(busy)
    assert sorted(s.count for s in spots) == [10_000, 10_000] and (labels >= 0).all()


def test_walking_along_the_road_by_the_kerb_is_not_a_crossing() -> None:
    # From the sidewalk into the gutter (0.5 m inside the road's edge), 20 m along it, and back onto the sidewalk.
    gutter = _track(1, [(-9.0, -30.0), (-6.5, -28.0), (-6.5, -12.0), (-9.0, -10.0)])
    assert _crossings(gutter).empty
