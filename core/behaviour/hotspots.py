"""Crossing hot spots: the places where people cross the road outside the crosswalks, with how many did.

The flow paper (``pedestrian-flow-sparse-probe-data``) finds crossing locations as the road segments that many
walks cross; with tracks in plan metres the crossings are known exactly (:mod:`.crossings`), so a hot spot is a
*cluster of similar crossing lines*: the ``near`` and ``away`` crossings of one study or of all of a site's
studies, each a segment from where the pedestrian stepped out to where they stepped up, clustered by DBSCAN with
the distance between two segments

    d(L1, L2) = min(||(a1, b1) - (a2, b2)||, ||(a1, b1) - (b2, a2)||)

(the Euclidean distance of their end points in the plane, ``a`` the start and ``b`` the end, whichever way each
was walked; so people crossing there and back are one hot spot, and the two diagonals through an intersection,
which share a mid-point, are two). Two crossings are neighbours within :data:`HOTSPOT_EPS_M`; a cluster needs
:data:`HOTSPOT_MIN_CROSSINGS`. A hot spot's line is the mean of its crossings' end points (each put the same way
round first); its count is its crossings, ``studies`` how many studies they came from.

Pure numpy and scipy: no Django.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from core.measures._types import FloatArray, IntArray

#: Two crossing lines closer than this (m, module docstring) are neighbours.
HOTSPOT_EPS_M: Final[float] = 4.0
#: A hot spot has at least this many crossings.
HOTSPOT_MIN_CROSSINGS: Final[int] = 3
#: Crossing end points are rounded to this (m) before clustering (:func:`cluster_lines`).
HOTSPOT_QUANTUM_M: Final[float] = 0.25
#: The kinds that hot spots are made of.
OFF_CROSSWALK: Final[tuple[str, ...]] = ("near", "away")


@dataclass(frozen=True)
class HotSpot:
    """One hot spot (module docstring).

    Attributes:
        label: 0, 1, … by decreasing count.
        count: crossings in it; ``near`` and ``away``: how many of each kind.
        a, b: (2,) plan metres, the mean line's two ends (``a`` the west-most / south-most).
        centre: (2,) plan metres, the line's mid-point.
        crosswalk: the crosswalk most of its ``near`` crossings were near (``""`` if none).
        studies: how many studies its crossings came from (1 without a ``study`` column).
        wait_s: median kerb wait of its crossings, s.
    """

    label: int
    count: int
    near: int
    away: int
    a: FloatArray
    b: FloatArray
    centre: FloatArray
    crosswalk: str
    studies: int
    wait_s: float


def _lines(table: pd.DataFrame) -> tuple[FloatArray, FloatArray]:
    a = table[["x_start", "y_start"]].to_numpy(dtype=np.float64)
    b = table[["x_end", "y_end"]].to_numpy(dtype=np.float64)
    return a, b


def line_distance(a1: FloatArray, b1: FloatArray, a2: FloatArray, b2: FloatArray) -> FloatArray:
    """(N,) the distance (m) of the module docstring between the segments ``a1 b1`` and ``a2 b2`` (each (N, 2))."""
    same = np.sqrt(np.sum((a1 - a2) ** 2, axis=1) + np.sum((b1 - b2) ** 2, axis=1))
    swap = np.sqrt(np.sum((a1 - b2) ** 2, axis=1) + np.sum((b1 - a2) ** 2, axis=1))
    out: FloatArray = np.minimum(same, swap)
    return out


def cluster_lines(
    a: FloatArray, b: FloatArray, eps_m: float, min_count: int, quantum_m: float = HOTSPOT_QUANTUM_M
) -> IntArray:
    """(N,) DBSCAN labels of the segments ``a`` -> ``b`` ((N, 2) each, m) under :func:`line_distance`; -1 noise.

    The end points are rounded to ``quantum_m`` first and each distinct rounded segment is one weighted sample
    (its weight: how many segments it stands for), so a site's tens of thousands of crossings cluster in well
    under a second; the rounding moves a distance by at most ``quantum_m``. Vectorised: the neighbour pairs come
    from a k-d tree (both ways round), the clusters are the connected components of the core samples."""
    n = len(a)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return labels
    feats = np.round(np.hstack([a, b]) / quantum_m) * quantum_m
    cells, inverse, weight = np.unique(feats, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    m = len(cells)
    tree = cKDTree(cells)
    same = tree.query_pairs(eps_m, output_type="ndarray")
    swapped = cKDTree(np.hstack([cells[:, 2:], cells[:, :2]]))
    cross = tree.sparse_distance_matrix(swapped, eps_m, output_type="ndarray")
    i = np.concatenate([same[:, 0], same[:, 1], cross["i"]]).astype(np.int64)
    j = np.concatenate([same[:, 1], same[:, 0], cross["j"]]).astype(np.int64)
    keep = i != j  # a segment near its own reverse is itself
    i, j = np.concatenate([i[keep], j[keep]]), np.concatenate([j[keep], i[keep]])
    adjacency = coo_matrix((np.ones(len(i)), (i, j)), shape=(m, m)).tocsr()
    adjacency.data[:] = 1.0  # duplicate pairs (found both ways round) count once
    reach = adjacency @ weight + weight  # the weight within eps of each sample, itself included
    core = reach >= min_count
    cell_labels = np.full(m, -1, dtype=np.int64)
    if core.any():
        core_idx = np.flatnonzero(core)
        _, component = connected_components(adjacency[core_idx][:, core_idx], directed=False)
        cell_labels[core_idx] = component
        # A border sample (not core, next to a core one) joins the cluster of its first core neighbour.
        border = adjacency[:, core_idx].tocsr()
        for k in np.flatnonzero(~core):
            row = border.indices[border.indptr[k] : border.indptr[k + 1]]
            if len(row):
                cell_labels[k] = component[row[0]]
    labels = cell_labels[inverse]
    return labels


def _canonical(a: FloatArray, b: FloatArray, ref_a: FloatArray, ref_b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The segments turned to run the same way as ``ref_a -> ref_b`` (the nearer of the two orders)."""
    same = np.sum((a - ref_a) ** 2, axis=1) + np.sum((b - ref_b) ** 2, axis=1)
    swap = np.sum((b - ref_a) ** 2, axis=1) + np.sum((a - ref_b) ** 2, axis=1)
    flip = (swap < same)[:, None]
    return np.where(flip, b, a), np.where(flip, a, b)


def hot_spots(
    crossings: pd.DataFrame, *, eps_m: float = HOTSPOT_EPS_M, min_count: int = HOTSPOT_MIN_CROSSINGS
) -> tuple[list[HotSpot], IntArray]:
    """The hot spots of a crossings table (:data:`.crossings.ALL_COLUMNS`, optionally a ``study`` column when it
    holds several studies) and each row's hot-spot label ((N,), -1: on a crosswalk or in none). Hot spots are
    sorted by decreasing count."""
    labels_all = np.full(len(crossings), -1, dtype=np.int64)
    off = np.flatnonzero(crossings["kind"].isin(OFF_CROSSWALK).to_numpy()) if len(crossings) else np.zeros(0, int)
    if not len(off):
        return [], labels_all
    sub = crossings.iloc[off]
    a, b = _lines(sub)
    raw = cluster_lines(a, b, eps_m, min_count)
    spots: list[tuple[int, int]] = [(int(np.count_nonzero(raw == k)), k) for k in range(int(raw.max()) + 1)]
    spots.sort(key=lambda s: (-s[0], s[1]))
    out: list[HotSpot] = []
    for label, (count, k) in enumerate(spots):
        mine = np.flatnonzero(raw == k)
        ca, cb = _canonical(a[mine], b[mine], a[mine[0]], b[mine[0]])
        ma, mb = ca.mean(axis=0), cb.mean(axis=0)
        if (ma[0], ma[1]) > (mb[0], mb[1]):
            ma, mb = mb, ma
        kinds = sub["kind"].to_numpy()[mine]
        near_names = sub["crosswalk"].to_numpy()[mine][kinds == "near"]
        names, counts = np.unique(near_names.astype(str), return_counts=True)
        studies = int(sub["study"].iloc[mine].nunique()) if "study" in sub.columns else 1
        out.append(
            HotSpot(
                label,
                count,
                int(np.count_nonzero(kinds == "near")),
                int(np.count_nonzero(kinds == "away")),
                ma,
                mb,
                (ma + mb) / 2,
                str(names[int(np.argmax(counts))]) if len(names) else "",
                studies,
                float(np.nanmedian(sub["wait_s"].to_numpy(dtype=np.float64)[mine])),
            )
        )
        labels_all[off[mine]] = label
    return out, labels_all


def hot_spot_table(spots: list[HotSpot]) -> pd.DataFrame:
    """The hot spots as a table: ``label, count, near, away, x_a, y_a, x_b, y_b, x, y, crosswalk, studies, wait_s``."""
    return pd.DataFrame(
        {
            "label": [s.label for s in spots],
            "count": [s.count for s in spots],
            "near": [s.near for s in spots],
            "away": [s.away for s in spots],
            "x_a": [float(s.a[0]) for s in spots],
            "y_a": [float(s.a[1]) for s in spots],
            "x_b": [float(s.b[0]) for s in spots],
            "y_b": [float(s.b[1]) for s in spots],
            "x": [float(s.centre[0]) for s in spots],
            "y": [float(s.centre[1]) for s in spots],
            "crosswalk": [s.crosswalk for s in spots],
            "studies": [s.studies for s in spots],
            "wait_s": [s.wait_s for s in spots],
        }
    )
