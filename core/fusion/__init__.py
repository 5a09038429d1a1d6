"""Projection and across-camera fusion of road-user detections (pure: numpy, scipy, OpenCV).

Detections-file dicts -> :func:`table_from_records` -> :class:`DetectionTable`;
:func:`project_detections` puts every object on the plan with a covariance, through one
:class:`GroundMapping` per camera (:func:`mappings_from_site` builds them from a Site file);
:func:`associate` fuses the cameras per time slot; :mod:`.footprint` builds vehicle footprints.
"""

from .associate import AssociationConfig, FusedObservations, associate
from .detections import DetectionsError, DetectionTable, concat_tables, table_from_records
from .footprint import Footprint, footprint_from_points, rectangle_iou, refine_centres
from .mapping import CalibrationError, GroundMapping, HomographyMapping, camera_pose, mappings_from_site
from .projection import PlanDetections, ProjectionConfig, project_detections

__all__ = [
    "AssociationConfig",
    "CalibrationError",
    "DetectionTable",
    "DetectionsError",
    "Footprint",
    "FusedObservations",
    "GroundMapping",
    "HomographyMapping",
    "PlanDetections",
    "ProjectionConfig",
    "associate",
    "camera_pose",
    "concat_tables",
    "footprint_from_points",
    "mappings_from_site",
    "project_detections",
    "rectangle_iou",
    "refine_centres",
    "table_from_records",
]
