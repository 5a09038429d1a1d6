"""Which edges of each detection's box a nearer road user covers, and how much of them.

A real detector draws the box of what it sees (COCO's boxes are modal: the visible part), so a car
passing a queue, whose lower half the queued cars hide frame after frame, has a box that shrinks and
grows as the gaps between them pass, and its box centre (the vehicle's plan position,
:mod:`.projection`) wanders up and down the image by up to half the hidden height: in the plan, tens of
centimetres to a metre along the line of sight, which the tracker reads as sideways motion and the
footprint as a heading swing of 10° and more. Where the box is cut is known from the other boxes of the
same frame: on a camera that looks down on the ground, the road user whose box reaches lower in the
image is the nearer one, and a nearer box that overlaps a farther one hides that part of it.

:func:`edge_cover` gives, per detection, the share of each of its four edges that a nearer box of its
frame covers (of several occluders, the one that covers most of the edge). An edge under a nearer road
user is where the visible part ends, not where the road user does, so the footprint refit
(:func:`.footprint.refine_centres`) weighs each edge by the share of it that is in view, as it already
leaves out the edges cut by the image border: a car passing a queue is placed by its roof and its
visible side, and its position no longer follows the gaps of the queue. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from .detections import FloatArray, IntArray
from .pairs import key_pairs

#: Pairs of boxes handled at once (memory: a few arrays of this many float64).
_PAIR_CHUNK = 2_000_000


def edge_cover(box: FloatArray, frame: IntArray, margin_px: float = 3.0) -> FloatArray:
    """The share of each box edge that nearer boxes of the same frame cover.

    Args:
        box: (N, 4) ``x1, y1, x2, y2`` pixels, one camera's detections.
        frame: (N,) the frame of each row (any order).
        margin_px: an edge this close outside a nearer box still counts as at its boundary (a box
            drawn to the visible part ends at the occluder's outline, give or take a few pixels).

    Returns:
        (N, 4) shares in [0, 1] for the edges ``x1`` (left), ``y1`` (top), ``x2`` (right), ``y2``
        (bottom), 0 where nothing nearer lies over the edge. A box is nearer when its bottom edge is
        lower in the image (``y2`` larger). A vertical edge is covered where a nearer box spans its
        ``x`` and overlaps its height; a horizontal one where a nearer box spans its ``y`` and overlaps
        its width.
    """
    n = box.shape[0]
    out = np.zeros((n, 4))
    if n < 2:
        return out
    i_all, j_all = key_pairs(np.asarray(frame), np.asarray(frame))
    keep = i_all != j_all
    i_all, j_all = i_all[keep], j_all[keep]
    for a in range(0, i_all.shape[0], _PAIR_CHUNK):
        i, j = i_all[a : a + _PAIR_CHUNK], j_all[a : a + _PAIR_CHUNK]
        bi, bj = box[i], box[j]
        nearer = bj[:, 3] > bi[:, 3]
        w = np.maximum(bi[:, 2] - bi[:, 0], 1e-9)
        h = np.maximum(bi[:, 3] - bi[:, 1], 1e-9)
        along_y = np.clip(np.minimum(bi[:, 3], bj[:, 3]) - np.maximum(bi[:, 1], bj[:, 1]), 0.0, None) / h
        along_x = np.clip(np.minimum(bi[:, 2], bj[:, 2]) - np.maximum(bi[:, 0], bj[:, 0]), 0.0, None) / w
        for edge, at, lo, hi, share in (
            (0, bi[:, 0], bj[:, 0], bj[:, 2], along_y),
            (1, bi[:, 1], bj[:, 1], bj[:, 3], along_x),
            (2, bi[:, 2], bj[:, 0], bj[:, 2], along_y),
            (3, bi[:, 3], bj[:, 1], bj[:, 3], along_x),
        ):
            covered = np.where(nearer & (lo - margin_px <= at) & (at <= hi + margin_px), np.clip(share, 0.0, 1.0), 0.0)
            np.maximum.at(out[:, edge], i, covered)
    return out
