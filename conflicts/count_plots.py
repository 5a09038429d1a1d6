"""The counts page's intersection diagram on the site plan: an arrow per approach × movement sized by its
volume, and per crosswalk × direction (pure: numpy only, no Django; the plot helpers of :mod:`.plots`).

* Vehicles: a turning-movement diagram as an agency draws one, placed on the plan by the approach zones. Each
  approach's arrows come in from its zone's centre towards the middle of the approach zones, side by side
  (left turns nearest the middle, right turns nearest the kerb), then go straight on, turn left or right, or
  back; an unassigned one stops in the middle, dotted. An approach with no zone (a site without approaches,
  where the approach is the compass direction of entry) comes in from that side. Schematic rather than the
  learned paths (the overview draws those): the paths of one approach overlap over most of their length, so
  their counts could not be told apart.
* Pedestrians: one arrow along each crosswalk (its long axis, :class:`core.measures.crosswalks.CrosswalkAxis`)
  per direction walked, side by side; crossings with no direction are written at its centre.

Each arrow's width grows with its count (vehicles against the busiest movement, pedestrians against the
busiest crosswalk direction) and it is labelled with the count (vehicles at the arrow's tail, in the approach,
as on a count sheet; pedestrians at the head). Traces carry ``meta.role`` (``count-movement``,
``count-crossing``) and the count, for the page's tests.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from conflicts.plots import (
    CLASS_COLOURS,
    PALETTE,
    Figure,
    FloatArray,
    PlotFrame,
    fitted_bounds,
    plain,
    plot_text,
    zone_traces,
)
from core.measures import Zone
from core.measures.crosswalks import CrosswalkAxis
from core.measures.zones import compass

#: Line widths (px) of the smallest and the busiest arrow.
MIN_WIDTH, MAX_WIDTH = 2.0, 14.0
#: The colour of each turn's arrows.
TURN_COLOURS = {
    "left": PALETTE[0],
    "through": PALETTE[1],
    "right": PALETTE[2],
    "u-turn": PALETTE[4],
    "unassigned": PALETTE[7],
}
#: Unit vectors of the compass directions of travel (x east, y north).
COMPASS = {"EB": (1.0, 0.0), "NB": (0.0, 1.0), "WB": (-1.0, 0.0), "SB": (0.0, -1.0)}
#: Lateral place of each turn's arrow (lane widths to the right of travel): left turns nearest the middle.
LANE = {"u-turn": -1.6, "left": -1.0, "through": 0.0, "right": 1.0, "unassigned": 1.6}
#: A lane of the diagram of an approach with no zone, as a share of the approaches' distance from the middle.
LANE_SHARE = 0.14

ZoneRow = tuple[str, str, Sequence[Sequence[float]]]


def arrow_width(n: int, busiest: int) -> float:
    return MIN_WIDTH + (MAX_WIDTH - MIN_WIDTH) * (n / busiest if busiest else 0.0)


def _unit(v: FloatArray) -> FloatArray:
    norm = float(np.hypot(*v))
    return v / norm if norm > 1e-9 else np.array([1.0, 0.0])


def _bezier(p0: FloatArray, p1: FloatArray, p2: FloatArray, n: int = 10) -> FloatArray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - s) ** 2 * p0 + 2 * (1 - s) * s * p1 + s**2 * p2


def _outward(d: FloatArray) -> str:
    """Where a label goes beyond the tail of an arrow travelling ``d``: on the side it came from."""
    if abs(d[0]) >= abs(d[1]):
        return "middle left" if d[0] > 0 else "middle right"
    return "bottom center" if d[1] > 0 else "top center"


class MovementLayout:
    """Where the arrows go: the middle of the approaches, and each approach's lane line (the long axis of its
    zone, towards the middle) and lane width (a third of the zone's width)."""

    def __init__(self, zones: Sequence[ZoneRow]) -> None:
        self.approaches = {
            name: CrosswalkAxis.of(Zone(name, kind, np.asarray(poly, dtype=np.float64)))  # any band's long axis
            for name, kind, poly in zones
            if kind == "approach" and len(poly) >= 3
        }
        centres = [a.centre for a in self.approaches.values()] or [
            np.asarray(poly, dtype=np.float64).mean(axis=0) for _, _, poly in zones if len(poly) >= 3
        ]
        self.centre = np.mean(centres, axis=0) if centres else np.zeros(2)
        reach = [float(np.hypot(*(a.centre - self.centre))) for a in self.approaches.values()]
        self.radius = max(float(np.mean(reach)) if reach else 20.0, 10.0)

    def inbound(self, approach: str) -> tuple[FloatArray, FloatArray, float]:
        """The entry point, unit direction of travel and lane width (m) of ``approach``."""
        band = self.approaches.get(approach)
        if band is not None:
            d = band.axis if float(np.dot(self.centre - band.centre, band.axis)) >= 0 else -band.axis
            return band.centre, d, max(2.0 * band.half_width_m / 3.0, 1.0)
        d = np.asarray(COMPASS.get(approach, (1.0, 0.0)))
        return self.centre - d * self.radius, d, LANE_SHARE * self.radius

    def arrow(self, approach: str, turn: str) -> FloatArray:
        """(M, 2) plan metres of the arrow of ``approach`` × ``turn``, tail first (module docstring)."""
        r = self.radius
        entry, d, lane = self.inbound(approach)
        right, left = np.array([d[1], -d[0]]), np.array([-d[1], d[0]])
        off = right * LANE.get(turn, 0.0) * lane
        middle = entry + d * float(np.dot(self.centre - entry, d)) + off  # abreast of the middle, in its lane
        tail, stop = entry - d * 0.2 * r + off, middle - d * 0.3 * r
        if turn == "through":
            return np.array([tail, stop, middle + d * 0.45 * r])
        if turn == "left":
            return np.vstack([tail, _bezier(stop, middle, middle + left * 0.45 * r)])
        if turn == "right":
            corner = middle - d * 0.15 * r
            return np.vstack([tail, _bezier(stop, corner, corner + right * 0.4 * r)])
        if turn == "u-turn":
            back = middle + left * 0.3 * r
            return np.array([tail, stop, middle, back, back - d * 0.25 * r])
        return np.array([tail, middle - d * 0.1 * r])  # unassigned: it entered, nobody knows where it went


def arrow_trace(
    frame: PlotFrame,
    xy: FloatArray,
    *,
    n: int,
    width: float,
    colour: str,
    name: str,
    hover: str,
    meta: dict[str, Any],
    at_tail: str | None = None,
) -> dict[str, Any]:
    """A line with an arrow head at its end, labelled ``n`` at its head, or at its tail in ``at_tail``'s
    position (a plotly ``textposition``)."""
    px, py = frame.xy(xy[:, 0], xy[:, 1])
    label = [str(n)] + [""] * (len(px) - 1) if at_tail else [""] * (len(px) - 1) + [str(n)]
    return {
        "type": "scatter", "mode": "lines+markers+text", "x": plain(px, 2), "y": plain(py, 2),
        "name": name, "legendgroup": name, "showlegend": False,
        "line": {"width": width, "color": colour}, "opacity": 0.85,
        "marker": {"size": [0] * (len(px) - 1) + [width + 8], "symbol": "arrow", "angleref": "previous",
                   "color": colour},
        "text": label, "textposition": at_tail or "top center", "textfont": {"size": 13, "color": colour},
        "hovertemplate": f"{hover}<extra></extra>", "meta": meta,
    }  # fmt: skip


def _crossing_arrows(
    frame: PlotFrame, zones: Sequence[ZoneRow], crossings: Mapping[tuple[str, str], int]
) -> list[dict[str, Any]]:
    data: list[dict[str, Any]] = []
    busiest = max((n for (_, d), n in crossings.items() if d != "unassigned"), default=0)
    for name, kind, poly in zones:
        if kind != "crosswalk" or len(poly) < 3:
            continue
        axis = CrosswalkAxis.of(Zone(name, kind, np.asarray(poly, dtype=np.float64)))
        normal = np.array([-axis.axis[1], axis.axis[0]])
        for sign in (1.0, -1.0):
            along = axis.axis * sign
            direction = compass(math.degrees(math.atan2(along[1], along[0])))
            n = crossings.get((name, direction), 0)
            if not n:
                continue
            side = normal * sign * max(axis.half_width_m * 0.45, 0.5)
            xy = np.array([axis.centre - along * axis.half_length_m * 0.8 + side,
                           axis.centre + along * axis.half_length_m * 0.8 + side])  # fmt: skip
            data.append(
                arrow_trace(
                    frame, xy, n=n, width=arrow_width(n, busiest), colour=CLASS_COLOURS["person"],
                    name="pedestrians", hover=f"{plot_text(name)} {direction}: {n} crossings",
                    meta={"role": "count-crossing", "crosswalk": name, "direction": direction, "count": n},
                )
            )  # fmt: skip
        unknown = crossings.get((name, "unassigned"), 0)
        if unknown:
            cx, cy = frame.xy([axis.centre[0]], [axis.centre[1]])
            data.append({
                "type": "scatter", "mode": "text", "x": plain(cx, 2), "y": plain(cy, 2),
                "text": [f"+{unknown} ?"], "textfont": {"size": 11, "color": CLASS_COLOURS["person"]},
                "showlegend": False, "meta": {"role": "count-crossing-unassigned", "count": unknown},
                "hovertemplate": f"{plot_text(name)}: {unknown} crossings with no direction<extra></extra>",
            })  # fmt: skip
    return data


def counts_figure(
    *,
    frame: PlotFrame,
    zones: Sequence[ZoneRow],
    movements: Mapping[tuple[str, str], Mapping[str, int]],
    crossings: Mapping[tuple[str, str], int],
) -> Figure:
    """The intersection diagram (module docstring).

    Args:
        frame: the plan's plot frame (:func:`.plots.plot_frame`).
        zones: the site's zones as ``(name, kind, polygon)``; approaches place the schematic arrows, crosswalks
            the pedestrians', and every zone is outlined.
        movements: ``(approach, turn) → {class: count}`` of the vehicles and cyclists.
        crossings: ``(crosswalk, direction) → count`` of the pedestrians (``unassigned`` for no direction).
    """
    layout = MovementLayout(zones)
    totals = {key: sum(by_class.values()) for key, by_class in movements.items()}
    busiest = max(totals.values(), default=0)
    data: list[dict[str, Any]] = zone_traces(
        frame, [(name, poly) for name, kind, poly in zones if kind in ("approach", "crosswalk")]
    )
    for (approach, turn), n in sorted(totals.items(), key=lambda item: -item[1]):
        if not n:
            continue
        xy = layout.arrow(approach, turn)
        classes = ", ".join(f"{plot_text(c)} {k}" for c, k in sorted(movements[(approach, turn)].items()) if k)
        trace = arrow_trace(
            frame, xy, n=n, width=arrow_width(n, busiest), colour=TURN_COLOURS.get(turn, PALETTE[7]),
            name=plot_text(turn), hover=f"{plot_text(approach)} {plot_text(turn)}: {n} ({classes})",
            meta={"role": "count-movement", "approach": approach, "movement": turn, "count": n},
            at_tail=_outward(layout.inbound(approach)[1]),
        )  # fmt: skip
        if turn == "unassigned":
            trace["line"]["dash"] = "dot"
        data.append(trace)
    data += _crossing_arrows(frame, zones, crossings)
    drawn = [t for t in data if str(t.get("meta", {}).get("role", "")).startswith("count")]
    xs = [np.asarray(t["x"], dtype=np.float64) for t in drawn]
    ys = [np.asarray(t["y"], dtype=np.float64) for t in drawn]
    bounds = fitted_bounds(frame, xs, ys, margin_m=6.0, minimum_m=30.0)
    layout_dict = frame.layout(bounds=bounds, height=620)
    layout_dict["showlegend"] = False
    return {"data": data, "layout": layout_dict}
