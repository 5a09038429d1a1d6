"""Tiled detection: overlapping tiles of a crop, and merging what the views found into one set of boxes.

The detector letterboxes what it is given to a fixed input (CenterNet 512², NanoDet 416²), so a
35-px person in a 960-px frame is 15–19 px in the model's input — below what it finds reliably.
Running it on overlapping tiles of the crop as well (``tiles=(columns, rows)``) shows the same
person at up to twice the size. The views' detections, in frame pixels, are then merged:

* a box that touches a tile side lying *inside* the crop (within ``edge_tolerance``) is
  **truncated** on that side: the tile cut the road user off, and another view (the neighbouring
  tile, which overlaps this one, or the whole crop) saw it whole;
* truncated fragments of one road user in two neighbouring tiles — cut on facing sides, overlapping
  each other, aligned across the cut — are **stitched** into their union (a bus wider than the
  overlap is never whole in any tile);
* class-group NMS with the untruncated boxes first (best score first within each rank): a
  truncated box is suppressed by a kept box of its group that overlaps it by IoU > ``iou`` *or*
  covers ``cover`` of its area (a half-person fragment has IoU ≈ 0.5 with the whole person), so a
  road user cut by a tile edge comes back once, with the box of the view that saw it whole; and
  boxes from two different views are one road user when either lies ``cover`` inside the other (a
  15-px person seen at two scales gives boxes a few pixels apart, IoU 0.2–0.5).

Without tiles every box is untruncated and the merge is exactly the class-group NMS of the
single-view stage. Coordinates: frame pixels, corner convention (:mod:`.geometry`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .geometry import box_iou

Rect = tuple[int, int, int, int]  # x1, y1, x2, y2 (integer pixel corners, x2/y2 exclusive)
Tiles = tuple[int, int]  # (columns, rows)

LEFT, TOP, RIGHT, BOTTOM = range(4)


def tile_rects(crop: Rect, tiles: Tiles, overlap: float) -> list[Rect]:
    """``columns × rows`` tiles covering ``crop``, row-major, neighbours overlapping by ``overlap`` of a tile.

    A tile is ``W / (columns − (columns − 1) · overlap)`` wide (``H`` alike for rows), so the first
    starts at the crop's left edge and the last ends at its right edge. Integer pixel corners.
    ``(1, 1)`` gives the crop itself.
    """
    columns, rows = tiles
    if columns < 1 or rows < 1:
        raise ValueError(f"tiles must be at least 1 × 1, got {columns} × {rows}")
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"tile overlap must be in [0, 1), got {overlap}")
    x1, y1, x2, y2 = crop

    def spans(start: int, end: int, count: int) -> list[tuple[int, int]]:
        size = (end - start) / (count - (count - 1) * overlap)
        step = size * (1 - overlap)
        return [
            (start + round(i * step), end if i == count - 1 else min(end, start + round(i * step + size)))
            for i in range(count)
        ]

    return [(a, b, c, d) for b, d in spans(y1, y2, rows) for a, c in spans(x1, x2, columns)]


def truncated_sides(boxes: NDArray[np.floating], tile: Rect, crop: Rect, tolerance: float) -> NDArray[np.bool_]:
    """(N, 4) boxes in frame pixels, found in ``tile`` of ``crop`` → (N, 4) bool: left, top, right, bottom cut.

    A side counts only where the tile's side lies inside the crop (the crop's own border hides
    nothing that another view of this crop shows) and the box reaches within ``tolerance`` pixels of it.
    """
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    tx1, ty1, tx2, ty2 = tile
    cx1, cy1, cx2, cy2 = crop
    out = np.zeros((len(b), 4), bool)
    if tx1 > cx1:
        out[:, LEFT] = b[:, 0] <= tx1 + tolerance
    if ty1 > cy1:
        out[:, TOP] = b[:, 1] <= ty1 + tolerance
    if tx2 < cx2:
        out[:, RIGHT] = b[:, 2] >= tx2 - tolerance
    if ty2 < cy2:
        out[:, BOTTOM] = b[:, 3] >= ty2 - tolerance
    return out


def edge_tolerance(tile: Rect) -> float:
    """Pixels from a tile side within which a box counts as cut by it: 1 px + 1.5 % of the tile's longer side."""
    return 1.0 + 0.015 * max(tile[2] - tile[0], tile[3] - tile[1])


def _overlap_1d(a1: float, a2: float, b1: float, b2: float) -> float:
    inter = min(a2, b2) - max(a1, b1)
    union = max(a2, b2) - min(a1, b1)
    return inter / union if union > 0 and inter > 0 else 0.0


def stitch_fragments(
    boxes: NDArray[np.floating],
    scores: NDArray[np.floating],
    groups: NDArray[np.integer],
    truncated: NDArray[np.bool_],
    *,
    min_alignment: float = 0.5,
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], NDArray[np.intp]]:
    """Join truncated fragments of one road user cut by a tile side into their union.

    Boxes (N, 4) frame pixels, scores (N,), groups (N,), truncated (N, 4) as from
    :func:`truncated_sides`. Two boxes of a group join when one is cut on its right (bottom) side
    and the other on its left (top) side, they overlap across the cut, and their extents along the
    cut agree with 1-D IoU ≥ ``min_alignment``. Joined boxes keep the better score and the outer
    sides' flags; repeated until nothing joins (a bus across three tiles). Returns (boxes (M, 4),
    scores (M,), truncated (M, 4), index (M,) of the detection each row's class and keypoints come
    from, the better-scoring fragment), M ≤ N.
    """
    b = np.asarray(boxes, np.float32).reshape(-1, 4).copy()
    s = np.asarray(scores, np.float32).reshape(-1).copy()
    cut = np.asarray(truncated, bool).reshape(-1, 4).copy()
    source = np.arange(len(b), dtype=np.intp)
    alive = np.ones(len(b), bool)
    joined = True
    while joined:
        joined = False
        for i in np.flatnonzero(alive & cut.any(axis=1)):
            for j in np.flatnonzero(alive):
                if i == j or groups[i] != groups[j] or not alive[i]:
                    continue
                # i cut on the right and j on the left, overlapping in x, aligned in y (and the same vertically).
                across_x = cut[i, RIGHT] and cut[j, LEFT] and b[j, 0] < b[i, 2] and b[i, 0] < b[j, 0]
                across_y = cut[i, BOTTOM] and cut[j, TOP] and b[j, 1] < b[i, 3] and b[i, 1] < b[j, 1]
                horizontal = across_x and _overlap_1d(b[i, 1], b[i, 3], b[j, 1], b[j, 3]) >= min_alignment
                vertical = across_y and _overlap_1d(b[i, 0], b[i, 2], b[j, 0], b[j, 2]) >= min_alignment
                if not (horizontal or vertical):
                    continue
                b[i] = [min(b[i, 0], b[j, 0]), min(b[i, 1], b[j, 1]), max(b[i, 2], b[j, 2]), max(b[i, 3], b[j, 3])]
                either = cut[i] | cut[j]
                if horizontal:  # i is the left piece: the union's left side is i's, its right side j's
                    flags = np.array([cut[i, LEFT], either[TOP], cut[j, RIGHT], either[BOTTOM]])
                else:  # i is the upper piece
                    flags = np.array([either[LEFT], cut[i, TOP], either[RIGHT], cut[j, BOTTOM]])
                cut[i] = flags
                if s[j] > s[i]:
                    s[i], source[i] = s[j], source[j]
                alive[j] = False
                joined = True
    keep = np.flatnonzero(alive)
    return b[keep], s[keep], cut[keep], source[keep]


def merge_views(
    boxes: NDArray[np.floating],
    scores: NDArray[np.floating],
    groups: NDArray[np.integer],
    truncated: NDArray[np.bool_] | None,
    *,
    iou: float,
    cover: float = 0.7,
    views: NDArray[np.integer] | None = None,
) -> NDArray[np.intp]:
    """Indices kept from the views' detections (boxes (N, 4) frame pixels, scores (N,), groups (N,)).

    Untruncated boxes (``truncated`` (N, 4) all False; ``None``: none is) first, each rank best
    score first. A box is suppressed by a kept one of its group at IoU > ``iou``; a truncated box
    also when a kept one covers ≥ ``cover`` of its area; and a box from another view (``views``
    (N,) view ids; ``None``: all one view) when either of the two lies ≥ ``cover`` inside the
    other — the same small road user seen at two scales gives boxes a few pixels apart, IoU < 0.5.
    With nothing truncated and one view this is greedy class-group NMS.
    """
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    n = len(b)
    if n == 0:
        return np.zeros(0, np.intp)
    cut = np.zeros(n, bool) if truncated is None else np.asarray(truncated, bool).reshape(n, -1).any(axis=1)
    s = np.asarray(scores, np.float32).reshape(-1)
    order = np.lexsort((-s, cut))  # untruncated first, then by score (stable within ties)
    overlap = box_iou(b, b)
    area = np.maximum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), 1e-9)
    ix = np.clip(np.minimum(b[:, None, 2], b[None, :, 2]) - np.maximum(b[:, None, 0], b[None, :, 0]), 0, None)
    iy = np.clip(np.minimum(b[:, None, 3], b[None, :, 3]) - np.maximum(b[:, None, 1], b[None, :, 1]), 0, None)
    inter = ix * iy
    covered = inter / area[None, :] >= cover  # [kept, candidate]: the candidate lies inside the kept box
    nested = covered | (inter / area[:, None] >= cover)  # either lies inside the other
    same = np.asarray(groups)[:, None] == np.asarray(groups)[None, :]
    other_view = np.zeros((n, n), bool) if views is None else np.asarray(views)[:, None] != np.asarray(views)[None, :]
    suppressed = np.zeros(n, bool)
    keep: list[int] = []
    for i in order:
        if suppressed[i]:
            continue
        keep.append(int(i))
        suppressed |= same[i] & ((overlap[i] > iou) | (cut & covered[i]) | (other_view[i] & nested[i]))
    return np.asarray(keep, np.intp)


def view_rects(crop: Rect, tiles: Tiles | None, overlap: float, whole: bool) -> list[tuple[Rect, bool]]:
    """The views the detector runs on for ``crop``: (rect, is a tile), the whole crop first when ``whole``.

    Without ``tiles`` (or with ``(1, 1)``): the crop alone, whatever ``whole`` says.
    """
    if tiles is None or tuple(tiles) == (1, 1):
        return [(crop, False)]
    views = [(crop, False)] if whole else []
    return views + [(rect, True) for rect in tile_rects(crop, tiles, overlap)]


def parse_tiles(text: str) -> Tiles | None:
    """``"off"``/``""``/``"1x1"`` → ``None``; ``"3x2"`` → (3, 2). Raises ``ValueError`` for anything else."""
    value = text.strip().lower()
    if value in ("", "off", "none", "1x1"):
        return None
    parts = value.replace("×", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ValueError(f"{text!r} is not COLUMNSxROWS (e.g. 2x1) or off")
    columns, rows = int(parts[0]), int(parts[1])
    if not (1 <= columns <= 8 and 1 <= rows <= 8):
        raise ValueError(f"{text!r}: columns and rows must be 1–8")
    return columns, rows


def concat_flags(parts: Sequence[NDArray[np.bool_]]) -> NDArray[np.bool_]:
    """Join per-view (n_i, 4) truncation flags into (Σ n_i, 4)."""
    return np.concatenate(list(parts)) if parts else np.zeros((0, 4), bool)
