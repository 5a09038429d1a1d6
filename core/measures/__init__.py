"""Surrogate safety measures: trajectories in, conflicts out (numpy/scipy/pandas only; no Django).

Typical use::

    traj = read_trajectories("tracks.csv")          # TrajectoryError names bad rows
    table = find_conflicts(traj, settings=ConflictSettings(), zones=zones_from_site(site_json))
    write_conflicts(table.conflicts, "conflicts.csv")  # the supported conflicts only
    write_conflict_lists(table, "out/conflicts.csv")  # and needs_look.csv, overlaps.csv beside it
    stricter = table.reclassify(ttc_conflict_s=1.0, ttc_serious_s=0.5)   # no recomputation
    write_summary(summarize(table.conflicts, start=study_start, span_s=table.span_s), "summary.csv")

Every definition (TTC with extents, PET, DRAC, MaxS, DeltaS, DR, MaxD, CSP/CEP, angle, types,
severity, periods) is in ``docs/measures.md`` and in the docstrings of the modules below.
"""

from ._types import CYCLIST, PEDESTRIAN, VEHICLE
from .classify import CONFLICT_TYPES, SEVERITIES, classify, conflict_type, severity
from .conflicts_file import (
    ALL_COLUMNS,
    CONFLICT_COLUMNS,
    DEFAULT_PERIODS,
    EVIDENCE_COLUMNS,
    EXTRA_COLUMNS,
    FLAG_COLUMNS,
    LIST_COLUMNS,
    Period,
    period_of,
    read_conflicts,
    read_conflicts_table,
    summarize,
    write_conflicts,
    write_flag_list,
    write_summary,
)
from .indicators import InteractionIndicators, RoadUserSeries, interaction_indicators
from .interactions import Interactions, find_interactions, pair_ttc
from .movements import MovementPath, SiteMovements, learn_movements, movements_from_json, movements_to_json
from .pet import PetResult, post_encroachment_time
from .pipeline import LIST_FILES, ConflictTable, find_conflicts, write_conflict_lists
from .problems import Problem, TrajectoryError
from .settings import TRACKED_VELOCITY_WINDOW_S, ConflictSettings
from .site_movements import (
    MovementsFileError,
    assign_movements,
    carry_names,
    learn_from_studies,
    read_movements_file,
)
from .support import KINEMATIC_BOUNDS, LISTINGS, KinematicBounds, flag_support
from .trajectories import (
    COLUMNS,
    REQUIRED_COLUMNS,
    Trajectories,
    read_trajectories,
    trajectories_from_frame,
    trajectories_to_frame,
    write_trajectories,
)
from .ttc import Footprints, contact_point, overlapping, ttc, ttc_disc_disc, ttc_disc_rect, ttc_point, ttc_rect_rect
from .validation import TrajectoryChecks
from .zones import Movement, Zone, movement_label, track_movement, zone_at, zones_from_site

__all__ = [
    "ALL_COLUMNS",
    "COLUMNS",
    "CONFLICT_COLUMNS",
    "CONFLICT_TYPES",
    "CYCLIST",
    "DEFAULT_PERIODS",
    "EVIDENCE_COLUMNS",
    "EXTRA_COLUMNS",
    "FLAG_COLUMNS",
    "KINEMATIC_BOUNDS",
    "LISTINGS",
    "LIST_COLUMNS",
    "LIST_FILES",
    "PEDESTRIAN",
    "REQUIRED_COLUMNS",
    "SEVERITIES",
    "TRACKED_VELOCITY_WINDOW_S",
    "VEHICLE",
    "ConflictSettings",
    "ConflictTable",
    "Footprints",
    "InteractionIndicators",
    "Interactions",
    "KinematicBounds",
    "Movement",
    "MovementPath",
    "MovementsFileError",
    "Period",
    "PetResult",
    "Problem",
    "RoadUserSeries",
    "SiteMovements",
    "Trajectories",
    "TrajectoryChecks",
    "TrajectoryError",
    "Zone",
    "assign_movements",
    "carry_names",
    "classify",
    "conflict_type",
    "contact_point",
    "find_conflicts",
    "find_interactions",
    "flag_support",
    "interaction_indicators",
    "learn_from_studies",
    "learn_movements",
    "movement_label",
    "movements_from_json",
    "movements_to_json",
    "overlapping",
    "pair_ttc",
    "period_of",
    "post_encroachment_time",
    "read_conflicts",
    "read_conflicts_table",
    "read_movements_file",
    "read_trajectories",
    "severity",
    "summarize",
    "track_movement",
    "trajectories_from_frame",
    "trajectories_to_frame",
    "ttc",
    "ttc_disc_disc",
    "ttc_disc_rect",
    "ttc_point",
    "ttc_rect_rect",
    "write_conflict_lists",
    "write_conflicts",
    "write_flag_list",
    "write_summary",
    "write_trajectories",
    "zone_at",
    "zones_from_site",
]
