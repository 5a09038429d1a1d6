"""What the movements and counts commands read alike: the trajectories file and the site file's zones."""

from __future__ import annotations

import json
from pathlib import Path

from django.core.management.base import CommandError

from core.measures import Trajectories, TrajectoryError, Zone, read_trajectories, zones_from_site


def read_zones(path: Path | None) -> tuple[Zone, ...]:
    """The zones of a site file (none without one); a file that cannot be read is a CommandError."""
    if path is None:
        return ()
    try:
        return zones_from_site(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CommandError(f"Cannot read the zones of {path}: {exc}") from exc


def read_tracks(path: Path) -> Trajectories:
    """A trajectories file; its problems (or an unreadable file) are a CommandError naming them."""
    try:
        return read_trajectories(path)
    except TrajectoryError as exc:
        raise CommandError(str(exc)) from exc
    except OSError as exc:
        raise CommandError(f"Cannot read {path}: {exc.strerror}") from exc
