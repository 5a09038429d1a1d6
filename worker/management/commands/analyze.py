"""From detections (or videos) and a site file to trajectories and conflicts, in one process.

    python manage.py analyze --site site.json --detections cam1=a.jsonl --detections cam2=b.jsonl --out DIR
    python manage.py analyze --site site.json --video cam1=a.mp4 --video cam2=b.mp4@0.39 --out DIR [--stride 2]
    python manage.py analyze --site site.json --video cam1=a.mp4 --video cam2=b.mp4@0.39,-1.5s/h --out DIR

(``CAMERA=FILE@OFFSET``: the clip starts OFFSET seconds into the study, may be negative; default 0.
``CAMERA=FILE@OFFSET,DRIFTs/h``: and its clock drifts DRIFT seconds per hour of recording, may be negative; default
0 — the unit is part of the syntax, so that a decimal comma, ``@0,39``, is refused rather than read as a drift.)

writes DIR/trajectories.csv, DIR/tracks.csv (one row per road user), DIR/conflicts.csv and
DIR/summary.csv, with the same pure core the worker's stages use (no database needed).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError, CommandParser

from calibration.site_file import SiteFileError, parse_site_file, site_file_dict
from core.measures import (
    ConflictSettings,
    MovementsFileError,
    TrajectoryError,
    assign_movements,
    find_conflicts,
    read_movements_file,
    summarize,
    trajectories_from_frame,
    write_conflict_lists,
    write_summary,
    zones_from_site,
)
from core.perception import PerceptionError, detect_clip, write_detections
from core.spreadsheet import spreadsheet_safe
from core.tracking.pipeline import run_chunked
from core.tracking.trajectories import write_trajectories
from video_ingest.inputs import MAX_DRIFT_S_PER_H, MAX_OFFSET_S, BadInput, finite_float
from worker.management.commands._detections_input import site_detections
from worker.stages.detect import lens_for_views, perception_config
from worker.stages.measures import movements_file


def named_paths(values: list[str], option: str) -> dict[str, Path]:
    out = {}
    for value in values:
        name, sep, path = value.partition("=")
        if not sep or not name or not path:
            raise CommandError(f"{option} {value!r}: write CAMERA=PATH, e.g. {option} cam1=cam1.jsonl")
        out[name] = Path(path)
    return out


#: ``--video``'s syntax, in its help and in every refusal of a bad value.
VIDEO_SYNTAX = "CAMERA=FILE[@OFFSET[,DRIFTs/h]]"
DRIFT_UNIT = "s/h"


def _number(text: str | None, limit: float) -> float | None:
    """``text`` as a finite number within ±``limit`` (``video_ingest.inputs.finite_float``), else None."""
    try:
        return finite_float(text, "", limit=limit)
    except BadInput:
        return None


def video_specs(values: list[str]) -> dict[str, tuple[Path, float, float]]:
    """``--video CAMERA=FILE[@OFFSET[,DRIFTs/h]]`` values: each camera's clip, its start on the study clock (s) and
    its clock drift (s per hour of recording; ``core.clock.stamp_times``).

    The clock is what follows the last ``@``: the offset, then optionally a comma and the drift with its unit
    (``@0.39,-1.5s/h``; either may be negative). A file whose name holds an ``@`` is given with its offset
    (``cam1=a@b.mp4@0``). Bad syntax, an offset or drift that is not a finite number, a drift without its unit (a
    decimal comma, ``@0,39``, is refused, not read as offset 0 and drift 39) or out of range is a CommandError
    saying how."""
    out: dict[str, tuple[Path, float, float]] = {}
    for camera, path in named_paths(values, "--video").items():
        text, at, clock = str(path).rpartition("@")
        if not at:
            out[camera] = (path, 0.0, 0.0)
            continue
        offset_text, comma, drift_text = clock.partition(",")
        offset = _number(offset_text, MAX_OFFSET_S)
        if not text or offset is None:
            raise CommandError(
                f"--video {camera}={path}: write CAMERA=FILE@OFFSET with the clip's start in seconds "
                f"(a number within ±{MAX_OFFSET_S:g}, may be negative), e.g. --video {camera}=clip.mp4@0.39; "
                f"a file name with an @ needs its offset too ({camera}={path}@0)"
            )
        drift = 0.0
        if comma:
            number = drift_text[: -len(DRIFT_UNIT)] if drift_text.endswith(DRIFT_UNIT) else None
            found = _number(number, MAX_DRIFT_S_PER_H)
            if found is None:
                raise CommandError(
                    f"--video {camera}={path}: write CAMERA=FILE@OFFSET,DRIFT{DRIFT_UNIT} with the clip's clock drift "
                    f"in seconds per hour and its unit (a number within ±{MAX_DRIFT_S_PER_H:g}, may be negative), "
                    f"e.g. --video {camera}=clip.mp4@0.39,-1.5{DRIFT_UNIT}; an offset with a decimal comma is "
                    f"written with a point ({camera}=clip.mp4@0.39)"
                )
            drift = found
        out[camera] = (Path(text), offset, drift)
    return out


class Command(BaseCommand):
    help = "Fuse, track and find conflicts for a site from per-camera detections files or videos."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--site", type=Path, required=True)
        parser.add_argument("--detections", action="append", default=[], metavar="CAMERA=FILE.jsonl")
        parser.add_argument(
            "--video", action="append", default=[], metavar=VIDEO_SYNTAX,
            help="A clip to detect; @OFFSET: its start on the study clock, seconds (may be negative; default 0); "
            f",DRIFT{DRIFT_UNIT} after it: its clock drift, seconds per hour of recording, with the unit (may be "
            f"negative, within ±{MAX_DRIFT_S_PER_H:g}; default 0), e.g. cam2=b.mp4@0.39,-1.5{DRIFT_UNIT}.",
        )  # fmt: skip
        parser.add_argument("--stride", type=int, default=1, help="With --video: every n-th frame.")
        parser.add_argument("--out", type=Path, required=True)
        parser.add_argument(
            "--movements", type=Path,
            help="A movements file (a site's, from its movements page): the tracks are put on its movements.",
        )  # fmt: skip

    def handle(self, *args: Any, **options: Any) -> None:
        out: Path = options["out"]
        out.mkdir(parents=True, exist_ok=True)
        try:
            spec = parse_site_file(json.loads(options["site"].read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise CommandError(f"Cannot read the site file {options['site']}: {exc}") from exc
        except SiteFileError as exc:
            raise CommandError(exc.message) from exc
        site = site_file_dict(spec)
        try:
            paths = read_movements_file(options["movements"]) if options["movements"] else ()
        except MovementsFileError as exc:
            raise CommandError(exc.message) from exc
        detections = named_paths(options["detections"], "--detections")
        for camera, (video, offset, drift) in video_specs(options["video"]).items():
            target = out / f"{camera}.detections.jsonl"
            self.stderr.write(f"detecting in {video} ({camera}) ...")
            found = next((c for c in spec.cameras if c.name == camera), None)
            rois = (found.rois if found else None) or None
            config = perception_config()
            views = (
                lens_for_views(config, found.model, found.K, found.dist, found.H, found.image_size) if found else None
            )
            lens, pose = views or (None, None)
            try:
                write_detections(
                    target,
                    detect_clip(
                        video,
                        camera,
                        stride=options["stride"],
                        rois=rois,
                        t_offset=offset,
                        drift_s_per_h=drift,
                        config=config,
                        lens=lens,
                        pose=pose,
                    ),
                )
            except PerceptionError as exc:
                raise CommandError(str(exc)) from exc
            detections[camera] = target
        if not detections:
            raise CommandError("Give at least one --detections CAMERA=FILE or --video CAMERA=VIDEO.")
        detections_table, mappings = site_detections(site, {c.name for c in spec.cameras}, detections)
        trajectories, summary, _ = run_chunked(  # chunked as the worker's tracking stage is
            detections_table,
            mappings,
            chunk_s=settings.TRACKING_CHUNK_SECONDS,
            overlap_s=settings.TRACKING_OVERLAP_SECONDS,
        )
        trajectories["heading_deg"] = trajectories["heading_deg"].fillna(0.0)  # never moved: see track_stage
        write_trajectories(trajectories, out / "trajectories.csv", spreadsheet_safe=True)
        spreadsheet_safe(summary).to_csv(out / "tracks.csv", index=False, float_format="%.3f")
        try:
            table_trajectories = trajectories_from_frame(trajectories)
            zones = zones_from_site(site)
            movements = assign_movements(table_trajectories, paths, zones) if paths else None
            tracked = ConflictSettings().for_tracked()  # as the measures stage
            table = find_conflicts(table_trajectories, settings=tracked, zones=zones, movements=movements)
        except TrajectoryError as exc:
            raise CommandError(str(exc)) from exc
        write_conflict_lists(table, out / "conflicts.csv", spreadsheet_safe=True)
        (out / "movements.json").write_text(json.dumps(movements_file(table, table_trajectories)))
        write_summary(
            summarize(table.conflicts, start=None, span_s=table.span_s), out / "summary.csv", spreadsheet_safe=True
        )
        self.stdout.write(
            f"{len(summary)} road users, {len(table.conflicts)} conflicts ({len(table.needs_look)} more need a look, "
            f"{len(table.overlaps)} overlaps): wrote trajectories.csv, tracks.csv, conflicts.csv, needs_look.csv, "
            f"overlaps.csv, movements.json and summary.csv to {out}"
        )
