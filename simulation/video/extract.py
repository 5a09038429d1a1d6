"""Cut sprites of real road users out of real imagery (run once by ``tools/extract_sprites.py``).

People come from a fixed-camera video (OpenCV's ``vtest.avi``): a median background, the
detector's person boxes linked into short tracks, and the foreground mask inside each box as the
alpha channel; a track gives a run of consecutive frames, i.e. a walking cycle. Vehicles come
from still photos: :func:`cut_out` runs GrabCut inside a given rectangle.

All images are BGR uint8 (H, W, 3); sprites are BGRA uint8 (h, w, 4) cropped tight to their alpha.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

U8 = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]

#: A person detector: BGR frame (H, W, 3) -> person boxes (N, 4) x1, y1, x2, y2 px and scores (N,).
PersonDetector = Callable[[U8], tuple[FloatArray, FloatArray]]


def median_background(frames: Sequence[U8]) -> U8:
    """Per-pixel median of frames (N of (H, W, 3)): the empty scene when people keep moving."""
    out: U8 = np.median(np.stack(frames), axis=0).astype(np.uint8)
    return out


def foreground_mask(frame: U8, background: U8, threshold: float = 28.0) -> U8:
    """(H, W) uint8 0/255: pixels whose colour differs from the background by more than
    ``threshold`` (Euclidean, BGR) and are not a cast shadow, closed and opened to fill bodies and
    drop speckle."""
    f, b = frame.astype(np.float32), background.astype(np.float32)
    diff = np.linalg.norm(f - b, axis=2)
    # A cast shadow darkens the ground without changing its colour: every channel's ratio to the
    # background between 0.35 and 0.92 and the ratios close to each other. Not foreground.
    ratio = (f + 1.0) / (b + 1.0)
    shadow = (ratio.min(axis=2) > 0.35) & (ratio.max(axis=2) < 0.92) & (np.ptp(ratio, axis=2) < 0.12)
    mask = ((diff > threshold) & ~shadow).astype(np.uint8) * 255
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5)))
    out: U8 = np.asarray(
        cv2.morphologyEx(mask, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))), np.uint8
    )
    return out


def largest_component(mask: U8) -> U8:
    """The largest 8-connected component of a 0/255 mask (H, W), as 0/255."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats((mask > 0).astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros_like(mask)
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    out: U8 = np.where(labels == best, 255, 0).astype(np.uint8)
    return out


def sprite_from_mask(image: U8, mask: U8, feather_px: float = 0.8) -> U8 | None:
    """BGRA sprite (h, w, 4) cropped to the mask's bounding box; the alpha is the mask softened by
    a Gaussian of ``feather_px`` (so edges blend). None for an empty mask."""
    ys, xs = np.nonzero(mask)
    if ys.size == 0:
        return None
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    alpha = mask[y0:y1, x0:x1]
    if feather_px > 0:
        alpha = np.asarray(cv2.GaussianBlur(alpha, (0, 0), feather_px), np.uint8)
        alpha = np.where(mask[y0:y1, x0:x1] > 0, np.maximum(alpha, 128), alpha).astype(np.uint8)
    out: U8 = np.dstack([image[y0:y1, x0:x1], alpha]).astype(np.uint8)
    return out


def box_iou(a: FloatArray, b: FloatArray) -> FloatArray:
    """IoU matrix (N, M) of boxes a (N, 4) and b (M, 4), x1, y1, x2, y2."""
    lo = np.maximum(a[:, None, :2], b[None, :, :2])
    hi = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(hi - lo, 0, None), axis=2)
    area_a = np.prod(a[:, 2:] - a[:, :2], axis=1)
    area_b = np.prod(b[:, 2:] - b[:, :2], axis=1)
    out: FloatArray = inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-9)
    return out


@dataclass
class PersonTrack:
    """Boxes of one person in consecutive frames: ``frames`` (K,) indices, ``boxes`` (K, 4) px."""

    frames: list[int] = field(default_factory=list)
    boxes: list[FloatArray] = field(default_factory=list)


def link_tracks(per_frame: Sequence[FloatArray], min_iou: float = 0.4) -> list[PersonTrack]:
    """Greedy frame-to-frame linking of boxes (per frame an (N, 4) array) by IoU; a box that
    overlaps another box of its own frame (two people close together) ends its track."""
    done: list[PersonTrack] = []
    open_: list[PersonTrack] = []
    for f, boxes in enumerate(per_frame):
        crowded = np.zeros(len(boxes), bool)
        if len(boxes) > 1:
            own = box_iou(boxes, boxes)
            np.fill_diagonal(own, 0.0)
            crowded = own.max(axis=1) > 0.0
        taken = np.zeros(len(boxes), bool)
        still: list[PersonTrack] = []
        for tr in open_:
            if len(boxes):
                iou = box_iou(tr.boxes[-1][None], boxes)[0]
                iou[taken] = 0.0
                j = int(np.argmax(iou))
                if iou[j] >= min_iou and not crowded[j]:
                    tr.frames.append(f)
                    tr.boxes.append(boxes[j])
                    taken[j] = True
                    still.append(tr)
                    continue
            done.append(tr)
        for j in np.nonzero(~taken & ~crowded)[0].tolist():
            still.append(PersonTrack([f], [boxes[j]]))
        open_ = still
    return done + open_


@dataclass(frozen=True)
class PersonSprites:
    """One individual's walking cycle: ``frames`` BGRA sprites (h, w, 4), ``facing`` +1 when the
    person walked towards image +x (right), -1 towards -x; ``source_frames`` the video frames."""

    frames: list[U8]
    facing: int
    source_frames: list[int]


def person_sprites(
    video_frames: Sequence[U8],
    detect: PersonDetector,
    *,
    n_people: int = 6,
    cycle: int = 10,
    min_height_px: float = 90.0,
    min_score: float = 0.5,
) -> list[PersonSprites]:
    """Walking cycles of up to ``n_people`` individuals (``cycle`` consecutive frames each).

    Tracks of isolated people at least ``min_height_px`` tall are kept, longest first, one run per
    track; the alpha of each frame is the foreground (vs the median background) inside the box.
    """
    background = median_background(list(video_frames[:: max(len(video_frames) // 60, 1)]))
    boxes_per_frame = []
    for frame in video_frames:
        boxes, scores = detect(frame)
        keep = (scores >= min_score) & ((boxes[:, 3] - boxes[:, 1]) >= min_height_px)
        boxes_per_frame.append(boxes[keep])
    tracks = [t for t in link_tracks(boxes_per_frame) if len(t.frames) >= cycle]
    tracks.sort(key=lambda t: -len(t.frames))
    h, w = video_frames[0].shape[:2]
    out: list[PersonSprites] = []
    used: list[FloatArray] = []
    for tr in tracks:
        mid = len(tr.frames) // 2 - cycle // 2
        sel = range(mid, mid + cycle)
        centre = np.mean([tr.boxes[i] for i in sel], axis=0)
        if used and box_iou(centre[None], np.array(used)).max() > 0.2:
            continue  # the same person again (a track broken and restarted)
        sprites = []
        for i in sel:
            f = tr.frames[i]
            x1, y1, x2, y2 = tr.boxes[i]
            mx, my = 0.08 * (x2 - x1), 0.04 * (y2 - y1)
            a, b = int(max(x1 - mx, 0)), int(max(y1 - my, 0))
            c, d = int(min(x2 + mx, w)), int(min(y2 + my, h))
            mask = np.zeros((h, w), np.uint8)
            fg = foreground_mask(video_frames[f], background)
            mask[b:d, a:c] = largest_component(fg[b:d, a:c])
            sprite = sprite_from_mask(video_frames[f], mask)
            if (
                sprite is None
                or np.count_nonzero(sprite[..., 3] > 127) < 0.2 * (c - a) * (d - b)
                or sprite.shape[0] < 0.9 * (y2 - y1)
            ):
                break  # a poor mask: part of the body matched the background
            sprites.append(sprite)
        if len(sprites) < cycle:
            continue
        dx = float(tr.boxes[sel[-1]][0] + tr.boxes[sel[-1]][2] - tr.boxes[sel[0]][0] - tr.boxes[sel[0]][2])
        out.append(PersonSprites(sprites, 1 if dx >= 0 else -1, [tr.frames[i] for i in sel]))
        used.append(centre)
        if len(out) >= n_people:
            break
    return out


def cut_out(image: U8, rect: tuple[int, int, int, int], iterations: int = 6) -> U8 | None:
    """BGRA sprite of the object inside ``rect`` = (x, y, w, h) px of ``image``, by GrabCut
    (the rectangle's outside is background), largest component only."""
    mask = np.zeros(image.shape[:2], np.uint8)
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.grabCut(image, mask, rect, bgd, fgd, iterations, cv2.GC_INIT_WITH_RECT)
    fg = np.where((mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD), 255, 0).astype(np.uint8)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    fg = np.asarray(cv2.morphologyEx(fg, cv2.MORPH_CLOSE, kernel), np.uint8)
    return sprite_from_mask(image, largest_component(fg))
