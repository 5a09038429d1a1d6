"""From trajectories to conflicts: the one function the app, the command line and benchmarks call.

1. :func:`~.interactions.find_interactions`: every analysed pair within ``max_distance_m``, with its
   screened minimum TTC (exact where <= ``candidate_ttc_s``).
2. :func:`~.indicators.interaction_indicators` for each interaction with a screened minimum TTC
   <= ``candidate_ttc_s`` (the *candidates*): TTC curve, PET, DRAC, speeds, angle, order.
3. :func:`~.classify.classify` with the thresholds: conflicts, severity, type, movements, zone.

Step 3 alone re-runs on new thresholds (:meth:`ConflictTable.reclassify`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from .classify import classify
from .indicators import InteractionIndicators, TrackCache, compute_indicators
from .interactions import Interactions, find_interactions, short_tracks
from .problems import Problem, listing
from .settings import ConflictSettings
from .trajectories import Trajectories
from .zones import Zone

#: Candidates whose indicators are computed together.
INDICATOR_BATCH = 500


@dataclass(frozen=True, eq=False)
class ConflictTable:
    """The result of a conflict analysis.

    Attributes:
        conflicts: one row per conflict, columns :data:`~.conflicts_file.ALL_COLUMNS`.
        indicators: the candidates' threshold-free indicators (what re-classification uses).
        interactions: every interaction found (for exposure counts), with screened min TTC.
        settings: the settings ``conflicts`` was classified with.
        zones: the site zones used.
        warnings: the trajectories' warnings (derived columns, dropped tracks, …).
        span_s: ``(t_first, t_last)`` of the trajectories, seconds on the study clock.
    """

    conflicts: pd.DataFrame
    indicators: tuple[InteractionIndicators, ...]
    interactions: Interactions
    settings: ConflictSettings
    zones: tuple[Zone, ...] = ()
    warnings: tuple[Problem, ...] = field(default=())
    span_s: tuple[float, float] | None = None

    def __len__(self) -> int:
        return len(self.conflicts)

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
        )

    def indicators_of(self, conflict_id: str) -> InteractionIndicators:
        """The indicators (TTC curve, series) behind one conflict row."""
        row = self.conflicts.loc[self.conflicts["conflict_id"] == conflict_id].iloc[0]
        for ind in self.indicators:
            if (
                (str(ind.first.track_id), str(ind.second.track_id)) == (str(row["first_id"]), str(row["second_id"]))
                and ind.i_min >= 0
                and int(ind.frame[ind.i_min]) == int(row["frame"])
            ):
                return ind
        raise KeyError(conflict_id)


def find_conflicts(
    trajectories: Trajectories, *, settings: ConflictSettings | None = None, zones: Sequence[Zone] = ()
) -> ConflictTable:
    """Conflicts of validated trajectories (see the module docstring).

    Args:
        trajectories: from :func:`~.trajectories.read_trajectories` or
            :func:`~.trajectories.trajectories_from_frame`.
        settings: study settings; defaults are SSAM's thresholds.
        zones: site zones (approaches for movements, crosswalks for the conflict zone).

    Returns:
        The :class:`ConflictTable`; empty tables (no rows) when there is nothing to analyse.
    """
    settings = settings or ConflictSettings()
    zones = tuple(zones)
    interactions = find_interactions(trajectories, settings)
    cache = TrackCache(trajectories, zones)
    candidates = np.flatnonzero(interactions.screen_ttc <= settings.candidate_ttc_s)
    indicators: list[InteractionIndicators] = []
    # Batches bound memory: a candidate's PET window can hold thousands of sample pairs.
    for lo in range(0, len(candidates), INDICATOR_BATCH):
        batch = candidates[lo : lo + INDICATOR_BATCH]
        indicators += compute_indicators(trajectories, interactions, batch, settings=settings, cache=cache)
    span = (float(trajectories.t.min()), float(trajectories.t.max())) if trajectories.n_rows else None
    warnings = trajectories.warnings + short_track_warnings(trajectories, settings)
    return ConflictTable(
        classify(indicators, settings, zones), tuple(indicators), interactions, settings, zones, warnings, span
    )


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
