"""The Trajectories file of ``shared/design.md`` and its per-track summary rows.

One row per track per time step, exactly these columns, in this order::

    track_id, class, t, frame, x, y, vx, vy, speed, accel, heading_deg, length, width

(metres, seconds, m/s, m/s^2, heading 0 deg = east, counter-clockwise). ``frame`` is the slot of
the study's common clock (``t = origin + frame / rate``). ``x, y`` is the footprint centre of a
vehicle and the ground point between the feet of a pedestrian; ``length, width`` the footprint's
(a pedestrian's disc diameter, twice).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..fusion.classes import CLASSES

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


def check_trajectories(df: pd.DataFrame) -> None:
    """Raise ``ValueError`` unless ``df`` has exactly the design.md columns in order, known
    classes, and each track's rows in strictly increasing time."""
    if tuple(df.columns) != TRAJECTORY_COLUMNS:
        raise ValueError(f"trajectory columns must be {list(TRAJECTORY_COLUMNS)}, got {list(df.columns)}")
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


def write_trajectories(df: pd.DataFrame, path: str | Path) -> None:
    """Write the Trajectories CSV (checked first), 4 decimals."""
    check_trajectories(df)
    df.to_csv(path, index=False, float_format="%.4f")


def read_trajectories(path: str | Path) -> pd.DataFrame:
    """Read a Trajectories CSV written by any tool; checks the columns (see
    :func:`check_trajectories`)."""
    df = pd.read_csv(path, dtype={"class": object})
    check_trajectories(df)
    return df
