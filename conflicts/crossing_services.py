"""A study's pedestrian crossings, and a site's over all its studies: computed once, kept, added up.

The crossings (``core.behaviour.study_crossings``) come from the study's trajectories file and the site's zones.
Reading a long study's trajectories takes seconds, so the analysis's measures stage builds them from the
trajectories it has just read (:func:`store_study_crossings`) and keeps them in a
:class:`conflicts.models.StudyCrossings` row; the row names the trajectories file and the zones' digest it was
built from, and is built again when either changes. Pages only read that row; a study analysed before the stage
kept crossings (or whose zones were drawn again since) has its row built on the first page that asks, which
then says so (:func:`load_study_crossings`). The site's page reads only those rows, so a site with weeks of studies
adds up its hot spots without reading a trajectories file.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from django.db import transaction

from calibration.models import Site
from conflicts.models import StudyCrossings, StudyResults
from conflicts.results_files import ResultsFileError, trajectory_store
from core.behaviour import ALL_COLUMNS, roadway_of, study_crossings
from core.behaviour.crossings import crossings_frame
from core.measures import Trajectories, TrajectoryError, Zone, trajectories_from_frame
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
    return _crossings_of(traj, zones)


def _crossings_of(traj: Trajectories, zones: tuple[Zone, ...]) -> pd.DataFrame:
    table = study_crossings(traj, zones)
    table["track_id"] = table["track_id"].astype(str)
    return table


def _keep(study: Study, results: StudyResults, digest: str, table: pd.DataFrame) -> None:
    with transaction.atomic():
        StudyCrossings.objects.update_or_create(
            study=study,
            defaults={
                "trajectories_file": str(results.trajectories.name),
                "zones_digest": digest,
                "rows": _to_rows(table),
            },
        )


def _kept_row(study: Study, results: StudyResults, digest: str) -> StudyCrossings | None:
    """The study's kept crossings when they were built from its current trajectories file and zones."""
    kept = StudyCrossings.objects.filter(study=study).first()
    if kept is not None and kept.trajectories_file == results.trajectories.name and kept.zones_digest == digest:
        return kept
    return None


def store_study_crossings(*, study: Study, results: StudyResults, trajectories: Trajectories) -> int:
    """Build the study's crossings from ``trajectories`` (its trajectories file, already read: the measures
    stage's) and keep them for the pages; returns how many there are."""
    zones = site_zone_list(study.site)
    table = _crossings_of(trajectories, zones)
    _keep(study, results, zones_digest(zones), table)
    return len(table)


def study_crossing_table(*, study: Study) -> pd.DataFrame | None:
    """The study's crossings (``core.behaviour.ALL_COLUMNS``; ``track_id`` as text): the kept ones, else built
    from the stored trajectories and kept; None when the study has no trajectories (not analysed).

    Raises:
        ResultsFileError: the trajectories file cannot be read.
    """
    return load_study_crossings(study=study)[0]


def load_study_crossings(*, study: Study) -> tuple[pd.DataFrame | None, bool]:
    """:func:`study_crossing_table` and whether it was built now from the stored trajectories (none was kept
    for the current analysis and zones: a study analysed before the measures stage kept its crossings).

    Raises:
        ResultsFileError: the trajectories file cannot be read.
    """
    results = StudyResults.objects.filter(study=study).first()
    if results is None or not results.trajectories:
        return None, False
    zones = site_zone_list(study.site)
    digest = zones_digest(zones)
    kept = _kept_row(study, results, digest)
    if kept is not None:
        return _from_rows(kept.rows), False
    table = _compute(results, zones)
    _keep(study, results, digest, table)
    return table, True


@dataclass(frozen=True)
class SiteCrossings:
    """All of a site's crossings (``study`` column: the study's pk), the studies they came from, those that
    could not be read (name and message) and those whose crossings were not kept and were built in this call
    from their stored trajectories (names: studies analysed before the measures stage kept them)."""

    table: pd.DataFrame
    studies: list[Study]
    problems: list[tuple[str, str]]
    computed_now: list[str] = field(default_factory=list)


def site_crossing_table(*, site: Site) -> SiteCrossings:
    """The crossings of every analysed study of ``site`` (:func:`study_crossing_table` of each)."""
    parts: list[pd.DataFrame] = []
    studies: list[Study] = []
    problems: list[tuple[str, str]] = []
    computed_now: list[str] = []
    for study in site.studies.filter(results__isnull=False).select_related("site").order_by("recorded_on", "pk"):
        try:
            table, built = load_study_crossings(study=study)
        except ResultsFileError as exc:
            problems.append((study.name, str(exc)))
            continue
        if table is None:
            continue
        if built:
            computed_now.append(study.name)
        studies.append(study)
        parts.append(table.assign(study=study.pk))
    if not parts:
        empty = crossings_frame([], []).assign(study=pd.Series(dtype=np.int64))
        return SiteCrossings(empty, studies, problems, computed_now)
    return SiteCrossings(pd.concat(parts, ignore_index=True), studies, problems, computed_now)


def intersection_centre(zones: tuple[Zone, ...]) -> np.ndarray:
    """The site's centre for the flows' corner names (:attr:`core.behaviour.Roadway.centre`)."""
    return roadway_of(zones).centre
