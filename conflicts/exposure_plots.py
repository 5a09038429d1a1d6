"""The counts page's conflict figures (pure: numpy only, no Django; the plot helpers of :mod:`.plots` and the
arrows of :mod:`.count_plots`).

* **Conflict diagram** (:func:`conflict_diagram_figure`): the collision diagram an engineer draws by hand, on
  the site plan. Per movement pair and conflict type (``core.measures.breakdowns.by_movement_pair``), the two
  movements' arrows meet at the pair's conflicts' mean place: a vehicle movement follows its schematic
  turning-movement arrow of the counts diagram (:class:`.count_plots.MovementLayout`) up to its point nearest
  that place and ends there; a pedestrian walks along the crosswalk's axis (or, off the crosswalks, in the
  compass direction of walking) into it. Both arrows are as wide as the pair's count (against the busiest
  pair); the meeting point is a circle labelled with the count; each pair has its colour and a legend entry
  that names its movements, type and count. Only the
  :data:`MAX_PAIRS` busiest pairs are drawn (the page's table lists all). Traces carry ``meta.role``
  (``conflict-pair`` for the point, ``conflict-arrow`` for an arrow) and the pair's keys and count.
* **Time of day** (:func:`time_of_day_figure`): conflicts per interval, stacked by severity; a site's over its
  studies by local clock time (:func:`site_time_of_day_figure`), above the entering vehicles of each interval.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from conflicts.count_plots import COMPASS, MovementLayout, ZoneRow, arrow_trace, arrow_width
from conflicts.plots import (
    PALETTE,
    SEVERITY_COLOURS,
    Figure,
    FloatArray,
    PlotFrame,
    fitted_bounds,
    plain,
    plot_text,
    zone_traces,
)
from core.measures import Zone
from core.measures.classify import SEVERITIES
from core.measures.counts import TURNS
from core.measures.crosswalks import CrosswalkAxis
from core.measures.exposure import OFF_CROSSWALK

#: At most this many pairs are drawn (the busiest): more arrows than this cannot be told apart on one plan.
MAX_PAIRS = 12
#: A pedestrian's arrow off the crosswalks is this long (m).
WALK_M = 8.0
#: The colours of the drawn pairs, busiest first (the palette but its grey, kept for what is not known).
PAIR_COLOURS = tuple(c for c in PALETTE if c != PALETTE[7])
#: The arrows' widths are this share of the counts diagram's (two arrows per pair, several pairs per place).
WIDTH_SHARE = 0.7
#: An arrow's head stops this far (m) from its meeting point: at the rim of the circle that carries the count.
MEET_GAP_M = 1.6
#: Arrows of one movement in several pairs are drawn this far (m) apart.
SIDE_BY_SIDE_M = 1.2


def _dense(xy: FloatArray, step_m: float = 0.5) -> FloatArray:
    """(M, 2) points along the polyline ``xy`` (N, 2), at most ``step_m`` apart (its corners kept)."""
    out = [xy[:1]]
    for a, b in itertools.pairwise(xy):
        n = max(math.ceil(float(np.hypot(*(b - a))) / step_m), 1)
        out.append(a + (b - a) * np.linspace(0.0, 1.0, n + 1)[1:, None])
    return np.vstack(out)


def _vehicle_arrow(layout: MovementLayout, label: str, meet: FloatArray) -> FloatArray | None:
    """(M, 2) plan metres of a vehicle movement ``"<approach> <turn>"`` up to ``meet``, or None for a movement
    that is no approach × turn (it cannot be placed)."""
    approach, _, turn = label.rpartition(" ")
    if not approach or turn not in TURNS:
        return None
    path = _dense(layout.arrow(approach, turn))
    nearest = int(np.argmin(np.hypot(*(path - meet).T)))
    return np.vstack([path[: max(nearest, 1)], meet[None, :]])


def _walk_arrow(crosswalks: Mapping[str, CrosswalkAxis], name: str, walk: str, meet: FloatArray) -> FloatArray:
    """(2, 2) plan metres of a pedestrian walking ``walk`` (``NB``…) into ``meet``: along crosswalk ``name``'s
    axis from its kerb, or off the crosswalks :data:`WALK_M` in the compass direction."""
    heading = np.asarray(COMPASS.get(walk, (0.0, 1.0)), dtype=np.float64)
    band = crosswalks.get(name)
    if band is None:
        return np.array([meet - heading * WALK_M, meet])
    along = band.axis if float(np.dot(band.axis, heading)) >= 0 else -band.axis
    reach = max(float(np.dot(meet - band.centre, along)) + band.half_length_m, 3.0)  # from the kerb behind
    return np.array([meet - along * reach, meet])


def _short_of(xy: FloatArray, gap_m: float) -> FloatArray:
    """The polyline ``xy`` (N, 2) ending ``gap_m`` before its last point (its head at a circle's rim)."""
    dense = _dense(xy, 0.25)
    to_end = np.hypot(*(dense - dense[-1]).T)
    keep = dense[to_end >= gap_m]
    return keep if len(keep) >= 2 else dense[:2]


def _beside(xy: FloatArray, offset_m: float) -> FloatArray:
    """The polyline ``xy`` (N, 2) moved ``offset_m`` to the right of its direction of travel (a second pair of
    the same movement is drawn beside the first, not under it)."""
    if not offset_m or len(xy) < 2:
        return xy
    d = np.gradient(xy, axis=0)
    d /= np.maximum(np.hypot(*d.T), 1e-9)[:, None]
    return xy + np.column_stack([d[:, 1], -d[:, 0]]) * offset_m


def _pair_arrows(
    p: Mapping[str, Any], layout: MovementLayout, crosswalks: Mapping[str, CrosswalkAxis], meet: FloatArray
) -> list[tuple[str, FloatArray]]:
    """The arrows ``("a" | "b", (M, 2) plan metres)`` of a pair that can be placed."""
    a, b = str(p["movement_a"]), str(p["movement_b"])
    arrows = [("a", _vehicle_arrow(layout, a, meet))]
    if p["pedestrian"]:
        arrows.append(("b", _walk_arrow(crosswalks, "" if b == OFF_CROSSWALK else b, str(p["walk"]), meet)))
    else:
        arrows.append(("b", _vehicle_arrow(layout, b, meet)))
    return [(side, xy) for side, xy in arrows if xy is not None]


def conflict_diagram_figure(
    *,
    frame: PlotFrame,
    zones: Sequence[ZoneRow],
    pairs: pd.DataFrame,
    words: Callable[[str], str] = lambda kind: kind.replace("_", " "),
) -> Figure:
    """The conflict diagram (module docstring). Each drawn pair has its own colour and legend entry
    (``EB left × WB left · left turn vs opposing: 2``): pairs of one type share their type, so a colour per
    type could not tell them apart where their arrows cross.

    Args:
        frame: the plan's plot frame (:func:`.plots.plot_frame`).
        zones: the site's zones as ``(name, kind, polygon)`` (approaches place the vehicles' arrows, crosswalks
            the pedestrians'; approaches and crosswalks are outlined).
        pairs: ``core.measures.breakdowns.by_movement_pair``'s table (busiest first).
        words: a conflict type as the page says it.
    """
    layout = MovementLayout(zones)
    crosswalks = {
        name: CrosswalkAxis.of(Zone(name, kind, np.asarray(poly, dtype=np.float64)))
        for name, kind, poly in zones
        if kind == "crosswalk" and len(poly) >= 3
    }
    data: list[dict[str, Any]] = zone_traces(
        frame, [(name, poly) for name, kind, poly in zones if kind in ("approach", "crosswalk")]
    )
    drawn = [
        p for p in pairs.head(MAX_PAIRS).to_dict("records")
        if int(p["total"]) and math.isfinite(float(p["x"])) and math.isfinite(float(p["y"]))
    ]  # fmt: skip
    busiest = max((int(p["total"]) for p in drawn), default=0)
    points: list[dict[str, Any]] = []
    uses: dict[str, int] = {}  # how many drawn pairs already have each movement's arrow
    for k, p in enumerate(drawn):
        n, kind = int(p["total"]), str(p["conflict_type"])
        meet = np.array([float(p["x"]), float(p["y"])])
        colour, width = PAIR_COLOURS[k % len(PAIR_COLOURS)], arrow_width(n, busiest) * WIDTH_SHARE
        a, b = str(p["movement_a"]), str(p["movement_b"])
        name = f"{plot_text(a)} × {plot_text(b)} · {plot_text(words(kind))}: {n}"
        meta = {"conflict_type": kind, "movement_a": a, "movement_b": b, "count": n}
        for side, xy in _pair_arrows(p, layout, crosswalks, meet):
            movement = a if side == "a" else b
            offset = SIDE_BY_SIDE_M * uses.get(movement, 0)
            uses[movement] = uses.get(movement, 0) + 1
            trace = arrow_trace(
                frame, _beside(_short_of(xy, MEET_GAP_M), offset), n=n, width=width, colour=colour, name=name,
                hover=name, meta={"role": "conflict-arrow", "side": side, **meta},
            )  # fmt: skip
            trace["text"] = [""] * len(trace["text"])  # the count is written once, at the meeting point
            trace["legendgroup"] = f"pair-{k}"
            data.append(trace)
        severities = ", ".join(f"{int(p[s])} {s}" for s in SEVERITIES if int(p[s]))
        px, py = frame.xy(meet[:1], meet[1:])
        points.append({
            "type": "scatter", "mode": "markers+text", "x": plain(px, 2), "y": plain(py, 2),
            "name": name, "legendgroup": f"pair-{k}", "showlegend": True,
            "marker": {"size": 18 + width, "color": colour, "line": {"width": 2, "color": "#fff"}},
            "text": [str(n)], "textposition": "middle center", "textfont": {"size": 12, "color": "#fff"},
            "hovertemplate": f"{name} ({plot_text(severities)})<extra></extra>",
            "meta": {"role": "conflict-pair", **meta},
        })  # fmt: skip
    data += points  # the meeting points over every arrow
    shown = [t for t in data if str(t.get("meta", {}).get("role", "")).startswith("conflict")]
    xs = [np.asarray(t["x"], dtype=np.float64) for t in shown]
    ys = [np.asarray(t["y"], dtype=np.float64) for t in shown]
    bounds = fitted_bounds(frame, xs, ys, margin_m=6.0, minimum_m=30.0)
    layout_dict = frame.layout(bounds=bounds, height=620)
    layout_dict["showlegend"] = True
    layout_dict["legend"] = {"title": {"text": "movement pair · type: conflicts"}, "x": 1.02, "y": 1.0}
    return {"data": data, "layout": layout_dict}


def time_of_day_figure(*, labels: Sequence[str], intervals: pd.DataFrame, interval_minutes: str) -> Figure:
    """Conflicts per interval stacked by severity: ``labels`` (M,) the intervals' clock times, ``intervals``
    ``core.measures.breakdowns.by_interval``'s table (M rows)."""
    data = [
        {
            "type": "bar",
            "name": level,
            "x": list(labels),
            "y": [int(v) for v in intervals[level]],
            "marker": {"color": SEVERITY_COLOURS.get(level, PALETTE[7])},
            "hovertemplate": f"%{{x}}: %{{y}} {level}<extra></extra>",
            "meta": {"role": "time-of-day", "severity": level},
        }
        for level in SEVERITIES
    ]
    return {
        "data": data,
        "layout": {
            "barmode": "stack",
            "height": 320,
            "margin": {"l": 55, "r": 10, "t": 10, "b": 60},
            "xaxis": {"title": {"text": f"{interval_minutes}-minute interval (start)"}, "type": "category"},
            "yaxis": {"title": {"text": "conflicts"}, "rangemode": "tozero", "tickformat": "d"},
            "legend": {"orientation": "h", "y": -0.3},
        },
    }


def _cells(values: pd.Series, digits: int = 0) -> list[float | int | None]:
    """A chart column: ``None`` (no bar, a gap in a line) where the clock interval was not filmed."""
    return [
        None if not math.isfinite(float(v)) else (int(v) if digits == 0 else round(float(v), digits)) for v in values
    ]


def site_time_of_day_figure(*, labels: Sequence[str], table: pd.DataFrame, interval_minutes: int) -> Figure:
    """A site's conflicts per local clock interval stacked by severity (top) above the entering vehicles of the
    same clock intervals (bottom, one shared time axis), so the rate is read against the volume.

    Args:
        labels: (M,) the clock intervals' starts, ``HH:MM``, every one from the first filmed to the last.
        table: ``core.measures.time_of_day.time_of_day``'s table reindexed by those M clock intervals (NaN rows
            where no study was filmed: no bar there).
        interval_minutes: the clock interval's length.
    """
    studies, hours = _cells(table["studies"]), _cells(table["observed_s"] / 3600.0, 2)
    rates = [
        f"{float(r):,.2f} conflicts per 1,000 entering vehicles" if math.isfinite(float(r)) else f"no rate: {note}"
        for r, note in zip(table["per_1000_entering"], table["note"].fillna("not filmed"), strict=True)
    ]
    custom = [
        [s if s is not None else 0, h if h is not None else 0, r] for s, h, r in zip(studies, hours, rates, strict=True)
    ]
    data: list[dict[str, Any]] = [
        {
            "type": "bar", "name": level, "x": list(labels), "y": _cells(table[level]), "yaxis": "y",
            "marker": {"color": SEVERITY_COLOURS.get(level, PALETTE[7])}, "customdata": custom,
            "hovertemplate": f"%{{x}}: %{{y}} {level} (%{{customdata[0]}} studies, %{{customdata[1]}} h filmed)"
            "<extra></extra>",
            "meta": {"role": "site-time-of-day", "severity": level},
        }
        for level in SEVERITIES
    ]  # fmt: skip
    data.append({
        "type": "bar", "name": "entering vehicles", "x": list(labels), "y": _cells(table["entering_vehicles"]),
        "yaxis": "y2", "marker": {"color": PALETTE[0]}, "customdata": custom,
        "hovertemplate": "%{x}: %{y} entering vehicles over %{customdata[0]} studies (%{customdata[1]} h filmed); "
        "%{customdata[2]}<extra></extra>",
        "meta": {"role": "site-exposure"},
    })  # fmt: skip
    return {
        "data": data,
        "layout": {
            "barmode": "stack",
            "height": 460,
            "margin": {"l": 65, "r": 30, "t": 10, "b": 60},
            "shapes": _not_filmed(studies),
            "xaxis": {
                "title": {"text": f"{interval_minutes}-minute interval of the local clock (start)"},
                "type": "category",
                "anchor": "y2",
            },
            "yaxis": {"title": {"text": "conflicts"}, "domain": [0.42, 1.0], "rangemode": "tozero", "tickformat": "d"},
            "yaxis2": {
                "title": {"text": "entering vehicles"},
                "domain": [0.0, 0.32],
                "rangemode": "tozero",
                "tickformat": "d",
            },
            "legend": {"orientation": "h", "y": -0.2, "traceorder": "normal"},
        },
    }


def _not_filmed(studies: Sequence[int | float | None]) -> list[dict[str, Any]]:
    """Grey bands over both panels across each run of clock intervals no study filmed (``studies`` None or 0),
    so an interval not observed is not read as one without conflicts."""
    shapes, k = [], 0
    while k < len(studies):
        if studies[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(studies) and not studies[end + 1]:
            end += 1
        shapes.append({
            "type": "rect", "xref": "x", "yref": "paper", "x0": k - 0.5, "x1": end + 0.5, "y0": 0, "y1": 1,
            "fillcolor": "#e8e8e8", "opacity": 0.6, "line": {"width": 0}, "layer": "below",
        })  # fmt: skip
        k = end + 1
    return shapes
