"""The before / after page's table, its CSV and its two figures (pure: pandas and the plot helpers; the numbers
are :func:`core.measures.before_after.compare`'s).

* **The table** (:func:`compare_rows`): one row per group (all conflicts, each type, the pedestrian conflicts
  on the crosswalks, each movement pair × type) with each side's conflicts, exposure and rate per 1,000 with
  its 95 % interval, the ratio after / before with its interval, the change in percent, the p-value and
  whether the change is significant at 5 %.
* **The CSV** (:func:`compare_csv`): :data:`core.measures.before_after.COMPARE_COLUMNS` with the group's words
  in front, text cells spreadsheet-safe (:mod:`core.spreadsheet`), ``inf`` for a bound that has none.
* **Rates** (:func:`rates_figure`): the before and after rates of the groups per 1,000 road users (entering
  vehicles or crossing pedestrians) with their intervals as error bars.
* **Ratios** (:func:`ratios_figure`): every group's rate ratio with its interval on a log axis (a forest
  plot), a line at 1 (no change); the pairs' rates are per 1,000 vehicles × crossings, on no common scale
  with the others, but their ratios are.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import pandas as pd

from conflicts.plots import PALETTE, Figure, plain, plot_text
from core.measures.before_after import COMPARE_COLUMNS, CROSSINGS, ENTERING
from core.spreadsheet import spreadsheet_safe

#: The colours of the two sides.
SIDE_COLOURS = {"before": PALETTE[0], "after": PALETTE[1]}
#: The CSV's columns: the group in words, then the core's.
CSV_COLUMNS = ("group_words", *COMPARE_COLUMNS)


def group_words(row: Mapping[str, Any], words: Callable[[str], str] = lambda kind: kind) -> str:
    """A group as the page says it: ``all conflicts``, ``rear-end conflicts``, ``pedestrian conflicts on the
    crosswalks``, ``left turn: EB left × WB through``."""
    kind = str(row["group"])
    if kind == "all":
        return "all conflicts"
    if kind == "type":
        return f"{words(str(row['conflict_type']))} conflicts"
    if kind == "crosswalks":
        return "pedestrian conflicts on the crosswalks"
    return f"{words(str(row['conflict_type']))}: {row['movement_a']} × {row['movement_b']}"


def _number(value: float) -> str:
    return f"{value:,.0f}" if math.isfinite(value) else "–"


def _value(value: float, digits: int = 2) -> str:
    if math.isinf(value):
        return "∞"
    return f"{value:,.{digits}f}" if math.isfinite(value) else "–"


def _interval(low: float, high: float, digits: int = 2) -> str:
    if not (math.isfinite(low) or math.isinf(low)) or math.isnan(high):
        return ""
    return f"[{_value(low, digits)}, {_value(high, digits)}]"


def _p(value: float) -> str:
    if not math.isfinite(value):
        return "–"
    return "< 0.0001" if value < 1e-4 else f"{value:.4f}"


@dataclass(frozen=True)
class SideCells:
    """One side of a row, as text: conflicts, exposure, rate and its interval ("" where not given)."""

    conflicts: int
    exposure: str
    rate: str
    interval: str


@dataclass(frozen=True)
class CompareRow:
    """One row of the page's table (module docstring), its numbers as text."""

    kind: str
    label: str
    exposure_of: str
    before: SideCells
    after: SideCells
    ratio: str
    ratio_interval: str
    change: str
    p_value: str
    significant: bool
    tested: bool
    dispersion: str
    note: str


def _side(r: Mapping[str, Any], side: str) -> SideCells:
    rate = float(r[f"{side}_per_1000"])
    return SideCells(
        conflicts=int(r[f"{side}_conflicts"]),
        exposure=_number(float(r[f"{side}_exposure"])),
        rate=_value(rate) if math.isfinite(rate) else "",
        interval=_interval(float(r[f"{side}_low"]), float(r[f"{side}_high"])) if math.isfinite(rate) else "",
    )


def _change(value: float) -> str:
    if math.isinf(value):
        return "new"
    return f"{value:+.0f} %" if math.isfinite(value) else "–"


def compare_rows(table: pd.DataFrame, words: Callable[[str], str] = lambda kind: kind) -> tuple[CompareRow, ...]:
    """The page's rows of ``table`` (:func:`core.measures.before_after.compare`'s), in its order."""
    rows = []
    for r in table.to_dict("records"):
        p = float(r["p_value"])
        phi = float(r["dispersion"])
        rows.append(
            CompareRow(
                kind=str(r["group"]),
                label=group_words(r, words),
                exposure_of=str(r["exposure_of"]),
                before=_side(r, "before"),
                after=_side(r, "after"),
                ratio=_value(float(r["ratio"])) if math.isfinite(p) else "",
                ratio_interval=_interval(float(r["ratio_low"]), float(r["ratio_high"])) if math.isfinite(p) else "",
                change=_change(float(r["change_pct"])) if math.isfinite(p) else "",
                p_value=_p(p),
                significant=bool(r["significant"]),
                tested=math.isfinite(p),
                dispersion=f"{phi:.2f}" if math.isfinite(phi) and phi > 1.0 else "",
                note=str(r["note"]),
            )
        )
    return tuple(rows)


def compare_csv(table: pd.DataFrame, words: Callable[[str], str] = lambda kind: kind) -> str:
    """The table as a CSV for a person (module docstring): exposures as whole numbers, the rates and ratios
    with 4 decimals, the p-value with 4 significant digits, an empty cell for a missing number."""
    out = table.assign(group_words=[group_words(r, words) for r in table.to_dict("records")])
    for side in ("before", "after"):
        out[f"{side}_exposure"] = out[f"{side}_exposure"].round().astype("Int64")
    decimals = [c for c in COMPARE_COLUMNS if c.endswith(("per_1000", "_low", "_high")) or c == "ratio"]
    out[decimals] = out[decimals].round(4)
    out["change_pct"] = out["change_pct"].round(2)
    out["dispersion"] = out["dispersion"].round(3)
    out["p_value"] = [float(f"{p:.4g}") if math.isfinite(p) else math.nan for p in out["p_value"]]
    buffer = io.StringIO()
    spreadsheet_safe(out[list(CSV_COLUMNS)]).to_csv(buffer, index=False)
    return buffer.getvalue()


def _errors(table: pd.DataFrame, value: str, low: str, high: str) -> dict[str, Any]:
    """Plotly's asymmetric error bars of ``value`` from ``low`` to ``high`` (a missing or infinite bound: none)."""
    return {
        "type": "data",
        "symmetric": False,
        "array": plain(table[high] - table[value]),
        "arrayminus": plain(table[value] - table[low]),
        "thickness": 1.5,
        "width": 6,
    }


def rates_figure(table: pd.DataFrame, words: Callable[[str], str] = lambda kind: kind) -> Figure:
    """The rates before and after of the groups per 1,000 entering vehicles or crossing pedestrians (all, by
    type, on the crosswalks) with their intervals; a trace per side, ``meta.role`` ``before-after-rate``."""
    shown = table[table["group"].isin(("all", "type", "crosswalks")) & table["exposure_of"].isin((ENTERING, CROSSINGS))]
    labels = [plot_text(f"{group_words(r, words)} · per 1,000 {r['exposure_of']}") for r in shown.to_dict("records")]
    data = []
    for side in ("before", "after"):
        rate, low, high = f"{side}_per_1000", f"{side}_low", f"{side}_high"
        data.append({
            "type": "scatter", "mode": "markers", "orientation": "h", "name": side, "x": plain(shown[rate]),
            "y": labels, "error_x": _errors(shown, rate, low, high),
            "marker": {"size": 10, "color": SIDE_COLOURS[side], "symbol": "circle" if side == "before" else "diamond"},
            "hovertemplate": f"%{{y}}<br>{side}: %{{x:.2f}} per 1,000<extra></extra>",
            "meta": {"role": "before-after-rate", "side": side, "conflicts": shown[f"{side}_conflicts"].tolist()},
        })  # fmt: skip
    return {
        "data": data,
        "layout": {
            "height": max(240, 90 + 40 * len(shown)),
            "margin": {"l": 10, "r": 10, "t": 10, "b": 50},
            "scattermode": "group",
            "xaxis": {"title": {"text": "conflicts per 1,000 (95 % interval)"}, "rangemode": "tozero"},
            "yaxis": {"type": "category", "autorange": "reversed", "automargin": True},
            "legend": {"orientation": "h", "y": 1.02, "yanchor": "bottom"},
        },
    }


def ratios_figure(table: pd.DataFrame, words: Callable[[str], str] = lambda kind: kind) -> Figure:
    """Each tested group's rate ratio after / before with its interval, on a log axis, one row per group (first
    at the top), a dashed line at 1; a significant change in the after colour. ``meta.role``
    ``before-after-ratio``. A ratio of 0 or ∞ (none on a side) has no place on a log axis: left out."""
    shown = table[table["p_value"].map(math.isfinite) & table["ratio"].map(lambda r: math.isfinite(r) and r > 0)]
    labels = [plot_text(group_words(r, words)) for r in shown.to_dict("records")]
    colours = [SIDE_COLOURS["after"] if s else PALETTE[7] for s in shown["significant"]]
    low = shown["ratio_low"].where(shown["ratio_low"] > 0)
    data = [
        {
            "type": "scatter", "mode": "markers", "name": "after / before", "x": plain(shown["ratio"]), "y": labels,
            "error_x": _errors(shown.assign(ratio_low=low), "ratio", "ratio_low", "ratio_high"),
            "marker": {"size": 10, "color": colours},
            "hovertemplate": "%{y}: × %{x:.2f}<extra></extra>",
            "meta": {"role": "before-after-ratio", "significant": [bool(s) for s in shown["significant"]]},
        }
    ]  # fmt: skip
    return {
        "data": data,
        "layout": {
            "height": max(220, 60 + 28 * len(shown)),
            "margin": {"l": 10, "r": 10, "t": 10, "b": 50},
            "xaxis": {"type": "log", "title": {"text": "rate after / rate before (95 % interval; 1: no change)"}},
            "yaxis": {"type": "category", "autorange": "reversed", "automargin": True},
            "shapes": [
                {
                    "type": "line",
                    "xref": "x",
                    "yref": "paper",
                    "x0": 1,
                    "x1": 1,
                    "y0": 0,
                    "y1": 1,
                    "line": {"dash": "dash", "color": "#555", "width": 1},
                }
            ],
            "showlegend": False,
        },
    }
