"""Interactions: pairs of road users within a distance of each other at common times.

An *interaction* is a maximal run of common clock ticks at which two road users of an analysed
kind (pedestrian–vehicle, cyclist–vehicle, vehicle–vehicle by default) have centres at most
``max_distance_m`` apart; ticks further apart than ``max_gap_s`` start a new interaction.

Finding them is not O(n²) over rows. Each track is cut into *pieces* of ``PIECE_ROWS`` rows
(10 s at 15 Hz) with their time span and bounding box. Pieces sorted by start time are swept: a
piece is paired only with the pieces that start before it ends (``searchsorted``), of another
track of an analysed kind, whose bounding boxes come within ``max_distance_m``. Only those piece
pairs are expanded into pair-steps (both tracks' rows at each common tick, found through a dense
tick -> row table), already ordered by track pair and tick, so no sort of pair-steps is needed and
the cost is O(rows + pair-steps of nearby road users).

While pairs are enumerated, each pair-step's TTC with extents is *screened*: a cheap lower bound
(the TTC of the footprints' circumscribed discs) leaves out pair-steps that cannot reach
``candidate_ttc_s``, and only the rest are solved exactly. The interaction keeps its minimum
(``screen_ttc``, inf when above the candidate threshold).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ._types import CATEGORY_NAMES, BoolArray, FloatArray, IntArray
from .arrays import expand_ranges
from .settings import ConflictSettings
from .trajectories import Trajectories
from .ttc import Footprints, ttc, ttc_disc_disc

#: Rows per piece of track for the sweep (10 s at 15 Hz).
PIECE_ROWS = 150
#: Pair-steps processed at once: bounds memory (about 100 bytes each).
CHUNK_PAIR_STEPS = 1_000_000


@dataclass(frozen=True, eq=False)
class Interactions:
    """E interactions, sorted by first track, second track, start.

    Attributes:
        track_a, track_b: (E,) track indices with ``track_a < track_b``.
        start_step, end_step: (E,) first and last clock tick within the distance.
        n_steps: (E,) number of common ticks within the distance.
        min_distance: (E,) smallest centre-to-centre distance (m).
        screen_ttc: (E,) minimum TTC with extents (s) if at most ``candidate_ttc_s``, else inf.
    """

    track_a: IntArray
    track_b: IntArray
    start_step: IntArray
    end_step: IntArray
    n_steps: IntArray
    min_distance: FloatArray
    screen_ttc: FloatArray

    def __len__(self) -> int:
        return len(self.track_a)

    def to_frame(self, traj: Trajectories) -> pd.DataFrame:
        """A table with the tracks' ids and classes and start/end times in seconds."""
        return pd.DataFrame(
            {
                "first_id": traj.track_ids[self.track_a],
                "second_id": traj.track_ids[self.track_b],
                "first_class": traj.track_class[self.track_a],
                "second_class": traj.track_class[self.track_b],
                "t_start": traj.t0 + self.start_step * traj.dt,
                "t_end": traj.t0 + self.end_step * traj.dt,
                "n_steps": self.n_steps,
                "min_distance": self.min_distance,
                "screen_ttc": self.screen_ttc,
            }
        )

    @classmethod
    def empty(cls) -> Interactions:
        i, f = np.zeros(0, dtype=np.int64), np.zeros(0)
        return cls(i, i.copy(), i.copy(), i.copy(), i.copy(), f, f.copy())


def footprints_of(traj: Trajectories, rows: IntArray) -> Footprints:
    """Footprints of the given rows: discs for pedestrians, oriented rectangles otherwise."""
    return Footprints(traj.is_disc[rows], traj.half_length[rows], traj.half_width[rows], traj.heading_rad[rows])


def allowed_kinds(settings: ConflictSettings) -> BoolArray:
    """(3, 3) symmetric: ``allowed[cat_a, cat_b]`` is an analysed pair of categories."""
    allowed = np.zeros((3, 3), dtype=bool)
    for a, b in settings.pair_kinds:
        i, j = CATEGORY_NAMES.index(a), CATEGORY_NAMES.index(b)
        allowed[i, j] = allowed[j, i] = True
    return allowed


def relative_speed(traj: Trajectories, row_a: IntArray, row_b: IntArray, new_run: BoolArray, half: int) -> FloatArray:
    """(M,) relative speed of row pairs, averaged over up to ``half`` pairs either side in the
    same run (``new_run`` marks the first pair of each run; pairs are in tick order within runs).

    The average is of the relative velocity vector (then its length), so jitter averages out
    while a steady approach keeps its speed.
    """
    n = len(row_a)
    if n == 0 or half == 0:
        return np.hypot(traj.vx[row_b] - traj.vx[row_a], traj.vy[row_b] - traj.vy[row_a])
    run = np.cumsum(new_run) - 1
    first = np.flatnonzero(new_run)
    end = np.concatenate([first[1:], [n]])
    idx = np.arange(n)
    lo = np.maximum(idx - half, first[run])
    hi = np.minimum(idx + half + 1, end[run])
    out = []
    for v in (traj.vx[row_b] - traj.vx[row_a], traj.vy[row_b] - traj.vy[row_a]):
        cs = np.concatenate([[0.0], np.cumsum(v)])
        out.append((cs[hi] - cs[lo]) / (hi - lo))
    return np.asarray(np.hypot(*out), dtype=np.float64)


def relative_speed_half_window(traj: Trajectories, settings: ConflictSettings) -> int:
    """Ticks either side of a tick in the relative-speed average (3 at 15 Hz for 0.5 s)."""
    return max(0, round(settings.relative_speed_window_s / traj.dt / 2))


def ttc_gate(
    traj: Trajectories,
    row_a: IntArray,
    row_b: IntArray,
    settings: ConflictSettings,
    *,
    rel_speed: FloatArray | None = None,
) -> BoolArray:
    """(M,) whether TTC is defined for each simultaneous row pair (see :class:`ConflictSettings`).

    Both conditions must hold: the relative speed (``rel_speed`` when given, the 0.5 s average
    of :func:`relative_speed`; else the instantaneous one) is >= ``min_relative_speed_mps``, and
    some road user of the pair that is not a pedestrian moves at >= ``min_moving_speed_mps``.
    """
    rel = np.hypot(traj.vx[row_b] - traj.vx[row_a], traj.vy[row_b] - traj.vy[row_a]) if rel_speed is None else rel_speed
    speed_a = np.where(traj.is_disc[row_a], 0.0, traj.speed[row_a])
    speed_b = np.where(traj.is_disc[row_b], 0.0, traj.speed[row_b])
    return np.asarray(
        (rel >= settings.min_relative_speed_mps) & (np.maximum(speed_a, speed_b) >= settings.min_moving_speed_mps)
    )


def pair_ttc(
    traj: Trajectories,
    row_a: IntArray,
    row_b: IntArray,
    settings: ConflictSettings,
    *,
    below: float | None = None,
    rel_speed: FloatArray | None = None,
) -> FloatArray:
    """TTC with extents (s) of simultaneous row pairs, inf where :func:`ttc_gate` says undefined.

    With ``below``, pairs whose circumscribed-disc TTC (a lower bound) exceeds it get inf
    without being solved exactly: the result is exact wherever it is <= ``below``.
    """
    out = np.full(len(row_a), np.inf)
    todo = np.flatnonzero(ttc_gate(traj, row_a, row_b, settings, rel_speed=rel_speed))
    ra, rb = row_a[todo], row_b[todo]
    pa = np.column_stack([traj.x[ra], traj.y[ra]])
    pb = np.column_stack([traj.x[rb], traj.y[rb]])
    va = np.column_stack([traj.vx[ra], traj.vy[ra]])
    vb = np.column_stack([traj.vx[rb], traj.vy[rb]])
    if below is not None:
        bound = ttc_disc_disc(pb - pa, vb - va, traj.bounding_radius[ra] + traj.bounding_radius[rb])
        near = bound <= below
        todo, ra, rb, pa, pb, va, vb = todo[near], ra[near], rb[near], pa[near], pb[near], va[near], vb[near]
    out[todo] = ttc(pa, va, footprints_of(traj, ra), pb, vb, footprints_of(traj, rb))
    return out


@dataclass(frozen=True, eq=False)
class StepIndex:
    """Row of track ``k`` at clock tick ``s`` in O(1): a dense table over each track's span.

    Attributes:
        first_step, span: (K,) first tick and number of ticks spanned by each track.
        offset: (K,) start of each track's part of ``table``; table: (sum of spans,) row or -1.
    """

    first_step: IntArray
    span: IntArray
    offset: IntArray
    table: IntArray

    @classmethod
    def of(cls, traj: Trajectories) -> StepIndex:
        first = traj.step[traj.starts[:-1]]
        span = traj.step[traj.starts[1:] - 1] - first + 1
        offset = np.concatenate([[0], np.cumsum(span)[:-1]]).astype(np.int64)
        table = np.full(int(span.sum()), -1, dtype=np.int64)
        table[offset[traj.track] + traj.step - first[traj.track]] = np.arange(traj.n_rows)
        return cls(first, span, offset, table)

    def rows(self, track: IntArray, step: IntArray) -> IntArray:
        """(M,) row of each (track, tick), -1 where the track has no row then."""
        rel = step - self.first_step[track]
        ok = (rel >= 0) & (rel < self.span[track])
        out = np.full(len(step), -1, dtype=np.int64)
        out[ok] = self.table[self.offset[track[ok]] + rel[ok]]
        return out


def _pieces(traj: Trajectories) -> tuple[IntArray, IntArray, IntArray, FloatArray]:
    """Track pieces: (P,) track, first tick, last tick, and (P, 4) box xmin, xmax, ymin, ymax."""
    counts = -(-np.diff(traj.starts) // PIECE_ROWS)
    owner, index = expand_ranges(np.zeros(traj.n_tracks, dtype=np.int64), counts)
    r0 = traj.starts[owner] + index * PIECE_ROWS
    r1 = np.minimum(r0 + PIECE_ROWS, traj.starts[owner + 1])
    box = np.column_stack(
        [
            np.minimum.reduceat(traj.x, r0),
            np.maximum.reduceat(traj.x, r0),
            np.minimum.reduceat(traj.y, r0),
            np.maximum.reduceat(traj.y, r0),
        ]
    )
    return owner.astype(np.int64), traj.step[r0], traj.step[r1 - 1], box


def short_tracks(traj: Trajectories, settings: ConflictSettings) -> BoolArray:
    """(K,) whether each track's first and last rows are less than ``min_track_duration_s`` apart."""
    first, last = traj.t[traj.starts[:-1]], traj.t[traj.starts[1:] - 1]
    # Half a tick of tolerance: a track of n ticks lasts (n - 1) dt up to rounding of the clock.
    return np.asarray((last - first) < settings.min_track_duration_s - 0.5 * traj.dt, dtype=bool)


def _piece_pairs(traj: Trajectories, settings: ConflictSettings) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """Nearby piece pairs as (track_a, track_b, first common tick, last common tick), a < b,
    ordered by (track_a, track_b, first tick)."""
    track, s0, s1, box = _pieces(traj)
    order = np.argsort(s0, kind="stable")
    track, s0, s1, box = track[order], s0[order], s1[order], box[order]
    last = np.searchsorted(s0, s1, side="right")
    i, j = expand_ranges(np.arange(len(s0)) + 1, last - np.arange(len(s0)) - 1)
    cat = traj.track_category
    gap_x = np.maximum(0.0, np.maximum(box[i, 0], box[j, 0]) - np.minimum(box[i, 1], box[j, 1]))
    gap_y = np.maximum(0.0, np.maximum(box[i, 2], box[j, 2]) - np.minimum(box[i, 3], box[j, 3]))
    long_enough = ~short_tracks(traj, settings)
    keep = (
        (track[i] != track[j])
        & allowed_kinds(settings)[cat[track[i]], cat[track[j]]]
        & long_enough[track[i]]
        & long_enough[track[j]]
        & (gap_x * gap_x + gap_y * gap_y <= settings.max_distance_m**2)
    )
    i, j = i[keep], j[keep]
    ta, tb = np.minimum(track[i], track[j]), np.maximum(track[i], track[j])
    c0, c1 = np.maximum(s0[i], s0[j]), np.minimum(s1[i], s1[j])
    order = np.lexsort((c0, tb, ta))
    return ta[order], tb[order], c0[order], c1[order]


def find_interactions(traj: Trajectories, settings: ConflictSettings | None = None) -> Interactions:
    """Every interaction of ``traj`` with its screened minimum TTC (see the module docstring)."""
    settings = settings or ConflictSettings()
    if traj.n_rows == 0:
        return Interactions.empty()
    index = StepIndex.of(traj)
    ta, tb, c0, c1 = _piece_pairs(traj, settings)
    count = c1 - c0 + 1
    max_gap = max(1, round(settings.max_gap_s / traj.dt))
    half = relative_speed_half_window(traj, settings)
    d2 = settings.max_distance_m**2
    n_tracks = np.int64(traj.n_tracks)
    pieces: list[tuple[IntArray, ...]] = []
    bounds = np.searchsorted(np.cumsum(count), np.arange(CHUNK_PAIR_STEPS, int(count.sum()), CHUNK_PAIR_STEPS))
    for lo, hi in zip(np.concatenate([[0], bounds]), np.concatenate([bounds, [len(ta)]]), strict=True):
        owner, step = expand_ranges(c0[lo:hi], count[lo:hi])
        owner += lo
        ra, rb = index.rows(ta[owner], step), index.rows(tb[owner], step)
        both = (ra >= 0) & (rb >= 0)
        owner, step, ra, rb = owner[both], step[both], ra[both], rb[both]
        dist2 = (traj.x[rb] - traj.x[ra]) ** 2 + (traj.y[rb] - traj.y[ra]) ** 2
        near = dist2 <= d2
        owner, step, ra, rb, dist2 = owner[near], step[near], ra[near], rb[near], dist2[near]
        if not len(owner):
            continue
        key = ta[owner] * n_tracks + tb[owner]
        # Pair-steps come ordered by (pair, tick) already; piece pairs of one track pair that
        # overlap in time cannot occur (each tick of a track lies in one piece).
        new = np.ones(len(key), dtype=bool)
        new[1:] = (key[1:] != key[:-1]) | (step[1:] - step[:-1] > max_gap)
        start = np.flatnonzero(new)
        last = np.concatenate([start[1:], [len(key)]]) - 1
        # The screen must not miss what the indicators will find: a pair-step passes the speed gate
        # if its instantaneous or its averaged relative speed does (averages are cut at chunks).
        smooth = relative_speed(traj, ra, rb, key != np.concatenate([[-1], key[:-1]]), half)
        raw = np.hypot(traj.vx[rb] - traj.vx[ra], traj.vy[rb] - traj.vy[ra])
        tau = pair_ttc(traj, ra, rb, settings, below=settings.candidate_ttc_s, rel_speed=np.maximum(smooth, raw))
        pieces.append(
            (
                key[start],
                step[start],
                step[last],
                np.diff(np.concatenate([start, [len(key)]])),
                np.sqrt(np.minimum.reduceat(dist2, start)),
                np.minimum.reduceat(tau, start),
            )
        )
    if not pieces:
        return Interactions.empty()
    key, s0, s1, n, dist, tau = (np.concatenate([p[i] for p in pieces]) for i in range(6))
    # Runs cut by chunk boundaries are merged back (chunks follow the (pair, tick) order).
    new = np.ones(len(key), dtype=bool)
    new[1:] = (key[1:] != key[:-1]) | (s0[1:] - s1[:-1] > max_gap)
    start = np.flatnonzero(new)
    last = np.concatenate([start[1:], [len(key)]]) - 1
    key = key[start]
    return Interactions(
        track_a=(key // n_tracks).astype(np.int64),
        track_b=(key % n_tracks).astype(np.int64),
        start_step=s0[start],
        end_step=s1[last],
        n_steps=np.add.reduceat(n, start).astype(np.int64),
        min_distance=np.minimum.reduceat(dist, start),
        screen_ttc=np.minimum.reduceat(tau, start),
    )
