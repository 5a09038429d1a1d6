"""The pedestrian flow graph between the corners: which sidewalk people leave the road from and which they reach.

The flow paper's graph links the places people walk between; at an intersection the places are the corners (the
sidewalk segments) and each crossing of the road (:mod:`.crossings`) is one walk from one to another. A crossing's
**origin** is the node of the point where the pedestrian stepped out, its **destination** the node where they
stepped up:

* the site's ``sidewalk`` zone nearest to the point (0 inside it; the engineer's names), or, when the site draws
  no sidewalks,
* the corner the point lies in around the intersection's centre (:attr:`.crossings.Roadway.centre`): ``NE
  corner``, ``NW corner``, ``SW corner`` or ``SE corner`` (quadrants of the plan axes).

The origin–destination matrix counts the crossings of every (origin, destination); each edge's arrow on the plan
runs from the mean stepping-out point of its crossings to their mean stepping-up point.

Pure numpy: no Django.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from core.measures._types import FloatArray
from core.measures.zones import Zone, points_in_polygon


def polygon_distance(points: FloatArray, polygon: FloatArray) -> FloatArray:
    """(N,) distance (m) of ``points`` (N, 2) to ``polygon`` (M, 2), 0 inside."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=np.float64)
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a  # (M, 2) edges
    rel = pts[:, None, :] - a[None, :, :]  # (N, M, 2)
    u = np.clip(np.sum(rel * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0.0, 1.0)
    d = np.hypot(*(rel - u[..., None] * ab).transpose(2, 0, 1)).min(axis=1)
    out: FloatArray = np.where(points_in_polygon(pts, poly), 0.0, d)
    return out


def corner_names(points: FloatArray, centre: FloatArray) -> list[str]:
    """The corner (``NE corner``, …) of each of ``points`` (N, 2) around ``centre`` (2,)."""
    rel = np.asarray(points, dtype=np.float64).reshape(-1, 2) - centre
    return [f"{'N' if y >= 0 else 'S'}{'E' if x >= 0 else 'W'} corner" for x, y in rel]


def flow_nodes(points: FloatArray, zones: Sequence[Zone], centre: FloatArray) -> list[str]:
    """The flow node (module docstring) of each of ``points`` (N, 2) plan metres."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    sidewalks = [z for z in zones if z.kind == "sidewalk"]
    if not sidewalks or not len(pts):
        return corner_names(pts, centre)
    d = np.column_stack([polygon_distance(pts, z.polygon) for z in sidewalks])
    return [sidewalks[int(i)].name for i in np.argmin(d, axis=1)]


def with_nodes(crossings: pd.DataFrame, zones: Sequence[Zone], centre: FloatArray) -> pd.DataFrame:
    """``crossings`` (:data:`.crossings.ALL_COLUMNS`) with ``origin`` and ``destination`` columns."""
    start = crossings[["x_start", "y_start"]].to_numpy(dtype=np.float64)
    end = crossings[["x_end", "y_end"]].to_numpy(dtype=np.float64)
    return crossings.assign(
        origin=pd.Series(flow_nodes(start, zones, centre), index=crossings.index, dtype=object),
        destination=pd.Series(flow_nodes(end, zones, centre), index=crossings.index, dtype=object),
    )


def od_matrix(crossings: pd.DataFrame) -> pd.DataFrame:
    """The origin–destination matrix of crossings that have ``origin`` and ``destination`` (:func:`with_nodes`):
    a table with one row per origin and one column per destination (the same nodes, sorted), counts of
    crossings; an empty table without crossings."""
    if not len(crossings):
        return pd.DataFrame(dtype=np.int64)
    nodes = sorted(set(crossings["origin"]) | set(crossings["destination"]))
    matrix = pd.crosstab(crossings["origin"], crossings["destination"]).reindex(index=nodes, columns=nodes)
    out = matrix.fillna(0).astype(np.int64)
    out.index.name, out.columns.name = "origin", "destination"
    return out


def flow_edges(crossings: pd.DataFrame) -> pd.DataFrame:
    """One row per (origin, destination) with crossings: ``origin, destination, count, x_from, y_from, x_to,
    y_to`` (the mean stepping-out and stepping-up points, m), by decreasing count."""
    columns = ["origin", "destination", "count", "x_from", "y_from", "x_to", "y_to"]
    if not len(crossings):
        return pd.DataFrame({c: [] for c in columns})
    grouped = crossings.groupby(["origin", "destination"], sort=True)
    edges = grouped.agg(
        count=("x_start", "size"),
        x_from=("x_start", "mean"),
        y_from=("y_start", "mean"),
        x_to=("x_end", "mean"),
        y_to=("y_end", "mean"),
    ).reset_index()
    return edges.sort_values(["count", "origin", "destination"], ascending=[False, True, True], ignore_index=True)[
        columns
    ]
