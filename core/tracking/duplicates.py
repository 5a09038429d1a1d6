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
    """

    along_share: float = 0.6
    across_share: float = 0.7
    standing_m: float = 1.2
    moving_mps: float = 1.0
    max_dv_mps: float = 1.5
    min_share: float = 0.3
    min_slots: int = 5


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
        pairs = _overlapping_pairs(track[veh], slot[veh], state[veh], track_class, cfg)
        if pairs.shape[0]:
            a, b = track[veh][pairs[:, 0]], track[veh][pairs[:, 1]]
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            key = lo * n_tracks + hi
            uk, n_ov = np.unique(key, return_counts=True)
            # Slots where both tracks exist (tracks are contiguous runs of slots).
            first = np.full(n_tracks, np.iinfo(np.int64).max)
            last = np.full(n_tracks, -1)
            np.minimum.at(first, track, slot)
            np.maximum.at(last, track, slot)
            ta, tb = uk // n_tracks, uk % n_tracks
            both = np.minimum(last[ta], last[tb]) - np.maximum(first[ta], first[tb]) + 1
            same = (n_ov >= cfg.min_slots) & (n_ov >= cfg.min_share * np.maximum(both, 1))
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
) -> IntArray:
    """(P, 2) row pairs (same slot, different tracks of one class group) whose footprints
    overlap while the two move together."""
    cls = track_class[track]
    reach = float(DIMENSIONS[:, 0].max()) * cfg.along_share
    # Same-slot neighbours: slots far apart in a third coordinate.
    pts = np.column_stack([state[:, 0], state[:, 1], slot.astype(np.float64) * (4.0 * reach + 10.0)])
    ok = np.all(np.isfinite(pts), axis=1)
    idx = np.nonzero(ok)[0]
    if idx.size < 2:
        return np.zeros((0, 2), np.int64)
    raw = cKDTree(pts[idx]).query_pairs(reach, output_type="ndarray")
    if raw.shape[0] == 0:
        return np.zeros((0, 2), np.int64)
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
    sel = overlap & (dv <= cfg.max_dv_mps)
    out: IntArray = np.column_stack([i[sel], j[sel]]).astype(np.int64)
    return out
