"""The movements of a site learned from a trajectories file: ``manage.py movements``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from core.measures import learn_movements, movements_to_json

from ._site_input import read_tracks, read_zones


class Command(BaseCommand):
    help = (
        "Learn the movements (one path per lane of each approach × turn) from a trajectories CSV (design.md "
        "columns) and write the movements file (JSON: name, entry, exit, turn, path, width_m per movement, and "
        "the movement of each track), as the analysis does. Give it to `counts` or `conflicts` with --movements."
    )

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("--trajectories", type=Path, required=True)
        parser.add_argument("--site", type=Path, help="Site file: its approach zones name the entries.")
        parser.add_argument("--out", type=Path, required=True, help="Movements file (JSON) to write.")

    def handle(self, *args: Any, **options: Any) -> None:
        zones = read_zones(options["site"])
        trajectories = read_tracks(options["trajectories"])
        movements = learn_movements(trajectories, zones)
        data = movements_to_json(movements, [str(i) for i in trajectories.track_ids])
        try:
            options["out"].write_text(json.dumps(data, indent=1), encoding="utf-8")
        except OSError as exc:
            raise CommandError(f"Cannot write {options['out']}: {exc.strerror}") from exc
        on = int((movements.track_path >= 0).sum())
        self.stdout.write(
            f"{len(movements.paths)} movements ({', '.join(p.name for p in movements.paths) or 'none'}); "
            f"{on} tracks on them; written to {options['out']}"
        )
