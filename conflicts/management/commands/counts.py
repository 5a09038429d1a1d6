"""Turning-movement and crosswalk counts from a trajectories file: ``manage.py counts``."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from core.measures import assign_movements, learn_movements
from core.measures.counts import DEFAULT_INTERVAL_S, count_study, write_counts

from ._site_input import read_movement_paths, read_tracks, read_zones


def _start_time(text: str) -> dt.datetime:
    try:
        return dt.datetime.fromisoformat(text)
    except ValueError as exc:
        raise CommandError(f"--start {text!r} is not an ISO time such as 2026-03-02T07:00:00.") from exc


class Command(BaseCommand):
    help = (
        "Count vehicles by entry approach × movement (left, through, right, u-turn, unassigned) × class per "
        "interval, and pedestrians per crosswalk and direction, from a trajectories CSV (design.md columns); "
        "write the counts CSV (interval_start, interval_s, approach, movement, class, count) and print the peak "
        "hour and its peak-hour factor. Definitions: docs/measures.md, Counts."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--trajectories", type=Path, required=True)
        parser.add_argument(
            "--site", type=Path, required=True,
            help="Site file: its approach zones (where vehicles enter) and crosswalks.",
        )  # fmt: skip
        parser.add_argument(
            "--movements", type=Path,
            help="A movements file (manage.py movements, a site's, or an analysis's movements.json): the tracks "
            "are put on its movements instead of learning them from this file alone.",
        )  # fmt: skip
        parser.add_argument(
            "--interval", type=float, default=DEFAULT_INTERVAL_S, help="Interval length, s (default 900: 15 min)."
        )
        parser.add_argument(
            "--start", type=_start_time,
            help="The study's start time (ISO, local): interval_start is then written as ISO time, not seconds.",
        )  # fmt: skip
        parser.add_argument("--out", type=Path, required=True, help="Counts CSV to write.")

    def handle(self, *args: Any, **options: Any) -> None:
        interval = options["interval"]
        if not (math.isfinite(interval) and interval > 0):
            raise CommandError(f"--interval must be a positive number of seconds, not {interval:g}.")
        zones = read_zones(options["site"])
        trajectories = read_tracks(options["trajectories"])
        paths = read_movement_paths(options["movements"])
        movements = assign_movements(trajectories, paths, zones) if paths else learn_movements(trajectories, zones)
        counts = count_study(trajectories, zones, movements, interval_s=interval)
        try:
            write_counts(counts.table, options["out"], start=options["start"], spreadsheet_safe=True)
        except OSError as exc:
            raise CommandError(f"Cannot write {options['out']}: {exc.strerror}") from exc
        users = counts.users
        n_veh = int((users["kind"] != "pedestrian").sum())
        n_ped = int((users["kind"] == "pedestrian").sum())
        unassigned = int(((users["kind"] != "pedestrian") & (users["movement"] == "unassigned")).sum())
        share = f"{unassigned / n_veh:.0%}" if n_veh else "-"
        self.stdout.write(
            f"{n_veh} vehicles and cyclists counted ({unassigned} unassigned, {share}), {n_ped} pedestrian "
            f"crossings; {counts.not_entered} vehicle tracks did not enter the intersection; written to "
            f"{options['out']}"
        )
        peak = counts.peak_hour
        if peak is not None:
            self.stdout.write(
                f"peak hour {peak.start_s:g}-{peak.end_s:g} s: {peak.volume} motor vehicles, PHF {peak.phf:.2f}"
            )
        for note in counts.notes:
            self.stdout.write(f"note: {note}")
