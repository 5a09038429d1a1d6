"""Video probing on real files: measurements, and a clear failure for each kind of bad clip."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.video_factory import write_clip
from video_ingest.probe import (
    ProbeError,
    VideoProbe,
    encode_thumbnail,
    fps_mismatch,
    probe_video,
    sample_positions,
    sha256_file,
)

BOTH_STRATEGIES = pytest.mark.parametrize(
    "full_decode_frames", [100_000, 0], ids=["every frame decoded", "sampled by seeking"]
)


@BOTH_STRATEGIES
def test_the_demo_clip_measures_as_the_real_recording_it_is(demo_clip: Path, full_decode_frames: int) -> None:
    fractions: list[float] = []
    probe = probe_video(demo_clip, full_decode_frames=full_decode_frames, on_progress=fractions.append)
    assert isinstance(probe, VideoProbe)
    assert (probe.fps, probe.frame_count, probe.width, probe.height) == (10.0, 300, 768, 576)
    assert probe.duration_s == pytest.approx(30.0)
    assert probe.thumbnail.shape == (576, 768, 3)
    assert fractions[-1] == 1.0
    assert fractions == sorted(fractions)


def test_the_full_opencv_sample_decodes_to_its_last_frame(vtest_avi: Path) -> None:
    probe = probe_video(vtest_avi)
    assert isinstance(probe, VideoProbe)
    assert probe.frame_count == 795


@BOTH_STRATEGIES
def test_a_truncated_file_is_refused_and_says_how_far_it_decodes(truncated_clip: Path, full_decode_frames: int) -> None:
    with pytest.raises(ProbeError) as raised:
        probe_video(truncated_clip, full_decode_frames=full_decode_frames)
    assert raised.value.code == "truncated"
    assert "of 300" in raised.value.message
    assert "Copy the complete file again" in raised.value.message
    # Both strategies find the same last decodable frame: about half of the bytes, half the frames.
    decodable = int(raised.value.message.split("(frame ")[1].split(" ")[0])
    assert 100 < decodable < 200


def test_a_text_file_renamed_mp4_is_not_a_video(text_as_mp4: Path) -> None:
    with pytest.raises(ProbeError) as raised:
        probe_video(text_as_mp4)
    assert raised.value.code == "not_video"
    assert "notes.mp4 is not a video" in raised.value.message


def test_an_empty_file_is_refused_before_decoding(tmp_path: Path) -> None:
    path = tmp_path / "empty.mp4"
    path.write_bytes(b"")
    with pytest.raises(ProbeError) as raised:
        probe_video(path)
    assert raised.value.code == "empty"
    assert "empty (0 bytes)" in raised.value.message


def test_a_container_without_frames_is_a_zero_length_clip(tmp_path: Path) -> None:
    path = write_clip(tmp_path / "zero.avi", frames=0)
    with pytest.raises(ProbeError) as raised:
        probe_video(path)
    assert raised.value.code == "no_frames"
    assert "zero-length" in raised.value.message


def test_a_missing_file_raises_a_probe_error_not_an_os_error(tmp_path: Path) -> None:
    with pytest.raises(ProbeError) as raised:
        probe_video(tmp_path / "gone.avi")
    assert raised.value.code == "missing"
    assert "gone.avi could not be read" in raised.value.message


@BOTH_STRATEGIES
def test_a_written_clip_reads_back_its_rate_and_size(tmp_path: Path, full_decode_frames: int) -> None:
    path = write_clip(tmp_path / "c.avi", fps=25.0, frames=30, size=(320, 240))
    probe = probe_video(path, full_decode_frames=full_decode_frames)
    assert isinstance(probe, VideoProbe)
    assert (probe.fps, probe.frame_count, probe.width, probe.height) == (25.0, 30, 320, 240)


@pytest.mark.parametrize(
    ("frame_count", "samples", "expected"),
    [
        (0, 12, []),
        (1, 12, [0]),
        (5, 12, [0, 1, 2, 3, 4]),
        (795, 5, [0, 198, 397, 596, 794]),
        (100, 1, [0]),
        (100, 0, []),
    ],
)
def test_sample_positions_span_the_whole_clip(frame_count: int, samples: int, expected: list[int]) -> None:
    assert sample_positions(frame_count, samples) == expected


@pytest.mark.parametrize(
    ("fps", "others", "agrees"),
    [
        (30.0, [], True),
        (29.97, [30.0], True),
        (30.0, [30.0, 29.97, 30.0], True),
        (25.0, [30.0], False),
        (15.0, [30.0, 30.0], False),
    ],
)
def test_frame_rates_agree_within_the_tolerance(fps: float, others: list[float], agrees: bool) -> None:
    message = fps_mismatch(fps, others, tolerance=0.05)
    assert (message is None) is agrees
    if message is not None:
        assert "Re-export" in message
        assert f"{fps:.3g} fps" in message


def test_the_file_checksum_is_sha256_of_its_bytes(tmp_path: Path) -> None:
    path = tmp_path / "blob.bin"
    data = np.random.default_rng(1).integers(0, 255, 3_000_000, dtype=np.uint8).tobytes()
    path.write_bytes(data)
    progress: list[float] = []
    assert sha256_file(path, block_bytes=1_000_000, on_progress=progress.append) == hashlib.sha256(data).hexdigest()
    assert progress == pytest.approx([1 / 3, 2 / 3, 1.0])


def test_a_thumbnail_is_a_jpeg_no_wider_than_asked() -> None:
    frame = np.zeros((576, 768, 3), np.uint8)
    jpeg = encode_thumbnail(frame, max_width=384)
    decoded = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert jpeg[:2] == b"\xff\xd8"
    assert decoded.shape == (288, 384, 3)


@pytest.mark.parametrize(
    ("fps", "size", "declared", "kind"),
    [
        (float("nan"), (320, 240), 30, "bad_fps"),
        (0.0, (320, 240), 30, "bad_fps"),
        (1001.0, (320, 240), 30, "bad_fps"),
        (25.0, (0, 240), 30, "no_size"),
        (25.0, (320, 240), 0, "no_frames"),
        (25.0, (320, 240), 30, None),
    ],
)
def test_what_a_clip_declares_is_checked_before_it_is_decoded(fps, size, declared, kind) -> None:
    from video_ingest.probe import _check_header

    if kind is None:
        _check_header("c.avi", fps, size, declared)  # does not raise
        return
    with pytest.raises(ProbeError) as raised:
        _check_header("c.avi", fps, size, declared)
    assert raised.value.code == kind


def test_what_decoding_finds_is_told_with_the_frames_involved() -> None:
    from video_ingest.probe import _Scan, _scanned_probe

    frame = np.zeros((240, 320, 3), np.uint8)
    with pytest.raises(ProbeError) as odd:
        _scanned_probe("c.avi", _Scan(5, frame, (5, 640, 480)), 25.0, (320, 240), 30, "MJPG")
    assert odd.value.code == "size_changes"
    assert "(320×240 declared, 640×480 at frame 5)" in odd.value.message
    with pytest.raises(ProbeError) as nothing:
        _scanned_probe("c.avi", _Scan(0, None), 25.0, (320, 240), 30, "MJPG")
    assert nothing.value.code == "corrupt"
    probe = _scanned_probe("c.avi", _Scan(29, frame), 25.0, (320, 240), 30, "MJPG")
    assert isinstance(probe, VideoProbe)
    assert (probe.frame_count, probe.width, probe.height, probe.codec) == (29, 320, 240, "MJPG")
