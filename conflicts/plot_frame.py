"""How plan metres become plot coordinates: the plan image under a plot, its axes, and the bounds of a view
(pure: numpy only, no Django; :mod:`conflicts.plots` re-exports these names).

Plan coordinates are metres (x east, y north). A plan image whose pixel→metre transform is
axis-aligned (north up, the usual case) is placed under the metres axes; a rotated one (scale
from latitude/longitude) cannot be, so the plot is drawn in the image's pixel frame instead
(x = column, y = −row) and hover texts still give metres.

A site whose plan is shown turned (``Site.plan_rotation_deg``, :mod:`calibration.plan_view`) has its plot
coordinates turned by the same angle, clockwise about the origin, and the image served turned on a canvas
just large enough (:func:`calibration.plan_image.rotated`), placed over the bounding box of the turned plan;
the axes then carry no east/north titles and a north arrow says where north is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PlanBackdrop:
    """A site's plan image: where it is served, its size, and its 3×3 pixel→metre matrix."""

    url: str
    width_px: int
    height_px: int
    pixel_to_plan: tuple[tuple[float, float, float], ...]
    #: The clockwise turn the plan is shown with (the image at ``url`` is served turned by it).
    rotation_deg: float = 0.0


@dataclass(frozen=True)
class PlotFrame:
    """How plan metres become plot coordinates, and the axes and image that go with them."""

    backdrop: PlanBackdrop | None
    in_pixels: bool = False

    @property
    def _matrix(self) -> FloatArray:
        assert self.backdrop is not None
        return np.asarray(self.backdrop.pixel_to_plan, dtype=np.float64)

    @property
    def units_per_metre(self) -> float:
        if not self.in_pixels:
            return 1.0
        m = self._matrix
        return 1.0 / math.sqrt(abs(np.linalg.det(m[:2, :2])))

    @property
    def rotation_deg(self) -> float:
        return self.backdrop.rotation_deg % 360.0 if self.backdrop is not None else 0.0

    @property
    def north_up(self) -> bool:
        """Whether the axes are plan metres, east right and north up (no pixel frame, no turn)."""
        return not self.in_pixels and self.rotation_deg == 0.0

    def _turned(self, xs: FloatArray, ys: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Plot coordinates turned clockwise by the plan's rotation (y up: up turns towards the right)."""
        if self.rotation_deg == 0.0:
            return xs, ys
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        return xs * c + ys * s, -xs * s + ys * c

    def _unturned_xy(self, xs: FloatArray, ys: FloatArray) -> tuple[FloatArray, FloatArray]:
        if not self.in_pixels:
            return xs, ys
        inverse = np.linalg.inv(self._matrix)
        h = inverse @ np.vstack([xs.reshape(-1), ys.reshape(-1), np.ones(xs.size)])
        return (h[0] / h[2]).reshape(xs.shape), (-h[1] / h[2]).reshape(xs.shape)

    def xy(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(N,) plan metres → (N,) plot coordinates (NaN stays NaN)."""
        xs, ys = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        return self._turned(*self._unturned_xy(xs, ys))

    def _unturned_extent(self) -> tuple[float, float, float, float] | None:
        if self.backdrop is None:
            return None
        w, h = self.backdrop.width_px, self.backdrop.height_px
        if self.in_pixels:
            return 0.0, float(w), -float(h), 0.0
        m = self._matrix
        return m[0, 2], m[0, 2] + m[0, 0] * w, m[1, 2] + m[1, 1] * h, m[1, 2]

    def extent(self) -> tuple[float, float, float, float] | None:
        """(x0, x1, y0, y1) of the plan image in plot coordinates, or None without one; for a turned plan the
        bounding box of the turned image (the served copy's canvas)."""
        extent = self._unturned_extent()
        if extent is None or self.rotation_deg == 0.0:
            return extent
        x0, x1, y0, y1 = extent
        cx, cy = self._turned(np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1]))
        return float(cx.min()), float(cx.max()), float(cy.min()), float(cy.max())

    def north_deg(self) -> float | None:
        """Where plan north points on the plot, degrees clockwise from up (None without a plan image)."""
        if self.backdrop is None:
            return None
        extent = self._unturned_extent()
        assert extent is not None
        m = self._matrix  # north at the middle of the plan (the transform is a similarity: the same everywhere)
        centre = m @ [self.backdrop.width_px / 2, self.backdrop.height_px / 2, 1.0]
        cx, cy = centre[0] / centre[2], centre[1] / centre[2]
        px, py = self.xy([cx, cx], [cy, cy + 1.0])
        return math.degrees(math.atan2(px[1] - px[0], py[1] - py[0])) % 360.0

    def north_arrow(self) -> dict[str, Any] | None:
        """A Plotly annotation: an arrow in the plot's top right corner pointing to plan north, "N" at its head;
        None while the axes already say east and north (or north is not known)."""
        north = self.north_deg()
        if north is None or self.north_up:
            return None
        length, angle = 34.0, math.radians(north)
        return {
            "xref": "paper",
            "yref": "paper",
            "x": 0.93,
            "y": 0.85,
            "ax": round(length * math.sin(angle), 1),
            "ay": round(-length * math.cos(angle), 1),
            "text": "N",
            "showarrow": True,
            "arrowside": "start",
            "arrowhead": 2,
            "arrowsize": 1.4,
            "arrowwidth": 2,
            "arrowcolor": "#222",
            "font": {"size": 13, "color": "#222"},
            "bgcolor": "rgba(255,255,255,0.8)",
            "name": "north",
        }

    def layout(self, *, bounds: tuple[float, float, float, float] | None = None, height: int = 560) -> dict[str, Any]:
        """Equal-scale axes over ``bounds`` (default: the plan image), with the image below the data."""
        extent = self.extent()
        bounds = bounds or extent
        xaxis: dict[str, Any] = {"title": {"text": "x (m, east)"}, "zeroline": False, "showgrid": extent is None}
        yaxis: dict[str, Any] = {
            "title": {"text": "y (m, north)"},
            "zeroline": False,
            "scaleanchor": "x",
            "scaleratio": 1,
            "showgrid": extent is None,
        }
        if not self.north_up:  # the axes are not east and north: no titles, no numbers; the arrow says north
            for axis in (xaxis, yaxis):
                axis.update(title={"text": ""}, showticklabels=False)
        if bounds is not None:
            xaxis["range"], yaxis["range"] = [bounds[0], bounds[1]], [bounds[2], bounds[3]]
        layout: dict[str, Any] = {
            "xaxis": xaxis,
            "yaxis": yaxis,
            "height": height,
            "margin": {"l": 50, "r": 10, "t": 10, "b": 40},
            "legend": {"orientation": "h", "y": -0.08},
            "hovermode": "closest",
            "plot_bgcolor": "#fff",
        }
        if extent is not None and self.backdrop is not None:
            layout["images"] = [
                {
                    "source": self.backdrop.url,
                    "xref": "x",
                    "yref": "y",
                    "x": extent[0],
                    "y": extent[3],
                    "sizex": extent[1] - extent[0],
                    "sizey": extent[3] - extent[2],
                    "xanchor": "left",
                    "yanchor": "top",
                    "sizing": "stretch",
                    "layer": "below",
                }
            ]
        arrow = self.north_arrow()
        if arrow is not None:
            layout["annotations"] = [arrow]
        return layout


def plot_frame(backdrop: PlanBackdrop | None) -> PlotFrame:
    """Metres axes when the plan is north-up (or absent), else the image's pixel frame."""
    if backdrop is None:
        return PlotFrame(None)
    m = np.asarray(backdrop.pixel_to_plan, dtype=np.float64)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:2, :2])) < 1e-12:
        return PlotFrame(None)
    scale = abs(m[0, 0]) + abs(m[1, 1])
    north_up = abs(m[0, 1]) + abs(m[1, 0]) <= 1e-6 * scale and m[0, 0] > 0 and m[1, 1] < 0
    affine = np.allclose(m[2], [0.0, 0.0, 1.0])
    return PlotFrame(backdrop, in_pixels=not (north_up and affine))


def data_bounds(
    x: FloatArray, y: FloatArray, *, margin: float, minimum: float = 0.0
) -> tuple[float, float, float, float] | None:
    """(x0, x1, y0, y1) around the finite points, with a margin and at least ``minimum`` wide."""
    finite = np.isfinite(x) & np.isfinite(y)
    if not finite.any():
        return None
    x0, x1, y0, y1 = x[finite].min(), x[finite].max(), y[finite].min(), y[finite].max()
    grow_x, grow_y = max(0.0, minimum - (x1 - x0)) / 2, max(0.0, minimum - (y1 - y0)) / 2
    return (
        float(x0 - margin - grow_x),
        float(x1 + margin + grow_x),
        float(y0 - margin - grow_y),
        float(y1 + margin + grow_y),
    )


def fitted_bounds(
    frame: PlotFrame, xs: Sequence[FloatArray], ys: Sequence[FloatArray], *, margin_m: float, minimum_m: float
) -> tuple[float, float, float, float] | None:
    """Axes around what is drawn (plot coordinates), with a margin, kept inside the plan image when there is
    one: the site, not the whole aerial photo around it (issue 17)."""
    x = np.concatenate([np.asarray(a, dtype=np.float64).reshape(-1) for a in xs]) if xs else np.zeros(0)
    y = np.concatenate([np.asarray(a, dtype=np.float64).reshape(-1) for a in ys]) if ys else np.zeros(0)
    unit = frame.units_per_metre
    bounds = data_bounds(x, y, margin=margin_m * unit, minimum=minimum_m * unit)
    extent = frame.extent()
    if bounds is None or extent is None:
        return bounds if bounds is not None else extent
    x0, x1, y0, y1 = (
        max(bounds[0], extent[0]),
        min(bounds[1], extent[1]),
        max(bounds[2], extent[2]),
        min(bounds[3], extent[3]),
    )
    return (x0, x1, y0, y1) if x1 > x0 and y1 > y0 else extent
