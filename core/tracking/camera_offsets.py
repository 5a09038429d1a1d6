"""Per-camera offsets of a vehicle's ground point, so that a camera that starts or stops seeing it does not move it.

Each camera puts a vehicle's ground point where its box says (after the class-sized box refit of
:func:`..fusion.footprint.refine_centres`), and for large vehicles two cameras still disagree by a few tenths
of a metre: the box is cut at an image border, the cuboid model is not the vehicle, the homography is a little
off at that distance. Where one camera sees a bus and a second one joins, the fused position steps by that
disagreement, and the smoothed speed swings by ±1 m/s over the next second (a tracked bus at 3.5–5.3 m/s where
the true one accelerates smoothly from 3.5 to 4.1 m/s): the TTC of its conflicts moves by a tenth of a second.

:func:`camera_offsets` measures each camera's offset *relative to the other cameras that see the same vehicle at
the same time*: at every (track, slot) seen by two or more cameras, a detection's residual against the smoothed
track minus the mean residual of that slot's detections (so the consensus of the cameras, not any one camera,
fixes where the vehicle is; a shift common to all cameras is left alone). The offset of a detection is the mean
of those relative residuals of its (track, camera) within ``window_s`` of it, where at least ``min_rows`` of
them are; elsewhere the mean over all of that (track, camera)'s shared slots, when it has ``min_rows``; else
none. Subtracting it makes the cameras agree, and the position no longer steps at a hand-over. Pedestrians
are left alone (their ground point is the ankles, not a box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kalman import FloatArray
from .smooth import IntArray


@dataclass(frozen=True)
class OffsetConfig:
    """Settings of :func:`camera_offsets`.

    Attributes:
        window_s: half-width of the window of shared sightings that gives a detection's offset, s (the
            disagreement drifts as the view changes: a local mean, not one value per track).
        min_rows: fewest shared sightings of a (track, camera) in the window (or over the track) for an offset.
    """

    window_s: float = 2.0
    min_rows: int = 8


def camera_offsets(
    track: IntArray,
    slot: IntArray,
    camera: IntArray,
    t: FloatArray,
    residual: FloatArray,
    use: np.ndarray,
    config: OffsetConfig | None = None,
) -> FloatArray:
    """(M, 2) metres to subtract from each measurement (module docstring); 0 where there is no offset.

    Args:
        track: (M,) track of each measurement. slot: (M,) its time slot. camera: (M,) its camera.
        t: (M,) capture times, s. residual: (M, 2) measurement minus the smoothed track position there, m.
        use: (M,) bool: the measurements that may be offset (vehicles).
    """
    cfg = config or OffsetConfig()
    m = int(track.shape[0])
    out = np.zeros((m, 2))
    idx = np.flatnonzero(use)
    if idx.size == 0:
        return out
    tr, sl, cam, tt, res = track[idx], slot[idx], camera[idx], t[idx], residual[idx]
    # Measurements of one (track, slot): its mean residual, and how many cameras share it.
    _, key_inv = np.unique(np.column_stack([tr, sl]), axis=0, return_inverse=True)
    key_inv = key_inv.ravel()
    n_key = int(key_inv.max()) + 1
    count = np.bincount(key_inv, minlength=n_key)
    mean = np.column_stack([np.bincount(key_inv, res[:, i], n_key) for i in (0, 1)]) / np.maximum(count, 1)[:, None]
    shared = count[key_inv] >= 2
    relative = res - mean[key_inv]
    # Groups of one (track, camera); within each, the shared sightings in time order.
    _, grp = np.unique(np.column_stack([tr, cam]), axis=0, return_inverse=True)
    grp = grp.ravel()
    n_grp = int(grp.max()) + 1
    span = float(np.max(tt) - np.min(tt)) + 4.0 * cfg.window_s + 1.0
    key = grp * span + (tt - np.min(tt))  # one sorted axis: group, then time
    s_idx = np.flatnonzero(shared)
    s_idx = s_idx[np.argsort(key[s_idx], kind="stable")]
    s_key = key[s_idx]
    csum = np.vstack([np.zeros((1, 2)), np.cumsum(relative[s_idx], axis=0)])
    lo = np.searchsorted(s_key, key - cfg.window_s, side="left")
    hi = np.searchsorted(s_key, key + cfg.window_s, side="right")
    n_win = hi - lo
    local = (csum[hi] - csum[lo]) / np.maximum(n_win, 1)[:, None]
    # The whole (track, camera)'s mean, for sightings with too few shared ones near them.
    n_all = np.bincount(grp[s_idx], minlength=n_grp)
    whole_sum = np.column_stack([np.bincount(grp[s_idx], relative[s_idx, i], n_grp) for i in (0, 1)])
    whole = whole_sum / np.maximum(n_all, 1)[:, None]
    offset = np.where(
        (n_win >= cfg.min_rows)[:, None], local, np.where((n_all[grp] >= cfg.min_rows)[:, None], whole[grp], 0.0)
    )
    out[idx] = offset
    return out


__all__ = ["OffsetConfig", "camera_offsets"]
