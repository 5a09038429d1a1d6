"""The activity map's plotly figure: a heatmap of occupancy or dwell over the plan, and direction arrows.

Pure (numpy only), in the conventions of :mod:`conflicts.plots`. On a north-up plan the map is a heatmap of
the grid's cells; on a turned plan or one drawn in its image's pixels the cells are square markers at their
centres (a heatmap needs axis-aligned cells).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from conflicts.plot_frame import PlotFrame
from conflicts.plots import Figure, plain, typed
from core.behaviour.activity import ActivitySummary, arrows

#: The layers a reader may choose, and what their colour bars say.
LAYERS = {"occupancy": ("occupancy_per_h", "person-seconds<br>per cell per hour"),
          "dwell": ("dwell_per_h", "waiting (s)<br>per cell per hour")}  # fmt: skip


def activity_figure(summary: ActivitySummary, *, frame: PlotFrame, layer: str = "occupancy", every: int = 3) -> Figure:
    """The map of ``summary`` on ``frame``: ``layer`` (``occupancy`` or ``dwell``) and the walking direction
    arrows (length: how much the people of the cell agree on it; hover: the mean speed)."""
    field, title = LAYERS.get(layer, LAYERS["occupancy"])
    data: list[dict[str, Any]] = []
    if summary.sums.size:
        values = summary.fields()[field]
        z = np.where(values > 1e-3 * max(float(values.max()), 1e-12), values, np.nan)
        xs, ys = summary.centres()
        if frame.north_up:
            data.append(
                {
                    "type": "heatmap",
                    "x": plain(xs, 2),
                    "y": plain(ys, 2),
                    "z": typed(z),
                    "colorscale": "YlOrRd",
                    "opacity": 0.7,
                    "zmin": 0,
                    "colorbar": {"title": {"text": title}, "thickness": 12},
                    "name": layer,
                    "hovertemplate": "%{z:.1f}<extra></extra>",
                    "hoverongaps": False,
                }
            )
        else:
            gx, gy = np.meshgrid(xs, ys)
            keep = np.isfinite(z)
            px, py = frame.xy(gx[keep], gy[keep])
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": plain(px, 2),
                    "y": plain(py, 2),
                    "name": layer,
                    "marker": {"symbol": "square", "size": 6, "color": plain(z[keep], 3), "colorscale": "YlOrRd",
                               "opacity": 0.7, "colorbar": {"title": {"text": title}, "thickness": 12}},
                    "hovertemplate": "%{marker.color:.1f}<extra></extra>",
                }
            )  # fmt: skip
        data.append(_arrow_trace(arrows(summary, every=every), frame))
    layout = frame.layout(height=560)
    if not summary.sums.size:
        layout.setdefault("annotations", []).append(
            {"xref": "paper", "yref": "paper", "x": 0.5, "y": 0.5, "showarrow": False,
             "text": "No pedestrian was tracked in these studies."}
        )  # fmt: skip
    return {"data": data, "layout": layout}


def _arrow_trace(a: np.ndarray, frame: PlotFrame) -> dict[str, Any]:
    """One line trace of arrows (M, 5) ``x, y, dx, dy, speed``: a shaft and two barbs each, breaks between."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    text: list[str | None] = []
    for x, y, dx, dy, speed in a.tolist():
        head = np.array([x + dx, y + dy])
        back = np.array([-dx, -dy]) * 0.35
        barbs = [head + _turn(back, 25.0), head + _turn(back, -25.0)]
        points = [np.array([x, y]), head, barbs[0], head, barbs[1]]
        px, py = frame.xy([p[0] for p in points], [p[1] for p in points])
        xs += [*np.round(px, 2).tolist(), None]
        ys += [*np.round(py, 2).tolist(), None]
        text += [f"{speed:.2f} m/s"] * len(points) + [None]
    return {
        "type": "scatter",
        "mode": "lines",
        "x": xs,
        "y": ys,
        "text": text,
        "name": "walking direction",
        "line": {"color": "#1f3b73", "width": 1.5},
        "hovertemplate": "mean speed %{text}<extra></extra>",
    }


def _turn(v: np.ndarray, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
