"""Exports and the selectors behind the results pages, against the database and real result files.

``build_results`` (used by the page and browser tests too) stores a small analysed study: six road
users moving in straight lines at 10 Hz, three conflicts at different times of day, a TTC curves
file for two of them, a conflicts file with the extra columns, and a plan image with its scale.
"""

from __future__ import annotations

import datetime as dt
import io
import json
import sqlite3
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from django.core.files.base import ContentFile

from calibration.services import zone_save
from conflicts import selectors as sel
from conflicts.exports import EXPORT_COLUMNS, conflicts_table, write_summary_csv, write_traffic_intelligence
from conflicts.models import Conflict, StudyResults
from conflicts.services import conflict_review, results_store
from core.measures import CONFLICT_COLUMNS

pytestmark = pytest.mark.django_db

HZ = 10.0
PIXEL_TO_PLAN = [[0.1, 0.0, 0.0], [0.0, -0.1, 30.0], [0.0, 0.0, 1.0]]  # 400 × 300 px = 40 × 30 m, north up
# (track id, class, t0, duration, start x, y, velocity vx, vy): the study starts 07:30 on a Tuesday.
ROAD_USERS = [
    ("1", "person", 0.0, 14.0, 10.0, 2.0, 0.0, 1.4),
    ("2", "car", 3.0, 5.0, 0.0, 10.0, 8.0, 0.0),
    ("3", "car", 5400.0, 10.0, 38.0, 20.0, -3.0, 0.0),  # 09:00 → off-peak
    ("4", "bicycle", 5400.0, 10.0, 20.0, 2.0, 0.0, 2.5),
    ("5", "person", 34200.0, 10.0, 30.0, 5.0, 0.0, 1.2),  # 17:00 → evening peak
    ("6", "car", 34200.0, 8.0, 40.0, 12.0, -5.0, 0.0),
]
CONFLICTS = [
    # id (the measures': first-second-frame), t, first, second, type, severity, ttc, pet, zone, cameras
    ("1-2-70", 7.0, "1", "2", "pedestrian", "serious", 0.8, 1.2, "Crosswalk N", "cam1,cam2"),
    ("3-4-54050", 5405.0, "3", "4", "crossing", "conflict", 1.3, None, "", "cam3"),
    ("5-6-342050", 34205.0, "5", "6", "pedestrian", "conflict", 1.4, 2.5, "Crosswalk S", ""),
]
#: The scene's conflicts by their number in time order (1, 2, 3), for readable tests.
CID = {k + 1: row[0] for k, row in enumerate(CONFLICTS)}
NUMBER = {cid: k for k, cid in CID.items()}


def trajectories_frame(road_users=ROAD_USERS, *, cameras: bool = True) -> pd.DataFrame:
    parts = []
    for track_id, cls, t0, duration, x0, y0, vx, vy in road_users:
        t = t0 + np.arange(int(duration * HZ) + 1) / HZ
        size = (0.6, 0.6) if cls == "person" else (1.8, 0.6) if cls == "bicycle" else (4.5, 1.8)
        part = pd.DataFrame(
            {
                "track_id": track_id,
                "class": cls,
                "t": t,
                "frame": np.rint(t * HZ).astype(int),
                "x": x0 + vx * (t - t0),
                "y": y0 + vy * (t - t0),
                "vx": vx,
                "vy": vy,
                "speed": float(np.hypot(vx, vy)),
                "accel": 0.0,
                "heading_deg": float(np.degrees(np.arctan2(vy, vx)) % 360),
                "length": size[0],
                "width": size[1],
            }
        )
        if cameras:  # the first pedestrian is unseen between 5 and 6 s: a gap that tracking bridged
            part["cameras"] = np.where((t >= 5.0) & (t < 6.0), "", np.where(t < 5.0, "cam1;cam2", "cam2"))
            part.loc[part["cameras"] == "", "cameras"] = None
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _curve(t_min: float, ttc_min: float, first_speed: float, second_speed: float) -> dict[str, list]:
    t = np.round(t_min + np.arange(-30, 31) / HZ, 3)
    ttc: list[float | None] = [round(ttc_min + abs(v - t_min) * 0.5, 3) for v in t]
    ttc[0] = None  # no collision course at the very start
    return {
        "t": t.tolist(),
        "ttc": ttc,
        "first_speed": [first_speed] * len(t),
        "second_speed": [second_speed - 0.5 * max(0.0, v - t_min) for v in t],
    }


def plan_png() -> bytes:
    image = np.full((300, 400, 3), 200, dtype=np.uint8)
    cv2.rectangle(image, (0, 180), (400, 220), (90, 90, 90), -1)  # an east-west road at y = 8–12 m
    return cv2.imencode(".png", image)[1].tobytes()


def build_results(study, *, curves: bool = True, cameras: bool = True, extra_conflicts: int = 0) -> StudyResults:
    """Store the scene's tracks, conflicts and files for ``study`` (see the module docstring)."""
    site = study.site
    site.plan_image.save("plan.png", ContentFile(plan_png()), save=False)
    site.plan_pixel_to_plan = PIXEL_TO_PLAN
    site.save()
    zone_save(site=site, name="Crosswalk N", kind="crosswalk", polygon=[[8, 0], [12, 0], [12, 20], [8, 20]])
    frame = trajectories_frame(cameras=cameras)
    tracks = [
        {
            "track_id": tid,
            "class": cls,
            "t_first": t0,
            "t_last": t0 + dur,
            "length_m": float(np.hypot(vx, vy) * dur),
            "mean_speed": float(np.hypot(vx, vy)),
            "cameras": "cam1,cam2" if tid == "1" else "cam3",
        }
        for tid, cls, t0, dur, _x, _y, vx, vy in ROAD_USERS
    ]
    classes = {r[0]: r[1] for r in ROAD_USERS}
    rows = [
        {
            "conflict_id": cid,
            "t_min_ttc": t,
            "x": 10.0 + t / 10000,
            "y": 10.0,
            "conflict_type": kind,
            "first_id": a,
            "second_id": b,
            "first_class": classes[a],
            "second_class": classes[b],
            "first_movement": "crossing",
            "second_movement": "through EB",
            "ttc": ttc,
            "pet": pet,
            "max_s": 8.0,
            "delta_s": 6.6,
            "dr": -2.0,
            "max_d": -3.0,
            "severity": severity,
            "zone": zone,
            "cameras": cams,
        }
        for cid, t, a, b, kind, severity, ttc, pet, zone, cams in CONFLICTS
    ]
    rows += [
        {
            **rows[0],
            "conflict_id": f"1-2-{200 + 10 * k}",
            "t_min_ttc": 20.0 + k,
            "ttc": 1.0 + (k % 5) / 10,
            "severity": "conflict" if k % 5 else "serious",
        }
        for k in range(extra_conflicts)
    ]
    results_store(study=study, tracks=tracks, conflicts=rows)
    extras = pd.DataFrame(rows)[list(CONFLICT_COLUMNS[:-1])].assign(
        review_status="unreviewed",
        frame=[int(r["t_min_ttc"] * HZ) for r in rows],
        drac=3.1,
        first_speed=[1.4 if r["first_class"] == "person" else 3.0 for r in rows],
        second_speed=8.0,
        conflict_angle=90.0,
    )
    results = StudyResults.objects.create(study=study)
    results.trajectories.save("trajectories.csv", ContentFile(frame.to_csv(index=False).encode()), save=False)
    results.conflicts_csv.save("conflicts.csv", ContentFile(extras.to_csv(index=False).encode()), save=False)
    if curves:
        payload = {"conflicts": {CID[1]: _curve(7.0, 0.8, 1.4, 8.0), CID[3]: _curve(34205.0, 1.4, 1.2, 5.0)}}
        results.curves.save("curves.json", ContentFile(json.dumps(payload).encode()), save=False)
    results.save()
    return results


@pytest.fixture
def results(study):
    return build_results(study)


def _conflict(study, number: int) -> Conflict:
    return Conflict.objects.get(study=study, conflict_id=CID[number])


def numbers(conflicts) -> list[int]:
    return [NUMBER[c.conflict_id] for c in conflicts]


# --- Conflicts CSV ---------------------------------------------------------------------------


def test_the_conflicts_csv_puts_the_contract_columns_first_in_design_order(study, results) -> None:
    table = conflicts_table(study=study, conflicts=study.conflicts.order_by("t_min_ttc"), results=results)
    assert tuple(table.columns) == EXPORT_COLUMNS
    assert tuple(table.columns[:12]) == (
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
    )
    assert tuple(table.columns[: len(CONFLICT_COLUMNS)]) == CONFLICT_COLUMNS
    assert list(table["conflict_id"]) == [CID[1], CID[2], CID[3]]
    assert table.loc[0, "date_time"] == "2026-03-10T07:30:07.000"
    assert table.loc[0, "drac"] == pytest.approx(3.1)  # joined from the conflicts file


def test_the_conflicts_csv_carries_review_status_type_changes_and_notes(study, results, owner, teammate) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="retype", new_type="lane_change")
    conflict_review(conflict=_conflict(study, 2), user=teammate, decision="confirm", note="cyclist swerves")
    conflict_review(conflict=_conflict(study, 3), user=owner, decision="reject", note="a shadow")
    table = conflicts_table(study=study, conflicts=study.conflicts.order_by("t_min_ttc"), results=results)
    row = table[table["conflict_id"] == CID[2]].iloc[0]
    assert (row["conflict_type"], row["review_status"], row["reviewed_by"]) == ("lane_change", "confirmed", "tomas")
    assert row["review_notes"] == "cyclist swerves"
    assert table[table["conflict_id"] == CID[3]].iloc[0]["review_status"] == "rejected"
    confirmed = conflicts_table(
        study=study, results=results, conflicts=sel.conflicts_in_scope(study=study, scope="confirmed")
    )
    assert list(confirmed["conflict_id"]) == [CID[2]]


def test_a_missing_pet_is_an_empty_cell_in_the_csv(study, results) -> None:
    from conflicts.exports import write_conflicts_csv

    buffer = io.StringIO()
    write_conflicts_csv(study=study, conflicts=study.conflicts.order_by("t_min_ttc"), results=results, target=buffer)
    parsed = pd.read_csv(io.StringIO(buffer.getvalue()))
    assert np.isnan(parsed.loc[1, "pet"]) and parsed.loc[0, "pet"] == pytest.approx(1.2)


# --- Summary -----------------------------------------------------------------------------------


def test_the_summary_counts_by_period_on_the_study_clock_and_leaves_out_rejected(study, results, owner) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="reject")
    summary = sel.study_summary(study=study, scope="not_rejected")
    cells = {(r["day_type"], r["period"]): r["total"] for r in summary.by_period}
    assert cells[("weekday", "morning peak")] == 1 and cells[("weekday", "evening peak")] == 1
    assert cells[("weekday", "off-peak")] == 0 and cells[("all", "all")] == 2
    assert {r["conflict_type"]: r["total"] for r in summary.by_type} == {"pedestrian": 2, "all": 2}
    assert summary.ttc_by_type == {"pedestrian": [0.8, 1.4]}
    everything = sel.study_summary(study=study, scope="all")
    assert {(r["conflict_type"], r["serious"], r["conflict"]) for r in everything.by_type} == {
        ("pedestrian", 1, 1),
        ("crossing", 0, 1),
        ("all", 1, 2),
    }


def test_the_summary_csv_is_the_measures_format_from_the_database(study, results, owner) -> None:
    conflict_review(conflict=_conflict(study, 1), user=owner, decision="confirm")
    buffer = io.StringIO()
    write_summary_csv(study=study, scope="confirmed", target=buffer)
    summary = pd.read_csv(io.StringIO(buffer.getvalue()))
    assert list(summary.columns[:4]) == ["day_type", "period", "hours", "total"]
    assert summary.set_index(["day_type", "period"]).loc[("weekday", "morning peak"), "total"] == 1
    assert summary.iloc[-1]["total"] == 1


# --- Traffic Intelligence ------------------------------------------------------------------------


def _ti(study, results, tmp_path: Path, **kwargs) -> sqlite3.Connection:
    path = tmp_path / "ti.sqlite"
    conflicts = kwargs.pop("conflicts", study.conflicts.all())
    write_traffic_intelligence(study=study, conflicts=conflicts, results=results, path=path, **kwargs)
    return sqlite3.connect(path)


def test_the_traffic_intelligence_file_has_the_tools_tables_and_columns(study, results, tmp_path: Path) -> None:
    db = _ti(study, results, tmp_path)
    columns = {
        t: [c[1] for c in db.execute(f"PRAGMA table_info({t})")]
        for t in ("objects", "objects_features", "positions", "velocities", "interactions", "indicators")
    }
    assert columns == {
        "objects": ["object_id", "road_user_type", "n_objects"],
        "objects_features": ["object_id", "trajectory_id"],
        "positions": ["trajectory_id", "frame_number", "x_coordinate", "y_coordinate"],
        "velocities": ["trajectory_id", "frame_number", "x_coordinate", "y_coordinate"],
        "interactions": ["id", "object_id1", "object_id2", "first_frame_number", "last_frame_number"],
        "indicators": ["interaction_id", "indicator_type", "frame_number", "value"],
    }
    types = dict(db.execute("SELECT object_id, road_user_type FROM objects"))
    assert types == {1: 2, 2: 1, 3: 1, 4: 4, 5: 2, 6: 1}  # TI: 1 car, 2 pedestrian, 4 bicycle


def test_traffic_intelligence_positions_and_velocities_follow_the_trajectories_file(study, results, tmp_path) -> None:
    db = _ti(study, results, tmp_path)
    assert db.execute("SELECT COUNT(*) FROM positions").fetchone()[0] == len(trajectories_frame())
    frames = [r[0] for r in db.execute("SELECT frame_number FROM positions WHERE trajectory_id = 2 ORDER BY 1")]
    assert frames == list(range(frames[0], frames[0] + 51)), "consecutive ticks within a track"
    x, y = db.execute(
        "SELECT x_coordinate, y_coordinate FROM positions WHERE trajectory_id = 2 AND frame_number = ?", (frames[10],)
    ).fetchone()
    assert (x, y) == pytest.approx((8.0, 10.0))  # the car is 1 s (8 m) along
    vx, vy = db.execute("SELECT x_coordinate, y_coordinate FROM velocities WHERE trajectory_id = 2 LIMIT 1").fetchone()
    assert (vx, vy) == pytest.approx((0.8, 0.0)), "metres per frame at 10 Hz"
    t0, step = (
        float(v) for (v,) in db.execute("SELECT value FROM study_info WHERE key IN ('t0', 'dt') ORDER BY key DESC")
    )
    assert t0 + frames[0] * step == pytest.approx(3.0)


def test_traffic_intelligence_indicators_hold_the_ttc_curve_and_pet(study, results, tmp_path: Path) -> None:
    db = _ti(study, results, tmp_path)
    interactions = db.execute(
        "SELECT id, object_id1, object_id2, first_frame_number, last_frame_number FROM interactions ORDER BY id"
    ).fetchall()
    assert [row[:3] for row in interactions] == [(1, 1, 2), (2, 3, 4), (3, 5, 6)]
    assert interactions[0][4] - interactions[0][3] == 60  # the ±3 s curve at 10 Hz
    ttc = db.execute(
        "SELECT frame_number, value FROM indicators WHERE interaction_id = 1 AND indicator_type = 7 "
        "ORDER BY frame_number"
    ).fetchall()
    assert len(ttc) == 60 and min(v for _, v in ttc) == pytest.approx(0.8), "the curve without its null sample"
    assert db.execute("SELECT value FROM indicators WHERE interaction_id = 2 AND indicator_type = 7").fetchall() == [
        (1.3,)
    ], "no curve: the minimum alone"
    pet = dict(db.execute("SELECT interaction_id, value FROM indicators WHERE indicator_type = 10"))
    assert pet == {1: pytest.approx(1.2), 3: pytest.approx(2.5)}


def test_traffic_intelligence_for_confirmed_conflicts_keeps_only_their_road_users(
    study, results, owner, tmp_path
) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="confirm")
    db = _ti(
        study, results, tmp_path, conflicts=sel.conflicts_in_scope(study=study, scope="confirmed"), all_tracks=False
    )
    assert sorted(r[0] for r in db.execute("SELECT object_id FROM objects")) == [3, 4]
    assert {r[0] for r in db.execute("SELECT DISTINCT trajectory_id FROM positions")} == {3, 4}
    assert db.execute("SELECT conflict_id FROM conflict_details").fetchall() == [(CID[2],)]


def test_text_track_ids_get_integer_object_ids_and_keep_their_names(study, tmp_path: Path) -> None:
    results = build_results(study)
    frame = trajectories_frame().assign(track_id=lambda d: "ped-" + d["track_id"])
    results.trajectories.save("trajectories.csv", ContentFile(frame.to_csv(index=False).encode()))
    db = _ti(study, results, tmp_path, conflicts=study.conflicts.none())
    names = dict(db.execute("SELECT track_id, object_id FROM object_names"))
    assert sorted(names.values()) == [1, 2, 3, 4, 5, 6] and "ped-1" in names


# --- Selectors ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("query", "expected"),
    [
        ({}, [1, 2, 3]),
        ({"conflict_type": "pedestrian"}, [1, 3]),
        ({"severity": "conflict"}, [2, 3]),
        ({"zone": "Crosswalk S"}, [3]),
        ({"period": "morning peak"}, [1]),
        ({"period": "evening peak"}, [3]),
        ({"period": "off-peak"}, [2]),
        ({"time_from": dt.time(8, 55), "time_to": dt.time(9, 5)}, [2]),
        ({"time_from": dt.time(16, 0)}, [3]),
        ({"time_from": dt.time(23, 0), "time_to": dt.time(7, 31)}, [1]),  # across midnight
        ({"day_type": "weekday"}, [1, 2, 3]),
        ({"day_type": "weekend"}, []),
        ({"sort": "ttc", "descending": True}, [3, 2, 1]),
        ({"sort": "severity"}, [1, 2, 3]),
        ({"sort": "pet"}, [1, 3, 2]),  # a missing PET sorts last
        ({"sort": "pet", "descending": True}, [3, 1, 2]),
    ],
)
def test_the_conflict_table_filters_and_sorts_in_the_database(study, results, query, expected) -> None:
    found = sel.conflicts_matching(study=study, query=sel.ConflictQuery(**query))
    assert numbers(found) == expected


def test_the_review_status_filter_sees_decisions(study, results, owner) -> None:
    conflict_review(conflict=_conflict(study, 3), user=owner, decision="confirm")
    found = sel.conflicts_matching(study=study, query=sel.ConflictQuery(review_status="confirmed"))
    assert numbers(found) == [3]


def test_a_multi_day_study_filters_each_day_and_its_day_type(study, results) -> None:
    results_store(
        study=study,
        tracks=[],
        conflicts=[
            {
                **{
                    c: getattr(_conflict(study, 1), c)
                    for c in (
                        "x",
                        "y",
                        "conflict_type",
                        "first_id",
                        "second_id",
                        "first_class",
                        "second_class",
                        "severity",
                    )
                },
                "conflict_id": f"day-{k}",
                "t_min_ttc": 60.0 + 86400 * k,
                "ttc": 1.0,
            }
            for k in range(6)
        ],
    )
    # Tuesday 07:31 + k days: Saturday and Sunday are k = 4, 5.
    weekend = sel.conflicts_matching(study=study, query=sel.ConflictQuery(day_type="weekend", period="morning peak"))
    assert [c.conflict_id for c in weekend] == ["day-4", "day-5"]


def test_the_trajectory_cache_slices_a_track_and_is_rebuilt_for_a_new_analysis(
    study, results, settings, tmp_path
) -> None:
    settings.RESULTS_CACHE_DIR = tmp_path / "cache"
    store = sel.trajectory_store(results=results)
    assert store is not None and store.n_rows == len(trajectories_frame())
    window = store.series("2", 4.0, 5.0)
    assert window is not None and window.road_user_class == "car"
    assert window.t.tolist() == pytest.approx([4.0 + k / 10 for k in range(11)])
    assert window.x[0] == pytest.approx(8.0)
    assert store.series("no-such-track") is None
    gap = store.series("1", 4.9, 5.1)
    assert gap is not None and gap.cameras == ["cam1;cam2", None, None]
    moved = trajectories_frame().assign(x=lambda d: d["x"] + 100.0)
    results.trajectories.save("trajectories.csv", ContentFile(moved.to_csv(index=False).encode()))
    again = sel.trajectory_store(results=results)
    assert again is not store and again is not None
    assert again.series("2", 4.0, 4.0).x[0] == pytest.approx(108.0)
    assert len(list((tmp_path / "cache" / f"study-{study.pk}").iterdir())) == 1, "the old cache is removed"


def test_the_overview_keeps_at_most_two_samples_a_second(study, results) -> None:
    store = sel.trajectory_store(results=results)
    assert store is not None
    overview = store.overview
    per_track = np.bincount(overview["track"])
    assert per_track.tolist() == [29, 11, 21, 21, 21, 17]  # one per half second, both ends kept: 2 × duration + 1
    assert len(overview["t"]) < store.n_rows / 4


def test_a_trajectories_file_without_derived_columns_is_completed(study, results) -> None:
    bare = trajectories_frame(cameras=False)[["track_id", "class", "t", "x", "y"]]
    results.trajectories.save("trajectories.csv", ContentFile(bare.to_csv(index=False).encode()))
    series = sel.trajectory_store(results=results).series("2")
    assert series is not None and np.median(series.speed) == pytest.approx(8.0, rel=0.01)
    assert series.length[0] > 0 and series.cameras is None


def test_a_broken_trajectories_file_is_a_message_not_a_crash(study, results) -> None:
    results.trajectories.save("trajectories.csv", ContentFile(b"track_id,t\n1,abc\n"))
    with pytest.raises(sel.ResultsFileError, match="Missing required column"):
        sel.trajectory_store(results=results)


def test_evidence_lists_each_camera_that_saw_the_conflict_and_without_clips_has_none(study, results) -> None:
    shown = sel.conflict_evidence(conflict=_conflict(study, 1))
    assert [(e.camera, e.clip, e.evidence) for e in shown] == [("cam1", None, None), ("cam2", None, None)]
    everyone = sel.conflict_evidence(conflict=_conflict(study, 3))  # no cameras recorded: all of the site's
    assert sorted(e.camera for e in everyone) == ["cam1", "cam2", "cam3"]


def test_the_neighbours_of_a_conflict_follow_time_and_skip_reviewed_ones(study, results, owner) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="confirm")
    around = sel.conflict_neighbours(conflict=_conflict(study, 1))
    assert around == {"previous": None, "next": _conflict(study, 2).pk, "next_unreviewed": _conflict(study, 3).pk}
