"""The detections files given on the command line (``--detections CAMERA=FILE``) read against the site file: the
one table of every camera's detections and each camera's ground mapping, or a CommandError that says why."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

from django.core.management.base import CommandError

from calibration.nominal import with_nominal_lens
from core.fusion.detections import DetectionsError, DetectionTable, concat_tables, table_from_records
from core.fusion.mapping import CalibrationError, GroundMapping, mappings_from_site
from core.perception import PerceptionError, read_detections


def site_detections(
    site: dict[str, Any], camera_names: set[str], detections: dict[str, Path]
) -> tuple[DetectionTable, dict[str, GroundMapping]]:
    """``detections`` (camera name -> file) as one table, and the mappings of those cameras of ``site`` (a camera
    without a lens model gets the nominal one); ``camera_names`` the site's cameras (one not among them is refused)."""
    unknown = sorted(set(detections) - camera_names)
    if unknown:
        raise CommandError(f"The site file has no camera {', '.join(unknown)}.")
    try:
        tables = [
            table_from_records(read_detections(path), source=path.name, camera=camera)
            for camera, path in detections.items()
        ]
        cameras = [with_nominal_lens(c) for c in site["cameras"] if c["name"] in detections]
        mappings = cast(dict[str, GroundMapping], mappings_from_site({"cameras": cameras}))
    except (DetectionsError, PerceptionError, CalibrationError) as exc:
        raise CommandError(str(exc)) from exc
    return concat_tables(tables), mappings
