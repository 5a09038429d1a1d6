"""SSAM 3.0's conflict listing: our conflicts in the columns, labels and order that SSAM itself exports.

The Surrogate Safety Assessment Model's open-source release (FHWA, github.com/OSADP/SSAM) exports the
conflicts of its Conflicts tab (``SSAM3/SSAMAPP/Dlg_Conflicts.cpp``, ``OnBnClickedButtonExport``) as one
header row of ``Conflict::MEASURE_LABEL`` (``SSAMDLL/src/Conflict.cpp``: 44 labels, :data:`SSAM_LABELS`),
then one row per conflict of ``Conflict::GetValueString`` — floats with 2 decimals, ids as integers, the
type as ``Conflict::CONFLICT_TYPE_LABEL`` (``unclassified``, ``crossing``, ``rear end``, ``lane change``).
The derived measures follow ``SSAMDLL/src/Event.cpp`` (``Event::CalcMeasures``):

* **Heading** of each road user: the direction from its conflict start point (CSP) to its end point (CEP),
  degrees in ``[0, 360)``, 0 = east, counter-clockwise (the plan's axes); when it did not move between them,
  its footprint's heading (SSAM: the vector from its rear to its front).
* **ConflictAngle** = second's heading − first's, wrapped to ``[−180, 180]``; **ClockAngle** its clock
  reading ``6 − angle / 30`` as ``h:mm`` (0° → ``6:00``, 90° → ``3:00``, ±180° → ``12:00``).
* **PostCrashV / PostCrashHeading / DeltaV**: a hypothetical perfectly inelastic collision at the conflict
  start, the road users moving along their headings at their speeds (``VMinTTC``) with masses proportional
  to their footprint areas (length × width): ``v_pc = (m₁v₁ + m₂v₂)/(m₁ + m₂)``, ``DeltaV_i = |v_pc − v_i|``,
  ``MaxDeltaV`` the larger.

What the listing takes from our own measures (``docs/measures.md``): ``tMinTTC`` (study clock, s), ``xMinPET,
yMinPET`` our conflict point ``x, y`` (``zMinPET`` 0: a plan), ``TTC, PET, MaxS, DeltaS, DR, MaxD``, the
CSP/CEP points, and ``VMinTTC`` = each road user's speed at the minimum TTC. Metric (SSAM's metric units: m,
m/s, m/s²). We have no links or lanes: ``Link`` and ``Lane`` are 0, SSAM's "no link information".
``P(UEA), mTTC, mPET`` are left empty (SSAM writes 1.00, 99.00, 99.00 when they are not computed; a 99 s
mTTC would read as a real value). A missing PET (no encroachment within the window) is empty.

**Types.** SSAM has four. Ours map onto them where they mean the same (``rear_end``, ``crossing``,
``lane_change``, ``unclassified``); a type SSAM does not have (``pedestrian``, ``head_on``,
``sideswipe_opposite``, ``left_turn``) gets the type SSAM's own rule gives from the conflict angle (SSAM 3's
default thresholds, ``SSAMDLL/include/SSAM.h``: rear end below 30°, crossing above 80°, lane change between),
so that every row is one of SSAM's four. After SSAM's 44 columns, :data:`EXTRA_LABELS` keep what SSAM has no
place for: ``Pedestrian`` (1 when a pedestrian is involved), ``SourceType`` (our type), ``ConflictID`` (our
id), ``FirstTrack, SecondTrack`` (our track ids, which may be text) and the two classes.

Every function here is pure (a table in, a table out); the app fills the footprints from the tracks.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from typing import IO, Any

import numpy as np
import pandas as pd

from ..spreadsheet import spreadsheet_safe, text_id

#: ``Conflict::MEASURE_LABEL`` of SSAM 3 (``SSAMDLL/src/Conflict.cpp``), in its order.
SSAM_LABELS = (
    "trjFile",
    "tMinTTC",
    "xMinPET",
    "yMinPET",
    "zMinPET",
    "TTC",
    "PET",
    "MaxS",
    "DeltaS",
    "DR",
    "MaxD",
    "MaxDeltaV",
    "ConflictAngle",
    "ClockAngle",
    "ConflictType",
    "PostCrashV",
    "PostCrashHeading",
    "FirstVID",
    "FirstLink",
    "FirstLane",
    "FirstLength",
    "FirstWidth",
    "FirstHeading",
    "FirstVMinTTC",
    "FirstDeltaV",
    "xFirstCSP",
    "yFirstCSP",
    "xFirstCEP",
    "yFirstCEP",
    "SecondVID",
    "SecondLink",
    "SecondLane",
    "SecondLength",
    "SecondWidth",
    "SecondHeading",
    "SecondVMinTTC",
    "SecondDeltaV",
    "xSecondCSP",
    "ySecondCSP",
    "xSecondCEP",
    "ySecondCEP",
    "P(UEA)",
    "mTTC",
    "mPET",
)
#: ``Conflict::CONFLICT_TYPE_LABEL``, indexed by SSAM's ``CONFLICT_TYPE`` enum.
SSAM_TYPE_LABELS = ("unclassified", "crossing", "rear end", "lane change")
#: Our columns after SSAM's: what its listing has no place for.
EXTRA_LABELS = ("Pedestrian", "SourceType", "ConflictID", "FirstTrack", "SecondTrack", "FirstClass", "SecondClass")
LISTING_LABELS = SSAM_LABELS + EXTRA_LABELS
#: SSAM 3's default angle thresholds (``SSAM::DEFAULT_REARENDANGLE``, ``DEFAULT_CROSSINGANGLE``), degrees.
REAR_END_MAX_DEG = 30.0
CROSSING_MIN_DEG = 80.0
#: Our types that are SSAM's, as SSAM labels them.
SAME_TYPES = {
    "rear_end": "rear end",
    "crossing": "crossing",
    "lane_change": "lane change",
    "unclassified": "unclassified",
}
#: The columns each row needs from the tracks (at the conflict start): footprint and its heading (deg).
TRACK_COLUMNS = (
    "first_length",
    "first_width",
    "first_heading_deg",
    "second_length",
    "second_width",
    "second_heading_deg",
)
_INTEGER_LABELS = ("FirstVID", "FirstLink", "FirstLane", "SecondVID", "SecondLink", "SecondLane", "Pedestrian")
#: A CSP→CEP displacement shorter than this (m) has no direction: the footprint's heading is used.
STILL_M = 1e-6


def integer_ids(track_ids: Sequence[str]) -> dict[str, int]:
    """Integer ids for peer tools (SSAM's VIDs, Traffic Intelligence's object ids): ours when every one is an
    integer and they stay distinct, else 1, 2, … in the given order."""
    if all(t.lstrip("-").isdigit() for t in track_ids) and len({int(t) for t in track_ids}) == len(track_ids):
        return {t: int(t) for t in track_ids}
    return {t: k + 1 for k, t in enumerate(track_ids)}


def ssam_type(source_type: str, conflict_angle_deg: float) -> str:
    """SSAM's label for one of our types: the same type where SSAM has it, else SSAM's angle rule
    (``|angle|`` < 30° rear end, > 80° crossing, else lane change; ``unclassified`` without an angle)."""
    if source_type in SAME_TYPES:
        return SAME_TYPES[source_type]
    if not math.isfinite(conflict_angle_deg):
        return "unclassified"
    size = abs(conflict_angle_deg)
    if size < REAR_END_MAX_DEG:
        return "rear end"
    return "crossing" if size > CROSSING_MIN_DEG else "lane change"


def heading_deg(dx: float, dy: float, footprint_deg: float) -> float:
    """SSAM's heading (deg in ``[0, 360)``): of the displacement ``(dx, dy)`` (m) from CSP to CEP, or of the
    footprint (``footprint_deg``) when the displacement is shorter than :data:`STILL_M` or unknown (NaN)."""
    if math.isfinite(dx) and math.isfinite(dy) and math.hypot(dx, dy) >= STILL_M:
        angle = math.degrees(math.atan2(dy, dx))
    else:
        angle = footprint_deg
    return angle % 360.0 if math.isfinite(angle) else math.nan


def conflict_angle_deg(first_heading: float, second_heading: float) -> float:
    """SSAM's ConflictAngle: ``second − first`` wrapped to ``[−180, 180]`` (deg)."""
    angle = second_heading - first_heading
    if angle > 180.0:
        angle -= 360.0
    elif angle < -180.0:
        angle += 360.0
    return angle


def clock_angle(angle_deg: float) -> str:
    """SSAM's ClockAngle of a conflict angle (deg): ``6 − angle/30`` o'clock as ``h:mm``; "" without one."""
    if not math.isfinite(angle_deg):
        return ""
    clock = 6.0 - angle_deg / 30.0
    if 0.0 <= clock < 1.0:
        clock += 12.0
    hours = math.floor(clock)
    minutes = min(int(60.0 * (clock - hours) + 0.5), 59)
    return f"{hours}:{minutes:02d}"


def crash_velocities(
    speeds: tuple[float, float], headings_deg: tuple[float, float], areas: tuple[float, float]
) -> tuple[float, float, float, float]:
    """SSAM's hypothetical inelastic collision: ``(PostCrashV, PostCrashHeading, FirstDeltaV, SecondDeltaV)``.

    Args:
        speeds: each road user's speed (m/s), moving along its heading.
        headings_deg: the two headings (deg).
        areas: footprint areas (m²), SSAM's surrogate masses; both 0 gives a post-crash velocity of 0.

    Returns:
        The common velocity after the crash (m/s) and its heading (deg in ``[0, 360)``), and each road user's
        change of velocity (m/s); NaN where an input is unknown.
    """
    v = [
        np.array([s * math.cos(math.radians(h)), s * math.sin(math.radians(h))])
        for s, h in zip(speeds, headings_deg, strict=True)
    ]
    mass = areas[0] + areas[1]
    crash = (areas[0] * v[0] + areas[1] * v[1]) / mass if mass > 0 else np.zeros(2)
    post_heading = math.degrees(math.atan2(float(crash[1]), float(crash[0]))) % 360.0
    return (
        float(np.hypot(*crash)),
        post_heading if np.all(np.isfinite(crash)) else math.nan,
        float(np.hypot(*(crash - v[0]))),
        float(np.hypot(*(crash - v[1]))),
    )


def _number(row: Mapping[str, Any], name: str) -> float:
    value = row.get(name)
    try:
        number = float(value) if value is not None and value != "" else math.nan
    except (TypeError, ValueError):
        return math.nan
    return number


def _listing_row(row: Mapping[str, Any], trj_file: str, ids: Mapping[str, int]) -> dict[str, object]:
    first, second = str(row["first_id"]), str(row["second_id"])
    points = {
        name: _number(row, name)
        for name in (
            "first_csp_x",
            "first_csp_y",
            "first_cep_x",
            "first_cep_y",
            "second_csp_x",
            "second_csp_y",
            "second_cep_x",
            "second_cep_y",
        )
    }
    headings = tuple(
        heading_deg(
            points[f"{who}_cep_x"] - points[f"{who}_csp_x"],
            points[f"{who}_cep_y"] - points[f"{who}_csp_y"],
            _number(row, f"{who}_heading_deg"),
        )
        for who in ("first", "second")
    )
    angle = conflict_angle_deg(headings[0], headings[1])
    speeds = (_number(row, "first_speed"), _number(row, "second_speed"))
    sizes = {name: _number(row, name) for name in TRACK_COLUMNS if not name.endswith("heading_deg")}
    areas = (sizes["first_length"] * sizes["first_width"], sizes["second_length"] * sizes["second_width"])
    post_v, post_heading, first_dv, second_dv = crash_velocities(speeds, (headings[0], headings[1]), areas)
    classes = (str(row.get("first_class") or ""), str(row.get("second_class") or ""))
    source_type = str(row.get("conflict_type") or "")
    return {
        "trjFile": trj_file,
        "tMinTTC": _number(row, "t_min_ttc"),
        "xMinPET": _number(row, "x"),
        "yMinPET": _number(row, "y"),
        "zMinPET": 0.0,
        "TTC": _number(row, "ttc"),
        "PET": _number(row, "pet"),
        "MaxS": _number(row, "max_s"),
        "DeltaS": _number(row, "delta_s"),
        "DR": _number(row, "dr"),
        "MaxD": _number(row, "max_d"),
        "MaxDeltaV": max(first_dv, second_dv) if math.isfinite(first_dv + second_dv) else math.nan,
        "ConflictAngle": angle,
        "ClockAngle": clock_angle(angle),
        "ConflictType": ssam_type(source_type, angle),
        "PostCrashV": post_v,
        "PostCrashHeading": post_heading,
        "FirstVID": ids[first],
        "FirstLink": 0,
        "FirstLane": 0,
        "FirstLength": sizes["first_length"],
        "FirstWidth": sizes["first_width"],
        "FirstHeading": headings[0],
        "FirstVMinTTC": speeds[0],
        "FirstDeltaV": first_dv,
        "xFirstCSP": points["first_csp_x"],
        "yFirstCSP": points["first_csp_y"],
        "xFirstCEP": points["first_cep_x"],
        "yFirstCEP": points["first_cep_y"],
        "SecondVID": ids[second],
        "SecondLink": 0,
        "SecondLane": 0,
        "SecondLength": sizes["second_length"],
        "SecondWidth": sizes["second_width"],
        "SecondHeading": headings[1],
        "SecondVMinTTC": speeds[1],
        "SecondDeltaV": second_dv,
        "xSecondCSP": points["second_csp_x"],
        "ySecondCSP": points["second_csp_y"],
        "xSecondCEP": points["second_cep_x"],
        "ySecondCEP": points["second_cep_y"],
        "P(UEA)": math.nan,
        "mTTC": math.nan,
        "mPET": math.nan,
        "Pedestrian": int("person" in classes or source_type == "pedestrian"),
        "SourceType": source_type,
        "ConflictID": str(row.get("conflict_id") or ""),
        "FirstTrack": first,
        "SecondTrack": second,
        "FirstClass": classes[0],
        "SecondClass": classes[1],
    }


def ssam_listing(conflicts: pd.DataFrame, *, trj_file: str, ids: Mapping[str, int] | None = None) -> pd.DataFrame:
    """The SSAM listing of a conflicts table, one row per conflict in the table's order.

    Args:
        conflicts: our conflicts (the contract's columns; the extra columns ``first_speed, second_speed`` and
            CSP/CEP where known) plus :data:`TRACK_COLUMNS` from the tracks (NaN or absent: unknown).
        trj_file: the source file named in SSAM's ``trjFile`` column.
        ids: integer ids of our track ids (default :func:`integer_ids` of the tracks in the table).

    Returns:
        :data:`LISTING_LABELS` columns; the ids, links, lanes and ``Pedestrian`` integers, the type labels and
        ``ClockAngle`` text, every other measure a float (NaN: unknown).
    """
    rows = conflicts.to_dict("records")
    if ids is None:
        names = dict.fromkeys(str(r[k]) for r in rows for k in ("first_id", "second_id"))
        ids = integer_ids(list(names))
    table = pd.DataFrame([_listing_row(r, trj_file, ids) for r in rows], columns=list(LISTING_LABELS))
    return table.astype(dict.fromkeys(_INTEGER_LABELS, "int64"))


def write_ssam_listing(listing: pd.DataFrame, target: IO[str]) -> None:
    """Write the listing as SSAM does (one header row, floats with 2 decimals, an unknown value empty), its
    text cells spreadsheet-safe and ``ConflictID`` as :func:`core.spreadsheet.text_id` (:mod:`core.spreadsheet`)."""
    safe = spreadsheet_safe(listing.assign(ConflictID=listing["ConflictID"].map(text_id)))
    buffer = io.StringIO()
    safe.to_csv(buffer, index=False, float_format="%.2f", lineterminator="\n")
    target.write(buffer.getvalue())
