"""Real CCTV footage for the perception tests (a factory module): Debian's vtest.avi, the demo clip cut from it,
and ``VISIBLE``, for six frames every pedestrian a person can see (body centre in pixels, read off the frames by
eye, including people half hidden behind the sign post that no model finds)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]
DEMO_CLIP = REPO / "demo" / "assets" / "vtest-30s.avi"
VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")

VISIBLE: dict[int, list[tuple[int, int]]] = {
    0: [(514, 194), (660, 279), (268, 265)],
    100: [(603, 195), (362, 237), (526, 188), (393, 217), (228, 77), (506, 186), (440, 222)],
    250: [(399, 277), (208, 186), (615, 304), (560, 225), (644, 154), (50, 208), (668, 156)],
    400: [(603, 169), (715, 354), (290, 239)],
    550: [(196, 441), (135, 198), (262, 443), (655, 356), (611, 206), (422, 185)],
    700: [(532, 200), (380, 212), (198, 201), (123, 342), (293, 251), (484, 166), (416, 179), (704, 260)],
}


def unmatched(people: list[dict], visible: list[tuple[int, int]]) -> tuple[int, list[dict]]:
    """(found, the false detections): a detection finds a pedestrian whose centre lies in its box (one-to-one)."""
    remaining = list(visible)
    false = []
    for person in sorted(people, key=lambda p: -p["score"]):
        x1, y1, x2, y2 = person["box"]
        hit = next((v for v in remaining if x1 <= v[0] <= x2 and y1 <= v[1] <= y2), None)
        if hit is None:
            false.append(person)
        else:
            remaining.remove(hit)
    return len(visible) - len(remaining), false


def visible_frames() -> dict[int, np.ndarray]:
    """The annotated frames of vtest.avi (BGR, 576 × 768), by index; skips the test without opencv-doc."""
    if not VTEST.exists():
        pytest.skip("Debian package opencv-doc is not installed (apt-get install opencv-doc)")
    capture = cv2.VideoCapture(str(VTEST))
    frames = {}
    for index in range(max(VISIBLE) + 1):
        ok, frame = capture.read()
        assert ok
        if index in VISIBLE:
            frames[index] = np.asarray(frame, dtype=np.uint8)
    return frames


def match(people: list[dict], visible: list[tuple[int, int]]) -> tuple[int, int]:
    """(found, false positives), as :func:`unmatched` counts them."""
    found, false = unmatched(people, visible)
    return found, len(false)
