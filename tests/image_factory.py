"""A plain plan image for calibration tests."""

from __future__ import annotations

import cv2
import numpy as np
from django.core.files.uploadedfile import SimpleUploadedFile


def _png(width: int = 400, height: int = 300) -> SimpleUploadedFile:
    image = np.full((height, width, 3), 90, np.uint8)
    ok, data = cv2.imencode(".png", image)
    assert ok
    return SimpleUploadedFile("plan.png", data.tobytes(), content_type="image/png")
