"""The pedestrians' orientation columns of the trajectories file, filled by the tracking stage.

Body and head heading per pedestrian step (``core.behaviour.orientation.track_orientation``) from the
keypoints of the stored detections files; the tracking fingerprint does not depend on them (they are
computed from the same detections and calibration, after the tracks). A detections file without
keypoints, or one that cannot be read again, leaves the columns empty: the trajectories stand without them.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import pandas as pd

from config.storage import local_path
from core.behaviour.orientation import CameraKeypoints, track_orientation
from core.fusion.mapping import GroundMapping
from core.perception import DetectionsFileError, read_detections
from core.tracking.trajectories import ORIENTATION_COLUMNS
from video_ingest.models import Clip, DetectionsFile

log = logging.getLogger(__name__)


def with_orientation(
    trajectories: pd.DataFrame,
    clips: list[Clip],
    files: Mapping[int, DetectionsFile],
    mappings: Mapping[str, GroundMapping],
) -> pd.DataFrame:
    """``trajectories`` with the orientation columns added (NaN on vehicles and where unknown)."""
    cameras = []
    for clip in clips:
        stored = files.get(clip.pk)
        if stored is None:
            continue
        try:
            with local_path(stored.file) as path:
                # On the study clock as the tracking stage stamps the detections: the clip's offset and drift now.
                cameras.append(
                    CameraKeypoints.from_records(
                        clip.camera.name,
                        read_detections(path),
                        offset_s=float(clip.start_offset_s),
                        fps=float(clip.fps) if clip.fps else None,
                        drift_s_per_h=float(clip.clock_drift_s_per_h),
                    )
                )
        except (OSError, DetectionsFileError):
            log.warning("no orientation from the detections of clip %s", clip.pk, exc_info=True)
    out = trajectories.drop(columns=[c for c in ORIENTATION_COLUMNS if c in trajectories.columns])
    columns = track_orientation(
        out["track_id"].to_numpy(),
        (out["class"] == "person").to_numpy(),
        out["t"].to_numpy(dtype=float),
        out[["x", "y"]].to_numpy(dtype=float),
        cameras,
        mappings,
    )
    for j, name in enumerate(ORIENTATION_COLUMNS):
        out[name] = columns[:, j]
    return out
