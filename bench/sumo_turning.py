"""Turning TTC against SUMO's SSM device: the harness's scripted turning scenes replayed into SUMO.

Issue 14 asks for a turning TTC "within 0.3 s of a prediction along the turning path". SUMO's SSM device
(``device.ssm``) is such a prediction: it extrapolates each vehicle along its *route* (its lanes and the
junction's internal lanes) at its current speed. This bench

1. takes the scripted scenes of :mod:`simulation.scripted` with vehicle–vehicle turning pairs
   (``left_turn_conflict``, ``left_behind_opposing``, ``kerb_turners``) and two made here from the same lane
   paths (:data:`EXTRA_SCENES`: a right-turner merging ahead of a through car, a left-turner crossing the
   near-side through lane), and their TRUE trajectories (:func:`simulation.generate.truth_frame`, 15 Hz);
2. writes a SUMO network of the site (:func:`write_network`: the four 2-lane approaches of
   :mod:`simulation.layout`, 3.5 m lanes, the junction's border at the stop lines ±14.5 m, and every turn's
   internal lane given the layout's own turn path, transition curves included, as its ``shape``), builds it
   with ``netconvert``, and replays the true trajectories into ``sumo`` through TraCI
   (``vehicle.moveToXY(..., keepRoute=1)`` every 0.05 s, each vehicle on the route of the movement it
   drives, its vType sized to its class, :data:`core.classes.DIMENSIONS`), all vehicles carrying the SSM
   device with TTC and PET;
3. computes our TTC on the same true trajectories three ways: the straight line (the default,
   ``prediction="constant_velocity"``), ``prediction="movement"`` along movements learned from the scene's
   own tracks, along movements learned from a random scene's true traffic (a site's movements), and along
   the layout's true lane paths (:func:`simulation.counts_eval.true_movements`: the exact "along the true
   route at current speed" prediction);
4. prints one row per vehicle pair (markdown), with each of our TTCs' conflict type.

Needs ``pip install -r requirements-sumo.txt`` (eclipse-sumo, traci, sumolib 1.28.0); run from the
repository root::

    python bench/sumo_turning.py [--out DIR] [--site-seconds 300]

Units: metres, seconds, m/s, degrees unless said otherwise. See docs/sumo-turning.md.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path as FilePath

import numpy as np
import numpy.typing as npt
import pandas as pd

sys.path.insert(0, str(FilePath(__file__).resolve().parents[1]))

from core.classes import CLASS_INDEX, DIMENSIONS
from core.measures import (
    ConflictSettings,
    MovementPath,
    SiteMovements,
    Trajectories,
    Zone,
    assign_movements,
    find_conflicts,
    learn_movements,
    trajectories_from_frame,
    zones_from_site,
)
from simulation.agents import Population, simulate
from simulation.counts_eval import true_movements
from simulation.generate import truth_frame
from simulation.layout import ENTRY, LANE_W, STOP_LINE, Path, default_layout, vehicle_path
from simulation.scripted import SB, SCENES, WB, _const, _driving, _population

FloatArray = npt.NDArray[np.float64]

#: SUMO's step (s). The truth's 1/15 s is no whole number of milliseconds (SUMO's clock); 0.05 s is, and the
#: true positions between two 15-Hz samples are interpolated linearly (chord error < 1 cm on an 8.75 m radius).
STEP_S = 0.05
#: SSM thresholds (s): far above the conflict threshold, so that SUMO logs every encounter's minimum TTC and PET.
SSM_THRESHOLD_TTC_S = 10.0
SSM_THRESHOLD_PET_S = 10.0
#: Incoming edge of each approach (0 from the west, then counter-clockwise) and outgoing edge of each direction
#: of travel (0 east, 1 north, 2 west, 3 south).
IN_EDGES = ("WC", "SC", "EC", "NC")
OUT_EDGES = ("CE", "CN", "CW", "CS")
_NODES = {"W": (-ENTRY, 0.0), "E": (ENTRY, 0.0), "S": (0.0, -ENTRY), "N": (0.0, ENTRY)}
_EDGES = ("WC", "CE", "EC", "CW", "SC", "CN", "NC", "CS")
#: The movements of the layout: (turn name, layout lane, change of direction index).
MOVES = (("straight", 0, 0), ("straight", 1, 0), ("left", 0, 1), ("right", 1, 3))


def sumo_binary(name: str) -> str:
    """The path of SUMO's ``name`` program (``sumo``, ``netconvert``): on ``PATH``, else in the ``eclipse-sumo``
    package's ``bin`` (a venv's Python run without activating the venv has its ``bin`` off ``PATH``)."""
    found = shutil.which(name)
    if found:
        return found
    import sumo  # the eclipse-sumo wheel: requirements-sumo.txt

    return str(FilePath(sumo.SUMO_HOME) / "bin" / name)


def _sumo_lane(layout_lane: int) -> int:
    """SUMO numbers lanes from the kerb (0); the layout from the centre line (0 inner, 1 kerb)."""
    return 1 - layout_lane


def junction_shape(path: Path) -> FloatArray:
    """(K, 2) the part of ``path`` inside the junction (``max(|x|, |y|) <= STOP_LINE``), from the stop line to
    where it leaves the junction, every 0.25 m (its own samples): the ``shape`` of the turn's internal lane."""
    inside = np.max(np.abs(path.points), axis=1) <= STOP_LINE + 1e-9
    idx = np.flatnonzero(inside & (path.s >= path.stop_s - 1e-9))
    last, nxt = idx[-1], min(idx[-1] + 1, len(path.s) - 1)
    # Where the path crosses the junction's border between its last sample inside and the next.
    fa = np.max(np.abs(path.points[last])) - STOP_LINE
    fb = np.max(np.abs(path.points[nxt])) - STOP_LINE
    frac = fa / (fa - fb) if fb != fa else 0.0
    s_out = path.s[last] + frac * (path.s[nxt] - path.s[last])
    mid = path.s[(path.s > path.stop_s + 0.1) & (path.s < s_out - 0.1)]
    return path.at(np.concatenate([[path.stop_s], mid, [s_out]]))[0]


def write_network(folder: FilePath) -> FilePath:
    """Write the site's plain XML (nodes, edges, connections) into ``folder`` and build ``site.net.xml``.

    The junction is a priority junction (east-west the major road): the SSM device takes crossing and merging
    foes from the junction's foe matrix, which an unregulated junction lacks. Its shape is the square of the
    stop lines, so the approach lanes end where the layout's do and each turn's internal lane can be given the
    layout's own turn path (a through lane is straight anyway)."""
    b = STOP_LINE
    nodes = [f'<node id="C" x="0" y="0" type="priority" shape="{-b},{-b} {b},{-b} {b},{b} {-b},{b}"/>']
    nodes += [f'<node id="{n}" x="{x}" y="{y}" type="priority"/>' for n, (x, y) in _NODES.items()]
    edges = []
    for e in _EDGES:
        a, z = (e[0], e[1])
        priority = 2 if "W" in e or "E" in e else 1
        edges.append(
            f'<edge id="{e}" from="{a}" to="{z}" numLanes="2" width="{LANE_W}" speed="13.89" priority="{priority}"/>'
        )
    connections = []
    for k in range(4):
        for turn, lane, dk in MOVES:
            attrs = f'from="{IN_EDGES[k]}" to="{OUT_EDGES[(k + dk) % 4]}" fromLane="{_sumo_lane(lane)}" '
            attrs += f'toLane="{_sumo_lane(lane)}"'
            if turn != "straight":
                shape = " ".join(f"{x:.3f},{y:.3f}" for x, y in junction_shape(vehicle_path(k, lane, turn)))
                attrs += f' shape="{shape}"'
            connections.append(f"<connection {attrs}/>")
    files = {
        "site.nod.xml": ("nodes", nodes),
        "site.edg.xml": ("edges", edges),
        "site.con.xml": ("connections", connections),
    }
    for name, (root, lines) in files.items():
        (folder / name).write_text(f"<{root}>\n  " + "\n  ".join(lines) + f"\n</{root}>\n")
    net = folder / "site.net.xml"
    subprocess.run(
        [sumo_binary("netconvert"), "-n", str(folder / "site.nod.xml"), "-e", str(folder / "site.edg.xml"),
         "-x", str(folder / "site.con.xml"), "-o", str(net), "--no-turnarounds",
         "--offset.disable-normalization", "true", "--no-warnings"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return net


@dataclass(frozen=True)
class Route:
    """A true vehicle's SUMO route: its approach (0-3), turn name and the two edges."""

    approach: int
    turn: str
    edges: tuple[str, str]


def route_of(heading_deg: FloatArray) -> Route:
    """The route of a vehicle whose true headings (degrees, 0 east, CCW) are ``heading_deg``: the approach from
    the first heading, the turn from the net change of the unwrapped heading."""
    h = np.unwrap(np.radians(heading_deg))
    approach = round(h[0] / (np.pi / 2)) % 4
    change = np.degrees(h[-1] - h[0])
    turn, dk = ("left", 1) if change > 45 else ("right", 3) if change < -45 else ("straight", 0)
    return Route(approach, turn, (IN_EDGES[approach], OUT_EDGES[(approach + dk) % 4]))


#: SUMO's SSM encounter types (MSDevice_SSM.h), the ones these scenes produce.
ENCOUNTER_TYPES = {
    "2": "following (follower)", "3": "following (leader)", "6": "merging (leader)", "7": "merging (follower)",
    "10": "crossing (leader)", "11": "crossing (follower)", "12": "crossing, ego in the conflict area",
    "13": "crossing, foe in the conflict area", "17": "crossing, both left", "111": "collision",
}  # fmt: skip


@dataclass(frozen=True)
class SumoPair:
    """SUMO's SSM figures for one pair: min TTC (s), its time (s) and encounter type code (:data:`ENCOUNTER_TYPES`),
    PET (s), and the TTC curve (``t`` s, ``ttc`` s, NaN where SUMO computed none); inf / nan where none."""

    min_ttc: float
    t_min_ttc: float
    ttc_type: str
    pet: float
    t: FloatArray
    ttc: FloatArray


NO_SUMO = SumoPair(float("inf"), float("nan"), "NA", float("inf"), np.zeros(0), np.zeros(0))


def lane_path(centres: FloatArray, route: Route) -> Path:
    """The layout lane path (:func:`simulation.layout.vehicle_path`) of ``route`` whose line the true centres
    (N, 2) follow: a through route has two lanes, a turn one."""
    lanes = (0, 1) if route.turn == "straight" else (0,) if route.turn == "left" else (1,)
    paths = [vehicle_path(route.approach, lane, route.turn) for lane in lanes]
    error = [float(np.max(np.min(np.hypot(*(centres[:, None] - p.points[None]).transpose(2, 0, 1)), axis=1)))
             for p in paths]  # fmt: skip
    return paths[int(np.argmin(error))]


def arc_length(path: Path, points: FloatArray) -> FloatArray:
    """(N,) arc length (m) of the closest point of ``path`` (a polyline) to each of ``points`` (N, 2)."""
    keep = np.concatenate([[True], np.hypot(*np.diff(path.points, axis=0).T) > 1e-9])
    line = MovementPath("lane", "lane", path.points[keep], LANE_W, 0)
    return line.project(points)[0]


@dataclass(frozen=True)
class Replay:
    """One true vehicle as SUMO is given it: times (s), front-bumper points (N, 2) on its lane path and their
    headings (N,, degrees), its speed (N,, m/s), route and class."""

    t: FloatArray
    front: FloatArray
    heading_deg: FloatArray
    speed: FloatArray
    route: Route
    cls: str


def replay_of(track: pd.DataFrame) -> Replay:
    """A true track (Trajectories-file rows, one vehicle) as SUMO's ``STEP_S`` grid of front-bumper positions.

    SUMO's vehicle is a front point on its lane with the body trailing along the lane, and its speed is the
    distance moved along the lane per step. The truth's centre is on its lane path with the body tangent to it,
    so its rigid front bumper lies up to 0.3 m outside a curve (L²/(8 r) for a 4.5 m car on 8.75 m) and, mapped
    onto the lane, moves unevenly. So SUMO is given the point of the path half a length ahead of the centre:
    the same progress along the route, the speed exactly the truth's."""
    route = route_of(track["heading_deg"].to_numpy())
    centres = track[["x", "y"]].to_numpy(np.float64)
    path = lane_path(centres, route)
    tt = track["t"].to_numpy()
    s_centre = arc_length(path, centres)
    t = np.arange(np.ceil(tt[0] / STEP_S - 1e-6), np.floor(tt[-1] / STEP_S + 1e-6) + 1) * STEP_S
    length = float(DIMENSIONS[CLASS_INDEX[str(track["class"].iloc[0])]][0])
    s_front = np.interp(t, tt, s_centre) + length / 2
    # The route ends with the path: the last half length of the truth has its front beyond SUMO's network.
    t, s_front = t[s_front <= path.length], s_front[s_front <= path.length]
    front, heading = path.at(s_front)
    speed = np.interp(t, tt, track["speed"].to_numpy())
    return Replay(t, front, np.degrees(heading), speed, route, str(track["class"].iloc[0]))


def _start_sumo(net: FilePath, out: FilePath) -> None:
    """Start ``sumo`` under TraCI with the SSM device (TTC and PET, every vehicle) writing ``out``."""
    import traci  # optional dependency: requirements-sumo.txt

    traci.start(
        [sumo_binary("sumo"), "-n", str(net), "--step-length", str(STEP_S), "--begin", "0", "--no-step-log", "true",
         "--collision.action", "none", "--time-to-teleport", "-1", "--no-warnings", "true",
         "--device.ssm.probability", "1", "--device.ssm.measures", "TTC PET",
         "--device.ssm.thresholds", f"{SSM_THRESHOLD_TTC_S} {SSM_THRESHOLD_PET_S}",
         "--device.ssm.range", "50", "--device.ssm.extratime", "5", "--device.ssm.trajectories", "true",
         "--device.ssm.file", str(out)],
    )  # fmt: skip


def _add_types_and_routes(replays: dict[int, Replay]) -> None:
    """One vType per class, sized as :data:`core.classes.DIMENSIONS` (m), and one route per vehicle."""
    import traci

    for cls in {r.cls for r in replays.values()}:
        length, width = DIMENSIONS[CLASS_INDEX[cls]]
        traci.vehicletype.copy("DEFAULT_VEHTYPE", f"t_{cls}")
        traci.vehicletype.setLength(f"t_{cls}", float(length))
        traci.vehicletype.setWidth(f"t_{cls}", float(width))
        # SUMO's following gap is bumper to bumper less minGap; the footprints of our TTC have no margin.
        traci.vehicletype.setMinGap(f"t_{cls}", 0.0)
    for k, r in replays.items():
        traci.route.add(f"r{k}", list(r.route.edges))


def _place(replays: dict[int, Replay], added: set[int], t: float) -> None:
    """Insert, move (``moveToXY``) or remove each vehicle for the step that ends at ``t`` (s)."""
    import traci

    for k, r in replays.items():
        vid, i = f"v{k}", round((t - r.t[0]) / STEP_S)
        if i < 0:
            continue
        if i >= len(r.t):
            if k in added:
                traci.vehicle.remove(vid)
                added.discard(k)
            continue
        if k not in added:
            traci.vehicle.add(vid, f"r{k}", typeID=f"t_{r.cls}", depart="now", departSpeed=f"{r.speed[i]:.3f}")
            added.add(k)
        # Navigational degrees (0 north, clockwise); keepRoute=1: mapped onto its own route only.
        x, y = (float(c) for c in r.front[i])
        traci.vehicle.moveToXY(vid, "", -1, x, y, 90.0 - float(r.heading_deg[i]), keepRoute=1)


def run_sumo(truth: pd.DataFrame, net: FilePath, folder: FilePath) -> tuple[dict[tuple[int, int], SumoPair], float]:
    """Replay ``truth`` (the Trajectories-file columns) into SUMO with the SSM device on every vehicle.

    Returns the SSM's figures per pair of track ids (smaller id first; the minimum over both vehicles' logs)
    and the largest difference (m/s) between SUMO's vehicle speeds and the truth's (a check of the replay)."""
    import traci

    out = folder / "ssm.xml"
    _start_sumo(net, out)
    replays = {int(k): replay_of(g.sort_values("t")) for k, g in truth.groupby("track_id")}
    _add_types_and_routes(replays)
    worst_dv, added = 0.0, set[int]()
    for n in range(1, round(float(truth["t"].max()) / STEP_S) + 2):
        t = n * STEP_S
        _place(replays, added, t)
        traci.simulationStep()
        for k in added:
            i = round((t - replays[k].t[0]) / STEP_S)
            if i > 0:  # a vehicle's first step has no previous position to take a speed from
                worst_dv = max(worst_dv, abs(traci.vehicle.getSpeed(f"v{k}") - float(replays[k].speed[i])))
    traci.close()
    return parse_ssm(out), worst_dv


def parse_ssm(path: FilePath) -> dict[tuple[int, int], SumoPair]:
    """The SSM output's minimum TTC, PET and TTC curve per vehicle pair (track ids from ``v<id>``): of the two
    logs of a pair (each vehicle's device logs the other), the one with the smaller minimum TTC."""
    best: dict[tuple[int, int], SumoPair] = {}
    for c in ET.parse(path).getroot().iter("conflict"):
        a, b = int(c.get("ego", "v-1")[1:]), int(c.get("foe", "v-1")[1:])
        key = (min(a, b), max(a, b))
        m, p = c.find("minTTC"), c.find("PET")
        span, ttc_span = c.find("timeSpan"), c.find("TTCSpan")
        t = np.array([float(v) for v in (span.get("values", "") if span is not None else "").split()])
        ttc = np.array(
            [_number(v, float("nan")) for v in (ttc_span.get("values", "") if ttc_span is not None else "").split()]
        )
        pair = SumoPair(
            _number(m.get("value") if m is not None else None),
            _number(m.get("time") if m is not None else None, float("nan")),
            (m.get("type") if m is not None else None) or "NA",
            _number(p.get("value") if p is not None else None),
            t,
            ttc if len(ttc) == len(t) else np.full(len(t), np.nan),
        )
        old = best.get(key)
        if old is None or pair.min_ttc < old.min_ttc:
            best[key] = replace(pair, pet=min(pair.pet, old.pet)) if old else pair
        else:
            best[key] = replace(old, pet=min(pair.pet, old.pet))
    return best


def _number(text: str | None, missing: float = float("inf")) -> float:
    return missing if text in (None, "NA", "") else float(text)


@dataclass(frozen=True)
class OurPair:
    """Our figures for one pair: min TTC (s) and its time, PET (s), conflict type (``""``: no flag even at 3 s),
    each road user's movement path name, and the TTC curve (``t`` s, ``ttc`` s, NaN where not valid)."""

    min_ttc: float
    t_min_ttc: float
    pet: float
    conflict_type: str
    paths: tuple[str, str]
    t: FloatArray
    ttc: FloatArray


def our_pairs(
    traj: Trajectories, zones: tuple[Zone, ...], prediction: str, movements: SiteMovements | None
) -> dict[tuple[int, int], OurPair]:
    """:func:`core.measures.find_conflicts` on the true trajectories: each candidate pair's min TTC, PET and TTC
    curve, typed with the conflict threshold raised to the 3 s candidate limit (so every candidate gets a type)."""
    table = find_conflicts(traj, settings=ConflictSettings(prediction=prediction), zones=zones, movements=movements)
    typed = table.reclassify(ttc_conflict_s=3.0).flags
    out: dict[tuple[int, int], OurPair] = {}
    for ind in table.indicators:
        # The harness's track ids are integers; the file's id column is typed as any object.
        a, b = int(str(ind.first.track_id)), int(str(ind.second.track_id))
        key = (min(a, b), max(a, b))
        if key in out and out[key].min_ttc <= ind.min_ttc:
            continue
        rows = typed[typed["first_id"].astype(int).isin(key) & typed["second_id"].astype(int).isin(key)]
        kind = str(rows.sort_values("ttc")["conflict_type"].iloc[0]) if len(rows) else ""
        names = (ind.first.path_name or "-", ind.second.path_name or "-")
        curve = np.where(ind.valid & np.isfinite(ind.ttc), ind.ttc, np.nan)
        out[key] = OurPair(ind.min_ttc, ind.t_min_ttc, ind.pet.pet, kind, names if a < b else names[::-1],
                           np.asarray(ind.t, np.float64), curve)  # fmt: skip
    return out


@dataclass(frozen=True)
class CurveGap:
    """Our TTC curve against SUMO's at SUMO's ticks where both are finite and SUMO's is at most 3 s (our
    horizon): ``n`` ticks, mean and largest ``|ours - SUMO|`` (s), and the mean of ``ours - SUMO`` (s);
    ``n_sumo``: SUMO's ticks with a TTC of at most 3 s (those where ours has none are the ones missing from ``n``)."""

    n: int
    n_sumo: int
    mean_abs: float
    max_abs: float
    bias: float


def curve_gap(ours: OurPair | None, sumo: SumoPair, horizon_s: float = 3.0) -> CurveGap:
    """Compare the curves (ours interpolated linearly to SUMO's 0.05 s ticks between two valid ticks of ours)."""
    n_sumo = int(np.sum(np.isfinite(sumo.ttc) & (sumo.ttc <= horizon_s)))
    if ours is None or not len(sumo.t):
        return CurveGap(0, n_sumo, float("nan"), float("nan"), float("nan"))
    ok = np.isfinite(ours.ttc)
    at = np.interp(sumo.t, ours.t[ok], ours.ttc[ok], left=np.nan, right=np.nan) if ok.sum() >= 2 else sumo.t * np.nan
    # Interpolate only between two neighbouring valid ticks (1/15 s apart): not across a gap of the curve.
    near = np.interp(sumo.t, ours.t, ok.astype(float), left=0.0, right=0.0) > 1.0 - 1e-9
    both = near & np.isfinite(at) & np.isfinite(sumo.ttc) & (sumo.ttc <= horizon_s)
    if not both.any():
        return CurveGap(0, n_sumo, float("nan"), float("nan"), float("nan"))
    d = at[both] - sumo.ttc[both]
    return CurveGap(int(both.sum()), n_sumo, float(np.mean(np.abs(d))), float(np.max(np.abs(d))), float(np.mean(d)))


def _slow_to(v: float, v_low: float, t_brake: float, decel: float) -> Callable[[FloatArray], FloatArray]:
    """``v`` m/s, braking at ``decel`` m/s² from ``t_brake`` (s) down to ``v_low`` m/s, then holding it."""
    return lambda t: np.clip(v - decel * (np.asarray(t, np.float64) - t_brake), v_low, v)


def _turner_and_through(
    turn: str,
    through_path: Path,
    through_s0: float,
    through_t0: float,
    v: float,
    v_low: float,
    brake_at_s: float | None,
) -> Callable[[], Population]:
    """An eastbound turner (``turn``: ``"left"`` from the inner lane, 22 m before its stop line; ``"right"`` from the
    kerb lane, 20 m before) at 6 m/s, and a through car on ``through_path`` from arc ``through_s0`` (m) at
    ``through_t0`` (s) at ``v`` m/s — or with ``brake_at_s`` braking then at 6 m/s² down to ``v_low`` m/s."""

    def make() -> Population:
        speed = _const(v) if brake_at_s is None else _slow_to(v, v_low, brake_at_s, 6.0)
        turner = vehicle_path(0, 0, "left") if turn == "left" else vehicle_path(0, 1, "right")
        lead_m = 22.0 if turn == "left" else 20.0
        through = _driving("car", through_path, through_s0, through_t0, speed)
        return _population([through, _driving("car", turner, turner.stop_s - lead_m, 0.0, _const(6.0))])

    return make


def left_turn(lead_s: float, brake_at_s: float | None = None) -> Callable[[], Population]:
    """``left_turn_conflict`` with the westbound through car ``lead_s`` seconds earlier (it enters ``10 lead_s`` m
    further on), so that the left-turner drives into its path; with ``brake_at_s`` the through car brakes from
    then at 6 m/s² to a stop (an evasive action: a near miss instead of a contact)."""
    return _turner_and_through("left", vehicle_path(WB, 0, "straight"), 10.0 * lead_s, 0.4, 10.0, 0.0, brake_at_s)


def left_turn_near_side(brake_at_s: float | None = None) -> Callable[[], Population]:
    """An eastbound left-turner (6 m/s) crosses the southbound inner lane in front of a southbound through car
    (10 m/s): a collision course, or with ``brake_at_s`` the through car braking then at 6 m/s² to a stop."""
    return _turner_and_through("left", vehicle_path(SB, 0, "straight"), 10.0, 0.0, 10.0, 0.0, brake_at_s)


def right_turn_merge(brake_at_s: float | None = None) -> Callable[[], Population]:
    """An eastbound right-turner (6 m/s) turns into the southbound kerb lane just ahead of a southbound through
    car (11 m/s) in that lane: a collision course, or with ``brake_at_s`` the through car braking then at
    6 m/s² to 5 m/s (it ends up following the turner)."""
    return _turner_and_through("right", vehicle_path(SB, 1, "straight"), 14.0, 0.0, 11.0, 5.0, brake_at_s)


#: Scenes made here from the layout's lane paths and speed profiles. The scripted left turn passes 0.27 s ahead
#: of the opposing car with no contact along the paths (so no along-path TTC to compare), and no scripted scene
#: has a left-turner against the near-side through lane or a turner against a car on the street it turns into.
#: At constant speeds a prediction along the true paths is the future itself: its minimum TTC is 0 (contact) or
#: none; the collision courses compare the TTC curves before the contact, the braking variants (the brake times
#: chosen for a minimum along the paths between 1 and 1.3 s) compare minima.
EXTRA_SCENES: dict[str, Callable[[], Population]] = {
    "left_turn_earlier_0.3s": left_turn(0.3),
    "left_turn_earlier_1.0s": left_turn(1.0),
    "left_turn_earlier_0.6s_braking": left_turn(0.6, brake_at_s=5.2),
    "left_turn_near_side": left_turn_near_side(),
    "left_turn_near_side_braking": left_turn_near_side(brake_at_s=4.2),
    "right_turn_merge": right_turn_merge(),
    "right_turn_merge_braking": right_turn_merge(brake_at_s=5.0),
}
SCRIPTED = ("left_turn_conflict", "left_behind_opposing", "kerb_turners")
APPROACH_NAMES = ("EB", "NB", "WB", "SB")


def site_movements(seconds: float, zones: tuple[Zone, ...]) -> SiteMovements:
    """Movements learned from ``seconds`` of the harness's random true traffic (seed 21): a site's movements."""
    pop = simulate(np.random.default_rng(21), duration_s=seconds)
    return learn_movements(trajectories_from_frame(truth_frame(pop)), zones)


def _fmt(v: float) -> str:
    return "—" if not np.isfinite(v) else f"{v:.2f}"


def _cell(p: OurPair | None) -> str:
    return "no candidate" if p is None else f"{_fmt(p.min_ttc)} ({p.conflict_type or 'no flag'})"


def _gap(g: CurveGap) -> str:
    return f"— (0/{g.n_sumo})" if g.n == 0 else f"{g.mean_abs:.2f} / {g.max_abs:.2f} / {g.bias:+.2f} ({g.n}/{g.n_sumo})"


def _sumo_cell(key: tuple[int, int], sumo: dict[tuple[int, int], SumoPair]) -> str:
    if key not in sumo:
        return "none logged"
    s = sumo[key]
    kind = ENCOUNTER_TYPES.get(s.ttc_type, s.ttc_type) if np.isfinite(s.min_ttc) else "no TTC"
    return f"{_fmt(s.min_ttc)} ({kind})"


def compare_scene(
    name: str, make: Callable[[], Population], net: FilePath, folder: FilePath, zones: tuple[Zone, ...],
    site: SiteMovements,
) -> tuple[list[str], list[str], str]:  # fmt: skip
    """One scene: its rows of the two tables (minimum figures, curve gaps) and a note on the replay."""
    truth = truth_frame(make())
    sub = folder / name
    sub.mkdir(exist_ok=True)
    sumo, worst_dv = run_sumo(truth, net, sub)
    traj = trajectories_from_frame(truth)
    ours = {
        "straight": our_pairs(traj, zones, "constant_velocity", None),
        "own": our_pairs(traj, zones, "movement", None),
        "site": our_pairs(traj, zones, "movement", assign_movements(traj, site.paths, zones)),
        "true": our_pairs(traj, zones, "movement", true_movements(traj)),
    }
    routes = {int(k): route_of(g.sort_values("t")["heading_deg"].to_numpy()) for k, g in truth.groupby("track_id")}
    minima, gaps = [], []
    for key in sorted(set(sumo).union(*ours.values())):
        if all(routes[k].turn == "straight" for k in key) and key not in sumo:
            continue
        s = sumo.get(key, NO_SUMO)
        pair = " / ".join(f"{k} {APPROACH_NAMES[routes[k].approach]} {routes[k].turn}" for k in key)
        ref = ours["true"].get(key) or ours["straight"].get(key)
        minima.append(
            f"| {name} | {pair} | {_sumo_cell(key, sumo)} | {_fmt(s.pet)} | "
            + " | ".join(_cell(ours[m].get(key)) for m in ("straight", "own", "site", "true"))
            + f" | {_fmt(ref.pet) if ref else '—'} |"
        )
        gaps.append(
            f"| {name} | {pair} | "
            + " | ".join(_gap(curve_gap(ours[m].get(key), s)) for m in ("straight", "site", "true"))
            + " |"
        )
    if not minima:
        minima.append(f"| {name} | (no pair) | none logged | — | " + " | ".join(["no candidate"] * 4) + " | — |")
    own_paths = sorted({p.paths for p in ours["own"].values()})
    site_paths = sorted({p.paths for p in ours["site"].values()})
    note = f"{name}: SUMO speeds within {worst_dv:.3f} m/s of the truth; paths (own) {own_paths}, site {site_paths}"
    return minima, gaps, note


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--out", help="folder for the network and SSM files (default: a temporary one)")
    parser.add_argument("--site-seconds", type=float, default=300.0, help="random traffic the site learns from, s")
    args = parser.parse_args(argv)
    folder = FilePath(args.out or tempfile.mkdtemp(prefix="sumo_turning_"))
    folder.mkdir(parents=True, exist_ok=True)
    net = write_network(folder)
    zones = zones_from_site({"zones": list(default_layout().zones)})
    site = site_movements(args.site_seconds, zones)
    print(f"site movements: {len(site.paths)} paths from {args.site_seconds:g} s of random true traffic (seed 21)")
    minima = [
        "| scene | pair | SUMO SSM min TTC (encounter) | SUMO PET | straight line | along own learned | along site "
        "movements | along true paths | PET (ours) |",
        "|---" * 9 + "|",
    ]
    gaps = [
        "| scene | pair | straight line − SUMO: mean abs / max abs / mean (ticks: both / SUMO) | site movements − SUMO "
        "| true paths − SUMO |",
        "|---" * 5 + "|",
    ]
    scenes = {name: SCENES[name][0] for name in SCRIPTED} | EXTRA_SCENES
    for name, make in scenes.items():
        m, g, note = compare_scene(name, make, net, folder, zones, site)
        minima += m
        gaps += g
        print(note)
    print("\n" + "\n".join(minima) + "\n\n" + "\n".join(gaps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
