"""Frames far into a clip are reached by seeking, and they are exactly the frames a full decode gives."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from core.perception.video import SEEK_AFTER_FRAMES, FrameSource
from tests.conftest import DEMO_CLIP


def _sequential(path: Path, wanted: list[int]) -> dict[int, np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    out, index = {}, 0
    while index <= max(wanted):
        ok, frame = capture.read()
        assert ok
        if index in wanted:
            out[index] = frame
        index += 1
    capture.release()
    return out


def _mp4_copy(tmp_path: Path, frames: int = 300) -> Path:
    """The demo clip re-encoded as MPEG-4 in MP4 (another container and key-frame layout)."""
    source, target = cv2.VideoCapture(str(DEMO_CLIP)), tmp_path / "copy.mp4"
    writer = cv2.VideoWriter(str(target), cv2.VideoWriter.fourcc(*"mp4v"), 10.0, (768, 576))
    for _ in range(frames):
        ok, frame = source.read()
        assert ok
        writer.write(frame)
    writer.release()
    source.release()
    return target


@pytest.mark.parametrize("container", ["avi", "mp4"])
def test_a_chunk_that_starts_late_in_the_clip_gets_the_exact_frames(container: str, tmp_path: Path) -> None:
    path = DEMO_CLIP if container == "avi" else _mp4_copy(tmp_path)
    wanted = [SEEK_AFTER_FRAMES + 7, SEEK_AFTER_FRAMES + 17, 299]
    with FrameSource(path, frames=wanted) as source:
        got = dict(source.read())
    expected = _sequential(path, wanted)
    assert sorted(got) == wanted
    for index in wanted:
        assert np.array_equal(got[index], expected[index]), f"frame {index} differs from a full decode"
