"""The Trajectories file of ``shared/design.md``: its one schema, reader and writer; per-track summary rows.

One row per track per time step, these columns in this order::

    track_id, class, t, frame, x, y, vx, vy, speed, accel, heading_deg, length, width

then, optionally, ``cameras`` (``"cam1;cam2"``: the cameras that saw the road user at that step).
Metres, seconds, m/s, m/s^2, heading 0 deg = east, counter-clockwise. ``frame`` is the slot of the
study's common clock (``t = origin + frame / rate``). ``x, y`` is the footprint centre of a vehicle
and the ground point between the feet of a pedestrian; ``length, width`` the footprint's (a
pedestrian's disc diameter, twice).

This module owns the format: the column lists (:data:`TRAJECTORY_COLUMNS`, :data:`REQUIRED_COLUMNS`,
:data:`NUMERIC_COLUMNS`, :data:`OPTIONAL_COLUMNS`), the one parser (:func:`read_trajectories_table`)
and the one writer (:func:`write_trajectories`). The measures (``core.measures.trajectories``, whose
``core.measures.validation`` checks an imported table and derives missing columns), the results
pages, the evidence stage and the simulation use them from here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import IO, TypeAlias

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..classes import CLASSES
from ..spreadsheet import spreadsheet_safe as safe_table

#: The contract's columns, in the file's order.
TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "track_id",
    "class",
    "t",
    "frame",
    "x",
    "y",
    "vx",
    "vy",
    "speed",
    "accel",
    "heading_deg",
    "length",
    "width",
)
#: What a file made by another tool must have; the measures derive the rest (``core.measures.validation``).
REQUIRED_COLUMNS: tuple[str, ...] = ("track_id", "class", "t", "x", "y")
#: The numeric columns (float64 in memory; ``frame`` is a whole number), in the file's order.
NUMERIC_COLUMNS: tuple[str, ...] = TRAJECTORY_COLUMNS[2:]
#: A pedestrian's orientation per step (``core.behaviour.orientation``): body and head heading, plan degrees
#: (0 = east, counter-clockwise), and the body estimate's confidence 0-1; empty where unknown (vehicles).
ORIENTATION_COLUMNS: tuple[str, ...] = ("body_heading_deg", "head_heading_deg", "orientation_conf")
#: Columns a file may have after the contract's, in this order; readers that do not know one ignore it.
OPTIONAL_COLUMNS: tuple[str, ...] = ("cameras", *ORIENTATION_COLUMNS)
#: Columns read as text: ids such as ``007`` keep their zeros (see :func:`read_trajectories_table`).
TEXT_COLUMNS: tuple[str, ...] = ("track_id", "class", "cameras")
#: How :func:`write_trajectories` writes numbers by default (the pipeline's file): 4 decimals, i.e.
#: 0.1 mm, 0.1 ms, 0.0001 m/s, at any magnitude.
FLOAT_FORMAT = "%.4f"
#: The rounded form of :func:`write_trajectories` (``core.measures.write_trajectories``): decimals per
#: column, each number then written in its shortest form (``1.5``, not ``1.5000``).
ROUNDED_DECIMALS: Mapping[str, int] = {
    "t": 6,
    "x": 4,
    "y": 4,
    "vx": 4,
    "vy": 4,
    "speed": 4,
    "accel": 4,
    "heading_deg": 3,
    "length": 3,
    "width": 3,
    "body_heading_deg": 1,
    "head_heading_deg": 1,
    "orientation_conf": 3,
}
SUMMARY_COLUMNS: tuple[str, ...] = (
    "track_id",
    "class",
    "first_t",
    "last_t",
    "n_steps",
    "length_travelled_m",
    "mean_speed_mps",
    "cameras",
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
#: Where a trajectories CSV is read from or written to: a path, or an open text (or, to read, binary) file.
CsvSource: TypeAlias = str | PathLike[str] | IO[str] | IO[bytes]
CsvTarget: TypeAlias = str | PathLike[str] | IO[str]


def empty_trajectories() -> pd.DataFrame:
    """A Trajectories DataFrame with no rows and the right columns and dtypes."""
    return trajectories_frame(
        np.zeros(0, np.int64),
        np.zeros(0, np.int64),
        np.zeros(0, np.int64),
        np.zeros(0),
        np.zeros((0, 4)),
        np.zeros(0),
        np.zeros(0),
        np.zeros(0),
        np.zeros((0, 2)),
    )


def trajectories_frame(
    track_id: IntArray,
    cls: IntArray,
    frame: IntArray,
    t: FloatArray,
    state: FloatArray,
    speed: FloatArray,
    accel: FloatArray,
    heading_deg: FloatArray,
    dims: FloatArray,
) -> pd.DataFrame:
    """Assemble the DataFrame (K rows): ids, class indices, slots, times, ``state`` (K, 4)
    ``x, y, vx, vy``, kinematics (K,) and ``dims`` (K, 2) length, width."""
    names = np.array(CLASSES, dtype=object)
    return pd.DataFrame(
        {
            "track_id": track_id.astype(np.int64),
            "class": pd.Series(names[cls] if cls.size else np.zeros(0, dtype=object), dtype=object),
            "t": t.astype(np.float64),
            "frame": frame.astype(np.int64),
            "x": state[:, 0],
            "y": state[:, 1],
            "vx": state[:, 2],
            "vy": state[:, 3],
            "speed": speed,
            "accel": accel,
            "heading_deg": heading_deg,
            "length": dims[:, 0],
            "width": dims[:, 1],
        }
    )


def step_cameras(
    step_track: IntArray,
    step_slot: IntArray,
    seen_track: IntArray,
    seen_t: FloatArray,
    seen_camera: IntArray,
    camera_names: Sequence[str],
    rate_hz: float,
    origin_s: float,
) -> npt.NDArray[np.object_]:
    """The ``cameras`` column: per output step, the cameras whose detections the track used at that step.

    A detection belongs to the slot nearest its capture time (``origin_s + slot / rate_hz``, seconds;
    cameras' clocks differ by less than half a slot). A step no detection supports (a gap the smoother
    bridged, a coasted end) gets ``""``: the evidence of a conflict asks whether both road users were
    *seen* near its minimum, not interpolated.

    Args:
        step_track, step_slot: (K,) track id and slot of each output step.
        seen_track, seen_t, seen_camera: (M,) track id, capture time (s) and camera index of each
            detection the tracks used.
        camera_names: name of each camera index (fewer than 63).

    Returns:
        (K,) object array of ``"cam1;cam2"`` strings (names in camera-index order).
    """
    out = np.full(step_track.shape[0], "", dtype=object)
    if not len(seen_track) or not len(step_track):
        return out
    seen_slot = np.rint((np.asarray(seen_t) - origin_s) * rate_hz).astype(np.int64)
    stride = int(max(step_slot.max(initial=0), seen_slot.max(initial=0))) + 2
    base = -min(int(step_slot.min(initial=0)), int(seen_slot.min(initial=0)), 0)
    seen_key = seen_track.astype(np.int64) * (stride + base) + seen_slot + base
    keys, inverse = np.unique(seen_key, return_inverse=True)
    bits = np.zeros(keys.size, np.int64)
    np.bitwise_or.at(bits, inverse, np.left_shift(np.int64(1), seen_camera.astype(np.int64)))
    step_key = step_track.astype(np.int64) * (stride + base) + step_slot.astype(np.int64) + base
    at = np.clip(np.searchsorted(keys, step_key), 0, keys.size - 1)
    hit = keys[at] == step_key
    labels = {int(b): ";".join(n for ci, n in enumerate(camera_names) if b >> ci & 1) for b in np.unique(bits)}
    out[hit] = [labels[int(b)] for b in bits[at[hit]]]
    return out


def file_columns(df: pd.DataFrame) -> tuple[str, ...]:
    """The columns a file of ``df`` has, in order: the contract's, then the optional ones ``df`` has."""
    return TRAJECTORY_COLUMNS + tuple(c for c in OPTIONAL_COLUMNS if c in df.columns)


def check_trajectories(df: pd.DataFrame) -> None:
    """Raise ``ValueError`` unless ``df`` is a table the writer may write as it is.

    That is the contract's columns in order (then, optionally, :data:`OPTIONAL_COLUMNS`), known
    classes, and each track's rows in strictly increasing time. It guards what this package and the
    measures write; a table imported from another tool is checked (and completed) by
    ``core.measures.validation`` instead, which names every bad row.
    """
    expected = file_columns(df)
    if tuple(df.columns) != expected:
        raise ValueError(f"trajectory columns must be {list(expected)}, got {list(df.columns)}")
    unknown = set(df["class"].unique()) - set(CLASSES)
    if unknown:
        raise ValueError(f"unknown classes {sorted(unknown)} in trajectories")
    if len(df):
        g = df.groupby("track_id", sort=False)["t"]
        if not bool(g.apply(lambda s: bool(np.all(np.diff(s.to_numpy()) > 0))).all()):
            raise ValueError("each track's rows must be in strictly increasing time")


def summarise(df: pd.DataFrame, cameras: Mapping[int, Sequence[str]] | None = None) -> pd.DataFrame:
    """Per-track summary rows: class, first/last t, steps, length travelled (m, along the
    smoothed path), mean speed (m/s, over the track's time steps) and cameras that saw it
    (comma-separated names, from ``cameras``: track id -> names)."""
    if len(df) == 0:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in SUMMARY_COLUMNS})
    d = df.sort_values(["track_id", "t"], kind="stable")
    step = np.hypot(d.groupby("track_id")["x"].diff().fillna(0.0), d.groupby("track_id")["y"].diff().fillna(0.0))
    d = d.assign(_step=step.to_numpy())
    g = d.groupby("track_id", sort=True)
    out = pd.DataFrame(
        {
            "track_id": g["t"].size().index.to_numpy(),
            "class": g["class"].first().to_numpy(),
            "first_t": g["t"].min().to_numpy(),
            "last_t": g["t"].max().to_numpy(),
            "n_steps": g["t"].size().to_numpy(),
            "length_travelled_m": g["_step"].sum().to_numpy(),
            "mean_speed_mps": g["speed"].mean().to_numpy(),
        }
    )
    cams = cameras or {}
    out["cameras"] = [",".join(cams.get(int(i), ())) for i in out["track_id"]]
    return out


def read_trajectories_table(
    source: CsvSource, *, columns: Sequence[str] | None = None, integer_ids: bool = True
) -> pd.DataFrame:
    """Parse a Trajectories CSV written by any tool, as it is: no check, nothing derived.

    Args:
        source: a path or an open file.
        columns: read only these columns (the file must have them), e.g. what a stage needs of a
            long study; None: all.
        integer_ids: turn ``track_id`` into int64 when every distinct id is a canonical integer
            (``"007"`` stays text, so it still matches the id other files use); False: ids stay
            text, for callers that compare them as text.

    Returns:
        One row per line (N rows), the file's column names and order. ``track_id`` (unless
        converted), ``class`` and ``cameras`` are text (an empty cell is NaN); the other columns are
        whatever pandas reads (float64 or int64 for numbers, text where a cell is not a number).

    Raises:
        pandas.errors.EmptyDataError: the file is empty (no header row).
        ValueError: the CSV cannot be parsed, or a column of ``columns`` is missing.
    """
    df = pd.read_csv(
        source,
        dtype=dict.fromkeys(TEXT_COLUMNS, str),
        skipinitialspace=True,
        usecols=list(columns) if columns is not None else None,
    )
    if integer_ids and "track_id" in df.columns:
        codes, uniques = pd.factorize(df["track_id"])
        if (codes >= 0).all() and all(_is_int_text(u) for u in uniques):
            df["track_id"] = np.array([int(u) for u in uniques], dtype=np.int64)[codes]
    return df


def _is_int_text(text: object) -> bool:
    s = str(text)
    digits = s[1:] if s.startswith("-") else s
    return digits.isdigit() and str(int(s)) == s


def read_trajectories(path: CsvSource) -> pd.DataFrame:
    """Read a Trajectories CSV into the table the tracker builds (``class`` as objects), checked by
    :func:`check_trajectories` (``ValueError``); parsed by :func:`read_trajectories_table`."""
    df = read_trajectories_table(path)
    if "class" in df.columns:
        df["class"] = df["class"].astype(object)
    check_trajectories(df)
    return df


def write_trajectories(
    df: pd.DataFrame,
    target: CsvTarget,
    *,
    decimals: Mapping[str, int] | None = None,
    spreadsheet_safe: bool = False,
) -> None:
    """Write the Trajectories CSV, checked first (:func:`check_trajectories`, ``ValueError``).

    Args:
        df: the table, the contract's columns in order (then optionally ``cameras``).
        target: a path (written as UTF-8) or an open text file.
        decimals: None (the pipeline's file): every float with :data:`FLOAT_FORMAT`. Or the number
            of decimals per column (:data:`ROUNDED_DECIMALS`, the measures' writer): each listed
            column rounded, then every number written in its shortest form.

    Lines end in ``\\n``. ``spreadsheet_safe``: a file for a person (the command line's), its text cells
    (ids, cameras) escaped against formula injection (:mod:`core.spreadsheet`).
    """
    check_trajectories(df)
    if spreadsheet_safe:
        df = safe_table(df)
    if decimals is None:
        df.to_csv(target, index=False, float_format=FLOAT_FORMAT, lineterminator="\n")
    else:
        df.round(dict(decimals)).to_csv(target, index=False, lineterminator="\n")
