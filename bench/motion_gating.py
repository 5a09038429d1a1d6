"""Motion gating on real decoding and the shipped models: what it saves, and the recall it keeps.

For vtest.avi (PETS 2009 S2L1 View 001) and each clip of the rendered demo scene, the production
perception stage (``FramePipeline.process`` on every decoded frame, with the frame's time, exactly as
``detect_clip`` runs it; the demo cameras with their ROIs and offsets) runs once ungated and once per
gating method, alternating, in one process with one onnxruntime thread, on the same loaded models.
Reported per clip and configuration: CPU ms per frame (``time.process_time``: on a shared, busy
machine the CPU a run used, not the wall time others stole), camera-frames per CPU-second, the share
of detector views (tiles) skipped, the gate's own cost, and the recall kept:

* demo clips: image-level recall per camera and group (:func:`simulation.video.recall.camera_recall`);
* vtest.avi: with ``--pets``, the PETS scoring of ``bench/pets_s2l1.py`` (``manage.py analyze`` on the
  detections, MOTA / precision / recall on the ground, and the detections projected alone).

With ``--keep DIR`` the detections files are written under ``DIR/<config>/`` (the demo clips with the
scene's other files beside them), so ``python -m simulation.video --out DIR/<config> --reuse`` tracks each
(``--tracking`` runs that and prints its tracking report's lines).

    .venv/bin/python bench/motion_gating.py --demo /tmp/demo2 [--methods diff,mog2] [--frames N] \
        [--pets] [--keep DIR] [--tracking] [--refresh 1.0] [--hold 1.0] [--repeats 1] [--tiles 2x1]
        [--quiet DIR] [--night DIR] [--vtest '']
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from core.perception import (  # noqa: E402
    FramePipeline,
    FrameSource,
    PipelineConfig,
    SessionConfig,
    load_models,
    write_detections,
)
from core.perception.pipeline import Models  # noqa: E402

VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")


#: A quiet hour's stand-in: the demo intersection with a tenth of its traffic, 48 s (what most of a 72-hour study
#: looks like at night and off-peak). Rendered by ``--quiet DIR`` when DIR has no clips yet (about 3 minutes).
QUIET = {"duration_s": 48.0, "vehicle_rate_per_lane": 0.005, "pedestrian_rate": 0.03}
#: A night's stand-in: three road users in 48 s (``--night DIR``, rendered there when empty).
NIGHT = {"duration_s": 48.0, "vehicle_rate_per_lane": 0.002, "pedestrian_rate": 0.005}


@dataclass
class Clip:
    """One camera's clip: its ROIs (None: the whole frame), its offset on the study clock, the rendered scene it
    comes from (for the recall; ``None`` for real footage) and its camera's name there."""

    name: str
    path: Path
    rois: list[Any] | None = None
    t_offset: float = 0.0
    scene: Any = None
    camera: str = ""


@dataclass
class Run:
    """One configuration on one clip."""

    config: str
    frames: int = 0
    cpu_s: float = 0.0
    wall_s: float = 0.0
    views_total: int = 0
    views_run: int = 0
    gate: dict[str, int] = field(default_factory=dict)
    stages: dict[str, float] = field(default_factory=dict)
    calls: dict[str, float] = field(default_factory=dict)
    records: list[dict[str, Any]] = field(default_factory=list)

    @property
    def cpu_ms(self) -> float:
        return 1000 * self.cpu_s / max(self.frames, 1)

    @property
    def skipped(self) -> float:
        return 1 - self.views_run / self.views_total if self.views_total else 0.0


def configs(methods: list[str], refresh: float, hold: float, tiles: str) -> dict[str, PipelineConfig]:
    """``off`` plus one gated configuration per method, single-threaded, the shipped models."""
    from core.perception import parse_tiles

    base = PipelineConfig(models_dir=REPO / "models", session=SessionConfig(intra_op_threads=1),
                          tiles=parse_tiles(tiles))  # fmt: skip
    out = {"off": base}
    for method in methods:
        out[method] = replace(
            base, motion_gate=True, motion_method=method, motion_refresh_s=refresh, motion_hold_s=hold
        )
    return out


def detect(clip: Clip, name: str, config: PipelineConfig, models: Models, frames: int | None) -> Run:
    """The stage over the clip's first ``frames`` frames (all: ``None``), as ``detect_clip`` runs it."""
    models.timer.reset()
    if frames:
        with FrameSource(clip.path) as whole:
            frames = min(frames, len(whole.indices))
    source = FrameSource(clip.path, frames=range(frames) if frames else None)
    pipeline = FramePipeline(config, source.width, source.height, clip.rois, models=models)
    run = Run(name)
    wall, cpu = time.perf_counter(), time.process_time()
    with source:
        for index, frame in source.read(pipeline.timer):
            objects = pipeline.process(frame, index / source.fps)
            t = round(clip.t_offset + index / source.fps, 6)
            run.records.append({"camera": clip.name, "frame": index, "t": t, "objects": objects})
    run.cpu_s, run.wall_s = time.process_time() - cpu, time.perf_counter() - wall
    run.frames = len(run.records)
    gate = pipeline.gate
    run.views_total = gate.stats.views_total if gate else run.frames * len(pipeline.views)
    run.views_run = gate.stats.views_run if gate else run.views_total
    if gate:
        stats = gate.stats
        run.gate = {"motion": stats.by_motion, "hold": stats.by_hold, "refresh": stats.by_refresh}
    run.stages = {k: 1000 * v / max(run.frames, 1) for k, v in pipeline.timer.seconds.items()}
    run.calls = {k: v / max(run.frames, 1) for k, v in pipeline.timer.calls.items() if k.startswith("model:")}
    return run


def scene_clips(folder: Path, work: Path, prefix: str, changes: dict[str, Any]) -> list[Clip]:
    """A rendered scene's clips (copied into ``work``, the scene re-simulated there for its truth; rendered into
    ``folder`` first when it has no clips). ``changes``: the scene's :class:`VideoSceneConfig` fields."""
    from simulation.video.scene import VideoSceneConfig, render_scene

    config = VideoSceneConfig(**changes)
    if not any(folder.glob("*.avi")):
        render_scene(folder, config)
    work.mkdir(parents=True, exist_ok=True)
    for item in folder.iterdir():
        if item.suffix in (".avi", ".png"):
            shutil.copy2(item, work / item.name)
    scene = render_scene(work, config, reuse_clips=True)  # keeps the clips; rewrites site, truth, clips.json
    offsets = json.loads((work / "clips.json").read_text())
    rois = {c["name"]: c["roi"] for c in scene.site["cameras"]}
    return [
        Clip(f"{prefix}{r.name}", work / f"{r.name}.avi", [rois[r.name]], offsets[r.name]["start_offset_s"], scene,
             r.name)
        for r in scene.rigs
    ]  # fmt: skip


def scene_recall(clip: Clip, records: list[dict[str, Any]]) -> dict[str, float]:
    """Image-level recall of a rendered clip's detections (:mod:`simulation.video.recall`)."""
    from simulation.video.recall import camera_recall
    from simulation.video.scene import States

    scene = clip.scene
    rig = next(r for r in scene.rigs if r.name == clip.camera)
    result = camera_recall(rig, scene.population, States.of(scene.population), records)
    return {
        "person": result.rate("person"),
        "vehicle": result.rate("vehicle"),
        "person_found": sum(result.found["person"]),
        "person_in_view": sum(result.in_view["person"]),
        "vehicle_found": sum(result.found["vehicle"]),
        "vehicle_in_view": sum(result.in_view["vehicle"]),
        "false_person": result.false["person"],
        "false_vehicle": result.false["vehicle"],
    }


def pets_scores(records: list[dict[str, Any]], work: Path, name: str) -> dict[str, Any]:
    """bench/pets_s2l1.py's scoring of these vtest.avi detections."""
    import pets_s2l1

    path = work / f"pets-{name}.jsonl"
    write_detections(path, [{**r, "camera": pets_s2l1.CAMERA} for r in records])
    result = pets_s2l1.run(argparse.Namespace(detections=path, video=VTEST, gate=1.0, keep=None))
    s, alone = result["scores"], result["detections_projected_alone"]["ground"]
    return {
        "mota": s["mota"], "idf1": s["idf1"], "precision": s["precision"], "recall": s["recall"],
        "id_switches": s["id_switches"], "alone_precision": alone["precision"], "alone_recall": alone["recall"],
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--demo", type=Path, default=REPO / "var" / "demo-scene", help="a rendered demo scene folder")
    ap.add_argument("--quiet", type=Path, help="a quiet scene's folder (QUIET; rendered there when empty)")
    ap.add_argument("--night", type=Path, help="a night scene's folder (NIGHT; rendered there when empty)")
    ap.add_argument("--vtest", type=Path, default=VTEST, help="give '' to leave it out")
    ap.add_argument("--methods", default="diff,mog2")
    ap.add_argument("--tiles", default="2x1", help="COLUMNSxROWS as PERCEPTION_TILES (default: the pipeline's)")
    ap.add_argument("--frames", type=int, default=0, help="first N frames of each clip (0: all)")
    ap.add_argument("--repeats", type=int, default=1, help="rounds over the configurations; each keeps its best")
    ap.add_argument("--refresh", type=float, default=1.0)
    ap.add_argument("--hold", type=float, default=1.0)
    ap.add_argument("--pets", action="store_true", help="score the vtest.avi detections as bench/pets_s2l1.py does")
    ap.add_argument("--keep", type=Path, help="write the detections under KEEP/<config>/")
    ap.add_argument("--tracking", action="store_true", help="with --keep: run simulation.video --reuse on each")
    ap.add_argument("--json", type=Path, help="write every figure here")
    args = ap.parse_args()
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    cfgs = configs(methods, args.refresh, args.hold, args.tiles)
    models = load_models(cfgs["off"])
    work = Path(tempfile.mkdtemp(prefix="motion-gating-"))
    clips = [Clip("vtest", args.vtest)] if str(args.vtest) not in ("", ".") else []
    if args.demo.exists():
        clips += scene_clips(args.demo, work / "demo", "", {})
    for folder, prefix, changes in ((args.quiet, "quiet-", QUIET), (args.night, "night-", NIGHT)):
        if folder:
            clips += scene_clips(folder, work / prefix.rstrip("-"), prefix, changes)
    results = {clip.name: measure(clip, cfgs, models, args, work) for clip in clips}
    print(report(results))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=float))
    if args.keep and args.tracking and args.demo.exists():
        for name in cfgs:
            out = subprocess.run([sys.executable, "-m", "simulation.video", "--out", str(args.keep / name), "--reuse"],
                                 cwd=REPO, capture_output=True, text=True, check=True).stdout  # fmt: skip
            print(f"\n### simulation.video --reuse, {name}\n\n{out}")
    shutil.rmtree(work, ignore_errors=True)


def best_runs(
    clip: Clip, cfgs: dict[str, PipelineConfig], models: Models, frames: int | None, repeats: int
) -> dict[str, Run]:
    """Each configuration ``repeats`` times, alternating; each keeps its run with the least CPU time."""
    runs: dict[str, Run] = {}
    for _ in range(max(repeats, 1)):
        for name, cfg in cfgs.items():
            run = detect(clip, name, cfg, models, frames)
            if name not in runs or run.cpu_s < runs[name].cpu_s:
                runs[name] = run
    return runs


def measure(
    clip: Clip, cfgs: dict[str, PipelineConfig], models: Models, args: argparse.Namespace, work: Path
) -> dict[str, Any]:
    """Every configuration on one clip, one after the other: the figures, and the detections kept if asked."""
    runs = best_runs(clip, cfgs, models, args.frames or None, args.repeats)
    entry: dict[str, Any] = {}
    for name, run in runs.items():
        row: dict[str, Any] = {
            "frames": run.frames, "cpu_ms_per_frame": run.cpu_ms, "frames_per_cpu_s": 1000 / run.cpu_ms,
            "wall_s": run.wall_s, "views_skipped": run.skipped, "stages_ms": run.stages,
            "speed_up": runs["off"].cpu_s / run.cpu_s, "gate": run.gate, "model_calls_per_frame": run.calls,
        }  # fmt: skip
        if clip.scene is not None:
            row["recall"] = scene_recall(clip, run.records)
        elif args.pets:
            row["pets"] = pets_scores(run.records, work, name)
        if args.keep and not clip.name.startswith(("quiet-", "night-")):
            target = args.keep / name
            target.mkdir(parents=True, exist_ok=True)
            if clip.scene is not None:
                for item in clip.path.parent.iterdir():
                    if item.is_file() and item.suffix in (".avi", ".png", ".json", ".csv"):
                        shutil.copy2(item, target / item.name)
            write_detections(target / f"{clip.name}.jsonl", run.records)
        entry[name] = row
        brief = {k: v for k, v in row.items() if k != "stages_ms"}
        print(f"{clip.name} {name}: {json.dumps(brief, default=float)}", file=sys.stderr, flush=True)
    return entry


def report(results: dict[str, dict[str, Any]]) -> str:
    lines = [
        "| clip | gate | frames | CPU ms/frame | camera-frames per CPU-s | × ungated | views skipped | gate ms/frame "
        "| recall person / vehicle (demo) or PETS MOTA / P / R, alone P / R (vtest) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for clip, entry in results.items():
        for name, row in entry.items():
            if "recall" in row:
                r = row["recall"]
                kept = (f"{r['person']:.3f} ({r['person_found']}/{r['person_in_view']}) / {r['vehicle']:.3f} "
                        f"({r['vehicle_found']}/{r['vehicle_in_view']}); unmatched {r['false_person']} / "
                        f"{r['false_vehicle']}")  # fmt: skip
            elif "pets" in row:
                p = row["pets"]
                kept = (f"{p['mota']:.3f} / {p['precision']:.3f} / {p['recall']:.3f}, {p['alone_precision']:.3f} / "
                        f"{p['alone_recall']:.3f}; {p['id_switches']} id switches")  # fmt: skip
            else:
                kept = ""
            lines.append(
                f"| {clip} | {name} | {row['frames']} | {row['cpu_ms_per_frame']:.1f} | {row['frames_per_cpu_s']:.2f} "
                f"| {row['speed_up']:.2f} | {row['views_skipped']:.3f} "
                f"| {row['stages_ms'].get('motion_gate', 0.0):.2f} | {kept} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
