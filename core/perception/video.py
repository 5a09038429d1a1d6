"""Decode the frames perception needs, in order, with clear errors for damaged clips."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from types import TracebackType

import cv2
import numpy as np
from numpy.typing import NDArray

from .errors import ClipError
from .timing import StageTimer

#: Frames of the declared length that may be missing at the end before a clip counts as truncated
#: (recorders often declare one or two frames more than they wrote; same slack as the probe).
END_SLACK_FRAMES = 3
#: A first wanted frame this far in is reached by seeking rather than by grabbing every frame before it.
SEEK_AFTER_FRAMES = 250


class FrameSource:
    """Frames ``0, stride, 2·stride, …`` or exactly ``frames`` of a clip, decoded with OpenCV.

    A video file is read with OpenCV's default (FFmpeg) backend; a numbered image sequence such as
    ``export/frame_%05d.jpg`` with OpenCV's image-sequence reader (give ``fps``: it has none).
    Skipped frames are only ``grab()``-ed (decoded, not converted). Raises :class:`ClipError` when
    the clip cannot be opened, a requested frame is past its end, it stops decoding before its
    declared length, or a frame has another size than the first.
    """

    def __init__(
        self, path: Path | str, *, stride: int = 1, frames: Sequence[int] | None = None, fps: float | None = None
    ) -> None:
        self.path = Path(path)
        if stride < 1:
            raise ValueError(f"stride must be ≥ 1, got {stride}")
        sequence = "%" in self.path.name
        if not (self.path.parent.is_dir() if sequence else self.path.is_file()):
            raise ClipError(f"{self.path}: no such clip; upload it again")
        if sequence:
            self.capture = cv2.VideoCapture(str(self.path), cv2.CAP_IMAGES)
        else:
            self.capture = cv2.VideoCapture(str(self.path))
        if not self.capture.isOpened():
            raise ClipError(f"{self.path}: OpenCV cannot open this file as a video; re-export it as MP4 (H.264)")
        self.fps = float(fps) if fps is not None else float(self.capture.get(cv2.CAP_PROP_FPS))
        self.declared = int(self.capture.get(cv2.CAP_PROP_FRAME_COUNT))
        self.width = int(self.capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self.capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if not (self.fps > 0 and self.width > 0 and self.height > 0):
            self.close()
            raise ClipError(
                f"{self.path}: frame rate or size unknown (fps {self.fps:g}, {self.width}×{self.height}); "
                "re-export the clip with a constant frame rate (or give the frame rate of an image sequence)"
            )
        self.explicit = frames is not None
        if frames is not None:
            wanted = sorted({int(f) for f in frames})
            if wanted and wanted[0] < 0:
                self.close()
                raise ClipError(f"frame {wanted[0]} requested; frame numbers start at 0")
            if self.declared > 0 and wanted and wanted[-1] >= self.declared:
                self.close()
                raise ClipError(
                    f"{self.path}: frame {wanted[-1]} requested but the clip has {self.declared} frames "
                    f"(0–{self.declared - 1})"
                )
            self.indices = wanted
        else:
            if self.declared <= 0:
                self.close()
                raise ClipError(f"{self.path}: the clip does not say how many frames it has; re-export it")
            self.indices = list(range(0, self.declared, stride))

    def read(self, timer: StageTimer | None = None) -> Iterator[tuple[int, NDArray[np.uint8]]]:
        """(frame index, BGR frame (height, width, 3) uint8) for each wanted frame."""
        timer = timer or StageTimer()
        wanted = iter(self.indices)
        target = next(wanted, None)
        index = self._seek(target) if target is not None and target >= SEEK_AFTER_FRAMES else 0
        while target is not None:
            with timer("decode"):
                if index < target:
                    ok = self.capture.grab()
                    frame = None
                else:
                    ok, frame = self.capture.read()
            if not ok:
                self._stopped(index)
                return
            if frame is not None:
                if frame.shape[:2] != (self.height, self.width):
                    raise ClipError(
                        f"{self.path}: frame {index} is {frame.shape[1]}×{frame.shape[0]}, the clip started at "
                        f"{self.width}×{self.height}; a clip must keep one size — split it where the size changes"
                    )
                yield index, np.asarray(frame, dtype=np.uint8)
                target = next(wanted, None)
            index += 1

    def _seek(self, target: int) -> int:
        """Jump to frame ``target`` (a chunk of a long clip starts far in); returns the frame now next.

        FFmpeg seeks to the key frame before ``target`` and decodes forward, so the frame is exact;
        should a backend land elsewhere, the reader starts over from frame 0 and grabs its way there.
        """
        landed = self.capture.set(cv2.CAP_PROP_POS_FRAMES, target) and self.capture.get(cv2.CAP_PROP_POS_FRAMES)
        if landed is not False and int(landed) == target:
            return target
        self.capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
        return 0

    def _stopped(self, index: int) -> None:
        expected = self.declared
        if self.explicit and self.indices and index <= self.indices[-1]:
            raise ClipError(
                f"{self.path}: the clip stops decoding at frame {index}, before requested frame {self.indices[-1]}; "
                "the file is truncated or damaged — upload a complete copy, or ask for earlier frames"
            )
        if index < expected - END_SLACK_FRAMES:
            raise ClipError(
                f"{self.path}: the clip stops decoding at frame {index} of {expected}; the file is truncated or "
                "damaged — upload a complete copy (or trim it to the part that plays)"
            )

    def close(self) -> None:
        self.capture.release()

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
