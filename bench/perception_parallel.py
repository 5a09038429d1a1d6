"""Wall-clock camera-frames per second of the default perception stage with N worker processes at once.

What a machine running ``celery worker --concurrency N`` with ``PERCEPTION_THREADS=1`` does: N
processes, each with one onnxruntime thread, each running the production stage (``detect_clip``,
the default detector, tiling and pose model) over its own copy of a 1280×720 H.264 clip, started
together. Reported: total frames ÷ wall time from the first start to the last end, for 1 and N
processes in the same run, for each detector asked for (default: the pipeline's), the detectors
alternating so that load from other processes hits them alike. Model loading is not timed (a worker
loads once per job).

    .venv/bin/python bench/perception_parallel.py [--clip PATH] [--frames 120] [--processes 2] \
        [--detectors nanodet,nanodet-int8] [--repeats 1]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))


def _run(clip: str, frames: int, detector: str, threads: int, start: mp.synchronize.Event, out: mp.Queue) -> None:  # type: ignore[type-arg]
    from core.perception import PipelineConfig, SessionConfig, detect_clip, detector_min_scores, load_models

    config = PipelineConfig(
        detector=detector, min_scores=detector_min_scores(detector), models_dir=REPO / "models",
        session=SessionConfig(intra_op_threads=threads),
    )  # fmt: skip
    models = load_models(config)
    start.wait()
    began = time.monotonic()
    count = sum(1 for _ in detect_clip(clip, "cam", frames=range(frames), config=config, models=models))
    out.put((began, time.monotonic(), count))


def measure(clip: str, frames: int, processes: int, detector: str, threads: int = 1) -> float:
    start, out = mp.Event(), mp.Queue()
    workers = [mp.Process(target=_run, args=(clip, frames, detector, threads, start, out)) for _ in range(processes)]
    for w in workers:
        w.start()
    time.sleep(15)  # let every process load and check its models before the clock starts
    start.set()
    results = [out.get() for _ in workers]
    for w in workers:
        w.join()
    began, ended = min(r[0] for r in results), max(r[1] for r in results)
    return sum(r[2] for r in results) / (ended - began)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clip", default="", help="default: vtest.avi scaled to 1280×720 H.264 (bench/perception.py)")
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--detectors", default="", help="comma-separated manifest names (default: the pipeline's)")
    parser.add_argument("--repeats", type=int, default=1, help="rounds over the detectors; each figure is the best")
    parser.add_argument(
        "--oversubscribed", action="store_true",
        help="also run N processes with 2 onnxruntime threads each (what PERCEPTION_THREADS=0 meant before it shared "
        "the cores)",
    )  # fmt: skip
    args = parser.parse_args()
    clip = args.clip
    if not clip:
        import tempfile

        from perception import make_720p  # bench/perception.py: vtest.avi scaled to 1280×720 H.264

        source = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
        clip = str(make_720p(source, Path(tempfile.mkdtemp(prefix="bench-720p-")) / "vtest-720p.mp4"))
    from core.perception import PipelineConfig

    detectors = [d.strip() for d in args.detectors.split(",") if d.strip()] or [PipelineConfig().detector]
    best: dict[tuple[str, int], float] = {}
    for _ in range(args.repeats):
        for detector in detectors:
            for n in (1, args.processes):
                rate = measure(clip, args.frames, n, detector)
                best[detector, n] = max(best.get((detector, n), 0.0), rate)
            if args.oversubscribed:
                rate = measure(clip, args.frames, args.processes, detector, threads=2)
                best[detector, -1] = max(best.get((detector, -1), 0.0), rate)
    print(f"clip {clip}, {args.frames} frames per process, default tiling and pose, 1 onnxruntime thread per process")
    print(f"| detector | 1 process, camera-frames/s (wall) | {args.processes} processes, camera-frames/s (wall) |")
    print("| --- | ---: | ---: |")
    for detector in detectors:
        print(f"| {detector} | {best[detector, 1]:.1f} | {best[detector, args.processes]:.1f} |")
    if args.oversubscribed:
        print(f"\n{args.processes} processes × 2 onnxruntime threads each:")
        for detector in detectors:
            print(f"| {detector} | | {best[detector, -1]:.1f} |")


if __name__ == "__main__":
    main()
