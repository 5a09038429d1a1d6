"""Render the demo scene, run the real models on its pixels, fuse, track and score against the truth.

    python -m simulation.video --out var/demo-scene            # render, detect, analyse, evaluate
    python -m simulation.video --out var/demo-scene --reuse    # keep clips/detections already there

Prints the image-level recall of the models per camera (:mod:`.recall`), the harness evaluation
(:func:`simulation.evaluate.evaluate`: per camera, fused, tracks; precision, recall, F1, position
RMSE) and the conflicts found in the tracks and in the truth. Detection uses the production
perception stage (:func:`core.perception.detect_clip`, CenterNet + MoveNet, every frame) with
each clip's offset on the study clock, as the study's Analyse action does.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from core.fusion.detections import concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.geometry import points_in_polygon
from core.perception import PipelineConfig, detect_clip, read_detections, write_detections
from core.tracking.pipeline import run

from ..evaluate import evaluate, truth_at
from .recall import camera_recall, recall_markdown
from .scene import RenderedScene, States, VideoSceneConfig, render_scene

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"


def truth_on_grid(truth: pd.DataFrame, rate_hz: float, n_slots: int) -> pd.DataFrame:
    """The truth (15 Hz common clock) resampled onto the tracks' slot grid (``k / rate_hz`` s), so
    that ``frame`` means the same in both for :func:`~simulation.evaluate.evaluate`."""
    grid = truth_at(truth, np.arange(n_slots) / rate_hz, float(1.0 / np.median(np.diff(np.unique(truth["t"])))))
    return grid.rename(columns={"q": "frame"}).assign(t=lambda d: d["frame"] / rate_hz)


def _conflicts(trajectories: Any, site: dict[str, Any], *, exact: bool = False) -> Any:
    """The conflict table of ``trajectories`` with the study defaults; ``exact``: they are the truth, whose
    velocities and headings are exact (the file's), not a tracker's estimate (``ConflictSettings.for_tracked``)."""
    from core.measures import ConflictSettings, find_conflicts, trajectories_from_frame, zones_from_site

    frame = trajectories.assign(heading_deg=trajectories["heading_deg"].fillna(0.0))
    settings = ConflictSettings() if exact else ConflictSettings().for_tracked()
    return find_conflicts(trajectories_from_frame(frame), settings=settings, zones=zones_from_site(site))


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (see the module docstring)."""
    ap = argparse.ArgumentParser(
        prog="python -m simulation.video", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", type=Path, default=Path("var/demo-scene"))
    ap.add_argument("--seed", type=int, default=VideoSceneConfig.seed)
    ap.add_argument("--seconds", type=float, default=VideoSceneConfig.duration_s)
    ap.add_argument("--stride", type=int, default=1, help="run the models on every n-th frame")
    ap.add_argument("--reuse", action="store_true", help="keep clips and detections already in --out")
    args = ap.parse_args(argv)
    cfg = VideoSceneConfig(seed=args.seed, duration_s=args.seconds)
    out: Path = args.out
    t0 = time.time()
    scene: RenderedScene = render_scene(out, cfg, reuse_clips=args.reuse)
    print(f"rendered {len(scene.rigs)} clips into {out} in {time.time() - t0:.0f} s")
    clips = json.loads((out / "clips.json").read_text())
    models_cfg = PipelineConfig(models_dir=MODELS_DIR)
    tables, recalls = [], []
    states = States.of(scene.population)
    for rig in scene.rigs:
        target = out / f"{rig.name}.jsonl"
        if not (args.reuse and target.exists()):
            t1 = time.time()
            cameras: list[dict[str, Any]] = list(scene.site["cameras"])  # type: ignore[call-overload]
            roi = next(c["roi"] for c in cameras if c["name"] == rig.name)
            write_detections(
                target,
                detect_clip(
                    scene.paths[rig.name],
                    rig.name,
                    stride=args.stride,
                    rois=[roi],
                    t_offset=clips[rig.name]["start_offset_s"],
                    config=models_cfg,
                ),
            )
            print(f"{rig.name}: detected in {time.time() - t1:.0f} s")
        records = list(read_detections(target))
        recalls.append(camera_recall(rig, scene.population, states, records))
        tables.append(table_from_records(records, source=target.name, camera=rig.name))
    print("\nImage-level recall of the real models on the rendered clips:\n")
    print(recall_markdown(recalls))
    table = concat_tables(tables)
    res = run(table, mappings_from_site(scene.site))
    truth = scene.truth
    # The pipeline's slots follow the cameras' 10 fps, the truth is on 15 Hz: score on the slots.
    rate = float(res.fused.rate_hz) if res.fused is not None else 15.0
    grid = truth_on_grid(truth, rate, int(truth["t"].max() * rate) + 1)
    rep = evaluate(grid, table, res.plan, res.fused, res.trajectories, scene.layout.study_area, fps=rate)
    inside = points_in_polygon(scene.layout.study_area, truth[["x", "y"]].to_numpy())
    print(
        f"\nscene: seed {cfg.seed}, {cfg.duration_s:g} s; "
        f"{truth[inside].groupby('frame').size().mean():.1f} road users in the study area on average "
        f"({truth[inside & (truth['class'] == 'person')].groupby('frame').size().mean():.1f} pedestrians); "
        f"{len(table)} detections\n"
    )
    print(rep.markdown())
    for name, frame in (("tracks", res.trajectories), ("truth", truth)):
        table = _conflicts(frame, scene.site, exact=name == "truth")
        for listing, label in (("conflict", "conflicts"), ("needs_look", "needs a look"), ("overlap", "overlaps")):
            found = table.listed(listing)
            rows = [
                f"t={r.t_min_ttc:.1f} s {r.first_class} {r.first_id}/{r.second_class} {r.second_id} TTC {r.ttc:.2f} s"
                f" ({r.severity}{', cameras ' + r.cameras if r.cameras else ''})"
                + (f" [{r.reason}]" if listing != "conflict" else "")
                for r in found.itertuples()
            ]
            print(f"\n{label} in the {name}: {len(found)}" + ("\n  " + "\n  ".join(rows) if rows else ""))


if __name__ == "__main__":
    main()
