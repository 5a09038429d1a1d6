"""Calibrate a camera's intrinsics from checkerboard photos (no database needed)."""

from __future__ import annotations

import glob
import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from django.core.management.base import BaseCommand, CommandError, CommandParser

from core.geometry.camera import GeometryError
from core.geometry.intrinsics import calibrate_from_images


def parse_board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().replace("×", "x").split("x"))
    except ValueError as exc:
        raise CommandError(f"--board {text!r}: give inner corners as COLSxROWS, e.g. 9x6.") from exc
    return cols, rows


class Command(BaseCommand):
    help = (
        "Calibrate from checkerboard photos; prints {fx, fy, cx, cy, dist, rms} as JSON and writes a "
        "camera file ({model, K, dist, image_size}) that the workbench and site files import."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--images", required=True, help='Glob of photos, e.g. "board/*.jpg" (quote it).')
        parser.add_argument("--board", default="9x6", help="Inner corners COLSxROWS (default 9x6).")
        parser.add_argument("--square", type=float, default=0.025, help="Square size in metres (default 0.025).")
        parser.add_argument("--fisheye", action="store_true", help="Fit OpenCV's fisheye model.")
        parser.add_argument("--out", type=Path, help="Write the camera file here.")

    def handle(self, *args: Any, **options: Any) -> None:
        paths = sorted(glob.glob(options["images"]))
        if not paths:
            raise CommandError(f"No files match {options['images']!r}.")
        images = []
        for path in paths:
            image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
            if image is None:
                raise CommandError(f"{path} is not an image this system can read.")
            images.append(image)
        board = parse_board(options["board"])
        try:
            report = calibrate_from_images(
                images, board, options["square"], "fisheye" if options["fisheye"] else "pinhole"
            )
        except GeometryError as exc:
            raise CommandError(exc.message) from exc
        K = np.asarray(report.camera.K)
        result = {
            "fx": K[0, 0],
            "fy": K[1, 1],
            "cx": K[0, 2],
            "cy": K[1, 2],
            "dist": [float(v) for v in report.camera.dist],
            "rms": report.rms_px,
            "image_size": list(report.camera.image_size),
            "used": [Path(paths[i]).name for i in report.used_views],
            "dropped": [{"file": Path(paths[v.index]).name, "reason": v.reason} for v in report.dropped_views],
        }
        self.stdout.write(json.dumps(result, indent=2, default=float))
        if options["out"]:
            camera_file = {
                "model": report.camera.kind,
                "K": K.tolist(),
                "dist": result["dist"],
                "image_size": result["image_size"],
            }
            options["out"].write_text(json.dumps(camera_file, indent=2))
