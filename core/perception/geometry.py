"""Image-space helpers on numpy arrays: letterboxing, square crops, IoU and NMS.

Coordinates follow the project's image convention: pixels of the raw frame, x right, y down,
origin at the top-left *corner* of the top-left pixel (so pixel ``i`` spans ``[i, i+1)``). With
corner coordinates a resize by ``s`` maps ``x -> s * x`` exactly; OpenCV's ``warpAffine`` works
in pixel-centre coordinates, and :func:`affine_for_cv2` converts between the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float32]


@dataclass(frozen=True)
class Affine:
    """``input = scale * source + (dx, dy)``: a source-image point in a model input (corner coords)."""

    scale: float
    dx: float
    dy: float

    def to_source(self, points: NDArray[np.floating]) -> FloatArray:
        """(..., 2) input-pixel points (x, y) back to source pixels."""
        pts = np.asarray(points, dtype=np.float32)
        out = np.empty_like(pts)
        out[..., 0] = (pts[..., 0] - self.dx) / self.scale
        out[..., 1] = (pts[..., 1] - self.dy) / self.scale
        return out

    def boxes_to_source(self, boxes: NDArray[np.floating]) -> FloatArray:
        """(N, 4) x1, y1, x2, y2 in input pixels back to source pixels."""
        return self.to_source(np.asarray(boxes, dtype=np.float32).reshape(-1, 2, 2)).reshape(-1, 4)


def affine_for_cv2(transform: Affine) -> NDArray[np.float64]:
    """The 2×3 matrix for ``cv2.warpAffine`` (pixel centres) equivalent to a corner-coordinate map."""
    s = transform.scale
    return np.array([[s, 0.0, transform.dx + 0.5 * s - 0.5], [0.0, s, transform.dy + 0.5 * s - 0.5]], dtype=np.float64)


def letterbox(
    image: NDArray[np.uint8],
    size: tuple[int, int],
    *,
    pad_value: int = 0,
    center: bool = False,
    max_upscale: float = 4.0,
) -> tuple[NDArray[np.uint8], Affine]:
    """Fit ``image`` (H, W, C) into ``size`` = (width, height) keeping its aspect ratio.

    Returns the (height, width, C) canvas and the source→input transform. ``center`` pads evenly on
    both sides (Ultralytics style), otherwise the image sits at the top-left (CenterNet, MoveNet).
    Shrinking by more than 2× averages whole blocks of pixels first; the rest is bilinear.
    """
    out_w, out_h = size
    h, w = image.shape[:2]
    scale = min(out_w / w, out_h / h, max_upscale)
    factor = int(1 / scale) if scale < 0.5 else 1
    if factor >= 2:
        # Shrink by a whole factor first (OpenCV's fast path for INTER_AREA: 0.5 ms instead of 3 ms for
        # 1280×720 → 512 px), then finish with INTER_LINEAR (≤ 2× left, so no aliasing to speak of).
        # Dropping the last < factor columns/rows keeps the origin, so the mapping stays a pure scale.
        w, h = w - w % factor, h - h % factor
        small = cv2.resize(image[:h, :w], (w // factor, h // factor), interpolation=cv2.INTER_AREA)
        image = np.asarray(small, dtype=np.uint8)
        scale = min(out_w / w, out_h / h)
    new_w, new_h = max(1, round(w * scale)), max(1, round(h * scale))
    canvas = np.full((out_h, out_w, image.shape[2]), pad_value, dtype=np.uint8)
    dx = (out_w - new_w) // 2 if center else 0
    dy = (out_h - new_h) // 2 if center else 0
    canvas[dy : dy + new_h, dx : dx + new_w] = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    # The image was resized to whole pixels: use the exact per-axis scale of the width.
    return canvas, Affine(scale=new_w / w, dx=float(dx), dy=float(dy))


def input_size_for(
    width: int, height: int, pixels: int, *, multiple: int = 32, max_upscale: float = 4.0
) -> tuple[int, int]:
    """The model input (W, H) for a ``width`` × ``height`` view when the model takes any size: both
    multiples of ``multiple``, W · H ≤ ``pixels``, the view letterboxed into it at the largest scale
    that allows (at most ``max_upscale``, as :func:`letterbox`). At least one ``multiple`` each way.

    E.g. 1280 × 720 with 2 × 416² pixels → (768, 448): the frame at scale 0.6 in one input, where
    2 × 1 tiles of 416² see it at 0.54.
    """
    if width <= 0 or height <= 0 or pixels < multiple * multiple:
        raise ValueError(f"need a view of positive size and ≥ {multiple}² pixels, got {width}×{height}, {pixels}")

    def fit(scale: float) -> tuple[int, int]:
        return max(multiple, -(-round(width * scale) // multiple) * multiple), max(
            multiple, -(-round(height * scale) // multiple) * multiple
        )

    scale = min(max_upscale, (pixels / (width * height)) ** 0.5)
    w, h = fit(scale)
    # Rounding up to the multiple can overshoot the budget: shrink by 1 % steps until it fits (a few steps).
    while w * h > pixels and (w > multiple or h > multiple):
        scale *= 0.99
        w, h = fit(scale)
    return w, h


def square_crop(
    image: NDArray[np.uint8], box: NDArray[np.floating], out_size: int, *, enlarge: float = 1.25
) -> tuple[NDArray[np.uint8], Affine]:
    """A square ``out_size``² crop centred on ``box`` (x1, y1, x2, y2), side = ``enlarge`` × longer side.

    Parts outside the image are black. Returns the crop and the source→crop transform.
    """
    x1, y1, x2, y2 = (float(v) for v in box[:4])
    side = max(x2 - x1, y2 - y1, 1.0) * enlarge
    scale = out_size / side
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    transform = Affine(scale=scale, dx=out_size / 2 - cx * scale, dy=out_size / 2 - cy * scale)
    crop = cv2.warpAffine(
        image, affine_for_cv2(transform), (out_size, out_size), flags=cv2.INTER_LINEAR, borderValue=(0, 0, 0)
    )
    return np.asarray(crop, dtype=np.uint8), transform


def box_iou(a: NDArray[np.floating], b: NDArray[np.floating]) -> FloatArray:
    """IoU matrix (N, M) of boxes a (N, 4) and b (M, 4), x1 y1 x2 y2."""
    a = np.asarray(a, dtype=np.float32).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float32).reshape(-1, 4)
    ix1 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy1 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix2 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix2 - ix1, 0, None) * np.clip(iy2 - iy1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-9), 0.0).astype(np.float32)


def nms(
    boxes: NDArray[np.floating],
    scores: NDArray[np.floating],
    iou_threshold: float,
    groups: NDArray[np.integer] | None = None,
) -> NDArray[np.intp]:
    """Indices kept by greedy non-maximum suppression, best score first.

    Boxes suppress each other only within the same ``groups`` value (all one group if ``None``).
    """
    boxes = np.asarray(boxes, dtype=np.float32).reshape(-1, 4)
    if len(boxes) == 0:
        return np.zeros(0, dtype=np.intp)
    order = np.argsort(-np.asarray(scores), kind="stable")
    iou = box_iou(boxes, boxes)
    same = np.ones((len(boxes), len(boxes)), bool) if groups is None else groups[:, None] == groups[None, :]
    suppressed = np.zeros(len(boxes), bool)
    keep: list[int] = []
    for i in order:
        if suppressed[i]:
            continue
        keep.append(int(i))
        suppressed |= (iou[i] > iou_threshold) & same[i]
    return np.asarray(keep, dtype=np.intp)


def clip_boxes(boxes: NDArray[np.floating], width: int, height: int) -> FloatArray:
    """Boxes (N, 4) clipped to the image ``[0, width] × [0, height]``."""
    out = np.asarray(boxes, dtype=np.float32).reshape(-1, 4).copy()
    out[:, [0, 2]] = np.clip(out[:, [0, 2]], 0, width)
    out[:, [1, 3]] = np.clip(out[:, [1, 3]], 0, height)
    return out
