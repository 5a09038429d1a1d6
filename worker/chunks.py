"""Chunks of long recordings (pure): how a clip is cut for detection, and how the chunk jobs of
a tracking run share their input and output through storage."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from core.fusion.detections import DetectionTable


def chunk_ranges(frame_count: int, stride: int, chunk_frames: int) -> list[tuple[int, int]]:
    """``[start, end)`` frame ranges that cover ``0 … frame_count - 1`` in chunks of about ``chunk_frames``.

    The chunk length is rounded up to a multiple of ``stride``, so the chunks together take exactly
    the frames ``0, stride, 2·stride, …`` that one run over the whole clip takes.
    """
    if frame_count <= 0:
        return []
    size = -(-max(chunk_frames, 1) // max(stride, 1)) * max(stride, 1)
    return [(start, min(start + size, frame_count)) for start in range(0, frame_count, size)]


# --- Tracking in time chunks: what the chunk jobs share through storage -------------------------

#: The DetectionTable's array fields (see core/fusion/detections.py), stored as they are.
_TABLE_ARRAYS = (
    "frame_camera",
    "frame_number",
    "frame_t",
    "frame_line",
    "camera",
    "frame",
    "t",
    "cls",
    "score",
    "box",
    "ground_px",
    "from_ankles",
)


def save_table(table: DetectionTable, path: Path) -> None:
    """Write a detections table to ``path`` (``.npz``): every chunk job of a tracking run loads it."""
    arrays = {name: getattr(table, name) for name in _TABLE_ARRAYS}
    np.savez(path, cameras=np.asarray(table.cameras, dtype=str), sources=np.asarray(table.sources, dtype=str), **arrays)


def load_table(path: Path) -> DetectionTable:
    """The table :func:`save_table` wrote (the arrays are already checked and sorted)."""
    with np.load(path, allow_pickle=False) as data:
        return DetectionTable(
            cameras=tuple(str(c) for c in data["cameras"]),
            sources=tuple(str(s) for s in data["sources"]),
            **{name: data[name] for name in _TABLE_ARRAYS},
        )


def load_frame_times(path: Path) -> npt.NDArray[np.float64]:
    """Only the (M,) frame times of a table :func:`save_table` wrote (an ``.npz`` member is read on its own)."""
    with np.load(path, allow_pickle=False) as data:
        return np.asarray(data["frame_t"], np.float64)


def save_part(trajectories: pd.DataFrame, cameras: dict[int, set[str]], path: Path) -> None:
    """One chunk's trajectories (chunk-local track ids) and cameras per track, exactly (``.npz``)."""
    columns = {f"col_{name}": trajectories[name].to_numpy() for name in trajectories.columns}
    np.savez(
        path,
        columns=np.asarray(list(trajectories.columns), dtype=str),
        cameras=np.asarray(json.dumps({str(k): sorted(v) for k, v in cameras.items()})),
        **{k: (v.astype(str) if v.dtype == object else v) for k, v in columns.items()},
    )


def load_part(path: Path) -> tuple[pd.DataFrame, dict[int, set[str]]]:
    with np.load(path, allow_pickle=False) as data:
        frame = pd.DataFrame({str(name): data[f"col_{name}"] for name in data["columns"]})
        cameras = {int(k): set(v) for k, v in json.loads(str(data["cameras"])).items()}
    return frame, cameras
