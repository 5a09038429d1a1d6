"""Each camera's clock offset against a reference camera, estimated from the road users both see in the plan.

    python manage.py offsets --site site.json --detections cam1=a.jsonl --detections cam2=b.jsonl --out offsets.json
        [--reference cam1] [--max-offset 3] [--fps cam2=15 ...]

writes the offsets file of ``shared/design.md`` (``core.fusion.offsets_file``): per camera the start offset
estimated from the data, its drift, its confidence, and the offset and drift its detections were stamped with
(the typed ones; ``core.fusion.stamps.stamped_clock``). A confident drift that moves a camera's last frame by more
than a frame is flagged "apply it", the study page's rule. The method is docs/clock-offsets.md; the same core the
study page uses.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from calibration.site_file import SiteFileError, parse_site_file, site_file_dict
from core.fusion.clock_offsets import CameraOffset, OffsetConfig, camera_points, disagrees, estimate_offsets
from core.fusion.detections import DetectionTable
from core.fusion.mapping import CalibrationError
from core.fusion.offsets_file import offsets_document, write_offsets
from core.fusion.projection import project_detections
from core.fusion.stamps import stamped_clock
from worker.management.commands._detections_input import site_detections
from worker.management.commands.analyze import named_paths


class Command(BaseCommand):
    help = "Estimate each camera's clock offset from the road users the cameras share; write the offsets file."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--site", type=Path, required=True)
        parser.add_argument("--detections", action="append", default=[], metavar="CAMERA=FILE.jsonl")
        parser.add_argument("--reference", help="The camera whose clock is kept (default: the first by name).")
        parser.add_argument(
            "--max-offset", type=float, default=OffsetConfig().max_offset_s,
            help="The largest correction searched, seconds either way (default 3).",
        )  # fmt: skip
        parser.add_argument(
            "--fps", action="append", default=[], metavar="CAMERA=FPS",
            help="A camera's frame rate: its file's stamps are read against it, so a drift they were stamped with "
            "shows (without it, the file's own rate is the camera's and its stamped drift reads 0).",
        )  # fmt: skip
        parser.add_argument("--out", type=Path, required=True)

    def handle(self, *args: Any, **options: Any) -> None:
        max_offset = options["max_offset"]
        if not 0 < max_offset <= 600:
            raise CommandError("--max-offset must be more than 0 and at most 600 seconds.")
        try:
            spec = parse_site_file(json.loads(options["site"].read_text()))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise CommandError(f"Cannot read the site file {options['site']}: {exc}") from exc
        except SiteFileError as exc:
            raise CommandError(exc.message) from exc
        site = site_file_dict(spec)
        detections = named_paths(options["detections"], "--detections")
        if len(detections) < 2:
            raise CommandError("Give the detections of at least two cameras: --detections CAMERA=FILE, twice or more.")
        reference = options["reference"]
        if reference is not None and reference not in detections:
            raise CommandError(f"--reference {reference}: give its detections too (--detections {reference}=FILE).")
        table, mappings = site_detections(site, {c.name for c in spec.cameras}, detections)
        try:
            plan = project_detections(table, mappings)
        except CalibrationError as exc:
            raise CommandError(str(exc)) from exc
        # What each file was stamped with, offset and drift (a file stamped with a drift is read as such).
        rates = _rates(options["fps"])
        stamped = {name: stamped_clock(table, i, rates.get(name)) for i, name in enumerate(table.cameras)}
        typed = {name: clock[0] for name, clock in stamped.items()}
        typed_drift = {name: clock[1] for name, clock in stamped.items()}
        config = OffsetConfig(max_offset_s=max_offset)
        estimate = estimate_offsets(camera_points(table, plan, config), reference=reference, config=config)
        doc = offsets_document(estimate, typed, typed_drift=typed_drift)
        write_offsets(options["out"], doc)
        self.stdout.write(f"reference {estimate.reference} (typed {typed[estimate.reference]:.3f} s)")
        for name, cam in estimate.cameras.items():
            clock = doc.cameras[name]
            if cam.shift_s is None or clock.offset_s is None:
                self.stdout.write(f"{name}: no estimate: {cam.reason}")
                continue
            flag = " (the typed offset is off by more than a frame)" if disagrees(
                cam.shift_s, cam.confidence, cam.frame_interval_s, config
            ) else ""  # fmt: skip
            drift = _drift_note(cam, clock.drift_s_per_h, typed_drift[name], _recording_s(table, name), config)
            self.stdout.write(
                f"{name}: offset {clock.offset_s:.3f} s (typed {typed[name]:.3f} s, {1000 * cam.shift_s:+.0f} ms)"
                f"{drift}, confidence {cam.confidence:.2f}, {cam.pairs} shared points{flag}"
                + (f"; {cam.reason}" if cam.reason else "")
            )
        self.stdout.write(f"wrote {options['out']}")


def _rates(values: list[str]) -> dict[str, float]:
    """``--fps CAMERA=FPS`` values by camera (a rate that is not a positive number is refused, with the syntax)."""
    out: dict[str, float] = {}
    for value in values:
        name, _, rate = value.partition("=")
        try:
            fps = float(rate)
        except ValueError:
            fps = math.nan
        if not name or not math.isfinite(fps) or fps <= 0:
            raise CommandError(f"--fps {value}: write CAMERA=FPS, a frame rate above 0 (--fps cam2=15).")
        out[name] = fps
    return out


def _drift_note(cam: CameraOffset, drift_s_per_h: float, stamped: float, seconds: float, config: OffsetConfig) -> str:
    """The drift part of a camera's line: the estimate, the stamped drift, and "apply it" when a confident fitted
    drift moves the camera's last frame (``seconds`` after its first) by more than a frame (the study page's rule)."""
    if not (cam.drift_s_per_h or stamped):
        return ""
    note = f", drift {drift_s_per_h:+.3f} s/h (stamped {stamped:+.3f} s/h)"
    moved = cam.drift_s_per_h * seconds / 3600.0
    if cam.confidence >= config.confident and abs(moved) > cam.frame_interval_s * (1 + 1e-9):
        note += f" (the drift moves the last frame by {1000 * moved:+.0f} ms, more than a frame: apply it)"
    return note


def _recording_s(table: DetectionTable, camera: str) -> float:
    """A camera's recording in the table, first frame to last, seconds (0 with fewer than two frames)."""
    times = table.frame_t[table.frame_camera == table.cameras.index(camera)]
    return float(times.max() - times.min()) if times.size > 1 else 0.0
