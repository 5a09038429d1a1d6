"""A detections table's time stamps: which start offset they were stamped with, and stamping them anew.

The detection stage stamps a clip's frames ``start_offset_s + frame / fps`` with the clip's offset of that day;
a corrected offset re-stamps the stored detections (:func:`restamp`) instead of running the models again.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from .detections import DetectionTable

#: Seconds: a detections file's times are rounded (to 1 µs by the detection stage, coarser by other tools); a
#: stamped offset this close to the wanted one is the same offset.
STAMP_TOLERANCE_S = 1e-3


def shift_table(table: DetectionTable, shifts: Mapping[str, float]) -> DetectionTable:
    """``table`` with each named camera's frame and object times moved by ``shifts[name]`` seconds (others kept)."""
    by_camera = np.array([float(shifts.get(name, 0.0)) for name in table.cameras], np.float64)
    if not by_camera.size or not np.any(by_camera):
        return table
    return replace(
        table,
        frame_t=table.frame_t + by_camera[table.frame_camera],
        t=table.t + by_camera[table.camera],
    )


def stamped_offset(table: DetectionTable, camera: int, fps: float | None = None) -> float:
    """The start offset a camera's times were stamped with: the median of ``t - frame / fps``, seconds (0 for a
    camera with fewer frames than needed). A detections file written with ``t = offset + frame / fps`` gives
    ``offset`` back; ``fps`` None: the camera's own rate from its frame numbers and times."""
    rows = table.frame_camera == camera
    return offset_of_stamps(table.frame_number[rows], table.frame_t[rows], fps)


def offset_of_stamps(numbers: np.ndarray, times: np.ndarray, fps: float | None = None) -> float:
    """:func:`stamped_offset` on plain arrays: frame numbers (n,) and their times (n,) seconds, in frame order
    (repeats allowed: one per object of a frame)."""
    if fps is None and numbers.size > 1 and times[-1] > times[0]:
        fps = float((numbers[-1] - numbers[0]) / (times[-1] - times[0]))  # end to end: rounded times cancel
    if numbers.size == 0 or fps is None or not fps > 0:
        return float(times[0]) if numbers.size == 1 and fps is None else 0.0
    return float(np.median(times - numbers / fps))


def restamp(table: DetectionTable, offset_s: float, fps: float | None = None) -> DetectionTable:
    """``table`` (one clip's detections) with every camera's frames stamped ``offset_s + frame / fps``: moved by
    the difference between ``offset_s`` and the offset they were stamped with (:func:`stamped_offset`). A
    difference under :data:`STAMP_TOLERANCE_S` is the file's rounding of its times, and leaves them as they are."""
    shifts = {}
    for ci, name in enumerate(table.cameras):
        rows = table.frame_camera == ci
        delta = stamp_shift(table.frame_number[rows], table.frame_t[rows], offset_s, fps)
        if delta:
            shifts[name] = delta
    return shift_table(table, shifts)


def stamp_shift(numbers: np.ndarray, times: np.ndarray, offset_s: float, fps: float | None = None) -> float:
    """Seconds to add to ``times`` (n,) of frames ``numbers`` (n,), in frame order, so they read ``offset_s + frame /
    fps``: the difference from the offset they were stamped with (:func:`offset_of_stamps`); 0 under
    :data:`STAMP_TOLERANCE_S` (the file's rounding of its times)."""
    delta = offset_s - offset_of_stamps(numbers, times, fps)
    return delta if abs(delta) >= STAMP_TOLERANCE_S else 0.0
