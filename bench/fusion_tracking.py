"""Benchmark: fusion + tracking for one hour of three cameras at 15 fps, on one core.

    .venv/bin/python bench/fusion_tracking.py            # the figure in docs/accuracy.md ("Speed")
    .venv/bin/python bench/fusion_tracking.py --quick    # 2 generated minutes, tiled to 10 minutes
    .venv/bin/python bench/fusion_tracking.py --baseline DIR   # also time DIR/core (an older version)

``--baseline DIR`` imports ``DIR/core`` (e.g. ``git archive COMMIT core | tar -x -C DIR``; before the
restructuring of issue 13 the same packages were in ``DIR/worker``, which is used when there is no ``core``) under
another name and runs its pipeline on the same chunks, interleaved chunk by chunk with the current
one, so that both figures come from one run on one (shared, noisy) machine.

The scene generator (simulation) makes ``--minutes`` of the congested scenario (about 30 road
users in the 40 m x 40 m study area at any time, more further up the approaches in view of the
cameras). Generating a full hour takes longer than processing it, so those minutes are *reused*:
the detections are tiled end to end (times and frame numbers shifted) up to ``--hours``. The
timed part is exactly what a worker does for a recording: cut into 5-minute chunks with 10 s
overlap, project, fuse, track, smooth and refit each chunk, and stitch the chunks. Only
generation is untimed. BLAS/OpenMP threads are pinned to one, so the figure is for one core.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from types import ModuleType  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.fusion.detections import DetectionTable, concat_tables, table_from_arrays, table_from_records  # noqa: E402
from core.fusion.mapping import mappings_from_site  # noqa: E402
from core.geometry import points_in_polygon  # noqa: E402
from core.tracking.pipeline import PipelineConfig, run, select_time  # noqa: E402
from core.tracking.stitch import chunk_bounds, stitch_chunks  # noqa: E402
from simulation.generate import congested, generate_scene  # noqa: E402


def tile(table: DetectionTable, copies: int, period_s: float) -> DetectionTable:
    """``copies`` copies of ``table`` end to end, each shifted by ``period_s`` seconds."""
    fps = 15.0
    frames_per = round(period_s * fps)
    parts = []
    for k in range(copies):
        dt, df = k * period_s, k * frames_per
        parts.append(
            table_from_arrays(
                cameras=table.cameras,
                sources=table.sources,
                frame_camera=table.frame_camera,
                frame_number=table.frame_number + df,
                frame_t=table.frame_t + dt,
                frame_line=table.frame_line,
                camera=table.camera,
                frame=table.frame + df,
                t=table.t + dt,
                cls=table.cls,
                score=table.score,
                box=table.box,
                ground_px=table.ground_px,
                from_ankles=table.from_ankles,
            )
        )
    return concat_tables(parts)


def load_baseline(root: str) -> tuple[ModuleType, ModuleType, ModuleType]:
    """``(pipeline, stitch, mapping)`` modules of the ``core`` package under ``root`` (``worker`` in versions
    before issue 13), imported as ``baseline_worker`` (its imports inside the package are relative, so they
    stay in it)."""
    pkg = Path(root) / "core"
    if not pkg.is_dir():
        pkg = Path(root) / "worker"
        # That layout imported the camera geometry absolutely as calibration.geometry, which is core.geometry now
        # (moved without a change, issue 13): let its imports find it there.
        import core.geometry

        sys.modules.setdefault("calibration.geometry", core.geometry)
    spec = importlib.util.spec_from_file_location(
        "baseline_worker", pkg / "__init__.py", submodule_search_locations=[str(pkg)]
    )
    if spec is None or spec.loader is None:
        raise SystemExit(f"no core (or worker) package in {root}")
    module = importlib.util.module_from_spec(spec)
    sys.modules["baseline_worker"] = module
    spec.loader.exec_module(module)
    return tuple(
        importlib.import_module(f"baseline_worker.{m}")  # type: ignore[return-value]
        for m in ("tracking.pipeline", "tracking.stitch", "fusion.mapping")
    )


def time_chunks(runs: dict[str, Any], table: DetectionTable, bounds: list[tuple[float, float]]) -> dict[str, Any]:
    """Per pipeline (name -> (run, select_time, stitch_chunks, config, mappings)): CPU s per stage,
    the CPU and wall totals and the stitched output; chunks interleaved across pipelines."""
    out: dict[str, Any] = {k: {"stages": {}, "cpu": 0.0, "wall": 0.0, "parts": [], "cams": []} for k in runs}
    for c_start, c_end in bounds:
        for name, (run_fn, select, _, cfg, maps) in runs.items():
            o = out[name]
            w0, c0 = time.perf_counter(), time.process_time()
            res = run_fn(select(table, c_start, c_end), maps, cfg)
            o["cpu"] += time.process_time() - c0
            o["wall"] += time.perf_counter() - w0
            o["parts"].append(res.trajectories)
            o["cams"].append(res.cameras)
            for k, v in res.timings.items():
                o["stages"][k] = o["stages"].get(k, 0.0) + v
    for name, (_, _, stitch, cfg, _) in runs.items():
        o = out[name]
        w0, c0 = time.perf_counter(), time.process_time()
        o["df"], _ = stitch(o["parts"], bounds, cfg.stitch, o["cams"])
        o["stages"]["stitching"] = time.process_time() - c0
        o["cpu"] += o["stages"]["stitching"]
        o["wall"] += time.perf_counter() - w0
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0, help="minutes generated (then tiled)")
    ap.add_argument("--hours", type=float, default=1.0, help="length of the recording processed")
    ap.add_argument("--chunk-s", type=float, default=300.0)
    ap.add_argument("--overlap-s", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="2 minutes tiled to 10 (a smoke run)")
    ap.add_argument("--baseline", default=None, help="folder holding an older core package to time as well")
    args = ap.parse_args()
    if args.quick:
        args.minutes, args.hours = 2.0, 10.0 / 60.0

    period = args.minutes * 60.0
    t0 = time.perf_counter()
    scene = generate_scene(congested(seed=args.seed, duration_s=period, keep_keypoints=False))
    gen_s = time.perf_counter() - t0
    truth = scene.truth
    inside = points_in_polygon(scene.layout.study_area, truth[["x", "y"]].to_numpy())
    present = truth[inside].groupby("frame").size().mean()
    copies = max(1, int(np.ceil(args.hours * 3600.0 / period)))
    table = tile(scene.detections, copies, period)
    table = select_time(table, 0.0, args.hours * 3600.0)
    mappings = mappings_from_site(scene.site)
    print(
        f"generated {args.minutes:g} min in {gen_s:.0f} s (untimed); {present:.1f} road users in the study area "
        f"on average; tiled x{copies} to {args.hours:g} h"
    )
    print(
        f"input: {len(table.cameras)} cameras, {table.n_frames} camera frames, {len(table)} detections "
        f"({len(table) / table.n_frames:.1f} per camera frame)"
    )

    # Detections-file dicts -> columnar table, measured on 20 s of records with all key points.
    small = generate_scene(congested(seed=args.seed, duration_s=20.0))
    records = [list(small.records(r.name)) for r in small.rigs]
    n_obj = sum(len(rec["objects"]) for recs in records for rec in recs)
    c0 = time.process_time()
    concat_tables(
        [table_from_records(recs, source=f"{r.name}.jsonl") for recs, r in zip(records, small.rigs, strict=True)]
    )
    parse_s = time.process_time() - c0
    print(f"parsing dicts: {n_obj / parse_s:,.0f} objects/s ({1e6 * parse_s / n_obj:.1f} us each; not in the figure)")

    bounds = chunk_bounds(float(table.frame_t.min()), float(table.frame_t.max()) + 1e-6, args.chunk_s, args.overlap_s)
    runs: dict[str, Any] = {"current": (run, select_time, stitch_chunks, PipelineConfig(), mappings)}
    if args.baseline:
        b_pipe, b_stitch, b_map = load_baseline(args.baseline)
        runs = {
            "baseline": (
                b_pipe.run,
                b_pipe.select_time,
                b_stitch.stitch_chunks,
                b_pipe.PipelineConfig(),
                b_map.mappings_from_site(scene.site),
            ),
            **runs,
        }
    results = time_chunks(runs, table, bounds)
    hours = args.hours
    for name, o in results.items():
        df = o["df"]
        print(
            f"{name}: fusion + tracking of {hours:g} h in {len(bounds)} chunks: {o['cpu']:.1f} s CPU, "
            f"{o['wall']:.1f} s wall ({o['cpu'] / hours:.1f} CPU s per hour of recording; target < 60)"
        )
        print("  per stage (CPU s): " + ", ".join(f"{k} {v:.1f}" for k, v in o["stages"].items()))
        print(f"  output: {df['track_id'].nunique()} tracks, {len(df)} trajectory rows")


if __name__ == "__main__":
    main()
