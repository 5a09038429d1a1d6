"""Tracking, smoothing and kinematics in the plan view, and the whole pure pipeline.

:func:`run` takes a :class:`~core.fusion.detections.DetectionTable` and one ground mapping
per camera and returns the Trajectories table of ``shared/design.md`` plus per-track summary
rows; :func:`run_chunked` does the same for a long recording in overlapping chunks.
:mod:`.trajectories` owns the trajectories file: its columns, its one reader and its one writer.
"""

from .pipeline import PipelineConfig, PipelineResult, run, run_chunked, select_time
from .stitch import LinkConfig, StitchConfig, chunk_bounds, link_tracklets, stitch_chunks
from .tracker import AffineTransform, TrackAssignment, Tracker, TrackerConfig, track_detections, track_observations
from .trajectories import (
    NUMERIC_COLUMNS,
    OPTIONAL_COLUMNS,
    REQUIRED_COLUMNS,
    SUMMARY_COLUMNS,
    TRAJECTORY_COLUMNS,
    check_trajectories,
    read_trajectories,
    read_trajectories_table,
    summarise,
    write_trajectories,
)

__all__ = [
    "NUMERIC_COLUMNS",
    "OPTIONAL_COLUMNS",
    "REQUIRED_COLUMNS",
    "SUMMARY_COLUMNS",
    "TRAJECTORY_COLUMNS",
    "AffineTransform",
    "LinkConfig",
    "PipelineConfig",
    "PipelineResult",
    "StitchConfig",
    "TrackAssignment",
    "Tracker",
    "TrackerConfig",
    "check_trajectories",
    "chunk_bounds",
    "link_tracklets",
    "read_trajectories",
    "read_trajectories_table",
    "run",
    "run_chunked",
    "select_time",
    "stitch_chunks",
    "summarise",
    "track_detections",
    "track_observations",
    "write_trajectories",
]
