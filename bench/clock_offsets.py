"""Clock offsets from the data: offsets injected into the demo's and the harness's detections, recovered.

    .venv/bin/python -m simulation.video --out var/demo-scene               # the demo's detections (~5 min)
    .venv/bin/python bench/clock_offsets.py --demo var/demo-scene            # the demo, as shipped and injected
    .venv/bin/python bench/clock_offsets.py --seeds 21 7 --seconds 60        # harness seeds (docs/accuracy.md)
    .venv/bin/python bench/clock_offsets.py --demo var/demo-scene --seeds 21 7 --figure docs/img/clock-offsets.png

For each scene, every non-reference camera in turn is stamped ``Δ`` seconds late (its detections' times moved,
as a typed offset wrong by ``Δ`` would; Δ in ±0.1, ±0.5, ±1, ±2 s) and the estimate (the same path as
``manage.py offsets``: projection, :func:`core.fusion.clock_offsets.estimate_offsets`) is compared with the
camera's true start (the scene's rig: the demo's cam2 is stamped 0.39 s but starts at 0.37 s). Printed: a
Markdown table per scene (the error of the recovered start offset in ms, the confidence, whether the study page
would warn), and the as-shipped line (no injection: the page must not warn). ``--figure``: the residual curves
of the demo's cameras with cam2 stamped 0.5 s late.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calibration.nominal import with_nominal_lens
from core.fusion.clock_offsets import (
    OffsetsEstimate,
    camera_points,
    disagrees,
    estimate_offsets,
    shift_table,
)
from core.fusion.detections import DetectionTable, concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.fusion.projection import PlanDetections, project_detections

INJECTED = (0.1, -0.1, 0.5, -0.5, 1.0, -1.0, 2.0, -2.0)


def _estimate(table: DetectionTable, plan: PlanDetections, shifts: dict[str, float]) -> OffsetsEstimate:
    """The estimate with the cameras' times moved by ``shifts`` (the plan positions do not depend on time)."""
    return estimate_offsets(camera_points(shift_table(table, shifts), plan), reference="cam1")


def _scene_rows(
    name: str, table: DetectionTable, plan: PlanDetections, typed: dict[str, float], true: dict[str, float]
) -> list[dict[str, Any]]:
    rows = []
    cameras = [c for c in table.cameras if c != "cam1"]
    for camera in cameras:
        for injected in (0.0, *INJECTED):
            started = time.perf_counter()
            found = _estimate(table, plan, {camera: injected}).cameras[camera]
            seconds = time.perf_counter() - started
            start = None if found.shift_s is None else typed[camera] + injected + found.shift_s
            rows.append(
                {
                    "scene": name,
                    "camera": camera,
                    "injected_s": injected,
                    "error_ms": None if start is None else 1000.0 * (start - true[camera]),
                    "confidence": found.confidence,
                    "pairs": found.pairs,
                    "warns": disagrees(found.shift_s, found.confidence, found.frame_interval_s),
                    "frame_ms": 1000.0 * found.frame_interval_s,
                    "seconds": seconds,
                    "reason": found.reason,
                }
            )
    return rows


def demo_scene(folder: Path) -> tuple[DetectionTable, PlanDetections, dict[str, float], dict[str, float]]:
    """The demo's detections (``python -m simulation.video --out DIR``), plan points, typed and true starts."""
    from simulation.video.scene import demo_rigs

    site = json.loads((folder / "site.json").read_text())
    clips = json.loads((folder / "clips.json").read_text())
    tables = [
        table_from_records(map(json.loads, (folder / f"{c}.jsonl").read_text().splitlines()), camera=c)
        for c in sorted(clips)
    ]
    table = concat_tables(tables)
    mappings = mappings_from_site({"cameras": [with_nominal_lens(c) for c in site["cameras"]]})
    typed = {c: float(v["start_offset_s"]) for c, v in clips.items()}
    true = {r.name: r.start_s for r in demo_rigs()}
    return table, project_detections(table, mappings), typed, true


Prepared = tuple[DetectionTable, PlanDetections, dict[str, float], dict[str, float]]


def harness_scene(seed: int, seconds: float) -> Prepared:
    """A harness scene (docs/accuracy.md), its plan points, the starts its detections are stamped with and the
    true ones."""
    from simulation import congested, generate_scene

    scene = generate_scene(congested(seed=seed, duration_s=seconds))
    table = concat_tables([table_from_records(scene.records(r.name), camera=r.name) for r in scene.rigs])
    mappings = mappings_from_site(scene.site)
    typed = {r.name: r.start_s + r.clock_error_s for r in scene.rigs}
    true = {r.name: r.start_s for r in scene.rigs}
    return table, project_detections(table, mappings), typed, true


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| scene | camera | injected | recovered start − true | confidence | points | warns |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        error = "no estimate" if r["error_ms"] is None else f"{r['error_ms']:+.0f} ms"
        lines.append(
            f"| {r['scene']} | {r['camera']} | {r['injected_s']:+.1f} s | {error} | {r['confidence']:.2f} | "
            f"{r['pairs']} | {'yes' if r['warns'] else 'no'} |"
        )
    return "\n".join(lines)


def summary(rows: list[dict[str, Any]]) -> str:
    out = []
    for scene in dict.fromkeys(r["scene"] for r in rows):
        own = [r for r in rows if r["scene"] == scene]
        injected = [r for r in own if r["injected_s"] != 0.0]
        errors = np.array([abs(r["error_ms"]) for r in injected if r["error_ms"] is not None])
        frame = own[0]["frame_ms"]
        shipped = [r for r in own if r["injected_s"] == 0.0]
        out.append(
            f"{scene}: {len(errors)}/{len(injected)} injected offsets recovered, "
            f"|error| median {np.median(errors):.0f} ms, max {errors.max():.0f} ms "
            f"(one frame {frame:.0f} ms; within a frame: "
            f"{int(np.sum(errors <= frame))}, within 20 ms: {int(np.sum(errors <= 20))}); warned for "
            f"{sum(r['warns'] for r in injected)}/{len(injected)} injected (those beyond a frame: "
            f"{sum(abs(r['injected_s']) * 1000 > frame + 1e-6 for r in injected)}); as shipped: "
            + ", ".join(
                f"{r['camera']} {r['error_ms']:+.0f} ms conf {r['confidence']:.2f}"
                f"{' WARNS' if r['warns'] else ' no warning'}"
                for r in shipped
                if r["error_ms"] is not None
            )
        )
    return "\n".join(out)


def figure(table: DetectionTable, plan: PlanDetections, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    est = _estimate(table, plan, {"cam2": 0.5})
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for name, cam in est.cameras.items():
        ax.plot(cam.grid_s, cam.curve, label=f"{name} (best {cam.shift_s:+.3f} s, confidence {cam.confidence:.2f})")
    ax.set_xlabel("correction of the camera's clock against cam1, s")
    ax.set_ylabel("residual (mean truncated loss)")
    ax.set_title("Demo, cam2 stamped 0.5 s late: its minimum at -0.5 s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demo", type=Path, help="A folder with the demo's site.json, clips.json and cam*.jsonl.")
    parser.add_argument("--seeds", type=int, nargs="*", default=[])
    parser.add_argument("--seconds", type=float, default=60.0, help="Harness scene length, s.")
    parser.add_argument("--figure", type=Path)
    args = parser.parse_args()
    rows: list[dict[str, Any]] = []
    if args.demo:
        table, plan, typed, true = demo_scene(args.demo)
        rows += _scene_rows("demo", table, plan, typed, true)
        if args.figure:
            figure(table, plan, args.figure)
    for seed in args.seeds:
        table, plan, typed, true = harness_scene(seed, args.seconds)
        rows += _scene_rows(f"harness seed {seed}", table, plan, typed, true)
    print(markdown(rows))
    print()
    print(summary(rows))
    print(f"\nmedian estimate time {np.median([r['seconds'] for r in rows]):.2f} s per camera pair")


if __name__ == "__main__":
    main()
