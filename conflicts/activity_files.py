"""Each study's activity summary, kept as a results file, and a site's map as the sum of its studies'.

A study's summary (``core.behaviour.activity.summarise`` over its pedestrian steps) is an ``.npz`` beside its
other results files, ``studies/<id>/results/activity-<key>.npz``, where the key is a digest of the
trajectories file it was computed from (its name and the results' save time) and of the map's settings.
The analysis's measures stage computes it from the trajectories it has just read and stores it
(:func:`store_study_activity`), so pages only load it; for a study analysed before that, the first read computes
it from the columnar trajectories cache and stores it (:func:`activity_kept` tells a page it will), and an
earlier analysis's file is deleted whenever a new one is stored. A site's
map adds the summaries of its analysed studies (:func:`site_activity`): no study's trajectories are read
again, and there is no table in the database (nothing to migrate).
"""

from __future__ import annotations

import hashlib
import io
import logging
from collections.abc import Iterable

import numpy as np
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage

from conflicts.models import StudyResults
from conflicts.results_files import _file_key, _memo, trajectory_store
from core.behaviour.activity import VERSION, ActivityConfig, ActivitySummary, combine, summarise
from core.measures import PEDESTRIAN, Trajectories

log = logging.getLogger(__name__)
CONFIG = ActivityConfig()


def _folder(results: StudyResults) -> str:
    return f"studies/{results.study_id}/results"


def activity_name(results: StudyResults, config: ActivityConfig = CONFIG) -> str:
    """The storage name of the study's current summary (see the module docstring)."""
    key = "|".join(map(str, (*_file_key(results, "trajectories"), VERSION, config)))
    return f"{_folder(results)}/activity-{hashlib.sha1(key.encode()).hexdigest()[:20]}.npz"


def compute_study_activity(results: StudyResults, config: ActivityConfig = CONFIG) -> ActivitySummary | None:
    """The summary of the study's pedestrian steps, from its trajectories (None without a file)."""
    store = trajectory_store(results=results)
    if store is None:
        return None
    person = np.array([c == "person" for c in store.track_class], bool)
    track = np.repeat(np.arange(len(store.track_ids)), np.diff(store.starts))
    rows = person[track] if track.size else np.zeros(0, bool)
    t = store.column("t")
    seconds = float(t.max() - t.min() + store.dt) if len(t) else 0.0
    return summarise(
        np.asarray(store.column("x"))[rows],
        np.asarray(store.column("y"))[rows],
        np.asarray(store.column("vx"))[rows],
        np.asarray(store.column("vy"))[rows],
        dt=store.dt,
        seconds=seconds,
        config=config,
    )


def activity_of_trajectories(traj: Trajectories, config: ActivityConfig = CONFIG) -> ActivitySummary:
    """The summary of ``traj``'s pedestrian steps: what :func:`compute_study_activity` makes of the same file."""
    rows = traj.category == PEDESTRIAN
    seconds = float(traj.t.max() - traj.t.min() + traj.dt) if traj.n_rows else 0.0
    return summarise(traj.x[rows], traj.y[rows], traj.vx[rows], traj.vy[rows], dt=traj.dt, seconds=seconds,
                     config=config)  # fmt: skip


def activity_kept(*, results: StudyResults | None, config: ActivityConfig = CONFIG) -> bool:
    """Whether the study's summary is stored for its current analysis (a page then only loads it); True without
    trajectories (nothing to compute)."""
    if results is None or not results.trajectories:
        return True
    return bool(default_storage.exists(activity_name(results, config)))


def store_study_activity(
    *, results: StudyResults, trajectories: Trajectories, config: ActivityConfig = CONFIG
) -> ActivitySummary:
    """Compute the study's summary from ``trajectories`` (its trajectories file, already read: the measures
    stage's, after the results were saved) and store it, replacing an earlier analysis's."""
    summary = activity_of_trajectories(trajectories, config)
    _store(results, activity_name(results, config), summary)
    return summary


def _store(results: StudyResults, name: str, summary: ActivitySummary) -> None:
    buffer = io.BytesIO()
    summary.save(buffer)
    _discard_others(results, keep=name)
    if default_storage.exists(name):
        default_storage.delete(name)
    default_storage.save(name, ContentFile(buffer.getvalue()))


def _load(name: str) -> ActivitySummary:
    with default_storage.open(name, "rb") as handle, np.load(io.BytesIO(handle.read())) as arrays:
        return ActivitySummary.from_npz(arrays)


def study_activity(*, results: StudyResults | None, config: ActivityConfig = CONFIG) -> ActivitySummary | None:
    """The study's summary: loaded from its results file, or computed and stored (None without trajectories)."""
    if results is None or not results.trajectories:
        return None
    name = activity_name(results, config)

    def load() -> ActivitySummary | None:
        if default_storage.exists(name):
            try:
                return _load(name)
            except (OSError, ValueError, KeyError):
                log.warning("activity summary %s unreadable: computed again", name, exc_info=True)
        summary = compute_study_activity(results, config)
        if summary is not None:
            _store(results, name, summary)
        return summary

    return _memo(("activity", name), load)


def _discard_others(results: StudyResults, *, keep: str) -> None:
    """Delete the summaries of the study's earlier analyses."""
    folder = _folder(results)
    try:
        _dirs, files = default_storage.listdir(folder)
    except (OSError, NotImplementedError):
        return
    for file in files:
        if file.startswith("activity-") and file.endswith(".npz") and f"{folder}/{file}" != keep:
            default_storage.delete(f"{folder}/{file}")


def site_activity(*, results: Iterable[StudyResults], config: ActivityConfig = CONFIG) -> ActivitySummary:
    """The sum of the studies' summaries (the site's map over all its analysed studies)."""
    parts = [s for s in (study_activity(results=r, config=config) for r in results) if s is not None]
    return combine(parts)
