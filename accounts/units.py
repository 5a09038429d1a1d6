"""The units a person reads speeds in (pure: no Django). Stored data, files and CSVs stay SI (m/s).

Each page converts at the last moment, as it writes a number: one multiplication, one label. The choice is
each user's own (:class:`accounts.models.DisplaySettings`), so an engineer reading in mph does not change what
a colleague reads in km/h; a filter typed into a page stays in m/s (its URL means the same to everyone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: Metres per international mile.
METRES_PER_MILE = 1609.344


@dataclass(frozen=True)
class SpeedUnit:
    """``key``: what a form sends and the database keeps; ``label``: what a page writes after a number;
    ``per_m_s``: how many of this unit one metre per second is."""

    key: str
    label: str
    per_m_s: float

    def of(self, m_s: float | None) -> float | None:
        """A speed in m/s in this unit; None (and NaN) stay missing."""
        if m_s is None or not math.isfinite(float(m_s)):
            return None
        return float(m_s) * self.per_m_s

    def plot_args(self) -> dict[str, Any]:
        """The keyword arguments of the plots that draw speeds (``speed_label``, ``per_m_s``)."""
        return {"speed_label": self.label, "per_m_s": self.per_m_s}


M_S = SpeedUnit("m_s", "m/s", 1.0)
KM_H = SpeedUnit("km_h", "km/h", 3.6)
MPH = SpeedUnit("mph", "mph", 3600.0 / METRES_PER_MILE)
#: Every unit a user may choose, in the order the control lists them; the first is the default.
SPEED_UNITS: dict[str, SpeedUnit] = {u.key: u for u in (M_S, KM_H, MPH)}
DEFAULT_SPEED_UNIT = M_S


def speed_unit(key: str | None) -> SpeedUnit:
    """The unit of ``key``; the default (m/s) for an unknown or missing one."""
    return SPEED_UNITS.get(key or "", DEFAULT_SPEED_UNIT)
