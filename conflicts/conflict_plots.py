"""Plotly figures of one conflict's page: its TTC curve, the two speed profiles, the replay on the plan.

Pure (numpy only, no Django), in the conventions of :mod:`conflicts.plots` (plain dicts for plotly.js,
typed arrays for long series, plan metres).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from conflicts.plots import Figure, FloatArray, PlotFrame, colour_of, data_bounds, plain, plot_text

#: The first and second road user of a conflict told apart by the line's dash, as their colour is their class's
#: (:data:`conflicts.plots.CLASS_COLOURS`, the overview's): two cars are both blue, one solid, one dashed.
DASHES = ("solid", "dash")
#: The legend's title on the conflict's plots, saying what the dashes mean.
DASH_WORDS = "colour: class · solid: first road user · dashed: second"

# --- One conflict ----------------------------------------------------------------------------


def ttc_figure(
    *,
    t: FloatArray,
    ttc: FloatArray,
    t_min: float,
    ttc_min: float | None,
    conflict_s: float,
    serious_s: float,
) -> Figure:
    """TTC over time (seconds from the minimum), the minimum marked, the SSAM thresholds as lines."""
    rel = np.asarray(t, dtype=np.float64) - t_min
    data: list[dict[str, Any]] = []
    if len(rel):
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": plain(rel, 3),
                "y": plain(ttc, 3),
                "name": "TTC",
                "line": {"color": "#1f77b4", "width": 2},
                "hovertemplate": "%{x:+.1f} s: TTC %{y:.2f} s<extra></extra>",
            }
        )
    if ttc_min is not None:
        data.append(
            {
                "type": "scatter",
                "mode": "markers+text",
                "x": [0.0],
                "y": [round(ttc_min, 3)],
                "name": "minimum",
                "text": [f"min TTC {ttc_min:.2f} s"],
                "textposition": "bottom right",
                "marker": {"size": 11, "color": "#d62728", "symbol": "diamond"},
            }
        )
    top = max([conflict_s * 2, *(v for v in plain(ttc) if v is not None)], default=conflict_s * 2)
    layout: dict[str, Any] = {
        "height": 300,
        "margin": {"l": 50, "r": 10, "t": 10, "b": 40},
        "showlegend": False,
        "xaxis": {"title": {"text": "time from minimum TTC (s)"}, "zeroline": True},
        "yaxis": {"title": {"text": "TTC (s)"}, "rangemode": "tozero", "range": [0, min(top, 10.0) * 1.05]},
        "shapes": [
            {
                "type": "line",
                "xref": "paper",
                "x0": 0,
                "x1": 1,
                "y0": level,
                "y1": level,
                "line": {"dash": "dot", "color": colour, "width": 1},
            }
            for level, colour in ((conflict_s, "#ff7f0e"), (serious_s, "#d62728"))
        ],
        "annotations": [
            {
                "xref": "paper",
                "x": 1,
                "y": level,
                "text": label,
                "showarrow": False,
                "xanchor": "right",
                "yanchor": "bottom",
                "font": {"size": 10, "color": colour},
            }
            for level, label, colour in (
                (conflict_s, f"conflict ≤ {conflict_s:g} s", "#ff7f0e"),
                (serious_s, f"serious ≤ {serious_s:g} s", "#d62728"),
            )
        ],
    }
    if not len(rel):
        layout["annotations"].append(
            {
                "xref": "paper",
                "yref": "paper",
                "x": 0.5,
                "y": 0.9,
                "showarrow": False,
                "text": "No TTC curve stored for this conflict: only its minimum.",
            }
        )
        layout["xaxis"]["range"] = [-3, 3]
    return {"data": data, "layout": layout}


def speed_profiles_figure(
    *,
    series: Sequence[tuple[str, str, FloatArray, FloatArray]],
    t_min: float,
    speed_label: str = "m/s",
    per_m_s: float = 1.0,
) -> Figure:
    """Speed over time (seconds from the minimum TTC) of each ``(label, road user class, t, speed in m/s)``,
    in the reader's unit (``per_m_s`` of ``speed_label`` in one m/s); coloured by class, the first solid."""
    unit = plot_text(speed_label)
    data = [
        {
            "type": "scatter",
            "mode": "lines",
            "x": plain(np.asarray(t) - t_min, 3),
            "y": plain(np.asarray(speed, dtype=np.float64) * per_m_s, 3),
            "name": plot_text(label),
            "line": {"color": colour_of(road_user_class), "width": 2, "dash": DASHES[min(k, 1)]},
            "hovertemplate": f"%{{x:+.1f}} s: %{{y:.2f}} {unit}",
        }
        for k, (label, road_user_class, t, speed) in enumerate(series)
    ]
    return {
        "data": data,
        "layout": {
            "height": 300,
            "margin": {"l": 50, "r": 10, "t": 10, "b": 40},
            "legend": {"orientation": "h", "y": 1.12, "title": {"text": DASH_WORDS}},
            "xaxis": {"title": {"text": "time from minimum TTC (s)"}},
            "yaxis": {"title": {"text": f"speed ({unit})"}, "rangemode": "tozero"},
            "shapes": [
                {
                    "type": "line",
                    "yref": "paper",
                    "x0": 0,
                    "x1": 0,
                    "y0": 0,
                    "y1": 1,
                    "line": {"dash": "dot", "color": "#888", "width": 1},
                }
            ],
        },
    }


@dataclass(frozen=True)
class RoadUserWindow:
    """One road user's samples around a moment: (N,) arrays on the study clock, plan metres."""

    label: str
    road_user_class: str
    t: FloatArray
    x: FloatArray
    y: FloatArray
    heading_deg: FloatArray
    length: FloatArray
    width: FloatArray


def footprint(x: float, y: float, heading_deg: float, length: float, width: float, *, disc: bool) -> FloatArray:
    """(M, 2) closed outline: a disc of diameter ``length`` (pedestrians) or a heading-aligned rectangle."""
    if disc:
        radius = (max(length, width) if max(length, width) > 0 else 0.6) / 2
        angles = np.linspace(0.0, 2 * np.pi, 17)
        return np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])
    h = math.radians(heading_deg if math.isfinite(heading_deg) else 0.0)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]], dtype=np.float64) * [length / 2, width / 2]
    rotation = np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])
    return local @ rotation.T + [x, y]


def _outline_at(frame: PlotFrame, user: RoadUserWindow, when: float, tolerance: float) -> tuple[list, list]:
    if not len(user.t):
        return [], []
    k = int(np.argmin(np.abs(user.t - when)))
    if abs(user.t[k] - when) > tolerance:
        return [], []
    shape = footprint(
        user.x[k], user.y[k], user.heading_deg[k], user.length[k], user.width[k], disc=user.road_user_class == "person"
    )
    px, py = frame.xy(shape[:, 0], shape[:, 1])
    return plain(px, 3), plain(py, 3)


def conflict_replay_figure(
    *,
    frame: PlotFrame,
    first: RoadUserWindow,
    second: RoadUserWindow,
    t_min: float,
    point: tuple[float, float],
    max_frames: int = 121,
) -> Figure:
    """The two road users' paths, their footprints replayed with a slider, and the min-TTC point; each road user
    in its class's colour, the first's path and outline solid, the second's dashed."""
    times = np.unique(np.round(np.concatenate([first.t, second.t]), 3))
    if len(times) > max_frames:
        times = times[np.linspace(0, len(times) - 1, max_frames).astype(np.int64)]
    steps = np.diff(times)
    tolerance = 1.5 * float(np.median(steps)) if len(steps) else 0.5
    colours = (colour_of(first.road_user_class), colour_of(second.road_user_class))
    data: list[dict[str, Any]] = []
    for user, colour, dash in zip((first, second), colours, DASHES, strict=True):
        px, py = frame.xy(user.x, user.y)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": plain(px, 3),
                "y": plain(py, 3),
                "name": plot_text(user.label),
                "line": {"color": colour, "width": 2, "dash": dash},
                "text": plain(user.t - t_min, 2),
                "hovertemplate": "%{text:+.1f} s<extra>" + plot_text(user.label) + "</extra>",
            }
        )
    start = float(times[int(np.argmin(np.abs(times - t_min)))]) if len(times) else t_min
    for user, colour, dash in zip((first, second), colours, DASHES, strict=True):
        ox, oy = _outline_at(frame, user, start, tolerance)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "fill": "toself",
                "x": ox,
                "y": oy,
                "showlegend": False,
                "name": f"{plot_text(user.label)} footprint",
                "line": {"color": colour, "width": 2, "dash": dash},
                "hoverinfo": "name",
                "fillcolor": colour + "66",
            }
        )
    cx, cy = frame.xy([point[0]], [point[1]])
    data.append(
        {
            "type": "scatter",
            "mode": "markers",
            "x": plain(cx),
            "y": plain(cy),
            "name": "min TTC point",
            "marker": {"symbol": "x", "size": 12, "color": "#000"},
        }
    )
    frames = []
    for k, when in enumerate(times):
        outlines = [_outline_at(frame, user, float(when), tolerance) for user in (first, second)]
        frames.append({"name": str(k), "traces": [2, 3], "data": [{"x": o[0], "y": o[1]} for o in outlines]})
    all_x = np.concatenate([frame.xy(u.x, u.y)[0] for u in (first, second)] + [cx])
    all_y = np.concatenate([frame.xy(u.x, u.y)[1] for u in (first, second)] + [cy])
    bounds = data_bounds(all_x, all_y, margin=4.0 * frame.units_per_metre, minimum=15.0 * frame.units_per_metre)
    layout = frame.layout(bounds=bounds, height=480)
    animate = {"mode": "immediate", "frame": {"duration": 0, "redraw": False}, "transition": {"duration": 0}}
    layout["legend"] = {"orientation": "h", "x": 0, "y": 1.02, "yanchor": "bottom", "title": {"text": DASH_WORDS}}
    layout["margin"] = {"l": 50, "r": 10, "t": 30, "b": 40}
    layout["sliders"] = [
        {
            "active": int(np.argmin(np.abs(times - t_min))) if len(times) else 0,
            "x": 0.1,
            "len": 0.9,
            "currentvalue": {"prefix": "t − t(min TTC) = ", "suffix": " s"},
            "pad": {"t": 50},
            "steps": [
                {"method": "animate", "label": f"{when - t_min:+.1f}", "args": [[str(k)], animate]}
                for k, when in enumerate(times)
            ],
        }
    ]
    layout["updatemenus"] = [
        {
            "type": "buttons",
            "showactive": False,
            "x": 0.1,
            "y": 0,
            "xanchor": "right",
            "yanchor": "top",
            "direction": "left",
            "pad": {"t": 87, "r": 10},
            "buttons": [
                {
                    "label": "▶",
                    "method": "animate",
                    "args": [None, {**animate, "frame": {"duration": 100, "redraw": False}, "fromcurrent": True}],
                },
                {"label": "❚❚", "method": "animate", "args": [[None], animate]},
            ],
        }
    ]
    return {"data": data, "layout": layout, "frames": frames}
