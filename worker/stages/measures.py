"""The safety-measures stage: a study's trajectories file → conflicts (rows, CSV, summary, curves), the
movements learned, and the turning-movement and crosswalk counts (counts.csv).

Re-classification without recomputing the tracks: this stage reads the stored trajectories, so
a change of thresholds or zones re-runs only it (its fingerprint says when nothing changed). The counts come
from the same trajectories, zones and movements, so the fingerprint covers them too; an analysis stored before
the counts existed has no counts file and is run again rather than kept. The pedestrians' crossings and activity
summary are kept here too, from the same trajectories (:mod:`worker.stages.behaviour`).
"""

from __future__ import annotations

import datetime as dt
import io
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from calibration.services import site_export
from config.storage import local_path
from conflicts.evidence import AROUND_MIN_TTC_S
from conflicts.models import StudyResults
from conflicts.movement_services import movements_fingerprint_payload, site_movement_paths
from conflicts.results_files import results_files_swap
from conflicts.services import conflicts_store
from conflicts.site_summaries import summary_store
from core.fingerprint import fingerprint_of
from core.measures import (
    LIST_FILES,
    ConflictSettings,
    ConflictTable,
    SiteMovements,
    Trajectories,
    TrajectoryError,
    assign_movements,
    find_conflicts,
    movements_to_json,
    read_trajectories,
    summarize,
    write_conflicts,
    write_flag_list,
    write_summary,
    zones_from_site,
)
from core.measures.counts import DEFAULT_INTERVAL_S, Counts, count_study, write_counts
from jobs.models import Job
from jobs.runner import JobOutcome
from jobs.services import ProgressReporter
from video_ingest.models import Study
from worker.stages.behaviour import fill_in_behaviour, keep_behaviour

CONFLICT_STAGES = {"Reading trajectories": (0, 20), "Computing measures": (20, 85), "Saving conflicts": (85, 100)}


def study_conflict_settings(study: Study) -> ConflictSettings:
    return ConflictSettings(  # the study's trajectories are tracked, not exact
        ttc_conflict_s=study.ttc_conflict_s, ttc_serious_s=study.ttc_serious_s, pet_window_s=study.pet_window_s
    ).for_tracked()


def _fingerprint(
    results: StudyResults, settings: ConflictSettings, zones: list[dict[str, Any]], movements: list[dict[str, Any]]
) -> str:
    payload = {"tracking": results.tracking_fingerprint, "settings": repr(settings), "zones": zones}
    if movements:  # without site movements the fingerprint stays what it was (no needless re-run)
        payload["movements"] = movements
    return fingerprint_of(payload)


def _finite(values: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=np.float64)]


def conflict_curves(table: ConflictTable) -> dict[str, Any]:
    """The curves JSON of StudyResults: TTC and both speeds within ±3 s of each flag's minimum (every list)."""
    curves = {}
    for conflict_id in table.flags["conflict_id"]:
        ind = table.indicators_of(conflict_id)
        near = np.abs(ind.t - ind.t_min_ttc) <= AROUND_MIN_TTC_S
        curves[str(conflict_id)] = {
            "t": _finite(ind.t[near]),
            "ttc": _finite(np.where(ind.valid, ind.ttc, np.nan)[near]),
            "first_speed": _finite(ind.first.speed[near]),
            "second_speed": _finite(ind.second.speed[near]),
        }
    return {"conflicts": curves}


def movements_file(table: ConflictTable, trajectories: Trajectories) -> dict[str, Any]:
    """The movements file of an analysis (none learned: an empty list)."""
    movements = table.movements or SiteMovements.none(trajectories.n_tracks)
    return movements_to_json(movements, [str(i) for i in trajectories.track_ids])


def study_counts_file(
    table: ConflictTable, trajectories: Trajectories, settings: ConflictSettings, start: dt.datetime
) -> tuple[Counts, str]:
    """The counts of an analysis (15-minute intervals on the study clock, from its trajectories, zones and
    movements) and their counts file (design.md; ``interval_start`` as ISO local time from ``start``)."""
    counts = count_study(
        trajectories, table.zones, table.movements, interval_s=DEFAULT_INTERVAL_S,
        min_track_duration_s=settings.min_track_duration_s, settings=settings,
    )  # fmt: skip
    buffer = io.StringIO()
    write_counts(counts.table, buffer, start=start)
    return counts, buffer.getvalue()


def study_conflicts(*, job: Job, make_reporter: Callable[[dict[str, tuple[int, int]]], ProgressReporter]) -> JobOutcome:
    report = make_reporter(CONFLICT_STAGES)
    if job.study_id is None:
        return JobOutcome(Job.State.REJECTED, "This job belongs to no study.")
    study = Study.objects.select_related("site").get(pk=job.study_id)
    results = StudyResults.objects.filter(study=study).first()
    if results is None or not results.trajectories:
        return JobOutcome(Job.State.REJECTED, "There are no trajectories yet: run the tracking stage first.")
    settings = study_conflict_settings(study)
    zones = site_export(site=study.site)["zones"]
    paths = site_movement_paths(site=study.site)  # learned from all the site's studies, named by the engineer
    fingerprint = _fingerprint(results, settings, zones, movements_fingerprint_payload(paths))
    if fingerprint == results.conflicts_fingerprint and results.conflicts_csv and results.counts_csv:
        kept = fill_in_behaviour(study=study, results=results)
        return JobOutcome(Job.State.SUCCEEDED, stage=f"Nothing changed since the last run: conflicts kept{kept}")
    report("Reading trajectories", 0.0)
    try:
        with local_path(results.trajectories) as path:
            trajectories = read_trajectories(path)
    except TrajectoryError as problem:
        return JobOutcome(Job.State.REJECTED, f"The trajectories file cannot be analysed: {problem}")
    report("Computing measures", 0.0)
    site_zones = zones_from_site({"zones": zones})
    # The site's movements when it has any; else the study's own are learned inside find_conflicts.
    movements = assign_movements(trajectories, paths, site_zones, settings) if paths else None
    table = find_conflicts(trajectories, settings=settings, zones=site_zones, movements=movements)
    report("Saving conflicts", 0.0)
    start = dt.datetime.combine(study.recorded_on, study.start_time)
    buffers = {name: io.StringIO() for name in ("conflicts", "needs_look", "overlaps", "summary")}
    write_conflicts(table.conflicts, buffers["conflicts"])
    write_flag_list(table.needs_look, buffers["needs_look"])
    write_flag_list(table.overlaps, buffers["overlaps"])
    # Only the conflict table counts in the rates: needs-a-look flags and overlaps are not conflicts.
    write_summary(summarize(table.conflicts, start=start, span_s=table.span_s), buffers["summary"])
    curves = json.dumps(conflict_curves(table), allow_nan=False)
    counts, counts_text = study_counts_file(table, trajectories, settings, start)
    files = {
        "conflicts_csv": ("conflicts.csv", buffers["conflicts"].getvalue()),
        "needs_look_csv": (LIST_FILES["needs_look"], buffers["needs_look"].getvalue()),
        "overlaps_csv": (LIST_FILES["overlap"], buffers["overlaps"].getvalue()),
        "summary_csv": ("summary.csv", buffers["summary"].getvalue()),
        "curves": ("conflict-curves.json", curves),
        "movements": ("movements.json", json.dumps(movements_file(table, trajectories))),
        "counts_csv": ("counts.csv", counts_text),
    }
    # One swap: the conflict rows, every file and the fingerprint change together or not at all.
    with results_files_swap(results=results, files=files):
        stored = conflicts_store(study=study, conflicts=table.flags.to_dict("records"))
        results.conflicts_fingerprint = fingerprint
        # The site's counts page reads these rows, not the file; stored here so they are never another run's.
        summary_store(study=study, counts=counts.table, counts_file=results.counts_csv.name or "")
    # After the swap: the results row is saved, so the activity summary's key (its save time) is final.
    behaviour = keep_behaviour(study=study, results=results, trajectories=trajectories)
    warnings = (
        f"; {len(table.warnings)} warning(s): " + "; ".join(w.message for w in table.warnings[:3])
        if (table.warnings)
        else ""
    )
    lists = f" ({len(table.needs_look)} more need a look, {len(table.overlaps)} overlaps)"
    return JobOutcome(Job.State.SUCCEEDED, stage=f"{stored} conflicts{lists}{warnings}{behaviour}")
