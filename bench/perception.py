"""Perception throughput on real decoding and the shipped models, and what onnxruntime tuning gives.

For a clip (default: Debian's vtest.avi scaled to 1280×720 H.264, the size of the target), it
runs the whole stage (``detect_clip``) and reports camera-frames per second and ms per frame for
each stage (decode, pre-processing, each model, post-processing). Then, on the same frames in the
same run, it measures "the limit": decoding those frames plus exactly the same number of calls of
each model on inputs of the same shapes, with nothing else — and prints stage time ÷ limit time.
Finally it times each model alone under different onnxruntime settings (threads, graph
optimisation level, batching, int8 static quantisation). Each timing is the best of ``--repeats``.

    .venv/bin/python bench/perception.py [--clip PATH] [--frames 120] [--repeats 3] [--skip-tuning]
    .venv/bin/python bench/perception.py --detector nanodet,nanodet-int8   # compare detectors in one run
    .venv/bin/python bench/perception.py --demo-scene var/demo-scene --demo-stride 3   # tiling on the demo scene

With several ``--detector`` names the footage check covers each, the stage table runs boxes only,
the default pipeline on 1 thread and on 2 threads for each (alternating detectors), and the
tuning table times each detector model.

int8 needs the ``onnx`` package (a development dependency); it is skipped without it.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from core.perception import (  # noqa: E402
    PipelineConfig,
    SessionConfig,
    StageTimer,
    detect_clip,
    detector_min_scores,
    load_model,
)
from core.perception.detectors import CenterNetDetector  # noqa: E402
from core.perception.geometry import letterbox  # noqa: E402
from core.perception.models import DEFAULT_MODELS_DIR, LoadedModel  # noqa: E402
from core.perception.pipeline import TWO_TILES_PIXELS, Models, load_models  # noqa: E402
from core.perception.pose import decode_movenet_multipose  # noqa: E402
from core.perception.video import FrameSource  # noqa: E402

VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
STAGES = (
    "decode", "preprocess", "model:centernet", "model:movenet-lightning", "model:movenet-multipose", "postprocess",
)  # fmt: skip


def detector_config(detector: str, **changes: Any) -> PipelineConfig:
    """The default pipeline with ``detector`` and its thresholds (``detector_min_scores``), then ``changes``."""
    return replace(PipelineConfig(detector=detector, min_scores=detector_min_scores(detector)), **changes)


def stages_for(detectors: Sequence[str]) -> tuple[str, ...]:
    """The per-stage columns: one model column per detector, then the pose models."""
    if list(detectors) == ["centernet"]:
        return STAGES
    return ("decode", "preprocess", *(f"model:{d}" for d in detectors), *STAGES[3:])


QUIET = {"max_busy": 1.0, "timeout": 0.0}  # set by --quiet: wait for other processes to leave the cores


def _busy_fraction(interval: float = 0.5) -> float:
    """Share of all cores busy over ``interval`` seconds (Linux /proc/stat; 0.0 elsewhere)."""
    try:

        def sample() -> tuple[int, int]:
            fields = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
            return sum(fields), fields[3] + fields[4]  # total, idle + iowait

        total0, idle0 = sample()
        time.sleep(interval)
        total1, idle1 = sample()
    except (OSError, ValueError, IndexError):
        return 0.0
    return 1.0 - (idle1 - idle0) / max(1, total1 - total0)


def wait_for_quiet() -> float:
    """Wait (up to the timeout) until other processes use < ``max_busy`` of the CPU; return the last share."""
    deadline = time.monotonic() + QUIET["timeout"]
    busy = _busy_fraction() if QUIET["timeout"] > 0 else 0.0
    while busy > QUIET["max_busy"] and time.monotonic() < deadline:
        busy = _busy_fraction()
    return busy


def make_720p(source: Path, target: Path) -> Path:
    """``source`` scaled to 1280×720: H.264 with the ffmpeg command if there is one, else XVID via OpenCV."""
    if target.exists():
        return target
    if shutil.which("ffmpeg"):
        subprocess.run(
            ["ffmpeg", "-loglevel", "error", "-y", "-i", str(source), "-vf", "scale=1280:720", "-c:v", "libx264",
             "-preset", "medium", "-crf", "23", "-g", "50", "-pix_fmt", "yuv420p", str(target)],
            check=True,
        )  # fmt: skip
        return target
    capture = cv2.VideoCapture(str(source))
    writer = cv2.VideoWriter(str(target.with_suffix(".avi")), cv2.VideoWriter.fourcc(*"XVID"), 10.0, (1280, 720))
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        writer.write(cv2.resize(frame, (1280, 720)))
    writer.release()
    return target.with_suffix(".avi")


def run_stage(
    clip: Path, frames: int, models: Models, config: PipelineConfig, rois: Any
) -> tuple[float, float, StageTimer]:
    """(wall seconds, process CPU seconds, per-stage times) for the whole stage on ``frames`` frames."""
    timer = models.timer
    timer.reset()
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in detect_clip(clip, "bench", frames=range(frames), models=models, config=config, rois=rois):
        pass
    return time.perf_counter() - wall, time.process_time() - cpu, _copy(timer)


def _copy(timer: StageTimer) -> StageTimer:
    out = StageTimer(timer.clock)
    out.seconds, out.calls = dict(timer.seconds), dict(timer.calls)
    return out


def _inputs(models: Models, frame: np.ndarray) -> dict[str, tuple[LoadedModel, dict[str, np.ndarray]]]:
    """One realistic input per model: the frame letterboxed / resized to the model's input size."""
    rgb = np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    out: dict[str, tuple[LoadedModel, dict[str, np.ndarray]]] = {}
    for adapter in (models.detector, models.person_detector, models.pose, models.vehicle):
        if adapter is None:
            continue
        size = adapter.size if isinstance(adapter.size, tuple) else (adapter.size, adapter.size)
        canvas, _ = letterbox(rgb, size)
        model = adapter.model
        out[f"model:{model.name}"] = (model, {model.input_names[0]: adapter.preprocess.tensor(canvas)})
    return out


def run_limit(clip: Path, frames: int, models: Models, calls: dict[str, int]) -> tuple[float, float]:
    """Decode the same frames and make the same number of calls of each model, nothing else.

    Returns (wall seconds, process CPU seconds).
    """
    source = FrameSource(clip, frames=range(frames))
    with source:
        first = next(source.read())[1]
    inputs = _inputs(models, first)
    plan = {stage: calls.get(stage, 0) for stage in inputs}
    done = dict.fromkeys(plan, 0)
    source = FrameSource(clip, frames=range(frames))
    wall, cpu = time.perf_counter(), time.process_time()
    with source:
        for n, (_, _frame) in enumerate(source.read(), start=1):
            for stage, (model, feed) in inputs.items():
                due = round(plan[stage] * n / frames)  # spread the calls over the frames as the stage did
                while done[stage] < due:
                    model.session.run(None, feed)
                    done[stage] += 1
    return time.perf_counter() - wall, time.process_time() - cpu


def stage_table(
    clip: Path,
    frames: int,
    repeats: int,
    runs: Sequence[tuple[str, PipelineConfig, Any, bool]],
    stages: Sequence[str] = STAGES,
) -> None:
    """Per run: wall-clock and CPU figures. Runs marked ``cpu`` time stages in CPU seconds of the
    calling thread (they use one intra-op thread, so onnxruntime works in that thread)."""
    print(f"\n## Whole stage vs. the limit — {clip.name}, {frames} frames, best of {repeats}\n")
    header = " | ".join(s.removeprefix("model:") for s in stages)
    print(
        "| run | wall frames/s | wall ms/frame | CPU ms/frame | 2 workers × 1 thread, frames/s (from CPU) "
        f"| {header} (ms/frame; CPU for 1-thread runs) | pose runs/frame | limit ÷ stage, wall | limit ÷ stage, CPU |"
    )
    print("| --- |" + " ---: |" * (4 + len(stages) + 3))
    for label, config, rois, cpu_clock in runs:
        models = load_models(config, StageTimer(time.thread_time if cpu_clock else time.perf_counter))
        run_stage(clip, min(frames, 10), models, config, rois)  # warm-up
        # Alternate stage and limit runs so that load from other processes hits both alike; keep the best.
        stage_runs: list[tuple[float, float, StageTimer]] = []
        limits: list[tuple[float, float]] = []
        for _ in range(repeats):
            wait_for_quiet()
            stage_runs.append(run_stage(clip, frames, models, config, rois))
            wait_for_quiet()
            limits.append(run_limit(clip, frames, models, stage_runs[-1][2].calls))
        wall, _, timer = min(stage_runs, key=lambda run: run[0])
        cpu = min(run[1] for run in stage_runs)
        limit_wall, limit_cpu = min(w for w, _ in limits), min(c for _, c in limits)
        per_stage = " | ".join(f"{1000 * timer.seconds.get(s, 0.0) / frames:.1f}" for s in stages)
        pose_runs = sum(timer.calls.get(f"model:{m}", 0) for m in ("movenet-lightning", "movenet-multipose"))
        projected = f"{2 * frames / cpu:.1f}" if cpu_clock else "—"
        print(
            f"| {label} | {frames / wall:.1f} | {1000 * wall / frames:.1f} | {1000 * cpu / frames:.1f} | {projected} "
            f"| {per_stage} | {pose_runs / frames:.1f} | {limit_wall / wall:.3f} | {limit_cpu / cpu:.3f} |"
        )


def time_model(model_path: Path, feed: dict[str, np.ndarray], config: SessionConfig, calls: int = 30) -> float:
    import onnxruntime as ort

    session = ort.InferenceSession(str(model_path), config.session_options(), providers=["CPUExecutionProvider"])
    wait_for_quiet()
    for _ in range(5):
        session.run(None, feed)
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        session.run(None, feed)
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def calibration_frames(count: int = 16) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(VTEST))
    frames: list[np.ndarray] = []
    index = 0
    while len(frames) < count:
        ok, frame = capture.read()
        if not ok:
            break
        if index % 40 == 5:
            frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
        index += 1
    return frames


def quantize(model: LoadedModel, feeds: list[dict[str, np.ndarray]], target: Path) -> Path | str:
    """int8 static quantisation (QOperator, per-channel, Conv only); a string says why not."""
    try:
        from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
        from onnxruntime.quantization.shape_inference import quant_pre_process
    except ImportError as exc:
        return f"skipped ({exc})"

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.items = iter(feeds)

        def get_next(self) -> dict[str, np.ndarray] | None:
            return next(self.items, None)

    prepared = target.with_suffix(".pre.onnx")
    quant_pre_process(str(model.path), str(prepared), skip_symbolic_shape=True)
    quantize_static(
        str(prepared), str(target), Reader(), quant_format=QuantFormat.QOperator, per_channel=True,
        op_types_to_quantize=["Conv"], activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
    )  # fmt: skip
    return target


def agreement(model: LoadedModel, int8: Path, frames: list[np.ndarray]) -> str:
    """How many people CenterNet fp32 finds (score ≥ 0.3) that int8 also finds (IoU ≥ 0.5)."""
    import onnxruntime as ort

    from core.perception.geometry import box_iou

    quantised = LoadedModel(model.spec, ort.InferenceSession(str(int8), providers=["CPUExecutionProvider"]), int8)
    reference, candidate = CenterNetDetector(model, min_score=0.3), CenterNetDetector(quantised, min_score=0.3)
    found = matched = 0
    for frame in frames:
        ref, cand = reference.detect(frame), candidate.detect(frame)
        people, others = ref.boxes[ref.classes == 0], cand.boxes[cand.classes == 0]
        found += len(people)
        if len(people) and len(others):
            matched += int((box_iou(people, others).max(axis=1) >= 0.5).sum())
    return f"{matched}/{found}"


def tuning_table(repeats: int, detectors: Sequence[str] = ("centernet",)) -> None:
    print("\n## onnxruntime settings, each model alone (ms per call, median of 30, best of repeats)\n")
    frames = calibration_frames()
    models = load_models(PipelineConfig(detector=detectors[0], pose="movenet-lightning"))
    multipose = load_model("movenet-multipose")
    first_bgr = cv2.cvtColor(frames[0], cv2.COLOR_RGB2BGR)
    feeds = _inputs(models, first_bgr)
    for detector in detectors[1:]:
        feeds.update(_inputs(load_models(PipelineConfig(detector=detector, pose=None)), first_bgr))
    mp_feed = {multipose.input_names[0]: np.zeros((1, 256, 256, 3), np.int32)}
    rows: list[tuple[str, LoadedModel, dict[str, np.ndarray]]] = [
        (stage.removeprefix("model:"), model, feed) for stage, (model, feed) in feeds.items()
    ]
    rows.append(("movenet-multipose (256²)", multipose, mp_feed))
    settings = [
        ("1 thread, all", SessionConfig(intra_op_threads=1)),
        ("2 threads, basic", SessionConfig(intra_op_threads=2, graph_optimization="basic")),
        ("2 threads, extended", SessionConfig(intra_op_threads=2, graph_optimization="extended")),
        ("2 threads, all", SessionConfig(intra_op_threads=2)),
    ]
    print("| model | " + " | ".join(label for label, _ in settings) + " | int8 (2 threads) | batch of 2 |")
    print("| --- |" + " ---: |" * (len(settings) + 2))
    with tempfile.TemporaryDirectory() as scratch:
        for label, model, feed in rows:
            cells = [f"{min(time_model(model.path, feed, s) for _ in range(repeats)):.1f}" for _, s in settings]
            int8_cell = "—"
            if label == "movenet-lightning" or label == models.detector.model.name == "centernet":
                adapter = models.detector if label == "centernet" else models.pose
                assert adapter is not None
                calib = [
                    {model.input_names[0]: adapter.preprocess.tensor(letterbox(f, _size(adapter))[0])} for f in frames
                ]
                q = quantize(model, calib, Path(scratch) / f"{label}.int8.onnx")
                if isinstance(q, Path):
                    ms = min(time_model(q, feed, SessionConfig(intra_op_threads=2)) for _ in range(repeats))
                    int8_cell = f"{ms:.1f}"
                    if label == "centernet":
                        int8_cell += f" (people kept: {agreement(model, q, frames)})"
                else:
                    int8_cell = q
            batch = {k: np.concatenate([v, v]) for k, v in feed.items()}
            try:
                model.session.run(None, batch)
                batch_cell = "runs"
            except Exception as exc:  # onnxruntime's own exception types
                batch_cell = "fails: " + str(exc).split("Status Message:")[-1].strip()[:60].replace("|", "/")
            print(f"| {label} | " + " | ".join(cells) + f" | {int8_cell} | {batch_cell} |")


def footage_variants(detector: str) -> list[tuple[str, PipelineConfig]]:
    """The configurations of the footage check for one detector."""
    base = detector_config(detector, tiles=None)
    if detector == "centernet":
        variants = [
            ("CenterNet ≥ 0.3 + Lightning per box, ≥ 5 confident keypoints, whole frame", base),
            ("CenterNet ≥ 0.2 + Lightning, keypoint check", replace(base, min_scores={"person": 0.2})),
            ("CenterNet ≥ 0.3, no keypoint check", replace(base, min_person_keypoints=0)),
            ("CenterNet ≥ 0.4, no keypoint check", replace(base, min_person_keypoints=0, min_scores={"person": 0.4})),
            ("CenterNet ≥ 0.5, no keypoint check", replace(base, min_person_keypoints=0, min_scores={"person": 0.5})),
            ("CenterNet ≥ 0.3 + MultiPose on windows", replace(base, pose="movenet-multipose")),
        ]
    else:
        variants = [(f"{detector}, its thresholds + Lightning, keypoint check", base)]
        variants += [
            (f"{detector} ≥ {t} + Lightning, keypoint check", replace(base, min_scores={"person": t}))
            for t in (0.3, 0.35)
        ]
        variants += [
            (f"{detector} ≥ {t}, no keypoint check", replace(base, min_person_keypoints=0, min_scores={"person": t}))
            for t in (0.3, 0.4, 0.5)
        ]
    if detector != "centernet":
        variants.append((f"{detector}, its thresholds, whole frame at 416²", replace(base, detector_pixels=None)))
    for tiles, whole in (((2, 1), False), ((2, 1), True), ((3, 2), False), ((3, 2), True)):
        views = f"{'whole + ' if whole else ''}{tiles[0]}×{tiles[1]} tiles{'' if whole else ' only'} at 416²"
        variants.append(
            (
                f"{detector}, its thresholds, {views}",
                detector_config(detector, tiles=tiles, tile_whole=whole, detector_pixels=None),
            )
        )
    return variants


def footage_table(detectors: Sequence[str] = ("centernet",)) -> None:
    """Recall and false positives on the hand-annotated vtest.avi frames, for several configurations."""
    from tests.unit.perception.test_real_footage import VISIBLE, match

    print("\n## Real-footage check: vtest.avi, 6 frames, 34 pedestrians annotated by eye\n")
    print("| configuration | found | recall | false positives | ground from ankles | pose runs/frame |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    total = sum(len(v) for v in VISIBLE.values())
    variants = [("**default** (`PipelineConfig()`)", PipelineConfig())]
    variants += [variant for detector in detectors for variant in footage_variants(detector)]
    for label, config in variants:
        models = load_models(config)
        records = list(detect_clip(VTEST, "cam1", frames=sorted(VISIBLE), models=models, config=config))
        found = wrong = ankles = people_total = 0
        for record in records:
            people = [o for o in record["objects"] if o["class"] == "person"]
            hits, false_positives = match(people, VISIBLE[record["frame"]])
            found, wrong = found + hits, wrong + false_positives
            ankles += sum(p["ground_source"] == "ankles" for p in people)
            people_total += len(people)
        pose = sum(models.timer.calls.get(f"model:{m}", 0) for m in ("movenet-lightning", "movenet-multipose"))
        print(
            f"| {label} | {found}/{total} | {found / total:.2f} | {wrong} | {ankles}/{people_total} "
            f"| {pose / len(records):.1f} |"
        )
    # MultiPose alone on the whole frame (what it would see without detector boxes): 768×576 → 352×256.
    from core.perception.geometry import Affine, affine_for_cv2
    from core.perception.pose import MoveNetMultiPose

    multipose = MoveNetMultiPose(load_model("movenet-multipose"))
    found = wrong = ankles = people_total = 0
    capture = cv2.VideoCapture(str(VTEST))
    for index in range(max(VISIBLE) + 1):
        ok, frame = capture.read()
        if not ok or index not in VISIBLE:
            continue
        rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        to_input = Affine(scale=352 / 768, dx=0.0, dy=0.0)
        canvas = cv2.warpAffine(rgb, affine_for_cv2(to_input), (352, 256))
        raw = multipose.model.run({multipose.model.input_names[0]: canvas[None].astype(np.int32)})[0]
        boxes, scores, kps = decode_movenet_multipose(raw, to_input, 352, 256)
        people = [{"box": b.tolist(), "score": float(s)} for b, s in zip(boxes, scores, strict=True) if s >= 0.2]
        hits, false_positives = match(people, VISIBLE[index])
        found, wrong, people_total = found + hits, wrong + false_positives, people_total + len(people)
        ankles += int(sum((k[15, 2] >= 0.3) & (k[16, 2] >= 0.3) for k, s in zip(kps, scores, strict=True) if s >= 0.2))
    print(
        f"| MultiPose alone on the whole frame (352×256 input, person score ≥ 0.2) | {found}/{total} "
        f"| {found / total:.2f} | {wrong} | {ankles}/{people_total} | 1.0 |"
    )


def demo_variants() -> list[tuple[str, PipelineConfig]]:
    """The demo-scene comparison: the default (int8 NanoDet, 2 × 1 tiles at 416²), int8 on one view at the pixels
    of 2 and of 6 tiles and on 3 × 2 tiles, then each float detector on the whole frame, with tiles added, with
    tiles only."""
    out = []
    for detector in ("nanodet", "centernet"):
        base = detector_config(detector, session=SessionConfig(intra_op_threads=1), tiles=None)
        out.append((f"{detector}, whole frame", base))
        for tiles in ((2, 1), (3, 2)):
            grid = f"{tiles[0]}×{tiles[1]}"
            out.append((f"{detector}, whole + {grid} tiles", replace(base, tiles=tiles, tile_whole=True)))
            out.append((f"{detector}, {grid} tiles only", replace(base, tiles=tiles, tile_whole=False)))
    out.insert(5, ("nanodet, 4×3 tiles only", replace(out[4][1], tiles=(4, 3))))
    int8 = detector_config("nanodet-int8", session=SessionConfig(intra_op_threads=1))
    out[:0] = [
        ("nanodet-int8, 2×1 tiles only at 416² (the default)", int8),
        ("nanodet-int8, one view at 2 × 416² pixels", replace(int8, tiles=None, detector_pixels=TWO_TILES_PIXELS)),
        ("nanodet-int8, 3×2 tiles only at 416²", replace(int8, tiles=(3, 2))),
        ("nanodet-int8, one view at 6 × 416² pixels", replace(int8, tiles=None, detector_pixels=3 * TWO_TILES_PIXELS)),
    ]
    return out


def demo_scene_table(folder: Path, stride: int, only: Sequence[str] = ()) -> None:
    """Image-level recall on the rendered demo scene (docs/demo-scene.md) and CPU time per frame, 1 thread.

    ``folder`` holds ``cam1.avi`` … from ``python -m simulation.video``; the truth is simulated
    again (deterministic). Every ``stride``-th frame; CPU time of the whole process per frame and
    the detector model's time (calling thread) per frame.
    """
    from simulation.video.recall import camera_recall
    from simulation.video.scene import States, VideoSceneConfig, demo_rigs, simulate_scene

    cfg = VideoSceneConfig()
    population = simulate_scene(cfg)
    states, rigs = States.of(population), demo_rigs(cfg.fps)
    print(f"\n## Demo scene ({folder}), every frame with index divisible by {stride}, 1 thread\n")
    print(
        "| configuration | camera | frames | person recall | < 40 px | 40–80 px | ≥ 80 px | unmatched people "
        "| vehicle recall | unmatched vehicles | CPU ms/frame | detector ms/frame | detector runs/frame "
        "| pose runs/frame |"
    )
    print("| --- | --- |" + " ---: |" * 12)
    for label, config in demo_variants():
        if only and not any(word in label for word in only):
            continue
        models = load_models(config, StageTimer(time.thread_time))
        person_in, person_found = np.zeros(3, int), np.zeros(3, int)
        # frames, false people, vehicles in view, found, false, process CPU s, detector s, detector runs, pose runs
        sums = np.zeros(9)
        for rig in rigs:
            models.timer.reset()
            cpu = time.process_time()
            records = list(detect_clip(folder / f"{rig.name}.avi", rig.name, stride=stride, models=models,
                                       config=config))  # fmt: skip
            cpu = time.process_time() - cpu
            r = camera_recall(rig, population, states, records)
            n = len(records)
            det = models.timer.seconds.get(f"model:{config.detector}", 0.0)
            runs = models.timer.calls.get(f"model:{config.detector}", 0)
            pose = models.timer.calls.get("model:movenet-lightning", 0)
            bins = " | ".join(f"{f}/{i}" for f, i in zip(r.found["person"], r.in_view["person"], strict=True))
            print(f"| {label} | {rig.name} | {n} | {r.rate('person'):.3f} | {bins} | {r.false['person']} "
                  f"| {r.rate('vehicle'):.3f} | {r.false['vehicle']} | {1000 * cpu / n:.1f} | {1000 * det / n:.1f} "
                  f"| {runs / n:.1f} | {pose / n:.1f} |", flush=True)  # fmt: skip
            person_in += r.in_view["person"]
            person_found += r.found["person"]
            sums += [n, r.false["person"], sum(r.in_view["vehicle"]), sum(r.found["vehicle"]), r.false["vehicle"], cpu,
                     det, runs, pose]  # fmt: skip
        frames, false, v_in, v_found, v_false, cpu_s, det_s, det_runs, pose_runs = sums
        bins = " | ".join(f"{f}/{i}" for f, i in zip(person_found, person_in, strict=True))
        print(
            f"| **{label}** | all | {frames:.0f} | **{person_found.sum() / max(1, person_in.sum()):.3f}** | {bins} "
            f"| {false:.0f} | {v_found / max(1, v_in):.3f} | {v_false:.0f} | {1000 * cpu_s / frames:.1f} "
            f"| {1000 * det_s / frames:.1f} | {det_runs / frames:.1f} | {pose_runs / frames:.1f} |",
            flush=True,
        )


def _size(adapter: Any) -> tuple[int, int]:
    return adapter.size if isinstance(adapter.size, tuple) else (adapter.size, adapter.size)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clip", type=Path, help="default: vtest.avi scaled to 1280×720")
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-tuning", action="store_true")
    parser.add_argument("--skip-footage", action="store_true")
    parser.add_argument("--skip-stage", action="store_true")
    parser.add_argument("--only-footage", action="store_true", help="only the real-footage check")
    parser.add_argument(
        "--demo-scene", type=Path, metavar="DIR",
        help="only the tiling comparison on the rendered demo scene in DIR (python -m simulation.video --out DIR)",
    )  # fmt: skip
    parser.add_argument("--demo-stride", type=int, default=3, help="every n-th frame of the demo scene (default 3)")
    parser.add_argument("--demo-only", default="", metavar="WORD[,WORD…]", help="demo-scene runs whose label has one")
    parser.add_argument(
        "--detector", default=PipelineConfig().detector, metavar="NAME[,NAME…]",
        help="detector(s) from models/manifest.json; several are compared in the same run (default: the pipeline's)",
    )  # fmt: skip
    parser.add_argument(
        "--quiet", type=float, default=0.0, metavar="SECONDS",
        help="before each timed run, wait up to SECONDS for the CPU to be < 15%% busy (shared machines)",
    )  # fmt: skip
    args = parser.parse_args()
    QUIET.update(max_busy=0.15, timeout=args.quiet)
    detectors = [d.strip() for d in args.detector.split(",") if d.strip()]
    if not DEFAULT_MODELS_DIR.joinpath("manifest.json").exists():
        sys.exit("models/manifest.json is missing")
    if args.demo_scene is not None:
        demo_scene_table(args.demo_scene, args.demo_stride, [w for w in args.demo_only.split(",") if w])
        return
    if not args.skip_footage:
        footage_table(detectors)
    if args.only_footage:
        return
    clip = args.clip or make_720p(VTEST, Path(tempfile.gettempdir()) / "bench-vtest-720p.mp4")
    width = int(cv2.VideoCapture(str(clip)).get(cv2.CAP_PROP_FRAME_WIDTH))
    height = int(cv2.VideoCapture(str(clip)).get(cv2.CAP_PROP_FRAME_HEIGHT))
    # A crosswalk-like region: the paved band across the middle of the vtest scene (scaled to the clip).
    sx, sy = width / 768, height / 576
    crosswalk = [[[0, 185 * sy], [768 * sx, 130 * sy], [768 * sx, 330 * sy], [0, 330 * sy]]]
    default = PipelineConfig()
    one, spinning = SessionConfig(intra_op_threads=1), SessionConfig(allow_spinning=True)
    multipose = replace(default, session=one, pose="movenet-multipose")
    runs = [
        ("whole frame, 1 thread", replace(default, session=one), None, True),
        ("crosswalk ROI, 1 thread", replace(default, session=one), crosswalk, True),
        ("whole frame, MultiPose windows, 1 thread", multipose, None, True),
        ("whole frame, boxes only (no pose), 1 thread", replace(default, session=one, pose=None), None, True),
        ("whole frame, 2 threads (default: no spinning)", default, None, False),
        ("whole frame, 2 threads, spinning", replace(default, session=spinning), None, False),
        ("crosswalk ROI, 2 threads", default, crosswalk, False),
    ]
    if detectors != ["centernet"]:
        # Alternate the detectors within each kind of run, so load from other processes hits them alike.
        kinds: list[tuple[str, dict[str, Any], bool]] = [
            ("whole frame, boxes only (no pose), 1 thread", {"session": one, "pose": None}, True),
            ("whole frame, 1 thread", {"session": one}, True),
            ("whole frame, 2 threads (default: no spinning)", {}, False),
        ]
        runs = [
            (f"{detector}: {label}", detector_config(detector, **changes), None, cpu)
            for label, changes, cpu in kinds
            for detector in detectors
        ]
    if not args.skip_stage:
        stage_table(clip, args.frames, args.repeats, runs, stages_for(detectors))
    if not args.skip_tuning:
        tuning_table(args.repeats, detectors)


if __name__ == "__main__":
    main()
