"""Time to collision of footprints: hand-computed tables and an independent brute-force oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.measures import Footprints, contact_point, overlapping, ttc, ttc_point
from core.measures.ttc import Placed, corners, ttc_disc_disc, ttc_disc_rect, ttc_rect_rect

INF = math.inf


# (relative position, relative velocity, R = r_A + r_B, TTC by hand)
DISC_DISC = [
    # Head-on along x: the gap 10 - 1 closes at 2 m/s.
    ((10.0, 0.0), (-2.0, 0.0), 1.0, (10 - 1) / 2),
    # Along the diagonal 3-4-5: distance 5, radius 1, closing at 5 m/s.
    ((3.0, 4.0), (-3.0, -4.0), 1.0, (5 - 1) / 5),
    # Offset 1.5 > R: passes beside.
    ((10.0, 1.5), (-2.0, 0.0), 1.0, INF),
    # Offset exactly R: grazes at x = 0, after 10 / 2 s.
    ((10.0, 1.0), (-2.0, 0.0), 1.0, 5.0),
    # Already overlapping.
    ((0.5, 0.0), (-2.0, 0.0), 1.0, 0.0),
    # Moving apart.
    ((5.0, 0.0), (1.0, 0.0), 1.0, INF),
    # Not moving relative to each other, apart.
    ((5.0, 0.0), (0.0, 0.0), 1.0, INF),
]


@pytest.mark.parametrize(("p", "v", "radius", "expected"), DISC_DISC)
def test_disc_disc_ttc_matches_the_hand_computed_table(p, v, radius, expected) -> None:
    assert ttc_disc_disc(np.array([p]), np.array([v]), radius)[0] == pytest.approx(expected, abs=1e-9)


# Rectangle at the origin, half-length 2 (along its heading), half-width 1; disc radius 0.5.
# (disc centre - rectangle centre, disc velocity - rectangle velocity, rectangle heading deg, TTC)
DISC_RECT = [
    # Front face x = 2: the disc's edge (10 - 0.5) reaches 2 at 4 m/s.
    ((10.0, 0.0), (-4.0, 0.0), 0.0, (10 - 0.5 - 2) / 4),
    # Side face y = 1 from above at 2 m/s.
    ((0.0, 5.0), (0.0, -2.0), 0.0, (5 - 0.5 - 1) / 2),
    # Straight at the corner (2, 1) along the diagonal: centre-to-corner 3*sqrt(2), closing
    # sqrt(2) m/s, contact at distance 0.5 from the corner: (3 sqrt2 - 0.5) / sqrt2 = 3 - 0.5/sqrt2.
    ((5.0, 4.0), (-1.0, -1.0), 0.0, 3 - 0.5 / math.sqrt(2)),
    # Passing 1.6 m from the axis > half-width + radius = 1.5: no contact.
    ((10.0, 1.6), (-4.0, 0.0), 0.0, INF),
    # The rectangle turned 90°: its half-width (1) now faces the disc: (10 - 0.5 - 1) / 4.
    ((10.0, 0.0), (-4.0, 0.0), 90.0, (10 - 0.5 - 1) / 4),
    # Overlapping now.
    ((1.0, 0.0), (-4.0, 0.0), 0.0, 0.0),
]


@pytest.mark.parametrize(("p", "v", "heading", "expected"), DISC_RECT)
def test_disc_rectangle_ttc_matches_the_hand_computed_table(p, v, heading, expected) -> None:
    got = ttc_disc_rect(np.array([p]), np.array([v]), 0.5, 2.0, 1.0, math.radians(heading))[0]
    assert got == pytest.approx(expected, abs=1e-9)


# A: half-sizes (2, 1) at the origin heading 0 unless stated. (p = B - A, v = vB - vA, B's half
# sizes and heading in degrees, A's heading, TTC by hand)
RECT_RECT = [
    # Rear-end in line: gap between A's front (2) and B's rear (10 - 2) is 6, closing at 3 m/s.
    ((10.0, 0.0), (-3.0, 0.0), (2.0, 1.0), 0.0, 0.0, (10 - 2 - 2) / 3),
    # Right angles: B heads north. Slabs |20 - 10τ| <= 2 + 1 -> [1.7, 2.3] and
    # |-22 + 10τ| <= 1 + 2 -> [1.9, 2.5]; they intersect from 1.9.
    ((20.0, -22.0), (-10.0, 10.0), (2.0, 1.0), 90.0, 0.0, 1.9),
    # A 2 x 2 square turned 45° approaches a 2 x 2 square: its corner (sqrt 2 from its centre)
    # meets the face x = 1 when the centre is at 1 + sqrt 2.
    ((10.0, 0.0), (-1.0, 0.0), (1.0, 1.0), 45.0, None, 10 - 1 - math.sqrt(2)),
    # Side by side 2.5 m apart, widths 1 + 1 = 2 < 2.5: parallel, never touching.
    ((10.0, 2.5), (-3.0, 0.0), (2.0, 1.0), 0.0, 0.0, INF),
    # Overlapping now.
    ((3.0, 0.5), (-3.0, 0.0), (2.0, 1.0), 0.0, 0.0, 0.0),
]


@pytest.mark.parametrize(("p", "v", "b_half", "b_heading", "a_heading", "expected"), RECT_RECT)
def test_rectangle_rectangle_ttc_matches_the_hand_computed_table(p, v, b_half, b_heading, a_heading, expected) -> None:
    a_half = (1.0, 1.0) if a_heading is None else (2.0, 1.0)
    got = ttc_rect_rect(
        np.array([p]), np.array([v]), *a_half, math.radians(a_heading or 0.0), *b_half, math.radians(b_heading)
    )[0]
    assert got == pytest.approx(expected, abs=1e-9)


POINT = [
    ((10.0, 0.0), (-2.0, 0.0), 5.0),
    # Distance sqrt(125), closing rate p.v / |p| = -20 / sqrt(125): TTC = 125 / 20.
    ((10.0, 5.0), (-2.0, 0.0), 125 / 20),
    ((10.0, 0.0), (2.0, 0.0), INF),
    ((0.0, 0.0), (2.0, 0.0), 0.0),
]


@pytest.mark.parametrize(("p", "v", "expected"), POINT)
def test_point_ttc_is_distance_over_closing_speed(p, v, expected) -> None:
    assert ttc_point(np.array([p]), np.array([v]))[0] == pytest.approx(expected, abs=1e-9)


def test_the_solvers_accept_the_empty_case() -> None:
    empty = np.zeros((0, 2))
    assert ttc_disc_disc(empty, empty, np.zeros(0)).shape == (0,)
    assert ttc_disc_rect(empty, empty, np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0)).shape == (0,)
    assert ttc(empty, empty, Footprints.discs(np.zeros(0)), empty, empty, Footprints.discs(np.zeros(0))).shape == (0,)
    assert overlapping(empty, Footprints.discs(np.zeros(0)), empty, Footprints.discs(np.zeros(0))).shape == (0,)


# ---- An independent oracle: distances between shapes, computed without slabs or quadratics ----


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    s = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.hypot(*(p - (a + s * ab))))


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    def side(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    return side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0


def _inside(p: np.ndarray, poly: np.ndarray) -> bool:
    def cross(u: np.ndarray, w: np.ndarray) -> float:
        return float(u[0] * w[1] - u[1] * w[0])

    return all(cross(poly[(k + 1) % 4] - poly[k], p - poly[k]) >= 0 for k in range(4))


def oracle_distance(a: Placed, b: Placed) -> float:
    """Distance between two footprints (0 if they overlap), from corners, edges and centres."""
    if a.is_disc and b.is_disc:
        return max(0.0, math.hypot(a.x - b.x, a.y - b.y) - a.half_length - b.half_length)
    if a.is_disc or b.is_disc:
        disc, rect = (a, b) if a.is_disc else (b, a)
        poly, c = corners(rect), np.array([disc.x, disc.y])
        if _inside(c, poly):
            return 0.0
        return max(0.0, min(_segment_distance(c, poly[k], poly[(k + 1) % 4]) for k in range(4)) - disc.half_length)
    pa, pb = corners(a), corners(b)
    if any(_inside(p, pb) for p in pa) or any(_inside(p, pa) for p in pb):
        return 0.0
    if any(_segments_cross(pa[i], pa[(i + 1) % 4], pb[j], pb[(j + 1) % 4]) for i in range(4) for j in range(4)):
        return 0.0
    return min(
        min(_segment_distance(p, pb[k], pb[(k + 1) % 4]) for p in pa for k in range(4)),
        min(_segment_distance(p, pa[k], pa[(k + 1) % 4]) for p in pb for k in range(4)),
    )


shape = st.tuples(st.booleans(), st.floats(0.2, 3.0), st.floats(0.2, 1.5), st.floats(-math.pi, math.pi))
coord = st.floats(-15, 15)
speed = st.floats(-10, 10)


def _placed(kind: tuple[bool, float, float, float], x: float, y: float) -> Placed:
    disc, hl, hw, h = kind
    return Placed(x, y, disc, min(hl, 0.5) if disc else hl, min(hl, 0.5) if disc else hw, h)


@settings(max_examples=120, deadline=None, derandomize=True, database=None)
@given(shape, shape, coord, coord, coord, coord, speed, speed, speed, speed)
def test_the_exact_ttc_is_the_first_time_the_oracle_sees_the_shapes_touch(
    sa, sb, xa, ya, xb, yb, vxa, vya, vxb, vyb
) -> None:
    a, b = _placed(sa, xa, ya), _placed(sb, xb, yb)
    fa = Footprints(np.array([a.is_disc]), np.array([a.half_length]), np.array([a.half_width]), np.array([a.heading]))
    fb = Footprints(np.array([b.is_disc]), np.array([b.half_length]), np.array([b.half_width]), np.array([b.heading]))
    va, vb = np.array([[vxa, vya]]), np.array([[vxb, vyb]])
    tau = float(ttc(np.array([[xa, ya]]), va, fa, np.array([[xb, yb]]), vb, fb)[0])
    # Symmetric in A and B.
    assert float(ttc(np.array([[xb, yb]]), vb, fb, np.array([[xa, ya]]), va, fa)[0]) == pytest.approx(tau, abs=1e-9)

    def at(s: float) -> float:
        return oracle_distance(a._replace(x=xa + vxa * s, y=ya + vya * s), b._replace(x=xb + vxb * s, y=yb + vyb * s))

    horizon = 8.0
    grid = np.linspace(0.0, horizon, 161)
    if math.isfinite(tau) and tau <= horizon:
        assert at(tau) <= 1e-6  # touching at the TTC
        assert all(at(s) > 0 for s in [*grid[grid < tau - 1e-3], tau - 1e-3] if s >= 0 and tau > 1e-3)  # not before
    else:
        assert all(at(s) > 0 for s in grid)  # the oracle never sees them touch either


def test_touching_rectangles_meet_in_the_middle_of_their_shared_side() -> None:
    # A spans x in [-3, 1], y in [-1, 1]; B (heading north) spans x in [-1, 1], y in [-5, -1]:
    # they share the segment y = -1, x from -1 to 1, whose middle is (0, -1).
    a = Placed(-1.0, 0.0, False, 2.0, 1.0, 0.0)
    b = Placed(0.0, -3.0, False, 2.0, 1.0, math.pi / 2)
    assert contact_point(a, b) == pytest.approx((0.0, -1.0), abs=0.01)


def test_a_disc_touching_a_rectangle_meets_it_at_the_nearest_point_of_the_rectangle() -> None:
    rect = Placed(0.0, 0.0, False, 2.0, 1.0, 0.0)
    disc = Placed(2.3, 0.4, True, 0.3, 0.3, 0.0)
    assert contact_point(disc, rect) == pytest.approx((2.0, 0.4))
