"""Turning-movement counts: vehicles by approach × movement × class per interval, pedestrians per crosswalk.

What is counted (:func:`road_users`, one row per road user, or per crossing for pedestrians):

* **Vehicles and cyclists** (every class but ``person``; cyclists are counted like vehicles, with their own
  class ``bicycle``, because they ride the lanes and the movements are learned from their tracks too). A track
  is counted **once, when it enters the intersection**: the time of its last row inside its entry approach zone
  (the first ``approach`` zone it is in, :func:`.zones.track_movement`), provided the track goes on beyond it.
  A track that never leaves an approach zone (still queued when the study ends, or lost on the approach) or is
  never in one (already past the stop line when the study began, or a track broken off a road user whose first
  part was counted) **did not enter** and is not counted; their number is reported (:attr:`Counts.not_entered`).
  A site without approach zones has no stop line to cross: each track is counted at its first row, and a road
  user whose track the tracker broke is counted once per piece (a note says so). Tracks shorter than
  ``min_track_duration_s`` (1 s) are not road users but tracker noise, as for the conflicts; so are tracks that
  a camera saw for less than that in all (their rows with a camera × the clock tick, when the trajectories say
  who was seen): a few stray detections the tracker joined across a gap it bridged make a long track of nobody
  (on the harness a 6 s pedestrian "crossing" from 0.5 s of detections, and a car that was not there).
  Its **movement** is the turn of the movement path it follows (:class:`.movements.SiteMovements`, learned from
  the trajectories or read from a movements file): ``through``, ``left``, ``right`` or ``u-turn``, and its
  **approach** that path's entry approach (``assigned_by`` ``path``). A track on no movement path (a movement
  with too few tracks to be learned, a lane whose tracks could not be told apart) is given the turn of its own
  movement label (:func:`.zones.movement_label`: the net change of its direction of travel, as the conflicts
  name it; ``assigned_by`` ``turn``) when the turn is over: it travelled at least :data:`TURN_DONE_M` after it
  entered, and its direction changed by less than :data:`STRAIGHT_END_DEG` over its last
  :data:`STRAIGHT_END_M`. Otherwise (its track ends in the intersection) it is counted as ``unassigned``, under
  the approach it entered from (zone name, or compass direction of travel at entry).
* **Pedestrians**: each crossing of a crosswalk (:mod:`.crosswalks`), at the time the pedestrian steps onto
  it, as the movement ``crosswalk:<name>:<direction>`` with the compass direction of walking (``NB``, ``SB``,
  ``EB``, ``WB``), or ``crosswalk:<name>:unassigned`` for a pedestrian seen in the middle of the crosswalk
  without a kerb-to-kerb crossing (a track that starts or ends on it). Their approach is empty.

Intervals (:func:`count_table`): ``[k·I, (k+1)·I)`` seconds on the study clock, ``I`` = ``interval_s``
(900 s by default); a road user belongs to the interval its time falls in. ``interval_s`` in the table is the
seconds of that interval that were observed — ``I``, except a first or last interval cut by the study's
start or end. Every (approach, movement, class) seen in the study gets a row in every interval, zeros
included, so a missing row never stands for a zero.

**Peak hour** (:func:`peak_hour`): the ``3600 / I`` consecutive whole intervals (4 of 15 minutes) with the most
motor vehicles (class category vehicle: cars, trucks, buses, motorcycles; unassigned ones included; not
cyclists or pedestrians), the earliest if several tie; **peak-hour factor** ``PHF = V / (n × V_max)`` with
``V`` the hour's volume, ``n = 3600 / I`` and ``V_max`` the hour's busiest interval. With less than an hour
of whole intervals observed, or an interval that does not divide the hour, there is no peak hour and
:attr:`Counts.notes` says why. Pure pandas/numpy: no Django.
"""

from __future__ import annotations

import datetime as dt
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from os import PathLike
from typing import IO, Final

import numpy as np
import pandas as pd

from ..spreadsheet import spreadsheet_safe as safe_table
from ._types import CLASS_CATEGORY, PEDESTRIAN, VEHICLE
from .crosswalks import crosswalk_axes, track_crossings
from .movements import MOVING_MPS, SiteMovements
from .settings import ConflictSettings
from .trajectories import Trajectories, seen_rows
from .zones import Movement, Zone, movement_label, track_movement

#: The counts file's columns (``../shared/design.md``), in order.
COUNT_COLUMNS: Final[tuple[str, ...]] = ("interval_start", "interval_s", "approach", "movement", "class", "count")
#: One row per counted road user (:func:`road_users`).
USER_COLUMNS: Final[tuple[str, ...]] = ("track_id", "class", "kind", "t", "approach", "movement", "assigned_by")
#: A vehicle on no movement path has its own turn when it went on this far (m) after entering ...
TURN_DONE_M: Final[float] = 15.0
#: ... and its direction changed by less than this (degrees) over its last this-many metres: the turn is over.
STRAIGHT_END_DEG: Final[float] = 10.0
STRAIGHT_END_M: Final[float] = 3.0
#: The default interval, seconds (15 minutes).
DEFAULT_INTERVAL_S: Final[float] = 900.0
#: The movement of a road user that no movement fits.
UNASSIGNED: Final[str] = "unassigned"
#: The turns of vehicle movements, in the order tables list them.
TURNS: Final[tuple[str, ...]] = ("left", "through", "right", "u-turn", UNASSIGNED)
HOUR_S: Final[float] = 3600.0


@dataclass(frozen=True)
class PeakHour:
    """The peak hour: ``[start_s, end_s)`` on the study clock, its motor-vehicle ``volume``, the volume of its
    busiest interval ``peak_interval_volume``, and ``phf`` (``volume / (n × peak_interval_volume)``)."""

    start_s: float
    end_s: float
    volume: int
    peak_interval_volume: int
    phf: float


@dataclass(frozen=True)
class Counts:
    """Counts of one study (see the module docstring).

    Attributes:
        table: the counts file's rows (:data:`COUNT_COLUMNS`; ``interval_start`` in seconds).
        users: one row per counted road user or crossing (:data:`USER_COLUMNS`; ``kind`` is ``vehicle``,
            ``cyclist`` or ``pedestrian``; ``t`` seconds).
        interval_s: the interval length, seconds.
        span: ``(start, end)`` of the study observed, seconds on the study clock.
        peak_hour: the peak hour, or None (then ``notes`` says why).
        not_entered: vehicle and cyclist tracks not counted because they did not enter the intersection.
        notes: what a reader of the numbers must know (no peak hour, no approach zones, …).
    """

    table: pd.DataFrame
    users: pd.DataFrame
    interval_s: float
    span: tuple[float, float]
    peak_hour: PeakHour | None
    not_entered: int = 0
    notes: tuple[str, ...] = field(default=())

    def unassigned_share(self, kind: str) -> float:
        """Share (0–1) of the counted road users of ``kind`` (``vehicle``, ``cyclist``, ``pedestrian``) that are
        unassigned; NaN when none was counted."""
        of_kind = self.users[self.users["kind"] == kind]
        if not len(of_kind):
            return float("nan")
        return float(of_kind["movement"].str.endswith(UNASSIGNED).mean())


def _label_parts(label: str) -> tuple[str, str]:
    """``("EB", "left")`` of a movement label ``"EB left"`` (the approach may hold spaces: ``"Main St left"``)."""
    approach, _, turn = label.rpartition(" ")
    return approach, turn


def _entry_time(traj: Trajectories, k: int, approach: str, zones: Sequence[Zone]) -> float | None:
    """When track ``k`` enters the intersection from ``approach`` (module docstring), or None if it does not."""
    rows = traj.rows(k)
    if not any(z.kind == "approach" for z in zones):
        return float(traj.t[rows.start])
    zone = next((z for z in zones if z.kind == "approach" and z.name == approach), None)
    if zone is None:
        return None
    inside = np.flatnonzero(zone.contains(np.column_stack([traj.x[rows], traj.y[rows]])))
    if not len(inside) or inside[-1] == rows.stop - rows.start - 1:
        return None
    return float(traj.t[rows.start + inside[-1]])


def _own_turn(traj: Trajectories, k: int, t_enter: float, movement: Movement, settings: ConflictSettings) -> str:
    """The turn of track ``k``'s own movement label (``movement``: :func:`.zones.track_movement`) if its turn is
    over (module docstring), else unassigned."""
    r = traj.rows(k)
    after = (traj.t[r] >= t_enter) & (traj.speed[r] >= MOVING_MPS)
    xy = np.column_stack([traj.x[r], traj.y[r]])[after]
    if len(xy) < 3:
        return UNASSIGNED
    step = np.hypot(*np.diff(xy, axis=0).T)
    if step.sum() < TURN_DONE_M:
        return UNASSIGNED
    from_end = np.cumsum(step[::-1])[::-1]  # metres from each step's start to the track's end
    last = np.diff(xy, axis=0)[from_end <= max(STRAIGHT_END_M, float(step[-1]) + 1e-9)]
    direction = np.degrees(np.unwrap(np.arctan2(last[:, 1], last[:, 0])))
    if len(direction) and np.ptp(direction) >= STRAIGHT_END_DEG:
        return UNASSIGNED
    label = movement_label(
        movement, int(traj.track_category[k]), turn_min_deg=settings.turn_min_deg,
        u_turn_min_deg=settings.u_turn_min_deg,
    )  # fmt: skip
    return _label_parts(label)[1]


def road_users(
    traj: Trajectories,
    zones: Sequence[Zone],
    movements: SiteMovements | None = None,
    *,
    min_track_duration_s: float = 1.0,
    settings: ConflictSettings | None = None,
) -> tuple[pd.DataFrame, int]:
    """The counted road users of ``traj`` and the number of vehicle tracks that did not enter.

    Args:
        traj: the study's trajectories.
        zones: the site's zones (approaches for the entry, crosswalks for the pedestrians).
        movements: each track's movement path (``track_path`` indexes ``traj``'s tracks); None: every vehicle
            is unassigned.
        min_track_duration_s: tracks shorter than this (s, first to last row), or seen by a camera for less than
            this in all (rows with a camera × the clock tick; when ``traj`` says who was seen), are not counted.
        settings: the turn thresholds of the movement labels (default :class:`.settings.ConflictSettings`).

    Returns:
        ``(users, not_entered)``: a frame of :data:`USER_COLUMNS`, one row per vehicle or cyclist counted and
        per pedestrian crossing, sorted by time.
    """
    settings = settings or ConflictSettings()
    rows: list[tuple[object, str, str, float, str, str, str]] = []
    not_entered = 0
    crosswalks = crosswalk_axes(zones)
    seen = seen_rows(traj)
    for k in range(traj.n_tracks):
        r = traj.rows(k)
        if r.stop - r.start < 2 or traj.t[r.stop - 1] - traj.t[r.start] < min_track_duration_s:
            continue
        if seen is not None and float(np.count_nonzero(seen[r])) * traj.dt < min_track_duration_s:
            continue  # seen for under the noise threshold in all: stray detections the tracker bridged
        track_id, cls = traj.track_ids[k], str(traj.track_class[k])
        category = int(traj.track_category[k])
        if category == PEDESTRIAN:
            xy = np.column_stack([traj.x[r], traj.y[r]])
            for c in track_crossings(xy, traj.t[r], crosswalks):
                movement = f"crosswalk:{c.crosswalk}:{c.direction or UNASSIGNED}"
                rows.append((track_id, cls, "pedestrian", c.t, "", movement, "crossing" if c.direction else ""))
            continue
        path = movements.path_of(k) if movements is not None else None
        route = track_movement(traj, k, zones)
        entered_from = route.approach
        t = _entry_time(traj, k, entered_from, zones)
        if t is None:
            not_entered += 1
            continue
        if path is not None:
            (approach, turn), by = _label_parts(path.label), "path"
        else:
            approach, turn = entered_from, _own_turn(traj, k, t, route, settings)
            by = "turn" if turn != UNASSIGNED else ""
        rows.append((track_id, cls, "vehicle" if category == VEHICLE else "cyclist", t, approach, turn, by))
    users = pd.DataFrame(rows, columns=list(USER_COLUMNS))
    return users.sort_values("t", kind="stable", ignore_index=True), not_entered


def _check_interval(interval_s: float) -> None:
    """Refuse an interval that is not a positive, finite number of seconds (an infinite one puts every road user
    at a NaN interval start)."""
    if not (math.isfinite(interval_s) and interval_s > 0):
        raise ValueError("the interval must be a positive number of seconds")


def interval_starts(span: tuple[float, float], interval_s: float) -> np.ndarray:
    """(M,) starts (s) of the intervals ``[k·I, (k+1)·I)`` that overlap ``span`` (seconds, end exclusive)."""
    start, end = span
    if not end > start:
        return np.zeros(0)
    first = np.floor(start / interval_s)
    last = np.ceil(end / interval_s)
    return np.arange(first, max(last, first + 1)) * interval_s


def count_table(users: pd.DataFrame, span: tuple[float, float], interval_s: float = DEFAULT_INTERVAL_S) -> pd.DataFrame:
    """The counts file's rows (:data:`COUNT_COLUMNS`) of ``users`` (:func:`road_users`) over ``span``
    (seconds, end exclusive) in intervals of ``interval_s`` seconds; road users outside ``span`` are left out."""
    _check_interval(interval_s)
    starts = interval_starts(span, interval_s)
    if not len(starts):
        return pd.DataFrame({c: pd.Series(dtype=float if c in ("interval_start", "interval_s") else object)
                             for c in COUNT_COLUMNS}).astype({"count": np.int64})  # fmt: skip
    observed = np.minimum(starts + interval_s, span[1]) - np.maximum(starts, span[0])
    inside = users[(users["t"] >= span[0]) & (users["t"] < span[1])]
    index = np.floor(inside["t"].to_numpy(dtype=np.float64) / interval_s) * interval_s
    tallied = (
        inside.assign(interval_start=index)
        .groupby(["interval_start", "approach", "movement", "class"], sort=False)
        .size()
    )
    series = inside[["approach", "movement", "class"]].drop_duplicates()
    series = series.assign(order=series["movement"].map(_movement_order)).sort_values(
        ["order", "approach", "movement", "class"]
    )
    grid = pd.MultiIndex.from_tuples(
        [(s, *key) for s in starts for key in series[["approach", "movement", "class"]].itertuples(index=False)],
        names=["interval_start", "approach", "movement", "class"],
    )
    counts = tallied.reindex(grid, fill_value=0) if len(grid) else tallied
    table = counts.rename("count").reset_index()
    table.insert(1, "interval_s", table["interval_start"].map(dict(zip(starts, observed, strict=True))))
    return table[list(COUNT_COLUMNS)].astype({"interval_start": float, "interval_s": float, "count": np.int64})


def _movement_order(movement: str) -> int:
    """Vehicles first (left, through, right, u-turn, unassigned), then the crosswalks."""
    return TURNS.index(movement) if movement in TURNS else len(TURNS)


def peak_hour(table: pd.DataFrame, interval_s: float) -> tuple[PeakHour | None, str | None]:
    """The peak hour of a counts ``table`` (:func:`count_table`) and None, or None and why there is none."""
    n = HOUR_S / interval_s
    if abs(n - round(n)) > 1e-9 or round(n) < 1:
        return None, f"An interval of {interval_s:g} s does not divide the hour: no peak hour."
    n = round(n)
    if table.empty:
        return None, "Nothing observed: no peak hour."
    motor = table[table["class"].map(lambda c: CLASS_CATEGORY.get(str(c)) == VEHICLE).astype(bool)]
    whole = table.drop_duplicates("interval_start").set_index("interval_start")["interval_s"]
    whole = whole[np.isclose(whole.to_numpy(dtype=np.float64), interval_s)]
    volume = motor.groupby("interval_start")["count"].sum().reindex(whole.index, fill_value=0)
    starts = volume.index.to_numpy(dtype=np.float64)
    best: PeakHour | None = None
    for i in range(len(starts) - n + 1):
        window = starts[i : i + n]
        if not np.allclose(np.diff(window), interval_s):
            continue  # not consecutive (cannot happen in one study's table, but a table may be filtered)
        v = volume.iloc[i : i + n]
        total = int(v.sum())
        if best is None or total > best.volume:
            peak = int(v.max())
            best = PeakHour(float(window[0]), float(window[0] + HOUR_S), total, peak,
                            total / (n * peak) if peak else float("nan"))  # fmt: skip
    if best is None:
        observed = float(table.drop_duplicates("interval_start")["interval_s"].sum()) / 60.0
        return None, (
            f"Only {observed:.1f} min observed ({len(whole)} whole {interval_s / 60:g}-min intervals), less than "
            "an hour: no peak hour."
        )
    return best, None


def count_study(
    traj: Trajectories,
    zones: Sequence[Zone],
    movements: SiteMovements | None = None,
    *,
    interval_s: float = DEFAULT_INTERVAL_S,
    span: tuple[float, float] | None = None,
    min_track_duration_s: float = 1.0,
    settings: ConflictSettings | None = None,
) -> Counts:
    """The counts of one study (module docstring).

    Args:
        traj: its trajectories. zones: the site's zones. movements: each track's movement path (None: all
            vehicles unassigned).
        interval_s: interval length, seconds (> 0).
        span: ``(start, end)`` observed, seconds on the study clock; default the trajectories' first time to
            their last plus one clock tick.
        min_track_duration_s: shorter tracks are not counted (s).
        settings: the turn thresholds of the movement labels.
    """
    _check_interval(interval_s)
    if span is None:
        span = (float(traj.t.min()), float(traj.t.max()) + traj.dt) if traj.n_rows else (0.0, 0.0)
    users, not_entered = road_users(
        traj, zones, movements, min_track_duration_s=min_track_duration_s, settings=settings
    )
    table = count_table(users, span, interval_s)
    notes: list[str] = []
    if not any(z.kind == "approach" for z in zones):
        notes.append(
            "The site has no approach zones: each vehicle is counted at the start of its track, and one whose "
            "track was broken is counted once per piece. Draw the approaches for counts at the stop line."
        )
    if not any(z.kind == "crosswalk" for z in zones):
        notes.append("The site has no crosswalk zones: no pedestrian crossings are counted.")
    peak, why = peak_hour(table, interval_s)
    if why:
        notes.append(why)
    return Counts(table, users, float(interval_s), span, peak, not_entered, tuple(notes))


def counts_for_file(table: pd.DataFrame, start: dt.datetime | None = None) -> pd.DataFrame:
    """``table`` as the counts file holds it: ``interval_start`` in seconds, or as ISO 8601 local time when the
    study has a ``start`` time (its clock's zero)."""
    if start is None:
        return table
    iso = [(start + dt.timedelta(seconds=float(s))).isoformat(timespec="seconds") for s in table["interval_start"]]
    return table.assign(interval_start=iso)


def write_counts(
    table: pd.DataFrame,
    target: str | PathLike[str] | IO[str],
    *,
    start: dt.datetime | None = None,
    spreadsheet_safe: bool = False,
) -> None:
    """Write the counts file (CSV, :data:`COUNT_COLUMNS`) of a :func:`count_table`; ``spreadsheet_safe`` for a
    file meant for a person (:mod:`core.spreadsheet`: a zone named ``=...`` opens as text)."""
    out = counts_for_file(table[list(COUNT_COLUMNS)], start)
    if spreadsheet_safe:
        out = safe_table(out)
    out.to_csv(target, index=False, float_format="%.3f")


def read_counts(source: str | PathLike[str] | IO[str]) -> pd.DataFrame:
    """A counts file back as a table (``interval_start`` as written: seconds or ISO text).

    Raises:
        ValueError: a column of :data:`COUNT_COLUMNS` is missing.
    """
    table = pd.read_csv(source, dtype={"approach": str, "movement": str, "class": str}, keep_default_na=False)
    missing = [c for c in COUNT_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"not a counts file: no column {', '.join(missing)}")
    return table[list(COUNT_COLUMNS)]


def counts_csv(table: pd.DataFrame, start: dt.datetime | None = None) -> str:
    """The spreadsheet-safe counts file as text (for a download)."""
    buffer = io.StringIO()
    write_counts(table, buffer, start=start, spreadsheet_safe=True)
    return buffer.getvalue()
