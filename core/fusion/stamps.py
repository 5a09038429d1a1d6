"""A clip's time stamps: the one stamping function, which clock a stored table was stamped with, stamping anew.

A clip's frame ``frame`` (its own number, 0 at the clip's first frame) is stamped on the study clock

    t = offset_s + frame / fps + drift_s_per_h / 3600 * frame / fps          (:func:`stamp_times`)

seconds (the function is ``core.clock``'s, re-exported here): ``offset_s`` its start, ``drift_s_per_h`` how many
seconds its clock loses per hour of recording (the correction grows linearly from the clip's first frame, as
``core.fusion.clock_offsets`` fits it: ``shift(t) = shift_s + drift_s_per_h * (t - t_start) / 3600``). The
detection stage stamps with the clip's offset and drift of that day (through the same function); a corrected offset
or drift re-stamps the stored detections (:func:`restamp`) and the key points (:func:`stamp_shift`) instead of
running the models again — a file already stamped with the wanted clock is recognised (:func:`clock_of_stamps`)
and left as it is, so no drift is applied twice — and the evidence finds a study time's frame with the inverse
(:func:`frame_of_time`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from ..clock import frame_of_time as frame_of_time
from ..clock import stamp_times as stamp_times
from .detections import DetectionTable

FloatArray = npt.NDArray[np.float64]

#: Seconds: a detections file's times are rounded (to 1 µs by the detection stage, coarser by other tools); a
#: stamp this close to the wanted one is the same stamp.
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


def rate_of_stamps(numbers: np.ndarray, times: np.ndarray) -> float | None:
    """A camera's frame rate from its stamps, frames/s: the frame numbers' span over the times' span, end to end
    (the times' rounding cancels, where the median step of 4-decimal stamps is 0.03 % off); None with fewer than
    two frames or no time between the first and the last. ``numbers``, ``times`` (n,) in frame order."""
    if numbers.size < 2:
        return None
    span_s = float(times[-1] - times[0])
    return float(numbers[-1] - numbers[0]) / span_s if span_s > 0 else None


def stamped_offset(table: DetectionTable, camera: int, fps: float | None = None) -> float:
    """The start offset a camera's times were stamped with, seconds (:func:`stamped_clock`)."""
    return stamped_clock(table, camera, fps)[0]


def stamped_clock(table: DetectionTable, camera: int, fps: float | None = None) -> tuple[float, float]:
    """The start offset (s) and drift (s/h) a camera's times were stamped with (:func:`clock_of_stamps`; 0, 0 for
    a camera with fewer frames than needed). A detections file written with :func:`stamp_times` gives them back."""
    rows = table.frame_camera == camera
    return clock_of_stamps(table.frame_number[rows], table.frame_t[rows], fps)


def clock_of_stamps(numbers: np.ndarray, times: np.ndarray, fps: float | None = None) -> tuple[float, float]:
    """The ``offset_s, drift_s_per_h`` that stamped ``times`` (n,) seconds of frames ``numbers`` (n,), in frame
    order (repeats allowed: one per object of a frame), at the clip's rate ``fps``.

    The drift is the slope of ``t - frame / fps`` between the medians of the clip's first and second half (so
    neither the times' rounding nor one odd frame tilts it); it is read as 0 when it moves no stamp by
    :data:`STAMP_TOLERANCE_S` over the clip (the rounding of a file stamped without drift is not taken for one).
    The offset is the median of ``t - frame / fps * (1 + drift / 3600)``. ``fps`` None: the stamps' own rate is
    the clip's (a drift is then indistinguishable from the rate, and reads 0).
    """
    if numbers.size == 0:
        return 0.0, 0.0
    span_frames = float(numbers[-1] - numbers[0])
    if fps is None:
        fps = rate_of_stamps(numbers, times)
        if fps is None:  # one frame, rate unknown: its time is the offset
            return (float(times[0]) if numbers.size == 1 else 0.0), 0.0
    if not fps > 0:
        return 0.0, 0.0
    drift = 0.0
    if numbers.size > 1 and span_frames > 0:
        # The slope of ``t - frame / fps`` between the medians of the clip's two halves: a line through the
        # stamps that one jittery or rounded frame does not tilt.
        late = times - stamp_times(numbers, 0.0, fps)
        half = numbers.size // 2
        rise = float(np.median(late[half:]) - np.median(late[:half]))
        run = float(np.median(numbers[half:]) - np.median(numbers[:half])) / fps
        if run > 0 and abs(rise / run) * span_frames / fps >= STAMP_TOLERANCE_S:
            drift = rise / run * 3600.0
    return float(np.median(times - stamp_times(numbers, 0.0, fps, drift))), drift


def restamp(
    table: DetectionTable, offset_s: float, fps: float | None = None, drift_s_per_h: float = 0.0
) -> DetectionTable:
    """``table`` (one clip's detections) with every camera's frames stamped :func:`stamp_times` with ``offset_s``,
    ``fps`` and ``drift_s_per_h`` (:func:`stamp_shift` of each camera's frames, the same shift its objects get).
    Frames already stamped so (within :data:`STAMP_TOLERANCE_S`) are left as they are: the table itself when none
    moves."""
    frame_shift = np.zeros(table.frame_t.shape, np.float64)
    object_shift = np.zeros(table.t.shape, np.float64)
    moved = False
    for ci in range(len(table.cameras)):
        rows = table.frame_camera == ci
        a, b = _stamp_change(table.frame_number[rows], table.frame_t[rows], offset_s, fps, drift_s_per_h)
        if a or b:
            moved = True
            frame_shift[rows] = a + b * table.frame_number[rows]
            objects = table.camera == ci
            object_shift[objects] = a + b * table.frame[objects]  # the same line, at each object's frame
    if not moved:
        return table
    return replace(table, frame_t=table.frame_t + frame_shift, t=table.t + object_shift)


def stamp_shift(
    numbers: np.ndarray, times: np.ndarray, offset_s: float, fps: float | None = None, drift_s_per_h: float = 0.0
) -> FloatArray:
    """(n,) seconds to add to ``times`` (n,) of frames ``numbers`` (n,), in frame order, so they read
    :func:`stamp_times` of ``offset_s``, ``fps``, ``drift_s_per_h``: the change from the clock they were stamped
    with (:func:`clock_of_stamps`), a line in the frame number, so the file's own jitter and rounding are kept;
    all 0 when it moves no frame by :data:`STAMP_TOLERANCE_S` (the file's rounding of its times)."""
    a, b = _stamp_change(numbers, times, offset_s, fps, drift_s_per_h)
    return np.asarray(a + b * np.asarray(numbers, np.float64), np.float64)


def _stamp_change(
    numbers: np.ndarray, times: np.ndarray, offset_s: float, fps: float | None, drift_s_per_h: float
) -> tuple[float, float]:
    """``a, b``: the shift ``a + b * frame`` (s) from the stamped clock to the wanted one; 0, 0 within tolerance."""
    if numbers.size == 0:
        return 0.0, 0.0
    stamped_s, stamped_drift = clock_of_stamps(numbers, times, fps)
    if fps is None:  # the stamps' own rate, as clock_of_stamps reads it (its drift is then 0)
        fps = rate_of_stamps(numbers, times)
        if fps is None or not fps > 0:  # one frame: only its offset can move
            delta = offset_s - stamped_s
            return (delta, 0.0) if abs(delta) >= STAMP_TOLERANCE_S else (0.0, 0.0)
    a = offset_s - stamped_s
    b = (drift_s_per_h - stamped_drift) / 3600.0 / fps
    lo, hi = float(np.min(numbers)), float(np.max(numbers))
    if max(abs(a + b * lo), abs(a + b * hi)) < STAMP_TOLERANCE_S:  # a line: largest at an end
        return 0.0, 0.0
    return a, b
