"""How much validation costs compared with decoding the whole clip (real files, real decoding).

Validation (checksum + probe with sampled decoding) must stay a small fraction of one full
decode, because perception will decode every frame anyway and an hours-long clip must not
wait minutes before it is accepted. Reported as ratios measured in the same run.

    .venv/bin/python bench/validate_clip.py [CLIP ...]   (default: the demo clip and vtest.avi)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from video_ingest.probe import probe_video, sha256_file

DEFAULT_CLIPS = [
    Path(__file__).resolve().parent.parent / "demo" / "assets" / "vtest-30s.avi",
    Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi"),
]


def best_of(repeats: int, func) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def full_decode(path: Path) -> int:
    capture = cv2.VideoCapture(str(path))
    frames = 0
    while capture.read()[0]:
        frames += 1
    capture.release()
    return frames


def long_clip(source: Path, target: Path, repeats: int) -> Path:
    """Re-encode ``source`` ``repeats`` times end to end (XVID, OpenCV's default key-frame interval)."""
    if target.exists():
        return target
    capture = cv2.VideoCapture(str(source))
    fps = capture.get(cv2.CAP_PROP_FPS)
    size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    writer = cv2.VideoWriter(str(target), cv2.VideoWriter.fourcc(*"XVID"), fps, size)
    for _ in range(repeats):
        for frame in frames:
            writer.write(frame)
    writer.release()
    return target


def main(paths: list[Path]) -> None:
    print(
        "| clip | frames | full decode (s) | checksum (s) | every-frame probe (s) | sampled probe (s) "
        "| every-frame / full decode | sampled / full decode |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for path in paths:
        if not path.exists():
            continue
        frames = full_decode(path)
        decode_s = best_of(3, lambda p=path: full_decode(p))
        checksum_s = best_of(3, lambda p=path: sha256_file(p))
        every_s = best_of(3, lambda p=path: probe_video(p, full_decode_frames=10**9))
        sampled_s = best_of(3, lambda p=path: probe_video(p, full_decode_frames=0))
        print(
            f"| {path.name} | {frames} | {decode_s:.3f} | {checksum_s:.4f} | {every_s:.3f} | {sampled_s:.3f} "
            f"| {every_s / decode_s:.2f} | {sampled_s / decode_s:.3f} |"
        )


if __name__ == "__main__":
    clips = [Path(p) for p in sys.argv[1:]] or [
        *DEFAULT_CLIPS,
        long_clip(DEFAULT_CLIPS[0], Path(tempfile.gettempdir()) / "bench-vtest-x20.avi", repeats=20),
    ]
    main(clips)
