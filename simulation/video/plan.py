"""A plan image of the layout of :mod:`simulation.layout`: the texture the cameras film.

Asphalt roads with lane lines, centre lines, stop lines and zebra crosswalks, concrete sidewalks
with kerbs, grass beyond. Painted procedurally from the layout's constants (no external image),
deterministically from a seed. Colours are BGR uint8.

Plan image pixels ↔ plan metres follow design.md's ``pixel_to_plan`` (a 3×3 matrix taking pixel
(col, row, 1) to metres (x, y, 1)); here ``x = -extent + col * m_per_px``, ``y = extent - row * m_per_px``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from ..layout import CROSSWALK, LANE_W, ROAD_HALF, SIDEWALK, STOP_LINE

FloatArray = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]

ASPHALT = (72, 74, 76)
CONCRETE = (150, 156, 160)
KERB = (178, 182, 185)
GRASS = (52, 110, 78)
PAINT = (218, 222, 224)
LINE_W = 0.15


@dataclass(frozen=True, eq=False)
class PlanImage:
    """A painted plan: ``image`` (N, N, 3) BGR uint8 and its ``pixel_to_plan`` (3, 3) matrix."""

    image: U8
    pixel_to_plan: FloatArray

    def plan_to_pixel(self, xy: npt.ArrayLike) -> FloatArray:
        """Plan metres (..., 2) -> plan-image pixels (..., 2) (col, row)."""
        p = np.asarray(xy, np.float64)
        inv = np.linalg.inv(self.pixel_to_plan)
        h = p @ inv[:2, :2].T + inv[:2, 2]
        out: FloatArray = h
        return out

    def crop(self, extent_m: float) -> PlanImage:
        """The central square of ``2 * extent_m`` metres a side, with its own ``pixel_to_plan``."""
        s = float(self.pixel_to_plan[0, 0])
        c0, r0 = self.plan_to_pixel([-extent_m, extent_m]).round().astype(int)
        n = round(2 * extent_m / s)
        m = np.array([[s, 0.0, -extent_m], [0.0, -s, extent_m], [0.0, 0.0, 1.0]])
        return PlanImage(np.ascontiguousarray(self.image[r0 : r0 + n, c0 : c0 + n]), m)


def _noise(rng: np.random.Generator, n: int, scale_px: float, amplitude: float) -> FloatArray:
    """(n, n) smooth noise: white noise blurred by ``scale_px``, normalised to std ``amplitude``."""
    small = max(int(n / max(scale_px, 1.0)), 4)
    base = rng.normal(size=(small, small)).astype(np.float32)
    up = cv2.resize(base, (n, n), interpolation=cv2.INTER_CUBIC)
    out: FloatArray = np.asarray(up * np.float32(amplitude / max(float(up.std()), 1e-6)))
    return out


def _leg_paint(u: FloatArray, v: FloatArray) -> npt.NDArray[np.bool_]:
    """Markings of the west leg in its own coordinates (u east, v north; the leg is u < 0).

    Eastbound lanes are v in (-7, 0), westbound v in (0, 7).
    """
    on_arm = u < -ROAD_HALF
    before_stop = u < -STOP_LINE
    half = LINE_W / 2
    centre = on_arm & (np.abs(v) < 0.12) & before_stop
    dash = np.mod(-u, 9.0) < 3.0
    lanes = on_arm & before_stop & (np.abs(np.abs(v) - LANE_W) < half) & (dash | (u > -STOP_LINE - 20.0))
    stop = (u > -STOP_LINE - 0.4) & (u < -STOP_LINE) & (v < 0) & (v > -ROAD_HALF)
    zebra_band = (u > -CROSSWALK[1]) & (u < -CROSSWALK[0]) & (np.abs(v) < ROAD_HALF - 0.3)
    zebra = zebra_band & (np.mod(v + ROAD_HALF, 1.0) < 0.5)
    out: npt.NDArray[np.bool_] = centre | lanes | stop | zebra
    return out


def paint_plan(extent_m: float = 60.0, m_per_px: float = 0.05, seed: int = 3) -> PlanImage:
    """Paint the intersection over ``[-extent_m, extent_m]²`` at ``m_per_px`` metres per pixel."""
    rng = np.random.default_rng(seed)
    n = round(2 * extent_m / m_per_px)
    coords = (-extent_m + np.arange(n) * m_per_px).astype(np.float32)  # pixel index c is x = -extent + c * m_per_px
    x, y = np.meshgrid(coords, -coords)
    ax, ay = np.abs(x), np.abs(y)
    road = (ay < ROAD_HALF) | (ax < ROAD_HALF)
    kerb_band = ((ay >= ROAD_HALF) & (ay < SIDEWALK[0]) & (ax >= ROAD_HALF)) | (
        (ax >= ROAD_HALF) & (ax < SIDEWALK[0]) & (ay >= ROAD_HALF)
    )
    walk = ~road & (((ay < SIDEWALK[1]) & (ax >= ROAD_HALF)) | ((ax < SIDEWALK[1]) & (ay >= ROAD_HALF)))
    img = np.empty((n, n, 3), np.float32)
    img[:] = GRASS
    img[walk] = CONCRETE
    img[kerb_band & ~road] = KERB
    img[road] = ASPHALT
    paint = np.zeros((n, n), bool)
    for leg in range(4):
        # Coordinates in which this leg is the west leg: rotate the plan by -leg * 90 degrees.
        c, s = np.round(np.cos(-leg * np.pi / 2)), np.round(np.sin(-leg * np.pi / 2))
        u, v = c * x - s * y, s * x + c * y
        paint |= _leg_paint(u, v)
    img[paint] = PAINT
    # Paving joints on the sidewalks every 1.5 m.
    joints = walk & ~(kerb_band) & ((np.mod(x, 1.5) < 0.03) | (np.mod(y, 1.5) < 0.03))
    img[joints] *= 0.82
    # Texture: fine grain everywhere, blotches on asphalt and grass, wear on the paint.
    grain = rng.standard_normal((n, n), dtype=np.float32) * 5.0
    blotch = _noise(rng, n, 1.5 / m_per_px, 7.0)
    img += (grain + blotch)[..., None]
    wear = _noise(rng, n, 0.4 / m_per_px, 1.0)
    img[paint] -= (np.clip(wear[paint], 0.0, None) * 30.0)[:, None]
    grass = ~road & ~walk & ~kerb_band
    img[grass] += (_noise(rng, n, 4.0 / m_per_px, 9.0)[grass])[:, None] * np.array([0.6, 1.0, 0.7])
    image = np.clip(img, 0, 255).astype(np.uint8)
    m = np.array([[m_per_px, 0.0, -extent_m], [0.0, -m_per_px, extent_m], [0.0, 0.0, 1.0]])
    return PlanImage(image, m)
