"""Video evidence of one conflict from one camera: the clip around the minimum TTC, annotated.

Every camera's evidence covers the same window of the study's common clock, sampled at the same
output times (``t_min ± window`` at ``fps``), so the clips of all cameras play in step: a page can
seek them all to the same ``currentTime``. Each output frame is the clip frame nearest to its
time (or a dark frame where the clip does not cover it), with

* the detector's boxes and key points of that frame (or of the last frame the detector ran on,
  drawn thinner, when detection used a stride), each labelled with the fused track it belongs to
  (matched in the plan view: detection ground point vs track position, Hungarian, gated);
* the two road users of the conflict in their own colours, and their fused plan positions
  projected back into the image (dashed footprint), so a reviewer sees where fusion filled a gap;
* a banner with the camera, the clock time and the time to the minimum TTC; a red border on the
  frame of the minimum.

The result is a WebM (VP8) file that browsers play natively, written to a temporary name and
renamed into place, so a killed worker leaves no half-written evidence. It is encoded by the
``ffmpeg`` program when there is one (libvpx in real-time mode: about 5x faster than OpenCV's
writer, whose encoder settings cannot be changed), else by OpenCV.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.optimize import linear_sum_assignment

from ..classes import CLASS_GROUP, CLASS_INDEX
from ..fusion.mapping import GroundMapping
from ..fusion.stamps import frame_of_time, stamp_times
from ..perception.errors import ClipError
from ..perception.ground import box_bottom_centres, person_ground_points
from .overlay import (
    FIRST_COLOUR,
    SECOND_COLOUR,
    DrawnObject,
    blank_frame,
    draw_header,
    draw_objects,
    draw_polygon,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Largest distance (metres) between a detection's ground point and a track's position for the
#: detection to carry the track's id, per class group (pedestrians, two-wheelers, motor
#: vehicles). A vehicle's box bottom lies on its near side, up to half a bus length from the centre.
LABEL_GATE_M = (1.5, 2.5, 5.0)
#: Detections of an earlier frame are shown (held) for at most this long when the detector used a stride.
HOLD_S = 0.5
FOURCC = "VP80"
#: libvpx in real-time mode at a bit rate that keeps 20-px people legible at 960 px, on one thread: its default
#: threads cost 3-10 × the CPU time on a busy 2-core machine for a 61-frame clip (issue 17, docs/benchmarks.md).
FFMPEG_VP8 = (
    "-c:v",
    "libvpx",
    "-deadline",
    "realtime",
    "-cpu-used",
    "8",
    "-threads",
    "1",
    "-b:v",
    "1500k",
    "-pix_fmt",
    "yuv420p",
)


class _Writer:
    """WebM (VP8) out of BGR frames of one size: through ``ffmpeg`` (a pipe) or OpenCV's writer."""

    def __init__(self, path: str, fps: float, size: tuple[int, int], encoder: str | None) -> None:
        program = shutil.which("ffmpeg") if encoder in (None, "ffmpeg") else None
        if encoder == "ffmpeg" and program is None:
            raise RuntimeError("no ffmpeg program on this machine (apt-get install ffmpeg)")
        self.process: subprocess.Popen[bytes] | None = None
        self.writer: cv2.VideoWriter | None = None
        if program is not None:
            command = [
                program,
                "-loglevel",
                "error",
                "-y",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "bgr24",
                "-s",
                f"{size[0]}x{size[1]}",
                "-r",
                f"{fps:g}",
                "-i",
                "-",
                *FFMPEG_VP8,
                "-f",
                "webm",
                path,
            ]
            self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        else:
            self.writer = cv2.VideoWriter(path, cv2.VideoWriter.fourcc(*FOURCC), fps, size)
            if not self.writer.isOpened():
                raise RuntimeError("OpenCV cannot write WebM (VP8) here; install ffmpeg (apt-get install ffmpeg)")

    def write(self, frame: npt.NDArray[np.uint8]) -> None:
        if self.process is not None:
            assert self.process.stdin is not None
            self.process.stdin.write(np.ascontiguousarray(frame).tobytes())
        elif self.writer is not None:
            self.writer.write(frame)

    def close(self) -> None:
        """Finish the file; raises RuntimeError when ffmpeg failed."""
        if self.process is not None:
            assert self.process.stdin is not None and self.process.stderr is not None
            self.process.stdin.close()
            error = self.process.stderr.read().decode(errors="replace")
            if self.process.wait() != 0:
                raise RuntimeError(f"ffmpeg could not encode the evidence: {error.strip()[-500:]}")
        elif self.writer is not None:
            self.writer.release()

    def abort(self) -> None:
        if self.process is not None:
            self.process.kill()
            self.process.wait()
        elif self.writer is not None:
            self.writer.release()


@dataclass(frozen=True)
class ClipSource:
    """The clip one camera recorded. ``start_offset_s``: its frame 0 on the study clock (s); ``drift_s_per_h``:
    its clock drift (s/h; frame ``f`` at ``core.fusion.stamps.stamp_times``)."""

    path: Path
    start_offset_s: float
    fps: float
    n_frames: int
    width: int
    height: int
    drift_s_per_h: float = 0.0


@dataclass(frozen=True)
class EvidenceSpec:
    """What to render.

    Attributes:
        camera: camera name (for the banner).
        t_min: time of the minimum TTC, study clock seconds.
        first_id, second_id: track ids of the conflict's road users.
        window_s: half-width of the window, seconds (±3 s by default).
        fps: output frame rate.
        max_width: frames wider than this are scaled down (pixels).
    """

    camera: str
    t_min: float
    first_id: str
    second_id: str
    window_s: float = 3.0
    fps: float = 10.0
    max_width: int = 960


@dataclass(frozen=True)
class RenderInfo:
    frames: int
    frames_with_video: int
    frames_with_detections: int
    width: int
    height: int
    fps: float


def output_times(t_min: float, window_s: float, fps: float) -> FloatArray:
    """(2n + 1,) study-clock times ``t_min + k / fps`` for ``|k| <= n = round(window_s · fps)``."""
    if not (fps > 0 and window_s >= 0 and math.isfinite(t_min)):
        raise ValueError(f"bad evidence window: t_min {t_min}, window {window_s} s, fps {fps}")
    n = round(window_s * fps)
    return np.asarray(t_min + np.arange(-n, n + 1) / fps, np.float64)


def clip_frame_indices(times: FloatArray, clip: ClipSource) -> IntArray:
    """(T,) clip frame nearest to each study time, or -1 where the clip does not cover it."""
    idx = np.rint(frame_of_time(times, clip.start_offset_s, clip.fps, clip.drift_s_per_h)).astype(np.int64)
    idx[(idx < 0) | (idx >= clip.n_frames)] = -1
    return idx


# --- Tracks in the window ----------------------------------------------------------------------


@dataclass(frozen=True)
class TrackStates:
    """Fused tracks at one instant: (N,) ids and classes, (N, 2) plan positions (m), (N,) heading
    (degrees, 0 = east, counter-clockwise), length and width (m)."""

    ids: list[str]
    classes: list[str]
    xy: FloatArray
    heading_deg: FloatArray
    length: FloatArray
    width: FloatArray


class TrackWindow:
    """The trajectories rows of a time window, for looking up every track's state at a time.

    ``trajectories``: a Trajectories-file table (design.md columns). A track's state at ``t`` is
    interpolated linearly between its two rows around ``t``, and only when they are at most
    ``max_gap_s`` apart; outside its rows it has no state.
    """

    def __init__(self, trajectories: pd.DataFrame, t0: float, t1: float, max_gap_s: float = 0.5) -> None:
        rows = trajectories[(trajectories["t"] >= t0 - max_gap_s) & (trajectories["t"] <= t1 + max_gap_s)]
        self.max_gap_s = max_gap_s
        self._tracks: list[tuple[str, str, FloatArray]] = []
        for track_id, group in rows.sort_values("t").groupby("track_id", sort=False):
            values = group[["t", "x", "y", "heading_deg", "length", "width"]].to_numpy(np.float64)
            self._tracks.append((str(track_id), str(group["class"].iloc[0]), values))

    def at(self, t: float) -> TrackStates:
        ids, classes, states = [], [], []
        for track_id, cls, v in self._tracks:
            k = int(np.searchsorted(v[:, 0], t))
            if k < len(v) and abs(v[k, 0] - t) < 1e-6:
                state = v[k, 1:]
            elif 0 < k < len(v) and v[k, 0] - v[k - 1, 0] <= self.max_gap_s:
                w = (t - v[k - 1, 0]) / (v[k, 0] - v[k - 1, 0])
                state = v[k - 1, 1:] * (1 - w) + v[k, 1:] * w
                # Headings do not interpolate linearly across ±180°; take the nearer row's.
                state[2] = v[k - 1 if w < 0.5 else k, 3]
            else:
                continue
            ids.append(track_id)
            classes.append(cls)
            states.append(state)
        s = np.asarray(states, np.float64).reshape(-1, 5)
        return TrackStates(ids, classes, s[:, :2], s[:, 2], s[:, 3], s[:, 4])


def _group(classes: Sequence[str]) -> IntArray:
    return np.asarray([CLASS_GROUP[CLASS_INDEX[c]] if c in CLASS_INDEX else -1 for c in classes], np.int64)


def ground_points(objects: Sequence[Mapping[str, Any]]) -> FloatArray:
    """(N, 2) raw-pixel ground point of each Detections-file object (ankles or box bottom)."""
    if not objects:
        return np.zeros((0, 2))
    boxes = np.asarray([o["box"] for o in objects], np.float64).reshape(-1, 4)
    points = box_bottom_centres(boxes).astype(np.float64)
    for i, obj in enumerate(objects):
        if obj["class"] == "person" and obj.get("keypoints"):
            kp = np.asarray(obj["keypoints"], np.float64).reshape(1, 17, 3)
            points[i] = person_ground_points(boxes[i : i + 1], kp)[0][0]
    return points


def label_objects(
    objects: Sequence[Mapping[str, Any]], mapping: GroundMapping | None, tracks: TrackStates
) -> list[str | None]:
    """The id of the fused track each detection belongs to (None when none is close enough).

    Detections and tracks are matched one to one (Hungarian on plan distance), only within a
    class group and within :data:`LABEL_GATE_M`.
    """
    labels: list[str | None] = [None] * len(objects)
    if not objects or not tracks.ids or mapping is None:
        return labels
    plan = mapping.to_plan(ground_points(objects))
    d = np.linalg.norm(plan[:, None, :] - tracks.xy[None, :, :], axis=2)
    det_group, trk_group = _group([o["class"] for o in objects]), _group(tracks.classes)
    gate = np.asarray(LABEL_GATE_M)[np.clip(det_group, 0, 2)]
    ok = np.isfinite(d) & (det_group[:, None] == trk_group[None, :]) & (d <= gate[:, None])
    if not ok.any():
        return labels
    cost = np.where(ok, d, 1e6)
    rows, cols = linear_sum_assignment(cost)
    for r, c in zip(rows, cols, strict=True):
        if ok[r, c]:
            labels[r] = tracks.ids[c]
    return labels


def footprint_outline(x: float, y: float, heading_deg: float, length: float, width: float, person: bool) -> FloatArray:
    """(M, 3) plan points (z = 0) outlining a road user: a 16-gon disc or the oriented rectangle."""
    if person:
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        r = max(width, 0.5) / 2
        return np.column_stack([x + r * np.cos(a), y + r * np.sin(a), np.zeros(16)])
    h = math.radians(heading_deg if math.isfinite(heading_deg) else 0.0)
    f, s = np.array([math.cos(h), math.sin(h)]), np.array([-math.sin(h), math.cos(h)])
    corners = [
        f * length / 2 + s * width / 2,
        -f * length / 2 + s * width / 2,
        -f * length / 2 - s * width / 2,
        f * length / 2 - s * width / 2,
    ]
    return np.array([[x + c[0], y + c[1], 0.0] for c in corners])


def _project(mapping: GroundMapping | None, points: FloatArray) -> FloatArray | None:
    project = getattr(mapping, "project_world", None)
    if project is None:
        return None
    try:
        return np.asarray(project(points), np.float64)
    except ValueError:  # a mapping without a pose cannot project 3D points
        return None


# --- Rendering ---------------------------------------------------------------------------------


class _Frames:
    """Sequential reader of the clip frames a render needs (one seek, then forward reads)."""

    def __init__(self, clip: ClipSource, first: int) -> None:
        self.capture = cv2.VideoCapture(str(clip.path))
        if not self.capture.isOpened():
            raise ClipError(f"{clip.path.name}: OpenCV cannot open this clip; upload it again")
        self.clip = clip
        if first > 0:
            self.capture.set(cv2.CAP_PROP_POS_FRAMES, first)
        self.next_index = first
        self.frame: npt.NDArray[np.uint8] | None = None

    def get(self, index: int) -> npt.NDArray[np.uint8]:
        while self.next_index <= index:
            ok, frame = self.capture.read()
            if not ok:
                raise ClipError(
                    f"{self.clip.path.name}: the clip stops decoding at frame {self.next_index} (of "
                    f"{self.clip.n_frames}); the file is damaged — upload a complete copy and run the analysis again"
                )
            self.frame, self.next_index = np.asarray(frame, np.uint8), self.next_index + 1
        assert self.frame is not None
        return self.frame

    def close(self) -> None:
        self.capture.release()


def _records_at(records: Mapping[int, Mapping[str, Any]], clip: ClipSource) -> Callable[[int], tuple[int, bool] | None]:
    frames = np.asarray(sorted(records), np.int64)
    hold = max(0, round(HOLD_S * clip.fps))

    def lookup(index: int) -> tuple[int, bool] | None:
        k = int(np.searchsorted(frames, index, side="right")) - 1
        if k < 0 or index - frames[k] > hold:
            return None
        return int(frames[k]), int(frames[k]) != index

    return lookup


def render_evidence(
    *,
    spec: EvidenceSpec,
    clip: ClipSource,
    records: Mapping[int, Mapping[str, Any]],
    mapping: GroundMapping | None,
    tracks: TrackWindow,
    out_path: Path,
    clock: Callable[[float], str] | None = None,
    labels: Mapping[str, str] | None = None,
    encoder: str | None = None,
) -> RenderInfo:
    """Write the annotated evidence clip of one camera to ``out_path`` (WebM, VP8); see the module doc.

    ``records``: the camera's Detections-file records by clip frame (only the window's are needed).
    ``labels``: track id -> text for the banner legend (e.g. ``"car 12"``). ``encoder``: ``"ffmpeg"``,
    ``"opencv"``, or None for ffmpeg when installed, else OpenCV.
    Raises :class:`ClipError` when the clip cannot be decoded over the window.
    """
    times = output_times(spec.t_min, spec.window_s, spec.fps)
    indices = clip_frame_indices(times, clip)
    scale = min(1.0, spec.max_width / clip.width)
    width, height = round(clip.width * scale / 2) * 2, round(clip.height * scale / 2) * 2
    sx, sy = width / clip.width, height / clip.height
    highlight = {spec.first_id: FIRST_COLOUR, spec.second_id: SECOND_COLOUR}
    legend = labels or {}
    lookup = _records_at(records, clip)
    label_cache: dict[int, list[DrawnObject]] = {}
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(suffix=".webm", dir=out_path.parent)
    os.close(fd)
    try:
        writer = _Writer(tmp_name, spec.fps, (width, height), encoder)
    except BaseException:
        os.unlink(tmp_name)
        raise
    valid = indices[indices >= 0]
    frames = _Frames(clip, int(valid[0])) if len(valid) else None
    with_video = with_detections = 0
    try:
        for t, index in zip(times, indices, strict=True):
            if index < 0 or frames is None:
                image = blank_frame(width, height, f"{spec.camera}: no video at this time")
            else:
                resized = cv2.resize(frames.get(int(index)), (width, height), interpolation=cv2.INTER_AREA)
                image = np.asarray(resized, np.uint8)
                with_video += 1
            states = tracks.at(float(t))
            found = lookup(int(index)) if index >= 0 else None
            if found is not None:
                frame_no, held = found
                if frame_no not in label_cache:
                    label_cache[frame_no] = _drawn(records[frame_no], mapping, tracks, clip, sx, sy)
                draw_objects(image, label_cache[frame_no], highlight, held=held)
                with_detections += 1
            for track_id, colour in highlight.items():
                _draw_fused(image, states, track_id, colour, mapping, sx, sy)
            dt = float(t) - spec.t_min
            when = clock(float(t)) if clock else f"t = {t:.2f} s"
            lines = [
                f"{spec.camera}  {when}  (min TTC {dt:+.1f} s)",
                f"orange: {legend.get(spec.first_id, spec.first_id)}   magenta: "
                f"{legend.get(spec.second_id, spec.second_id)}   dashed: fused position",
            ]
            draw_header(image, lines, at_min_ttc=abs(dt) < 0.5 / spec.fps)
            writer.write(image)
        writer.close()
    except BaseException:
        writer.abort()
        os.unlink(tmp_name)
        raise
    finally:
        if frames is not None:
            frames.close()
    os.replace(tmp_name, out_path)
    return RenderInfo(len(times), with_video, with_detections, width, height, spec.fps)


def _drawn(
    record: Mapping[str, Any],
    mapping: GroundMapping | None,
    tracks: TrackWindow,
    clip: ClipSource,
    sx: float,
    sy: float,
) -> list[DrawnObject]:
    objects = list(record.get("objects") or [])
    # The frame's time now, not the file's stamp: that carries the offset of the day it was detected (and no drift).
    t = float(record["t"])
    if clip.fps > 0 and "frame" in record:
        t = float(stamp_times(int(record["frame"]), clip.start_offset_s, clip.fps, clip.drift_s_per_h))
    labels = label_objects(objects, mapping, tracks.at(t))
    drawn = []
    for obj, label in zip(objects, labels, strict=True):
        box = np.asarray(obj["box"], np.float64) * [sx, sy, sx, sy]
        kp = None
        if obj.get("keypoints"):
            kp = np.asarray(obj["keypoints"], np.float64).reshape(17, 3) * [sx, sy, 1.0]
        drawn.append(DrawnObject(str(obj["class"]), box, kp, label))
    return drawn


def _draw_fused(
    image: npt.NDArray[np.uint8],
    states: TrackStates,
    track_id: str,
    colour: tuple[int, int, int],
    mapping: GroundMapping | None,
    sx: float,
    sy: float,
) -> None:
    if track_id not in states.ids:
        return
    i = states.ids.index(track_id)
    outline = footprint_outline(
        float(states.xy[i, 0]),
        float(states.xy[i, 1]),
        float(states.heading_deg[i]),
        float(states.length[i]),
        float(states.width[i]),
        states.classes[i] == "person",
    )
    px = _project(mapping, outline)
    if px is None:
        return
    draw_polygon(image, px * [sx, sy], colour, dashed=True)
