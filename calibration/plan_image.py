"""Checks on a site's plan image (pure: no Django)."""

from __future__ import annotations

import cv2
import numpy as np

#: Plans larger than this are refused: they would be slow to draw under thousands of tracks.
MAX_PLAN_PIXELS = 12000 * 12000


def check_plan_image(data: bytes) -> str | None:
    """Return a message saying what is wrong with an uploaded plan image, or None if it is usable."""
    if not data:
        return "The plan image is empty; upload a PNG or JPEG aerial photo or drawing."
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        return "The plan image is not a picture this system can read; upload a PNG or JPEG."
    height, width = image.shape[:2]
    if width * height > MAX_PLAN_PIXELS:
        return f"The plan image is {width}×{height} pixels; scale it below 12000×12000 and upload it again."
    return None


#: The longest side of the plan copy the results pages draw under their plots: about the widest plot on a
#: 1440-pixel screen at twice its pixel density (the plots are at most ~1400 CSS pixels wide, and ~620 high).
DISPLAY_MAX_SIDE = 1600
#: WebP quality of that copy: a painted or photographed plan stays sharp, at a tenth of a PNG's bytes.
DISPLAY_QUALITY = 82


def display_copy(data: bytes, max_side: int = DISPLAY_MAX_SIDE) -> bytes:
    """A WebP copy of a plan image, no side longer than ``max_side`` pixels (alpha kept), for drawing under plots.

    The plots stretch the image over its extent in metres, so a smaller copy lands exactly where the original
    would; the calibration workbench keeps the original (its clicks are in the original's pixels).
    Raises ``ValueError`` for bytes that are not an image.
    """
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError("not an image")
    if image.dtype != np.uint8:  # 16-bit PNGs: WebP holds 8 bits a channel
        image = cv2.convertScaleAbs(image, alpha=255.0 / max(1.0, float(image.max())))
    if image.ndim == 3 and image.shape[2] == 2:  # grey + alpha
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGRA)
    height, width = image.shape[:2]
    scale = max_side / max(width, height)
    if scale < 1:
        size = (max(1, round(width * scale)), max(1, round(height * scale)))
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    ok, encoded = cv2.imencode(".webp", image, [cv2.IMWRITE_WEBP_QUALITY, DISPLAY_QUALITY])
    if not ok:
        raise ValueError("cannot encode")
    return encoded.tobytes()
