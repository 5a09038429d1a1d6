"""From trajectories to conflicts: the one function the app, the command line and benchmarks call.

1. :func:`~.interactions.find_interactions`: every analysed pair within ``max_distance_m``, with its
   screened minimum TTC (exact where <= ``candidate_ttc_s``).
2. :func:`~.indicators.interaction_indicators` for each interaction with a screened minimum TTC
   <= ``candidate_ttc_s`` (the *candidates*): TTC curve, PET, DRAC, speeds, angle, order.
3. :func:`~.classify.classify` with the thresholds: flags, severity, type, movements, zone, and the
   evidence of each flag with the list it goes on (:mod:`.support`): the conflict table, "needs a look"
   or overlaps.

Step 3 alone re-runs on new thresholds (:meth:`ConflictTable.reclassify`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .classify import classify
from .conflicts_file import ALL_COLUMNS, LIST_COLUMNS, write_conflicts, write_flag_list
from .indicators import InteractionIndicators, TrackCache, compute_indicators
from .interactions import Interactions, find_interactions, short_tracks
from .kinematics import recent_velocity
from .movements import SiteMovements, learn_movements
from .path_ttc import lane_headings
from .problems import Problem, listing
from .settings import ConflictSettings
from .support import LISTINGS
from .trajectories import Trajectories
from .zones import Zone

#: Candidates whose indicators are computed together.
INDICATOR_BATCH = 500


@dataclass(frozen=True, eq=False)
class ConflictTable:
    """The result of a conflict analysis.

    Attributes:
        flags: one row per flagged interaction (min TTC at or below the conflict threshold), columns
            :data:`~.conflicts_file.FLAG_COLUMNS`; ``listing`` puts it in :attr:`conflicts`,
            :attr:`needs_look` or :attr:`overlaps`.
        indicators: the candidates' threshold-free indicators (what re-classification uses).
        interactions: every interaction found (for exposure counts), with screened min TTC.
        settings: the settings ``conflicts`` was classified with.
        zones: the site zones used.
        warnings: the trajectories' warnings (derived columns, dropped tracks, …).
        span_s: ``(t_first, t_last)`` of the trajectories, seconds on the study clock.
        movements: the movements learned from (or given with) the trajectories.
    """

    flags: pd.DataFrame
    indicators: tuple[InteractionIndicators, ...]
    interactions: Interactions
    settings: ConflictSettings
    zones: tuple[Zone, ...] = ()
    warnings: tuple[Problem, ...] = field(default=())
    span_s: tuple[float, float] | None = None
    movements: SiteMovements | None = None

    def __len__(self) -> int:
        return len(self.conflicts)

    def listed(self, listing: str) -> pd.DataFrame:
        """The flags on one list (``conflict``, ``needs_look``, ``overlap``), renumbered from 0: the conflicts
        file's columns (:data:`~.conflicts_file.ALL_COLUMNS`), and ``reason`` for the two other lists."""
        if listing not in LISTINGS:
            raise ValueError(f"no list {listing!r}; the lists are {', '.join(LISTINGS)}")
        columns = ALL_COLUMNS if listing == "conflict" else LIST_COLUMNS
        return self.flags.loc[self.flags["listing"] == listing, list(columns)].reset_index(drop=True)

    @property
    def conflicts(self) -> pd.DataFrame:
        """The conflict table: the flags that are supported (seen, plausible, no overlap)."""
        return self.listed("conflict")

    @property
    def needs_look(self) -> pd.DataFrame:
        """The flags resting on a bridged gap or on implausible kinematics, with ``reason``."""
        return self.listed("needs_look")

    @property
    def overlaps(self) -> pd.DataFrame:
        """The flags with TTC 0 (overlapping footprints: a collision or a tracking error), with ``reason``."""
        return self.listed("overlap")

    def reclassify(self, settings: ConflictSettings | None = None, **changes: Any) -> ConflictTable:
        """The same indicators classified with new thresholds (``settings`` and/or ``changes``).

        Raises:
            ValueError: a compute setting changed (run :func:`find_conflicts` again), or
                ``ttc_conflict_s`` / ``pet_window_s`` exceed what was computed.
        """
        new = (settings or self.settings).replace(**changes)
        if new.compute_key() != self.settings.compute_key():
            changed = [n for n in ConflictSettings.COMPUTE_FIELDS if getattr(new, n) != getattr(self.settings, n)]
            raise ValueError(f"{', '.join(changed)} changed: that needs find_conflicts again, not reclassify.")
        return ConflictTable(
            classify(self.indicators, new, self.zones),
            self.indicators,
            self.interactions,
            new,
            self.zones,
            self.warnings,
            self.span_s,
            self.movements,
        )

    def indicators_of(self, conflict_id: str) -> InteractionIndicators:
        """The indicators (TTC curve, series) behind one flag (a row of any list)."""
        row = self.flags.loc[self.flags["conflict_id"] == conflict_id].iloc[0]
        for ind in self.indicators:
            if (
                (str(ind.first.track_id), str(ind.second.track_id)) == (str(row["first_id"]), str(row["second_id"]))
                and ind.i_min >= 0
                and int(ind.frame[ind.i_min]) == int(row["frame"])
            ):
                return ind
        raise KeyError(conflict_id)


#: The file names of the two other lists, written beside the conflicts file.
LIST_FILES: dict[str, str] = {"needs_look": "needs_look.csv", "overlap": "overlaps.csv"}


def write_conflict_lists(
    table: ConflictTable, conflicts_path: str | PathLike[str], *, spreadsheet_safe: bool = False
) -> list[Path]:
    """Write the conflict table to ``conflicts_path`` and the two other lists beside it.

    ``needs_look.csv`` and ``overlaps.csv`` (:data:`LIST_FILES`) go in the same folder, in the conflicts
    file's columns plus ``reason`` (:data:`~.conflicts_file.LIST_COLUMNS`). Returns the three paths.
    ``spreadsheet_safe``: files for a person (the command line's), text escaped against formula injection.
    """
    path = Path(conflicts_path)
    write_conflicts(table.conflicts, path, spreadsheet_safe=spreadsheet_safe)
    paths = [path]
    for list_name, file_name in LIST_FILES.items():
        paths.append(path.with_name(file_name))
        write_flag_list(table.listed(list_name), paths[-1], spreadsheet_safe=spreadsheet_safe)
    return paths


def find_conflicts(
    trajectories: Trajectories,
    *,
    settings: ConflictSettings | None = None,
    zones: Sequence[Zone] = (),
    movements: SiteMovements | None = None,
) -> ConflictTable:
    """Conflicts of validated trajectories (see the module docstring).

    Args:
        trajectories: from :func:`~.trajectories.read_trajectories` or
            :func:`~.trajectories.trajectories_from_frame`.
        settings: study settings; defaults are SSAM's thresholds.
        zones: site zones (approaches for movements, crosswalks for the conflict zone).
        movements: the site's movements (one per track of ``trajectories``): they type vehicle pairs, and
            the TTC follows them when ``settings.prediction`` is ``"movement"``; None: learned from
            ``trajectories`` (:func:`~.movements.learn_movements`).

    Returns:
        The :class:`ConflictTable`; empty tables (no rows) when there is nothing to analyse.
    """
    settings = settings or ConflictSettings()
    zones = tuple(zones)
    trajectories = with_recent_velocity(trajectories, settings.recent_velocity_s)
    if movements is None:
        movements = learn_movements(trajectories, zones, settings)
    # Before the screening, so that the candidates are those of the footprints that are measured.
    lane = lane_headings(trajectories, movements) if settings.lane_headings else None
    if lane is not None and np.isfinite(lane).any():
        trajectories = replace(
            trajectories, heading_deg=np.where(np.isfinite(lane), np.degrees(lane), trajectories.heading_deg)
        )
    interactions = find_interactions(trajectories, settings)
    cache = TrackCache(
        trajectories, zones, movements, predict_along=settings.prediction == "movement", fixed_direction=lane
    )
    candidates = np.flatnonzero(interactions.screen_ttc <= settings.candidate_ttc_s)
    indicators: list[InteractionIndicators] = []
    # Batches bound memory: a candidate's PET window can hold thousands of sample pairs.
    for lo in range(0, len(candidates), INDICATOR_BATCH):
        batch = candidates[lo : lo + INDICATOR_BATCH]
        indicators += compute_indicators(trajectories, interactions, batch, settings=settings, cache=cache)
    span = (float(trajectories.t.min()), float(trajectories.t.max())) if trajectories.n_rows else None
    warnings = trajectories.warnings + short_track_warnings(trajectories, settings)
    return ConflictTable(
        classify(indicators, settings, zones), tuple(indicators), interactions, settings, zones, warnings, span,
        movements,
    )  # fmt: skip


def with_recent_velocity(trajectories: Trajectories, window_s: float) -> Trajectories:
    """``trajectories`` with the speed of each row the mean speed over the last ``window_s`` seconds of its track
    (the displacement over that time, :func:`.kinematics.recent_velocity`; ``ConflictSettings.recent_velocity_s``)
    in the direction of the file's velocity; unchanged where a track has less than half the window behind a row,
    and for ``window_s`` 0. The direction stays the file's: a chord over the last 0.3 s points where a turning
    vehicle was heading 0.15 s ago (4-5 degrees behind a left turn), and a straight line along it "hits" the
    opposing lane; only the speed is rounded off by a two-sided smoother at an evasive action's start. Where the
    file's velocity has no direction (below 0.1 m/s) the recent velocity is taken whole."""
    if window_s <= 0 or trajectories.n_rows == 0:
        return trajectories
    rx, ry, ok = recent_velocity(trajectories.t, trajectories.x, trajectories.y, trajectories.starts, window_s)
    speed = np.hypot(trajectories.vx, trajectories.vy)
    directed = speed >= 0.1
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(directed, np.hypot(rx, ry) / speed, np.nan)
    vx = np.where(ok, np.where(directed, trajectories.vx * scale, rx), trajectories.vx)
    vy = np.where(ok, np.where(directed, trajectories.vy * scale, ry), trajectories.vy)
    return replace(trajectories, vx=vx, vy=vy, speed=np.hypot(vx, vy))


def short_track_warnings(trajectories: Trajectories, settings: ConflictSettings) -> tuple[Problem, ...]:
    """A warning naming the tracks left out for lasting less than ``min_track_duration_s`` (none: no warning)."""
    if trajectories.n_rows == 0:
        return ()
    short = np.flatnonzero(short_tracks(trajectories, settings))
    if not len(short):
        return ()
    ids = [str(trajectories.track_ids[k]) for k in short]
    return (Problem(
        "short_tracks",
        f"{len(ids)} of {trajectories.n_tracks} tracks last less than {settings.min_track_duration_s:g} s and were "
        f"not analysed (tracks {listing(ids)}): too short for a trustworthy speed, and mostly tracking ghosts.",
        tracks=tuple(ids),
    ),)  # fmt: skip
