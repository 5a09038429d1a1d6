"""Pedestrian crossings of the roadway from a trajectories file: ``manage.py crossings``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from core.behaviour import hot_spots, study_crossings, write_crossings

from ._site_input import read_tracks, read_zones


class Command(BaseCommand):
    help = (
        "Find every pedestrian crossing of the roadway in a trajectories CSV (design.md columns) and classify it: "
        "on a crosswalk (which one, which direction), near one (within 3 m of its band) or away (mid-block, "
        "diagonal); with the wait at the kerb, the crossing speed and the vehicles approaching when the pedestrian "
        "stepped out. Writes the crossings CSV (track_id, t_start, t_end, kind, crosswalk, direction, wait_s, "
        "speed, x_start, y_start, x_end, y_end, then crosswalk_m, vehicles, gap_s) and prints the hot spots "
        "where people cross outside the crosswalks. Definitions: docs/pedestrian-crossings.md."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--trajectories", type=Path, required=True)
        parser.add_argument(
            "--site", type=Path, required=True,
            help="Site file: its crosswalks (the road is their carriageways, the roadway and approach zones, "
            "less the sidewalks).",
        )  # fmt: skip
        parser.add_argument("--out", type=Path, required=True, help="Crossings CSV to write.")

    def handle(self, *args: Any, **options: Any) -> None:
        zones = read_zones(options["site"])
        if not any(z.kind == "crosswalk" for z in zones):
            raise CommandError(
                f"{options['site']} has no crosswalk zone: the road is found from the crosswalks. Draw them on the "
                "site's plan (or add zones of kind crosswalk to the file)."
            )
        trajectories = read_tracks(options["trajectories"])
        table = study_crossings(trajectories, zones)
        try:
            write_crossings(table, options["out"], spreadsheet_safe=True)
        except OSError as exc:
            raise CommandError(f"Cannot write {options['out']}: {exc.strerror}") from exc
        kinds = table["kind"].value_counts()
        self.stdout.write(
            f"{len(table)} crossings ({int(kinds.get('crosswalk', 0))} on a crosswalk, {int(kinds.get('near', 0))} "
            f"near one, {int(kinds.get('away', 0))} away); written to {options['out']}"
        )
        spots, _ = hot_spots(table)
        for s in spots:
            self.stdout.write(
                f"hot spot {s.label + 1}: {s.count} crossings from ({s.a[0]:.1f}, {s.a[1]:.1f}) to "
                f"({s.b[0]:.1f}, {s.b[1]:.1f}) m" + (f", near {s.crosswalk}" if s.crosswalk else "")
            )
