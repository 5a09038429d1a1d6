"""Columnar detections: the Detections file of ``shared/design.md`` as numpy arrays.

A Detections file has one JSON line per camera frame::

    {"camera": "cam1", "frame": 12, "t": 0.8,
     "objects": [{"class": "person", "score": 0.91, "box": [x1, y1, x2, y2],
                  "keypoints": [[x, y, score], ... 17 in COCO order] or null}]}

The JSON Lines reader lives elsewhere; :func:`table_from_records` takes the parsed dicts and
returns a :class:`DetectionTable`, a handful of flat arrays (one row per object, plus one row per
camera frame so that frames with no objects are not lost). Only what fusion needs is kept: the
box and the raw-pixel ground point, not the full skeleton, so an hour of three cameras fits in
memory (about 3 million objects).

Ground points (raw image pixels):

* person: the midpoint of the ankles (COCO 15 and 16) when both scores are >= 0.3, otherwise
  the bottom-centre of the box;
* vehicles (every other class): the bottom-centre of the box (the box itself is kept too:
  projection uses its centre, see :mod:`.projection`).

Bad input raises :class:`DetectionsError`, whose message names the source, the line, the
camera and the frame, and nothing is returned: no partial tables. A record is checked by
:func:`core.perception.io.check_record`, the one check of the Detections file's records.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from ..classes import CLASS_INDEX, CLASSES, PERSON
from ..perception.io import CheckedRecord, check_record
from ..problems import CoreError, Problem

FloatArray: TypeAlias = npt.NDArray[np.float64]
IntArray: TypeAlias = npt.NDArray[np.int64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]

#: COCO indices of the left and right ankle.
LEFT_ANKLE, RIGHT_ANKLE = 15, 16
N_KEYPOINTS = 17
#: Both ankles need at least this keypoint score to be used as the ground point.
ANKLE_MIN_SCORE = 0.3


class DetectionsError(CoreError):
    """Bad detections input; the message names source, line, camera and frame (one problem, code ``"detections"``)."""

    def __init__(
        self,
        problem: str,
        *,
        source: str = "<records>",
        line: int | None = None,
        camera: str | None = None,
        frame: int | None = None,
    ) -> None:
        where = source if line is None else f"{source}, line {line}"
        what = ""
        if camera is not None:
            what += f" camera {camera!r}"
        if frame is not None:
            what += f" frame {frame}"
        super().__init__([Problem("detections", f"{where}:{what}: {problem}" if what else f"{where}: {problem}")])
        self.problem = problem
        self.source = source
        self.line = line
        self.camera = camera
        self.frame = frame


@dataclass(frozen=True, eq=False)
class DetectionTable:
    """Detections of one or more cameras as flat arrays.

    Per camera frame (M rows, sorted by camera then frame):
        frame_camera: (M,) int64 index into ``cameras``.
        frame_number: (M,) int64 the camera's own frame number.
        frame_t: (M,) float64 seconds on the study's common clock.
        frame_line: (M,) int64 line of the source the frame came from (1-based; 0 if none).

    Per object (N rows, in the same order as their frames):
        camera, frame, t: (N,) as above, repeated for each object of a frame.
        cls: (N,) int64 index into :data:`core.classes.CLASSES`.
        score: (N,) float64 detection score in [0, 1].
        box: (N, 4) float64 ``x1, y1, x2, y2`` raw pixels.
        ground_px: (N, 2) float64 raw-pixel ground point (see the module docstring).
        from_ankles: (N,) bool, True where ``ground_px`` is the ankle midpoint.

    ``cameras`` are the camera names, ``sources`` the file (or label) each camera came from.
    """

    cameras: tuple[str, ...]
    sources: tuple[str, ...]
    frame_camera: IntArray
    frame_number: IntArray
    frame_t: FloatArray
    frame_line: IntArray
    camera: IntArray
    frame: IntArray
    t: FloatArray
    cls: IntArray
    score: FloatArray
    box: FloatArray
    ground_px: FloatArray
    from_ankles: BoolArray

    def __len__(self) -> int:
        return int(self.cls.shape[0])

    @property
    def n_frames(self) -> int:
        """Number of camera frames (M)."""
        return int(self.frame_t.shape[0])

    def camera_index(self, name: str) -> int:
        """Index of camera ``name``; raises ``KeyError`` listing the cameras present."""
        try:
            return self.cameras.index(name)
        except ValueError:
            raise KeyError(f"no camera {name!r} in these detections (have {list(self.cameras)})") from None

    def first_line(self, camera: int) -> int:
        """Source line of the first frame of camera index ``camera`` (0 if it has none)."""
        lines = self.frame_line[self.frame_camera == camera]
        return int(lines[0]) if lines.size else 0


def empty_table(cameras: Sequence[str] = (), sources: Sequence[str] | None = None) -> DetectionTable:
    """A table with no frames and no objects."""
    return table_from_arrays(
        cameras=cameras,
        sources=sources,
        frame_camera=np.zeros(0, np.int64),
        frame_number=np.zeros(0, np.int64),
        frame_t=np.zeros(0),
        camera=np.zeros(0, np.int64),
        frame=np.zeros(0, np.int64),
        t=np.zeros(0),
        cls=np.zeros(0, np.int64),
        score=np.zeros(0),
        box=np.zeros((0, 4)),
        ground_px=np.zeros((0, 2)),
        from_ankles=np.zeros(0, bool),
    )


def table_from_arrays(
    *,
    cameras: Sequence[str],
    sources: Sequence[str] | None = None,
    frame_camera: npt.ArrayLike,
    frame_number: npt.ArrayLike,
    frame_t: npt.ArrayLike,
    frame_line: npt.ArrayLike | None = None,
    camera: npt.ArrayLike,
    frame: npt.ArrayLike,
    t: npt.ArrayLike,
    cls: npt.ArrayLike,
    score: npt.ArrayLike,
    box: npt.ArrayLike,
    ground_px: npt.ArrayLike,
    from_ankles: npt.ArrayLike,
) -> DetectionTable:
    """Build a :class:`DetectionTable` from arrays (shapes as in its docstring), sorting rows.

    Used by the scene generator and by :func:`concat_tables`. Checks shapes, and that each
    camera's frames and times strictly increase.

    Raises:
        DetectionsError: on duplicate or out-of-order frames, or non-increasing times.
        ValueError: on arrays of the wrong shape.
    """
    names = tuple(cameras)
    srcs = tuple(sources) if sources is not None else tuple(f"<{c}>" for c in names)
    fc = np.asarray(frame_camera, np.int64).reshape(-1)
    fn = np.asarray(frame_number, np.int64).reshape(-1)
    ft = np.asarray(frame_t, np.float64).reshape(-1)
    fl = np.zeros_like(fn) if frame_line is None else np.asarray(frame_line, np.int64).reshape(-1)
    oc = np.asarray(camera, np.int64).reshape(-1)
    n = oc.shape[0]
    arrays = {
        "frame": np.asarray(frame, np.int64).reshape(-1),
        "t": np.asarray(t, np.float64).reshape(-1),
        "cls": np.asarray(cls, np.int64).reshape(-1),
        "score": np.asarray(score, np.float64).reshape(-1),
        "from_ankles": np.asarray(from_ankles, bool).reshape(-1),
    }
    bx = np.asarray(box, np.float64).reshape(-1, 4)
    gp = np.asarray(ground_px, np.float64).reshape(-1, 2)
    if any(a.shape[0] != n for a in (*arrays.values(), bx, gp)):
        raise ValueError("object arrays must all have the same number of rows")
    if not (fc.shape == fn.shape == ft.shape == fl.shape):
        raise ValueError("frame arrays must all have the same number of rows")
    if len(srcs) != len(names):
        raise ValueError("need one source per camera")
    if (fc.size and (fc.min() < 0 or fc.max() >= len(names))) or (n and (oc.min() < 0 or oc.max() >= len(names))):
        raise ValueError("camera index out of range")
    if n and (arrays["cls"].min() < 0 or arrays["cls"].max() >= len(CLASSES)):
        raise ValueError("class index out of range")

    order_f = np.lexsort((fn, fc))
    fc, fn, ft, fl = fc[order_f], fn[order_f], ft[order_f], fl[order_f]
    same = fc[1:] == fc[:-1]
    bad = np.nonzero(same & (fn[1:] <= fn[:-1]))[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise DetectionsError(
            "duplicate frame", source=srcs[fc[i]], line=int(fl[i]) or None, camera=names[fc[i]], frame=int(fn[i])
        )
    bad = np.nonzero(same & ~(ft[1:] > ft[:-1]))[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise DetectionsError(
            f"time t={ft[i]:g} s does not increase over the previous frame's t={ft[i - 1]:g} s",
            source=srcs[fc[i]],
            line=int(fl[i]) or None,
            camera=names[fc[i]],
            frame=int(fn[i]),
        )
    order_o = np.lexsort((arrays["frame"], oc))
    oc = oc[order_o]
    cols = {k: v[order_o] for k, v in arrays.items()}
    return DetectionTable(
        cameras=names,
        sources=srcs,
        frame_camera=fc,
        frame_number=fn,
        frame_t=ft,
        frame_line=fl,
        camera=oc,
        frame=cols["frame"],
        t=cols["t"],
        cls=cols["cls"],
        score=cols["score"],
        box=bx[order_o],
        ground_px=gp[order_o],
        from_ankles=cols["from_ankles"],
    )


def concat_tables(tables: Sequence[DetectionTable]) -> DetectionTable:
    """One table holding the cameras of all ``tables`` (e.g. one per Detections file).

    A camera that appears in several tables is merged; its frames must then not repeat.
    """
    names: list[str] = []
    sources: list[str] = []
    for table in tables:
        for name, src in zip(table.cameras, table.sources, strict=True):
            if name not in names:
                names.append(name)
                sources.append(src)
    if not tables:
        return empty_table()

    def remap(table: DetectionTable, idx: IntArray) -> IntArray:
        lut = np.array([names.index(c) for c in table.cameras], dtype=np.int64)
        return lut[idx] if idx.size else idx

    def cat(attr: str) -> Any:
        return np.concatenate([getattr(tb, attr) for tb in tables])

    return table_from_arrays(
        cameras=names,
        sources=sources,
        frame_camera=np.concatenate([remap(tb, tb.frame_camera) for tb in tables]),
        frame_number=cat("frame_number"),
        frame_t=cat("frame_t"),
        frame_line=cat("frame_line"),
        camera=np.concatenate([remap(tb, tb.camera) for tb in tables]),
        frame=cat("frame"),
        t=cat("t"),
        cls=cat("cls"),
        score=cat("score"),
        box=cat("box"),
        ground_px=cat("ground_px"),
        from_ankles=cat("from_ankles"),
    )


def ground_points(
    cls: npt.ArrayLike, box: npt.ArrayLike, ankles: npt.ArrayLike | None = None
) -> tuple[FloatArray, BoolArray]:
    """Raw-pixel ground points by the module's rule.

    Args:
        cls: (N,) class indices.
        box: (N, 4) boxes ``x1, y1, x2, y2`` in raw pixels.
        ankles: (N, 2, 3) left and right ankle ``x, y, score`` (NaN rows where unknown), or None.

    Returns:
        ``(ground_px (N, 2), from_ankles (N,) bool)``.
    """
    c = np.asarray(cls, np.int64).reshape(-1)
    b = np.asarray(box, np.float64).reshape(-1, 4)
    out = np.column_stack([(b[:, 0] + b[:, 2]) / 2.0, b[:, 3]])
    use = np.zeros(c.shape[0], bool)
    if ankles is not None:
        a = np.asarray(ankles, np.float64).reshape(-1, 2, 3)
        with np.errstate(invalid="ignore"):
            use = (c == PERSON) & np.all(a[:, :, 2] >= ANKLE_MIN_SCORE, axis=1)
            use &= np.all(np.isfinite(a[:, :, :2]), axis=(1, 2))
        out[use] = a[use, :, :2].mean(axis=1)
    return out, use


def table_from_records(
    records: Iterable[Mapping[str, Any]],
    *,
    source: str = "<records>",
    camera: str | None = None,
    lines: Sequence[int] | None = None,
) -> DetectionTable:
    """Parse Detections-file dicts (one per camera frame) into a :class:`DetectionTable`.

    Each record is checked by :func:`core.perception.io.check_record`, the one check of a
    detections record (its messages are the ones raised here; the records that
    :func:`core.perception.io.read_detections` yields were checked as they were read and are not
    checked again), then the order of each camera's records.

    Args:
        records: the parsed JSON lines, in file order.
        source: name of the file, used in error messages.
        camera: if given, every record must be for this camera (one file per camera).
        lines: the line number of each record (default: 1, 2, 3, ...), for error messages.

    Raises:
        DetectionsError: naming source, line, camera and frame, for a record that fails the check
            (a missing or mistyped field, an unknown class, a score outside [0, 1], a box with
            ``x2 < x1`` or ``y2 < y1``, keypoints that are not 17 ``[x, y, score]`` triples for a
            person or 24 for a vehicle, ...), a record of another camera than ``camera``, a frame
            that repeats or goes backwards, or a time that does not increase.
    """
    names: list[str] = [] if camera is None else [camera]
    last: dict[int, tuple[int, float, int]] = {}
    frames: list[tuple[int, int, float, int]] = []
    objects = _Objects()
    for pos, rec in enumerate(records):
        line = lines[pos] if lines is not None else pos + 1
        cam, frm, t = _checked_frame(rec, source=source, line=line, camera=camera)
        if cam not in names:
            names.append(cam)
        ci = names.index(cam)
        problem = _order_problem(last.get(ci), frm, t)
        if problem:
            raise DetectionsError(problem, source=source, line=line, camera=cam, frame=frm)
        last[ci] = (frm, t, line)
        frames.append((ci, frm, t, line))
        objects.add(ci, frm, t, rec["objects"])
    frame_cols = list(zip(*frames, strict=True)) or [(), (), (), ()]
    return objects.table(
        names,
        source,
        frame_camera=np.array(frame_cols[0], dtype=np.int64),
        frame_number=np.array(frame_cols[1], dtype=np.int64),
        frame_t=np.array(frame_cols[2], dtype=np.float64),
        frame_line=np.array(frame_cols[3], dtype=np.int64),
    )


def _checked_frame(rec: Any, *, source: str, line: int, camera: str | None) -> tuple[str, int, float]:
    """``(camera, frame, t)`` of a record that passes the check; raises :class:`DetectionsError`."""
    problem = None if isinstance(rec, CheckedRecord) else check_record(rec)
    cam, frm = _where(rec)
    if problem:
        raise DetectionsError(problem, source=source, line=line, camera=cam, frame=frm)
    assert cam is not None and frm is not None  # a checked record has both
    if camera is not None and cam != camera:
        raise DetectionsError(f"this file is for camera {camera!r}", source=source, line=line, camera=cam, frame=frm)
    return cam, frm, float(rec["t"])


def _where(rec: Any) -> tuple[str | None, int | None]:
    """The camera (when it is a name) and the frame (when it is a whole number >= 0 too) of a
    record, to say where a problem is."""
    cam = rec.get("camera") if isinstance(rec, Mapping) else None
    if not isinstance(cam, str) or not cam:
        return None, None
    frm = rec.get("frame")
    if isinstance(frm, bool) or not isinstance(frm, int) or frm < 0:
        return cam, None
    return cam, frm


def _order_problem(previous: tuple[int, float, int] | None, frm: int, t: float) -> str | None:
    """What is wrong with frame ``frm`` at ``t`` (s) after the camera's ``previous`` (frame, t, line)."""
    if previous is None:
        return None
    prev_frame, prev_t, prev_line = previous
    if frm == prev_frame:
        return f"duplicate frame (already on line {prev_line})"
    if frm < prev_frame:
        return f"frames out of order: frame {frm} after frame {prev_frame} (line {prev_line})"
    if not t > prev_t:
        return f"time t={t:g} s does not increase over frame {prev_frame}'s t={prev_t:g} s"
    return None


class _Objects:
    """The objects of checked records, collected row by row (N objects in all)."""

    def __init__(self) -> None:
        self.rows: list[tuple[int, int, float, int, float]] = []  # camera index, frame, t, class, score
        self.boxes: list[Sequence[float]] = []
        self.ankles: list[Any] = []  # (2, 3) left and right ankle of a person with keypoints, else None

    def add(self, ci: int, frm: int, t: float, objects: Sequence[Mapping[str, Any]]) -> None:
        """The objects of one checked record (camera index ``ci``, frame ``frm``, time ``t`` s)."""
        for obj in objects:
            name = obj["class"]
            self.rows.append((ci, frm, t, CLASS_INDEX[name], float(obj["score"])))
            self.boxes.append(obj["box"])
            kp = obj["keypoints"]  # checked: null, 17 COCO triples for a person, 24 for a vehicle
            self.ankles.append(
                np.asarray(kp, np.float64)[[LEFT_ANKLE, RIGHT_ANKLE]] if kp is not None and name == "person" else None
            )

    def table(self, names: list[str], source: str, **frame_arrays: IntArray | FloatArray) -> DetectionTable:
        """The table of these objects and the frames' arrays (``frame_camera``, ``frame_number``,
        ``frame_t``, ``frame_line``), with each person's ground point."""
        n = len(self.rows)
        rows = np.array(self.rows, dtype=np.float64).reshape(n, 5)
        boxes = np.array(self.boxes, dtype=np.float64).reshape(n, 4)
        ankle_arr = np.full((n, 2, 3), np.nan)
        for i, a in enumerate(self.ankles):
            if a is not None:
                ankle_arr[i] = a
        cls = rows[:, 3].astype(np.int64)
        gp, from_ankles = ground_points(cls, boxes, ankle_arr)
        return table_from_arrays(
            cameras=names,
            sources=[source] * len(names),
            **frame_arrays,
            camera=rows[:, 0].astype(np.int64),
            frame=rows[:, 1].astype(np.int64),
            t=rows[:, 2],
            cls=cls,
            score=rows[:, 4],
            box=boxes,
            ground_px=gp,
            from_ankles=from_ankles,
        )
