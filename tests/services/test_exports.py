"""Exports and the selectors behind the results pages, against the database and real result files.

The analysed study they read is ``tests/results_factory.build_results``.
"""

from __future__ import annotations

import datetime as dt
import io
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from django.core.files.base import ContentFile

from conflicts import selectors as sel
from conflicts.exports import EXPORT_COLUMNS, conflicts_table, write_summary_csv, write_traffic_intelligence
from conflicts.models import Conflict
from conflicts.services import conflict_review, results_store
from core.measures import CONFLICT_COLUMNS
from tests.results_factory import (
    CID,
    NUMBER,
    build_results,
    trajectories_frame,
)

pytestmark = pytest.mark.django_db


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
    assert table.loc[0, "date_time"] == "2026-03-10T07:30:07.000+00:00"  # the offset of TIME_ZONE (UTC here)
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
    assert np.isnan(parsed.loc[1, "pet"])
    assert parsed.loc[0, "pet"] == pytest.approx(1.2)


# --- Summary -----------------------------------------------------------------------------------


def test_the_summary_counts_by_period_on_the_study_clock_and_leaves_out_rejected(study, results, owner) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="reject")
    summary = sel.study_summary(study=study, scope="not_rejected")
    cells = {(r["day_type"], r["period"]): r["total"] for r in summary.by_period}
    assert cells[("weekday", "morning peak")] == 1
    assert cells[("weekday", "evening peak")] == 1
    assert cells[("weekday", "off-peak")] == 0
    assert cells[("all", "all")] == 2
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
    assert len(ttc) == 60, "the curve without its null sample"
    assert min(v for _, v in ttc) == pytest.approx(0.8), "the curve without its null sample"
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
    assert sorted(names.values()) == [1, 2, 3, 4, 5, 6]
    assert "ped-1" in names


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
    assert store is not None
    assert store.n_rows == len(trajectories_frame())
    window = store.series("2", 4.0, 5.0)
    assert window is not None
    assert window.road_user_class == "car"
    assert window.t.tolist() == pytest.approx([4.0 + k / 10 for k in range(11)])
    assert window.x[0] == pytest.approx(8.0)
    assert store.series("no-such-track") is None
    gap = store.series("1", 4.9, 5.1)
    assert gap is not None
    assert gap.cameras == ["cam1;cam2", None, None]
    moved = trajectories_frame().assign(x=lambda d: d["x"] + 100.0)
    results.trajectories.save("trajectories.csv", ContentFile(moved.to_csv(index=False).encode()))
    again = sel.trajectory_store(results=results)
    assert again is not store
    assert again is not None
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
    assert series is not None
    assert np.median(series.speed) == pytest.approx(8.0, rel=0.01)
    assert series.length[0] > 0
    assert series.cameras is None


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
    assert around == {
        "previous": None,
        "next": _conflict(study, 2).pk,
        "next_unreviewed": _conflict(study, 3).pk,
        "count": 3,
        "position": 1,
    }
