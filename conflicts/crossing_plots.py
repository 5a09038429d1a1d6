"""The pedestrian crossings on the site plan: each crossing a line coloured by its kind, the flows between the
corners as arrows, and a site's hot spots with their counts (pure: numpy and pandas only, no Django; the plot
helpers of :mod:`.plots`).

Traces carry ``meta.role`` (``crossing``, ``flow``, ``hot-spot``) with the kind, the count or the hot spot's
label, for the pages' tests.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from conflicts.count_plots import ZoneRow, arrow_trace, arrow_width
from conflicts.plots import PALETTE, Figure, PlotFrame, fitted_bounds, plain, plot_text, zone_traces

#: The colour of each kind of crossing: on a crosswalk, near one, away from any.
KIND_COLOURS = {"crosswalk": "#1b7837", "near": "#f1a340", "away": "#b2182b"}
KIND_WORDS = {"crosswalk": "on a crosswalk", "near": "near a crosswalk", "away": "away from the crosswalks"}
#: At most this many crossings are drawn one by one (the busiest study's are thinned evenly).
MAX_CROSSING_LINES = 3000


def _kind_trace(frame: PlotFrame, rows: pd.DataFrame, kind: str) -> dict[str, Any]:
    """All of one kind's crossings as one trace of line segments (NaN breaks between them)."""
    n = len(rows)
    xs = np.full(3 * n, np.nan)
    ys = np.full(3 * n, np.nan)
    px0, py0 = frame.xy(rows["x_start"].to_numpy(float), rows["y_start"].to_numpy(float))
    px1, py1 = frame.xy(rows["x_end"].to_numpy(float), rows["y_end"].to_numpy(float))
    xs[0::3], xs[1::3], ys[0::3], ys[1::3] = px0, px1, py0, py1
    return {
        "type": "scatter", "mode": "lines", "x": plain(xs, 2), "y": plain(ys, 2),
        "name": f"{KIND_WORDS[kind]} ({n})", "legendgroup": kind,
        "line": {"width": 1.6, "color": KIND_COLOURS[kind]}, "opacity": 0.7, "hoverinfo": "skip",
        "meta": {"role": "crossing", "kind": kind, "count": n},
    }  # fmt: skip


def _thinned(crossings: pd.DataFrame) -> pd.DataFrame:
    if len(crossings) <= MAX_CROSSING_LINES:
        return crossings
    keep = np.linspace(0, len(crossings) - 1, MAX_CROSSING_LINES).round().astype(int)
    return crossings.iloc[np.unique(keep)]


def crossings_figure(
    *, frame: PlotFrame, zones: Sequence[ZoneRow], crossings: pd.DataFrame, edges: pd.DataFrame
) -> Figure:
    """The study's crossings (one line each from where the pedestrian stepped out to where they stepped up,
    coloured by kind) and the flow arrows between the corners (``edges``: :func:`core.behaviour.flow_edges`),
    as wide as their count and labelled with it."""
    data: list[dict[str, Any]] = zone_traces(
        frame, [(name, poly) for name, kind, poly in zones if kind in ("crosswalk", "sidewalk")]
    )
    drawn = _thinned(crossings)
    for kind in KIND_COLOURS:
        rows = drawn[drawn["kind"] == kind]
        if len(rows):
            data.append(_kind_trace(frame, rows, kind))
    busiest = int(edges["count"].max()) if len(edges) else 0
    for i, e in enumerate(edges.itertuples(index=False)):
        a = np.array([e.x_from, e.y_from], dtype=np.float64)
        b = np.array([e.x_to, e.y_to], dtype=np.float64)
        if float(np.hypot(*(b - a))) < 1e-6:
            continue
        n = int(e.count)
        trace = arrow_trace(
            frame, np.array([a, b]), n=n, width=arrow_width(n, busiest), colour=PALETTE[i % len(PALETTE)],
            name="flows", hover=f"{plot_text(e.origin)} → {plot_text(e.destination)}: {n} crossings",
            meta={"role": "flow", "origin": str(e.origin), "destination": str(e.destination), "count": n},
        )  # fmt: skip
        trace["opacity"] = 0.55
        data.append(trace)
    xs = [np.asarray(t["x"], dtype=np.float64) for t in data if t.get("meta", {}).get("role") in ("crossing", "flow")]
    ys = [np.asarray(t["y"], dtype=np.float64) for t in data if t.get("meta", {}).get("role") in ("crossing", "flow")]
    layout = frame.layout(bounds=fitted_bounds(frame, xs, ys, margin_m=6.0, minimum_m=30.0), height=620)
    layout["showlegend"] = True
    layout["legend"] = {"orientation": "h", "y": -0.08}
    return {"data": data, "layout": layout}


def hot_spots_figure(
    *, frame: PlotFrame, zones: Sequence[ZoneRow], crossings: pd.DataFrame, spots: pd.DataFrame
) -> Figure:
    """A site's off-crosswalk crossings (faint, by kind) and its hot spots (``spots``:
    :func:`core.behaviour.hot_spot_table`): each hot spot's mean line, as wide as its count, labelled
    ``#label: count`` at its middle."""
    data: list[dict[str, Any]] = zone_traces(
        frame, [(name, poly) for name, kind, poly in zones if kind in ("crosswalk", "sidewalk")]
    )
    off = _thinned(crossings[crossings["kind"].isin(["near", "away"])])
    for kind in ("near", "away"):
        rows = off[off["kind"] == kind]
        if len(rows):
            trace = _kind_trace(frame, rows, kind)
            trace["opacity"] = 0.3
            data.append(trace)
    busiest = int(spots["count"].max()) if len(spots) else 0
    for s in spots.itertuples(index=False):
        px, py = frame.xy(np.array([s.x_a, s.x_b]), np.array([s.y_a, s.y_b]))
        cx, cy = frame.xy(np.array([s.x]), np.array([s.y]))
        width = arrow_width(int(s.count), busiest) + 2.0
        where = f" near {plot_text(s.crosswalk)}" if s.crosswalk else ""
        data.append({
            "type": "scatter", "mode": "lines", "x": plain(px, 2), "y": plain(py, 2), "showlegend": False,
            "line": {"width": width, "color": "#542788"}, "opacity": 0.8,
            "hovertemplate": f"hot spot {int(s.label) + 1}{where}: {int(s.count)} crossings from {int(s.studies)} "
            f"studies<extra></extra>",
            "meta": {"role": "hot-spot", "label": int(s.label) + 1, "count": int(s.count)},
        })  # fmt: skip
        data.append({
            "type": "scatter", "mode": "text", "x": plain(cx, 2), "y": plain(cy, 2), "showlegend": False,
            "text": [f"#{int(s.label) + 1}: {int(s.count)}"], "textposition": "middle right",
            "textfont": {"size": 13, "color": "#542788"}, "hoverinfo": "skip",
            "meta": {"role": "hot-spot-label", "label": int(s.label) + 1},
        })  # fmt: skip
    drawn = [t for t in data if t.get("meta", {}).get("role") in ("crossing", "hot-spot")]
    xs = [np.asarray(t["x"], dtype=np.float64) for t in drawn]
    ys = [np.asarray(t["y"], dtype=np.float64) for t in drawn]
    layout = frame.layout(bounds=fitted_bounds(frame, xs, ys, margin_m=6.0, minimum_m=30.0), height=620)
    layout["showlegend"] = True
    layout["legend"] = {"orientation": "h", "y": -0.08}
    return {"data": data, "layout": layout}
