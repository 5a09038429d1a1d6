"""Activity maps: where pedestrians are, where they wait, how fast and which way they walk, on a plan grid.

After the activity-mapping thesis (``shared/papers/pedestrian-activity-mapping-thesis.txt``, chapter 6),
which builds a map of presence and of a direction-and-speed field from many observations on a known map
with a Gaussian-process model. Here the field is its kernel counterpart, **Nadaraya–Watson** regression
with a Gaussian kernel (the posterior mean of a GP with a stationary kernel approaches it where the data
are dense, which is the case after an hour of video), because its sufficient statistics **add**: the
per-study summary is a handful of kernel-weighted sums per cell, a site's map over many studies is their
sum, and nothing is ever recomputed from the trajectories of the older studies.

Per cell of a plan grid (``cell_m`` square, aligned to multiples of ``cell_m`` so that any two summaries
add cell for cell), over every pedestrian time step of weight ``dt`` seconds and kernel ``k`` (a Gaussian
of standard deviation ``bandwidth_m`` around the step's position; :func:`summarise` bins the steps and
smooths the bins, which is the same sum up to the cell's size):

* ``occupancy`` = Σ k·dt: person-seconds per cell;
* ``dwell`` = Σ k·dt over the steps slower than ``dwell_mps`` (0.3 m/s): standing and waiting;
* ``moving`` = Σ k·dt over the other steps; ``cos``, ``sin`` = Σ k·dt·cos/sin(direction of motion) and
  ``speed`` = Σ k·dt·speed over the same steps.

The fields (:meth:`ActivitySummary.fields`) are ratios of the sums: mean walking speed ``speed / moving``,
mean direction ``atan2(sin, cos)``, its coherence ``hypot(cos, sin) / moving`` (1: everyone walks the
same way; 0: opposite flows cancel out), and occupancy and dwell per hour of study. A cell with less than
``min_weight`` person-seconds of motion has no direction or speed (NaN): the kernel estimate there is
the average of too few people.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import IO, Final

import numpy as np
import numpy.typing as npt
from scipy.ndimage import gaussian_filter

FloatArray = npt.NDArray[np.float64]
#: The summed layers, in the file's order.
LAYERS: Final[tuple[str, ...]] = ("occupancy", "dwell", "moving", "cos", "sin", "speed")
#: Bumped when the meaning of a stored summary changes (a stored file of another version is recomputed).
VERSION: Final[int] = 1


@dataclass(frozen=True)
class ActivityConfig:
    """Settings of the maps: ``cell_m`` grid cell (m), ``bandwidth_m`` kernel standard deviation (m),
    ``dwell_mps`` speed under which a step counts as waiting (m/s), ``min_weight`` person-seconds of motion
    a cell needs for a direction and speed."""

    cell_m: float = 1.0
    bandwidth_m: float = 1.0
    dwell_mps: float = 0.3
    min_weight: float = 2.0


@dataclass(frozen=True, eq=False)
class ActivitySummary:
    """The additive sums of one study or several.

    Attributes:
        cell_m: grid cell (m). ix0, iy0: the integer cell index of ``sums``' first column and row (the cell
            ``[ix0 * cell_m, (ix0 + 1) * cell_m)`` in x). sums: (6, ny, nx) the :data:`LAYERS`.
        seconds: seconds of study summed (for the per-hour rates). studies: how many studies were added.
    """

    cell_m: float
    ix0: int
    iy0: int
    sums: FloatArray
    seconds: float
    studies: int = 1

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.sums.shape[1]), int(self.sums.shape[2])

    @classmethod
    def empty(cls, cell_m: float = 1.0) -> ActivitySummary:
        return cls(cell_m, 0, 0, np.zeros((len(LAYERS), 0, 0)), 0.0, 0)

    def centres(self) -> tuple[FloatArray, FloatArray]:
        """``(x (nx,), y (ny,))`` plan metres of the cell centres."""
        ny, nx = self.shape
        xs = np.asarray((self.ix0 + np.arange(nx) + 0.5) * self.cell_m, np.float64)
        return xs, np.asarray((self.iy0 + np.arange(ny) + 0.5) * self.cell_m, np.float64)

    def __add__(self, other: ActivitySummary) -> ActivitySummary:
        return combine([self, other])

    def fields(self, config: ActivityConfig | None = None) -> dict[str, FloatArray]:
        """The maps, each (ny, nx): ``occupancy_per_h`` and ``dwell_per_h`` (person-seconds per cell per hour
        of study), ``speed`` (m/s), ``direction_deg`` (plan degrees, 0 = east, counter-clockwise) and
        ``coherence`` (0–1); NaN speed and direction where the cell has under ``min_weight`` of motion."""
        cfg = config or ActivityConfig()
        occ, dwell, moving, c, s, v = self.sums
        hours = self.seconds / 3600.0 if self.seconds > 0 else 1.0
        ok = moving >= cfg.min_weight
        with np.errstate(invalid="ignore", divide="ignore"):
            speed = np.where(ok, v / moving, np.nan)
            coherence = np.where(ok, np.hypot(c, s) / moving, np.nan)
        direction = np.where(ok, np.degrees(np.arctan2(s, c)) % 360.0, np.nan)
        return {
            "occupancy_per_h": occ / hours,
            "dwell_per_h": dwell / hours,
            "speed": speed,
            "direction_deg": direction,
            "coherence": coherence,
        }

    def to_npz(self) -> dict[str, npt.NDArray[np.generic]]:
        """The arrays of the results file (``np.savez``)."""
        meta = np.array([VERSION, self.cell_m, self.ix0, self.iy0, self.seconds, self.studies], np.float64)
        return {"meta": meta, "sums": self.sums.astype(np.float32)}

    def save(self, target: str | os.PathLike[str] | IO[bytes]) -> None:
        """Write the results file (``.npz``: :meth:`to_npz`'s arrays)."""
        arrays = self.to_npz()
        np.savez(target, meta=arrays["meta"], sums=arrays["sums"])

    @classmethod
    def from_npz(cls, arrays: dict[str, npt.NDArray[np.generic]] | np.lib.npyio.NpzFile) -> ActivitySummary:
        """Read back :meth:`to_npz`; raises ``ValueError`` for another version or a malformed file."""
        meta = np.asarray(arrays["meta"], np.float64)
        sums = np.asarray(arrays["sums"], np.float64)
        if meta.shape != (6,) or int(meta[0]) != VERSION or sums.ndim != 3 or sums.shape[0] != len(LAYERS):
            raise ValueError("not an activity summary of this version")
        return cls(float(meta[1]), int(meta[2]), int(meta[3]), sums, float(meta[4]), int(meta[5]))


def summarise(
    x: FloatArray,
    y: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    dt: float,
    seconds: float,
    config: ActivityConfig | None = None,
) -> ActivitySummary:
    """The sums of one study's pedestrian steps.

    Args:
        x, y: (N,) plan metres of every pedestrian time step. vx, vy: (N,) m/s.
        dt: seconds each step stands for (the trajectories' time step).
        seconds: the study's length (s), for the per-hour maps.
    """
    cfg = config or ActivityConfig()
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(vx) & np.isfinite(vy)
    x, y, vx, vy = x[ok], y[ok], vx[ok], vy[ok]
    if not x.size:
        return ActivitySummary(cfg.cell_m, 0, 0, np.zeros((len(LAYERS), 0, 0)), float(seconds))
    pad = int(np.ceil(3 * cfg.bandwidth_m / cfg.cell_m))
    ix, iy = np.floor(x / cfg.cell_m).astype(np.int64), np.floor(y / cfg.cell_m).astype(np.int64)
    ix0, iy0 = int(ix.min()) - pad, int(iy.min()) - pad
    nx, ny = int(ix.max()) - ix0 + pad + 1, int(iy.max()) - iy0 + pad + 1
    flat = (iy - iy0) * nx + (ix - ix0)
    speed = np.hypot(vx, vy)
    moving = speed >= cfg.dwell_mps
    with np.errstate(invalid="ignore", divide="ignore"):
        cos, sin = np.where(moving, vx / speed, 0.0), np.where(moving, vy / speed, 0.0)
    weights = (np.ones_like(x), ~moving, moving, cos, sin, np.where(moving, speed, 0.0))
    sigma = cfg.bandwidth_m / cfg.cell_m
    sums = np.empty((len(LAYERS), ny, nx))
    for k, w in enumerate(weights):
        grid = np.bincount(flat, np.asarray(w, np.float64) * dt, minlength=nx * ny).reshape(ny, nx)
        sums[k] = gaussian_filter(grid, sigma, mode="constant", truncate=3.0) if sigma > 0 else grid
    return ActivitySummary(cfg.cell_m, ix0, iy0, sums, float(seconds))


def combine(parts: list[ActivitySummary]) -> ActivitySummary:
    """The sum of summaries on one grid (a site's map over its studies); raises ``ValueError`` when the cells differ."""
    parts = [p for p in parts if p.studies or p.sums.size]
    if not parts:
        return ActivitySummary.empty()
    cell = parts[0].cell_m
    if any(abs(p.cell_m - cell) > 1e-9 for p in parts):
        raise ValueError("activity summaries on different grids cannot be added")
    filled = [p for p in parts if p.sums.size]
    seconds, studies = sum(p.seconds for p in parts), sum(p.studies for p in parts)
    if not filled:
        return ActivitySummary(cell, 0, 0, np.zeros((len(LAYERS), 0, 0)), seconds, studies)
    ix0, iy0 = min(p.ix0 for p in filled), min(p.iy0 for p in filled)
    ix1 = max(p.ix0 + p.shape[1] for p in filled)
    iy1 = max(p.iy0 + p.shape[0] for p in filled)
    sums = np.zeros((len(LAYERS), iy1 - iy0, ix1 - ix0))
    for p in filled:
        ny, nx = p.shape
        sums[:, p.iy0 - iy0 : p.iy0 - iy0 + ny, p.ix0 - ix0 : p.ix0 - ix0 + nx] += p.sums
    return ActivitySummary(cell, ix0, iy0, sums, seconds, studies)


def arrows(summary: ActivitySummary, every: int = 3, config: ActivityConfig | None = None) -> FloatArray:
    """(M, 5) ``x, y, dx, dy, speed`` of direction arrows on every ``every``-th cell that has a direction;
    ``dx, dy`` is the mean direction scaled by its coherence (metres, at most ``every × cell_m``)."""
    f = summary.fields(config)
    xs, ys = summary.centres()
    gx, gy = np.meshgrid(xs, ys)
    sel = np.zeros(f["speed"].shape, bool)
    sel[::every, ::every] = True
    sel &= np.isfinite(f["direction_deg"])
    rad = np.radians(f["direction_deg"][sel])
    length = f["coherence"][sel] * every * summary.cell_m * 0.9
    return np.column_stack([gx[sel], gy[sel], length * np.cos(rad), length * np.sin(rad), f["speed"][sel]])
