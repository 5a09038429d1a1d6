"""Time to collision of road-user footprints under constant velocity, solved exactly.

Footprints: a pedestrian is a disc; every other road user is a rectangle (length along its
heading, width across it) centred on its position. During the prediction each footprint keeps
its velocity and orientation (the constant-velocity model of SSAM and Traffic Intelligence).

Method. Put A at rest: B's centre moves as ``p(τ) = p + v τ`` with ``p = c_B - c_A`` and
``v = v_B - v_A``. The footprints touch exactly when ``p(τ)`` lies in the Minkowski difference
``M = A ⊕ (−B)`` (A's shape grown by B's, both centred at the origin), so TTC is the first
``τ >= 0`` at which a ray enters a convex set:

* disc–disc: ``M`` is a disc of radius ``r_A + r_B``; the root of ``|p + v τ|² = R²``.
* disc–rectangle: ``M`` is the rectangle with rounded corners of radius ``r``, the union of two
  boxes (half-sizes ``(l + r, w)`` and ``(l, w + r)``) and four corner discs. A ray starting
  outside a union enters it when it enters the first of its parts, so TTC is the minimum of
  two slab intersections and four quadratics, computed in the rectangle's frame.
* rectangle–rectangle: ``M`` is a convex octagon whose edge normals are the two rectangles' axes.
  A convex polygon is the intersection of the slabs ``|n · x| <= h_M(n)`` over its edge normals
  ``n``, with the support ``h_M(n) = l_A|n·u_A| + w_A|n·n_A| + l_B|n·u_B| + w_B|n·n_B|`` (the
  separating-axis theorem). Each slab gives an interval of ``τ``; the ray is inside ``M`` on the
  intersection of the four intervals, and TTC is its start.

Every case is closed form (no iteration, no sampling): the result is exact up to floating point
(about 1e-12 s for road-user scales). Results: ``inf`` when the footprints never touch (including
zero relative velocity while apart), ``0`` when they overlap now. All functions are vectorised
over N pairs (pairs × time steps flattened) and return new (N,) arrays; N may be 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from ._types import BoolArray, FloatArray

#: Relative velocity components below this (m/s) are treated as zero (a parallel ray).
_EPS_V = 1e-9
#: Footprints are grown by this much (m) to find where two touching rectangles meet.
_CONTACT_GROW_M = 0.01


@dataclass(frozen=True, eq=False)
class Footprints:
    """N footprints. Discs use ``half_length == half_width == radius``.

    Attributes:
        is_disc: (N,) bool.
        half_length: (N,) metres along the heading (a disc's radius).
        half_width: (N,) metres across the heading (a disc's radius).
        heading: (N,) radians, 0 = east, counter-clockwise (ignored for discs).
    """

    is_disc: BoolArray
    half_length: FloatArray
    half_width: FloatArray
    heading: FloatArray

    FIELDS: ClassVar[tuple[str, ...]] = ("is_disc", "half_length", "half_width", "heading")

    def __len__(self) -> int:
        return len(self.is_disc)

    def take(self, index: np.ndarray | slice) -> Footprints:
        """The footprints at ``index`` (fancy index, mask or slice)."""
        return Footprints(self.is_disc[index], self.half_length[index], self.half_width[index], self.heading[index])

    @property
    def bounding_radius(self) -> FloatArray:
        """(N,) radius of the smallest centred disc that contains each footprint (m)."""
        return np.where(self.is_disc, self.half_length, np.hypot(self.half_length, self.half_width))

    @classmethod
    def discs(cls, radius: FloatArray | float, n: int | None = None) -> Footprints:
        """Discs of the given radius (m); ``n`` repeats a scalar."""
        r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,) if n is not None else np.shape(radius))
        r = np.array(r, dtype=np.float64)
        return cls(np.ones(len(r), dtype=bool), r, r.copy(), np.zeros(len(r)))

    @classmethod
    def rectangles(
        cls, length: FloatArray | float, width: FloatArray | float, heading: FloatArray | float, n: int | None = None
    ) -> Footprints:
        """Rectangles of full ``length`` × ``width`` (m) oriented at ``heading`` (radians)."""
        shape = (n,) if n is not None else np.broadcast_shapes(np.shape(length), np.shape(width), np.shape(heading))
        hl = np.array(np.broadcast_to(np.asarray(length, dtype=np.float64) / 2, shape), dtype=np.float64)
        hw = np.array(np.broadcast_to(np.asarray(width, dtype=np.float64) / 2, shape), dtype=np.float64)
        h = np.array(np.broadcast_to(np.asarray(heading, dtype=np.float64), shape), dtype=np.float64)
        return cls(np.zeros(len(hl), dtype=bool), hl, hw, h)

    @classmethod
    def concat(cls, parts: list[Footprints]) -> Footprints:
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in cls.FIELDS))


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.asarray(a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1], dtype=np.float64)


def _slab(s: FloatArray, r: FloatArray, h: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Interval of τ with ``|s + r τ| <= h`` (empty: lo = +inf, hi = -inf)."""
    still = np.abs(r) < _EPS_V
    safe = np.where(still, 1.0, r)
    t1, t2 = (-h - s) / safe, (h - s) / safe
    inside = np.abs(s) <= h
    lo = np.where(still, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    hi = np.where(still, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return lo, hi


def _first_entry(enter: FloatArray, exit_: FloatArray) -> FloatArray:
    """Start of ``[enter, exit]`` clipped to τ >= 0, or inf if it is empty or in the past."""
    return np.where((enter <= exit_) & (exit_ >= 0.0), np.maximum(enter, 0.0), np.inf)


def ttc_disc_disc(rel_pos: FloatArray, rel_vel: FloatArray, radius: FloatArray | float) -> FloatArray:
    """First τ >= 0 with ``|rel_pos + rel_vel τ| <= radius``.

    Args:
        rel_pos: (N, 2) centre of B minus centre of A (m).
        rel_vel: (N, 2) velocity of B minus velocity of A (m/s).
        radius: (N,) or scalar, ``r_A + r_B`` (m).

    Returns:
        (N,) seconds; 0 if overlapping now, inf if never touching.
    """
    p, v = np.asarray(rel_pos, dtype=np.float64), np.asarray(rel_vel, dtype=np.float64)
    a, b = _dot(v, v), _dot(p, v)
    c = _dot(p, p) - np.asarray(radius, dtype=np.float64) ** 2
    disc = b * b - a * c
    hit = (b < 0) & (disc >= 0)
    # c / (-b + sqrt(disc)) is the smaller root (-b - sqrt(disc)) / a without cancellation.
    tau = np.where(hit, c / np.where(hit, -b + np.sqrt(np.maximum(disc, 0.0)), 1.0), np.inf)
    return np.asarray(np.where(c <= 0, 0.0, tau), dtype=np.float64)


def _to_frame(vec: FloatArray, heading: FloatArray) -> FloatArray:
    """World vectors (N, 2) expressed in frames rotated by ``heading`` (N,)."""
    cos, sin = np.cos(heading), np.sin(heading)
    return np.stack([vec[:, 0] * cos + vec[:, 1] * sin, -vec[:, 0] * sin + vec[:, 1] * cos], axis=1)


def ttc_disc_rect(
    rel_pos: FloatArray,
    rel_vel: FloatArray,
    radius: FloatArray | float,
    half_length: FloatArray | float,
    half_width: FloatArray | float,
    heading: FloatArray | float,
) -> FloatArray:
    """First contact of a moving disc with a rectangle at rest.

    Args:
        rel_pos: (N, 2) disc centre minus rectangle centre (m).
        rel_vel: (N, 2) disc velocity minus rectangle velocity (m/s).
        radius: (N,) disc radius (m).
        half_length, half_width: (N,) rectangle half-sizes (m); heading: (N,) radians.

    Returns:
        (N,) seconds; 0 if overlapping now, inf if never touching.
    """
    p = np.asarray(rel_pos, dtype=np.float64).reshape(-1, 2)
    n = len(p)
    r, hl, hw, h = (
        np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)) for a in (radius, half_length, half_width, heading)
    )
    q = _to_frame(p, h)
    w = _to_frame(np.asarray(rel_vel, dtype=np.float64).reshape(-1, 2), h)
    best = np.full(n, np.inf)
    for ex, ey in ((hl + r, hw), (hl, hw + r)):
        lo_x, hi_x = _slab(q[:, 0], w[:, 0], ex)
        lo_y, hi_y = _slab(q[:, 1], w[:, 1], ey)
        best = np.minimum(best, _first_entry(np.maximum(lo_x, lo_y), np.minimum(hi_x, hi_y)))
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            corner = np.stack([sx * hl, sy * hw], axis=1)
            best = np.minimum(best, ttc_disc_disc(q - corner, w, r))
    return best


def ttc_rect_rect(
    rel_pos: FloatArray,
    rel_vel: FloatArray,
    a_half_length: FloatArray | float,
    a_half_width: FloatArray | float,
    a_heading: FloatArray | float,
    b_half_length: FloatArray | float,
    b_half_width: FloatArray | float,
    b_heading: FloatArray | float,
) -> FloatArray:
    """First contact of two rectangles (separating axes over the relative motion).

    Args:
        rel_pos: (N, 2) centre of B minus centre of A (m).
        rel_vel: (N, 2) velocity of B minus velocity of A (m/s).
        a_half_length, a_half_width, a_heading: (N,) rectangle A (m, m, radians); same for B.

    Returns:
        (N,) seconds; 0 if overlapping now, inf if never touching.
    """
    p = np.asarray(rel_pos, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(rel_vel, dtype=np.float64).reshape(-1, 2)
    n = len(p)
    la, wa, ha, lb, wb, hb = (
        np.broadcast_to(np.asarray(a, dtype=np.float64), (n,))
        for a in (a_half_length, a_half_width, a_heading, b_half_length, b_half_width, b_heading)
    )
    ua = np.stack([np.cos(ha), np.sin(ha)], axis=1)
    na = np.stack([-ua[:, 1], ua[:, 0]], axis=1)
    ub = np.stack([np.cos(hb), np.sin(hb)], axis=1)
    nb = np.stack([-ub[:, 1], ub[:, 0]], axis=1)
    enter, exit_ = np.full(n, -np.inf), np.full(n, np.inf)
    for axis in (ua, na, ub, nb):
        support = (
            la * np.abs(_dot(axis, ua))
            + wa * np.abs(_dot(axis, na))
            + lb * np.abs(_dot(axis, ub))
            + wb * np.abs(_dot(axis, nb))
        )
        lo, hi = _slab(_dot(axis, p), _dot(axis, v), support)
        enter, exit_ = np.maximum(enter, lo), np.minimum(exit_, hi)
    return _first_entry(enter, exit_)


def ttc_point(rel_pos: FloatArray, rel_vel: FloatArray) -> FloatArray:
    """Point-based TTC for comparison: distance over closing speed of the reference points.

    ``TTC = d / (-ḋ)`` with ``d = |p|`` and ``ḋ = p · v / d`` (the rate at which the distance
    between the two reference points shrinks), the nearest-point TTC of Mohamed & Ahmed (2025).
    It ignores the footprints and assumes the distance keeps shrinking at the current rate, so it
    is finite whenever the points approach, on a collision course or not.

    Args:
        rel_pos: (N, 2) reference point of B minus that of A (m); rel_vel: (N, 2) m/s.

    Returns:
        (N,) seconds; inf when not approaching; 0 when the points coincide.
    """
    p, v = np.asarray(rel_pos, dtype=np.float64), np.asarray(rel_vel, dtype=np.float64)
    d = np.sqrt(_dot(p, p))
    rate = _dot(p, v) / np.where(d > 0, d, 1.0)
    tau = np.where(rate < -_EPS_V, d / np.where(rate < -_EPS_V, -rate, 1.0), np.inf)
    return np.asarray(np.where(d == 0, 0.0, tau), dtype=np.float64)


def ttc(
    pos_a: FloatArray, vel_a: FloatArray, fp_a: Footprints, pos_b: FloatArray, vel_b: FloatArray, fp_b: Footprints
) -> FloatArray:
    """TTC with extents for N pairs of footprints of any kind (dispatches to the exact solvers).

    Args:
        pos_a, vel_a: (N, 2) centres (m) and velocities (m/s) of the first footprints.
        fp_a: their N footprints; ``pos_b, vel_b, fp_b`` likewise.

    Returns:
        (N,) seconds; 0 when overlapping now, inf when they never touch.
    """
    p = np.asarray(pos_b, dtype=np.float64).reshape(-1, 2) - np.asarray(pos_a, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(vel_b, dtype=np.float64).reshape(-1, 2) - np.asarray(vel_a, dtype=np.float64).reshape(-1, 2)
    out = np.full(len(p), np.inf)
    da, db = fp_a.is_disc, fp_b.is_disc
    m = da & db
    if m.any():
        out[m] = ttc_disc_disc(p[m], v[m], fp_a.half_length[m] + fp_b.half_length[m])
    m = ~da & db
    if m.any():
        out[m] = ttc_disc_rect(
            p[m], v[m], fp_b.half_length[m], fp_a.half_length[m], fp_a.half_width[m], fp_a.heading[m]
        )
    m = da & ~db
    if m.any():
        out[m] = ttc_disc_rect(
            -p[m], -v[m], fp_a.half_length[m], fp_b.half_length[m], fp_b.half_width[m], fp_b.heading[m]
        )
    m = ~da & ~db
    if m.any():
        out[m] = ttc_rect_rect(
            p[m],
            v[m],
            fp_a.half_length[m],
            fp_a.half_width[m],
            fp_a.heading[m],
            fp_b.half_length[m],
            fp_b.half_width[m],
            fp_b.heading[m],
        )
    return out


def overlapping(pos_a: FloatArray, fp_a: Footprints, pos_b: FloatArray, fp_b: Footprints) -> BoolArray:
    """(N,) whether the footprints overlap or touch (closed shapes) where they stand.

    The static counterparts of the TTC solvers: disc–disc by the distance of the centres,
    disc–rectangle by the distance from the disc centre to the rectangle, rectangle–rectangle by
    the separating-axis theorem on the four axes.
    """
    p = np.asarray(pos_b, dtype=np.float64).reshape(-1, 2) - np.asarray(pos_a, dtype=np.float64).reshape(-1, 2)
    out = np.zeros(len(p), dtype=bool)
    da, db = fp_a.is_disc, fp_b.is_disc
    m = da & db
    if m.any():
        out[m] = _dot(p[m], p[m]) <= (fp_a.half_length[m] + fp_b.half_length[m]) ** 2
    for m, sign, disc, rect in ((~da & db, 1.0, fp_b, fp_a), (da & ~db, -1.0, fp_a, fp_b)):
        if m.any():
            q = _to_frame(sign * p[m], rect.heading[m])
            gx = np.maximum(np.abs(q[:, 0]) - rect.half_length[m], 0.0)
            gy = np.maximum(np.abs(q[:, 1]) - rect.half_width[m], 0.0)
            out[m] = gx * gx + gy * gy <= disc.half_length[m] ** 2
    m = ~da & ~db
    if m.any():
        pm, la, wa, lb, wb = p[m], fp_a.half_length[m], fp_a.half_width[m], fp_b.half_length[m], fp_b.half_width[m]
        ca, sa = np.cos(fp_a.heading[m]), np.sin(fp_a.heading[m])
        cb, sb = np.cos(fp_b.heading[m]), np.sin(fp_b.heading[m])
        # Axis cosines between the rectangles: |u_a.u_b| = |n_a.n_b| = |cos d|, |u_a.n_b| = |sin d|.
        cos_d = np.abs(ca * cb + sa * sb)
        sin_d = np.abs(sa * cb - ca * sb)
        ok = np.abs(pm[:, 0] * ca + pm[:, 1] * sa) <= la + lb * cos_d + wb * sin_d
        ok &= np.abs(-pm[:, 0] * sa + pm[:, 1] * ca) <= wa + lb * sin_d + wb * cos_d
        ok &= np.abs(pm[:, 0] * cb + pm[:, 1] * sb) <= lb + la * cos_d + wa * sin_d
        ok &= np.abs(-pm[:, 0] * sb + pm[:, 1] * cb) <= wb + la * sin_d + wa * cos_d
        out[m] = ok
    return out


class Placed(NamedTuple):
    """One footprint at one place: centre (m), kind, half-sizes (m), heading (radians)."""

    x: float
    y: float
    is_disc: bool
    half_length: float
    half_width: float
    heading: float


def placed(pos: FloatArray, fp: Footprints, i: int, pos_index: int | None = None) -> Placed:
    """Footprint ``i`` of ``fp`` centred at ``pos[i]`` (or at ``pos[pos_index]``), pos (N, 2)."""
    k = i if pos_index is None else pos_index
    return Placed(
        float(pos[k, 0]),
        float(pos[k, 1]),
        bool(fp.is_disc[i]),
        float(fp.half_length[i]),
        float(fp.half_width[i]),
        float(fp.heading[i]),
    )


def corners(shape: Placed, grow: float = 0.0) -> FloatArray:
    """(4, 2) corners of a rectangle, counter-clockwise, each side moved out by ``grow`` (m)."""
    c, s = np.cos(shape.heading), np.sin(shape.heading)
    local = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) * [
        shape.half_length + grow,
        shape.half_width + grow,
    ]
    return np.column_stack([shape.x + local[:, 0] * c - local[:, 1] * s, shape.y + local[:, 0] * s + local[:, 1] * c])


def _inside(points: FloatArray, rect: Placed, grow: float) -> BoolArray:
    """(n,) whether ``points`` (n, 2) lie in ``rect`` grown by ``grow`` metres."""
    c, s = np.cos(rect.heading), np.sin(rect.heading)
    dx, dy = points[:, 0] - rect.x, points[:, 1] - rect.y
    return np.asarray(
        (np.abs(dx * c + dy * s) <= rect.half_length + grow) & (np.abs(-dx * s + dy * c) <= rect.half_width + grow)
    )


def contact_point(a: Placed, b: Placed) -> tuple[float, float]:
    """Where two touching (or overlapping) footprints meet, in plan metres.

    * disc–disc: the point on the line of centres at ``r_A`` from A's centre (scaled when
      they overlap).
    * disc–rectangle: the point of the rectangle nearest the disc centre (the disc centre when it
      lies inside the rectangle).
    * rectangle–rectangle: the mean of the corners of either rectangle that lie in the other
      (grown by 1 cm): the touching corner for a corner-to-side contact, the middle of the shared
      segment for side-to-side contact, and the middle of the corners inside when they overlap.
    """
    if a.is_disc and b.is_disc:
        share = a.half_length / max(a.half_length + b.half_length, 1e-12)
        return a.x + (b.x - a.x) * share, a.y + (b.y - a.y) * share
    if a.is_disc or b.is_disc:
        disc, rect = (a, b) if a.is_disc else (b, a)
        c, s = np.cos(rect.heading), np.sin(rect.heading)
        dx, dy = disc.x - rect.x, disc.y - rect.y
        lx = float(np.clip(dx * c + dy * s, -rect.half_length, rect.half_length))
        ly = float(np.clip(-dx * s + dy * c, -rect.half_width, rect.half_width))
        return rect.x + lx * c - ly * s, rect.y + lx * s + ly * c
    ca, cb = corners(a), corners(b)
    touching = np.vstack([ca[_inside(ca, b, _CONTACT_GROW_M)], cb[_inside(cb, a, _CONTACT_GROW_M)]])
    if not len(touching):  # crossing edges with no corner inside: the midpoint of the centres
        return (a.x + b.x) / 2.0, (a.y + b.y) / 2.0
    # A corner of each at the same place (equal-width sides in contact) counts once.
    touching = np.unique(np.round(touching / _CONTACT_GROW_M), axis=0) * _CONTACT_GROW_M
    return float(touching[:, 0].mean()), float(touching[:, 1].mean())
