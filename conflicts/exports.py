"""Downloads for agencies: conflicts, SSAM listing and summary CSV from the database, and a Traffic Intelligence
file.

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
only: the flags that need a look and the overlaps (TTC 0 or within 0.1 s of it) are two other downloads of the
same columns with ``reason`` after the conflicts file's (``?listing=needs_look`` / ``?listing=overlap``). Every CSV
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
  2 Distance (m, between the two centres, every frame of the interaction where both are tracked),
  7 Time to Collision (s, every frame of the curve, or the minimum alone without one) and
  10 Post Encroachment Time (s, at the minimum-TTC frame). The Distance is there for TI's
  ``loadInteractionsFromSqlite`` too: it groups indicator rows by type without noticing a new interaction,
  and raises ``KeyError: 'Time to Collision'`` when an interaction starts with the type the one before ended
  with (a TTC without PET before a TTC); every interaction starting with a Distance (2) and ending with a
  TTC (7) or PET (10) never does. (Without a trajectories file there are no positions and no Distance.)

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
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd
from django.db.models import QuerySet
from django.utils import timezone

from conflicts.footage_marks import excluded_spans
from conflicts.models import Conflict, ReviewDecision, StudyResults, Track
from conflicts.rates import rated_rows
from conflicts.selectors import (
    ResultsFileError,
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
from core.measures.ssam_listing import TRACK_COLUMNS, integer_ids, ssam_listing, write_ssam_listing
from core.spreadsheet import spreadsheet_safe, text_id
from video_ingest.models import Study

REVIEW_COLUMNS = ("date_time", "reviewed_by", "reviewed_at", "review_notes")
#: The conflicts file's columns (the contract's, then the extra ones: ``core.measures.ALL_COLUMNS``), then the review's.
EXPORT_COLUMNS = (*ALL_COLUMNS, *REVIEW_COLUMNS)
TI_USER_TYPES = {"car": 1, "person": 2, "motorcycle": 3, "bicycle": 4, "bus": 5, "truck": 6}
TI_DISTANCE, TI_TTC, TI_PET = 2, 7, 10
#: Without a conflict period, the seconds either side of the minimum in which the cameras that saw it are read.
AROUND_MIN_TTC_S = 1.0
SPEEDS = ("first_speed", "second_speed")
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
        when = timezone.localtime(d.decided_at, timezone.get_default_timezone()).isoformat(timespec="seconds")
        found[d.conflict_id] = {"reviewed_by": d.decided_by.get_username(), "reviewed_at": when}
        if d.note:
            notes[d.conflict_id].append(d.note)
    for pk, texts in notes.items():
        found[pk]["review_notes"] = " | ".join(texts)
    return found


def _split_cameras(cells: Iterable[str | None]) -> set[str]:
    return {n.strip() for c in cells if c for n in c.replace(",", ";").split(";") if n.strip()}


def _store_or_none(results: StudyResults | None) -> TrajectoryStore | None:
    """The trajectories in columns, or None without a readable file (a CSV still downloads without them)."""
    try:
        return trajectory_store(results=results)
    except ResultsFileError:
        return None


def _period(row: Mapping[str, Any]) -> tuple[float, float]:
    """The conflict period ``[t_start, t_end]`` (s) from the conflicts file, else the minimum ± 1 s."""
    t = float(row["t_min_ttc"])
    a, b = row.get("t_start"), row.get("t_end")
    if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)):
        return t - AROUND_MIN_TTC_S, t + AROUND_MIN_TTC_S
    return min(float(a), t), max(float(b), t)


def _cameras_seen(*, study: Study, rows: Sequence[Mapping[str, Any]], results: StudyResults | None) -> list[str]:
    """Per row, the cameras that saw either road user in the conflict period (``;``-separated, sorted): from
    the trajectories file's ``cameras`` column, else the two tracks' cameras (the whole track's)."""
    store = _store_or_none(results)
    whole: dict[str, str] | None = None
    out = []
    for row in rows:
        lo, hi = _period(row)
        names: set[str] = set()
        for track in (str(row["first_id"]), str(row["second_id"])):
            series = store.series(track, lo, hi) if store is not None else None
            if series is not None and series.cameras is not None:
                names |= _split_cameras(series.cameras)
                continue
            if whole is None:
                whole = dict(Track.objects.filter(study=study).values_list("track_id", "cameras"))
            names |= _split_cameras([whole.get(track)])
        out.append(";".join(sorted(names)))
    return out


def _local_clock(study: Study) -> Callable[[float], str]:
    """Study time (s) → its local clock time with the offset, ISO 8601 to the millisecond."""
    zone = timezone.get_default_timezone()
    start = study_start(study)

    def clock(t: float) -> str:
        # Wall-clock arithmetic, as the pages' clock times and the summary's periods.
        return timezone.make_aware(start + dt.timedelta(seconds=t), zone).isoformat(timespec="milliseconds")

    return clock


def conflicts_table(
    *, study: Study, conflicts: QuerySet[Conflict], results: StudyResults | None, with_reason: bool = False
) -> pd.DataFrame:
    """The rows of the conflicts CSV (see the module docstring), in the queryset's order; ``with_reason``
    (the needs-a-look and overlap lists) adds ``reason`` after the conflicts file's columns."""
    rows = list(conflicts.values("pk", "reason", *CONFLICT_COLUMNS))
    extras = conflict_extras(results=results)
    reviews = _reviews(conflicts)
    clock = _local_clock(study)
    for row in rows:
        row.update(extras.get(str(row["conflict_id"]), {}))
        row.update(reviews.get(row["pk"], {}))
        row["date_time"] = clock(float(row["t_min_ttc"]))
    unnamed = [row for row in rows if not row["cameras"]]
    for row, seen in zip(unnamed, _cameras_seen(study=study, rows=unnamed, results=results), strict=True):
        row["cameras"] = seen
    columns = (*ALL_COLUMNS, "reason", *REVIEW_COLUMNS) if with_reason else EXPORT_COLUMNS
    table = pd.DataFrame(rows, columns=["pk", *columns]).drop(columns="pk")
    # The conflicts file keeps frame as a float column (4 decimals); a frame number is an integer.
    table["frame"] = pd.to_numeric(table["frame"], errors="coerce").round().astype("Int64")
    return table


def write_conflicts_csv(
    *,
    study: Study,
    conflicts: QuerySet[Conflict],
    results: StudyResults | None,
    target: IO[str],
    with_reason: bool = False,
) -> int:
    """Write the conflicts CSV (``with_reason``: a needs-a-look or overlaps list); returns the number of rows."""
    table = conflicts_table(study=study, conflicts=conflicts, results=results, with_reason=with_reason)
    table = spreadsheet_safe(table.assign(conflict_id=table["conflict_id"].map(text_id)))
    target.write(table.to_csv(index=False, float_format="%.4f", lineterminator="\n"))
    return len(table)


def write_summary_csv(*, study: Study, scope: str, target: IO[str]) -> None:
    """The summary CSV (the measures' format: day type × period rows, severity and type columns), then the
    page's ``observed`` (words) and ``per_hour`` (empty below an hour observed: :mod:`conflicts.rates`)."""
    frame = conflicts_frame(conflicts_in_scope(study=study, scope=scope))
    summary = summarize(
        frame, start=study_start(study), span_s=observed_span(study=study), excluded_s=excluded_spans(study=study)
    )
    rated = rated_rows(summary.to_dict("records"))
    summary = summary.assign(observed=[r["observed"] for r in rated], per_hour=[r["per_hour"] for r in rated])
    write_summary(summary, target, spreadsheet_safe=True)


def _track_names(store: TrajectoryStore | None, conflicts: Sequence[Conflict] | QuerySet[Conflict]) -> list[str]:
    """Every road user in the order that numbers them (:func:`integer_ids`): the trajectories file's, then
    any the conflicts name that it lacks; SSAM's VIDs and TI's object ids are the same numbers."""
    names = dict.fromkeys(store.track_ids if store is not None else [])
    for c in conflicts:
        names.update(dict.fromkeys((c.first_id, c.second_id)))
    return list(names)


def _footprints(store: TrajectoryStore | None, row: Mapping[str, Any]) -> dict[str, float]:
    """:data:`core.measures.ssam_listing.TRACK_COLUMNS` for one conflict: each road user's length, width and
    heading at the conflict start (its nearest time step), NaN where the trajectories do not say; and its
    speed at the minimum where the conflicts file has none."""
    out = dict.fromkeys(TRACK_COLUMNS, np.nan)
    if store is None:
        return out
    t = float(row["t_min_ttc"])
    start = float(row["t_start"]) if row.get("t_start") is not None and np.isfinite(row["t_start"]) else t
    for who in ("first", "second"):
        # The steps around the conflict (a long track need not be read whole), else the whole track.
        series = store.series(str(row[f"{who}_id"]), min(start, t) - 1.0, max(start, t) + 1.0)
        if series is not None and not len(series):
            series = store.series(str(row[f"{who}_id"]))
        if series is None or not len(series):
            continue
        k = int(np.argmin(np.abs(series.t - start)))
        out |= {f"{who}_length": series.length[k], f"{who}_width": series.width[k]}
        out[f"{who}_heading_deg"] = series.heading_deg[k]
        speed = row.get(f"{who}_speed")
        if speed is None or not np.isfinite(speed):
            out[f"{who}_speed"] = series.speed[int(np.argmin(np.abs(series.t - t)))]
    return {k: float(v) for k, v in out.items()}


def ssam_table(
    *, study: Study, conflicts: QuerySet[Conflict], results: StudyResults | None, trj_file: str
) -> pd.DataFrame:
    """The SSAM listing of the conflicts (:mod:`core.measures.ssam_listing`), in the queryset's order."""
    table = conflicts_table(study=study, conflicts=conflicts, results=results)
    store = _store_or_none(results)
    rows = table.astype(object).where(table.notna(), None).to_dict("records")
    found = pd.DataFrame([_footprints(store, r) for r in rows], index=table.index, columns=[*TRACK_COLUMNS, *SPEEDS])
    table = table.assign(**{c: found[c] for c in TRACK_COLUMNS})
    for c in SPEEDS:  # the conflicts file's speed at the minimum, else the track's
        table[c] = pd.to_numeric(table[c], errors="coerce").fillna(found[c])
    return ssam_listing(table, trj_file=trj_file, ids=integer_ids(_track_names(store, conflicts)))


def write_ssam_csv(
    *, study: Study, conflicts: QuerySet[Conflict], results: StudyResults | None, trj_file: str, target: IO[str]
) -> int:
    """Write the SSAM listing; returns the number of rows."""
    listing = ssam_table(study=study, conflicts=conflicts, results=results, trj_file=trj_file)
    write_ssam_listing(listing, target)
    return len(listing)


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
    ids = integer_ids(_track_names(store, chosen))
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
        _write_interactions(connection, chosen, ids, conflict_curves(results=results), store, t0, step)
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
    store: TrajectoryStore | None,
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
        distance = _distances(store, c, first, last, t0, step)
        _insert(connection, "indicators", ((number, TI_DISTANCE, f, d) for f, d in distance), 4)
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


def _distances(
    store: TrajectoryStore | None, conflict: Conflict, first: int, last: int, t0: float, step: float
) -> list[tuple[int, float]]:
    """``(frame, metres)`` between the two road users' centres at each frame of ``[first, last]`` where both
    are tracked ([] without trajectories)."""
    if store is None:
        return []
    a, b = t0 + (first - 0.5) * step, t0 + (last + 0.5) * step
    one, other = store.series(conflict.first_id, a, b), store.series(conflict.second_id, a, b)
    if one is None or other is None:
        return []
    common, i, j = np.intersect1d(_frames(one.t, t0, step), _frames(other.t, t0, step), return_indices=True)
    gaps = np.hypot(one.x[i] - other.x[j], one.y[i] - other.y[j])
    keep = (common >= first) & (common <= last) & np.isfinite(gaps)
    return [(int(f), float(d)) for f, d in zip(common[keep], gaps[keep], strict=True)]
