"""Ground points: where a road user touches the road, in raw-image pixels.

* Person: the midpoint of the ankles (COCO 15 and 16) when both are confident and plausible
  (inside the lower half of the box, allowing a little slack), else the bottom centre of the box.
  ``source`` says which: ``"ankles"`` or ``"box"``.
* Vehicle: the two bottom corners of its box (``"box"``), or — with a 24-keypoint model — its
  confident ground-level keypoints (``"keypoints"``, at least two needed); the single ground point
  is the mean of those points.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .detections import LEFT_ANKLE, RIGHT_ANKLE
from .pose import APOLLO_GROUND_KEYPOINTS

GroundSource = Literal["ankles", "box", "keypoints"]


def box_bottom_centres(boxes: NDArray[np.floating]) -> NDArray[np.float32]:
    """(N, 4) boxes → (N, 2) bottom-centre points."""
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    return np.stack([(b[:, 0] + b[:, 2]) / 2, b[:, 3]], axis=1)


def person_ground_points(
    boxes: NDArray[np.floating],
    keypoints: NDArray[np.floating] | None,
    *,
    min_score: float = 0.3,
    slack: float = 0.1,
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Ground point per person and whether it came from the ankles.

    boxes (N, 4); keypoints (N, 17, 3) x, y, score or ``None``. Returns points (N, 2) and
    ``from_ankles`` (N,) bool. The ankle midpoint is used when both ankle scores are ≥ ``min_score``
    and it lies within the box's lower half widened by ``slack`` × the box size on each side.
    """
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    points = box_bottom_centres(b)
    from_ankles = np.zeros(len(b), bool)
    if keypoints is None or len(b) == 0:
        return points, from_ankles
    k = np.asarray(keypoints, np.float32)
    ankles = k[:, [LEFT_ANKLE, RIGHT_ANKLE], :]
    mid = ankles[:, :, :2].mean(axis=1)
    w, h = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
    plausible = (
        (mid[:, 0] >= b[:, 0] - slack * w)
        & (mid[:, 0] <= b[:, 2] + slack * w)
        & (mid[:, 1] >= b[:, 1] + 0.5 * h)
        & (mid[:, 1] <= b[:, 3] + slack * h)
    )
    from_ankles = (ankles[:, :, 2].min(axis=1) >= min_score) & plausible
    points[from_ankles] = mid[from_ankles]
    return points, from_ankles


def vehicle_box_ground(boxes: NDArray[np.floating]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Vehicles without keypoints: bottom corners (N, 2, 2) and their midpoint (N, 2)."""
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    corners = np.stack([np.stack([b[:, 0], b[:, 3]], 1), np.stack([b[:, 2], b[:, 3]], 1)], axis=1)
    return corners, box_bottom_centres(b)


def vehicle_keypoint_ground(
    boxes: NDArray[np.floating], keypoints: NDArray[np.floating], *, min_score: float = 0.3
) -> tuple[list[NDArray[np.float32]], NDArray[np.float32], list[GroundSource]]:
    """Vehicles with 24 ApolloCar3D keypoints (N, 24, 3).

    Returns per vehicle the ground points used (K, 2), the ground point (N, 2) and the source:
    the confident ground keypoints (≥ 2 needed) or, failing that, the box's bottom corners.
    """
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    k = np.asarray(keypoints, np.float32).reshape(len(b), 24, 3)
    corners, bottom = vehicle_box_ground(b)
    used: list[NDArray[np.float32]] = []
    centre = bottom.copy()
    sources: list[GroundSource] = []
    ground = k[:, list(APOLLO_GROUND_KEYPOINTS), :]
    for i in range(len(b)):
        confident = ground[i, ground[i, :, 2] >= min_score, :2]
        if len(confident) >= 2:
            used.append(confident)
            centre[i] = confident.mean(axis=0)
            sources.append("keypoints")
        else:
            used.append(corners[i])
            sources.append("box")
    return used, centre, sources
