"""Tracking, smoothing and kinematics in the plan view, and the whole pure pipeline.

:func:`run` takes a :class:`~core.fusion.detections.DetectionTable` and one ground mapping
per camera and returns the Trajectories table of ``shared/design.md`` plus per-track summary
rows; :func:`run_chunked` does the same for a long recording in overlapping chunks.
"""

from .pipeline import PipelineConfig, PipelineResult, run, run_chunked, select_time
from .stitch import LinkConfig, StitchConfig, chunk_bounds, link_tracklets, stitch_chunks
from .tracker import AffineTransform, TrackAssignment, Tracker, TrackerConfig, track_detections, track_observations
from .trajectories import (
    SUMMARY_COLUMNS,
    TRAJECTORY_COLUMNS,
    check_trajectories,
    read_trajectories,
    summarise,
    write_trajectories,
)

__all__ = [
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
    "run",
    "run_chunked",
    "select_time",
    "stitch_chunks",
    "summarise",
    "track_detections",
    "track_observations",
    "write_trajectories",
]
