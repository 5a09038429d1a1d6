"""Pedestrian crossings of the site's crosswalks: which crosswalk, which way, when.

A crosswalk zone (site file, kind ``crosswalk``) is a band across the roadway. It is taken as the rectangle
along its principal axis (the long axis of its vertices, from kerb to kerb): ``half_length_m`` along that axis
from its centre, ``half_width_m`` across. A pedestrian track is in the crosswalk's *corridor* where it lies
within :data:`CORRIDOR_MARGIN_M` of that rectangle (so the steps onto and off the kerb belong to it); its runs
in the corridor are split where it leaves for more than :data:`RUN_GAP_S`.

* A **crossing** is a run that goes from one kerb to the other: its first row lies within
  :data:`KERB_SHARE` of the crosswalk's length from one end and its last row within that share of the other end.
  Its **direction** is the compass direction of travel along the axis (``NB``, ``SB``, ``EB``, ``WB``:
  heading within 45° of north, south, …; :func:`.zones.compass`), so the West crosswalk of a four-leg
  intersection has ``NB`` and ``SB`` crossings. Its time is the first row of the run inside the zone itself
  (when the pedestrian steps onto the crosswalk).
* A run that reaches the middle half of the crosswalk without going kerb to kerb (a track that starts or ends
  on the crosswalk, a pedestrian who turns back) is a crossing with no direction: ``direction`` is ``None``,
  and the counts report it as ``unassigned`` rather than drop it.

Pedestrians walking along a sidewalk past a crosswalk's end never reach its middle half and are not counted.
A pedestrian who crosses twice (there and back) makes two crossings. Pure numpy: no Django.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from ._types import FloatArray
from .zones import Zone, compass

#: Distance (m) beyond the crosswalk's rectangle that still belongs to its corridor (the kerb steps).
CORRIDOR_MARGIN_M: Final[float] = 1.0
#: A run in the corridor is split where the track is out of it for longer than this (s).
RUN_GAP_S: Final[float] = 1.0
#: A crossing starts and ends within this share of the crosswalk's length from its two ends.
KERB_SHARE: Final[float] = 0.25


@dataclass(frozen=True)
class CrosswalkAxis:
    """A crosswalk zone as a rectangle: ``centre`` (2,) and unit ``axis`` (2,) plan metres (kerb to kerb),
    ``half_length_m`` along it and ``half_width_m`` across."""

    name: str
    centre: FloatArray
    axis: FloatArray
    half_length_m: float
    half_width_m: float
    zone: Zone

    @classmethod
    def of(cls, zone: Zone) -> CrosswalkAxis:
        """The rectangle of ``zone`` along the principal axis of its vertices."""
        poly = np.asarray(zone.polygon, dtype=np.float64)
        centre = poly.mean(axis=0)
        rel = poly - centre
        _, vectors = np.linalg.eigh(rel.T @ rel)
        axis = vectors[:, 1]  # the eigenvector of the largest eigenvalue: the long side
        normal = np.array([-axis[1], axis[0]])
        along, across = rel @ axis, rel @ normal
        mid = np.array([(along.max() + along.min()) / 2, (across.max() + across.min()) / 2])
        centre = centre + mid[0] * axis + mid[1] * normal
        return cls(
            zone.name,
            centre,
            axis,
            float((along.max() - along.min()) / 2),
            float((across.max() - across.min()) / 2),
            zone,
        )


@dataclass(frozen=True)
class Crossing:
    """One pedestrian's run across one crosswalk (see the module docstring).

    Attributes:
        crosswalk: the zone's name.
        direction: ``NB``/``SB``/``EB``/``WB``, or None (no kerb-to-kerb crossing seen).
        t: seconds on the study clock when the pedestrian stepped onto the crosswalk.
    """

    crosswalk: str
    direction: str | None
    t: float


def crosswalk_axes(zones: Sequence[Zone]) -> tuple[CrosswalkAxis, ...]:
    """The crosswalks of ``zones`` as rectangles (other kinds left out)."""
    return tuple(CrosswalkAxis.of(z) for z in zones if z.kind == "crosswalk")


def _runs(inside: np.ndarray, t: FloatArray) -> list[np.ndarray]:
    """Row indices of each run of ``inside`` rows, split where consecutive inside rows are over
    :data:`RUN_GAP_S` apart in time."""
    idx = np.flatnonzero(inside)
    if not len(idx):
        return []
    cut = np.flatnonzero(np.diff(t[idx]) > RUN_GAP_S) + 1
    return list(np.split(idx, cut))


def track_crossings(xy: FloatArray, t: FloatArray, crosswalks: Sequence[CrosswalkAxis]) -> list[Crossing]:
    """The crossings of one pedestrian track: positions ``xy`` (N, 2) plan metres at times ``t`` (N,) seconds,
    in time order. Returns them in time order (several crosswalks, or one several times)."""
    out: list[Crossing] = []
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(t, dtype=np.float64)
    for cw in crosswalks:
        rel = xy - cw.centre
        s = rel @ cw.axis
        w = rel @ np.array([-cw.axis[1], cw.axis[0]])
        corridor = (np.abs(s) <= cw.half_length_m + CORRIDOR_MARGIN_M) & (
            np.abs(w) <= cw.half_width_m + CORRIDOR_MARGIN_M
        )
        end = cw.half_length_m * (1.0 - 2.0 * KERB_SHARE)  # |s| beyond this: within KERB_SHARE of an end
        for run in _runs(corridor, t):
            s0, s1 = float(s[run[0]]), float(s[run[-1]])
            if not np.any(np.abs(s[run]) <= cw.half_length_m / 2):
                continue  # never in the middle half: walking past the crosswalk's end
            on = run[cw.zone.contains(xy[run])]
            t_on = float(t[on[0]] if len(on) else t[run[0]])
            if abs(s0) >= end and abs(s1) >= end and np.sign(s0) != np.sign(s1):
                direction = s1 - s0
                heading = float(np.degrees(np.arctan2(cw.axis[1] * direction, cw.axis[0] * direction)))
                out.append(Crossing(cw.name, compass(heading), t_on))
            else:
                out.append(Crossing(cw.name, None, t_on))
    return sorted(out, key=lambda c: c.t)
