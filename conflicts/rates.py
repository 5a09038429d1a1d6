"""What the summary, the report and the summary CSV say about rates and review (pure: no Django).

Issue 17: 24 s of video showed "hours observed 0.01" and "per hour 2551.06" with no warning. The rule
(docs/measures.md, "Rates"): below :data:`MIN_RATE_HOURS` of observation in a row, no per-hour rate is
given; the row shows its count and the time observed in words ("24 s", "12 min 5 s") and the page says why.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: A rate from less observation than this is withheld: one conflict more or less in 24 s moves it by 150 an hour.
MIN_RATE_HOURS = 1.0

RATE_WITHHELD = (
    f"No rate per hour is given for less than {MIN_RATE_HOURS:g} hour of observation: a few seconds or minutes "
    "of video cannot say how often conflicts happen (one more conflict would change it by a lot). "
    "The counts and the time observed are given instead."
)


def observed_words(hours: float | None) -> str:
    """Observation time for people: "3 h 20 min", "12 min 5 s", "24 s"; "–" when unknown, "none" for zero."""
    if hours is None or not math.isfinite(hours):
        return "–"
    seconds = round(hours * 3600)
    if seconds <= 0:
        return "none"
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    if h:
        return f"{h} h {m} min" if m else f"{h} h"
    if m:
        return f"{m} min {s} s" if s else f"{m} min"
    return f"{s} s"


def per_hour(total: int, hours: float | None) -> float | None:
    """Conflicts per hour, or None below :data:`MIN_RATE_HOURS` of observation (or without a time)."""
    if hours is None or not math.isfinite(hours) or hours < MIN_RATE_HOURS:
        return None
    return total / hours


def rated_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The summary's day × period rows with ``observed`` (words), ``per_hour`` by the rule and ``withheld``
    (a time was observed, but too little for a rate)."""
    out = []
    for row in rows:
        hours = row.get("hours")
        hours = None if hours is None or not math.isfinite(float(hours)) else float(hours)
        rate = per_hour(int(row["total"]), hours)
        out.append(
            {**row, "observed": observed_words(hours), "per_hour": rate, "withheld": rate is None and bool(hours)}
        )
    return out


@dataclass(frozen=True)
class ReviewProgress:
    """How far the review of a study's conflicts has got (the conflict list only: it is what the rates count)."""

    total: int
    confirmed: int
    rejected: int

    @property
    def reviewed(self) -> int:
        return self.confirmed + self.rejected

    @property
    def unreviewed(self) -> int:
        return self.total - self.reviewed

    def sentence(self) -> str:
        """ "12 of 40 conflicts reviewed (9 confirmed, 3 rejected, 28 not reviewed)"."""
        return (
            f"{self.reviewed} of {self.total} conflict{'' if self.total == 1 else 's'} reviewed "
            f"({self.confirmed} confirmed, {self.rejected} rejected, {self.unreviewed} not reviewed)"
        )
