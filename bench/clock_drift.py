"""A camera's clock drift, injected into a long harness scene, estimated and applied (docs/clock-offsets.md).

    .venv/bin/python bench/clock_drift.py --seed 21 --seconds 1830 --drift 2

The harness's cam2 frames are re-stamped as by a clock that loses ``--drift`` s per hour
(``core.fusion.stamps.restamp`` with drift ``-drift``: its last frame ``drift * seconds / 3600`` early), as the
stamps of a clip typed at the nominal rate of a camera whose real rate is off. The estimate (the study page's:
projection, :func:`core.fusion.clock_offsets.estimate_offsets`, default settings, so 10-minute drift windows and at
least three of them) is made; then applied as the study page's "Apply" does it — before issue 20's drift work the start
only, now the start and the drift — and cam2's stamps are compared with its frames' true times (the scene's rig:
``start_s + frame / fps``). Printed: the error of the stamps (first frame, last frame, the largest) in each
case, and the estimate made again on the applied stamps. The harness's scene is its plain one (the default rates):
the drift fit needs 30 minutes, and a congested half hour takes long on a laptop.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.fusion.clock_offsets import CameraOffset, camera_points, estimate_offsets
from core.fusion.detections import DetectionTable, concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.fusion.projection import PlanDetections, project_detections
from core.fusion.stamps import restamp, stamped_clock


def _errors(table: DetectionTable, camera: str, true_start: float, fps: float) -> tuple[float, float, float]:
    """cam's stamps minus the true times of its frames: first frame, last frame, the largest (ms)."""
    rows = table.frame_camera == table.cameras.index(camera)
    error = table.frame_t[rows] - (true_start + table.frame_number[rows] / fps)
    return 1000 * float(error[0]), 1000 * float(error[-1]), 1000 * float(np.abs(error).max())


def _estimate(table: DetectionTable, plan: PlanDetections, camera: str) -> CameraOffset:
    return estimate_offsets(camera_points(table, plan), reference="cam1").cameras[camera]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=21)
    parser.add_argument("--seconds", type=float, default=1830.0)
    parser.add_argument("--drift", type=float, default=2.0, help="s/h the camera's clock is off (default 2)")
    parser.add_argument("--camera", default="cam2")
    args = parser.parse_args()
    from simulation import generate_scene
    from simulation.generate import SceneConfig

    started = time.perf_counter()
    scene = generate_scene(SceneConfig(seed=args.seed, duration_s=args.seconds))
    rig = next(r for r in scene.rigs if r.name == args.camera)
    fps = float(rig.fps)
    tables = {r.name: table_from_records(scene.records(r.name), camera=r.name) for r in scene.rigs}
    typed, _ = stamped_clock(tables[args.camera], 0, fps)
    tables[args.camera] = restamp(tables[args.camera], typed, fps, -args.drift)  # the drifting clock's stamps
    table = concat_tables(list(tables.values()))
    plan = project_detections(table, mappings_from_site(scene.site))
    took = time.perf_counter() - started
    print(f"scene: seed {args.seed}, {args.seconds:.0f} s, {len(table)} detections ({took:.0f} s)")
    print(f"{args.camera}: true start {rig.start_s:.3f} s, stamped from {typed:.3f} s, clock {-args.drift:+.2f} s/h")

    def report(label: str, t: DetectionTable) -> None:
        first, last, worst = _errors(t, args.camera, rig.start_s, fps)
        print(f"| {label} | {first:+.0f} ms | {last:+.0f} ms | {worst:.0f} ms |")

    started = time.perf_counter()
    found = _estimate(table, plan, args.camera)
    seconds = time.perf_counter() - started
    print(
        f"estimate: shift {1000 * (found.shift_s or 0):+.0f} ms at the first frame, drift {found.drift_s_per_h:+.3f}"
        f" s/h, confidence {found.confidence:.2f}, {found.windows.shape[0]} windows ({seconds:.0f} s)"
    )
    print("| stamps | first frame | last frame | largest error |\n|---|---|---|---|")
    report("as stamped (drifting)", table)
    if found.shift_s is None:
        print(f"no estimate: {found.reason}")
        return
    start_only = restamp(tables[args.camera], typed + found.shift_s, fps, -args.drift)
    report("start applied (before: drift reported only)", concat_tables([start_only]))
    both = restamp(tables[args.camera], typed + found.shift_s, fps, -args.drift + found.drift_s_per_h)
    report("start and drift applied (now)", concat_tables([both]))
    applied = concat_tables([both if name == args.camera else t for name, t in tables.items()])  # plan's order
    again = _estimate(applied, plan, args.camera)
    print(
        f"estimated again on the applied stamps: shift {1000 * (again.shift_s or 0):+.0f} ms, drift "
        f"{again.drift_s_per_h:+.3f} s/h, confidence {again.confidence:.2f}"
    )


if __name__ == "__main__":
    main()
