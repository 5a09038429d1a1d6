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

from collections import deque
from dataclasses import dataclass
from typing import Final

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from core.measures._types import FloatArray, IntArray

#: Two crossing lines closer than this (m, module docstring) are neighbours.
HOTSPOT_EPS_M: Final[float] = 4.0
#: A hot spot has at least this many crossings.
HOTSPOT_MIN_CROSSINGS: Final[int] = 3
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


def cluster_lines(a: FloatArray, b: FloatArray, eps_m: float, min_count: int) -> IntArray:
    """(N,) DBSCAN labels of the segments ``a`` -> ``b`` ((N, 2) each, m) under :func:`line_distance`; -1 noise."""
    n = len(a)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return labels
    feats = np.hstack([a, b])
    tree = cKDTree(feats)
    # Neighbours either way round: the tree holds (a, b); query with (a, b) and with (b, a).
    same = tree.query_ball_point(feats, eps_m)
    swap = tree.query_ball_point(np.hstack([b, a]), eps_m)
    neighbours = [np.union1d(np.asarray(p, np.int64), np.asarray(q, np.int64)) for p, q in zip(same, swap, strict=True)]
    core = np.array([len(nb) >= min_count for nb in neighbours], dtype=bool)
    current = 0
    for i in range(n):
        if labels[i] != -1 or not core[i]:
            continue
        labels[i] = current
        queue = deque([i])
        while queue:
            j = queue.popleft()
            if not core[j]:
                continue
            for k in neighbours[j]:
                if labels[k] == -1:
                    labels[k] = current
                    queue.append(int(k))
        current += 1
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
