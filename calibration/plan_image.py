"""Checks on a site's plan image (pure: no Django)."""

from __future__ import annotations

import math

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


def rotated(image: np.ndarray, rotation_deg: float) -> np.ndarray:
    """``image`` turned ``rotation_deg`` clockwise on a canvas just large enough for it (w·|cos| + h·|sin| by
    h·|cos| + w·|sin|), the corners it leaves transparent: what the results plots draw for a site whose plan
    is shown turned (Plotly cannot turn a layout image; :class:`conflicts.plot_frame.PlotFrame` turns the
    data by the same angle and places this copy over the bounding box of the turned plan)."""
    turn = rotation_deg % 360.0
    if turn == 0.0:
        return image
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGRA)
    elif image.shape[2] == 3:
        image = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)
    height, width = image.shape[:2]
    c, s = abs(math.cos(math.radians(turn))), abs(math.sin(math.radians(turn)))
    size = (max(1, round(width * c + height * s)), max(1, round(height * c + width * s)))
    # OpenCV's positive angle is counter-clockwise on the screen: a clockwise turn is its negative.
    matrix = cv2.getRotationMatrix2D((width / 2.0, height / 2.0), -turn, 1.0)
    matrix[0, 2] += size[0] / 2.0 - width / 2.0
    matrix[1, 2] += size[1] / 2.0 - height / 2.0
    return cv2.warpAffine(
        image, matrix, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0)
    )


def display_copy(data: bytes, max_side: int = DISPLAY_MAX_SIDE, rotation_deg: float = 0.0) -> bytes:
    """A WebP copy of a plan image, no side longer than ``max_side`` pixels (alpha kept), for drawing under plots,
    turned ``rotation_deg`` clockwise (:func:`rotated`; the site's ``plan_rotation_deg``).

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
    image = rotated(image, rotation_deg)
    ok, encoded = cv2.imencode(".webp", image, [cv2.IMWRITE_WEBP_QUALITY, DISPLAY_QUALITY])
    if not ok:
        raise ValueError("cannot encode")
    return encoded.tobytes()
