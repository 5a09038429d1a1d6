"""Downloads for agencies: conflicts and summary CSV from the database, and a Traffic Intelligence file.

Everything is read from the database, so review decisions (status, changed types) are in it,
joined with the analysis's files for what only they hold (the conflicts file's extra columns, the
TTC curves, the time steps of the trajectories file).

**Conflicts CSV**: the contract's columns in ``design.md`` order — SSAM's ``t_min_ttc, x, y,
conflict_type, first_id, second_id, ttc, pet, max_s, delta_s, dr, max_d``, then ``conflict_id,
first_class, second_class, first_movement, second_movement, severity, zone, cameras,
review_status`` — then the conflicts file's extra columns (frame, conflict period, angle, DRAC,
speeds, …) and its evidence columns (seen gaps, track ages, largest acceleration and yaw rate, time under
the threshold; empty when the analysis did not write them), then ``date_time`` (local clock),
``reviewed_by``, ``reviewed_at`` (the latest decision) and ``review_notes`` (all notes, oldest
first, `` | ``-separated). Floats with 4 decimals; an empty cell is a missing value. The conflict table
only: the flags that need a look and the overlaps (TTC 0) are two other downloads of the same columns
with ``reason`` after the conflicts file's (``?listing=needs_look`` / ``?listing=overlap``). Every CSV
download is spreadsheet-safe: a text cell that a spreadsheet would run as a formula gets a ``'`` in front
(:mod:`core.spreadsheet`); numbers are unchanged.

**Traffic Intelligence SQLite** (the schema of Traffic Intelligence's ``storage.py``, so its
``loadTrajectoriesFromSqlite(..., 'object')`` and ``loadInteractions`` read it):

* ``objects(object_id, road_user_type, n_objects)`` — ``road_user_type`` in TI's numbering
  (0 unknown, 1 car, 2 pedestrian, 3 motorcycle, 4 bicycle, 5 bus, 6 truck); ``n_objects`` = 1;
* ``objects_features(object_id, trajectory_id)`` — each object is one trajectory of the same id;
* ``positions`` / ``velocities(trajectory_id, frame_number, x_coordinate, y_coordinate)`` —
  plan metres; velocities in metres *per frame* (TI's unit), i.e. m/s × dt;
* ``interactions(id, object_id1, object_id2, first_frame_number, last_frame_number)`` — one per
  conflict, numbered 1, 2, … in time order (our ``conflict_id`` is text: it is in
  ``conflict_details``), over the frames the TTC curve covers;
* ``indicators(interaction_id, indicator_type, frame_number, value)`` — TI's indicator numbers:
  7 Time to Collision (s, every frame of the curve, or the minimum alone without one) and
  10 Post Encroachment Time (s, at the minimum-TTC frame).

``frame_number`` counts clock ticks: ``t = t0 + frame_number × dt`` (consecutive within a track,
as TI expects, even when detection skipped frames). Three tables of ours, which TI ignores, keep
what its schema has no place for: ``object_names(object_id, track_id, class)`` (our ids may be
text), ``conflict_details`` (our conflict id, type, severity, review status, zone, min TTC, PET) and
``study_info(key, value)`` (study, t0, dt, units, scope).
"""

from __future__ import annotations

import datetime as dt
import sqlite3
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd
from django.db.models import QuerySet

from conflicts.models import Conflict, ReviewDecision, StudyResults, Track
from conflicts.rates import rated_rows
from conflicts.selectors import (
    TrajectoryStore,
    conflict_curves,
    conflict_extras,
    conflicts_frame,
    conflicts_in_scope,
    observed_span,
    study_start,
    trajectory_store,
)
from core.measures import ALL_COLUMNS, CONFLICT_COLUMNS, summarize, write_summary
from core.spreadsheet import spreadsheet_safe
from video_ingest.models import Study

REVIEW_COLUMNS = ("date_time", "reviewed_by", "reviewed_at", "review_notes")
#: The conflicts file's columns (the contract's, then the extra ones: ``core.measures.ALL_COLUMNS``), then the review's.
EXPORT_COLUMNS = (*ALL_COLUMNS, *REVIEW_COLUMNS)
TI_USER_TYPES = {"car": 1, "person": 2, "motorcycle": 3, "bicycle": 4, "bus": 5, "truck": 6}
TI_TTC, TI_PET = 7, 10
TI_SCHEMA = (
    "CREATE TABLE objects (object_id INTEGER, road_user_type INTEGER, n_objects INTEGER, PRIMARY KEY(object_id))",
    "CREATE TABLE objects_features (object_id INTEGER, trajectory_id INTEGER, PRIMARY KEY(object_id, trajectory_id))",
    "CREATE TABLE positions (trajectory_id INTEGER, frame_number INTEGER, x_coordinate REAL, y_coordinate REAL, "
    "PRIMARY KEY(trajectory_id, frame_number))",
    "CREATE TABLE velocities (trajectory_id INTEGER, frame_number INTEGER, x_coordinate REAL, y_coordinate REAL, "
    "PRIMARY KEY(trajectory_id, frame_number))",
    "CREATE TABLE interactions (id INTEGER PRIMARY KEY, object_id1 INTEGER, object_id2 INTEGER, "
    "first_frame_number INTEGER, last_frame_number INTEGER, FOREIGN KEY(object_id1) REFERENCES objects(id), "
    "FOREIGN KEY(object_id2) REFERENCES objects(id))",
    "CREATE TABLE indicators (interaction_id INTEGER, indicator_type INTEGER, frame_number INTEGER, value REAL, "
    "FOREIGN KEY(interaction_id) REFERENCES interactions(id), PRIMARY KEY(interaction_id, indicator_type, "
    "frame_number))",
    "CREATE TABLE object_names (object_id INTEGER PRIMARY KEY, track_id TEXT, class TEXT)",
    "CREATE TABLE conflict_details (interaction_id INTEGER PRIMARY KEY, conflict_id TEXT, conflict_type TEXT, "
    "severity TEXT, review_status TEXT, zone TEXT, t_min_ttc REAL, ttc REAL, pet REAL)",
    "CREATE TABLE study_info (key TEXT PRIMARY KEY, value TEXT)",
)


def _reviews(conflicts: QuerySet[Conflict]) -> dict[int, dict[str, str]]:
    """Per conflict pk: the latest decision's who and when, and every note."""
    found: dict[int, dict[str, str]] = {}
    notes: dict[int, list[str]] = defaultdict(list)
    decisions = ReviewDecision.objects.filter(conflict__in=conflicts).select_related("decided_by")
    for d in decisions.order_by("decided_at", "id"):
        assert d.conflict_id is not None
        found[d.conflict_id] = {"reviewed_by": d.decided_by.get_username(), "reviewed_at": d.decided_at.isoformat()}
        if d.note:
            notes[d.conflict_id].append(d.note)
    for pk, texts in notes.items():
        found[pk]["review_notes"] = " | ".join(texts)
    return found


def conflicts_table(
    *, study: Study, conflicts: QuerySet[Conflict], results: StudyResults | None, with_reason: bool = False
) -> pd.DataFrame:
    """The rows of the conflicts CSV (see the module docstring), in the queryset's order; ``with_reason``
    (the needs-a-look and overlap lists) adds ``reason`` after the conflicts file's columns."""
    rows = list(conflicts.values("pk", "reason", *CONFLICT_COLUMNS))
    extras = conflict_extras(results=results)
    reviews = _reviews(conflicts)
    start = study_start(study)
    for row in rows:
        row.update(extras.get(str(row["conflict_id"]), {}))
        row.update(reviews.get(row["pk"], {}))
        row["date_time"] = (start + dt.timedelta(seconds=float(row["t_min_ttc"]))).isoformat(timespec="milliseconds")
    columns = (*ALL_COLUMNS, "reason", *REVIEW_COLUMNS) if with_reason else EXPORT_COLUMNS
    return pd.DataFrame(rows, columns=["pk", *columns]).drop(columns="pk")


def write_conflicts_csv(
    *,
    study: Study,
    conflicts: QuerySet[Conflict],
    results: StudyResults | None,
    target: IO[str],
    with_reason: bool = False,
) -> int:
    """Write the conflicts CSV (``with_reason``: a needs-a-look or overlaps list); returns the number of rows."""
    table = spreadsheet_safe(
        conflicts_table(study=study, conflicts=conflicts, results=results, with_reason=with_reason)
    )
    target.write(table.to_csv(index=False, float_format="%.4f", lineterminator="\n"))
    return len(table)


def write_summary_csv(*, study: Study, scope: str, target: IO[str]) -> None:
    """The summary CSV (the measures' format: day type × period rows, severity and type columns), then the
    page's ``observed`` (words) and ``per_hour`` (empty below an hour observed: :mod:`conflicts.rates`)."""
    frame = conflicts_frame(conflicts_in_scope(study=study, scope=scope))
    summary = summarize(frame, start=study_start(study), span_s=observed_span(study=study))
    rated = rated_rows(summary.to_dict("records"))
    summary = summary.assign(observed=[r["observed"] for r in rated], per_hour=[r["per_hour"] for r in rated])
    write_summary(summary, target, spreadsheet_safe=True)


def _object_ids(track_ids: Sequence[str]) -> dict[str, int]:
    """TI's integer ids: ours when they all are integers, else 1, 2, … in order."""
    if all(t.lstrip("-").isdigit() for t in track_ids) and len({int(t) for t in track_ids}) == len(track_ids):
        return {t: int(t) for t in track_ids}
    return {t: k + 1 for k, t in enumerate(track_ids)}


def _insert(connection: sqlite3.Connection, table: str, rows: Iterable[Sequence[Any]], width: int) -> None:
    marks = ", ".join("?" * width)
    connection.executemany(f"INSERT OR IGNORE INTO {table} VALUES ({marks})", rows)


def _frames(t: Any, t0: float, step: float) -> np.ndarray:
    return np.rint((np.asarray(t, dtype=np.float64) - t0) / step).astype(np.int64)


def write_traffic_intelligence(
    *, study: Study, conflicts: QuerySet[Conflict], results: StudyResults | None, path: Path, all_tracks: bool = True
) -> dict[str, int]:
    """Write the SQLite file (module docstring); ``all_tracks=False`` keeps only the conflicts' road users.

    Returns the number of rows written per table.
    """
    store = trajectory_store(results=results)
    chosen = list(conflicts.order_by("t_min_ttc", "conflict_id"))
    involved = {i for c in chosen for i in (c.first_id, c.second_id)}
    classes: dict[str, str] = {}
    if store is not None:
        classes.update(zip(store.track_ids, store.track_class, strict=True))
    else:
        classes.update(Track.objects.filter(study=study).values_list("track_id", "road_user_class"))
    for c in chosen:
        classes.setdefault(c.first_id, c.first_class)
        classes.setdefault(c.second_id, c.second_class)
    names = [t for t in classes if all_tracks or t in involved]
    ids = _object_ids(list(classes))
    t0, step = (store.t0, store.dt) if store is not None else (0.0, 0.1)
    path.unlink(missing_ok=True)
    connection = sqlite3.connect(path)
    try:
        for statement in TI_SCHEMA:
            connection.execute(statement)
        _insert(connection, "objects", ((ids[n], TI_USER_TYPES.get(classes[n], 0), 1) for n in names), 3)
        _insert(connection, "objects_features", ((ids[n], ids[n]) for n in names), 2)
        _insert(connection, "object_names", ((ids[n], n, classes[n]) for n in names), 3)
        if store is not None:
            _write_steps(connection, store, ids, names, t0, step)
        _write_interactions(connection, chosen, ids, conflict_curves(results=results), t0, step)
        info = {
            "study": str(study),
            "recorded_on": study.recorded_on.isoformat(),
            "start_time": study.start_time.isoformat(),
            "t0": repr(t0),
            "dt": repr(step),
            "clock": "t = t0 + frame_number * dt (s, study clock)",
            "units": "metres; velocities in metres per frame (Traffic Intelligence's unit)",
            "tracks": "all" if all_tracks else "road users of the exported conflicts",
            "exported_at": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        }
        _insert(connection, "study_info", info.items(), 2)
        connection.commit()
        tables = ("objects", "positions", "velocities", "interactions", "indicators")
        return {t: connection.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in tables}
    finally:
        connection.close()


def _write_steps(
    connection: sqlite3.Connection,
    store: TrajectoryStore,
    ids: Mapping[str, int],
    names: Sequence[str],
    t0: float,
    step: float,
) -> None:
    index = {t: k for k, t in enumerate(store.track_ids)}
    tracks = [index[n] for n in names if n in index]
    if not tracks:
        return
    if len(tracks) == len(store.track_ids):
        rows = np.arange(store.n_rows)
    else:
        rows = np.concatenate([np.arange(store.starts[k], store.starts[k + 1]) for k in tracks])
    owner = np.repeat(np.arange(len(store.track_ids)), np.diff(store.starts))[rows]
    object_id = np.asarray([ids[t] for t in store.track_ids], dtype=np.int64)[owner].tolist()
    frames = _frames(store.column("t")[rows], t0, step).tolist()
    for table, (a, b), scale in (("positions", ("x", "y"), 1.0), ("velocities", ("vx", "vy"), step)):
        xs = (np.asarray(store.column(a)[rows]) * scale).tolist()
        ys = (np.asarray(store.column(b)[rows]) * scale).tolist()
        _insert(connection, table, zip(object_id, frames, xs, ys, strict=True), 4)


def _write_interactions(
    connection: sqlite3.Connection,
    conflicts: Sequence[Conflict],
    ids: Mapping[str, int],
    curves: Mapping[str, Mapping[str, Sequence[float | None]]],
    t0: float,
    step: float,
) -> None:
    for number, c in enumerate(conflicts, start=1):
        at = int(_frames([c.t_min_ttc], t0, step)[0])
        curve = curves.get(str(c.conflict_id), {})
        t = np.asarray(curve.get("t") or [], dtype=np.float64)
        ttc = np.asarray([np.nan if v is None else v for v in (curve.get("ttc") or [])], dtype=np.float64)
        frames = _frames(t, t0, step) if len(t) == len(ttc) and len(t) else np.asarray([at])
        values = ttc if len(t) == len(ttc) and len(t) else np.asarray([np.nan if c.ttc is None else c.ttc])
        first, last = int(min(frames.min(), at)), int(max(frames.max(), at))
        _insert(connection, "interactions", [(number, ids[c.first_id], ids[c.second_id], first, last)], 5)
        finite = np.isfinite(values)
        _insert(
            connection,
            "indicators",
            ((number, TI_TTC, int(f), float(v)) for f, v in zip(frames[finite], values[finite], strict=True)),
            4,
        )
        if c.pet is not None:
            _insert(connection, "indicators", [(number, TI_PET, at, float(c.pet))], 4)
        _insert(
            connection,
            "conflict_details",
            [(number, c.conflict_id, c.conflict_type, c.severity, c.review_status, c.zone, c.t_min_ttc, c.ttc, c.pet)],
            9,
        )
