"""Where pedestrians cross the road: on a crosswalk, near one, or away from any; how long they waited at the kerb.

**The roadway.** A site file names its zones (``crosswalk``, ``roadway``, ``approach``, ``sidewalk``), but a site
rarely draws the whole carriageway: the harness's site (and most real ones) draw the approach lanes that enter the
intersection and the intersection box, not the lanes that leave it, and sidewalks only where the engineer counts.
So the roadway is built from what every site has — its crosswalks, which go kerb to kerb across a road — and is:

* the site's ``roadway``, ``approach`` and ``crosswalk`` zones, and
* each crosswalk's **carriageway**: the crosswalk's kerb-to-kerb extent carried along the road (perpendicular to
  its axis) from the intersection's centre (the mean of the crosswalk centres; a lone crosswalk reaches both ways)
  to :data:`ROAD_REACH_M` beyond the crosswalk,
* minus the ``sidewalk`` zones (a point on a drawn sidewalk is never on the road).

**A crossing** is a run of a pedestrian track's rows on the roadway (split where the track leaves it for more than
:data:`RUN_GAP_S`) that starts and ends off the road (the track has rows before and after it) and ends at least
:data:`MIN_CROSSING_M` from where it started. A run that the track begins or ends in (a track cut by the tracker or
the cameras' view) is not a crossing: its kerb is unknown. A pedestrian who steps into the road and back is not one
either (under :data:`MIN_CROSSING_M`), nor one who walks along the road by the kerb (a crossing has a row whose
eight neighbours :data:`MIN_DEPTH_M` around it are all on the road).

**Its kind**, from the median distance of the run's rows to each crosswalk's rectangle
(:class:`core.measures.crosswalks.CrosswalkAxis`: 0 inside the painted band):

* ``crosswalk``: the nearest crosswalk's median distance is at most :data:`CROSSWALK_MARGIN_M` (the corridor of
  :mod:`core.measures.crosswalks`, so the counts and the crossings agree); ``crosswalk`` names it and ``direction``
  is the compass direction of travel along its axis (``NB``/``SB``/``EB``/``WB``), as the counts give it;
* ``near``: within :data:`NEAR_M` of the band; ``crosswalk`` names the crosswalk, ``direction`` is the compass
  direction of the crossing's displacement (start to end);
* ``away``: farther (mid-block, or diagonally through the intersection); ``crosswalk`` is empty.

**Waiting at the kerb** (``wait_s``): the time the pedestrian stood nearly still (speed under
:data:`STILL_SPEED_MPS`) within :data:`WAIT_RADIUS_M` of where they last stood, in the stretch that ends at most
:data:`WAIT_LOOKBACK_S` before stepping out; 0 when they walked straight on. A person who stops for ``w`` seconds
and starts and stops with a human's acceleration (about 1 m/s², :mod:`simulation.pedestrians`) scores about
``w - 0.3`` s: the first and last few tenths of a second of the stop are slower than 0.5 m/s, not still.

**Speed** (m/s): the straight distance from the kerb point where the pedestrian stepped out to the one where they
stepped up, over the time on the road. **Vehicles** (``vehicles``): the motor vehicles and cyclists that, at the
moment of stepping out, are within :data:`VEHICLE_RADIUS_M` of that point, move at :data:`VEHICLE_MIN_SPEED_MPS` or
more and move toward it; ``gap_s``: the least of their distance over speed (s; NaN without any) — the information
a pedestrian had where there is no signal data.

Pure numpy: no Django.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from typing import IO, Final

import numpy as np
import pandas as pd

from core.measures._types import PEDESTRIAN, BoolArray, FloatArray, IntArray
from core.measures.crosswalks import CORRIDOR_MARGIN_M, CrosswalkAxis, crosswalk_axes
from core.measures.trajectories import Trajectories
from core.measures.zones import Zone, compass, points_in_polygon

#: How far (m) a crosswalk's carriageway reaches beyond the crosswalk, away from the intersection.
ROAD_REACH_M: Final[float] = 40.0
#: A run on the road is split where the track is off it for longer than this (s).
RUN_GAP_S: Final[float] = 1.0
#: A crossing ends at least this far (m) from where it started.
MIN_CROSSING_M: Final[float] = 4.0
#: A crossing reaches this far (m) from the road's edge somewhere (walking along the gutter is not crossing).
MIN_DEPTH_M: Final[float] = 1.5
#: A crossing whose rows lie (median) within this distance (m) of a crosswalk's band is on it.
CROSSWALK_MARGIN_M: Final[float] = CORRIDOR_MARGIN_M
#: ... within this distance (m), near it; farther, away from every crosswalk.
NEAR_M: Final[float] = 3.0
#: A pedestrian slower than this (m/s) is standing.
STILL_SPEED_MPS: Final[float] = 0.5
#: A standing pedestrian's position stays within this radius (m) of where they stood (a track's jitter).
WAIT_RADIUS_M: Final[float] = 0.75
#: The wait must end at most this long (s) before stepping out (the walk from the waiting spot to the kerb).
WAIT_LOOKBACK_S: Final[float] = 6.0
#: Vehicles within this distance (m) of the stepping-out point count as present.
VEHICLE_RADIUS_M: Final[float] = 30.0
#: ... when they move at least this fast (m/s) toward it.
VEHICLE_MIN_SPEED_MPS: Final[float] = 1.0

KINDS: Final[tuple[str, ...]] = ("crosswalk", "near", "away")


@dataclass(frozen=True)
class Roadway:
    """The road surface of a site (module docstring): ``pieces`` (each (M, 2) plan metres, M >= 3) minus the
    ``sidewalks`` polygons; ``crosswalks`` the site's crosswalks; ``centre`` (2,) the intersection's centre."""

    pieces: tuple[FloatArray, ...]
    sidewalks: tuple[FloatArray, ...]
    crosswalks: tuple[CrosswalkAxis, ...]
    centre: FloatArray

    def contains(self, points: FloatArray) -> BoolArray:
        """(N,) whether each of ``points`` (N, 2) plan metres lies on the road."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        inside = np.zeros(len(pts), dtype=bool)
        for poly in self.pieces:
            inside |= points_in_polygon(pts, poly)
        for poly in self.sidewalks:
            inside &= ~points_in_polygon(pts, poly)
        return inside


def _normal(axis: FloatArray) -> FloatArray:
    return np.array([-axis[1], axis[0]])


def carriageway(cw: CrosswalkAxis, centre: FloatArray | None, reach_m: float = ROAD_REACH_M) -> FloatArray:
    """(4, 2) the crosswalk's carriageway (module docstring): its kerb-to-kerb extent from ``centre`` (None: a lone
    crosswalk, ``reach_m`` both ways) to ``reach_m`` beyond its band, plan metres."""
    n = _normal(cw.axis)
    far = cw.half_width_m + reach_m
    if centre is None:
        lo, hi = -far, far
    else:
        to_centre = float((np.asarray(centre) - cw.centre) @ n)
        # From the intersection's centre out past the crosswalk, on the side away from the centre.
        lo, hi = (min(to_centre, -cw.half_width_m), far) if to_centre < 0 else (-far, max(to_centre, cw.half_width_m))
    a = cw.axis * cw.half_length_m
    return np.array([cw.centre - a + lo * n, cw.centre + a + lo * n, cw.centre + a + hi * n, cw.centre - a + hi * n])


def roadway_of(zones: Sequence[Zone], reach_m: float = ROAD_REACH_M) -> Roadway:
    """The :class:`Roadway` of a site's zones (module docstring); a site without crosswalks, roadway or approach
    zones has an empty road (no crossings)."""
    crosswalks = crosswalk_axes(zones)
    pieces = [np.asarray(z.polygon, dtype=np.float64) for z in zones if z.kind in ("roadway", "approach", "crosswalk")]
    centre = np.mean([c.centre for c in crosswalks], axis=0) if len(crosswalks) >= 2 else None
    pieces += [carriageway(c, centre, reach_m) for c in crosswalks]
    if centre is None:
        centre = crosswalks[0].centre if crosswalks else np.zeros(2)
    sidewalks = tuple(np.asarray(z.polygon, dtype=np.float64) for z in zones if z.kind == "sidewalk")
    return Roadway(tuple(pieces), sidewalks, crosswalks, np.asarray(centre, dtype=np.float64))


def band_distance(points: FloatArray, cw: CrosswalkAxis) -> FloatArray:
    """(N,) distance (m) of ``points`` (N, 2) to the crosswalk's rectangle, 0 inside."""
    rel = np.asarray(points, dtype=np.float64).reshape(-1, 2) - cw.centre
    s = np.abs(rel @ cw.axis) - cw.half_length_m
    w = np.abs(rel @ _normal(cw.axis)) - cw.half_width_m
    out: FloatArray = np.hypot(np.maximum(s, 0.0), np.maximum(w, 0.0))
    return out


@dataclass(frozen=True)
class Crossing:
    """One pedestrian crossing of the roadway (module docstring).

    Attributes:
        t_start, t_end: seconds on the study clock of the first and last row on the road.
        kind: ``crosswalk``, ``near`` or ``away``.
        crosswalk: the crosswalk's name (``crosswalk`` and ``near``), else ``""``.
        direction: ``NB``/``SB``/``EB``/``WB``.
        wait_s: seconds standing at the kerb before stepping out (0: walked straight on).
        speed: m/s over the road (straight distance over time).
        start, end: (2,) plan metres where the pedestrian stepped out and where they left the road.
        crosswalk_m: median distance (m) of the run to the nearest crosswalk's band (inf without crosswalks).
    """

    t_start: float
    t_end: float
    kind: str
    crosswalk: str
    direction: str
    wait_s: float
    speed: float
    start: FloatArray
    end: FloatArray
    crosswalk_m: float


def _runs(on: BoolArray, t: FloatArray) -> list[IntArray]:
    idx = np.flatnonzero(on)
    if not len(idx):
        return []
    cut = np.flatnonzero(np.diff(t[idx]) > RUN_GAP_S) + 1
    return list(np.split(idx, cut))


def kerb_wait(xy: FloatArray, t: FloatArray, speed: FloatArray, entry: int) -> float:
    """Seconds the pedestrian stood at the kerb before row ``entry`` (the first row on the road) of their track
    (``xy`` (N, 2) m, ``t`` (N,) s, ``speed`` (N,) m/s): module docstring. Each still row counts for the time to
    the next row."""
    if entry <= 0:
        return 0.0
    t_go = t[entry]
    before = np.flatnonzero((speed[:entry] < STILL_SPEED_MPS) & (t[:entry] >= t_go - WAIT_LOOKBACK_S))
    if not len(before):
        return 0.0
    anchor = int(before[-1])
    near = np.hypot(*(xy[: anchor + 1] - xy[anchor]).T) <= WAIT_RADIUS_M
    far = np.flatnonzero(~near)
    first = int(far[-1]) + 1 if len(far) else 0
    rows = np.arange(first, anchor + 1)
    still = rows[speed[rows] < STILL_SPEED_MPS]
    step = t[still + 1] - t[still]  # anchor < entry, so every still row has a next row
    return float(step.sum())


def _classify(
    pts: FloatArray, crosswalks: Sequence[CrosswalkAxis], start: FloatArray, end: FloatArray
) -> tuple[str, str, str, float]:
    """``(kind, crosswalk, direction, median distance)`` of a run's rows ``pts`` (N, 2)."""
    heading = float(np.degrees(np.arctan2(*(end - start)[::-1])))
    if not crosswalks:
        return "away", "", compass(heading), float("inf")
    dist = [float(np.median(band_distance(pts, c))) for c in crosswalks]
    best = int(np.argmin(dist))
    cw, d = crosswalks[best], dist[best]
    if d <= CROSSWALK_MARGIN_M:
        along = float((end - start) @ cw.axis)
        sign = 1.0 if along >= 0 else -1.0
        return "crosswalk", cw.name, compass(float(np.degrees(np.arctan2(sign * cw.axis[1], sign * cw.axis[0])))), d
    if d <= NEAR_M:
        return "near", cw.name, compass(heading), d
    return "away", "", compass(heading), d


_AROUND = MIN_DEPTH_M * np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])


def _reaches_depth(pts: FloatArray, roadway: Roadway) -> bool:
    """Whether one of ``pts`` (N, 2) has all eight points :data:`MIN_DEPTH_M` around it on the road."""
    around = (pts[:, None, :] + _AROUND[None, :, :]).reshape(-1, 2)
    return bool(roadway.contains(around).reshape(len(pts), 8).all(axis=1).any())


def track_road_crossings(xy: FloatArray, t: FloatArray, speed: FloatArray, roadway: Roadway) -> list[Crossing]:
    """The crossings of one pedestrian track: ``xy`` (N, 2) plan metres, ``t`` (N,) seconds in time order,
    ``speed`` (N,) m/s. In time order."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(t, dtype=np.float64)
    speed = np.asarray(speed, dtype=np.float64)
    out: list[Crossing] = []
    for run in _runs(roadway.contains(xy), t):
        a, b = int(run[0]), int(run[-1])
        if a == 0 or b == len(t) - 1:
            continue  # the track begins or ends on the road: no kerb on that side
        start, end = xy[a], xy[b]
        length = float(np.hypot(*(end - start)))
        if length < MIN_CROSSING_M or not _reaches_depth(xy[run], roadway):
            continue
        kind, name, direction, d = _classify(xy[run], roadway.crosswalks, start, end)
        duration = float(t[b] - t[a])
        out.append(
            Crossing(
                float(t[a]),
                float(t[b]),
                kind,
                name,
                direction,
                kerb_wait(xy, t, speed, a),
                length / duration if duration > 0 else float("nan"),
                start.copy(),
                end.copy(),
                d,
            )
        )
    return out


#: The crossings file's columns (../shared/design.md), then the optional ones that other readers ignore.
CROSSING_COLUMNS: Final[tuple[str, ...]] = (
    "track_id",
    "t_start",
    "t_end",
    "kind",
    "crosswalk",
    "direction",
    "wait_s",
    "speed",
    "x_start",
    "y_start",
    "x_end",
    "y_end",
)
OPTIONAL_COLUMNS: Final[tuple[str, ...]] = ("crosswalk_m", "vehicles", "gap_s")
ALL_COLUMNS: Final[tuple[str, ...]] = CROSSING_COLUMNS + OPTIONAL_COLUMNS


def _vehicles_at(
    traj: Trajectories, order: IntArray, t_sorted: FloatArray, t: float, point: FloatArray
) -> tuple[int, float]:
    """Vehicles present (module docstring) at time ``t`` s near ``point`` (2,) m: ``(count, least gap s)``."""
    lo, hi = np.searchsorted(t_sorted, [t - traj.dt / 2, t + traj.dt / 2], side="left")
    rows = order[lo:hi]
    if not len(rows):
        return 0, float("nan")
    rel = point - np.column_stack([traj.x[rows], traj.y[rows]])
    dist = np.hypot(rel[:, 0], rel[:, 1])
    toward = rel[:, 0] * traj.vx[rows] + rel[:, 1] * traj.vy[rows] > 0
    ok = (dist <= VEHICLE_RADIUS_M) & (traj.speed[rows] >= VEHICLE_MIN_SPEED_MPS) & toward
    if not np.any(ok):
        return 0, float("nan")
    return int(np.count_nonzero(ok)), float(np.min(dist[ok] / traj.speed[rows][ok]))


def empty_crossings() -> pd.DataFrame:
    """A crossings table with no rows (:data:`ALL_COLUMNS`)."""
    return crossings_frame([], [])


def crossings_frame(track_ids: Sequence[object], crossings: Sequence[Crossing]) -> pd.DataFrame:
    """The crossings table (:data:`ALL_COLUMNS`, ``vehicles`` 0 and ``gap_s`` NaN) of ``crossings`` made by
    ``track_ids`` (one id per crossing)."""
    table = pd.DataFrame(
        {
            "track_id": pd.Series(list(track_ids), dtype=object),
            "t_start": pd.Series([c.t_start for c in crossings], dtype=float),
            "t_end": pd.Series([c.t_end for c in crossings], dtype=float),
            "kind": pd.Series([c.kind for c in crossings], dtype=object),
            "crosswalk": pd.Series([c.crosswalk for c in crossings], dtype=object),
            "direction": pd.Series([c.direction for c in crossings], dtype=object),
            "wait_s": pd.Series([c.wait_s for c in crossings], dtype=float),
            "speed": pd.Series([c.speed for c in crossings], dtype=float),
            "x_start": pd.Series([c.start[0] for c in crossings], dtype=float),
            "y_start": pd.Series([c.start[1] for c in crossings], dtype=float),
            "x_end": pd.Series([c.end[0] for c in crossings], dtype=float),
            "y_end": pd.Series([c.end[1] for c in crossings], dtype=float),
            "crosswalk_m": pd.Series([c.crosswalk_m for c in crossings], dtype=float),
            "vehicles": pd.Series(np.zeros(len(crossings), dtype=np.int64)),
            "gap_s": pd.Series(np.full(len(crossings), np.nan)),
        }
    )
    return table


def study_crossings(traj: Trajectories, zones: Sequence[Zone], *, min_track_duration_s: float = 1.0) -> pd.DataFrame:
    """Every pedestrian crossing of the study's ``traj`` on the road of ``zones`` (:func:`roadway_of`), with the
    vehicles present at each stepping out: a table of :data:`ALL_COLUMNS`, sorted by ``t_start``.

    Tracks shorter than ``min_track_duration_s`` (s, first to last row) are left out, as the counts leave them.
    """
    roadway = roadway_of(zones)
    ids: list[object] = []
    found: list[Crossing] = []
    for k in range(traj.n_tracks):
        if int(traj.track_category[k]) != PEDESTRIAN:
            continue
        r = traj.rows(k)
        if r.stop - r.start < 3 or traj.t[r.stop - 1] - traj.t[r.start] < min_track_duration_s:
            continue
        xy = np.column_stack([traj.x[r], traj.y[r]])
        for c in track_road_crossings(xy, traj.t[r], traj.speed[r], roadway):
            ids.append(traj.track_ids[k])
            found.append(c)
    table = crossings_frame(ids, found)
    if len(table):
        others = np.flatnonzero(traj.category != PEDESTRIAN)
        order = others[np.argsort(traj.t[others], kind="stable")]
        t_sorted = traj.t[order]
        present = [_vehicles_at(traj, order, t_sorted, c.t_start, c.start) for c in found]
        table["vehicles"] = np.array([p[0] for p in present], dtype=np.int64)
        table["gap_s"] = np.array([p[1] for p in present], dtype=np.float64)
    return table.sort_values(["t_start", "track_id"], kind="stable", ignore_index=True) if len(table) else table


def write_crossings(
    table: pd.DataFrame, target: str | PathLike[str] | IO[str], *, spreadsheet_safe: bool = False
) -> None:
    """Write the crossings file (CSV, :data:`ALL_COLUMNS`); ``spreadsheet_safe`` for a file meant for a person
    (:mod:`core.spreadsheet`: a crosswalk named ``=...`` opens as text)."""
    from core.spreadsheet import spreadsheet_safe as safe_table

    out = table[list(ALL_COLUMNS)]
    if spreadsheet_safe:
        out = safe_table(out)
    out.to_csv(target, index=False, float_format="%.3f")


def read_crossings(source: str | PathLike[str] | IO[str]) -> pd.DataFrame:
    """A crossings file back as a table; the optional columns default to 0 / NaN.

    Raises:
        ValueError: a column of :data:`CROSSING_COLUMNS` is missing.
    """
    table = pd.read_csv(
        source, dtype={"kind": str, "crosswalk": str, "direction": str}, keep_default_na=False, na_values=[""]
    )
    missing = [c for c in CROSSING_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"not a crossings file: no column {', '.join(missing)}")
    for column in ("kind", "crosswalk", "direction"):
        table[column] = table[column].fillna("").astype(str)
    if "crosswalk_m" not in table:
        table["crosswalk_m"] = np.nan
    if "vehicles" not in table:
        table["vehicles"] = 0
    if "gap_s" not in table:
        table["gap_s"] = np.nan
    return table[list(ALL_COLUMNS)]
