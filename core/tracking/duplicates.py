"""Duplicate vehicle tracks: one vehicle tracked twice, side by side, becomes one track.

With a real detector a vehicle is sometimes tracked twice at once: its box is cut by another
vehicle or split in two, or one camera puts it a metre or two away from where the others do
(long range, a wrong class height), and the second position starts a track of its own. The two
tracks then run in parallel with overlapping footprints, and the conflict measures read that as
a collision (TTC 0). Real vehicles do not drive inside each other for long, so
:func:`duplicate_tracks` finds pairs of vehicle tracks whose footprints overlap heavily while
they move together, for a sustained share of the time both exist, and gives each such group one
id. Crossing vehicles that really do meet (a collision) differ in velocity and are kept apart;
neighbours in adjacent lanes (3.5 m apart) or in one queue (a gap of a metre or more) do not
overlap.

A long vehicle is also seen as two: on real pixels a truck's front and rear boxes (the detector calls one
of them "car") start two tracks a few metres apart whose speeds differ by up to 2 m/s while the rear one
catches up, and the share rule above does not join them. No car drives inside a truck, so a track whose
centre stays inside the footprint of a longer class's track (``inside_slots``, about half a second) while
both move is part of it. Both must move: a standing truck's track a metre off does not swallow a car that
creeps past it. After the join, one camera may see the vehicle twice in a slot (both boxes): the pipeline
keeps the box of the track's class (:func:`.pipeline.repeated_sightings`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..classes import CLASS_GROUP, DIMENSIONS, PERSON
from .kalman import FloatArray
from .smooth import IntArray


@dataclass(frozen=True)
class DuplicateConfig:
    """Settings of :func:`duplicate_tracks`.

    Attributes:
        along_share: footprints overlap when their centres are closer than this share of the
            mean length along the direction of travel ...
        across_share: ... and than this share of the mean width across it.
        standing_m: for two slow tracks (direction unknown): centres closer than this, metres.
        moving_mps: faster than this a track's velocity gives the direction of travel, m/s.
        max_dv_mps: largest velocity difference of tracks that move together, m/s.
        min_share: overlapping slots / slots both tracks exist, at least.
        min_slots: overlapping slots, at least.
        inside_slots: a smaller vehicle's track whose centre stays inside a longer vehicle's footprint (a car
            track inside a truck's) for at least this many slots, moving with it within ``inside_dv_mps``,
            is part of it whatever the share: no car drives inside a truck; a truck's front and rear seen as
            two vehicles do. 0: off.
        inside_dv_mps: see ``inside_slots``, m/s.
    """

    along_share: float = 0.6
    across_share: float = 0.7
    standing_m: float = 1.2
    moving_mps: float = 1.0
    max_dv_mps: float = 1.5
    min_share: float = 0.3
    min_slots: int = 5
    inside_slots: int = 8
    inside_dv_mps: float = 2.5


def _find(parent: IntArray, i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = int(parent[i])
    return i


def duplicate_tracks(
    track: IntArray,
    slot: IntArray,
    state: FloatArray,
    track_class: IntArray,
    config: DuplicateConfig | None = None,
) -> IntArray:
    """New id of each track, duplicates of one vehicle sharing one (see the module docstring).

    Args:
        track: (K,) track of each row (states on a common slot grid, e.g. :func:`.smooth.resample`).
        slot: (K,) slot index. state: (K, 4) ``x, y, vx, vy`` in m and m/s.
        track_class: (T,) class index of each track.
        config: :class:`DuplicateConfig`.

    Returns:
        (T,) int64 ids 0..T'-1 in order of the tracks' first index; a track that is no duplicate
        keeps an id of its own.
    """
    cfg = config or DuplicateConfig()
    n_tracks = int(track_class.shape[0])
    parent = np.arange(n_tracks)
    veh = np.nonzero(track_class[track] != PERSON)[0]
    if veh.size > 1:
        pairs, together, inside = _overlapping_pairs(track[veh], slot[veh], state[veh], track_class, cfg)
        if pairs.shape[0]:
            a, b = track[veh][pairs[:, 0]], track[veh][pairs[:, 1]]
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            key = lo * n_tracks + hi
            uk, inv = np.unique(key, return_inverse=True)
            n_ov = np.bincount(inv.ravel(), together.astype(np.float64), uk.size)
            n_inside = np.bincount(inv.ravel(), inside.astype(np.float64), uk.size)
            # Slots where both tracks exist (tracks are contiguous runs of slots).
            first = np.full(n_tracks, np.iinfo(np.int64).max)
            last = np.full(n_tracks, -1)
            np.minimum.at(first, track, slot)
            np.maximum.at(last, track, slot)
            ta, tb = uk // n_tracks, uk % n_tracks
            both = np.minimum(last[ta], last[tb]) - np.maximum(first[ta], first[tb]) + 1
            same = (n_ov >= cfg.min_slots) & (n_ov >= cfg.min_share * np.maximum(both, 1))
            same |= (cfg.inside_slots > 0) & (n_inside >= cfg.inside_slots)
            for x, y in zip(ta[same].tolist(), tb[same].tolist(), strict=True):
                rx, ry = _find(parent, x), _find(parent, y)
                if rx != ry:
                    parent[max(rx, ry)] = min(rx, ry)
    roots = np.array([_find(parent, i) for i in range(n_tracks)], np.int64)
    _, new_id = np.unique(roots, return_inverse=True)
    out: IntArray = new_id.astype(np.int64)
    return out


def _overlapping_pairs(
    track: IntArray, slot: IntArray, state: FloatArray, track_class: IntArray, cfg: DuplicateConfig
) -> tuple[IntArray, np.ndarray, np.ndarray]:
    """(P, 2) row pairs (same slot, different tracks of one class group) that overlap, and per pair (P,)
    whether their footprints overlap while the two move together, and whether the shorter one's centre is
    inside the longer one's footprint (of a class longer by a metre or more) while they move within
    ``inside_dv_mps``."""
    cls = track_class[track]
    reach = float(DIMENSIONS[:, 0].max()) * cfg.along_share
    # Same-slot neighbours: slots far apart in a third coordinate.
    pts = np.column_stack([state[:, 0], state[:, 1], slot.astype(np.float64) * (4.0 * reach + 10.0)])
    ok = np.all(np.isfinite(pts), axis=1)
    idx = np.nonzero(ok)[0]
    none = np.zeros((0, 2), np.int64), np.zeros(0, bool), np.zeros(0, bool)
    if idx.size < 2:
        return none
    raw = cKDTree(pts[idx]).query_pairs(reach, output_type="ndarray")
    if raw.shape[0] == 0:
        return none
    i, j = idx[raw[:, 0]], idx[raw[:, 1]]
    keep = (track[i] != track[j]) & (slot[i] == slot[j]) & (CLASS_GROUP[cls[i]] == CLASS_GROUP[cls[j]])
    i, j = i[keep], j[keep]
    dv = np.hypot(state[i, 2] - state[j, 2], state[i, 3] - state[j, 3])
    d = state[j, :2] - state[i, :2]
    # Direction of travel: the faster of the two.
    fast = np.where(np.hypot(state[i, 2], state[i, 3]) >= np.hypot(state[j, 2], state[j, 3]), i, j)
    speed = np.hypot(state[fast, 2], state[fast, 3])
    f = state[fast, 2:4] / np.maximum(speed, 1e-9)[:, None]
    along = np.abs(d[:, 0] * f[:, 0] + d[:, 1] * f[:, 1])
    across = np.abs(d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0])
    length = 0.5 * (DIMENSIONS[cls[i], 0] + DIMENSIONS[cls[j], 0])
    width = 0.5 * (DIMENSIONS[cls[i], 1] + DIMENSIONS[cls[j], 1])
    moving = speed >= cfg.moving_mps
    overlap = np.where(
        moving,
        (along < cfg.along_share * length) & (across < cfg.across_share * width),
        np.hypot(d[:, 0], d[:, 1]) < cfg.standing_m,
    )
    # The shorter one's centre inside the longer one's footprint (along the longer one's direction of travel).
    big = np.where(DIMENSIONS[cls[i], 0] >= DIMENSIONS[cls[j], 0], i, j)
    longer = np.abs(DIMENSIONS[cls[i], 0] - DIMENSIONS[cls[j], 0]) > 1.0
    slower = np.minimum(np.hypot(state[i, 2], state[i, 3]), np.hypot(state[j, 2], state[j, 3]))
    inside = (
        longer
        & (slower >= cfg.moving_mps)  # both move: a standing truck's track misplaced by a metre keeps its own
        & (along < 0.5 * DIMENSIONS[cls[big], 0])
        & (across < 0.5 * DIMENSIONS[cls[big], 1])
        & (dv <= cfg.inside_dv_mps)
    )
    together = overlap & (dv <= cfg.max_dv_mps)
    sel = together | inside
    out: IntArray = np.column_stack([i[sel], j[sel]]).astype(np.int64)
    return out, together[sel], inside[sel]
