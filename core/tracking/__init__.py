"""Tracking, smoothing and kinematics in the plan view, and the whole pure pipeline.

:func:`run` takes a :class:`~core.fusion.detections.DetectionTable` and one ground mapping
per camera and returns the Trajectories table of ``shared/design.md`` plus per-track summary
rows; :func:`run_chunked` does the same for a long recording in overlapping chunks.
:mod:`.trajectories` owns the trajectories file: its columns, its one reader and its one writer.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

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

if TYPE_CHECKING:
    from .pipeline import PipelineConfig, PipelineResult, run, run_chunked, select_time
    from .stitch import LinkConfig, StitchConfig, chunk_bounds, link_tracklets, stitch_chunks
    from .tracker import Tracker, track_detections, track_observations
    from .tracker_config import AffineTransform, TrackAssignment, TrackerConfig

#: Imported on first use (PEP 562): the pipeline pulls in the compiled kernels (numba, seconds to load), which a
#: web process that only reads and writes the trajectories file does not need.
_LAZY = {
    **dict.fromkeys(("PipelineConfig", "PipelineResult", "run", "run_chunked", "select_time"), ".pipeline"),
    **dict.fromkeys(("LinkConfig", "StitchConfig", "chunk_bounds", "link_tracklets", "stitch_chunks"), ".stitch"),
    **dict.fromkeys(("Tracker", "track_detections", "track_observations"), ".tracker"),
    **dict.fromkeys(("AffineTransform", "TrackAssignment", "TrackerConfig"), ".tracker_config"),
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(_LAZY[name], __name__), name)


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
