"""Run perception on one clip and write its detections file (the same code as the worker)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from core.perception import PerceptionError, detect_clip, write_detections
from worker.stages.detect import perception_config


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
        parser.add_argument("--out", type=Path, required=True)

    def handle(self, *args: Any, **options: Any) -> None:
        frames = [int(f) for f in options["frames"].split(",")] if options["frames"] else None
        if options["stride"] < 1:
            raise CommandError("--stride must be 1 or more.")
        rois = [parse_roi(r) for r in options["roi"]] or None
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
                config=perception_config(),
                on_progress=progress,
            )
            lines = write_detections(options["out"], records)
        except PerceptionError as exc:
            raise CommandError(str(exc)) from exc
        self.stderr.write("")
        self.stdout.write(f"wrote {lines} frames of detections to {options['out']}")
