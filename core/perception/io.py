"""The detections file (JSON Lines, one camera frame per line; ``shared/design.md``): write, read, check.

A line::

    {"camera": "cam1", "frame": 12, "t": 0.8,
     "objects": [{"class": "person", "score": 0.91, "box": [x1, y1, x2, y2],
                  "keypoints": [[x, y, score] × 17], "ground": [x, y], "ground_source": "ankles"},
                 {"class": "car", "score": 0.84, "box": [...], "keypoints": null,
                  "ground": [x, y], "ground_source": "box", "ground_points": [[x, y], [x, y]]}]}

``keypoints`` is null, 17 COCO points for a person, or 24 ApolloCar3D points for a vehicle.
``ground``, ``ground_source`` (``ankles``, ``box``, ``keypoints``) and ``ground_points`` are
written by this stage and optional on import (files made by other tools may lack them).
Frames must increase strictly per camera. Writing is atomic: a temporary file in the target's
folder is renamed over it only once every line is written and flushed to disk.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from .detections import ROAD_USER_CLASSES
from .errors import DetectionsFileError

GROUND_SOURCES = ("ankles", "box", "keypoints")
#: How many keypoints an object of each class may have when it has any: 17 COCO points for a
#: person, 24 ApolloCar3D points for a vehicle; a bicycle has none (null).
KEYPOINT_COUNTS: dict[str, tuple[int, ...]] = {
    "person": (17,),
    **dict.fromkeys(("car", "motorcycle", "bus", "truck"), (24,)),
}


class CheckedRecord(dict[str, Any]):
    """A record that passed :func:`check_record`: what :func:`read_detections` yields, so that
    ``core.fusion.detections.table_from_records`` does not check it a second time. A record
    changed after reading is the changer's to check again (``check_record``)."""


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _points(value: Any, width: int) -> bool:
    return isinstance(value, list) and all(
        isinstance(p, list) and len(p) == width and all(_is_number(c) for c in p) for p in value
    )


def check_object(obj: Any) -> str | None:
    """``None`` when ``obj`` is a valid object of a record, else what is wrong with it."""
    if not isinstance(obj, dict):
        return f"an object must be a JSON object, got {type(obj).__name__}"
    cls = obj.get("class")
    if cls not in ROAD_USER_CLASSES:
        return f"unknown class {cls!r}; expected one of {', '.join(ROAD_USER_CLASSES)}"
    problem = _score_and_box_problem(obj) or _keypoints_problem(obj, cls) or _ground_problem(obj)
    return f"{cls}: {problem}" if problem else None


def _score_and_box_problem(obj: dict[str, Any]) -> str | None:
    score = obj.get("score")
    if not (isinstance(score, int | float) and _is_number(score) and 0 <= score <= 1):
        return f"score must be a number from 0 to 1, got {score!r}"
    box = obj.get("box")
    if not (isinstance(box, list) and len(box) == 4 and all(_is_number(v) for v in box)):
        return f"box must be [x1, y1, x2, y2], got {box!r}"
    if box[2] < box[0] or box[3] < box[1]:
        return f"box {box} has x2 < x1 or y2 < y1"
    return None


def _keypoints_problem(obj: dict[str, Any], cls: str) -> str | None:
    if "keypoints" not in obj:
        return "'keypoints' is missing (use null when there are none)"
    kps = obj["keypoints"]
    if kps is None:
        return None
    allowed = KEYPOINT_COUNTS.get(cls, ())
    if not isinstance(kps, list) or len(kps) not in allowed:
        count = len(kps) if isinstance(kps, list) else type(kps).__name__
        expected = " or ".join(str(n) for n in allowed) or "none (null)"
        return f"keypoints must be {expected} [x, y, score] triples, got {count}"
    if not _points(kps, 3):
        return "every keypoint must be [x, y, score] numbers"
    return None


def _ground_problem(obj: dict[str, Any]) -> str | None:
    if "ground" in obj and not _points([obj["ground"]], 2):
        return f"ground must be [x, y], got {obj['ground']!r}"
    if "ground_source" in obj and obj["ground_source"] not in GROUND_SOURCES:
        return f"ground_source must be one of {', '.join(GROUND_SOURCES)}, got {obj['ground_source']!r}"
    if "ground_points" in obj and not _points(obj["ground_points"], 2):
        return "ground_points must be a list of [x, y]"
    return None


def check_record(record: Any) -> str | None:
    """``None`` when ``record`` is a valid line of a detections file, else what is wrong with it.

    The one check of a detections record: :func:`read_detections` and :func:`write_detections`
    use it, and so does ``core.fusion.detections.table_from_records`` for records from anywhere.
    Frame order across records is the reader's and the table's to check.
    """
    if not isinstance(record, dict):
        return f"a line must be a JSON object, got {type(record).__name__}"
    missing = [k for k in ("camera", "frame", "t", "objects") if k not in record]
    if missing:
        return f"missing {', '.join(missing)}"
    if not isinstance(record["camera"], str) or not record["camera"]:
        return f"camera must be a non-empty string, got {record['camera']!r}"
    frame = record["frame"]
    if not isinstance(frame, int) or isinstance(frame, bool) or frame < 0:
        return f"frame must be a whole number ≥ 0, got {frame!r}"
    if not _is_number(record["t"]):
        return f"t must be a number of seconds, got {record['t']!r}"
    if not isinstance(record["objects"], list):
        return "objects must be a list"
    for i, obj in enumerate(record["objects"], start=1):
        problem = check_object(obj)
        if problem:
            return f"object {i}: {problem}"
    return None


def read_detections(path: Path | str) -> Iterator[CheckedRecord]:
    """Records of a detections file, checked as they are read (:class:`CheckedRecord` dicts).

    Raises :class:`DetectionsFileError` naming the file and line for bad JSON, an invalid record,
    or a frame that repeats or goes backwards for its camera.
    """
    path = Path(path)
    if not path.is_file():
        raise DetectionsFileError(path, 0, "no such detections file")
    last: dict[str, int] = {}
    with path.open(encoding="utf-8") as stream:
        for number, line in enumerate(stream, start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as exc:
                raise DetectionsFileError(path, number, f"not JSON ({exc.msg} at column {exc.colno})") from exc
            problem = check_record(record)
            if problem:
                raise DetectionsFileError(path, number, problem)
            camera, frame = record["camera"], record["frame"]
            if camera in last and frame <= last[camera]:
                kind = "duplicate" if frame == last[camera] else "out of order"
                raise DetectionsFileError(
                    path, number, f"{kind} frame {frame} for camera {camera!r} (after frame {last[camera]}); "
                    "frames must increase — sort the file by frame and drop repeats",
                )  # fmt: skip
            last[camera] = frame
            yield CheckedRecord(record)


def write_detections(path: Path | str, records: Iterable[dict[str, Any]]) -> int:
    """Write records atomically to ``path``; returns the number of lines.

    Records are checked as they are written; an invalid one (or an exception from ``records``, such
    as a clip that stops decoding) aborts the write and leaves any existing ``path`` untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    temp = Path(temp_name)
    count = 0
    last: dict[str, int] = {}
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            for record in records:
                count += 1
                problem = check_record(record)
                if problem is None and record["camera"] in last and record["frame"] <= last[record["camera"]]:
                    problem = f"frame {record['frame']} does not follow frame {last[record['camera']]}"
                if problem:
                    raise DetectionsFileError(path, count, f"refusing to write record {count}: {problem}")
                last[record["camera"]] = record["frame"]
                stream.write(json.dumps(record, separators=(",", ":"), allow_nan=False))
                stream.write("\n")
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temp.unlink()
        raise
    return count


def end_records(path: Path | str, *, block: int = 65536) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """The first and the last record of a detections file (parsed, not checked; the same one twice for a
    one-line file), reading only the file's two ends (``block`` bytes at a time from its end); None for a file
    with no record. Raises :class:`DetectionsFileError` when either end is not JSON."""
    path = Path(path)
    with path.open("rb") as stream:
        first = b""
        while not first.strip():
            first = stream.readline()
            if not first:
                return None
        size = stream.seek(0, os.SEEK_END)
        tail, at = b"", size
        while at > 0:  # grow the tail until it holds a whole last line (or the whole file)
            at = max(0, at - block)
            stream.seek(at)
            tail = stream.read(size - at)
            if tail.rstrip().count(b"\n") >= 1:
                break
        last = tail.rstrip().rsplit(b"\n", 1)[-1]
    try:
        return json.loads(first), json.loads(last)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DetectionsFileError(path, 0, f"an end of the file is not a JSON line ({exc})") from exc
