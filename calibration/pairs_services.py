"""Point pairs and homography regions of one camera: save them, fit them, say how good each fit is.

Every change refits everything that depends on the pairs: the whole-image model (the homography,
or the camera pose when the intrinsics are known and it fits as well: ``Camera.ground_model``) and
the homography of every region (a pair belongs to each region whose polygon contains its image
point). Input that cannot be used at all (a pair outside the frame, a region without a name or
reaching outside the frame, numbers that are not numbers) raises ``ValidationError`` and nothing
is saved; a set that cannot be fitted yet (fewer than 4 pairs, collinear...) is saved and the
outcome says why there is no fit.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from django.core.exceptions import ValidationError
from django.db import transaction

from calibration import limits
from calibration.input_errors import as_validation_error
from calibration.models import Camera
from calibration.services import camera_image_size, camera_model_of
from core.geometry.camera import GeometryError
from core.geometry.homography import HomographyFit, RegionHomography, assign_regions
from core.geometry.pose import GroundModelFit, PoseFit, fit_ground_model
from core.geometry.regions import MAX_REGION_NAME, RegionFit, check_region, fit_regions
from core.problems import Problem

#: A homography has 8 unknowns: 4 pairs fix it exactly, with nothing left over to check it.
HOMOGRAPHY_MIN_PAIRS = 4


def _num(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


@dataclass(frozen=True)
class PairsOutcome:
    """The saved pairs and regions and what the fits say about each (errors in plan metres).

    ``errors_m``, ``inliers``, ``rms_m`` are those of the whole-image model in use (``model``);
    ``region_of`` names the region whose homography maps each pair (None: the whole-image model)
    and ``region_errors_m`` is the pair's error under that region's fit.
    """

    pairs: list[dict[str, list[float]]]
    errors_m: list[float | None]
    inliers: list[bool]
    rms_m: float | None
    message: str  # why there is no whole-image fit, or "" when there is one
    warnings: list[str] = field(default_factory=list)
    model: str = "homography"
    model_reason: str = ""
    homography_rms_m: float | None = None
    pose: dict[str, Any] | None = None  # {"rms_m", "rms_px", "height_m", "errors_m"} or {"message"}
    regions: list[dict[str, Any]] = field(default_factory=list)
    region_of: list[str | None] = field(default_factory=list)
    region_errors_m: list[float | None] = field(default_factory=list)

    @property
    def exact(self) -> bool:
        """True when the model in use was fitted on exactly as many pairs as it has unknowns (a homography
        on 4 inliers): it then passes through every pair, so its RMS error of 0 checks nothing."""
        return self.rms_m is not None and self.model == "homography" and sum(self.inliers) <= HOMOGRAPHY_MIN_PAIRS

    def as_dict(self) -> dict[str, Any]:
        return {
            "pairs": self.pairs,
            "errors_m": self.errors_m,
            "inliers": self.inliers,
            "rms_m": self.rms_m,
            "message": self.message,
            "warnings": self.warnings,
            "fitted": self.rms_m is not None,
            "exact": self.exact,
            "model": self.model,
            "model_reason": self.model_reason,
            "homography_rms_m": self.homography_rms_m,
            "pose": self.pose,
            "regions": self.regions,
            "region_of": self.region_of,
            "region_errors_m": self.region_errors_m,
        }


def _clean_pairs(camera: Camera, pairs: Any) -> list[dict[str, list[float]]]:
    """The pairs as ``{"image": [u, v], "plan": [x, y]}`` of finite numbers, image points inside the frame;
    a ``ValidationError`` naming the pair for anything else, or for more than :data:`~calibration.limits.MAX_PAIRS`."""
    size = camera_image_size(camera)
    cleaned = []
    with as_validation_error():
        items = limits.items_of(pairs, "pairs", at_most=limits.MAX_PAIRS, what="point pairs")
    for index, pair in enumerate(items):
        if not isinstance(pair, dict) or "image" not in pair or "plan" not in pair:
            raise ValidationError(f"Pair {index + 1} needs an image point and a plan point.")
        with as_validation_error():
            u, v = limits.point(pair["image"], f"Pair {index + 1} image")
            x, y = limits.point(pair["plan"], f"Pair {index + 1} plan")
        if size is not None and not (0 <= u <= size[0] and 0 <= v <= size[1]):
            raise ValidationError(
                f"Pair {index + 1}: the image point ({u:.0f}, {v:.0f}) is outside the camera's "
                f"{size[0]}×{size[1]} frame; click inside the frame."
            )
        cleaned.append({"image": [u, v], "plan": [x, y]})
    return cleaned


def _clean_regions(camera: Camera, regions: Any) -> list[dict[str, Any]]:
    size = camera_image_size(camera)
    cleaned: list[dict[str, Any]] = []
    with as_validation_error():
        items = limits.items_of(regions, "regions", at_most=limits.MAX_REGIONS, what="regions {name, polygon}")
    for index, region in enumerate(items):
        if not isinstance(region, dict):
            raise ValidationError(f"Region {index + 1} needs a name and a polygon.")
        with as_validation_error():
            name = limits.name(region.get("name") or "", f"Region {index + 1}'s name", at_most=MAX_REGION_NAME)
            polygon = np.asarray(limits.points(region.get("polygon"), f"Region {index + 1} polygon"), dtype=np.float64)
        if polygon.ndim != 2 or polygon.shape[-1] != 2:
            raise ValidationError(f"Region {index + 1}: the polygon must be [u, v] points.")
        try:
            check_region(name or "", polygon, size)
        except GeometryError as exc:
            raise ValidationError(exc.message) from exc
        if any(r["name"] == name for r in cleaned):
            raise ValidationError(f"Two regions are called {name!r}; give each its own name.")
        cleaned.append({"name": name, "polygon": polygon.tolist(), "H": None})
    return cleaned


def _too_few(n: int) -> Problem:
    return Problem(
        "too_few_points",
        f"{n} pair(s) so far: add {4 - n} more (4 at least, 8 or more spread over the area you analyse is better).",
    )


def _evaluate(
    camera: Camera, pairs: list[dict[str, list[float]]], regions: list[dict[str, Any]]
) -> tuple[GroundModelFit | Problem, list[RegionFit]]:
    model = camera_model_of(camera)
    image = [p["image"] for p in pairs]
    plan = [p["plan"] for p in pairs]
    whole = fit_ground_model(image, plan, model) if len(pairs) >= 4 else _too_few(len(pairs))
    parts = fit_regions(
        np.asarray(image).reshape(-1, 2),
        np.asarray(plan).reshape(-1, 2),
        model,
        [(r["name"], r["polygon"]) for r in regions],
    )
    return whole, parts


def _outcome(
    pairs: list[dict[str, list[float]]], whole: GroundModelFit | Problem, parts: list[RegionFit]
) -> PairsOutcome:
    n = len(pairs)
    regions, used = [], []
    for part in parts:
        fitted = isinstance(part.fit, HomographyFit)
        regions.append(
            {
                "name": part.name,
                "polygon": part.polygon_px.tolist(),
                "members": list(part.members),
                "fitted": fitted,
                "rms_m": part.fit.rms_m if isinstance(part.fit, HomographyFit) else None,
                "message": part.fit.message if isinstance(part.fit, Problem) else "",
                "warnings": list(part.fit.warnings) if isinstance(part.fit, HomographyFit) else [],
            }
        )
        if isinstance(part.fit, HomographyFit):
            with contextlib.suppress(GeometryError):  # a region that cannot be built maps no pair
                used.append((part, RegionHomography.create(part.name, part.polygon_px, part.fit.H)))
    index = assign_regions([r for _, r in used], np.asarray([p["image"] for p in pairs]).reshape(-1, 2))
    region_of = [used[k][0].name if k >= 0 else None for k in index]
    region_errors: list[float | None] = [
        _num(used[k][0].residuals_m[i]) if k >= 0 else None for i, k in enumerate(index)
    ]
    common = {"regions": regions, "region_of": region_of, "region_errors_m": region_errors}
    if isinstance(whole, Problem) or not isinstance(whole.homography, HomographyFit):
        message = whole.message if isinstance(whole, Problem) else whole.reason
        return PairsOutcome(pairs, [None] * n, [True] * n, None, message, **common)  # type: ignore[arg-type]
    hfit = whole.homography
    pose: dict[str, Any] | None = None
    if isinstance(whole.pose, PoseFit):
        pose = {
            "rms_m": whole.pose.rms_m,
            "rms_px": whole.pose.rms_px,
            "height_m": float(whole.pose.centre_m[2]),
            "errors_m": [_num(e) for e in whole.pose.residuals_m],
        }
    elif isinstance(whole.pose, Problem):
        pose = {"message": whole.pose.message}
    chosen = whole.pose if whole.model == "pose" and isinstance(whole.pose, PoseFit) else hfit
    return PairsOutcome(
        pairs,
        [_num(e) for e in chosen.residuals_m],
        [bool(i) for i in chosen.inlier_mask],
        chosen.rms_m,
        "",
        list(chosen.warnings),
        model=whole.model,
        model_reason=whole.reason,
        homography_rms_m=hfit.rms_m,
        pose=pose,
        **common,  # type: ignore[arg-type]
    )


def _save(camera: Camera, pairs: list[dict[str, list[float]]], regions: list[dict[str, Any]]) -> PairsOutcome:
    whole, parts = _evaluate(camera, pairs, regions)
    camera.point_pairs = pairs
    H = whole.H if isinstance(whole, GroundModelFit) else None
    camera.H = H.tolist() if H is not None else None
    camera.homography_rms_m = whole.rms_m if isinstance(whole, GroundModelFit) else None
    camera.ground_model = whole.model if isinstance(whole, GroundModelFit) and H is not None else "homography"
    camera.regions = [
        {
            "name": r["name"],
            "polygon": r["polygon"],
            "H": part.fit.H.tolist() if isinstance(part.fit, HomographyFit) else None,
        }
        for r, part in zip(regions, parts, strict=True)
    ]
    camera.save(update_fields=["point_pairs", "H", "homography_rms_m", "ground_model", "regions"])
    return _outcome(pairs, whole, parts)


@transaction.atomic
def camera_pairs_update(*, camera: Camera, pairs: Any, regions: Any = None) -> PairsOutcome:
    """Save the camera's point pairs (and, when given, its regions) and refit everything.

    ``regions`` is a list of ``{"name", "polygon": [[u, v], ...]}`` in lookup order, or None to
    keep the saved ones. Unusable pairs or regions are refused (``ValidationError``) and nothing is
    saved; a whole-image model or a region without a fit is cleared and the outcome says why.
    """
    cleaned = _clean_pairs(camera, pairs)
    kept = (
        _clean_regions(camera, regions)
        if regions is not None
        else [{"name": r["name"], "polygon": r["polygon"], "H": None} for r in camera.regions]
    )
    return _save(camera, cleaned, kept)


def camera_regions_set(*, camera: Camera, regions: Any) -> PairsOutcome:
    """Replace the camera's homography regions (keeping its pairs) and refit."""
    return camera_pairs_update(camera=camera, pairs=camera.point_pairs, regions=regions)


def camera_pairs_state(*, camera: Camera) -> PairsOutcome:
    """The fits of the saved pairs and regions, without changing anything."""
    whole, parts = _evaluate(camera, camera.point_pairs, camera.regions)
    return _outcome(camera.point_pairs, whole, parts)
