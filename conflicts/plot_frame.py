"""How plan metres become plot coordinates: the plan image under a plot, its axes, and the bounds of a view
(pure: numpy only, no Django; :mod:`conflicts.plots` re-exports these names).

Plan coordinates are metres (x east, y north). A plan image whose pixel→metre transform is
axis-aligned (north up, the usual case) is placed under the metres axes; a rotated one (scale
from latitude/longitude) cannot be, so the plot is drawn in the image's pixel frame instead
(x = column, y = −row) and hover texts still give metres.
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

    def xy(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(N,) plan metres → (N,) plot coordinates (NaN stays NaN)."""
        xs, ys = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if not self.in_pixels:
            return xs, ys
        inverse = np.linalg.inv(self._matrix)
        h = inverse @ np.vstack([xs.reshape(-1), ys.reshape(-1), np.ones(xs.size)])
        return (h[0] / h[2]).reshape(xs.shape), (-h[1] / h[2]).reshape(xs.shape)

    def extent(self) -> tuple[float, float, float, float] | None:
        """(x0, x1, y0, y1) of the plan image in plot coordinates, or None without one."""
        if self.backdrop is None:
            return None
        w, h = self.backdrop.width_px, self.backdrop.height_px
        if self.in_pixels:
            return 0.0, float(w), -float(h), 0.0
        m = self._matrix
        return m[0, 2], m[0, 2] + m[0, 0] * w, m[1, 2] + m[1, 1] * h, m[1, 2]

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
        if self.in_pixels:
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
