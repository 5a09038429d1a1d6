"""How a site's plan is shown: turned by the site's ``plan_rotation_deg`` (north is not always up on an aerial
photo or a drawing), with a north arrow.

The turn only changes how the plan image is drawn: plan points stay in plan metres (x east, y north) and
clicks are read back through the same turn, so nothing stored depends on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from calibration.models import Site


@dataclass(frozen=True)
class PlanView:
    """``rotation_deg``: clockwise turn of the plan image on the page, in [0, 360); ``north_deg``: where north
    points on the page, clockwise from up (None while the plan has no scale: then north is not known);
    ``north_up_deg``: the rotation that puts north up (None likewise)."""

    rotation_deg: float
    north_deg: float | None
    north_up_deg: float | None

    def as_dict(self) -> dict[str, float | None]:
        return {"rotation_deg": self.rotation_deg, "north_deg": self.north_deg, "north_up_deg": self.north_up_deg}


def normalise_deg(value: float) -> float:
    """``value`` in [0, 360), rounded to 0.1° (the page cannot show finer), -0 as 0."""
    turned = round(value % 360.0, 1) % 360.0
    return turned + 0.0


def north_in_image_deg(pixel_to_plan: Any) -> float | None:
    """Where north (plan +y) points in the unturned plan image, degrees clockwise from the image's up; None
    for a transform that is missing or cannot be inverted."""
    if pixel_to_plan is None:
        return None
    matrix = np.asarray(pixel_to_plan, dtype=np.float64)
    if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)) or abs(np.linalg.det(matrix)) < 1e-15:
        return None
    inverse = np.linalg.inv(matrix)
    # The plan transform is a similarity, so the direction of north is the same everywhere on the plan.
    a, b = inverse @ [0.0, 0.0, 1.0], inverse @ [0.0, 1.0, 1.0]
    dx, dy = b[0] / b[2] - a[0] / a[2], b[1] / b[2] - a[1] / a[2]
    # Image y grows downwards: "up" is (0, -1), and turning it clockwise by θ gives (sin θ, -cos θ).
    return normalise_deg(math.degrees(math.atan2(dx, -dy)))


def plan_view(site: Site) -> PlanView:
    rotation = normalise_deg(site.plan_rotation_deg or 0.0)
    north = north_in_image_deg(site.plan_pixel_to_plan)
    if north is None:
        return PlanView(rotation, None, None)
    return PlanView(rotation, normalise_deg(north + rotation), normalise_deg(-north))
