"""The pedestrian crossings as the pages show them: the facts, the per-kind and per-crosswalk tables, the
origin–destination matrix and the listing (pure: pandas only, no Django)."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from core.behaviour import KINDS, write_crossings

#: The listing shows at most this many crossings (the CSV has them all).
LISTED = 500


@dataclass(frozen=True)
class KindRow:
    kind: str
    count: int
    percent: float
    median_wait_s: float | None
    waited: int
    median_speed: float | None


@dataclass(frozen=True)
class CrossingsPage:
    """What a crossings page shows."""

    total: int
    kinds: list[KindRow]
    crosswalks: list[dict[str, Any]]
    od_nodes: list[str]
    od_rows: list[tuple[str, list[int], int]]
    od_totals: list[int]
    listing: list[dict[str, Any]]
    more: int
    off_percent: float | None = None
    notes: list[str] = field(default_factory=list)


def _median(values: pd.Series) -> float | None:
    v = pd.to_numeric(values, errors="coerce").to_numpy(dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if len(v) else None


def crossings_page(crossings: pd.DataFrame, od: pd.DataFrame) -> CrossingsPage:
    """The page of ``crossings`` (``core.behaviour.ALL_COLUMNS``) and their matrix ``od``
    (:func:`core.behaviour.od_matrix`)."""
    total = len(crossings)
    kinds = []
    for kind in KINDS:
        rows = crossings[crossings["kind"] == kind]
        kinds.append(
            KindRow(
                kind,
                len(rows),
                100.0 * len(rows) / total if total else 0.0,
                _median(rows["wait_s"]),
                int((pd.to_numeric(rows["wait_s"], errors="coerce") > 0).sum()),
                _median(rows["speed"]),
            )
        )
    per_cw = []
    named = crossings[crossings["crosswalk"] != ""]
    for name, rows in named.groupby("crosswalk", sort=True):
        directions = rows[rows["kind"] == "crosswalk"]["direction"].value_counts().sort_index()
        per_cw.append(
            {
                "crosswalk": name,
                "on": int((rows["kind"] == "crosswalk").sum()),
                "near": int((rows["kind"] == "near").sum()),
                "directions": ", ".join(f"{d} {n}" for d, n in directions.items()),
                "median_wait_s": _median(rows["wait_s"]),
            }
        )
    nodes = [str(n) for n in od.index] if len(od) else []
    od_rows = [(node, [int(v) for v in od.loc[node].tolist()], int(od.loc[node].sum())) for node in nodes]
    od_totals = [int(v) for v in od.sum(axis=0).tolist()] if len(od) else []
    listing = []
    for r in crossings.sort_values("t_start", kind="stable").head(LISTED).itertuples(index=False):
        listing.append(
            {
                "track_id": str(r.track_id),
                "t_start": float(r.t_start),
                "duration_s": float(r.t_end - r.t_start),
                "kind": r.kind,
                "crosswalk": r.crosswalk,
                "direction": r.direction,
                "wait_s": float(r.wait_s),
                "speed": float(r.speed) if np.isfinite(r.speed) else None,
                "vehicles": int(r.vehicles),
                "gap_s": float(r.gap_s) if np.isfinite(r.gap_s) else None,
            }
        )
    off = sum(k.count for k in kinds if k.kind != "crosswalk")
    return CrossingsPage(
        total,
        kinds,
        per_cw,
        nodes,
        od_rows,
        od_totals,
        listing,
        max(total - LISTED, 0),
        100.0 * off / total if total else None,
    )


def crossings_csv(crossings: pd.DataFrame) -> str:
    """The spreadsheet-safe crossings file as text (for a download)."""
    buffer = io.StringIO()
    write_crossings(crossings, buffer, spreadsheet_safe=True)
    return buffer.getvalue()
