"""The trajectories file in columns: read, validate, hold, write.

File contract (``../shared/design.md``; the format, its reader and its writer belong to
:mod:`core.tracking.trajectories`), one CSV row per track per time step::

    track_id, class, t, frame, x, y, vx, vy, speed, accel, heading_deg, length, width

metres, seconds, m/s, m/s², heading 0° = east, counter-clockwise. ``x, y`` is the centre of the
footprint for vehicles and the ground point between the feet for pedestrians; ``length, width``
are the footprint's (a pedestrian's disc diameter). An optional ``cameras`` column
(``"cam1;cam2"``) names the cameras that saw the road user at that step.

``track_id, class, t, x, y`` are required. The other columns may be absent (imported drone or
simulation data); they are then derived — velocities by Savitzky–Golay differentiation of the
positions, headings from the velocity, sizes from the class — and a warning says so. When the
file has ``vx, vy`` they are used as they are: they come from the tracker's smoother, which is
better than differencing positions again. The checks are :mod:`.validation`'s.

In memory, :class:`Trajectories` keeps one numpy array per column, rows sorted by track then
time, and the offsets of each track, so an hour of 30 road users at 15 Hz (1.6 M rows) is a few
dozen megabytes and every operation is vectorised.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from ..tracking.trajectories import (
    NUMERIC_COLUMNS,
    ORIENTATION_COLUMNS,
    REQUIRED_COLUMNS,
    ROUNDED_DECIMALS,
    TRAJECTORY_COLUMNS,
    CsvSource,
    CsvTarget,
    read_trajectories_table,
)
from ..tracking.trajectories import write_trajectories as write_table
from ._types import PEDESTRIAN, AnyArray, BoolArray, FloatArray, IntArray
from .problems import Problem, TrajectoryError
from .validation import TrajectoryChecks, check_and_build, check_required_columns

#: The file's columns (:data:`core.tracking.trajectories.TRAJECTORY_COLUMNS`, under its older name here).
COLUMNS = TRAJECTORY_COLUMNS
#: Radius (m) of a pedestrian disc whose file gives no usable diameter.
DEFAULT_PEDESTRIAN_RADIUS_M = 0.3

__all__ = [
    "COLUMNS",
    "REQUIRED_COLUMNS",
    "Problem",
    "Trajectories",
    "TrajectoryChecks",
    "TrajectoryError",
    "read_trajectories",
    "seen_rows",
    "trajectories_from_frame",
    "trajectories_to_frame",
    "write_trajectories",
]


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Validated trajectories in columns. N rows sorted by track then time, K tracks.

    Attributes:
        track_ids: (K,) the file's ids (int64 when every id is an integer, else str objects).
        track_class: (K,) class name per track (``person``, ``bicycle``, ``car``, …).
        track_category: (K,) int64, :data:`~._types.PEDESTRIAN`, ``CYCLIST`` or ``VEHICLE``.
        starts: (K + 1,) int64; track ``k`` is rows ``starts[k]:starts[k + 1]``.
        track: (N,) int64 track index of each row.
        t: (N,) seconds on the study clock. ``step`` (N,) int64: ``round((t - t0) / dt)``; rows
            with the same step are simultaneous.
        frame: (N,) int64 frame number (derived from ``step`` when the file has none).
        x, y: (N,) plan metres (x east, y north).
        vx, vy: (N,) m/s. speed: (N,) ``hypot(vx, vy)``. accel: (N,) m/s², signed rate of
            change of speed (negative = braking).
        heading_deg: (N,) footprint orientation, degrees, 0 = east, counter-clockwise.
        length, width: (N,) footprint in metres (a pedestrian: the disc diameter, both).
        cameras: (N,) str objects or None when the file has no ``cameras`` column.
        orientation: (N, 3) ``body_heading_deg, head_heading_deg, orientation_conf`` (NaN where unknown), or
            None when the file has none of these optional columns (the measures do not use them).
        line: (N,) source line (CSV, header = 1) or row position of each row, for messages.
        dt: seconds between clock ticks; t0: time of tick 0.
        warnings: problems that did not stop the analysis (derived columns, dropped tracks, …).
    """

    track_ids: AnyArray
    track_class: AnyArray
    track_category: IntArray
    starts: IntArray
    track: IntArray
    t: FloatArray
    step: IntArray
    frame: IntArray
    x: FloatArray
    y: FloatArray
    vx: FloatArray
    vy: FloatArray
    speed: FloatArray
    accel: FloatArray
    heading_deg: FloatArray
    length: FloatArray
    width: FloatArray
    line: IntArray
    dt: float
    t0: float
    cameras: AnyArray | None = None
    orientation: FloatArray | None = None
    warnings: tuple[Problem, ...] = field(default=())

    @property
    def n_rows(self) -> int:
        return len(self.t)

    @property
    def n_tracks(self) -> int:
        return len(self.track_ids)

    def rows(self, k: int) -> slice:
        """The row slice of track ``k``."""
        return slice(int(self.starts[k]), int(self.starts[k + 1]))

    @cached_property
    def category(self) -> IntArray:
        """(N,) category of each row's road user."""
        return self.track_category[self.track]

    @cached_property
    def heading_rad(self) -> FloatArray:
        """(N,) footprint orientation in radians."""
        return np.radians(self.heading_deg)

    @cached_property
    def is_disc(self) -> np.ndarray:
        """(N,) bool: the road user is a disc (pedestrians) rather than a rectangle."""
        return np.equal(self.category, PEDESTRIAN)

    @cached_property
    def half_length(self) -> FloatArray:
        """(N,) half the footprint length (m); a disc's radius for pedestrians."""
        return self._half(self.length)

    @cached_property
    def half_width(self) -> FloatArray:
        """(N,) half the footprint width (m); a disc's radius for pedestrians."""
        return self._half(self.width)

    @cached_property
    def bounding_radius(self) -> FloatArray:
        """(N,) radius of the smallest centred disc containing each footprint (m)."""
        return np.where(self.is_disc, self.half_length, np.hypot(self.half_length, self.half_width))

    def _half(self, size: FloatArray) -> FloatArray:
        disc_r = np.maximum(self.length, self.width) / 2.0
        disc_r = np.where(disc_r > 0, disc_r, DEFAULT_PEDESTRIAN_RADIUS_M)
        return np.where(self.is_disc, disc_r, size / 2.0)

    def track_index(self, track_id: object) -> int:
        """Index of the track whose file id is ``track_id`` (compared as text)."""
        matches = np.flatnonzero(self.track_ids.astype(str) == str(track_id))
        if not len(matches):
            raise KeyError(track_id)
        return int(matches[0])

    @classmethod
    def empty(cls) -> Trajectories:
        """No rows, no tracks."""
        f, i = np.zeros(0), np.zeros(0, dtype=np.int64)
        return cls(
            track_ids=np.zeros(0, dtype=np.int64),
            track_class=np.zeros(0, dtype=object),
            track_category=i,
            starts=np.zeros(1, dtype=np.int64),
            track=i,
            t=f,
            step=i,
            frame=i,
            x=f,
            y=f,
            vx=f,
            vy=f,
            speed=f,
            accel=f,
            heading_deg=f,
            length=f,
            width=f,
            line=i,
            dt=1.0,
            t0=0.0,
        )


def trajectories_from_frame(
    frame: pd.DataFrame,
    *,
    checks: TrajectoryChecks | None = None,
    line_offset: int = 0,
    unit: str = "row",
) -> Trajectories:
    """Validate a trajectories table and return it in columns.

    Args:
        frame: one row per track per time step, the file's columns (names are matched without
            regard to case or surrounding spaces; extra columns are ignored).
        checks: thresholds of the plausibility checks.
        line_offset, unit: how rows are named in messages: row position + ``line_offset``,
            called ``unit`` (``read_trajectories`` passes 2 and ``"line"``: CSV line numbers).

    Returns:
        The trajectories; ``warnings`` holds what did not stop the analysis.

    Raises:
        TrajectoryError: listing every problem that makes the data unusable — missing columns,
            NaN or non-numeric values, unknown classes, time not increasing within a track,
            negative sizes, or speeds that look like feet or pixels (names the rows).
    """
    checks = checks or TrajectoryChecks()
    df = frame.rename(columns=lambda c: str(c).strip().lower())
    check_required_columns(df)
    if len(df) == 0:
        return Trajectories.empty()
    built = check_and_build(df, checks=checks, line_offset=line_offset, unit=unit)
    return Trajectories(**built, orientation=_orientation(df, built["line"] - line_offset))


def _orientation(df: pd.DataFrame, source_row: IntArray) -> FloatArray | None:
    """(N, 3) the optional orientation columns at each kept row's source row (``source_row`` (N,) positions
    in ``df``; a resampled row takes its nearest source row's), NaN where a cell is empty or not a number."""
    present = [c for c in ORIENTATION_COLUMNS if c in df.columns]
    if not present:
        return None
    out = np.full((len(source_row), len(ORIENTATION_COLUMNS)), np.nan)
    for j, name in enumerate(ORIENTATION_COLUMNS):
        if name in df.columns:
            out[:, j] = pd.to_numeric(df[name], errors="coerce").to_numpy(np.float64)[source_row]
    return out


def read_trajectories(source: CsvSource, *, checks: TrajectoryChecks | None = None) -> Trajectories:
    """Read and validate a trajectories CSV (see the module docstring for the contract).

    Parsed by :func:`core.tracking.trajectories.read_trajectories_table` (ids that are all integers
    become integers), checked by :func:`trajectories_from_frame`.

    Raises:
        TrajectoryError: as :func:`trajectories_from_frame`; rows are named by CSV line number.
    """
    try:
        df = read_trajectories_table(source)
    except pd.errors.EmptyDataError:
        raise TrajectoryError([Problem("empty_file", "The trajectories file is empty (no header row).")]) from None
    return trajectories_from_frame(df, checks=checks, line_offset=2, unit="line")


def seen_rows(traj: Trajectories) -> BoolArray | None:
    """(N,) whether a camera saw each row's road user (its ``cameras`` cell names one), or None when the
    trajectories do not say (a file without ``cameras``: imported or true trajectories)."""
    if traj.cameras is None:
        return None
    return np.array([isinstance(c, str) and c.strip() != "" for c in traj.cameras], dtype=bool)


def trajectories_to_frame(traj: Trajectories) -> pd.DataFrame:
    """The trajectories as a table (N rows) with the file's columns (and ``cameras`` when known)."""
    data: dict[str, Any] = {"track_id": traj.track_ids[traj.track], "class": traj.track_class[traj.track]}
    data.update({c: getattr(traj, c) for c in NUMERIC_COLUMNS})
    if traj.cameras is not None:
        data["cameras"] = traj.cameras
    if traj.orientation is not None:
        data.update({c: traj.orientation[:, j] for j, c in enumerate(ORIENTATION_COLUMNS)})
    return pd.DataFrame(data)


def write_trajectories(traj: Trajectories, target: CsvTarget) -> None:
    """Write the trajectories CSV with :func:`core.tracking.trajectories.write_trajectories`, rounded
    per column (:data:`~core.tracking.trajectories.ROUNDED_DECIMALS`): the clock to the microsecond,
    metres and m/s to 4 decimals, degrees and sizes to 3."""
    write_table(trajectories_to_frame(traj), target, decimals=ROUNDED_DECIMALS)
