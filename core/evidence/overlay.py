"""Drawing on evidence frames: detector boxes and key points, fused-track ids, the two road users.

All drawing is in place on BGR ``uint8`` frames of shape ``(height, width, 3)``; coordinates are
pixels of the (possibly resized) frame, x right, y down. Colours are BGR.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Frame = npt.NDArray[np.uint8]

#: COCO-17 skeleton (pairs of key point indices) for drawing people.
COCO_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
    (5, 6),
    (5, 7),
    (7, 9),
    (6, 8),
    (8, 10),
    (5, 11),
    (6, 12),
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
)
KEYPOINT_MIN_SCORE = 0.3

FIRST_COLOUR = (0, 150, 255)  # orange: the conflict's first road user
SECOND_COLOUR = (255, 60, 220)  # magenta: the second
PERSON_COLOUR = (90, 200, 90)
VEHICLE_COLOUR = (230, 170, 60)
UNMATCHED_COLOUR = (170, 170, 170)
MIN_TTC_COLOUR = (40, 40, 230)


@dataclass(frozen=True)
class DrawnObject:
    """One detector output as it will be drawn.

    Attributes:
        road_user_class: Detections-file class name.
        box: (4,) x1, y1, x2, y2 in frame pixels.
        keypoints: (17, 3) x, y, score in frame pixels, or None.
        track_id: id of the fused track it was matched to, or None.
    """

    road_user_class: str
    box: FloatArray
    keypoints: FloatArray | None
    track_id: str | None


def colour_for(obj: DrawnObject, highlight: dict[str, tuple[int, int, int]]) -> tuple[int, int, int]:
    if obj.track_id is not None and obj.track_id in highlight:
        return highlight[obj.track_id]
    if obj.track_id is None:
        return UNMATCHED_COLOUR
    return PERSON_COLOUR if obj.road_user_class == "person" else VEHICLE_COLOUR


def _label(frame: Frame, text: str, origin: tuple[int, int], colour: tuple[int, int, int], scale: float) -> None:
    """Text on a filled box above ``origin`` (kept inside the frame)."""
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x = int(np.clip(origin[0], 0, max(0, frame.shape[1] - w - 4)))
    y = int(np.clip(origin[1], h + base + 2, frame.shape[0] - 1))
    cv2.rectangle(frame, (x, y - h - base - 2), (x + w + 4, y), colour, cv2.FILLED)
    cv2.putText(frame, text, (x + 2, y - base), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)


def draw_objects(
    frame: Frame, objects: Sequence[DrawnObject], highlight: dict[str, tuple[int, int, int]], *, held: bool = False
) -> None:
    """Boxes, skeletons and ``class id`` labels; the highlighted tracks thicker and on top.

    ``held``: the detections come from an earlier frame (the detector ran with a stride); they
    are drawn with thinner lines so a reviewer can tell.
    """
    scale = max(0.4, frame.shape[0] / 1400)
    order = sorted(objects, key=lambda o: o.track_id in highlight)
    for obj in order:
        colour = colour_for(obj, highlight)
        strong = obj.track_id in highlight
        thickness = (3 if strong else 1) if not held else (2 if strong else 1)
        if not np.all(np.isfinite(obj.box)):
            continue
        x1, y1, x2, y2 = (round(float(v)) for v in np.clip(obj.box, -1e4, 1e4))
        cv2.rectangle(frame, (x1, y1), (x2, y2), colour, thickness, cv2.LINE_AA)
        if obj.keypoints is not None:
            k = obj.keypoints
            good = (
                (k[:, 2] >= KEYPOINT_MIN_SCORE)
                & np.all(np.isfinite(k[:, :2]), axis=1)
                & np.all(np.abs(k[:, :2]) < 1e4, axis=1)
            )
            for a, b in COCO_EDGES:
                if good[a] and good[b]:
                    cv2.line(frame, (int(k[a, 0]), int(k[a, 1])), (int(k[b, 0]), int(k[b, 1])), colour, 1, cv2.LINE_AA)
            for x, y, _ in k[good]:
                cv2.circle(frame, (int(x), int(y)), 2, colour, cv2.FILLED, cv2.LINE_AA)
        name = obj.road_user_class if obj.track_id is None else f"{obj.road_user_class} {obj.track_id}"
        _label(frame, name, (x1, y1), colour, scale)


def draw_polygon(frame: Frame, points: FloatArray, colour: tuple[int, int, int], *, dashed: bool = False) -> None:
    """A closed outline through (N, 2) pixel points; rows with NaN break the outline."""
    pts = np.asarray(points, np.float64)
    # Points near the camera's plane project to huge pixel values that OpenCV cannot draw (its
    # coordinates are int32); an outline that far out of the frame is not drawn at all.
    limit = 4.0 * max(frame.shape[:2])
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))) or max(np.abs(a).max(), np.abs(b).max()) > limit:
            continue
        if dashed:
            length = float(np.hypot(*(b - a)))
            steps = max(1, int(length // 8))
            for s in range(0, steps, 2):
                p = a + (b - a) * (s / steps)
                q = a + (b - a) * (min(steps, s + 1) / steps)
                cv2.line(frame, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), colour, 2, cv2.LINE_AA)
        else:
            cv2.line(frame, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), colour, 2, cv2.LINE_AA)


def draw_header(frame: Frame, lines: Sequence[str], *, at_min_ttc: bool) -> None:
    """A translucent banner with ``lines`` at the top; a red border at the moment of min TTC."""
    scale = max(0.45, frame.shape[0] / 1200)
    (_, h), base = cv2.getTextSize("Ag", cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    band = (h + base + 6) * len(lines) + 6
    top = frame[:band]
    top[:] = (top.astype(np.uint16) * 2 // 5).astype(np.uint8)
    for i, text in enumerate(lines):
        y = 6 + (h + base + 6) * i + h
        cv2.putText(frame, text, (8, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    if at_min_ttc:
        cv2.rectangle(frame, (0, 0), (frame.shape[1] - 1, frame.shape[0] - 1), MIN_TTC_COLOUR, 6)


def blank_frame(width: int, height: int, message: str) -> Frame:
    """A dark frame saying why there is no picture (the clip does not cover this moment)."""
    frame = np.full((height, width, 3), 32, np.uint8)
    scale = max(0.5, height / 900)
    (w, h), _ = cv2.getTextSize(message, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    cv2.putText(
        frame,
        message,
        ((width - w) // 2, (height + h) // 2),
        cv2.FONT_HERSHEY_SIMPLEX,
        scale,
        (200, 200, 200),
        1,
        cv2.LINE_AA,
    )
    return frame
