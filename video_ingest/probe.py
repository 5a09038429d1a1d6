"""Open a video file, measure it and decide whether it can be analysed (pure: no Django).

The checks are the ones that matter for later stages: the file must decode, its frame rate and
size must be known, and frames from the start to the end must be readable (a file copied off a
recorder that was cut short decodes its first half and then fails; we find that here rather than
an hour into perception). A clip that cannot be used raises a :class:`ProbeError` (a
:class:`core.problems.CoreError`) whose code says why and whose message says what is wrong and what
to do.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from core.problems import CoreError, Problem

ProgressCallback = Callable[[float], None]
"""Called with the fraction done, 0.0–1.0."""

#: Frames of a clip's declared length that may be missing at its end before we call it truncated.
#: Recorders often declare one or two frames more than they wrote.
END_SLACK_FRAMES = 3

#: Clips up to this many frames are decoded completely; longer ones are checked by sampling.
FULL_DECODE_FRAMES = 3000


@dataclass(frozen=True)
class VideoProbe:
    """What validation measured. ``frame_count`` counts frames that actually decode."""

    fps: float
    frame_count: int
    width: int
    height: int
    codec: str
    thumbnail: NDArray[np.uint8] = field(repr=False)  # (h, w, 3) BGR, a frame from mid-clip

    @property
    def duration_s(self) -> float:
        return self.frame_count / self.fps


class ProbeError(CoreError):
    """A clip that cannot be used, with a message for the person who uploaded it.

    ``code`` is short and machine-readable: missing, empty, not_video, bad_fps, no_size, no_frames,
    size_changes, corrupt, truncated.
    """

    def __init__(self, code: str, message: str) -> None:
        super().__init__([Problem(code, message)])


def _fourcc_text(value: float) -> str:
    code = int(value)
    text = "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4))
    return text if text.isprintable() and text.strip() else "unknown"


def _read_frame_at(capture: cv2.VideoCapture, index: int) -> NDArray[np.uint8] | None:
    capture.set(cv2.CAP_PROP_POS_FRAMES, index)
    ok, frame = capture.read()
    if not ok or frame is None or frame.size == 0:
        return None
    return np.asarray(frame, dtype=np.uint8)


def sample_positions(frame_count: int, samples: int) -> list[int]:
    """Evenly spaced frame indices from the first to the last frame, unique and ascending.

    >>> sample_positions(795, 5)
    [0, 198, 397, 596, 794]
    """
    if frame_count <= 0 or samples <= 0:
        return []
    if samples == 1 or frame_count == 1:
        return [0]
    raw = np.linspace(0, frame_count - 1, num=min(samples, frame_count))
    return sorted({round(float(v)) for v in raw})


def _last_decodable(capture: cv2.VideoCapture, good: int, bad: int) -> int:
    """Binary search for the last frame index that decodes, given ``good`` decodes, ``bad`` not."""
    while bad - good > 1:
        middle = (good + bad) // 2
        if _read_frame_at(capture, middle) is None:
            bad = middle
        else:
            good = middle
    return good


def _clock(frame: int, fps: float) -> str:
    seconds = int(frame / fps)
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


@dataclass(frozen=True)
class _Scan:
    """What decoding found: how many frames from the start decode, and a thumbnail."""

    decodable: int
    thumbnail: NDArray[np.uint8] | None
    odd_size: tuple[int, int, int] | None = None  # (frame index, width, height) of a frame of another size


def _scan_every_frame(
    capture: cv2.VideoCapture, declared: int, size: tuple[int, int], on_progress: ProgressCallback | None
) -> _Scan:
    """Decode every frame in order (``grab`` decodes without colour conversion)."""
    middle = declared // 2
    report_every = max(1, declared // 50)
    thumbnail: NDArray[np.uint8] | None = None
    for index in range(declared):
        if not capture.grab():
            return _Scan(index, thumbnail)
        if index in (0, middle):
            ok, frame = capture.retrieve()
            if not ok or frame is None:
                return _Scan(index, thumbnail)
            if (frame.shape[1], frame.shape[0]) != size:
                return _Scan(index, thumbnail, (index, frame.shape[1], frame.shape[0]))
            thumbnail = np.asarray(frame, dtype=np.uint8)
        if on_progress is not None and index % report_every == 0:
            on_progress(index / declared)
    if on_progress is not None:
        on_progress(1.0)
    return _Scan(declared, thumbnail)


def _scan_samples(
    capture: cv2.VideoCapture,
    declared: int,
    size: tuple[int, int],
    samples: int,
    on_progress: ProgressCallback | None,
) -> _Scan:
    """Seek to ``samples`` frames spread over the clip; on a failure, find the last good frame."""
    positions = sample_positions(declared, samples)
    middle = positions[len(positions) // 2]
    last_good = -1
    thumbnail: NDArray[np.uint8] | None = None
    for done, index in enumerate(positions, start=1):
        frame = _read_frame_at(capture, index)
        if frame is None:
            decodable = _last_decodable(capture, last_good, index) + 1 if last_good >= 0 else 0
            return _Scan(decodable, thumbnail)
        if (frame.shape[1], frame.shape[0]) != size:
            return _Scan(index, thumbnail, (index, frame.shape[1], frame.shape[0]))
        last_good = index
        if index == middle or thumbnail is None:
            thumbnail = frame
        if on_progress is not None:
            on_progress(done / len(positions))
    return _Scan(declared, thumbnail)


def probe_video(
    path: str | os.PathLike[str],
    *,
    samples: int = 12,
    full_decode_frames: int = FULL_DECODE_FRAMES,
    on_progress: ProgressCallback | None = None,
) -> VideoProbe:
    """Measure the clip at ``path`` and check that it decodes from its first to its last frame.

    Clips of up to ``full_decode_frames`` frames are decoded completely (cheaper than seeking
    in codecs with sparse key frames); longer ones by seeking to ``samples`` frames spread over
    their length, so an hours-long clip is checked in seconds (see bench/validate_clip.py).

    Raises:
        ProbeError: the clip cannot be used (see its codes).
    """
    name = Path(path).name
    _check_file(path, name)
    capture = cv2.VideoCapture(os.fspath(path))
    try:
        if not capture.isOpened():
            raise ProbeError(
                "not_video",
                f"{name} is not a video this system can decode. Upload the camera's video file "
                "(for example .mp4, .avi, .mkv); if it is one, re-export it with H.264 or MJPEG.",
            )
        fps = float(capture.get(cv2.CAP_PROP_FPS))
        declared = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        width = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        codec = _fourcc_text(capture.get(cv2.CAP_PROP_FOURCC))
        _check_header(name, fps, (width, height), declared)
        if declared <= full_decode_frames:
            scan = _scan_every_frame(capture, declared, (width, height), on_progress)
        else:
            scan = _scan_samples(capture, declared, (width, height), samples, on_progress)
    finally:
        capture.release()
    return _scanned_probe(name, scan, fps, (width, height), declared, codec)


def _check_file(path: str | os.PathLike[str], name: str) -> None:
    """Raise a :class:`ProbeError` if the file cannot be a clip before it is opened (missing, empty)."""
    try:
        file_size = os.path.getsize(path)
    except OSError as exc:
        raise ProbeError("missing", f"{name} could not be read ({exc.strerror}); upload it again.") from exc
    if file_size == 0:
        raise ProbeError("empty", f"{name} is empty (0 bytes); copy the clip again from the recorder.")


def _check_header(name: str, fps: float, size: tuple[int, int], declared: int) -> None:
    """Raise a :class:`ProbeError` if what the opened clip declares (frame rate, frame size, frame count) is
    unusable."""
    if not np.isfinite(fps) or fps <= 0 or fps > 1000:
        raise ProbeError(
            "bad_fps",
            f"{name} does not state a usable frame rate ({fps:g} fps). Re-export it with a constant frame rate.",
        )
    if size[0] <= 0 or size[1] <= 0:
        raise ProbeError("no_size", f"{name} has no frame size; re-export the clip.")
    if declared <= 0:
        raise ProbeError(
            "no_frames",
            f"{name} contains no video frames (zero-length clip). Check the export settings "
            "of the recorder and upload the clip again.",
        )


def _scanned_probe(name: str, scan: _Scan, fps: float, size: tuple[int, int], declared: int, codec: str) -> VideoProbe:
    """The clip's measurements; a :class:`ProbeError` for what decoding found wrong (a frame of another size,
    nothing decodes, frames missing at the end)."""
    if scan.odd_size is not None:
        index, odd_width, odd_height = scan.odd_size
        raise ProbeError(
            "size_changes",
            f"{name} changes frame size mid-clip ({size[0]}×{size[1]} declared, "
            f"{odd_width}×{odd_height} at frame {index}); re-export it at one size.",
        )
    if scan.decodable == 0 or scan.thumbnail is None:
        raise ProbeError(
            "corrupt",
            f"{name} opens but no frame decodes: the file is corrupt. Copy it again from the recorder.",
        )
    if declared - scan.decodable > END_SLACK_FRAMES:
        raise ProbeError(
            "truncated",
            f"{name} is truncated or corrupt: frames decode only up to {_clock(scan.decodable, fps)} "
            f"(frame {scan.decodable} of {declared}, {_clock(declared, fps)} declared). Copy the "
            "complete file again from the recorder and upload it.",
        )
    # A header that promised a few frames more than were written is common; count what decodes.
    return VideoProbe(
        fps=fps,
        frame_count=scan.decodable,
        width=size[0],
        height=size[1],
        codec=codec,
        thumbnail=scan.thumbnail,
    )


def fps_mismatch(fps: float, others: list[float], tolerance: float) -> str | None:
    """Describe how ``fps`` disagrees with the study's other clips, or None when it agrees.

    ``tolerance`` is relative (0.05 = 5 %): 29.97 and 30 agree, 25 and 30 do not.
    """
    if not others:
        return None
    reference = float(np.median(np.asarray(others, dtype=np.float64)))
    if abs(fps - reference) <= tolerance * reference:
        return None
    return (
        f"Its frame rate is {fps:.3g} fps but the study's other clips run at {reference:.3g} fps. "
        f"Re-export it at {reference:.3g} fps, or put cameras with different rates in separate studies."
    )


def sha256_file(
    path: str | os.PathLike[str],
    *,
    block_bytes: int = 4 * 1024 * 1024,
    on_progress: ProgressCallback | None = None,
) -> str:
    """Hex SHA-256 of a file read in blocks, so multi-GB clips never sit in memory."""
    digest = hashlib.sha256()
    total = max(os.path.getsize(path), 1)
    done = 0
    with open(path, "rb") as handle:
        while block := handle.read(block_bytes):
            digest.update(block)
            done += len(block)
            if on_progress is not None:
                on_progress(done / total)
    return digest.hexdigest()


def encode_thumbnail(frame: NDArray[np.uint8], *, max_width: int = 480) -> bytes:
    """JPEG bytes of ``frame`` (h, w, 3 BGR) scaled down to at most ``max_width`` pixels wide."""
    height, width = frame.shape[:2]
    scaled = frame
    if width > max_width:
        new_size = (max_width, max(1, round(height * max_width / width)))
        scaled = np.asarray(cv2.resize(frame, new_size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    ok, buffer = cv2.imencode(".jpg", scaled, [cv2.IMWRITE_JPEG_QUALITY, 85])
    if not ok:
        raise RuntimeError("JPEG encoding of the thumbnail failed")
    return bytes(buffer.tobytes())
