"""Run perception on one clip and write its detections file (the same code as the worker).

With ``--site SITE.json`` the camera named by ``--camera`` is read from the site file and detected as the
analysis detects it: its regions of interest, and for a calibrated fisheye with ``PERCEPTION_FISHEYE_VIEWS`` on
its lens model and ground pose (the zoomed perspective views). Without ``--site``: the whole frame, or ``--roi``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from calibration.site_file import CameraSpec, SiteFileError, parse_site_file
from core.perception import PerceptionError, detect_clip, write_detections
from video_ingest.inputs import MAX_DRIFT_S_PER_H, MAX_OFFSET_S, BadInput, finite_float
from worker.stages.detect import lens_for_views, perception_config


def parse_roi(text: str) -> list[list[float]]:
    values = [float(v) for v in text.split(",") if v.strip()]
    if len(values) < 6 or len(values) % 2:
        raise CommandError(f"--roi {text!r}: give x,y pairs of at least 3 points, e.g. 0,400,1280,400,1280,720.")
    return [values[i : i + 2] for i in range(0, len(values), 2)]


class Command(BaseCommand):
    help = "Detect pedestrians (17 keypoints) and vehicles in a clip and write the detections file (JSON Lines)."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--video", type=Path, required=True)
        parser.add_argument("--camera", required=True, help="Camera name written into each record.")
        which = parser.add_mutually_exclusive_group()
        which.add_argument("--frames", help="Comma-separated frame numbers, e.g. 0,200,400.")
        which.add_argument("--stride", type=int, default=1, help="Every n-th frame (default 1).")
        parser.add_argument("--roi", action="append", default=[], help="Region of interest x,y,x,y,... (repeatable).")
        parser.add_argument("--offset", type=float, default=0.0, help="Clip start on the study clock, s.")
        parser.add_argument(
            "--drift", type=float, default=0.0,
            help="The clip's clock drift, s per hour of recording (may be negative; default 0): frame f is stamped "
            "OFFSET + f / fps * (1 + DRIFT / 3600).",
        )  # fmt: skip
        parser.add_argument(
            "--site", type=Path,
            help="A site file: detect --camera as the analysis does (its ROIs; a calibrated fisheye's lens and pose).",
        )  # fmt: skip
        parser.add_argument("--out", type=Path, required=True)

    def _site_camera(self, path: Path, name: str) -> CameraSpec:
        try:
            spec = parse_site_file(json.loads(path.read_text()))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise CommandError(f"Cannot read the site file {path}: {exc}") from exc
        except SiteFileError as exc:
            raise CommandError(exc.message) from exc
        camera = next((c for c in spec.cameras if c.name == name), None)
        if camera is None:
            names = ", ".join(c.name for c in spec.cameras) or "none"
            raise CommandError(f"The site file has no camera {name!r}; it has: {names}.")
        return camera

    def handle(self, *args: Any, **options: Any) -> None:
        frames = [int(f) for f in options["frames"].split(",")] if options["frames"] else None
        if options["stride"] < 1:
            raise CommandError("--stride must be 1 or more.")
        rois = [parse_roi(r) for r in options["roi"]] or None
        for name, limit in (("offset", MAX_OFFSET_S), ("drift", MAX_DRIFT_S_PER_H)):
            try:
                finite_float(options[name], f"--{name}", limit=limit)
            except BadInput:
                raise CommandError(f"--{name} {options[name]}: give a finite number within ±{limit:g}.") from None
        config = perception_config()
        lens = pose = None
        if options["site"] is not None:
            if rois:
                raise CommandError(
                    "--roi and --site: the site file's camera has its own regions of interest; give one."
                )
            camera = self._site_camera(options["site"], options["camera"])
            rois = [[list(p) for p in roi] for roi in camera.rois] or None
            lens, pose = lens_for_views(config, camera.model, camera.K, camera.dist, camera.H, camera.image_size) or (
                None,
                None,
            )
        total = {"frames": 0}

        def progress(done: int, count: int) -> None:
            total["frames"] = count
            if done % 50 == 0 or done == count:
                self.stderr.write(f"\r{done}/{count} frames", ending="")

        try:
            records = detect_clip(
                options["video"],
                options["camera"],
                stride=options["stride"],
                frames=frames,
                rois=rois,
                t_offset=options["offset"],
                drift_s_per_h=options["drift"],
                config=config,
                on_progress=progress,
                lens=lens,
                pose=pose,
            )
            lines = write_detections(options["out"], records)
        except PerceptionError as exc:
            raise CommandError(str(exc)) from exc
        self.stderr.write("")
        self.stdout.write(f"wrote {lines} frames of detections to {options['out']}")
