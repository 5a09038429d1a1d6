"""The exports, checked from outside: Traffic Intelligence's own loader, SSAM's own column labels, and the CSV
downloads opened the way a spreadsheet opens them (issue 18, item 7).

The analysed study is ``tests/results_factory.build_results``: conflict 1 is person 1 (0.6 × 0.6 m, walking north
at 1.4 m/s) and car 2 (4.5 × 1.8 m, east at 8 m/s) at t = 7 s; conflict 2 (car 3, bicycle 4) has a TTC and no
PET; conflict 3 (person 5, car 6) has both.
"""

from __future__ import annotations

import csv
import io
import math
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from dateutil import parser as date_parser
from django.test import Client

from conflicts import selectors as sel
from conflicts.exports import ssam_table, write_ssam_csv, write_traffic_intelligence
from conflicts.models import Conflict
from conflicts.services import conflict_review
from core.measures.ssam_listing import LISTING_LABELS, SSAM_TYPE_LABELS
from tests.results_factory import CID, HZ, ROAD_USERS, build_results, trajectories_frame

pytestmark = pytest.mark.django_db

#: SSAM 3.0's conflict listing header, copied by hand from its source (github.com/OSADP/SSAM,
#: SSAMDLL/src/Conflict.cpp, ``Conflict::MEASURE_LABEL``), not from our module: the test is the outside check.
SSAM_HEADER = [
    "trjFile",
    "tMinTTC",
    "xMinPET",
    "yMinPET",
    "zMinPET",
    "TTC",
    "PET",
    "MaxS",
    "DeltaS",
    "DR",
    "MaxD",
    "MaxDeltaV",
    "ConflictAngle",
    "ClockAngle",
    "ConflictType",
    "PostCrashV",
    "PostCrashHeading",
    "FirstVID",
    "FirstLink",
    "FirstLane",
    "FirstLength",
    "FirstWidth",
    "FirstHeading",
    "FirstVMinTTC",
    "FirstDeltaV",
    "xFirstCSP",
    "yFirstCSP",
    "xFirstCEP",
    "yFirstCEP",
    "SecondVID",
    "SecondLink",
    "SecondLane",
    "SecondLength",
    "SecondWidth",
    "SecondHeading",
    "SecondVMinTTC",
    "SecondDeltaV",
    "xSecondCSP",
    "ySecondCSP",
    "xSecondCEP",
    "ySecondCEP",
    "P(UEA)",
    "mTTC",
    "mPET",
]


@pytest.fixture
def results(study):
    return build_results(study)


@pytest.fixture
def client_of(owner) -> Client:
    client = Client()
    client.force_login(owner)
    return client


@pytest.fixture(scope="module")
def ti_storage():
    """Traffic Intelligence's ``storage`` module, the registry's package (requirements-dev.txt)."""
    # A compatibility alias: trafficintelligence 0.2.10 does ``from numpy import NaN``, a name numpy 2 removed
    # (numpy.nan is the same value); nothing else is patched.
    np.NaN = np.nan  # type: ignore[attr-defined]
    from trafficintelligence import storage

    return storage


def _conflict(study, number: int) -> Conflict:
    return Conflict.objects.get(study=study, conflict_id=CID[number])


def _ti_file(study, results, tmp_path: Path, conflicts=None) -> str:
    path = tmp_path / "ti.sqlite"
    chosen = study.conflicts.all() if conflicts is None else conflicts
    write_traffic_intelligence(study=study, conflicts=chosen, results=results, path=path)
    return str(path)


# --- Traffic Intelligence's own loader ---------------------------------------------------------------------


def test_traffic_intelligences_loader_reads_the_whole_file_even_a_ttc_without_pet(
    study, results, tmp_path, ti_storage
) -> None:
    path = _ti_file(study, results, tmp_path)
    # Conflict 2 (TTC, no PET) before conflict 3 is what made loadInteractionsFromSqlite raise
    # KeyError: 'Time to Collision' before each interaction started with its Distance.
    interactions = ti_storage.loadInteractionsFromSqlite(path)
    assert [i.getNum() for i in interactions] == [1, 2, 3]
    names = [set(i.indicators) for i in interactions]
    assert names == [
        {"Distance", "Time to Collision", "Post Encroachment Time"},
        {"Distance", "Time to Collision"},
        {"Distance", "Time to Collision", "Post Encroachment Time"},
    ]
    ttc = interactions[0].indicators["Time to Collision"]
    assert min(ttc.values.values()) == pytest.approx(0.8)
    assert interactions[1].indicators["Time to Collision"].values == {54050: pytest.approx(1.3)}
    assert list(interactions[2].indicators["Post Encroachment Time"].values.values()) == [pytest.approx(2.5)]
    # Distance between the centres: at t = 7 s person 1 is at (10, 2 + 1.4 × 7), car 2 at (8 × 4, 10).
    distance = interactions[0].indicators["Distance"].values
    assert distance[70] == pytest.approx(math.hypot(32.0 - 10.0, 10.0 - 11.8))
    assert (interactions[0].getFirstInstant(), interactions[0].getLastInstant()) == (40, 100)
    assert min(distance) == 40 and max(distance) == 80, "every frame both are tracked (car 2: 3–8 s)"

    # The trajectories, exactly: positions, velocities (metres per frame), frames and classes.
    objects = {o.getNum(): o for o in ti_storage.loadTrajectoriesFromSqlite(path, "object")}
    frame = trajectories_frame()
    assert sorted(objects) == [1, 2, 3, 4, 5, 6]
    t0, step = frame["t"].min(), 1 / HZ
    user_types = {"person": 2, "car": 1, "bicycle": 4}
    for track_id, cls, *_ in ROAD_USERS:
        rows = frame[frame["track_id"] == track_id]
        loaded = objects[int(track_id)]
        assert loaded.getUserType() == user_types[cls]
        first = round((rows["t"].iloc[0] - t0) / step)
        assert (loaded.getFirstInstant(), loaded.getLastInstant()) == (first, first + len(rows) - 1)
        positions = loaded.getPositions()
        assert positions.getXCoordinates() == pytest.approx(rows["x"].tolist(), abs=1e-9)
        assert positions.getYCoordinates() == pytest.approx(rows["y"].tolist(), abs=1e-9)
        velocities = loaded.getVelocities()  # metres per frame; TI repeats the last one
        assert velocities.getXCoordinates()[: len(rows)] == pytest.approx((rows["vx"] * step).tolist(), abs=1e-9)
        assert velocities.getYCoordinates()[: len(rows)] == pytest.approx((rows["vy"] * step).tolist(), abs=1e-9)


def test_a_study_with_no_conflicts_loads_with_no_interactions(study, results, tmp_path, ti_storage) -> None:
    path = _ti_file(study, results, tmp_path, conflicts=study.conflicts.none())
    assert ti_storage.loadInteractionsFromSqlite(path) == []
    assert len(ti_storage.loadTrajectoriesFromSqlite(path, "object")) == 6


# --- SSAM's conflict listing --------------------------------------------------------------------------------


def _ssam_csv(study, results, conflicts=None) -> str:
    out = io.StringIO()
    chosen = study.conflicts.order_by("t_min_ttc") if conflicts is None else conflicts
    write_ssam_csv(study=study, conflicts=chosen, results=results, trj_file="site-study-trajectories.csv", target=out)
    return out.getvalue()


def test_the_ssam_listing_has_ssams_labels_in_ssams_order_then_ours(study, results) -> None:
    text = _ssam_csv(study, results)
    header = next(csv.reader(io.StringIO(text)))
    assert header[:44] == SSAM_HEADER
    ours = ["Pedestrian", "SourceType", "ConflictID", "FirstTrack", "SecondTrack", "FirstClass", "SecondClass"]
    assert header[44:] == ours
    assert tuple(header) == LISTING_LABELS
    table = pd.read_csv(io.StringIO(text), keep_default_na=False)
    assert len(table) == 3
    assert set(table["ConflictType"]) <= set(SSAM_TYPE_LABELS)
    assert set(table["trjFile"]) == {"site-study-trajectories.csv"}


def test_the_ssam_listing_has_integer_ids_and_the_tracks_footprints_and_headings(study, results) -> None:
    table = pd.read_csv(io.StringIO(_ssam_csv(study, results)))
    for column in ("FirstVID", "SecondVID", "FirstLink", "FirstLane", "SecondLink", "SecondLane", "Pedestrian"):
        assert pd.api.types.is_integer_dtype(table[column]), column
    assert table[["FirstVID", "SecondVID"]].values.tolist() == [[1, 2], [3, 4], [5, 6]]
    assert table["FirstLength"].tolist() == [0.6, 4.5, 0.6]  # person, car, person
    assert table["SecondLength"].tolist() == [4.5, 1.8, 4.5]  # car, bicycle, car
    assert table["SecondWidth"].tolist() == [1.8, 0.6, 1.8]
    # Headings from the tracks (no CSP/CEP in this conflicts file): person 1 north, car 2 east;
    # car 3 west, bicycle 4 north; person 5 north, car 6 west.
    assert table["FirstHeading"].tolist() == [90.0, 180.0, 90.0]
    assert table["SecondHeading"].tolist() == [0.0, 90.0, 180.0]
    assert table["ConflictAngle"].tolist() == [-90.0, -90.0, 90.0]
    assert table["ClockAngle"].tolist() == ["9:00", "9:00", "3:00"]
    assert table["ConflictType"].tolist() == ["crossing", "crossing", "crossing"]  # SSAM's angle rule for peds
    assert table["Pedestrian"].tolist() == [1, 0, 1]
    assert table["SourceType"].tolist() == ["pedestrian", "crossing", "pedestrian"]
    assert table["ConflictID"].tolist() == ["C" + CID[n] for n in (1, 2, 3)]
    assert table["PET"].isna().tolist() == [False, True, False]
    assert table["zMinPET"].tolist() == [0.0, 0.0, 0.0]


def test_the_ssam_listing_computes_ssams_crash_velocities(study, results) -> None:
    row = ssam_table(study=study, conflicts=study.conflicts.order_by("t_min_ttc"), results=results, trj_file="x").iloc[
        0
    ]
    # SSAM (Event::CalcMeasures): masses ∝ footprint areas, velocities along the headings at VMinTTC.
    m1, m2 = 0.6 * 0.6, 4.5 * 1.8
    v1, v2 = np.array([0.0, 1.4]), np.array([8.0, 0.0])
    crash = (m1 * v1 + m2 * v2) / (m1 + m2)
    assert row["PostCrashV"] == pytest.approx(np.hypot(*crash))
    assert row["PostCrashHeading"] == pytest.approx(math.degrees(math.atan2(crash[1], crash[0])))
    assert row["FirstDeltaV"] == pytest.approx(np.hypot(*(crash - v1)))
    assert row["SecondDeltaV"] == pytest.approx(np.hypot(*(crash - v2)))
    assert row["MaxDeltaV"] == pytest.approx(max(row["FirstDeltaV"], row["SecondDeltaV"]))
    assert (row["FirstVMinTTC"], row["SecondVMinTTC"]) == (1.4, 8.0)


def test_the_ssam_listing_of_no_conflicts_is_its_header_alone(study, results) -> None:
    text = _ssam_csv(study, results, conflicts=study.conflicts.none())
    assert text.splitlines() == [",".join(LISTING_LABELS)]


# --- The CSV downloads, opened as a spreadsheet opens them ---------------------------------------------------


def _download(client_of, url: str, params=None) -> bytes:
    response = client_of.get(url, params or {})
    assert response.status_code == 200
    return b"".join(response.streaming_content) if response.streaming else response.content


def _could_be_a_date(cell: str) -> bool:
    try:
        date_parser.parse(cell)
    except (ValueError, OverflowError):
        return False
    return True


@pytest.mark.parametrize("what", ["conflicts.csv", "ssam-conflicts.csv", "summary.csv", "trajectories.csv"])
def test_every_csv_download_starts_with_the_utf8_byte_order_mark(client_of, study, results, what) -> None:
    body = _download(client_of, f"/studies/{study.pk}/{what}")
    assert body.startswith(b"\xef\xbb\xbf")
    assert not body[3:].startswith(b"\xef\xbb\xbf"), "one mark, not two"


def test_a_non_ascii_name_survives_the_download(client_of, study, results) -> None:
    Conflict.objects.filter(pk=_conflict(study, 1).pk).update(zone="Café Étoile")
    body = _download(client_of, f"/studies/{study.pk}/conflicts.csv")
    assert body.startswith(b"\xef\xbb\xbf"), "without the mark, Excel reads UTF-8 as its legacy code page"
    table = pd.read_csv(io.StringIO(body.decode("utf-8-sig")), dtype=str, keep_default_na=False)
    assert "Café Étoile" in set(table["zone"])
    assert table.columns[0] == "t_min_ttc"


def test_conflict_ids_do_not_read_as_dates_and_frames_are_integers(client_of, study, results) -> None:
    assert _could_be_a_date(CID[1]) and _could_be_a_date("11-5-14"), "the ids themselves do: 1-2-70 is 1970"
    body = _download(client_of, f"/studies/{study.pk}/conflicts.csv").decode("utf-8-sig")
    table = pd.read_csv(io.StringIO(body), dtype=str, keep_default_na=False)
    assert list(table["conflict_id"]) == ["C" + CID[n] for n in (1, 2, 3)]
    assert not any(_could_be_a_date(cell) for cell in table["conflict_id"])
    with pytest.raises(ValueError):
        pd.to_datetime(table["conflict_id"], format="mixed")
    assert list(table["frame"]) == ["70", "54050", "342050"]
    assert table["date_time"].tolist()[0] == "2026-03-10T07:30:07.000+00:00"
    needs_look = _download(client_of, f"/studies/{study.pk}/conflicts.csv", {"listing": "needs_look"})
    assert needs_look.decode("utf-8-sig").startswith("t_min_ttc,")


def test_review_times_carry_their_offset(client_of, study, results, owner, settings) -> None:
    settings.TIME_ZONE = "America/Toronto"
    conflict_review(conflict=_conflict(study, 1), user=owner, decision="confirm")
    body = _download(client_of, f"/studies/{study.pk}/conflicts.csv").decode("utf-8-sig")
    row = pd.read_csv(io.StringIO(body), dtype=str, keep_default_na=False).iloc[0]
    assert row["date_time"] == "2026-03-10T07:30:07.000-04:00"  # Toronto is on daylight time from 8 March 2026
    assert row["reviewed_at"][-6:] in ("-04:00", "-05:00")
    assert pd.Timestamp(row["reviewed_at"]).tz is not None


def test_every_download_counts_the_same_conflicts_by_default(client_of, study, results, owner, tmp_path) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="reject")
    base = f"/studies/{study.pk}"
    conflicts = pd.read_csv(io.BytesIO(_download(client_of, f"{base}/conflicts.csv")))
    summary = pd.read_csv(io.BytesIO(_download(client_of, f"{base}/summary.csv")))
    ssam = pd.read_csv(io.BytesIO(_download(client_of, f"{base}/ssam-conflicts.csv")))
    (tmp_path / "ti.sqlite").write_bytes(_download(client_of, f"{base}/traffic-intelligence.sqlite"))
    interactions = sqlite3.connect(tmp_path / "ti.sqlite").execute("SELECT COUNT(*) FROM interactions").fetchone()[0]
    assert len(conflicts) == summary.iloc[-1]["total"] == len(ssam) == interactions == 2
    assert "C" + CID[2] not in set(conflicts["conflict_id"])
    everything = pd.read_csv(io.BytesIO(_download(client_of, f"{base}/conflicts.csv", {"scope": "all"})))
    assert len(everything) == 3
    assert len(sel.conflicts_in_scope(study=study, scope="all")) == 3


def test_the_tables_download_link_gives_the_rows_the_table_shows(client_of, study, results, owner) -> None:
    conflict_review(conflict=_conflict(study, 2), user=owner, decision="reject")
    page = client_of.get(f"/studies/{study.pk}/conflicts/")
    query = page.context["export_query"]
    assert "scope=all" in query
    rows = pd.read_csv(io.BytesIO(_download(client_of, f"/studies/{study.pk}/conflicts.csv{query}")))
    assert len(rows) == len(page.context["rows"]) == 3


def test_the_cameras_column_names_the_cameras_that_saw_the_conflict(client_of, study, results) -> None:
    body = _download(client_of, f"/studies/{study.pk}/conflicts.csv").decode("utf-8-sig")
    cameras = pd.read_csv(io.StringIO(body), dtype=str, keep_default_na=False)["cameras"].tolist()
    # 1 and 2: the conflicts file's own; 3 had none: both road users were seen by cam2 (after 6 s) around it.
    assert cameras == ["cam1,cam2", "cam3", "cam2"]


def test_without_a_cameras_column_the_tracks_cameras_are_used(client_of, study) -> None:
    build_results(study, cameras=False)
    body = _download(client_of, f"/studies/{study.pk}/conflicts.csv").decode("utf-8-sig")
    cameras = pd.read_csv(io.StringIO(body), dtype=str, keep_default_na=False)["cameras"].tolist()
    assert cameras[2] == "cam3"  # tracks 5 and 6 were seen by cam3 (their Track rows)
