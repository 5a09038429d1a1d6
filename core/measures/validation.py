"""Checks of a trajectories table, and the columns built from it.

Every check names the rows concerned. What makes the numbers meaningless is an error (raised
together, so a user fixes the file once); what the analysis can work around is a warning kept
on the result. Implausible speeds and velocity/heading mismatches are errors when they concern
at least ``unit_error_share`` of a category's tracks (the file's units or conventions are
wrong: feet, pixels, km/h, compass bearings) and warnings when a few tracks are affected (a
jogger, a tracking glitch).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd
from pandas.api.types import is_numeric_dtype

from ..tracking.trajectories import NUMERIC_COLUMNS, REQUIRED_COLUMNS
from ._types import (
    CATEGORY_NAMES,
    CLASS_ALIASES,
    CLASS_CATEGORY,
    DEFAULT_SIZE_M,
    VEHICLE,
    AnyArray,
    FloatArray,
    IntArray,
)
from .kinematics import hold_heading, resample_tracks, runs, smooth_derivative, wrap_deg
from .problems import Problem, TrajectoryError, listing, where

FEET_PER_METRE = 3.2808
#: At most this many line numbers are kept on a :class:`Problem` (messages list 10).
MAX_KEPT_LINES = 1000


@dataclass(frozen=True)
class TrajectoryChecks:
    """Thresholds of the plausibility checks.

    Attributes:
        max_speed_mps: (pedestrian, cyclist, vehicle) speeds that no road user of the category
            keeps up at an intersection; 4 m/s is a run, 60 m/s is 216 km/h. A walker at
            1.4 m/s reads 4.6 in feet per second, a car at 12 m/s reads hundreds in pixels.
        sustained_s: how long a speed must stay above the limit to count (seconds), so that a
            single jump of the tracker is not reported as a unit problem.
        unit_error_share: share of a category's tracks that must be implausible for an error.
        grid_tolerance: timestamps within this fraction of ``dt`` of a common clock tick are on
            the clock; otherwise tracks are resampled onto it (with a warning).
        velocity_ratio_max: a track whose speed from positions and speed from ``vx, vy`` differ by
            more than this factor (median over its moving rows) has velocities in other units.
        heading_max_deg: a moving vehicle whose ``heading_deg`` is off its direction of travel by
            more than this (median) has headings in another convention (e.g. compass bearings).
        strict: every warning is an error.
    """

    max_speed_mps: tuple[float, float, float] = (4.0, 15.0, 60.0)
    sustained_s: float = 1.0
    unit_error_share: float = 0.5
    grid_tolerance: float = 0.25
    velocity_ratio_max: float = 1.5
    heading_max_deg: float = 30.0
    strict: bool = False


def check_required_columns(df: pd.DataFrame) -> None:
    """Raise :class:`TrajectoryError` naming the required columns that ``df`` (lower-case names) lacks."""
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise TrajectoryError(
            [
                Problem(
                    "missing_columns",
                    f"Missing required column(s): {', '.join(missing)}. "
                    f"A trajectories file needs {', '.join(REQUIRED_COLUMNS)}.",
                )
            ]
        )


def check_and_build(df: pd.DataFrame, *, checks: TrajectoryChecks, line_offset: int, unit: str) -> dict[str, Any]:
    """Validate ``df`` (lower-case column names, at least the required ones, > 0 rows).

    In turn: the values (numbers, ids, classes, sizes), time order within each track, one class per
    track and no single-point tracks, the common clock (resampling onto it when needed), the
    derived columns, and the plausibility of speeds, velocities and headings. Each stage raises
    what it found before the next one starts.

    Returns:
        The keyword arguments of :class:`~.trajectories.Trajectories`.

    Raises:
        TrajectoryError: every error found.
    """
    line = np.arange(len(df), dtype=np.int64) + line_offset
    warnings: list[Problem] = []
    num, labels = _parse(df, line, unit)
    order = _time_order(num["t"], labels, line, unit)
    table = _tracks(df, num, labels, order, line, unit, warnings)
    table, dt, t0, step = _on_common_clock(table, checks, unit, warnings)
    derived, speed = _derive_columns(table, dt, unit, warnings)
    _plausibility(table, speed, derived, checks, unit, warnings)
    cols = table.cols
    frame = np.rint(cols["frame"]).astype(np.int64) if "frame" in cols else step.copy()
    return {
        "track_ids": table.track_ids,
        "track_class": table.track_class,
        "track_category": table.track_category,
        "starts": table.starts,
        "track": table.track,
        "t": cols["t"],
        "step": step,
        "frame": frame,
        "x": cols["x"],
        "y": cols["y"],
        "vx": cols["vx"],
        "vy": cols["vy"],
        "speed": speed,
        "accel": cols["accel"],
        "heading_deg": np.asarray(wrap_deg(cols["heading_deg"])),
        "length": cols["length"],
        "width": cols["width"],
        "line": table.line,
        "dt": dt,
        "t0": t0,
        "cameras": table.cameras,
        "warnings": tuple(warnings),
    }


@dataclass(frozen=True)
class _Labels:
    """The file's ids and classes, factorized (N rows in file order).

    Attributes:
        id_codes: (N,) index into ``id_uniques`` (-1: empty). id_uniques: (K,) the distinct ids.
        cls_codes: (N,) index into ``names`` (-1: empty). names: the distinct classes, lower-case,
            other tools' names mapped to ours (:data:`~._types.CLASS_ALIASES`).
    """

    id_codes: IntArray
    id_uniques: AnyArray
    cls_codes: IntArray
    names: list[str]


@dataclass(frozen=True)
class _Table:
    """The rows kept (N rows sorted by track then time, K tracks), as they are being built: ``cols``
    (N,) per numeric column (:func:`_derive_columns` adds the missing ones), ``track`` (N,) index,
    ``starts`` (K + 1,) offsets, ``line`` (N,) source lines, ``cameras`` (N,) or None, and per track
    (K,) ``track_ids``, ``track_class``, ``track_category``."""

    cols: dict[str, FloatArray]
    track: IntArray
    starts: IntArray
    line: IntArray
    cameras: AnyArray | None
    track_ids: AnyArray
    track_class: AnyArray
    track_category: IntArray


def _parse(df: pd.DataFrame, line: IntArray, unit: str) -> tuple[dict[str, FloatArray], _Labels]:
    """The numeric columns present (N,) each and the labels; raises every value that is unusable."""
    errors: list[Problem] = []
    num = _numbers(df, line, unit, errors)
    labels = _labels(df, line, unit, errors)
    for col in ("length", "width"):
        if col in num and (num[col] < 0).any():
            errors.append(_rows("negative_size", f"Column {col} is negative at", line[num[col] < 0], unit))
    if errors:
        raise TrajectoryError(errors)
    return num, labels


def _numbers(df: pd.DataFrame, line: IntArray, unit: str, errors: list[Problem]) -> dict[str, FloatArray]:
    """Each numeric column present as (N,) float64; text and missing values are added to ``errors``."""
    num: dict[str, FloatArray] = {}
    for col in NUMERIC_COLUMNS:
        if col not in df.columns:
            continue
        raw = df[col]
        values = raw if is_numeric_dtype(raw) else pd.to_numeric(raw, errors="coerce")
        arr = np.asarray(values, dtype=np.float64)
        text = np.asarray(pd.isna(values)) & np.asarray(raw.notna())
        if text.any():
            errors.append(_rows("non_numeric", f"Column {col} has text that is not a number at", line[text], unit))
        bad = ~np.isfinite(arr) & ~text
        if bad.any():
            errors.append(_rows("nan", f"Column {col} is empty, NaN or infinite at", line[bad], unit))
        num[col] = arr
    return num


def _labels(df: pd.DataFrame, line: IntArray, unit: str, errors: list[Problem]) -> _Labels:
    """Ids and classes factorized; empty ids and unknown classes are added to ``errors``."""
    id_codes, id_uniques = pd.factorize(df["track_id"])
    if (id_codes < 0).any():
        errors.append(_rows("nan", "Column track_id is empty at", line[id_codes < 0], unit))
    cls_codes, cls_uniques = pd.factorize(df["class"])
    names = [CLASS_ALIASES.get(str(c).strip().lower(), str(c).strip().lower()) for c in cls_uniques]
    unknown = np.array([name not in CLASS_CATEGORY for name in names] + [True])[cls_codes]
    if unknown.any():
        found = sorted({str(cls_uniques[c]) if c >= 0 else "(empty)" for c in cls_codes[unknown]})
        errors.append(
            _rows(
                "unknown_class",
                f"Unknown class {listing(found)} (expected one of {', '.join(CLASS_CATEGORY)}) at",
                line[unknown],
                unit,
            )
        )
    return _Labels(id_codes.astype(np.int64), np.asarray(id_uniques), cls_codes.astype(np.int64), names)


def _time_order(t: FloatArray, labels: _Labels, line: IntArray, unit: str) -> IntArray:
    """(N,) row order by track, file order within a track; raises a time that goes backwards or
    repeats within a track in file order (sorting would hide a clock fault)."""
    order = np.argsort(labels.id_codes, kind="stable")
    t, codes = t[order], labels.id_codes[order]
    same = codes[1:] == codes[:-1]
    dt_rows = np.diff(t)
    errors: list[Problem] = []
    for mask, code, what in (
        (same & (dt_rows < 0), "time_backwards", "goes backwards"),
        (same & (dt_rows == 0), "duplicate_time", "repeats"),
    ):
        if mask.any():
            ids = listing(np.unique(labels.id_uniques[codes[1:][mask]]))
            errors.append(
                _rows(
                    code,
                    f"Time {what} within track(s) {ids}: t is not greater than the track's previous row at",
                    line[order][1:][mask],
                    unit,
                )
            )
    if errors:
        raise TrajectoryError(errors)
    return order


def _track_classes(labels: _Labels, warnings: list[Problem]) -> IntArray:
    """(K,) index into ``labels.names`` of each track's class: the most frequent one when a tracker
    re-labels a road user (with a warning naming the tracks)."""
    n_tracks, n_cls = len(labels.id_uniques), len(labels.names)
    flat = labels.id_codes * n_cls + labels.cls_codes
    counts = np.bincount(flat, minlength=n_tracks * n_cls).reshape(n_tracks, n_cls)
    mixed = np.flatnonzero((counts > 0).sum(axis=1) > 1)
    if len(mixed):
        warnings.append(
            Problem(
                "class_changes",
                f"The class changes within track(s) "
                f"{listing(labels.id_uniques[mixed])}; each takes its most frequent class.",
                tracks=tuple(str(v) for v in labels.id_uniques[mixed]),
            )
        )
    return np.asarray(counts.argmax(axis=1), dtype=np.int64)


def _tracks(
    df: pd.DataFrame,
    num: dict[str, FloatArray],
    labels: _Labels,
    order: IntArray,
    line: IntArray,
    unit: str,
    warnings: list[Problem],
) -> _Table:
    """The rows in ``order`` without the single-point tracks (a warning names them), per track
    their class; raises when no track is left."""
    track_cls = _track_classes(labels, warnings)
    rows_per_track = np.bincount(labels.id_codes, minlength=len(labels.id_uniques))
    single = np.flatnonzero(rows_per_track == 1)
    if len(single):
        warnings.append(
            _rows(
                "single_point",
                f"Track(s) {listing(labels.id_uniques[single])} have a single point and are left out of the analysis:",
                line[np.isin(labels.id_codes, single)],
                unit,
            )
        )
    keep_track = rows_per_track > 1
    order = order[keep_track[labels.id_codes[order]]]
    if len(order) == 0:
        raise TrajectoryError([*warnings, Problem("no_tracks", "No track has two or more points.")])
    track_class = np.array([labels.names[c] for c in track_cls[keep_track]], dtype=object)
    return _Table(
        cols={c: v[order] for c, v in num.items()},
        track=(np.cumsum(keep_track) - 1)[labels.id_codes[order]].astype(np.int64),
        starts=np.concatenate([[0], np.cumsum(rows_per_track[keep_track])]).astype(np.int64),
        line=line[order],
        cameras=df["cameras"].to_numpy(dtype=object)[order] if "cameras" in df.columns else None,
        track_ids=labels.id_uniques[keep_track],
        track_class=track_class,
        track_category=np.array([CLASS_CATEGORY[c] for c in track_class], dtype=np.int64),
    )


def _on_common_clock(
    table: _Table, checks: TrajectoryChecks, unit: str, warnings: list[Problem]
) -> tuple[_Table, float, float, IntArray]:
    """``(table, dt, t0, step)``: the common clock (the usual time step, ticks from the earliest
    time) and each row's (N,) tick. When timestamps are off the clock or two rows of a track fall
    on one tick, every track is resampled onto it (linear interpolation; ``frame`` is dropped and
    becomes the tick) and a warning says so."""
    t = table.cols["t"]
    dt, t0 = common_clock(t, table.track)
    step = np.rint((t - t0) / dt).astype(np.int64)
    off = np.abs(t - (t0 + step * dt)) > checks.grid_tolerance * dt
    collide = (np.diff(step) == 0) & (np.diff(table.track) == 0)
    if not (off.any() or collide.any()):
        return table, dt, t0, step
    warnings.append(
        _rows(
            "resampled",
            f"Timestamps are not on a common {dt:.4g} s clock (e.g. at",
            table.line[off],
            unit,
            tail="); every track was resampled onto it by linear interpolation.",
        )
    )
    interp = {c: v for c, v in table.cols.items() if c not in ("t", "frame")}
    step, starts, src, interp = resample_tracks(t, interp, table.starts, t0=t0, dt=dt)
    resampled = replace(
        table,
        cols={**interp, "t": np.asarray(t0 + step * dt, dtype=np.float64)},
        starts=starts,
        track=np.repeat(np.arange(len(starts) - 1), np.diff(starts)).astype(np.int64),
        line=table.line[src],
        cameras=table.cameras[src] if table.cameras is not None else None,
    )
    return resampled, dt, t0, step


#: How each derived column is made, for the warning that says so.
_DERIVED_HOW = {
    "vx, vy": "vx, vy by Savitzky–Golay differentiation of x, y over 1 s",
    "heading_deg": "heading_deg from the direction of travel",
    "accel": "accel by Savitzky–Golay differentiation of the speed",
    "length": "length from the class",
    "width": "width from the class",
}


def _derive_columns(table: _Table, dt: float, unit: str, warnings: list[Problem]) -> tuple[list[str], FloatArray]:
    """Fill in the columns the file lacks (into ``table.cols``) and return their names and the (N,)
    speed ``hypot(vx, vy)`` (m/s); a file's ``speed`` column is only compared with it."""
    cols, starts = table.cols, table.starts
    derived: list[str] = []
    if "vx" not in cols or "vy" not in cols:
        derived.append("vx, vy")
        cols["vx"] = smooth_derivative(cols["x"], starts, dt=dt, deriv=1)
        cols["vy"] = smooth_derivative(cols["y"], starts, dt=dt, deriv=1)
    speed = np.hypot(cols["vx"], cols["vy"])
    if "speed" in cols and "vx, vy" not in derived:
        differ = np.abs(cols["speed"] - speed) > 0.5 + 0.1 * speed
        if differ.mean() > 0.01:
            warnings.append(
                _rows(
                    "speed_mismatch",
                    "Column speed disagrees with hypot(vx, vy) (vx, vy are used) at",
                    table.line[differ],
                    unit,
                )
            )
    if "heading_deg" not in cols:
        derived.append("heading_deg")
        cols["heading_deg"] = np.degrees(hold_heading(cols["vx"], cols["vy"], starts))
    if "accel" not in cols:
        derived.append("accel")
        cols["accel"] = smooth_derivative(speed, starts, dt=dt, deriv=1)
    _fill_sizes(table, derived, unit, warnings)
    if derived:
        warnings.append(
            Problem(
                "derived_columns",
                f"Column(s) {', '.join(derived)} were missing and were derived: "
                + "; ".join(_DERIVED_HOW[d] for d in derived)
                + ".",
            )
        )
    return derived, speed


def _fill_sizes(table: _Table, derived: list[str], unit: str, warnings: list[Problem]) -> None:
    """``length, width`` from the class where the file has none (added to ``derived``) or a 0 (a warning)."""
    cols = table.cols
    for col, which in (("length", 0), ("width", 1)):
        default = np.array([DEFAULT_SIZE_M[c][which] for c in table.track_class])[table.track]
        if col not in cols:
            derived.append(col)
            cols[col] = default
        elif (cols[col] == 0).any():
            zero = cols[col] == 0
            warnings.append(
                _rows("zero_size", f"Column {col} is 0 (the class's usual size is used) at", table.line[zero], unit)
            )
            cols[col] = np.where(zero, default, cols[col])


def _plausibility(
    table: _Table,
    speed: FloatArray,
    derived: list[str],
    checks: TrajectoryChecks,
    unit: str,
    warnings: list[Problem],
) -> None:
    """Speeds, velocities against positions and headings against travel (not for derived columns):
    errors raised with every warning when ``checks.strict``, warnings added to ``warnings``."""
    cols, t, track, line = table.cols, table.cols["t"], table.track, table.line
    category, ids = table.track_category, table.track_ids
    problems = _speed_checks(speed, t, table.starts, track, category, ids, line, checks, unit)
    if "vx, vy" not in derived:
        problems += _velocity_check(cols["x"], cols["y"], t, speed, track, category, ids, line, checks, unit)
    if "heading_deg" not in derived:
        problems += _heading_check(cols, speed, track, category, ids, line, checks, unit)
    errors: list[Problem] = []
    for is_error, problem in problems:
        (errors if is_error else warnings).append(problem)
    if checks.strict:
        errors += warnings
    if errors:
        raise TrajectoryError(errors)


def common_clock(t: FloatArray, track: IntArray) -> tuple[float, float]:
    """``(dt, t0)`` of the clock ``t0 + k dt`` the rows' times (N,) lie on.

    ``dt`` starts as the median time step within tracks and is refined by least squares of
    ``t`` on the tick numbers over ever longer spans (1e3, 1e5 ticks, then all), so that timestamps
    written with 6 decimals (0.066667 s for 15 Hz) do not drift off the clock over hours.
    """
    inner = np.diff(t)[np.diff(track) == 0]
    inner = inner[inner > 0]
    dt = float(np.median(inner)) if len(inner) else 1.0
    t0 = float(t.min())
    for span in (1e3, 1e5, np.inf):
        sel = t - t0 <= span * dt
        k = np.rint((t[sel] - t0) / dt)
        if np.ptp(k) < 1:
            break
        dt, t0 = (float(v) for v in np.polyfit(k, t[sel], 1))
    return dt, t0


def _rows(code: str, text: str, lines: np.ndarray, unit: str, *, tail: str = ".") -> Problem:
    kept = tuple(int(v) for v in np.unique(lines)[:MAX_KEPT_LINES])
    return Problem(code, f"{text} {where(lines, unit)}{tail}" if len(lines) else f"{text}{tail}", lines=kept)


def _share_problem(
    code: str,
    bad: IntArray,
    category: IntArray,
    track_ids: np.ndarray,
    checks: TrajectoryChecks,
    text: str,
    lines: np.ndarray,
    unit: str,
) -> list[tuple[bool, Problem]]:
    """An error when ``bad`` (track indices) is a large share of its category, else a warning."""
    out = []
    for cat in np.unique(category[bad]):
        bad_c = bad[category[bad] == cat]
        total = int((category == cat).sum())
        is_error = len(bad_c) >= checks.unit_error_share * total
        msg = (
            f"{len(bad_c)} of {total} {CATEGORY_NAMES[cat]} tracks ({listing(track_ids[bad_c])}) {text} "
            f"at {where(lines, unit)}."
        )
        kept = tuple(int(v) for v in np.unique(lines)[:MAX_KEPT_LINES])
        out.append((is_error, Problem(code, msg, lines=kept, tracks=tuple(str(v) for v in track_ids[bad_c]))))
    return out


def _speed_checks(
    speed: FloatArray,
    t: FloatArray,
    starts: IntArray,
    track: IntArray,
    track_category: IntArray,
    track_ids: np.ndarray,
    line: IntArray,
    checks: TrajectoryChecks,
    unit: str,
) -> list[tuple[bool, Problem]]:
    row_cat = track_category[track]
    limit = np.asarray(checks.max_speed_mps)[row_cat]
    run_start, run_end = runs(speed > limit, starts)
    long = t[run_end] - t[run_start] >= checks.sustained_s
    run_start, run_end = run_start[long], run_end[long]
    out: list[tuple[bool, Problem]] = []
    for cat in np.unique(row_cat[run_start]):
        sel = row_cat[run_start] == cat
        rs, re = run_start[sel], run_end[sel]
        rows = np.concatenate([np.arange(a, b + 1) for a, b in zip(rs, re, strict=True)])
        med = float(np.median(speed[rows]))
        hint = (
            f"median {med:.1f} m/s as read; if positions are in feet that is {med / FEET_PER_METRE:.1f} m/s, "
            "if in pixels calibrate to plan metres first"
        )
        text = f"keep a speed above {checks.max_speed_mps[cat]:g} m/s for {checks.sustained_s:g} s or more ({hint})"
        spans = [f"{line[a]}–{line[b]}" for a, b in zip(rs, re, strict=True)]
        problems = _share_problem(
            "implausible_speed", np.unique(track[rs]), track_category, track_ids, checks, text, line[rs], unit
        )
        out += [
            (e, Problem(p.code, p.message.rstrip(".") + f" (runs {listing(spans)}).", p.lines, p.tracks))
            for e, p in problems
        ]
    return out


def _velocity_check(
    x: FloatArray,
    y: FloatArray,
    t: FloatArray,
    speed: FloatArray,
    track: IntArray,
    track_category: IntArray,
    track_ids: np.ndarray,
    line: IntArray,
    checks: TrajectoryChecks,
    unit: str,
) -> list[tuple[bool, Problem]]:
    """Speed from positions vs speed from ``vx, vy``, median per track over moving stretches.

    Both are taken over about one second (the displacement over ``lag`` rows against the mean of
    ``speed`` over the same rows), so that centimetres of position jitter do not inflate the speed
    from positions the way a tick-to-tick difference would.
    """
    dt = float(np.median(np.diff(t)[np.diff(track) == 0])) if len(t) > 1 else 1.0
    lag = max(1, round(1.0 / dt))
    if len(t) <= lag:
        return []
    same = track[lag:] == track[:-lag]
    from_pos = np.hypot(x[lag:] - x[:-lag], y[lag:] - y[:-lag]) / np.where(same, t[lag:] - t[:-lag], 1.0)
    cs = np.concatenate([[0.0], np.cumsum(speed)])
    from_vel = (cs[lag + 1 :] - cs[: -lag - 1]) / (lag + 1)
    moving = same & (from_vel > 1.0) & (from_pos > 1.0)
    if not moving.any():
        return []
    owner = track[:-lag][moving]
    ratio = pd.Series(np.log(from_vel[moving] / from_pos[moving])).groupby(owner)
    med, count = ratio.median(), ratio.size()
    med = med[count >= 5]
    bad = med.index.to_numpy()[np.abs(med.to_numpy()) > np.log(checks.velocity_ratio_max)]
    if not len(bad):
        return []
    factor = float(np.exp(np.median(med.loc[bad].to_numpy())))
    first_rows = np.array([np.flatnonzero(track == k)[0] for k in bad])
    text = (
        f"have vx, vy that disagree with their positions (speed from vx, vy ≈ {factor:.2f} × the speed "
        "from positions; different units?)"
    )
    return _share_problem(
        "velocity_mismatch", bad.astype(np.int64), track_category, track_ids, checks, text, line[first_rows], unit
    )


def _heading_check(
    cols: dict[str, FloatArray],
    speed: FloatArray,
    track: IntArray,
    track_category: IntArray,
    track_ids: np.ndarray,
    line: IntArray,
    checks: TrajectoryChecks,
    unit: str,
) -> list[tuple[bool, Problem]]:
    """Vehicles' ``heading_deg`` vs their direction of travel (0° = east, counter-clockwise)."""
    moving = (speed > 2.0) & (track_category[track] == VEHICLE)
    if not moving.any():
        return []
    travel = np.degrees(np.arctan2(cols["vy"][moving], cols["vx"][moving]))
    off = np.abs(wrap_deg(cols["heading_deg"][moving] - travel))
    forward = off < 150.0  # reversing vehicles point the other way; they are not a convention error
    med = pd.Series(off[forward]).groupby(track[moving][forward]).median()
    bad = med.index.to_numpy()[med.to_numpy() > checks.heading_max_deg]
    if not len(bad):
        return []
    first_rows = np.array([np.flatnonzero(track == k)[0] for k in bad])
    text = (
        f"have heading_deg more than {checks.heading_max_deg:g}° off their direction of travel (the file's "
        "heading is 0° = east, counter-clockwise; compass bearings?)"
    )
    return _share_problem(
        "heading_mismatch", bad.astype(np.int64), track_category, track_ids, checks, text, line[first_rows], unit
    )
