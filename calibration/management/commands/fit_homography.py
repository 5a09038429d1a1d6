"""Fit (or re-check) one camera's plan mapping from the point pairs in a site file.

Prints JSON: the whole-image homography and each pair's error (``H``, ``rms_m``, ``pairs``), the
camera pose fitted from the same pairs when the file has intrinsics (``pose``), which of the two
is used and why (``ground_model``, ``ground_model_reason``), and one entry per homography region
(``regions``: its pairs, homography and errors, or why it has none).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from django.core.management.base import BaseCommand, CommandError, CommandParser

from calibration.site_file import CameraSpec, SiteFileError, parse_site_file
from core.geometry.camera import CameraModel, GeometryError
from core.geometry.homography import HomographyFit
from core.geometry.pose import PoseFit, fit_ground_model
from core.geometry.regions import fit_regions
from core.problems import Problem


def _unfitted(camera: Any) -> Any:
    """A camera entry with its homographies removed, so that they are fitted again."""
    if not isinstance(camera, dict):
        return camera
    regions = camera.get("regions")
    if isinstance(regions, list):
        regions = [{**r, "H": None} if isinstance(r, dict) else r for r in regions]
    rest = {k: v for k, v in camera.items() if k != "ground_model"}
    return {**rest, "H": None, **({"regions": regions} if regions is not None else {})}


class Command(BaseCommand):
    help = "Print the homography (and camera pose, and region homographies) fitted from a camera's point pairs."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--site", type=Path, required=True, help="Site file (JSON).")
        parser.add_argument("--camera", required=True, help="Camera name in the site file.")
        parser.add_argument("--threshold", type=float, default=0.5, help="RANSAC threshold in metres.")

    def handle(self, *args: Any, **options: Any) -> None:
        try:
            data = json.loads(options["site"].read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CommandError(f"Cannot read {options['site']}: {exc}") from exc
        if not isinstance(data, dict):
            raise CommandError(f'{options["site"]} must hold one JSON object with "cameras".')
        cameras = data.get("cameras")
        data = {**data, "cameras": [_unfitted(c) for c in cameras] if isinstance(cameras, list) else cameras}
        try:
            spec = parse_site_file(data)
        except SiteFileError as exc:
            raise CommandError(exc.message) from exc
        camera = next((c for c in spec.cameras if c.name == options["camera"]), None)
        if camera is None:
            names = ", ".join(c.name for c in spec.cameras) or "none"
            raise CommandError(f"No camera {options['camera']!r} in {options['site']} (it has: {names}).")
        model = _lens(camera)
        image = [p.image for p in camera.point_pairs]
        plan = [p.plan for p in camera.point_pairs]
        if len(image) < 4:
            raise CommandError(f"Camera {camera.name!r} has {len(image)} point pair(s); at least 4 are needed.")
        whole = fit_ground_model(image, plan, model, ransac_threshold_m=options["threshold"])
        fit = whole.homography
        if isinstance(fit, Problem):
            raise CommandError(fit.message)
        report: dict[str, Any] = {
            "camera": camera.name,
            "H": np.asarray(fit.H).tolist(),
            "rms_m": fit.rms_m,
            "pairs": [
                {"image": list(p.image), "plan": list(p.plan), "error_m": float(e), "inlier": bool(i)}
                for p, e, i in zip(camera.point_pairs, fit.residuals_m, fit.inlier_mask, strict=True)
            ],
            "warnings": list(fit.warnings),
            "pose": _pose_report(whole.pose),
            "ground_model": whole.model,
            "ground_model_reason": whole.reason,
            "regions": [
                {
                    "name": part.name,
                    "pairs": list(part.members),
                    "H": part.fit.H.tolist() if isinstance(part.fit, HomographyFit) else None,
                    "rms_m": part.fit.rms_m if isinstance(part.fit, HomographyFit) else None,
                    "errors_m": [float(e) for e in part.fit.residuals_m]
                    if isinstance(part.fit, HomographyFit)
                    else None,
                    "message": part.fit.message if isinstance(part.fit, Problem) else "",
                }
                for part in fit_regions(
                    np.asarray(image),
                    np.asarray(plan),
                    model,
                    [(r.name, r.polygon) for r in camera.regions],
                    options["threshold"],
                )
            ],
        }
        self.stdout.write(json.dumps(report, indent=2))


def _lens(camera: CameraSpec) -> CameraModel | None:
    """The camera's lens model, or None without intrinsics (an ideal camera)."""
    if camera.K is None or not camera.image_size:
        return None
    try:
        return CameraModel.create(camera.model, camera.K, camera.dist, camera.image_size)
    except GeometryError:
        return None


def _pose_report(pose: PoseFit | Problem | None) -> dict[str, Any] | None:
    if pose is None:
        return None
    if isinstance(pose, Problem):
        return {"message": pose.message}
    return {
        "R": pose.R.tolist(),
        "t": pose.t.tolist(),
        "centre_m": pose.centre_m.tolist(),
        "H": pose.H.tolist(),
        "rms_m": pose.rms_m,
        "rms_px": pose.rms_px,
        "errors_m": [float(e) for e in pose.residuals_m],
        "reprojection_px": [float(e) for e in pose.reprojection_px],
    }
