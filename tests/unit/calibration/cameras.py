"""Known cameras shared by the geometry tests: a 1080p pinhole and fisheye on an 8 m pole (a factory module)."""

from __future__ import annotations

import numpy as np
import pytest

from core.geometry import CameraModel

W, H = 1920, 1080
F_FISHEYE = float(np.hypot(W, H) / 2 / np.radians(85.0))
PINHOLE = CameraModel.create("pinhole", [[960, 0, W / 2], [0, 960, H / 2], [0, 0, 1]], [-0.3, 0.1, 0, 0, 0], (W, H))
FISHEYE = CameraModel.create(
    "fisheye", [[F_FISHEYE, 0, W / 2], [0, F_FISHEYE, H / 2], [0, 0, 1]], [0.02, -0.01, 0.002, -0.0005], (W, H)
)
assert isinstance(PINHOLE, CameraModel)
assert isinstance(FISHEYE, CameraModel)
CAMERAS = [pytest.param(PINHOLE, id="pinhole"), pytest.param(FISHEYE, id="fisheye")]
POLE = (-4.0, -4.0, 8.0)  # 8 m up, 4 m back from the south-west corner of the area
