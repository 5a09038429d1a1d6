"""The figures of one conflict's page, read from the study's results files (:mod:`conflicts.conflict_plots`
draws them): its TTC curve, the two road users' speeds, the replay on the plan; a pedestrian's attention
(:mod:`conflicts.attention_figures`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from accounts.units import SpeedUnit
from conflicts import conflict_plots
from conflicts import selectors as sel
from conflicts.attention_figures import conflict_attention
from conflicts.models import Conflict, StudyResults
from conflicts.plot_frame import PlotFrame


def _window(series: sel.TrackSeries | None, label: str) -> conflict_plots.RoadUserWindow | None:
    if series is None or not len(series):
        return None
    return conflict_plots.RoadUserWindow(
        label, series.road_user_class, series.t, series.x, series.y, series.heading_deg, series.length, series.width
    )


def conflict_figures(
    conflict: Conflict, results: StudyResults | None, *, frame: PlotFrame, unit: SpeedUnit, window_s: float = 3.0
) -> dict[str, Any]:
    """TTC curve, speed profiles (in the reader's ``unit``) and plan replay on ``frame``; the speeds come from
    the trajectories without a curve; ``problems``: what could not be read."""
    study, t = conflict.study, conflict.t_min_ttc
    labels = (f"{conflict.first_class} {conflict.first_id}", f"{conflict.second_class} {conflict.second_id}")
    classes = (conflict.first_class, conflict.second_class)
    found: dict[str, Any] = {"problems": []}
    curve: dict[str, Any] = {}
    first = second = store = None
    try:
        curve = sel.conflict_curves(results=results).get(str(conflict.conflict_id), {})
    except sel.ResultsFileError as exc:
        found["problems"].append(str(exc))
    try:
        store = sel.trajectory_store(results=results)
        if store is not None:
            first = store.series(conflict.first_id, t - window_s, t + window_s)
            second = store.series(conflict.second_id, t - window_s, t + window_s)
    except sel.ResultsFileError as exc:
        found["problems"].append(str(exc))
    found["attention"] = conflict_attention(store, conflict.first_id, conflict.second_id, t)
    curve_t = np.asarray(curve.get("t") or [], dtype=float)
    curve_ttc = np.asarray([np.nan if v is None else v for v in curve.get("ttc") or []], dtype=float)
    if len(curve_t) != len(curve_ttc):
        curve_t = curve_ttc = np.zeros(0)
    found["ttc"] = conflict_plots.ttc_figure(
        t=curve_t,
        ttc=curve_ttc,
        t_min=t,
        ttc_min=conflict.ttc,
        conflict_s=study.ttc_conflict_s,
        serious_s=study.ttc_serious_s,
    )
    speeds = []
    for label, cls, key, series in zip(labels, classes, ("first_speed", "second_speed"), (first, second), strict=True):
        values = curve.get(key)
        if values is not None and len(values) == len(curve_t) and len(curve_t):
            measured = np.asarray([np.nan if v is None else v for v in values], dtype=float)
            speeds.append((label, cls, curve_t, measured))
            found["speed_source"] = "the TTC curves file"
        elif series is not None and len(series):
            speeds.append((label, cls, series.t, series.speed))
            found.setdefault("speed_source", "the trajectories file")
    found["speeds"] = (
        conflict_plots.speed_profiles_figure(series=speeds, t_min=t, **unit.plot_args()) if speeds else None
    )
    a, b = _window(first, labels[0]), _window(second, labels[1])
    found["replay"] = (
        conflict_plots.conflict_replay_figure(frame=frame, first=a, second=b, t_min=t, point=(conflict.x, conflict.y))
        if a and b
        else None
    )
    return found
