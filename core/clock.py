"""A clip's clock: the one stamping function from a clip's frames (and its own seconds) to the study clock.

A clip's frame ``frame`` (its own number, 0 at the clip's first frame) is stamped on the study clock

    t = offset_s + frame / fps * (1 + drift_s_per_h / 3600)          (:func:`stamp_times`)

seconds: ``offset_s`` the clip's start, ``fps`` its frame rate (frames/s), ``drift_s_per_h`` how many seconds its
clock loses per hour of recording (docs/clock-offsets.md). Everything that puts a clip's frame, second or end on
the study clock goes through :func:`stamp_times`: the detection stage's stamps (``core.perception.detect_clip``),
the re-stamping of stored files (``core.fusion.stamps``), the evidence's frames (:func:`frame_of_time`), a clip's
span (:func:`clip_span`) and its own seconds (:func:`clip_seconds_on_study_clock`: the footage checks' windows).

Here, at the bottom of the core (numpy only), so that perception, fusion and the apps share it;
``core.fusion.stamps`` re-exports the two functions under their old names.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def stamp_times(frames: npt.ArrayLike, offset_s: float, fps: float, drift_s_per_h: float = 0.0) -> FloatArray:
    """The study-clock time (seconds) of each of a clip's frames (any shape; frame numbers, 0 at its start) for
    its start ``offset_s`` (s), frame rate ``fps`` (frames/s) and clock drift ``drift_s_per_h`` (s/h): ``offset_s
    + frame / fps * (1 + drift_s_per_h / 3600)``. Drift 0 gives ``offset_s + frame / fps`` exactly."""
    elapsed = np.asarray(frames, np.float64) / fps
    if drift_s_per_h:  # drift 0: today's stamps, without the work of a product on an hour-long table
        elapsed = elapsed + drift_s_per_h / 3600.0 * elapsed
    return np.asarray(offset_s + elapsed, np.float64)


def frame_of_time(t: npt.ArrayLike, offset_s: float, fps: float, drift_s_per_h: float = 0.0) -> FloatArray:
    """The inverse of :func:`stamp_times`: the (fractional) frame number stamped at each study time ``t`` (s)."""
    elapsed = np.asarray(t, np.float64) - offset_s
    if drift_s_per_h:
        elapsed = elapsed / (1.0 + drift_s_per_h / 3600.0)
    return np.asarray(elapsed * fps, np.float64)


def clip_span(frame_count: int, offset_s: float, fps: float, drift_s_per_h: float = 0.0) -> tuple[float, float]:
    """``(start, end)`` seconds on the study clock of a clip of ``frame_count`` frames at ``fps`` frames/s that
    starts at ``offset_s`` (s) with clock drift ``drift_s_per_h`` (s/h): the stamps of its frame 0 and of frame
    ``frame_count`` (where a next frame would be: the clip's last frame lasts until then), by :func:`stamp_times`.
    Drift 0: ``(offset_s, offset_s + frame_count / fps)``."""
    start, end = stamp_times([0, frame_count], offset_s, fps, drift_s_per_h)
    return float(start), float(end)


def clip_seconds_on_study_clock(seconds: npt.ArrayLike, offset_s: float, drift_s_per_h: float = 0.0) -> FloatArray:
    """The study-clock time (s) of each of a clip's own seconds ``seconds`` (``frame / fps``, 0 at its first frame;
    any shape): :func:`stamp_times` of them read as frames at 1 frame/s, ``offset_s + seconds * (1 + drift_s_per_h
    / 3600)``."""
    return stamp_times(seconds, offset_s, 1.0, drift_s_per_h)
