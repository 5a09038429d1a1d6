"""Post-encroachment time from the footprints' swept paths.

Definition. The *conflict area* is the set of plan points covered by both road users' footprints
at some time (the intersection of their swept paths). For a point ``q`` of it, let A cover ``q``
during ``[in_A(q), out_A(q)]`` and B during ``[in_B(q), out_B(q)]``. If A is there first,
``PET(q) = in_B(q) - out_A(q)``: the time between the first road user leaving the point and the
second arriving. The interaction's PET is the minimum over the conflict area,
``PET = min_q PET(q)`` — SSAM's "minimum time between when the first vehicle last occupied a
position and the second vehicle subsequently arrived at the same position". It is never
negative: if both cover a point at the same time, PET is 0 (a collision, or overlapping tracks).
It is undefined (inf) when the swept paths do not intersect within ``max_pet`` of each other.

Method. ``min_q PET(q)`` equals ``min |t_j - t_i|`` over the pairs of times at which A's
footprint at ``t_i`` and B's at ``t_j`` overlap (a point shared by A(t_i) and B(t_j) has
``out_A >= t_i`` and ``in_B <= t_j``, and the minimising point is attained at its entry and exit
times). Steps:

1. A road user standing still (speed < 0.2 m/s over consecutive samples) covers the same
   footprint throughout: such a run becomes one footprint (at the run's mean position) with the
   time interval ``[first, last]``; a moving sample is an interval of zero length. The gap of two
   intervals is 0 if they intersect, else the time between them.
2. Pairs of A and B intervals whose centres are within the sum of the circumscribed radii are
   found with a KD-tree, and tested exactly for overlap (:func:`~.ttc.overlapping`) in increasing
   order of gap until the first hit, which is the minimum.
3. A gap of 0 is PET 0. Otherwise the best pair is refined: both trajectories are interpolated
   linearly at ``refine`` times the sampling rate over one sample either side of the samples that
   realise the gap, and the smallest ``|t_j - t_i|`` of overlapping interpolated pairs is PET.

Tolerance: ``dt / refine`` for piecewise-linear motion (8 ms at 15 Hz with ``refine = 8``); a
standing road user's footprint is known to within its positional jitter.

:func:`pet_batch` does this for many pairs of road users at once: one KD-tree per class of
reach (metres, rounded up) holds every pair's intervals, each pair's coordinates shifted far from
the others', and the exact tests run in a few vectorised calls.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from ._types import BoolArray, FloatArray, IntArray
from .arrays import expand_ranges, first_per_group
from .ttc import Footprints, contact_point, overlapping, placed


@dataclass(frozen=True)
class PetResult:
    """PET of two road users A and B (seconds, metres).

    Attributes:
        pet: post-encroachment time; inf when their paths share no point within the window.
        first: 0 when A passed the PET point first, 1 when B did, -1 when PET is 0 or undefined.
        t_first_left: time the first road user last covered the PET point (nan if undefined).
        t_second_arrived: time the second first covered it.
        x, y: the PET point (centre of the overlap of the two footprints at those times).
    """

    pet: float
    first: int
    t_first_left: float
    t_second_arrived: float
    x: float
    y: float

    @classmethod
    def undefined(cls) -> PetResult:
        nan = float("nan")
        return cls(float("inf"), -1, nan, nan, nan, nan)


class PetInput(NamedTuple):
    """Samples of two road users A and B.

    ``t_a`` (n,) increasing seconds, ``pos_a`` (n, 2) centres in metres, ``fp_a`` n footprints,
    ``speed_a`` (n,) m/s or None (then no standing runs are merged); the same for B (m samples).
    """

    t_a: FloatArray
    pos_a: FloatArray
    fp_a: Footprints
    t_b: FloatArray
    pos_b: FloatArray
    fp_b: Footprints
    speed_a: FloatArray | None = None
    speed_b: FloatArray | None = None


#: Below this speed (m/s) consecutive samples are one standing footprint.
STANDING_SPEED = 0.2


def post_encroachment_time(
    t_a: FloatArray,
    pos_a: FloatArray,
    fp_a: Footprints,
    t_b: FloatArray,
    pos_b: FloatArray,
    fp_b: Footprints,
    *,
    max_pet: float,
    refine: int = 8,
    speed_a: FloatArray | None = None,
    speed_b: FloatArray | None = None,
) -> PetResult:
    """PET of A and B from their samples (see the module docstring and :class:`PetInput`).

    Args:
        max_pet: largest PET searched (s).
        refine: interpolation factor of the refinement.
    """
    item = PetInput(t_a, pos_a, fp_a, t_b, pos_b, fp_b, speed_a, speed_b)
    return pet_batch([item], max_pet=max_pet, refine=refine)[0]


@dataclass(frozen=True, eq=False)
class _Intervals:
    """Merged samples of one side of many items: (E,) each; ``fp`` has E footprints."""

    item: IntArray
    lo: FloatArray
    hi: FloatArray
    pos: FloatArray
    fp: Footprints
    src_lo: IntArray
    src_hi: IntArray


def _intervals(items: Sequence[PetInput], live: Sequence[int], side: str) -> _Intervals:
    parts = []
    for c in live:
        it = items[c]
        t, pos, fp, speed = (
            (it.t_a, it.pos_a, it.fp_a, it.speed_a) if side == "a" else (it.t_b, it.pos_b, it.fp_b, it.speed_b)
        )
        n = len(t)
        standing = np.zeros(n, dtype=bool) if speed is None else np.asarray(speed) < STANDING_SPEED
        start = np.ones(n, dtype=bool)
        start[1:] = ~(standing[1:] & standing[:-1])
        first = np.flatnonzero(start)
        last = np.concatenate([first[1:], [n]]) - 1
        count = last - first + 1
        mean = np.column_stack([np.add.reduceat(pos[:, 0], first), np.add.reduceat(pos[:, 1], first)]) / count[:, None]
        parts.append((np.full(len(first), c), t[first], t[last], mean, fp.take(first), first, last))
    return _Intervals(
        item=np.concatenate([p[0] for p in parts]).astype(np.int64),
        lo=np.concatenate([p[1] for p in parts]),
        hi=np.concatenate([p[2] for p in parts]),
        pos=np.concatenate([p[3] for p in parts]),
        fp=Footprints.concat([p[4] for p in parts]),
        src_lo=np.concatenate([p[5] for p in parts]).astype(np.int64),
        src_hi=np.concatenate([p[6] for p in parts]).astype(np.int64),
    )


def _gap(a: _Intervals, i: IntArray, b: _Intervals, j: IntArray) -> FloatArray:
    """(M,) time between intervals ``a[i]`` and ``b[j]``; 0 where they intersect."""
    return np.asarray(np.maximum(0.0, np.maximum(b.lo[j] - a.hi[i], a.lo[i] - b.hi[j])), dtype=np.float64)


def _close_pairs(
    a: _Intervals, b: _Intervals, items: Sequence[PetInput], live: Sequence[int]
) -> tuple[IntArray, IntArray]:
    """Interval pairs of the same item whose centres are within the sum of circumscribed radii."""
    reach_a = np.zeros(len(items))
    reach_b = np.zeros(len(items))
    np.maximum.at(reach_a, a.item, a.fp.bounding_radius)
    np.maximum.at(reach_b, b.item, b.fp.bounding_radius)
    bucket = np.ceil(reach_a + reach_b)
    extent = max(float(np.ptp(a.pos[:, 0])), float(np.ptp(b.pos[:, 0])), 1.0)
    spacing = extent + 4.0 * float(bucket.max()) + 10.0
    out_i, out_j = [], []
    for radius in np.unique(bucket[list(live)]):
        in_a = np.flatnonzero(bucket[a.item] == radius)
        in_b = np.flatnonzero(bucket[b.item] == radius)
        if not len(in_a) or not len(in_b):
            continue
        # Each item's coordinates are shifted by item * spacing along x, so one tree serves all.
        pa = a.pos[in_a] + np.column_stack([a.item[in_a] * spacing, np.zeros(len(in_a))])
        pb = b.pos[in_b] + np.column_stack([b.item[in_b] * spacing, np.zeros(len(in_b))])
        close = cKDTree(pa).sparse_distance_matrix(cKDTree(pb), float(radius), output_type="ndarray")
        i, j = in_a[close["i"]], in_b[close["j"]]
        keep = (a.item[i] == b.item[j]) & (close["v"] <= a.fp.bounding_radius[i] + b.fp.bounding_radius[j])
        out_i.append(i[keep])
        out_j.append(j[keep])
    empty = np.zeros(0, dtype=np.int64)
    return (np.concatenate(out_i) if out_i else empty), (np.concatenate(out_j) if out_j else empty)


def _first_hit(group: IntArray, gap: FloatArray, test: Callable[[IntArray], BoolArray], n_groups: int) -> IntArray:
    """(n_groups,) index of the smallest-``gap`` element of each group that passes ``test``.

    Elements are tested in rounds by rank of ``gap`` within their group (64, then 256, 1024, …
    more per round), and a group drops out at its first hit: the first hit in increasing ``gap``
    is the group's minimum, and most groups hit within their first few candidates.
    """
    best = np.full(n_groups, -1, dtype=np.int64)
    if not len(group):
        return best
    order = np.lexsort((gap, group))
    g = group[order]
    first = np.concatenate([[0], np.flatnonzero(g[1:] != g[:-1]) + 1])
    rank = np.arange(len(g)) - np.repeat(first, np.diff(np.concatenate([first, [len(g)]])))
    lo, width = 0, 64
    open_ = np.ones(n_groups, dtype=bool)
    while True:
        sel = np.flatnonzero((rank >= lo) & (rank < lo + width) & open_[g])
        if not len(sel):
            break
        hit_idx = sel[test(order[sel])]
        if len(hit_idx):  # the first hit per group (sel is ordered by group, then gap)
            hg = g[hit_idx]
            lead = np.concatenate([[True], hg[1:] != hg[:-1]])
            best[hg[lead]] = order[hit_idx[lead]]
            open_[hg[lead]] = False
        lo, width = lo + width, width * 4
    return best


def _dense(
    t: FloatArray, pos: FloatArray, heading: FloatArray, i: int, refine: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Times, centres and headings over samples ``i - 1 .. i + 1`` at ``refine`` per interval."""
    lo, hi = max(i - 1, 0), min(i + 1, len(t) - 1)
    if hi == lo:
        return t[lo : lo + 1], pos[lo : lo + 1], heading[lo : lo + 1]
    tt = np.linspace(t[lo], t[hi], (hi - lo) * refine + 1)
    ts = t[lo : hi + 1]
    xy = np.column_stack([np.interp(tt, ts, pos[lo : hi + 1, 0]), np.interp(tt, ts, pos[lo : hi + 1, 1])])
    return tt, xy, np.interp(tt, ts, np.unwrap(heading[lo : hi + 1]))


def _result(dt: float, t_a: float, t_b: float, xy: tuple[float, float]) -> PetResult:
    """PET from ``dt = t_b - t_a`` of the realising pair (A at ``t_a``, B at ``t_b``)."""
    first = -1 if dt == 0 else (0 if dt > 0 else 1)
    t_left, t_arrived = (t_a, t_b) if dt >= 0 else (t_b, t_a)
    return PetResult(abs(dt), first, float(t_left), float(t_arrived), xy[0], xy[1])


def pet_batch(items: Sequence[PetInput], *, max_pet: float, refine: int = 8) -> list[PetResult]:
    """:func:`post_encroachment_time` of every item (see the module docstring)."""
    results = [PetResult.undefined() for _ in items]
    live = [c for c, it in enumerate(items) if len(it.t_a) and len(it.t_b)]
    if not live:
        return results
    a, b = _intervals(items, live, "a"), _intervals(items, live, "b")
    i, j = _close_pairs(a, b, items, live)
    gap = _gap(a, i, b, j)
    keep = gap <= max_pet
    i, j, gap = i[keep], j[keep], gap[keep]
    best = _first_hit(
        a.item[i],
        gap,
        lambda sel: overlapping(a.pos[i[sel]], a.fp.take(i[sel]), b.pos[j[sel]], b.fp.take(j[sel])),
        len(items),
    )

    # Refinement, batched: per item, every pair of interpolated A and B states around its best pair.
    refined: list[
        tuple[int, int, int, bool, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int, int]
    ] = []
    for c in (int(v) for v in np.flatnonzero(best >= 0)):
        it, k = items[c], int(best[c])
        ei, ej = int(i[k]), int(j[k])
        if gap[k] == 0:  # footprints overlapping at the same time: PET 0
            when = float(max(a.lo[ei], b.lo[ej]))
            results[c] = _result(0.0, when, when, contact_point(placed(a.pos, a.fp, ei), placed(b.pos, b.fp, ej)))
            continue
        # The samples realising the gap: A's last and B's first if A was there first.
        a_first = bool(b.lo[ej] >= a.hi[ei])
        ia = int(a.src_hi[ei] if a_first else a.src_lo[ei])
        jb = int(b.src_lo[ej] if a_first else b.src_hi[ej])
        refined.append(
            (
                c,
                ei,
                ej,
                a_first,
                *_dense(it.t_a, it.pos_a, it.fp_a.heading, ia, refine),
                *_dense(it.t_b, it.pos_b, it.fp_b.heading, jb, refine),
                ia,
                jb,
            )
        )
    if not refined:
        return results
    n_a = np.array([len(r[4]) for r in refined])
    n_b = np.array([len(r[7]) for r in refined])
    owner, flat = expand_ranges(np.zeros(len(refined), dtype=np.int64), n_a * n_b)
    ii, jj = flat // n_b[owner], flat % n_b[owner]
    off_a = np.concatenate([[0], np.cumsum(n_a)[:-1]])
    off_b = np.concatenate([[0], np.cumsum(n_b)[:-1]])
    ta2, pa2, ha2 = (np.concatenate([r[q] for r in refined]) for q in (4, 5, 6))
    tb2, pb2, hb2 = (np.concatenate([r[q] for r in refined]) for q in (7, 8, 9))
    ga, gb = off_a[owner] + ii, off_b[owner] + jj
    fp_a = Footprints.concat([items[r[0]].fp_a.take(np.array([r[10]])) for r in refined])
    fp_b = Footprints.concat([items[r[0]].fp_b.take(np.array([r[11]])) for r in refined])
    fa2 = Footprints(fp_a.is_disc[owner], fp_a.half_length[owner], fp_a.half_width[owner], ha2[ga])
    fb2 = Footprints(fp_b.is_disc[owner], fp_b.half_length[owner], fp_b.half_width[owner], hb2[gb])
    hit = overlapping(pa2[ga], fa2, pb2[gb], fb2)
    dts = tb2[gb] - ta2[ga]
    best2 = first_per_group(owner[hit], np.abs(dts[hit]), len(refined))
    rows2 = np.flatnonzero(hit)
    for r, (c, ei, ej, a_first, *_rest) in enumerate(refined):
        k = int(best2[r])
        coarse = float(_gap(a, np.array([ei]), b, np.array([ej]))[0])
        if k >= 0 and abs(dts[rows2[k]]) <= coarse:
            m = int(rows2[k])
            xy = contact_point(placed(pa2, fa2, m, int(ga[m])), placed(pb2, fb2, m, int(gb[m])))
            results[c] = _result(float(dts[m]), float(ta2[ga[m]]), float(tb2[gb[m]]), xy)
        else:  # the merged footprints overlapped, the interpolated ones do not: keep the coarse pair
            t_a = float(a.hi[ei] if a_first else a.lo[ei])
            t_b = float(b.lo[ej] if a_first else b.hi[ej])
            results[c] = _result(t_b - t_a, t_a, t_b, contact_point(placed(a.pos, a.fp, ei), placed(b.pos, b.fp, ej)))
    return results
