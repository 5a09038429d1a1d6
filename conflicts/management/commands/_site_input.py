"""What the conflicts, movements and counts commands read alike: the trajectories file, the site file's zones and
a movements file."""

from __future__ import annotations

import json
from pathlib import Path

from django.core.management.base import CommandError

from core.measures import (
    MovementPath,
    MovementsFileError,
    Trajectories,
    TrajectoryError,
    Zone,
    read_movements_file,
    read_trajectories,
    zones_from_site,
)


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


def read_movement_paths(path: Path | None) -> tuple[MovementPath, ...]:
    """The movements of a movements file (none without one); its problems are a CommandError."""
    if path is None:
        return ()
    try:
        return read_movements_file(path)
    except MovementsFileError as exc:
        raise CommandError(exc.message) from exc
