"""A pedestrian conflict's attention: the orientation track, "looked toward the vehicle n s before stepping
out", and the Safe / Watch / Risk level (``core.behaviour.attention``; the method in docs/pedestrian-attention.md).

Read from the study's trajectories (the optional orientation columns of the file; without them the
orientation is unknown and the page says so).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from conflicts.plots import Figure, plain
from conflicts.results_files import TrackSeries, TrajectoryStore
from core.behaviour.attention import LEVEL_NAMES, Attention, analyse
from core.classes import CLASS_CATEGORY
from core.measures import PEDESTRIAN, VEHICLE

#: Seconds before the minimum TTC the analysis looks back (the look before stepping out), and after it.
BEFORE_S, AFTER_S = 12.0, 3.0
LEVEL_COLOURS = {"Safe": "#2ca02c", "Watch": "#ff7f0e", "Risk": "#d62728"}


@dataclass(frozen=True)
class AttentionView:
    """What the conflict page shows: ``sentence``, ``level`` (Safe / Watch / Risk), ``figure`` (or None)."""

    sentence: str
    level: str
    figure: Figure | None


def _pair(first: TrackSeries, second: TrackSeries) -> tuple[TrackSeries, TrackSeries] | None:
    cats = (CLASS_CATEGORY.get(first.road_user_class), CLASS_CATEGORY.get(second.road_user_class))
    if cats == (PEDESTRIAN, VEHICLE):
        return first, second
    if cats == (VEHICLE, PEDESTRIAN):
        return second, first
    return None


def conflict_attention(
    store: TrajectoryStore | None, first_id: str, second_id: str, t_min: float
) -> AttentionView | None:
    """The attention of a pedestrian–vehicle conflict at ``t_min`` (s); None for other pairs or without data."""
    if store is None:
        return None
    first = store.series(first_id, t_min - BEFORE_S, t_min + AFTER_S)
    second = store.series(second_id, t_min - BEFORE_S, t_min + AFTER_S)
    if first is None or second is None or not len(first) or not len(second):
        return None
    pair = _pair(first, second)
    if pair is None:
        return None
    ped, veh = pair
    t, ip, iv = np.intersect1d(np.round(ped.t, 6), np.round(veh.t, 6), return_indices=True)
    if len(t) < 2:
        return None
    cols = ped.columns
    nan = np.full(len(ped), np.nan)
    body = np.asarray(cols.get("body_heading_deg", nan), float)[ip]
    head = np.asarray(cols.get("head_heading_deg", nan), float)[ip]
    conf = np.nan_to_num(np.asarray(cols.get("orientation_conf", nan), float)[ip])
    result = analyse(
        t,
        np.column_stack([ped.x[ip], ped.y[ip]]),
        np.column_stack([ped.vx[ip], ped.vy[ip]]),
        body,
        head,
        conf,
        np.column_stack([veh.x[iv], veh.y[iv]]),
        veh.speed[iv],
        float(np.nanmean(veh.width[iv])) / 2 if len(iv) else 0.9,
    )
    level = LEVEL_NAMES[result.worst]
    has_orientation = bool(np.isfinite(body).any() or np.isfinite(head).any())
    figure = orientation_figure(t - t_min, body, head, result) if has_orientation else None
    return AttentionView(result.sentence(), level, figure)


def _unwrap_near(values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Angles (degrees) moved by whole turns to within 180° of ``reference`` (so lines do not jump at 0/360)."""
    return reference + (values - reference + 180.0) % 360.0 - 180.0


def orientation_figure(rel_t: np.ndarray, body: np.ndarray, head: np.ndarray, result: Attention) -> Figure:
    """Body and head heading and the bearing to the vehicle over time (s from the minimum TTC), degrees;
    the steps where the head looks toward the vehicle marked, the entry into its path a vertical line."""
    bearing = np.unwrap(np.radians(result.bearing_deg))
    bearing_deg = np.degrees(bearing)
    series = [
        ("bearing to the vehicle", bearing_deg, {"color": "#7f7f7f", "dash": "dot", "width": 2}),
        ("body heading", _unwrap_near(body, bearing_deg), {"color": "#1f77b4", "width": 2}),
        ("head heading", _unwrap_near(head, bearing_deg), {"color": "#9467bd", "width": 2}),
    ]
    data: list[dict[str, Any]] = [
        {
            "type": "scatter",
            "mode": "lines",
            "x": plain(rel_t, 3),
            "y": plain(values, 1),
            "name": name,
            "line": line,
            "hovertemplate": f"%{{x:+.1f}} s: {name} %{{y:.0f}}°<extra></extra>",
        }
        for name, values, line in series
    ]
    looks = np.flatnonzero(result.looking)
    if looks.size:
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": plain(rel_t[looks], 3),
                "y": plain(series[2][1][looks], 1),
                "name": "looking toward the vehicle",
                "marker": {"size": 6, "color": "#2ca02c"},
                "hovertemplate": "%{x:+.1f} s: looking toward the vehicle<extra></extra>",
            }
        )
    shapes = []
    if result.entry is not None:
        x = round(float(rel_t[result.entry]), 3)
        shapes.append({"type": "line", "yref": "paper", "x0": x, "x1": x, "y0": 0, "y1": 1, "line": {"dash": "dash"}})
    layout = {
        "height": 300,
        "margin": {"l": 50, "r": 10, "t": 10, "b": 40},
        "legend": {"orientation": "h", "y": -0.25},
        "xaxis": {"title": {"text": "time from minimum TTC (s)"}},
        "yaxis": {"title": {"text": "plan heading (°, 0 = east)"}},
        "shapes": shapes,
    }
    return {"data": data, "layout": layout}
