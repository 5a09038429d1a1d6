"""A site's movements kept across its studies: learned from all of them, named by the engineer, applied to each.

:func:`.movements.learn_movements` finds the movements of one trajectories table. A 20-minute study often has
too few vehicles per movement (three are needed) for the rarer turns, so a site's movements are learned from
the trajectories of *all* its analysed studies together (:func:`learn_from_studies`), kept with the site, and
each study's tracks are then put on them (:func:`assign_movements`) instead of learning anew from the study
alone. The engineer may rename a movement ("Main St WB left" instead of "WB left"), change its width, or delete
it; when the site's movements are learned again (more studies), every new path that follows an old one (same
movement label, :func:`.movements.path_distance` within :data:`SAME_PATH_M`) keeps the old one's name
(:func:`carry_names`). Pure functions: no Django.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from os import PathLike
from pathlib import Path
from typing import Final

import numpy as np
import pandas as pd

from ..problems import CoreError, Problem
from .movements import (
    MovementPath,
    SiteMovements,
    assign_rest,
    learn_movements,
    movements_from_json,
    path_distance,
    paths_by_label,
)
from .settings import ConflictSettings
from .trajectories import Trajectories, trajectories_from_frame
from .zones import Zone


class MovementsFileError(CoreError):
    """A movements file that cannot be read or is not one (code ``"movements_file"``)."""


def read_movements_file(path: str | PathLike[str]) -> tuple[MovementPath, ...]:
    """The movement paths of a movements file (:func:`.movements.movements_to_json`: an analysis's
    ``movements.json`` or a site's, downloaded from its movements page).

    Raises:
        MovementsFileError: the file cannot be read, is not JSON, or is not a movements file of this version.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise MovementsFileError([Problem("movements_file", f"Cannot read {path}: {exc.strerror}.")]) from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MovementsFileError([Problem("movements_file", f"{path} is not JSON ({exc}).")]) from exc
    try:
        return movements_from_json(data)[0]
    except ValueError as exc:
        raise MovementsFileError(
            [Problem("movements_file", f"{path}: {exc}; give the movements.json of an analysis or of a site.")]
        ) from exc


#: A re-learned path within this path distance (m) of an old path of the same label is the same movement (a
#: lane is 3–3.7 m wide; the paths of two lanes of one movement are ~3.5 m apart).
SAME_PATH_M: Final[float] = 1.5


def pool_studies(frames: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """One trajectories table of several studies' (design.md columns), their track ids made distinct
    (``"<study index>:<track id>"``). The studies' times may overlap: the table is only for learning paths."""
    parts = [f.assign(track_id=f"{k}:" + f["track_id"].astype(str)) for k, f in enumerate(frames) if len(f)]
    if not parts:
        return frames[0].iloc[0:0] if frames else pd.DataFrame()
    return pd.concat(parts, ignore_index=True)


def learn_from_studies(
    frames: Sequence[pd.DataFrame], zones: Sequence[Zone] = (), settings: ConflictSettings | None = None
) -> tuple[MovementPath, ...]:
    """The movements of a site, learned from the trajectories of its studies together (one frame each).

    Returns () when no movement has enough tracks (:data:`.movements.MIN_TRACKS` per lane).
    """
    pooled = pool_studies(frames)
    if pooled.empty:
        return ()
    return learn_movements(trajectories_from_frame(pooled), zones, settings).paths


def assign_movements(
    traj: Trajectories,
    paths: Sequence[MovementPath],
    zones: Sequence[Zone] = (),
    settings: ConflictSettings | None = None,
) -> SiteMovements:
    """Each track of ``traj`` on the site's movement it follows, or on none (-1): a vehicle or cyclist track
    whose moving positions lie along a path of its own movement label (step 5 of :mod:`.movements`: 80 % of
    them within ``width / 2 + 1 m``, travelling within 45° of the path's direction). Pedestrians are on none."""
    settings = settings or ConflictSettings()
    track_of = np.full(traj.n_tracks, -1, np.int64)
    found = tuple(paths)
    if found:
        _, labels = paths_by_label(traj, zones, settings)
        assign_rest(traj, found, track_of, {k: label for label, ks in labels.items() for k in ks})
    return SiteMovements(found, track_of)


def carry_names(old: Sequence[MovementPath], new: Sequence[MovementPath]) -> tuple[MovementPath, ...]:
    """``new`` paths, each that follows an ``old`` path of the same label taking its name (nearest pairs
    first, each old path at most once; path distance within :data:`SAME_PATH_M`). A learned name that an
    old name now takes is given a suffix (``"EB left (2)"``) so that names stay unique."""
    pairs = sorted(
        (path_distance(n.centreline, o.centreline), i, j)
        for i, n in enumerate(new)
        for j, o in enumerate(old)
        if n.label == o.label
    )
    name_of: dict[int, str] = {}
    used_old: set[int] = set()
    for distance, i, j in pairs:
        if distance > SAME_PATH_M or i in name_of or j in used_old:
            continue
        name_of[i] = old[j].name
        used_old.add(j)
    taken = set(name_of.values())
    out = []
    for i, path in enumerate(new):
        name = name_of.get(i)
        if name is None:
            name, k = path.name, 2
            while name in taken:
                name, k = f"{path.name} ({k})", k + 1
            taken.add(name)
        out.append(path if name == path.name else replace(path, name=name))
    return tuple(out)
