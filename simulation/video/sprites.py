"""Sprites of real road users (BGRA cut-outs, see :mod:`.extract`) and how they are placed.

A sprite is mapped into the frame by an affine warp fixed by where three of its points go: for a
person, the foot point (bottom centre) to the projection of the ground point between the feet,
the head top to the projection of the same point at the stature, and the width scaled like the
height (so people lean along the image's vertical, as in a fisheye); for a vehicle, the sprite's
rectangle to the rectangle — aligned with the image's vertical at the vehicle — that holds the
projection of its 3-D box. Compositing is "over" with the sprite's alpha.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]

#: Where the committed sprites live (``tools/extract_sprites.py`` writes them).
SPRITE_DIR = Path(__file__).resolve().parents[2] / "demo" / "assets" / "sprites"


@dataclass(frozen=True, eq=False)
class Person:
    """One individual's walking cycle: ``frames`` BGRA (h, w, 4); ``facing`` +1 = walks to +x."""

    frames: tuple[U8, ...]
    facing: int


@dataclass(frozen=True, eq=False)
class Vehicle:
    """A vehicle photo: ``image`` BGRA (h, w, 4); ``view`` front, rear or side; for a side view
    ``facing`` is +1 when the vehicle's front is at the sprite's +x end."""

    image: U8
    view: str
    facing: int


@dataclass(frozen=True, eq=False)
class SpriteBank:
    """All sprites of the demo scene."""

    people: tuple[Person, ...]
    vehicles: tuple[Vehicle, ...]

    def vehicle_for(self, view: str, key: int) -> Vehicle:
        """A sprite of ``view`` (the first of another view if none), chosen by ``key``."""
        same = [v for v in self.vehicles if v.view == view] or list(self.vehicles)
        return same[key % len(same)]


def load_bank(directory: Path = SPRITE_DIR) -> SpriteBank:
    """Read ``sprites.json`` and its PNGs (raises FileNotFoundError naming the missing file)."""
    manifest = json.loads((directory / "sprites.json").read_text())

    def read(name: str) -> U8:
        image = cv2.imread(str(directory / name), cv2.IMREAD_UNCHANGED)
        if image is None or image.ndim != 3 or image.shape[2] != 4:
            raise FileNotFoundError(f"{directory / name}: missing or not a BGRA PNG; run tools/extract_sprites.py")
        out: U8 = np.asarray(image, np.uint8)
        return out

    people = tuple(Person(tuple(read(f) for f in p["frames"]), int(p["facing"])) for p in manifest["people"])
    vehicles = tuple(Vehicle(read(v["file"]), str(v["view"]), int(v["facing"])) for v in manifest["vehicles"])
    return SpriteBank(people, vehicles)


def affine_from_points(src: FloatArray, dst: FloatArray) -> FloatArray:
    """(2, 3) affine taking the three points ``src`` (3, 2) to ``dst`` (3, 2)."""
    out: FloatArray = cv2.getAffineTransform(src.astype(np.float32), dst.astype(np.float32)).astype(np.float64)
    return out


def composite(frame: U8, sprite: U8, affine: FloatArray, gain: float = 1.0) -> tuple[int, int, int, int] | None:
    """Warp the BGRA ``sprite`` by ``affine`` (2, 3) (sprite px -> frame px) and blend it over the
    BGR ``frame`` (H, W, 3) in place; colours are multiplied by ``gain``.

    Returns the touched frame rectangle (x1, y1, x2, y2), or None when it falls outside.
    """
    h, w = frame.shape[:2]
    sh, sw = sprite.shape[:2]
    corners = np.array([[0, 0, 1], [sw, 0, 1], [0, sh, 1], [sw, sh, 1]], np.float64) @ affine.T
    x1, y1 = np.floor(corners.min(axis=0)).astype(int) - 1
    x2, y2 = np.ceil(corners.max(axis=0)).astype(int) + 1
    x1, y1, x2, y2 = max(x1, 0), max(y1, 0), min(x2, w), min(y2, h)
    if x2 <= x1 or y2 <= y1:
        return None
    shifted = affine.copy()
    shifted[:, 2] -= (x1, y1)
    patch = cv2.warpAffine(
        sprite,
        shifted,
        (x2 - x1, y2 - y1),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(0, 0, 0, 0),
    )
    alpha = patch[..., 3:4].astype(np.float32) / 255.0
    roi = frame[y1:y2, x1:x2].astype(np.float32)
    blended = roi * (1.0 - alpha) + np.clip(patch[..., :3].astype(np.float32) * gain, 0, 255) * alpha
    frame[y1:y2, x1:x2] = np.clip(blended, 0, 255).astype(np.uint8)
    return x1, y1, x2, y2


def person_affine(sprite: U8, foot_px: FloatArray, head_px: FloatArray, mirror: bool) -> FloatArray:
    """Affine (2, 3) putting the sprite's bottom centre on ``foot_px`` (2,) and its top centre on
    ``head_px`` (2,), the width scaled as the height; ``mirror`` flips it left-right."""
    sh, sw = sprite.shape[:2]
    up = head_px - foot_px
    scale = float(np.linalg.norm(up)) / sh
    # Image "right" of the figure: the up vector turned a quarter (upright: (0, -1) -> (1, 0)).
    right = np.array([-up[1], up[0]]) / max(float(np.linalg.norm(up)), 1e-9) * scale * (-1 if mirror else 1)
    src = np.array([[sw / 2, sh], [sw / 2, 0.0], [sw / 2 + 1.0, sh]])
    dst = np.array([foot_px, head_px, foot_px + right])
    return affine_from_points(src, dst)


def vehicle_affine(
    sprite: U8, corners_px: FloatArray, base_px: FloatArray, top_px: FloatArray, mirror: bool
) -> FloatArray:
    """Affine (2, 3) putting the sprite's rectangle on the rectangle aligned with the image's
    vertical at the vehicle (``base_px`` -> ``top_px``, (2,) each) that holds ``corners_px`` (8, 2),
    the projected corners of its box; ``mirror`` flips it left-right."""
    sh, sw = sprite.shape[:2]
    up = top_px - base_px
    up = up / max(float(np.linalg.norm(up)), 1e-9)
    right = np.array([-up[1], up[0]])
    if right[0] < 0 or (right[0] == 0 and right[1] > 0):
        right = -right
    rel = corners_px - base_px
    a, b = rel @ right, rel @ up
    a0, a1, b0, b1 = a.min(), a.max(), b.min(), b.max()
    # b grows upwards; the rectangle's bottom edge is b0 (nearest the ground), its top b1.
    left, right_end = (a1, a0) if mirror else (a0, a1)
    dst = np.array(
        [base_px + left * right + b0 * up, base_px + right_end * right + b0 * up, base_px + left * right + b1 * up]
    )
    src = np.array([[0.0, sh], [sw, sh], [0.0, 0.0]])
    return affine_from_points(src, dst)
