"""A study's pedestrian crossings, and a site's over all its studies: computed once, kept, added up.

The crossings (``core.behaviour.study_crossings``) come from the study's trajectories file and the site's zones.
Reading a long study's trajectories takes seconds, so the first page that asks builds them and keeps them in a
:class:`conflicts.models.StudyCrossings` row; the row names the trajectories file and the zones' digest it was
built from, and is built again when either changes. The site's page reads only those rows (building a missing
one on the way), so a site with weeks of studies adds up its hot spots without reading a trajectories file.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from django.db import transaction

from calibration.models import Site
from conflicts.models import StudyCrossings, StudyResults
from conflicts.results_files import ResultsFileError, trajectory_store
from core.behaviour import ALL_COLUMNS, roadway_of, study_crossings
from core.behaviour.crossings import crossings_frame
from core.measures import TrajectoryError, Zone, trajectories_from_frame
from core.tracking.trajectories import NUMERIC_COLUMNS
from video_ingest.models import Study


def site_zone_list(site: Site) -> tuple[Zone, ...]:
    """The site's zones as the core's :class:`~core.measures.Zone` (those with a polygon of 3 points or more)."""
    out = []
    for z in site.zones.order_by("pk"):
        poly = np.asarray(z.polygon, dtype=np.float64)
        if poly.ndim == 2 and len(poly) >= 3 and z.kind in ("crosswalk", "sidewalk", "roadway", "approach"):
            out.append(Zone(z.name, z.kind, poly))
    return tuple(out)


def zones_digest(zones: Iterable[Zone]) -> str:
    """SHA-256 of the zones' names, kinds and polygons: what the crossings depend on besides the tracks."""
    text = json.dumps([[z.name, z.kind, np.round(z.polygon, 4).tolist()] for z in zones])
    return hashlib.sha256(text.encode()).hexdigest()


def _from_rows(rows: list[list[object]]) -> pd.DataFrame:
    if not rows:
        return crossings_frame([], [])
    table = pd.DataFrame(rows, columns=list(ALL_COLUMNS))
    for column in ("kind", "crosswalk", "direction"):
        table[column] = table[column].astype(object).fillna("").astype(str)
    for column in ALL_COLUMNS[1:]:
        if column not in ("kind", "crosswalk", "direction"):
            table[column] = pd.to_numeric(table[column], errors="coerce")
    table["track_id"] = table["track_id"].astype(str)
    return table


def _to_rows(table: pd.DataFrame) -> list[list[object]]:
    """JSON-able rows (NaN and infinities as None, numbers rounded to the millimetre and millisecond)."""
    rows: list[list[object]] = []
    for record in table[list(ALL_COLUMNS)].itertuples(index=False):
        row: list[object] = []
        for value in record:
            if isinstance(value, (float, np.floating)):
                row.append(round(float(value), 3) if np.isfinite(value) else None)
            elif isinstance(value, (int, np.integer)):
                row.append(int(value))
            else:
                row.append(str(value))
        rows.append(row)
    return rows


def _compute(results: StudyResults, zones: tuple[Zone, ...]) -> pd.DataFrame:
    store = trajectory_store(results=results)
    if store is None:
        return crossings_frame([], [])
    track = np.repeat(np.arange(len(store.track_ids)), np.diff(store.starts))
    frame = pd.DataFrame({name: np.asarray(store.column(name)) for name in NUMERIC_COLUMNS})
    frame.insert(0, "track_id", np.asarray(store.track_ids, dtype=object)[track])
    frame.insert(1, "class", np.asarray(store.track_class, dtype=object)[track])
    frame["heading_deg"] = frame["heading_deg"].fillna(0.0)
    try:
        traj = trajectories_from_frame(frame)
    except TrajectoryError as exc:
        raise ResultsFileError(f"The trajectories file is not usable: {exc}") from exc
    table = study_crossings(traj, zones)
    table["track_id"] = table["track_id"].astype(str)
    return table


def study_crossing_table(*, study: Study) -> pd.DataFrame | None:
    """The study's crossings (``core.behaviour.ALL_COLUMNS``; ``track_id`` as text), built and kept on first use;
    None when the study has no trajectories (not analysed).

    Raises:
        ResultsFileError: the trajectories file cannot be read.
    """
    results = StudyResults.objects.filter(study=study).first()
    if results is None or not results.trajectories:
        return None
    zones = site_zone_list(study.site)
    digest = zones_digest(zones)
    kept = StudyCrossings.objects.filter(study=study).first()
    if kept is not None and kept.trajectories_file == results.trajectories.name and kept.zones_digest == digest:
        return _from_rows(kept.rows)
    table = _compute(results, zones)
    with transaction.atomic():
        StudyCrossings.objects.update_or_create(
            study=study,
            defaults={
                "trajectories_file": str(results.trajectories.name),
                "zones_digest": digest,
                "rows": _to_rows(table),
            },
        )
    return table


@dataclass(frozen=True)
class SiteCrossings:
    """All of a site's crossings (``study`` column: the study's pk), the studies they came from and those that
    could not be read (name and message)."""

    table: pd.DataFrame
    studies: list[Study]
    problems: list[tuple[str, str]]


def site_crossing_table(*, site: Site) -> SiteCrossings:
    """The crossings of every analysed study of ``site`` (:func:`study_crossing_table` of each)."""
    parts: list[pd.DataFrame] = []
    studies: list[Study] = []
    problems: list[tuple[str, str]] = []
    for study in site.studies.filter(results__isnull=False).select_related("site").order_by("recorded_on", "pk"):
        try:
            table = study_crossing_table(study=study)
        except ResultsFileError as exc:
            problems.append((study.name, str(exc)))
            continue
        if table is None:
            continue
        studies.append(study)
        parts.append(table.assign(study=study.pk))
    if not parts:
        return SiteCrossings(crossings_frame([], []).assign(study=pd.Series(dtype=np.int64)), studies, problems)
    return SiteCrossings(pd.concat(parts, ignore_index=True), studies, problems)


def intersection_centre(zones: tuple[Zone, ...]) -> np.ndarray:
    """The site's centre for the flows' corner names (:attr:`core.behaviour.Roadway.centre`)."""
    return roadway_of(zones).centre
