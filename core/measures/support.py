"""How well each flag is supported, and which list it goes on: conflicts, "needs a look", overlaps.

A flag (an interaction whose minimum TTC is at or below the conflict threshold) is only as good as the
tracks it was computed from. The tracker bridges gaps (a road user nobody saw for a second is
interpolated), and a track that passes from one road user to another, or whose footprint turns with a
noisy velocity, makes "conflicts" no camera ever saw. So every flag carries its evidence
(:data:`~.conflicts_file.EVIDENCE_COLUMNS`) and goes on one of three lists:

* **overlap** — the minimum TTC is 0: the footprints overlap; or it is at most ``contact_ttc_s`` (0.1 s): they
  come within what the tracks can resolve of touching. Either a collision or, far more often, a
  tracking error (a footprint too large or turned, a track on the wrong road user). It is not a
  conflict and counts in no conflict rate; it is listed apart with its evidence, for a look at the video.
* **needs_look** — either road user was not seen by any camera within ``seen_window_s`` of the min-TTC
  tick (the flag rests on a bridged gap), or its kinematics over the conflict period are physically
  implausible (:data:`KINEMATIC_BOUNDS`), or it is a vehicle that never moved while tracked (less than
  :data:`~.indicators.ORIENTED_M` at 1 m/s or more: the tracker takes a heading from motion, so such a
  footprint's orientation is only its image boxes' axis — tens of degrees off from an oblique view, and a
  4–12 m footprint turned that far reaches into the next lane), or its minimum lies at the first or last tick
  of either road user's track (the TTC was still falling when the track ended, or rising from where it began:
  the minimum itself was not observed, and a track's last velocity is its least supported). Listed apart with
  the reason; an engineer who finds it real after a look can confirm it.
* **conflict** — everything else: the conflict table, the rates and the agency's report.

The evidence, per road user (``first_`` / ``second_``):

* ``seen_gap_s``: seconds from the min-TTC tick to the nearest tick at which a camera saw the road user
  (the trajectories' ``cameras`` column is not empty there); 0 = seen at the minimum. Empty (NaN)
  when the trajectories do not say who was seen (a file without ``cameras``: imported trajectories);
  such flags are not put on "needs a look" for it, as nothing is known either way.
* ``seen_share``: the share of the road user's whole track at which a camera saw it. A track seen at
  less than :data:`MIN_SEEN_SHARE` of its steps is more interpolated than observed — on real and
  simulated footage alike that is a ghost (a few stray detections the tracker joined and bridged) or a
  track passed between road users — and its flags go on "needs a look".
* ``age_s``: how long the track had existed at the min-TTC tick (a track a few ticks old has no
  settled velocity).
* ``max_accel``: the largest |acceleration| (m/s²) over the conflict period ± ``seen_window_s``.
* ``max_yaw_rate``: the largest rate of turn of the direction of travel (deg/s), measured as the
  change of direction across one second (a tick-to-tick derivative is mostly velocity noise), the
  direction at each end averaged over 0.3 s (one glitching tick is no turn), on the ticks of the same
  span where the road user moves at least :data:`YAW_MIN_SPEED_MPS` (slower, the direction of travel
  is held, not measured). Pedestrians turn on the spot: no bound, reported only.

and for the pair ``under_threshold_s``: how long the TTC stayed at or below ``ttc_conflict_s``
(the conflict period, in ticks times the tick).

The bounds are physical, not fitted to any scene (each with its source in :data:`KINEMATIC_BOUNDS`):
a flag outside them rests on a track no real road user could have made.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from ._types import CATEGORY_NAMES, CYCLIST, PEDESTRIAN, VEHICLE, FloatArray
from .indicators import InteractionIndicators, RoadUserSeries
from .settings import ConflictSettings

#: A track seen by a camera at fewer than this share of its steps is more bridged than seen.
MIN_SEEN_SHARE: Final[float] = 0.5
#: The three lists, in the order pages show them.
LISTINGS: Final[tuple[str, ...]] = ("conflict", "needs_look", "overlap")
#: Below this speed (m/s) a direction of travel is held, not measured: no yaw rate there.
YAW_MIN_SPEED_MPS: Final[float] = 3.0
#: Below this speed (m/s) the direction of travel is too noisy to compare with the footprint's heading.
SLIP_MIN_SPEED_MPS: Final[float] = 2.0
#: The yaw rate is the change of direction across this many seconds, divided by it.
YAW_BASELINE_S: Final[float] = 1.0
#: ... with the direction at each end of that span averaged over this many seconds (a few ticks).
YAW_END_WINDOW_S: Final[float] = 0.3
#: Acceleration due to gravity (m/s²): with a tyre–road friction coefficient of at most 1 (dry
#: asphalt with ABS; wet roads 0.5–0.7), no road vehicle brakes, accelerates or corners harder than 1 g.
G_MPS2: Final[float] = 9.81


@dataclass(frozen=True)
class KinematicBounds:
    """What a road user of one conflict category can physically do.

    Attributes:
        max_speed_mps: speed, m/s.
        max_accel_mps2: |acceleration| along the path (braking or accelerating), m/s².
        min_turn_radius_m: radius of the tightest turn (vehicle centre), m; None: no yaw bound.
        max_lateral_mps2: lateral acceleration in a turn (``v * yaw_rate``), m/s².
        max_slip_deg: the largest angle between the direction of travel and the footprint's heading at
            :data:`SLIP_MIN_SPEED_MPS` or more, degrees; None: no bound (a pedestrian walks any way).
    """

    max_speed_mps: float
    max_accel_mps2: float
    min_turn_radius_m: float | None = None
    max_lateral_mps2: float = G_MPS2
    max_slip_deg: float | None = None

    def max_yaw_rate_deg_s(self, speed_mps: FloatArray) -> FloatArray:
        """(n,) the largest yaw rate (deg/s) at each speed: ``min(v / R_min, a_lat / v)``; inf without a bound."""
        v = np.maximum(np.asarray(speed_mps, dtype=np.float64), 1e-9)
        if self.min_turn_radius_m is None:
            return np.full(v.shape, np.inf)
        return np.degrees(np.minimum(v / self.min_turn_radius_m, self.max_lateral_mps2 / v))


#: Physical bounds per conflict category (index :data:`~._types.PEDESTRIAN`, ``CYCLIST``, ``VEHICLE``).
#:
#: * pedestrian: 7 m/s is a full sprint of a fit adult (walking 1.2–1.5 m/s, running 3–5 m/s; only
#:   trained sprinters pass 9 m/s); 6 m/s² is the start of a sprint (stopping from a walk takes 1–3 m/s²).
#: * cyclist: 15 m/s (54 km/h) is a racing cyclist's sprint on the flat; 6 m/s² is about the hardest
#:   a bicycle brakes before it pitches over (0.6 g); turning radius 2 m (a slow tight turn), 1 g lateral.
#: * vehicle: 40 m/s (144 km/h) at a signalised intersection is beyond any plausible approach speed;
#:   1 g along the path and across it (friction ≤ 1, above); the tightest turn is the AASHTO passenger
#:   car's minimum inside radius, 4.4 m (Green Book, Table 2-2; buses and trucks turn wider, so the
#:   bound is generous for them).
#: * sideways motion (vehicles and cyclists): a car's body slip angle stays within a few degrees in
#:   ordinary driving and passes 10–15° only at the limit of grip, short of a spin; a bicycle's wheels
#:   follow its frame. 30° leaves room for the error of a tracked heading; a track that moves at a larger
#:   angle to its own footprint is two road users (a standing car's track that a passing car took over
#:   keeps the standing car's heading: the pipeline leaves such steps' velocity as the positions move).
KINEMATIC_BOUNDS: Final[dict[int, KinematicBounds]] = {
    PEDESTRIAN: KinematicBounds(max_speed_mps=7.0, max_accel_mps2=6.0),
    CYCLIST: KinematicBounds(max_speed_mps=15.0, max_accel_mps2=6.0, min_turn_radius_m=2.0, max_slip_deg=30.0),
    VEHICLE: KinematicBounds(max_speed_mps=40.0, max_accel_mps2=G_MPS2, min_turn_radius_m=4.4, max_slip_deg=30.0),
}


def seen_gap_s(user: RoadUserSeries, t: FloatArray, i_min: int) -> float:
    """Seconds from tick ``i_min`` to the nearest tick of ``t`` (n,) where a camera saw ``user``; NaN if unknown.

    Unknown: the trajectories have no ``cameras`` column. Never seen in the interaction: inf.
    """
    if user.cameras is None:
        return float("nan")
    seen = np.array([isinstance(c, str) and c.strip() != "" for c in user.cameras], dtype=bool)
    if not seen.any():
        return float("inf")
    return float(np.min(np.abs(t[seen] - t[i_min])))


def _window_direction_deg(t: FloatArray, direction_deg: FloatArray, window_s: float) -> FloatArray:
    """(n,) the circular mean of ``direction_deg`` (n,) over the ticks within ``window_s / 2`` of each tick
    (narrower near the ends of the series, so that the window stays centred: a steady turn is not biased)."""
    rad = np.radians(direction_deg)
    c = np.r_[0.0, np.cumsum(np.cos(rad))]
    s = np.r_[0.0, np.cumsum(np.sin(rad))]
    half = np.minimum(np.minimum(window_s / 2.0, t - t[0]), t[-1] - t)
    lo = np.searchsorted(t, t - half - 1e-9, side="left")
    hi = np.searchsorted(t, t + half + 1e-9, side="right")
    out: FloatArray = np.degrees(np.arctan2(s[hi] - s[lo], c[hi] - c[lo]))
    return out


def yaw_rate_deg_s(
    t: FloatArray, direction_deg: FloatArray, baseline_s: float = YAW_BASELINE_S, end_window_s: float = YAW_END_WINDOW_S
) -> FloatArray:
    """(n,) |change of direction| across ``baseline_s`` centred on each tick, deg/s (NaN where the span is cut).

    ``t`` (n,) seconds, increasing; ``direction_deg`` (n,) degrees. The difference is wrapped to
    (-180, 180]: a turn of 350° one way is a turn of 10° the other. The direction at each end of the
    span is its circular mean over ``end_window_s``: one tick whose velocity glitches (a seam between two
    linked pieces of a track, a camera that starts to see it) is no turn.
    """
    n = len(t)
    out = np.full(n, np.nan)
    if n < 2:
        return out
    if end_window_s > 0:
        direction_deg = _window_direction_deg(t, direction_deg, end_window_s)
    lo = np.searchsorted(t, t - baseline_s / 2.0 - 1e-9, side="left")
    hi = np.searchsorted(t, t + baseline_s / 2.0 + 1e-9, side="right") - 1
    span = t[hi] - t[lo]
    ok = span >= 0.75 * baseline_s
    change = (direction_deg[hi] - direction_deg[lo] + 180.0) % 360.0 - 180.0
    out[ok] = np.abs(change[ok]) / span[ok]
    return out


def _span(ind: InteractionIndicators, period: tuple[int, int], margin_s: float) -> slice:
    """Ticks of the conflict period ± ``margin_s``."""
    lo = int(np.searchsorted(ind.t, ind.t[period[0]] - margin_s - 1e-9, side="left"))
    hi = int(np.searchsorted(ind.t, ind.t[period[1]] + margin_s + 1e-9, side="right"))
    return slice(lo, hi)


def _measured_yaw(user: RoadUserSeries, t: FloatArray) -> FloatArray:
    """(n,) yaw rate (deg/s) over 1 s, NaN where the road user is slower than :data:`YAW_MIN_SPEED_MPS`."""
    return np.where(user.speed >= YAW_MIN_SPEED_MPS, yaw_rate_deg_s(t, user.direction_deg), np.nan)


def _user_evidence(
    user: RoadUserSeries, ind: InteractionIndicators, span: slice, yaw: FloatArray
) -> tuple[float, float, float, float]:
    """``(seen_gap_s, age_s, max_accel, max_yaw_rate)`` of one road user (see the module docstring)."""
    accel = np.abs(user.accel[span])
    yaw = yaw[span]
    return (
        seen_gap_s(user, ind.t, ind.i_min),
        float(ind.t[ind.i_min] - user.track_start_s),
        float(np.nanmax(accel)) if np.isfinite(accel).any() else float("nan"),
        float(np.nanmax(yaw)) if np.isfinite(yaw).any() else float("nan"),
    )


def _implausible(user: RoadUserSeries, span: slice, yaw: FloatArray, role: str) -> list[str]:
    """Sentences for each bound ``user`` breaks over ``span`` (empty: plausible); ``yaw`` (n,) deg/s."""
    bounds = KINEMATIC_BOUNDS[user.category]
    name = f"the {role} road user ({user.cls} {user.track_id})"
    out = []
    speed = user.speed[span]
    if np.nanmax(speed, initial=0.0) > bounds.max_speed_mps:
        out.append(
            f"{name} moves at {np.nanmax(speed):.1f} m/s (a {CATEGORY_NAMES[user.category]} cannot "
            f"pass {bounds.max_speed_mps:g} m/s)"
        )
    accel = np.abs(user.accel[span])
    if np.nanmax(accel, initial=0.0) > bounds.max_accel_mps2:
        out.append(f"{name} changes speed at {np.nanmax(accel):.1f} m/s² (the bound is {bounds.max_accel_mps2:g} m/s²)")
    excess = (yaw - bounds.max_yaw_rate_deg_s(user.speed))[span]
    if np.isfinite(excess).any() and np.nanmax(excess) > 0:
        i = span.start + int(np.nanargmax(excess))
        out.append(
            f"{name} turns at {yaw[i]:.0f}°/s at {user.speed[i]:.1f} m/s (a "
            f"{CATEGORY_NAMES[user.category]} can turn at most "
            f"{bounds.max_yaw_rate_deg_s(user.speed[i : i + 1])[0]:.0f}°/s at that speed)"
        )
    slip = _slip_deg(user)[span]
    if bounds.max_slip_deg is not None and np.isfinite(slip).any() and np.nanmax(slip) > bounds.max_slip_deg:
        i = span.start + int(np.nanargmax(slip))
        out.append(
            f"{name} moves sideways: at {user.speed[i]:.1f} m/s it travels {slip[i - span.start]:.0f}° off its "
            f"footprint's heading (the bound is {bounds.max_slip_deg:g}°): likely a track that passed from one "
            "road user to another"
        )
    return out


def _slip_deg(user: RoadUserSeries) -> FloatArray:
    """(n,) degrees between the direction of travel and the footprint's heading at each tick, NaN below
    :data:`SLIP_MIN_SPEED_MPS` or without a heading."""
    if user.footprint is None:
        return np.full(len(user.speed), np.nan)
    off = np.abs((user.direction_deg - np.degrees(user.footprint.heading) + 180.0) % 360.0 - 180.0)
    return np.where(user.speed >= SLIP_MIN_SPEED_MPS, off, np.nan)


def _unsupported(user: RoadUserSeries, role: str, gap: float, window: float) -> list[str]:
    """Sentences for a road user not seen near the minimum, or on a track more bridged than seen."""
    out = []
    who = f"the {role} road user ({user.cls} {user.track_id})"
    if gap > window:
        when = (
            "at any time in the interaction"
            if not np.isfinite(gap)
            else f"within {window:g} s of the minimum (nearest {gap:.1f} s away)"
        )
        out.append(f"no camera saw {who} {when}: the track bridges a gap there")
    if user.track_seen_share < MIN_SEEN_SHARE:
        out.append(
            f"the track of {who} was seen by a camera at only {user.track_seen_share:.0%} of its steps (the rest "
            "bridged): likely a ghost or a track passed between road users"
        )
    return out


def _at_track_end(user: RoadUserSeries, role: str, t_min: float, tick: float) -> list[str]:
    """A sentence when the minimum TTC (at ``t_min`` s) is at the first or last tick of ``user``'s track (ticks
    ``tick`` s apart): the TTC was still falling when the track ended (or rising from where it began), so
    the minimum itself was not observed."""
    who = f"the {role} road user ({user.cls} {user.track_id})"
    if np.isfinite(user.track_end_s) and t_min >= user.track_end_s - tick / 2:
        return [f"the TTC was still falling when the track of {who} ended: its minimum was not observed"]
    if np.isfinite(user.track_start_s) and t_min <= user.track_start_s + tick / 2:
        return [f"the TTC is lowest where the track of {who} begins: its minimum was not observed"]
    return []


def flag_support(ind: InteractionIndicators, period: tuple[int, int], settings: ConflictSettings) -> dict[str, Any]:
    """The evidence columns, ``listing`` and ``reason`` of one flag (see the module docstring).

    Args:
        ind: the interaction's indicators; ``period``: its conflict period ``(i0, i1)`` (tick indices).
        settings: ``seen_window_s`` is the window around the minimum and the margin of the spans.

    Returns:
        ``{first_seen_gap_s, …, under_threshold_s, listing, reason}``; ``reason`` is ``""`` for a conflict.
    """
    window = settings.seen_window_s
    span = _span(ind, period, window)
    row: dict[str, Any] = {}
    reasons = []
    if ind.min_ttc <= 0.0:
        reasons.append("the footprints overlap (TTC 0): a collision or a tracking error, see the video")
    elif ind.min_ttc <= settings.contact_ttc_s:
        reasons.append(
            f"the footprints come within {ind.min_ttc:.2f} s of touching (at most {settings.contact_ttc_s:g} s: "
            "closer than the tracks can resolve): a collision or a tracking error, see the video"
        )
    tick = float(np.median(np.diff(ind.t))) if len(ind.t) > 1 else 0.0
    for role, user in (("first", ind.first), ("second", ind.second)):
        reasons += _at_track_end(user, role, float(ind.t[ind.i_min]), tick)
        yaw = _measured_yaw(user, ind.t)
        gap, age, accel, max_yaw = _user_evidence(user, ind, span, yaw)
        row |= {
            f"{role}_seen_share": user.track_seen_share,
            f"{role}_seen_gap_s": gap,
            f"{role}_age_s": age,
            f"{role}_max_accel": accel,
            f"{role}_max_yaw_rate": max_yaw,
        }
        reasons += _unsupported(user, role, gap, window) + _implausible(user, span, yaw, role)
        # Only our own tracks say how a heading was found (the cameras column is theirs); an imported file's
        # headings are taken as measured, as its gaps are (nothing is known either way).
        if not user.oriented and user.cameras is not None:
            reasons.append(
                f"the {role} road user ({user.cls} {user.track_id}) never moved while tracked: its footprint's "
                "orientation is a guess from its image boxes, and the TTC depends on it"
            )
    row["under_threshold_s"] = float(ind.t[period[1]] - ind.t[period[0]]) + tick
    listing = "overlap" if ind.min_ttc <= settings.contact_ttc_s else ("needs_look" if reasons else "conflict")
    row["listing"], row["reason"] = listing, "; ".join(reasons)
    return row


__all__ = ["KINEMATIC_BOUNDS", "LISTINGS", "KinematicBounds", "flag_support", "seen_gap_s", "yaw_rate_deg_s"]
