"""The files of a study's results, read once and kept: TTC curves, conflict extras, counts, trajectories;
and how an analysis swaps in its new files whole (:func:`results_files_swap`).

The time steps are in the study's trajectories file (StudyResults). Parsing that CSV for every page
would cost seconds on a long study, so the first read converts it into a local cache — one
memory-mapped column block sorted by track and time, the tracks' offsets, and a downsampled copy for
the overview — that later reads slice in milliseconds. The cache is keyed by the file's name and the
results' save time, so a new analysis is read afresh; ``RESULTS_CACHE_DIR`` (default
``<VAR_DIR>/cache/results``) says where it lives. Calling :func:`trajectory_store` once after an
analysis warms it (the tracking stage does).

Each file is parsed by its format's one reader and its columns are the format's:
:func:`core.tracking.trajectories.read_trajectories_table` (``TRAJECTORY_COLUMNS``, ``NUMERIC_COLUMNS``)
and :func:`core.measures.read_conflicts_table` (``EXTRA_COLUMNS``, ``EVIDENCE_COLUMNS``).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import functools
import hashlib
import json
import logging
import math
import os
import shutil
import threading
import uuid
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pandas as pd
from django.conf import settings
from django.core.files.base import ContentFile
from django.db import transaction

from config.storage import delete_stored
from conflicts.models import StudyResults
from conflicts.plots import downsample_tracks
from core.measures import (
    EVIDENCE_COLUMNS,
    EXTRA_COLUMNS,
    MovementPath,
    TrajectoryError,
    movements_from_json,
    read_conflicts_table,
    trajectories_from_frame,
    trajectories_to_frame,
)
from core.measures.counts import read_counts
from core.tracking.trajectories import NUMERIC_COLUMNS, ORIENTATION_COLUMNS, TRAJECTORY_COLUMNS, read_trajectories_table

T = TypeVar("T")


class ResultsFileError(Exception):
    """A results file exists but cannot be read; the message says why."""


# --- Small in-process memo of parsed files -----------------------------------------------------

_MEMO: OrderedDict[tuple[Any, ...], Any] = OrderedDict()
_MEMO_LOCK = threading.Lock()
MEMO_SIZE = 16


def _memo(key: tuple[Any, ...], load: Callable[[], T]) -> T:
    with _MEMO_LOCK:
        if key in _MEMO:
            _MEMO.move_to_end(key)
            return _MEMO[key]
    value = load()
    with _MEMO_LOCK:
        _MEMO[key] = value
        while len(_MEMO) > MEMO_SIZE:
            _MEMO.popitem(last=False)
    return value


def _file_key(results: StudyResults, field: str) -> tuple[Any, ...]:
    return (field, results.pk, getattr(results, field).name, results.updated_at.isoformat())


def conflict_curves(*, results: StudyResults | None) -> dict[str, dict[str, list[float | None]]]:
    """The curves JSON's ``conflicts`` mapping (conflict id as text → t, ttc, speeds); {} without one."""
    if results is None or not results.curves:
        return {}

    def load() -> dict[str, dict[str, list[float | None]]]:
        try:
            with results.curves.open("rb") as handle:
                return dict(json.load(handle).get("conflicts", {}))
        except (OSError, ValueError, AttributeError) as exc:
            raise ResultsFileError(f"The TTC curves file cannot be read: {exc}") from exc

    return _memo(_file_key(results, "curves"), load)


def movement_paths(*, results: StudyResults | None) -> tuple[MovementPath, ...]:
    """The movements learned by the analysis (its movements file); () without one."""
    if results is None or not results.movements:
        return ()

    def load() -> tuple[MovementPath, ...]:
        try:
            with results.movements.open("rb") as handle:
                return movements_from_json(json.load(handle))[0]
        except (OSError, ValueError) as exc:
            raise ResultsFileError(f"The movements file cannot be read: {exc}") from exc

    return _memo(_file_key(results, "movements"), load)


def study_counts(*, results: StudyResults | None, start: dt.datetime) -> pd.DataFrame | None:
    """The analysis's counts file (``core.measures.counts.COUNT_COLUMNS``) with ``interval_start`` back in
    seconds on the study clock (``start`` is its zero); None for an analysis made before the counts.

    Raises:
        ResultsFileError: the file cannot be read or is not a counts file.
    """
    if results is None or not results.counts_csv:
        return None

    def load() -> pd.DataFrame:
        try:
            with results.counts_csv.open("rb") as handle:
                table = read_counts(handle)
            return table.assign(interval_start=_study_seconds(table["interval_start"], start))
        except (OSError, ValueError) as exc:
            raise ResultsFileError(f"The counts file cannot be read: {exc}") from exc

    return _memo((*_file_key(results, "counts_csv"), start.isoformat()), load)


def _study_seconds(column: pd.Series, start: dt.datetime) -> pd.Series:
    """Interval starts as the counts file holds them (seconds, or ISO local time) → seconds after ``start``."""
    if pd.api.types.is_numeric_dtype(column):
        return column.astype(float)
    when = pd.to_datetime(column.astype(str), format="ISO8601")  # raises ValueError on a cell that is neither
    return ((when - pd.Timestamp(start)).dt.total_seconds()).astype(float)


@contextlib.contextmanager
def results_files_swap(*, results: StudyResults, files: Mapping[str, tuple[str, str]]) -> Iterator[None]:
    """Swap an analysis's new files (``field → (file name, text)``) into ``results`` whole, or not at all.

    Each new file is written first under a name of its own (the storage adds a suffix while the old file of the
    same name is still there); then, in one transaction with whatever the ``with`` block stores (the conflict
    rows, the fingerprint), the row is pointed at all of them in one save. The old files are deleted once that
    commits. If anything fails before the commit — a file that cannot be written, the block, the save — the new
    files are deleted and the row and its old files stay as they were: a page never reads a mix of two runs.
    """
    old = {field: getattr(results, field).name for field in files}
    written: list[str] = []
    try:
        for field, (name, text) in files.items():
            getattr(results, field).save(name, ContentFile(text.encode()), save=False)
            written.append(getattr(results, field).name)
        with transaction.atomic():
            yield
            results.save()
            for name in old.values():
                if name and name not in written:
                    transaction.on_commit(functools.partial(delete_stored, name))
    except BaseException:
        for name in written:
            delete_stored(name)
        for field, name in old.items():
            setattr(results, field, name)
        raise


#: The results' flag files (the conflict table and the two other lists) and what a page calls each.
FLAG_FILES = {"conflicts_csv": "conflicts", "needs_look_csv": "needs-a-look", "overlaps_csv": "overlaps"}


def conflict_extras(*, results: StudyResults | None) -> dict[str, dict[str, float | None]]:
    """The flag files' extra and evidence columns (speeds, DRAC, angle, seen gaps, …) by conflict id, over
    the three lists; {} without files."""
    if results is None:
        return {}
    out: dict[str, dict[str, float | None]] = {}
    for field, label in FLAG_FILES.items():
        if getattr(results, field):
            out |= _memo(_file_key(results, field), functools.partial(_extras_of, results, field, label))
    return out


def _extras_of(results: StudyResults, field: str, label: str) -> dict[str, dict[str, float | None]]:
    try:
        with getattr(results, field).open("rb") as handle:
            df = read_conflicts_table(handle)
    except (OSError, ValueError) as exc:
        raise ResultsFileError(f"The {label} file cannot be read: {exc}") from exc
    columns = [c for c in (*EXTRA_COLUMNS, *EVIDENCE_COLUMNS) if c in df.columns]
    if "conflict_id" not in df.columns or not columns:
        return {}
    numbers = df[columns].apply(pd.to_numeric, errors="coerce").astype(float)
    values = numbers.astype(object).where(np.isfinite(numbers), None)
    return {
        str(cid): dict(zip(columns, row, strict=True))
        for cid, row in zip(df["conflict_id"], values.itertuples(index=False, name=None), strict=True)
    }


# --- The trajectories file, cached in columns ------------------------------------------------


@dataclass(frozen=True)
class TrackSeries:
    """One road user's time steps (rows sorted by time); ``cameras`` is None when the file has none."""

    track_id: str
    road_user_class: str
    columns: dict[str, np.ndarray]
    cameras: list[str | None] | None

    def __getattr__(self, name: str) -> np.ndarray:
        if name == "columns":
            raise AttributeError(name)
        try:
            return self.columns[name]
        except KeyError:
            raise AttributeError(name) from None

    def __len__(self) -> int:
        return len(self.columns["t"])


class TrajectoryStore:
    """A study's trajectories file in columns (read-only views of the local cache)."""

    def __init__(self, folder: Path) -> None:
        meta = json.loads((folder / "meta.json").read_text())
        self.track_ids: list[str] = meta["track_ids"]
        self.track_class: list[str] = meta["classes"]
        self.starts = np.asarray(meta["starts"], dtype=np.int64)
        self.dt: float = meta["dt"]
        self.t0: float = meta["t0"]
        self.camera_values: list[str] | None = meta["camera_values"]
        self.columns = np.load(folder / "columns.npy", mmap_mode="r")
        self.cameras = np.load(folder / "cameras.npy", mmap_mode="r") if self.camera_values is not None else None
        # The optional orientation columns (rows as ORIENTATION_COLUMNS), when the file has them.
        oriented = folder / "orientation.npy"
        self.orientation = np.load(oriented, mmap_mode="r") if oriented.exists() else None
        with np.load(folder / "overview.npz") as overview:
            self.overview = {name: overview[name] for name in overview.files}
        self._index = {track_id: k for k, track_id in enumerate(self.track_ids)}

    @property
    def n_rows(self) -> int:
        return int(self.starts[-1])

    def column(self, name: str) -> np.ndarray:
        return self.columns[NUMERIC_COLUMNS.index(name)]

    def series(self, track_id: str, t_from: float = -math.inf, t_to: float = math.inf) -> TrackSeries | None:
        """The road user's rows with ``t_from <= t <= t_to``, or None if the file has no such track."""
        k = self._index.get(str(track_id))
        if k is None:
            return None
        lo, hi = int(self.starts[k]), int(self.starts[k + 1])
        t = self.columns[0, lo:hi]
        a, b = lo + int(np.searchsorted(t, t_from, "left")), lo + int(np.searchsorted(t, t_to, "right"))
        block = np.array(self.columns[:, a:b])
        columns = dict(zip(NUMERIC_COLUMNS, block, strict=True))
        if self.orientation is not None:
            columns.update(zip(ORIENTATION_COLUMNS, np.array(self.orientation[:, a:b]), strict=True))
        cameras = None
        if self.cameras is not None and self.camera_values is not None:
            values = self.camera_values
            cameras = [values[c] if c >= 0 else None for c in self.cameras[a:b].tolist()]
        return TrackSeries(str(track_id), self.track_class[k], columns, cameras)


_STORES: OrderedDict[str, TrajectoryStore] = OrderedDict()
_BUILD_LOCKS: dict[str, threading.Lock] = {}
logger = logging.getLogger(__name__)


def _cache_folder(results: StudyResults) -> Path:
    root = Path(settings.RESULTS_CACHE_DIR)
    digest = hashlib.sha1("|".join(map(str, _file_key(results, "trajectories"))).encode()).hexdigest()[:20]
    return root / f"study-{results.study_id}" / digest


def trajectory_store_warm(*, results: StudyResults | None) -> None:
    """Build a missing cache in a background thread and return at once.

    The overview page calls this, so the build overlaps the browser loading plotly.js; the data
    request then waits for it instead of starting another. Errors surface on that request.
    """
    if results is None or not results.trajectories or (_cache_folder(results) / "meta.json").exists():
        return

    def build() -> None:
        try:
            trajectory_store(results=results)
        except Exception:  # the data request builds again and reports the problem
            logger.info("background build of the trajectories cache failed", exc_info=True)

    threading.Thread(target=build, daemon=True, name=f"results-cache-{results.study_id}").start()


def trajectory_store(*, results: StudyResults | None) -> TrajectoryStore | None:
    """The study's trajectories in columns (building the cache on first use); None without a file.

    Raises:
        ResultsFileError: the file cannot be read or is not a trajectories file.
    """
    if results is None or not results.trajectories:
        return None
    folder = _cache_folder(results)
    with _MEMO_LOCK:
        if str(folder) in _STORES:
            _STORES.move_to_end(str(folder))
            return _STORES[str(folder)]
        lock = _BUILD_LOCKS.setdefault(str(folder), threading.Lock())
    with lock:  # one build per cache in this process; another process's build is caught at the rename
        if not (folder / "meta.json").exists():
            _build_cache(results, folder)
    store = TrajectoryStore(folder)
    with _MEMO_LOCK:
        _STORES[str(folder)] = store
        while len(_STORES) > 4:
            _STORES.popitem(last=False)
    return store


def _read_trajectories_file(results: StudyResults) -> pd.DataFrame:
    try:
        with results.trajectories.open("rb") as handle:
            df = read_trajectories_table(handle, integer_ids=False)  # ids are compared as text here
    except (OSError, ValueError) as exc:
        raise ResultsFileError(f"The trajectories file cannot be read: {exc}") from exc
    df = df.rename(columns=lambda c: str(c).strip().lower())
    if all(c in df.columns for c in TRAJECTORY_COLUMNS) and len(df):
        return df
    # An imported file without the derived columns: the analysis's own reader fills them in.
    try:
        traj = trajectories_from_frame(df, line_offset=2, unit="line")
    except TrajectoryError as exc:
        raise ResultsFileError(f"The trajectories file is not usable: {exc}") from exc
    full = trajectories_to_frame(traj)
    full["track_id"] = full["track_id"].astype(str)
    return full


def _build_cache(results: StudyResults, folder: Path) -> None:
    df = _read_trajectories_file(results)
    codes, uniques = pd.factorize(df["track_id"].astype(str))
    t = df["t"].to_numpy(dtype=np.float64)
    order = np.lexsort((t, codes))
    track = codes[order].astype(np.int64)
    # One row per numeric column of the file, in its order (row 0 is t).
    columns = np.empty((len(NUMERIC_COLUMNS), len(df)), dtype=np.float64)
    for k, name in enumerate(NUMERIC_COLUMNS):  # column by column: five times faster than one 2-D gather
        np.take(df[name].to_numpy(dtype=np.float64), order, out=columns[k])
    starts = np.concatenate([[0], np.cumsum(np.bincount(track, minlength=len(uniques)))]).astype(np.int64)
    first_rows = order[starts[:-1]] if len(uniques) else np.zeros(0, dtype=np.int64)
    classes = df["class"].astype(str).to_numpy()[first_rows].tolist()
    steps = np.diff(columns[0])[track[1:] == track[:-1]] if len(track) > 1 else np.zeros(0)
    steps = steps[steps > 0]
    meta: dict[str, Any] = {
        "track_ids": [str(u) for u in uniques],
        "classes": classes,
        "starts": starts.tolist(),
        "dt": float(np.median(steps)) if len(steps) else 1.0,
        "t0": float(columns[0].min()) if len(t) else 0.0,
        "camera_values": None,
    }
    staging = folder.parent / f".{folder.name}.{uuid.uuid4().hex[:8]}"
    staging.mkdir(parents=True)
    np.save(staging / "columns.npy", columns)
    if "cameras" in df.columns:
        camera_codes, camera_values = pd.factorize(df["cameras"].to_numpy()[order])
        np.save(staging / "cameras.npy", camera_codes.astype(np.int32))
        meta["camera_values"] = [str(v) for v in camera_values]
    if all(c in df.columns for c in ORIENTATION_COLUMNS):
        oriented = np.empty((len(ORIENTATION_COLUMNS), len(df)), dtype=np.float64)
        for k, name in enumerate(ORIENTATION_COLUMNS):
            np.take(pd.to_numeric(df[name], errors="coerce").to_numpy(dtype=np.float64), order, out=oriented[k])
        np.save(staging / "orientation.npy", oriented)
    keep = downsample_tracks(track, columns[0])
    row = {name: k for k, name in enumerate(NUMERIC_COLUMNS)}
    overview = {name: columns[row[name], keep] for name in ("t", "x", "y", "speed")}
    np.savez(staging / "overview.npz", track=track[keep], **overview)
    (staging / "meta.json").write_text(json.dumps(meta))
    try:
        os.rename(staging, folder)
    except OSError:  # another request built it first
        shutil.rmtree(staging, ignore_errors=True)
    for old in folder.parent.iterdir():  # earlier analyses of the study
        if old.name != folder.name and not old.name.startswith("."):
            shutil.rmtree(old, ignore_errors=True)
