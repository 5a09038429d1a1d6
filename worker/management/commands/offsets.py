"""Each camera's clock offset against a reference camera, estimated from the road users both see in the plan.

    python manage.py offsets --site site.json --detections cam1=a.jsonl --detections cam2=b.jsonl --out offsets.json
        [--reference cam1] [--max-offset 3]

writes the offsets file of ``shared/design.md`` (``core.fusion.offsets_file``): per camera the start offset
estimated from the data, its drift, its confidence, and the offset its detections were stamped with (the typed
one). The method is docs/clock-offsets.md; the same core the study page uses.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from calibration.site_file import SiteFileError, parse_site_file, site_file_dict
from core.fusion.clock_offsets import OffsetConfig, camera_points, disagrees, estimate_offsets, stamped_offset
from core.fusion.mapping import CalibrationError
from core.fusion.offsets_file import offsets_document, write_offsets
from core.fusion.projection import project_detections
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
        typed = {name: stamped_offset(table, i) for i, name in enumerate(table.cameras)}
        config = OffsetConfig(max_offset_s=max_offset)
        estimate = estimate_offsets(camera_points(table, plan, config), reference=reference, config=config)
        doc = offsets_document(estimate, typed)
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
            drift = f", drift {cam.drift_s_per_h:+.3f} s/h" if cam.drift_s_per_h else ""
            self.stdout.write(
                f"{name}: offset {clock.offset_s:.3f} s (typed {typed[name]:.3f} s, {1000 * cam.shift_s:+.0f} ms)"
                f"{drift}, confidence {cam.confidence:.2f}, {cam.pairs} shared points{flag}"
                + (f"; {cam.reason}" if cam.reason else "")
            )
        self.stdout.write(f"wrote {options['out']}")
