"""Pedestrians of a ground-truth scene: their routes along the sidewalks and across one crosswalk, their
walks (waiting at the kerb for the walk signal), and the step that keeps them apart.

Pedestrians arrive in groups that walk abreast on the right of the walkway, at their own speed along a route
of sidewalk and crosswalk segments; those who must wait take their own spot at the kerb and cross as a wide
front when their crosswalk's walk signal comes. They do not react to vehicles (drivers yield to them, see
:mod:`.behaviour`), so they are simulated on their own: :func:`simulate_pedestrians`, then
:func:`separate_pedestrians`. Separate from the vehicles of :mod:`.agents` (the Intelligent Driver Model)
because the two share nothing but the signal plan of :mod:`.layout`; :func:`.agents.simulate` runs both.

Everything is driven by the ``numpy.random.Generator`` passed in, so a seed fixes the walks.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .layout import SIDEWALK, crosswalk_ends, crosswalk_walk_approach, rot90, signal_green

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: One pedestrian's walk: ``(steps (k,), xy (k, 2) m, heading (k,) rad, speed (k,) m/s)``.
Walk = tuple[IntArray, FloatArray, FloatArray, FloatArray]

#: The site's crosswalk names by leg (:func:`.layout._zones`).
CROSSWALK_NAMES = ("Crosswalk West", "Crosswalk South", "Crosswalk East", "Crosswalk North")


@dataclass(frozen=True)
class CrossingDesign:
    """The truth of one pedestrian's crossing of the road, as planned (the labels of
    :mod:`core.behaviour.crossings`).

    Attributes:
        kind: ``crosswalk``, ``near`` or ``away``.
        crosswalk: the crosswalk's name (``crosswalk`` and ``near``), else ``""``.
        direction: compass direction (``NB``, …) of travel: along the crosswalk, or of the crossing's displacement.
        wait_s: seconds planned standing at the kerb before stepping out.
        region: the off-crosswalk region (:data:`CROSSING_REGIONS`) the crossing belongs to, ``""`` on a crosswalk.
    """

    kind: str
    crosswalk: str
    direction: str
    wait_s: float
    region: str = ""


def _compass(d: FloatArray) -> str:
    return ("EB", "NB", "WB", "SB")[int(np.mod(np.degrees(np.arctan2(d[1], d[0])) + 45.0, 360.0) // 90.0) % 4]


def _crosswalk_design(leg: int, end: int, wait_s: float) -> CrossingDesign:
    ends = crosswalk_ends(leg)
    return CrossingDesign("crosswalk", CROSSWALK_NAMES[leg], _compass(ends[1 - end] - ends[end]), wait_s)


def _corner(leg: int, end: int) -> FloatArray:
    """Sidewalk corner next to end ``end`` (0 or 1) of the crosswalk across ``leg``."""
    mid = (SIDEWALK[0] + SIDEWALK[1]) / 2
    return rot90(np.array([-mid, mid if end else -mid]), leg)


def pedestrian_route(rng: np.random.Generator, far: float = 45.0) -> tuple[FloatArray, int, int, int]:
    """A random route: arrive along a sidewalk arm, cross one crosswalk, leave along another arm.

    Returns ``(waypoints (K, 2), index of the kerb waypoint, crosswalk leg, crosswalk end)``.
    About one route in six turns the corner without crossing (kerb index -1).
    """
    leg = int(rng.integers(4))
    ends = crosswalk_ends(leg)
    d = int(rng.integers(2))
    start, finish = ends[d], ends[1 - d]
    c_in, c_out = _corner(leg, d), _corner(leg, 1 - d)

    def arm(corner: FloatArray, axis: int) -> FloatArray:
        # Leave the corner along one of its two sidewalk arms, straight out to ``far``.
        out = corner.copy()
        out[axis] = np.sign(corner[axis]) * far
        return out

    if rng.random() < 1 / 6:
        axis = int(rng.integers(2))
        pts = np.array([arm(c_in, axis), c_in, arm(c_in, 1 - axis)])
        return keep_right(pts, rng.uniform(0.25, 1.2)), -1, leg, d
    pts = np.array([arm(c_in, int(rng.integers(2))), c_in, start, finish, c_out, arm(c_out, int(rng.integers(2)))])
    # Walk on the right of the walkway, so that opposite flows (and the crowd waiting at the far
    # kerb) are side by side rather than through each other.
    return keep_right(pts, rng.uniform(0.25, 1.2)), 2, leg, d


def keep_right(points: FloatArray, offset: float) -> FloatArray:
    """The polyline (K, 2) moved ``offset`` metres to the right of its direction of travel
    (mitred corners)."""
    d = np.diff(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    right = np.column_stack([d[:, 1], -d[:, 0]])
    out = points.copy()
    out[0] += offset * right[0]
    out[-1] += offset * right[-1]
    for i in range(1, len(points) - 1):
        a, b = right[i - 1], right[i]
        denom = 1.0 + float(a @ b)
        out[i] += offset * (a + b) / denom if denom > 1e-6 else offset * b
    return out


def _formation(n: int, direction: FloatArray, spacing: float = 0.75) -> FloatArray:
    """(n, 2) offsets of a group walking together: rows of up to three abreast (``spacing``
    apart, extending to the right of the direction of travel), rows 0.8 m apart."""
    fwd = direction / max(float(np.linalg.norm(direction)), 1e-9)
    left = np.array([-fwd[1], fwd[0]])
    out = np.zeros((n, 2))
    for k in range(n):
        row, col = divmod(k, 3)
        # Abreast towards the right-hand edge of the walkway (the route keeps right already).
        out[k] = -col * spacing * left - row * 0.8 * fwd
    return out


def _walk(
    pts: FloatArray,
    v: float,
    t_begin: float,
    wait_at: int,
    t_walk: float,
    fps: float,
    t_start: float,
    t_end: float,
    info: dict[str, float] | None = None,
) -> Walk | None:
    """Steps, positions, headings and speeds of one pedestrian walking ``pts`` at ``v`` m/s from
    ``t_begin``, waiting at waypoint ``wait_at`` (-1: never) until ``t_walk``.

    Corners other than the waiting spot are cut (chamfered 0.6 m each way): people round corners.
    ``info``, when given, receives ``wait_s``: the seconds the plan stands at the waiting spot (the
    truth of a kerb wait).
    """
    keep = []
    for i in range(len(pts)):
        if 0 < i < len(pts) - 1 and i != wait_at:
            d_in = pts[i] - pts[i - 1]
            d_out = pts[i + 1] - pts[i]
            c_in = min(0.6, 0.4 * float(np.linalg.norm(d_in)))
            c_out = min(0.6, 0.4 * float(np.linalg.norm(d_out)))
            keep.append(pts[i] - c_in * d_in / max(float(np.linalg.norm(d_in)), 1e-9))
            keep.append(pts[i] + c_out * d_out / max(float(np.linalg.norm(d_out)), 1e-9))
        else:
            keep.append(pts[i])
    if wait_at >= 0:
        wait_at = 2 * wait_at - 1  # every interior point before it became two
    pts = np.array(keep)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    wait, t_wait0 = 0.0, np.inf
    if wait_at >= 0:
        t_wait0 = cum[wait_at] / v
        wait = max(t_walk - (t_begin + t_wait0), 0.0)
    total = cum[-1] / v + wait
    if info is not None:
        info["wait_s"] = float(wait)
    k0 = max(int(np.ceil(t_begin * fps)), int(np.ceil(t_start * fps)))
    k1 = min(int(np.floor((t_begin + total) * fps)), int(np.floor(t_end * fps)) - 1)
    if k1 <= k0:
        return None
    steps = np.arange(k0, k1 + 1)
    tau = steps / fps - t_begin
    moving = (tau < t_wait0) | (tau >= t_wait0 + wait)
    # People do not start or stop instantly: a 1.2 s moving average of the speed (about
    # 1.2 m/s^2), integrated again, keeps the route and the stopping point.
    speed = np.where(moving, v, 0.0)
    width = round(1.2 * fps)
    padded = np.concatenate([np.full(width, speed[0]), speed, np.full(width, speed[-1])])
    smooth = np.convolve(padded, np.ones(width) / width, mode="same")[width:-width]
    s0 = min(tau[0], t_wait0) * v + max(tau[0] - t_wait0 - wait, 0.0) * v
    s = s0 + np.concatenate([[0.0], np.cumsum(0.5 * (smooth[1:] + smooth[:-1])) / fps])
    s = np.clip(s, 0.0, cum[-1])
    xy = np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])
    segi = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    dirs = np.diff(pts, axis=0)
    heading = np.arctan2(dirs[segi, 1], dirs[segi, 0])
    return steps.astype(np.int64), xy, heading, np.where(smooth > 0.05, smooth, 0.0)


def simulate_pedestrians(
    rng: np.random.Generator,
    *,
    t_start: float,
    t_end: float,
    fps: float,
    rate: float,
    group_mean: float,
    log: list[CrossingDesign | None] | None = None,
) -> tuple[list[float], list[Walk]]:
    """Kinematic pedestrians; returns statures and per pedestrian ``(steps, xy, heading, speed)``.

    ``log``, when given, receives one entry per returned walk: its crossing's design (a crosswalk crossing:
    the crosswalk, direction and planned kerb wait), or None for a route that turns the corner without
    crossing. Logging draws nothing from ``rng``: the walks are the same with it or without.

    Groups walk abreast (0.75 m apart, so nobody overlaps), on the right of the walkway. People
    who must wait for the walk signal take their own spot at the kerb: a grid 0.75 m along the
    kerb (to the right of their crossing direction, so the two crowds of a crosswalk stand apart)
    and 0.9 m deep, filled in order of arrival; they then cross straight ahead as a wide front.
    """
    statures: list[float] = []
    out: list[Walk] = []
    n_groups = rng.poisson(rate / group_mean * (t_end - t_start))
    slots: dict[tuple[int, int, int], int] = {}
    for t0 in np.sort(rng.uniform(t_start, t_end, n_groups)):
        route, kerb, leg, end = pedestrian_route(rng)
        size = 1 + int(rng.poisson(group_mean - 1))
        v = float(rng.uniform(1.1, 1.6))
        members: list[tuple[FloatArray, int, float]] = []
        t_walk = -np.inf
        if kerb >= 0:
            seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
            t_kerb = t0 + float(seg[:kerb].sum()) / v
            grid = t_kerb + np.arange(0.0, 60.0, 0.1)
            ok = np.nonzero(signal_green(crosswalk_walk_approach(leg), grid, walk=True))[0]
            t_walk = float(grid[ok[0]]) if ok.size else t_kerb
        if kerb >= 0 and t_walk > t_kerb + 0.5:
            ends = crosswalk_ends(leg)
            start, finish = ends[end], ends[1 - end]
            across = (finish - start) / np.linalg.norm(finish - start)
            right = np.array([across[1], -across[0]])
            key = (leg, end, round(t_walk))
            first = slots.get(key, 0)
            slots[key] = first + size
            offsets = _formation(size, route[1] - route[0])
            for m in range(size):
                col, row = divmod(first + m, 2)
                spot = start + right * (0.375 + 0.75 * col) - across * (0.9 * row)
                far_side = spot + (finish - start) + across * 0.9 * row
                off = offsets[m]
                pts = np.array([route[0] + off, route[1] + off, spot, far_side, route[4] + off, route[5] + off])
                members.append((pts, 2, t_walk + float(rng.uniform(0.2, 1.5))))
        else:
            offsets = _formation(size, route[1] - route[0])
            members = [(route + offsets[m], -1, -np.inf) for m in range(size)]
        for pts, wait_at, t_go in members:
            info: dict[str, float] = {}
            walked = _walk(pts, v * float(rng.uniform(0.97, 1.03)), float(t0), wait_at, t_go, fps, t_start, t_end, info)
            if walked is None:
                continue
            statures.append(float(rng.normal(1.7, 0.08)))
            out.append(walked)
            if log is not None:
                log.append(_crosswalk_design(leg, end, info.get("wait_s", 0.0)) if kerb >= 0 else None)
    return statures, out


def separate_pedestrians(walks: list[Walk], fps: float, min_gap: float = 0.6) -> list[Walk]:
    """Keep pedestrians at least ``min_gap`` metres apart, as people do.

    Planned routes cross at corners and crowds; each step, pairs closer than ``min_gap`` are
    pushed apart (half the overlap each) and the push is added to a per-person offset that decays
    by 15 % a step, so people drift back onto their route; the offsets are then averaged over a
    second, so people sidestep smoothly (the gap can dip a little below ``min_gap``). Speeds and
    headings are recomputed from the moved positions (headings held while standing).
    """
    if not walks:
        return walks
    from scipy.spatial import cKDTree

    who = np.concatenate([np.full(w[0].size, i) for i, w in enumerate(walks)])
    step = np.concatenate([w[0] for w in walks])
    planned = np.vstack([w[1] for w in walks])
    order = np.argsort(step, kind="stable")
    bounds = np.r_[0, np.nonzero(np.diff(step[order]))[0] + 1, order.size]
    offset = np.zeros((len(walks), 2))
    moved = planned.copy()
    for a, b in itertools.pairwise(bounds):
        rows = order[a:b]
        ids = who[rows]
        offset[ids] *= 0.85
        pos = planned[rows] + offset[ids]
        for _ in range(2):
            pairs = cKDTree(pos).query_pairs(min_gap, output_type="ndarray") if rows.size > 1 else np.zeros((0, 2), int)
            if pairs.size == 0:
                break
            d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
            dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-6)
            push = (0.5 * (min_gap - dist) / dist)[:, None] * d
            delta = np.zeros_like(pos)
            np.add.at(delta, pairs[:, 1], push)
            np.add.at(delta, pairs[:, 0], -push)
            pos += delta
        offset[ids] = pos - planned[rows]
        moved[rows] = pos
    out = []
    width = max(round(1.0 * fps), 1)
    for i, (steps, _, heading, speed) in enumerate(walks):
        mine = who == i
        # Sidesteps are smoothed over a second: people steer, they are not shoved.
        off = moved[mine] - planned[mine]
        if off.shape[0] > width:
            pad = np.concatenate([np.repeat(off[:1], width, 0), off, np.repeat(off[-1:], width, 0)])
            kernel = np.ones(width) / width
            off = np.column_stack([np.convolve(pad[:, k], kernel, mode="same")[width:-width] for k in (0, 1)])
        xy = planned[mine] + off
        if steps.size > 2:
            vel = np.gradient(xy, 1.0 / fps, axis=0)
            sp = np.hypot(vel[:, 0], vel[:, 1])
            hd = np.where(sp > 0.2, np.arctan2(vel[:, 1], vel[:, 0]), heading)
        else:
            sp, hd = speed, heading
        out.append((steps, xy, hd, sp))
    return out


@dataclass(frozen=True)
class CrossingRegion:
    """A place where people cross off the crosswalk (a bus stop across the road, a short cut): the crossing line
    from kerb spot ``a`` to kerb spot ``b`` ((2,) plan metres, 1 m back from the road's edge), the truth's
    ``kind`` and ``crosswalk``, and ``spread_m``: how far (m) each crosser's line is shifted along the road."""

    name: str
    kind: str
    crosswalk: str
    a: tuple[float, float]
    b: tuple[float, float]
    spread_m: float


_KERB = SIDEWALK[0] + 0.5  # the spot a crosser steps out from: 0.5 m onto the sidewalk, 1 m from the road
#: The harness's off-crosswalk regions: near the West crosswalk (2 m outside its band), mid-block on the south and
#: east arms (5.5 and 5 m beyond their crosswalks' bands), and diagonally through the intersection, SW to NE.
CROSSING_REGIONS: tuple[CrossingRegion, ...] = (
    CrossingRegion("near West", "near", "Crosswalk West", (-15.5, -_KERB), (-15.5, _KERB), 0.3),
    CrossingRegion("mid-block South", "away", "", (-_KERB, -19.0), (_KERB, -19.0), 0.75),
    CrossingRegion("mid-block East", "away", "", (18.5, -_KERB), (18.5, _KERB), 0.75),
    CrossingRegion("diagonal SW-NE", "away", "", (-_KERB, -_KERB), (_KERB, _KERB), 0.3),
)


def _outward(p: FloatArray, rng: np.random.Generator, far: float) -> FloatArray:
    """Where a crosser at kerb spot ``p`` comes from (or goes to): out along the sidewalk of its arm, away from the
    intersection (a corner spot: along either arm)."""
    side = (SIDEWALK[0] + SIDEWALK[1]) / 2
    along_x = abs(p[0]) > abs(p[1]) + 1e-9 or (abs(abs(p[0]) - abs(p[1])) < 1e-9 and rng.random() < 0.5)
    if along_x:
        return np.array([np.sign(p[0]) * far, np.sign(p[1]) * side])
    return np.array([np.sign(p[0]) * side, np.sign(p[1]) * far])


def simulate_crossers(
    rng: np.random.Generator,
    *,
    t_start: float,
    t_end: float,
    fps: float,
    rate: float,
    wait_share: float = 0.5,
    regions: tuple[CrossingRegion, ...] = CROSSING_REGIONS,
    far: float = 45.0,
) -> tuple[list[float], list[Walk], list[CrossingDesign | None]]:
    """Pedestrians who cross off the crosswalk, at ``rate`` arrivals per second over all ``regions`` (each in
    turn), alone: each walks out along a sidewalk to the region's kerb spot, shifted along the road by up to
    its ``spread_m``, crosses to the other spot one way or the other and walks away along the far sidewalk.
    A share ``wait_share`` of them stands at the kerb for 2-10 s first (uniform); the others walk straight on.
    Returns statures, walks and each walk's :class:`CrossingDesign` (with its region). Opt-in: no other scene
    draws these (:mod:`simulation.crossing_eval`).
    """
    statures: list[float] = []
    walks: list[Walk] = []
    designs: list[CrossingDesign | None] = []
    n = rng.poisson(rate * (t_end - t_start))
    first = int(rng.integers(len(regions)))
    for i, t0 in enumerate(np.sort(rng.uniform(t_start, t_end, n))):
        region = regions[(first + i) % len(regions)]  # in turn, so that every region has its share
        a, b = np.array(region.a), np.array(region.b)
        if rng.random() < 0.5:
            a, b = b, a
        across = (b - a) / np.linalg.norm(b - a)
        shift = np.array([across[1], -across[0]]) * rng.uniform(-region.spread_m, region.spread_m)
        a, b = a + shift, b + shift
        waits = rng.random() < wait_share
        wait = float(rng.uniform(2.0, 10.0)) if waits else 0.0
        v = float(rng.uniform(1.1, 1.6))
        pts = np.array([_outward(a, rng, far), a, b, _outward(b, rng, far)])
        t_walk = float(t0) + float(np.linalg.norm(pts[1] - pts[0])) / v + wait
        info: dict[str, float] = {}
        walked = _walk(pts, v, float(t0), 1 if waits else -1, t_walk, fps, t_start, t_end, info)
        stature = float(rng.normal(1.7, 0.08))
        if walked is None:
            continue
        statures.append(stature)
        walks.append(walked)
        designs.append(
            CrossingDesign(region.kind, region.crosswalk, _compass(b - a), info.get("wait_s", 0.0), region.name)
        )
    return statures, walks, designs
