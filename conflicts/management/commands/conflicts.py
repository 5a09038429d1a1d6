"""Conflicts from any trajectories file (ours, or converted drone or simulation data)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from core.measures import (
    TRACKED_VELOCITY_WINDOW_S,
    ConflictSettings,
    assign_movements,
    find_conflicts,
    summarize,
    write_conflict_lists,
    write_summary,
)

from ._site_input import read_movement_paths, read_tracks, read_zones


class Command(BaseCommand):
    help = (
        "Compute conflicts (TTC with extents, PET, DRAC, MaxS, DeltaS, DR, MaxD; typed and graded) from a "
        "trajectories CSV (design.md columns) and write the conflicts CSV (SSAM column names), with the flags "
        "that need a look (bridged gaps, implausible kinematics) and the overlaps (TTC 0 or within 0.1 s of it) in "
        "two files beside it."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--trajectories", type=Path, required=True)
        parser.add_argument("--site", type=Path, help="Site file: its zones type movements and crosswalks.")
        parser.add_argument("--ttc", type=float, default=1.5, help="Conflict at TTC ≤ this, s (SSAM 1.5).")
        parser.add_argument("--serious", type=float, default=1.0, help="Serious at TTC ≤ this, s (SSAM 1.0).")
        parser.add_argument("--pet", type=float, default=5.0, help="PET window, s (SSAM 5).")
        parser.add_argument(
            "--recent-velocity", type=float, default=TRACKED_VELOCITY_WINDOW_S, metavar="S",
            help=f"Measure each road user at its mean speed over the last S seconds (default "
            f"{TRACKED_VELOCITY_WINDOW_S:g}: the app's tracked trajectories); 0: the file's vx, vy (exact "
            "trajectories, e.g. a simulation's, or SSAM's definition).",
        )  # fmt: skip
        parser.add_argument(
            "--file-headings", action="store_true",
            help="Take every footprint's orientation from the file's heading_deg (SSAM's definition; exact "
            "trajectories). By default a standing vehicle turned more than 45 degrees off the lane it stands in is "
            "measured along the lane, as for the app's tracked trajectories (docs/measures.md).",
        )  # fmt: skip
        parser.add_argument(
            "--min-track", type=float, default=1.0,
            help="Leave out road users tracked for less than this, s (default 1; 0 analyses every track).",
        )  # fmt: skip
        parser.add_argument(
            "--out", type=Path, required=True,
            help="Conflicts CSV to write; needs_look.csv and overlaps.csv are written beside it.",
        )  # fmt: skip
        parser.add_argument("--summary", type=Path, help="Also write the summary CSV (by type, severity, period).")
        parser.add_argument(
            "--movements", type=Path,
            help="A movements file (a site's, from its movements page, or an analysis's movements.json): the tracks "
            "are put on its movements instead of learning them from this file alone.",
        )  # fmt: skip

    def handle(self, *args: Any, **options: Any) -> None:
        try:
            settings = ConflictSettings(
                ttc_conflict_s=options["ttc"],
                ttc_serious_s=options["serious"],
                pet_window_s=options["pet"],
                min_track_duration_s=options["min_track"],
                recent_velocity_s=options["recent_velocity"],
                lane_headings=not options["file_headings"],
            )
        except ValueError as exc:
            raise CommandError(str(exc)) from exc
        zones = read_zones(options["site"])
        trajectories = read_tracks(options["trajectories"])
        paths = read_movement_paths(options["movements"])
        movements = assign_movements(trajectories, paths, zones, settings) if paths else None
        table = find_conflicts(trajectories, settings=settings, zones=zones, movements=movements)
        for warning in table.warnings:
            self.stderr.write(f"warning: {warning.message}")
        try:
            written = write_conflict_lists(table, options["out"], spreadsheet_safe=True)
            if options["summary"]:
                write_summary(
                    summarize(table.conflicts, start=None, span_s=table.span_s),
                    options["summary"],
                    spreadsheet_safe=True,
                )
        except OSError as exc:
            raise CommandError(f"Cannot write {exc.filename}: {exc.strerror}") from exc
        counts = table.conflicts["severity"].value_counts().to_dict() if len(table.conflicts) else {}
        self.stdout.write(
            f"{len(table.conflicts)} conflicts ({counts.get('serious', 0)} serious) written to {written[0]}; "
            f"{len(table.needs_look)} that need a look to {written[1]}, {len(table.overlaps)} overlaps "
            f"(TTC 0 or within 0.1 s of it: collision or tracking error) to {written[2]}"
        )
