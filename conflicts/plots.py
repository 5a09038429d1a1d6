"""Plotly figures for the results pages, as plain dicts for plotly.js (pure: numpy only, no Django).

Every builder returns ``{"data": [...], "layout": {...}}`` (plus ``"frames"`` for replays), ready
for ``Plotly.newPlot(element, figure)``. Large arrays go out as plotly.js typed-array specs
(``{"dtype": "f4", "bdata": <base64>}``, 2-D with ``"shape": "rows,cols"``), which plotly.js
decodes without parsing numbers one by one; NaN in a typed line array breaks the line. Small
lists are plain JSON with ``None`` for missing values (JSON has no NaN).

Plan coordinates are metres (x east, y north); how they become plot coordinates over the plan image is
:mod:`conflicts.plot_frame`.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

# The plan frame lives in its own module; its names stay reachable as ``plots.PlotFrame`` etc. for the callers.
from conflicts.plot_frame import PlanBackdrop as PlanBackdrop
from conflicts.plot_frame import PlotFrame as PlotFrame
from conflicts.plot_frame import data_bounds as data_bounds
from conflicts.plot_frame import fitted_bounds as fitted_bounds
from conflicts.plot_frame import plot_frame as plot_frame

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Figure = dict[str, Any]

#: One colour per class, far apart in hue (issue 17: person red and truck brown read as the same red under
#: thin, half-transparent lines): hues at least 30° apart (red, orange, olive, green, blue, purple); grey else.
CLASS_COLOURS = {
    "person": "#d62728",
    "bicycle": "#2ca02c",
    "car": "#1f77b4",
    "motorcycle": "#9467bd",
    "bus": "#ff7f0e",
    "truck": "#8a8a00",
}
#: The conflict markers' colour by severity (darker is worse) and symbol by conflict type, in a fixed order.
SEVERITY_COLOURS = {"serious": "#67001f", "conflict": "#f4a582"}
TYPE_SYMBOLS = ("circle", "square", "diamond", "triangle-up", "cross", "star", "triangle-down", "pentagon")
OTHER_COLOUR = "#7f7f7f"
FIRST_COLOUR, SECOND_COLOUR = "#1f77b4", "#d62728"
#: Colours of lines that are told apart by name (plotly's default qualitative sequence).
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
CONFIG = {"responsive": True, "displaylogo": False}
_DTYPES = {"float32": "f4", "float64": "f8", "int32": "i4", "int16": "i2", "uint8": "u1", "int8": "i1"}


#: Characters that Plotly reads as markup (``<b>``, ``<br>``, ``<a href>``), entities or a hover template
#: (``%{...}``), written as numeric entities, which Plotly shows as the characters themselves.
_PLOT_ENTITIES = str.maketrans({c: f"&#{ord(c)};" for c in "&<>\"'%{}"})


def plot_text(text: object) -> str:
    """A name typed by a person (zone, movement, camera, conflict type, track id) made safe for any Plotly
    string — a name, legend, tick, text or hover template — where it is shown exactly as typed, never as a link
    or markup."""
    return str(text).translate(_PLOT_ENTITIES)


def colour_of(road_user_class: str) -> str:
    return CLASS_COLOURS.get(road_user_class, OTHER_COLOUR)


def typed(values: npt.ArrayLike, dtype: str = "float32") -> dict[str, str]:
    """A plotly.js typed-array spec of a 1-D or 2-D array (little-endian, C order)."""
    array = np.ascontiguousarray(np.asarray(values, dtype=dtype).astype(np.dtype(dtype).newbyteorder("<")))
    spec = {"dtype": _DTYPES[dtype], "bdata": base64.b64encode(array.tobytes()).decode("ascii")}
    if array.ndim == 2:
        spec["shape"] = f"{array.shape[0]},{array.shape[1]}"
    return spec


def plain(values: npt.ArrayLike, digits: int = 4) -> list[float | None]:
    """A JSON-safe list: rounded floats, ``None`` for NaN and infinities."""
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    return [round(float(v), digits) if math.isfinite(v) else None for v in array]


# --- Overview: every trajectory, downsampled ------------------------------------------------


def downsample_tracks(track: IntArray, t: FloatArray, *, max_hz: float = 2.0, max_points: int = 200_000) -> IntArray:
    """Rows to keep so that each track has at most ``max_hz`` samples a second, ``max_points`` in all.

    ``track`` (N,) and ``t`` (N,) are sorted by track then time. Each track keeps its first row in
    every time bin and its last row; the bins widen until the total fits. Returns sorted row indices.
    """
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    last_of_track = np.ones(n, dtype=bool)
    last_of_track[:-1] = track[1:] != track[:-1]
    width = 1.0 / max_hz
    keep = np.ones(n, dtype=bool)
    for _ in range(20):
        bins = np.floor(t / width).astype(np.int64)
        keep = np.ones(n, dtype=bool)
        keep[1:] = (track[1:] != track[:-1]) | (bins[1:] != bins[:-1])
        keep |= last_of_track
        count = int(keep.sum())
        if count <= max_points:
            break
        width *= max(1.1, count / max_points)
    rows = np.flatnonzero(keep)
    if len(rows) > max_points:  # more tracks than points allowed: an even sample of rows
        rows = rows[np.linspace(0, len(rows) - 1, max_points).astype(np.int64)]
    return rows


def _with_breaks(track: IntArray, *columns: FloatArray) -> list[FloatArray]:
    """The columns with a NaN row inserted wherever the track changes (so lines do not join)."""
    cuts = np.flatnonzero(track[1:] != track[:-1]) + 1
    return [np.insert(np.asarray(c, dtype=np.float64), cuts, np.nan) for c in columns]


def overview_figure(
    *,
    frame: PlotFrame,
    track: IntArray,
    track_ids: Sequence[str],
    track_class: Sequence[str],
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    speed: FloatArray,
    movements: Sequence[Any] = (),
    speed_label: str = "m/s",
    per_m_s: float = 1.0,
) -> Figure:
    """All trajectories on the plan: one SVG line trace per class (``meta.role == "paths"``), and the
    learned movements on top (:func:`movement_traces`).

    ``track`` (N,) indexes ``track_ids``/``track_class`` (K,); rows are sorted by track then time.
    ``customdata`` is (track id or index, speed, t) per point, so the page's time slider can place
    each road user without another request; the speed is in the reader's unit (``per_m_s`` of them in one m/s,
    written ``speed_label``). SVG lines, not WebGL: 200k points draw in well under a
    second even without a GPU, where WebGL lines take seconds in software rendering.
    """
    classes = np.asarray(track_class, dtype=object)
    row_class = classes[track] if len(track) else np.zeros(0, dtype=object)
    numeric_ids = all(str(i).lstrip("-").isdigit() for i in track_ids)
    ax, ay = frame.xy(x, y)
    data: list[dict[str, Any]] = []
    for cls in sorted({str(c) for c in classes}):
        rows = np.flatnonzero(row_class == cls)
        if not len(rows):
            continue
        name = plot_text(cls)
        ids = np.asarray([float(i) if numeric_ids else k for k, i in enumerate(track_ids)])[track[rows]]
        px, py, sp, tt, ii = _with_breaks(track[rows], ax[rows], ay[rows], speed[rows] * per_m_s, t[rows], ids)
        trace: dict[str, Any] = {
            "type": "scatter",
            "mode": "lines",
            "name": name,
            "legendgroup": name,
            "x": typed(px),
            "y": typed(py),
            "customdata": typed(np.column_stack([ii, sp, tt])),
            "line": {"width": 1.2, "color": colour_of(cls)},
            "opacity": 0.7,
            "meta": {"role": "paths", "class": cls},
            "hovertemplate": f"track %{{customdata[0]}}<br>%{{customdata[1]:.1f}} {plot_text(speed_label)}"
            "<br>t = %{customdata[2]:.1f} s"
            f"<extra>{name}</extra>",
        }
        if not numeric_ids:
            trace["text"] = [plot_text(track_ids[int(k)]) if math.isfinite(k) else "" for k in ii]
            trace["hovertemplate"] = trace["hovertemplate"].replace("%{customdata[0]}", "%{text}")
        data.append(trace)
    data += movement_traces(frame, movements)
    bounds = fitted_bounds(frame, [ax], [ay], margin_m=5.0, minimum_m=20.0)
    return {"data": data, "layout": frame.layout(bounds=bounds, height=620)}


def movement_traces(frame: PlotFrame, movements: Sequence[Any], *, one_each: bool = False) -> list[dict[str, Any]]:
    """One dashed line per movement (``core.measures.MovementPath``: centreline (M, 2) plan metres), named at
    its far end with an arrow head there, under the trajectories' legend group "movements" (``meta.role ==
    "movements"``); ``one_each``: each its own colour and legend entry (the site's movements page)."""
    traces: list[dict[str, Any]] = []
    for k, path in enumerate(movements):
        px, py = frame.xy(path.centreline[:, 0], path.centreline[:, 1])
        name = plot_text(path.name)
        label = f"{name} ({path.n_tracks} tracks, {path.width_m:.1f} m wide)"
        colour = PALETTE[k % len(PALETTE)] if one_each else "#555"
        traces.append({
            "type": "scatter", "mode": "lines+markers+text", "name": name if one_each else "movements",
            "legendgroup": name if one_each else "movements", "showlegend": one_each or k == 0,
            "x": plain(px, 2), "y": plain(py, 2),
            "text": [""] * (len(px) - 1) + [name], "textposition": "top center",
            "textfont": {"size": 10, "color": colour},
            "marker": {"size": [0] * (len(px) - 1) + [9], "symbol": "arrow", "angleref": "previous", "color": colour},
            "line": {"width": 2, "color": colour, "dash": "dash"}, "opacity": 0.8,
            "meta": {"role": "movements", "name": path.name}, "hovertemplate": f"{label}<extra></extra>",
        })  # fmt: skip
    return traces


# --- Conflict locations ------------------------------------------------------------------------


def zone_traces(frame: PlotFrame, zones: Sequence[tuple[str, Sequence[Sequence[float]]]]) -> list[dict[str, Any]]:
    """Each zone's outline, and its name written at its centre (a text trace, ``meta.role == "zone-label"``)."""
    data: list[dict[str, Any]] = []
    for name, polygon in zones:
        if len(polygon) < 3:
            continue
        px, py = frame.xy([p[0] for p in [*polygon, polygon[0]]], [p[1] for p in [*polygon, polygon[0]]])
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": plain(px),
                "y": plain(py),
                "name": plot_text(name),
                "line": {"color": "#00a651", "width": 1.5},
                "hoverinfo": "name",
                "legendgroup": "zones",
                "showlegend": False,
            }
        )
        cx, cy = frame.xy([float(np.mean([p[0] for p in polygon]))], [float(np.mean([p[1] for p in polygon]))])
        data.append(
            {
                "type": "scatter",
                "mode": "text",
                "x": plain(cx),
                "y": plain(cy),
                "text": [plot_text(name)],
                "textfont": {"size": 11, "color": "#006b34"},
                "hoverinfo": "skip",
                "showlegend": False,
                "meta": {"role": "zone-label"},
            }
        )
    return data


def conflict_heatmap_figure(
    *,
    frame: PlotFrame,
    x: FloatArray,
    y: FloatArray,
    labels: Sequence[str],
    links: Sequence[str],
    zones: Sequence[tuple[str, Sequence[Sequence[float]]]] = (),
    types: Sequence[str] | None = None,
    severities: Sequence[str] | None = None,
    bin_m: float = 2.0,
) -> Figure:
    """Counts of conflicts per ``bin_m`` × ``bin_m`` cell over the plan, the conflicts as points (one trace per
    type and severity: the symbol says the type, the colour the severity), zone outlines with their names.

    ``labels`` (N,) are hover texts and ``links`` (N,) the conflict pages (opened on click); ``types`` and
    ``severities`` (N,) the conflicts' (without them: one trace of points).
    """
    ax, ay = frame.xy(x, y)
    data = zone_traces(frame, zones)
    finite = np.isfinite(ax) & np.isfinite(ay)
    if finite.any():
        step = bin_m * frame.units_per_metre
        extent = frame.extent() or data_bounds(ax, ay, margin=step) or (0.0, step, 0.0, step)
        x_edges = np.arange(min(extent[0], ax[finite].min()), max(extent[1], ax[finite].max()) + step, step)
        y_edges = np.arange(min(extent[2], ay[finite].min()), max(extent[3], ay[finite].max()) + step, step)
        counts, _, _ = np.histogram2d(ax[finite], ay[finite], bins=[x_edges, y_edges])
        z = np.where(counts.T > 0, counts.T, np.nan)
        cell = f"{bin_m:g} m × {bin_m:g} m"
        data.append(
            {
                "type": "heatmap",
                "x": plain((x_edges[:-1] + x_edges[1:]) / 2),
                "y": plain((y_edges[:-1] + y_edges[1:]) / 2),
                "z": typed(z),
                "colorscale": "YlOrRd",
                "reversescale": True,
                "opacity": 0.75,
                "zmin": 0,
                "colorbar": {"title": {"text": f"conflicts per<br>{cell} cell"}, "thickness": 12},
                "name": "conflicts per cell",
                "hovertemplate": f"%{{z}} conflict(s) in this {cell} cell<extra></extra>",
                "hoverongaps": False,
            }
        )
    n = len(ax)
    kinds = [str(t) for t in types] if types is not None and len(types) == n else [""] * n
    levels = [str(s) for s in severities] if severities is not None and len(severities) == n else [""] * n
    symbols = {t: TYPE_SYMBOLS[k % len(TYPE_SYMBOLS)] for k, t in enumerate(sorted(set(kinds)))}
    for kind in sorted(set(kinds)):
        for level in [*SEVERITY_COLOURS, *sorted(set(levels) - set(SEVERITY_COLOURS))]:
            rows = [k for k in range(n) if kinds[k] == kind and levels[k] == level]
            if not rows:
                continue
            name = " · ".join(plot_text(part) for part in (kind, level) if part) or "conflicts"
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": plain(ax[rows]),
                    "y": plain(ay[rows]),
                    "text": [labels[k] for k in rows],
                    "customdata": [links[k] for k in rows],
                    "name": name,
                    "meta": {"role": "conflicts"},
                    "hovertemplate": "%{text}<extra></extra>",
                    "marker": {
                        "size": 8,
                        "symbol": symbols[kind],
                        "color": SEVERITY_COLOURS.get(level, "#222"),
                        "line": {"width": 1, "color": "#fff"},
                    },
                }
            )
    if not n:
        data.append({"type": "scatter", "mode": "markers", "x": [], "y": [], "name": "conflicts"})
    zone_x = [frame.xy([p[0] for p in poly], [p[1] for p in poly])[0] for _, poly in zones if len(poly) >= 3]
    zone_y = [frame.xy([p[0] for p in poly], [p[1] for p in poly])[1] for _, poly in zones if len(poly) >= 3]
    bounds = fitted_bounds(frame, [ax, *zone_x], [ay, *zone_y], margin_m=8.0, minimum_m=20.0)
    layout = frame.layout(bounds=bounds, height=520)
    layout["legend"] = {"orientation": "h", "y": -0.08, "title": {"text": "symbol: type · colour: severity"}}
    return {"data": data, "layout": layout}


# --- One road user ---------------------------------------------------------------------------


#: Samples drawn per road-user plot: SVG traces (WebGL's ``scattergl`` compiles code at run time, which the
#: Content-Security-Policy forbids), so a road user seen for an hour (36,000 steps at 10 Hz) is thinned evenly.
TRACK_PLOT_POINTS = 6000


def _thinned(limit: int, *arrays: FloatArray) -> list[FloatArray]:
    """``arrays`` (N,) each, evenly thinned to at most ``limit`` samples (the first and last kept)."""
    n = len(arrays[0]) if arrays else 0
    if n <= limit:
        return [np.asarray(a) for a in arrays]
    keep = np.unique(np.linspace(0, n - 1, limit).round().astype(np.int64))
    return [np.asarray(a)[keep] for a in arrays]


def track_path_figure(
    *,
    frame: PlotFrame,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    speed: FloatArray,
    road_user_class: str,
    speed_label: str = "m/s",
    per_m_s: float = 1.0,
) -> Figure:
    """A road user's path on the plan, its samples coloured by speed (at most :data:`TRACK_PLOT_POINTS`), in
    the reader's unit (``per_m_s`` of ``speed_label`` in one m/s)."""
    t, x, y, speed = _thinned(TRACK_PLOT_POINTS, t, x, y, speed)
    speed, unit = np.asarray(speed, dtype=np.float64) * per_m_s, plot_text(speed_label)
    px, py = frame.xy(x, y)
    trace = {
        "type": "scatter",
        "mode": "lines+markers",
        "x": typed(px),
        "y": typed(py),
        "name": plot_text(road_user_class),
        "customdata": typed(np.column_stack([t, speed])),
        "line": {"color": colour_of(road_user_class), "width": 1},
        "marker": {
            "size": 5,
            "color": typed(speed),
            "colorscale": "Viridis",
            "showscale": True,
            "colorbar": {"title": {"text": unit}, "thickness": 12},
        },
        "hovertemplate": f"t = %{{customdata[0]:.1f}} s<br>%{{customdata[1]:.2f}} {unit}<extra></extra>",
    }
    bounds = data_bounds(px, py, margin=5.0 * frame.units_per_metre, minimum=20.0 * frame.units_per_metre)
    return {"data": [trace], "layout": frame.layout(bounds=bounds, height=460)}


def track_profiles_figure(
    *, t: FloatArray, speed: FloatArray, accel: FloatArray, speed_label: str = "m/s", per_m_s: float = 1.0
) -> Figure:
    """Speed (top, in the reader's unit) and acceleration (bottom, m/s²) over the study clock, on a shared time
    axis (thinned as the path)."""
    t, speed, accel = _thinned(TRACK_PLOT_POINTS, t, speed, accel)
    speed, unit = np.asarray(speed, dtype=np.float64) * per_m_s, plot_text(speed_label)
    return {
        "data": [
            {
                "type": "scatter",
                "mode": "lines",
                "x": typed(t, "float64"),
                "y": typed(speed),
                "name": f"speed ({unit})",
                "line": {"color": FIRST_COLOUR},
            },
            {
                "type": "scatter",
                "mode": "lines",
                "x": typed(t, "float64"),
                "y": typed(accel),
                "name": "acceleration (m/s²)",
                "yaxis": "y2",
                "line": {"color": SECOND_COLOUR},
            },
        ],
        "layout": {
            "height": 380,
            "margin": {"l": 55, "r": 10, "t": 10, "b": 40},
            "legend": {"orientation": "h", "y": 1.1},
            "xaxis": {"title": {"text": "t (s, study clock)"}, "anchor": "y2"},
            "yaxis": {"title": {"text": f"speed ({unit})"}, "domain": [0.55, 1], "rangemode": "tozero"},
            "yaxis2": {"title": {"text": "accel. (m/s²)"}, "domain": [0, 0.42], "zeroline": True},
        },
    }


def camera_timeline_figure(*, t: FloatArray, cameras: Sequence[str | None]) -> Figure:
    """Which cameras saw the road user at each step; steps seen by none are the bridged gaps."""
    seen = [set(filter(None, (c or "").replace(",", ";").split(";"))) for c in cameras]
    names = sorted(set().union(*seen)) if seen else []
    t = np.asarray(t, dtype=np.float64)
    data = []
    for row, camera in enumerate([*names, "no camera (gap bridged)"]):
        name = plot_text(camera)
        mask = np.array([(camera in s) if row < len(names) else not s for s in seen], dtype=bool)
        if not mask.any():
            continue
        ys = np.where(mask, float(row), np.nan)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": plain(t, 3),
                "y": plain(ys),
                "name": name,
                "line": {"width": 10, "color": OTHER_COLOUR if row == len(names) else None},
                "hovertemplate": f"{name}<br>t = %{{x:.1f}} s<extra></extra>",
            }
        )
    labels = [plot_text(n) for n in [*names, "no camera (gap bridged)"]]
    return {
        "data": data,
        "layout": {
            "height": 110 + 32 * len(labels),
            "margin": {"l": 160, "r": 10, "t": 10, "b": 40},
            "showlegend": False,
            "xaxis": {"title": {"text": "t (s, study clock)"}},
            "yaxis": {"tickvals": list(range(len(labels))), "ticktext": labels, "range": [-0.6, len(labels) - 0.4]},
        },
    }


# --- Summary ---------------------------------------------------------------------------------


def ttc_boxplot_figure(*, groups: Mapping[str, Sequence[float]]) -> Figure:
    """A box of minimum TTC per conflict type (all points shown beside each box)."""
    data = [
        {
            "type": "box",
            "name": plot_text(name),
            "y": plain(values, 3),
            "boxpoints": "all",
            "jitter": 0.4,
            "pointpos": -1.6,
            "marker": {"size": 4},
            "hovertemplate": "%{y:.2f} s<extra>" + plot_text(name) + "</extra>",
        }
        for name, values in groups.items()
    ]
    return {
        "data": data,
        "layout": {
            "height": 380,
            "margin": {"l": 55, "r": 10, "t": 10, "b": 60},
            "showlegend": False,
            "yaxis": {"title": {"text": "minimum TTC (s)"}, "rangemode": "tozero"},
            "xaxis": {"title": {"text": "conflict type"}},
        },
    }
