"""A four-leg signalized intersection in plan metres, with lanes, crosswalks and paths.

Origin at the centre; an east-west road along y = 0 and a north-south road along x = 0, each
with two lanes per direction (3.5 m), right-hand traffic. Sidewalks run 7.5-10.5 m off each
road's centre line; a 3 m crosswalk crosses each leg 10.5-13.5 m from the centre; stop lines are
at 14.5 m. Paths are built for the eastbound approach (coming from the west) and rotated by
multiples of 90 degrees for the other three.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

LANE_W = 3.5
ROAD_HALF = 2 * LANE_W
SIDEWALK = (7.5, 10.5)
CROSSWALK = (10.5, 13.5)
STOP_LINE = 14.5
ENTRY = 70.0
#: Signal cycle (s): east-west green 0-25, amber to 28, all red to 30, then north-south.
CYCLE = 60.0
GREEN, AMBER = 25.0, 3.0
#: Pedestrians may start crossing during the first WALK seconds of the parallel green.
WALK = 18.0


def rot90(points: npt.ArrayLike, k: int) -> FloatArray:
    """Rotate plan points (..., 2) by k * 90 degrees counter-clockwise about the origin."""
    p = np.asarray(points, np.float64)
    c, s = np.round(np.cos(k * np.pi / 2)), np.round(np.sin(k * np.pi / 2))
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)


@dataclass(frozen=True, eq=False)
class Path:
    """A polyline of straight segments and turns (a circular arc between two transition curves),
    parameterised by arc length.

    Attributes:
        points: (K, 2) dense samples of the path, plan metres (0.25 m apart).
        s: (K,) arc length at each sample, metres.
        heading: (K,) heading at each sample, radians (0 = east, counter-clockwise).
        stop_s: arc length of the stop line (inf if none), metres.
        shared_s: arc length up to which paths of the same lane coincide (start of the turn).
        curvature_speed: (K,) highest comfortable speed at each sample, m/s.
    """

    points: FloatArray
    s: FloatArray
    heading: FloatArray
    stop_s: float
    shared_s: float
    curvature_speed: FloatArray

    @property
    def length(self) -> float:
        """Total arc length, metres."""
        return float(self.s[-1])

    def at(self, s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Positions (..., 2) and headings (...) at arc lengths ``s`` (clipped to the path)."""
        q = np.clip(np.asarray(s, np.float64), 0.0, self.length)
        x = np.interp(q, self.s, self.points[:, 0])
        y = np.interp(q, self.s, self.points[:, 1])
        h = np.interp(q, self.s, self.unwrapped_heading)
        return np.stack([x, y], axis=-1), h

    @cached_property
    def unwrapped_heading(self) -> FloatArray:
        """(K,) :attr:`heading` without its 2 pi jumps, radians (for interpolation; computed once)."""
        return np.unwrap(self.heading)


#: Share of a turn's angle taken in each of its two transition curves (clothoids, curvature linear in arc
#: length). A steered vehicle cannot jump from straight to a circle: its curvature builds up at the rate the
#: driver turns the wheel, and the tracking's steering-rate prior expects exactly that.
TRANSITION_SHARE = 0.3


def _unit_turn(turn: float, share: float) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """The transition-arc-transition turn of peak curvature 1/m from the origin heading east (left turn).

    Returns arc lengths (n,), headings (n,), points (n, 2) and the tangent length (the start to the
    intersection of the entry and exit lines), metres."""
    # A transition of length Lt turns Lt / 2 at unit peak curvature, the arc La turns La.
    lt, la = 2.0 * share * abs(turn), (1.0 - 2.0 * share) * abs(turn)
    u = np.linspace(0.0, 2 * lt + la, 4001)
    kappa = np.clip(np.minimum(u, 2 * lt + la - u) / lt, 0.0, 1.0) if lt > 0 else np.ones_like(u)
    ds = np.diff(u)
    head = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * ds)])
    mid = head[:-1] + 0.5 * np.diff(head)
    xy = np.column_stack(
        [np.concatenate([[0.0], np.cumsum(np.cos(mid) * ds)]), np.concatenate([[0.0], np.cumsum(np.sin(mid) * ds)])]
    )
    # The entry line (y = 0) meets the exit line, through the end point at heading |turn|, at x = X - Y / tan.
    tangent = float(xy[-1, 0] - xy[-1, 1] / np.tan(abs(turn)))
    return u, head, xy, tangent


def turn_tangent(radius: float, turn: float, share: float = TRANSITION_SHARE) -> float:
    """Tangent length (metres) of a transition-arc-transition turn of ``turn`` radians whose tightest radius
    is ``radius`` metres; a circular arc over a right angle (``share`` 0) has tangent length ``radius``."""
    return radius * _unit_turn(turn, share)[3]


def _turn_points(
    start: FloatArray, start_heading: float, turn: float, radius: float, share: float = TRANSITION_SHARE
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A symmetric transition-arc-transition turn, sampled every ~0.25 m.

    The curvature rises linearly from 0 over the first transition, holds at ``1 / radius`` over the arc and
    falls back to 0 (clothoids either side of a circular arc), as a steered vehicle's does.

    Args:
        start: (2,) plan point where the turn leaves the entry line, metres.
        start_heading: heading there, radians.
        turn: signed heading change, radians (positive = counter-clockwise = left).
        radius: the tightest radius, over the arc, metres.
        share: share of ``|turn|`` in each transition, 0 (a circular arc) to 0.5 (two clothoids).

    Returns:
        points (K, 2) from ``start`` (its end excluded), headings (K,) radians and curvatures (K,) in 1/m
        (signed).
    """
    u, head, xy, _ = _unit_turn(turn, share)
    keep = np.arange(0, len(u) - 1, max(int((len(u) - 1) * 0.25 / (radius * u[-1])), 1))
    sign = np.sign(turn)
    kappa = np.gradient(head, u)[keep]
    c, s = np.cos(start_heading), np.sin(start_heading)
    local = xy[keep] * radius * np.array([1.0, sign])
    points = np.asarray(start, float) + local @ np.array([[c, s], [-s, c]])
    return points, start_heading + sign * head[keep], sign * kappa / radius


def _sample_path(pieces: list[tuple[str, Any]], stop_s: float, shared_s: float, max_lat_acc: float = 2.0) -> Path:
    """Build a :class:`Path` from ``("line", (a, b))`` and ``("turn", (start, start_heading, turn, radius))``
    pieces (see :func:`_turn_points`)."""
    pts: list[FloatArray] = []
    hd: list[FloatArray] = []
    vmax: list[FloatArray] = []
    for kind, spec in pieces:
        if kind == "line":
            a, b = np.asarray(spec[0], float), np.asarray(spec[1], float)
            n = max(int(np.linalg.norm(b - a) / 0.25), 1)
            u = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
            pts.append(a + u * (b - a))
            hd.append(np.full(n, np.arctan2(*(b - a)[::-1])))
            vmax.append(np.full(n, 30.0))
        elif kind == "turn":
            points, heading, kappa = _turn_points(*spec)
            pts.append(points)
            hd.append(heading)
            vmax.append(np.sqrt(max_lat_acc / np.maximum(np.abs(kappa), 1e-3)).clip(max=30.0))
        else:
            raise ValueError(f"unknown path piece {kind!r}")
    last_kind, last = pieces[-1]
    end = np.asarray(last[1], float) if last_kind == "line" else None
    points = np.vstack([*pts, end[None]]) if end is not None else np.vstack(pts)
    heading = np.concatenate([*hd, hd[-1][-1:]]) if end is not None else np.concatenate(hd)
    speed = np.concatenate([*vmax, vmax[-1][-1:]]) if end is not None else np.concatenate(vmax)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    # Slow down before a curve, not in it: the speed allowed at s is the curve speed ahead plus
    # what a comfortable 1.5 m/s^2 deceleration sheds on the way there.
    ahead = speed.copy()
    for i in range(len(s) - 2, -1, -1):
        ahead[i] = min(speed[i], float(np.sqrt(ahead[i + 1] ** 2 + 3.0 * (s[i + 1] - s[i]))))
    return Path(points=points, s=s, heading=heading, stop_s=stop_s, shared_s=shared_s, curvature_speed=ahead)


def vehicle_path(approach: int, lane: int, movement: str) -> Path:
    """Path of a vehicle entering from ``approach`` (0 = from the west going east, then CCW).

    Args:
        approach: 0 west (eastbound), 1 south (northbound), 2 east (westbound), 3 north.
        lane: 0 inner (next to the centre line), 1 outer (kerb side).
        movement: ``"straight"``, ``"left"`` (inner lane only) or ``"right"`` (outer lane only).
    """
    y = -(lane + 0.5) * LANE_W
    entry = np.array([-ENTRY, y])
    if movement == "straight":
        pieces: list[tuple[str, Any]] = [("line", (entry, np.array([ENTRY, y])))]
        shared = ENTRY - ROAD_HALF
    elif movement == "right":
        # Into the southbound outer lane (x = -5.25), the turn tangent to both lane lines.
        x_out, r = -(1.5 * LANE_W), 6.0
        tangent = turn_tangent(r, -np.pi / 2)
        corner = np.array([x_out, y])
        a = corner + np.array([-tangent, 0.0])
        exit_a = corner + np.array([0.0, -tangent])
        pieces = [("line", (entry, a)), ("turn", (a, 0.0, -np.pi / 2, r)), ("line", (exit_a, [x_out, -ENTRY]))]
        shared = ENTRY - tangent + x_out
    elif movement == "left":
        x_out, r = 0.5 * LANE_W, 8.75
        tangent = turn_tangent(r, np.pi / 2)
        corner = np.array([x_out, y])
        a = corner + np.array([-tangent, 0.0])
        exit_a = corner + np.array([0.0, tangent])
        pieces = [("line", (entry, a)), ("turn", (a, 0.0, np.pi / 2, r)), ("line", (exit_a, [x_out, ENTRY]))]
        shared = ENTRY - tangent + x_out
    else:
        raise ValueError(f"unknown movement {movement!r}")
    base = _sample_path(pieces, stop_s=ENTRY - STOP_LINE, shared_s=shared)
    pts = rot90(base.points, approach)
    return Path(
        points=pts,
        s=base.s,
        heading=base.heading + approach * np.pi / 2,
        stop_s=base.stop_s,
        shared_s=base.shared_s,
        curvature_speed=base.curvature_speed,
    )


def signal_green(approach: int, t: npt.ArrayLike, *, walk: bool = False) -> npt.NDArray[np.bool_]:
    """True where ``approach``'s vehicles have green (or, with ``walk``, pedestrians parallel to
    it may start crossing) at common-clock times ``t`` (s).

    Approaches 0 and 2 (east-west) get the first half of the cycle, 1 and 3 the second.
    """
    phase = (np.asarray(t, np.float64) - (approach % 2) * CYCLE / 2) % CYCLE
    out: npt.NDArray[np.bool_] = phase < (WALK if walk else GREEN)
    return out


def signal_stop(approach: int, t: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """True where ``approach``'s vehicles must stop at the line (amber end and red)."""
    phase = (np.asarray(t, np.float64) - (approach % 2) * CYCLE / 2) % CYCLE
    out: npt.NDArray[np.bool_] = phase >= GREEN + AMBER / 2
    return out


#: Crosswalk ends, per leg (0 = west leg crossing the west arm, then CCW): kerb points at the
#: south/north ends (legs 0, 2) or west/east ends (legs 1, 3). Mid-band of the crosswalk.
def crosswalk_ends(leg: int) -> FloatArray:
    """(2, 2) the two kerb-side ends of the crosswalk across ``leg`` (0 west, 1 south, 2 east, 3 north)."""
    mid = (CROSSWALK[0] + CROSSWALK[1]) / 2
    side = (SIDEWALK[0] + SIDEWALK[1]) / 2
    base = np.array([[-mid, -side], [-mid, side]])
    return rot90(base, leg)


def crosswalk_walk_approach(leg: int) -> int:
    """The vehicle approach whose green lets pedestrians cross ``leg`` (parallel traffic)."""
    return (leg + 1) % 4


@dataclass(frozen=True)
class Obstacle:
    """A fixed occluder: a vertical box standing on the ground.

    Attributes:
        name: label.
        centre: (x, y) plan metres.
        size: (dx, dy, height) metres.
    """

    name: str
    centre: tuple[float, float]
    size: tuple[float, float, float]

    def corners(self) -> FloatArray:
        """(8, 3) corners in plan metres."""
        cx, cy = self.centre
        dx, dy, h = self.size
        xs, ys, zs = np.meshgrid([cx - dx / 2, cx + dx / 2], [cy - dy / 2, cy + dy / 2], [0.0, h], indexing="ij")
        return np.column_stack([xs.ravel(), ys.ravel(), zs.ravel()])


@dataclass(frozen=True)
class Layout:
    """Geometry of the synthetic site.

    Attributes:
        study_area: (M, 2) polygon over which detections are evaluated, plan metres.
        obstacles: fixed occluders (a kiosk, a tree trunk, a signal cabinet...).
        zones: Site-file zones (design.md): crosswalks, sidewalks, roadway, approaches.
    """

    study_area: FloatArray
    obstacles: tuple[Obstacle, ...]
    zones: tuple[dict[str, Any], ...] = field(default=())


def _zones() -> tuple[dict[str, Any], ...]:
    zones: list[dict[str, Any]] = []
    names = ("West", "South", "East", "North")
    for leg in range(4):
        band = np.array(
            [
                [-CROSSWALK[1], -ROAD_HALF],
                [-CROSSWALK[0], -ROAD_HALF],
                [-CROSSWALK[0], ROAD_HALF],
                [-CROSSWALK[1], ROAD_HALF],
            ]
        )
        zones.append({"name": f"Crosswalk {names[leg]}", "kind": "crosswalk", "polygon": rot90(band, leg).tolist()})
        approach = np.array([[-40.0, -ROAD_HALF], [-STOP_LINE, -ROAD_HALF], [-STOP_LINE, 0.0], [-40.0, 0.0]])
        direction = ("EB", "NB", "WB", "SB")[leg]
        zones.append({"name": direction, "kind": "approach", "polygon": rot90(approach, leg).tolist()})
        walk = np.array(
            [[-40.0, -SIDEWALK[1]], [-SIDEWALK[0], -SIDEWALK[1]], [-SIDEWALK[0], -SIDEWALK[0]], [-40.0, -SIDEWALK[0]]]
        )
        zones.append(
            {
                "name": f"Sidewalk {names[leg]}-{names[(leg + 1) % 4]}",
                "kind": "sidewalk",
                "polygon": rot90(walk, leg).tolist(),
            }
        )
    box = np.array([[-ROAD_HALF, -ROAD_HALF], [ROAD_HALF, -ROAD_HALF], [ROAD_HALF, ROAD_HALF], [-ROAD_HALF, ROAD_HALF]])
    zones.append({"name": "Intersection", "kind": "roadway", "polygon": box.tolist()})
    return tuple(zones)


def default_layout(half_size_m: float = 20.0) -> Layout:
    """The intersection with a square study area of ``2 * half_size_m`` metres a side."""
    a = half_size_m
    return Layout(
        study_area=np.array([[-a, -a], [a, -a], [a, a], [-a, a]]),
        obstacles=(
            Obstacle("kiosk", (11.5, -11.5), (2.0, 2.0, 2.6)),
            Obstacle("cabinet", (-11.0, 11.5), (1.2, 0.8, 1.6)),
            Obstacle("tree", (12.0, 17.0), (1.0, 1.0, 3.5)),
        ),
        zones=_zones(),
    )
