"""Study settings of the conflict analysis, checked when they are made.

Two groups. *Compute* settings decide which interactions are found and how their indicators are
computed; changing one means running :func:`~.pipeline.find_conflicts` again (on the same tracks:
never the models). *Thresholds* only decide which interactions are conflicts, how severe, and
of which type; :meth:`~.pipeline.ConflictTable.reclassify` applies new thresholds to the stored
indicators without recomputing anything.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

from ._types import CATEGORY_NAMES

#: Seconds of ``ConflictSettings.recent_velocity_s`` for the app's tracked trajectories (the measures stage, the
#: ``analyze`` and ``conflicts`` commands, the harness's tracks). A tracker's smoothed velocity knows what comes
#: next: it rounds off the start of braking or of walking before it happens, so at the very moment of a minimum
#: TTC (where an evasive action starts) it is too slow and the TTC too long (+0.05 to +0.15 s on the harness's
#: pedestrians and vehicles). The mean speed over the last 0.3 s (the displacement over that time) uses no later
#: position: exact up to a change, half the window (0.15 s) late after it; the direction stays the file's (a chord
#: lags a turn's heading). The tracks' positions are smooth enough to difference over 0.3 s (a raw detector's
#: jitter of a few centimetres would not be; docs/measures.md, *Session 14*).
TRACKED_VELOCITY_WINDOW_S = 0.3
#: The TTC's predictions (see ``prediction`` below).
PREDICTIONS: tuple[str, ...] = ("movement", "constant_velocity")
DEFAULT_PAIR_KINDS: tuple[tuple[str, str], ...] = (
    ("pedestrian", "vehicle"),
    ("cyclist", "vehicle"),
    ("vehicle", "vehicle"),
)


@dataclass(frozen=True)
class ConflictSettings:
    """ConflictSettings of one conflict analysis (seconds, metres, m/s, m/s², degrees).

    Compute settings:
        max_distance_m: an interaction is a pair whose centres come within this distance at a
            common time (default 50 m).
        pair_kinds: the category pairs analysed (pedestrian, cyclist, vehicle).
        min_relative_speed_mps: below this relative speed TTC is not defined (inf): two road
            users moving side by side at the same speed, or both standing, are not closing in,
            whatever the jitter of their tracks says.
        relative_speed_window_s: the relative speed compared with ``min_relative_speed_mps`` is
            the length of the relative velocity averaged over this window centred on the tick
            (7 ticks at 15 Hz), so that one tick of velocity noise does not open the gate.
        min_moving_speed_mps: TTC is defined only while at least one road user of the pair that
            is not a pedestrian moves at least this fast. A stopped or queued vehicle cannot be
            the striking party, and a pedestrian walking past a standing car is not a conflict.
        overlap_entry_ttc_s: footprints that overlap have TTC 0, but only when the pair came
            into overlap from a step with a finite TTC at most this; an overlap that appears from
            nowhere (ID switch, oversized box, footprints of a queue) is a tracking artefact and
            is not counted (``suspect_overlap_steps``).
        min_track_duration_s: road users tracked for less than this (first to last row) are not
            analysed: a track that short has no trustworthy velocity — the tracker's smoother has
            had a handful of observations — and on real video it is mostly a ghost (detections of
            different road users joined for a moment, a duplicate of a queued vehicle). They are
            counted in the table's warnings. 0 analyses every track.
        max_gap_s: steps of a pair further apart in time than this start a new interaction.
        candidate_ttc_s: interactions whose minimum TTC is above this are screened out before
            their indicators are computed; the ``ttc_conflict_s`` threshold cannot exceed it.
        pet_search_s: how far apart in time the two road users' passages through a common point
            are searched for PET; ``pet_window_s`` cannot exceed it.
        prediction: how the TTC predicts a road user: ``"constant_velocity"`` (default): everyone in a
            straight line (SSAM's definition); ``"movement"``: along its learned movement path where it is
            on one (:mod:`.movements`, :mod:`.path_ttc`), in a straight line otherwise. The default stays the
            straight line until the movements learned from tracked (not true) trajectories are as good as
            the straight line on the ground-truth harness (docs/measures.md, *Prediction along the movement*).
            The screening of candidates is straight-line in both; the movements type vehicle pairs in both.
        recent_velocity_s: with more than 0, every measure predicts and measures a road user at its mean speed
            over the last this many seconds of its trajectory (its displacement over that time;
            :func:`.kinematics.recent_velocity`), in the direction of the file's velocity, instead of the file's
            speed; a track's first half-window keeps the file's. 0 (default): the file's velocities — exact
            ones (a simulation's) and SSAM's definition. The app's own tracked trajectories are measured with
            :data:`TRACKED_VELOCITY_WINDOW_S`.
        lane_headings: a slow vehicle standing in its movement's lane with its footprint turned more than 45°
            off the lane is measured with the footprint along the lane (:func:`.path_ttc.lane_headings`): a
            tracked heading is taken from motion and a queued vehicle keeps it, so a heading taken from a
            motion that was not its own stays wrong for as long as it stands. False (default): the file's
            headings, as SSAM takes them; the app's own tracked trajectories are measured with True.

    Thresholds (re-classification without recomputing):
        ttc_conflict_s: minimum TTC at or below which an interaction is a conflict (SSAM 1.5 s).
        ttc_serious_s: minimum TTC at or below which a conflict is serious (SSAM 1.0 s).
        pet_window_s: PET is reported when at most this (s); larger is reported empty.
        rear_end_max_deg, crossing_min_deg, head_on_min_deg: conflict angle limits of the types
            of non-pedestrian pairs: rear-end below 30°, crossing above 85°, head-on from 150°,
            lane-change in between (SSAM's 30° and 85°).
        turn_min_deg, u_turn_min_deg: net heading change of a movement that is a turn (45°) and
            a U-turn (135°).
        braking_threshold_mps2: DR is the second road user's first acceleration at or below
            minus this during the conflict (the first braking, not jitter).
        seen_window_s: a flag goes on "needs a look" unless a camera saw both road users within
            this many seconds of its minimum TTC (:mod:`.support`); 0.5 s, as in issue 14.
        contact_ttc_s: a flag whose minimum TTC is at most this goes with the overlaps, not the conflicts:
            its footprints come within centimetres of touching (0.1 s at 8 m/s is 0.8 m of travel; the
            tracks' footprints are known to a few decimetres), which the tracks cannot tell from touching.
            On real pixels such a flag is almost always two tracks of one queue or a footprint too long;
            a real one is a collision. 0: only overlapping footprints (TTC 0).
    """

    max_distance_m: float = 50.0
    pair_kinds: tuple[tuple[str, str], ...] = DEFAULT_PAIR_KINDS
    min_relative_speed_mps: float = 0.5
    relative_speed_window_s: float = 0.5
    min_moving_speed_mps: float = 1.0
    overlap_entry_ttc_s: float = 0.5
    min_track_duration_s: float = 1.0
    max_gap_s: float = 1.0
    candidate_ttc_s: float = 3.0
    pet_search_s: float = 10.0
    prediction: str = "constant_velocity"
    recent_velocity_s: float = 0.0
    lane_headings: bool = False

    ttc_conflict_s: float = 1.5
    ttc_serious_s: float = 1.0
    pet_window_s: float = 5.0
    rear_end_max_deg: float = 30.0
    crossing_min_deg: float = 85.0
    head_on_min_deg: float = 150.0
    turn_min_deg: float = 45.0
    u_turn_min_deg: float = 135.0
    braking_threshold_mps2: float = 0.5
    seen_window_s: float = 0.5
    contact_ttc_s: float = 0.1

    COMPUTE_FIELDS: ClassVar[tuple[str, ...]] = (
        "max_distance_m",
        "pair_kinds",
        "min_relative_speed_mps",
        "relative_speed_window_s",
        "min_moving_speed_mps",
        "overlap_entry_ttc_s",
        "min_track_duration_s",
        "max_gap_s",
        "candidate_ttc_s",
        "pet_search_s",
        "prediction",
        "lane_headings",
        "recent_velocity_s",
    )

    def __post_init__(self) -> None:
        """Check every setting; raises ValueError listing all the problems found."""
        problems = self._negative_numbers() + self._order_problems() + self._pair_kind_problems()
        if self.prediction not in PREDICTIONS:
            problems.append(f"prediction must be one of {', '.join(PREDICTIONS)}, not {self.prediction!r}")
        if problems:
            raise ValueError("Invalid conflict settings: " + "; ".join(problems) + ".")

    def _negative_numbers(self) -> list[str]:
        """A problem for each numeric field (seconds, metres, m/s, m/s², degrees) that is not >= 0 (NaN too)."""
        problems = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float | int) and not isinstance(value, bool) and not value >= 0:
                problems.append(f"{f.name} must be a number >= 0, not {value!r}")
        return problems

    def _order_problems(self) -> list[str]:
        """A problem for each limit out of order: TTC thresholds (s), PET window (s), conflict angles (°), turns (°)."""
        problems = []
        if not self.max_distance_m > 0:
            problems.append("max_distance_m must be > 0")
        if not 0.0 <= self.contact_ttc_s < self.ttc_serious_s:
            problems.append(f"need 0 <= contact_ttc_s < ttc_serious_s, got {self.contact_ttc_s}, {self.ttc_serious_s}")
        if not self.ttc_serious_s <= self.ttc_conflict_s <= self.candidate_ttc_s:
            problems.append(
                f"need ttc_serious_s <= ttc_conflict_s <= candidate_ttc_s, got {self.ttc_serious_s}, "
                f"{self.ttc_conflict_s}, {self.candidate_ttc_s}"
            )
        if not self.pet_window_s <= self.pet_search_s:
            problems.append(f"pet_window_s ({self.pet_window_s}) cannot exceed pet_search_s ({self.pet_search_s})")
        if not self.rear_end_max_deg <= self.crossing_min_deg <= self.head_on_min_deg <= 180.0:
            problems.append("need rear_end_max_deg <= crossing_min_deg <= head_on_min_deg <= 180")
        if not self.turn_min_deg < self.u_turn_min_deg:
            problems.append("need turn_min_deg < u_turn_min_deg")
        return problems

    def _pair_kind_problems(self) -> list[str]:
        """A problem for each ``pair_kinds`` entry that is not a pair of category names."""
        return [
            f"pair_kinds entries are pairs of {', '.join(CATEGORY_NAMES)}, not {pair!r}"
            for pair in self.pair_kinds
            if len(pair) != 2 or any(kind not in CATEGORY_NAMES for kind in pair)
        ]

    def for_tracked(self) -> ConflictSettings:
        """These settings for the app's own tracked trajectories (estimates, not a simulation's exact ones): each
        road user at its speed over the last :data:`TRACKED_VELOCITY_WINDOW_S`, and a standing vehicle turned
        off its lane measured along it (``lane_headings``)."""
        return self.replace(recent_velocity_s=TRACKED_VELOCITY_WINDOW_S, lane_headings=True)

    def replace(self, **changes: Any) -> ConflictSettings:
        """A copy with ``changes`` applied (and checked)."""
        return dataclasses.replace(self, **changes)

    def compute_key(self) -> tuple[Any, ...]:
        """The compute settings; two settings with the same key share indicators."""
        return tuple(getattr(self, name) for name in self.COMPUTE_FIELDS)
