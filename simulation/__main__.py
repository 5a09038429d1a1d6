"""Generate a ground-truth scene, run the pipeline on it and print the scores.

    python -m simulation --seed 7 --seconds 180                 # the congested scenario
    python -m simulation --seed 7 --seconds 180 --pedestrian-rate 0.9 --group-mean 2.5
    python -m simulation --seconds 60 --out var/scene           # also write site, detections, truth
    python -m simulation conflicts --seed 21 --seconds 180      # staged conflicts: found vs true
    python -m simulation counts --seed 21 --seconds 180         # turning-movement and crosswalk counts vs true
    python -m simulation before-after --scene-seeds 1 2 3       # before/after: a known change found, no other

The detections go through the Detections-file dicts (as a real file would), then
:func:`core.tracking.pipeline.run`; the report is :meth:`simulation.evaluate.Report.markdown`
(with ``conflicts``: :meth:`simulation.conflict_eval.ConflictReport.markdown`, on the scene of
:func:`simulation.generate.conflict_scenario`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from core.fusion.detections import concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.geometry import points_in_polygon
from core.measures.counts import write_counts
from core.tracking.pipeline import PipelineConfig, run, run_chunked
from core.tracking.trajectories import write_trajectories

from . import before_after
from .conflict_eval import conflict_tables, evaluate_conflicts
from .counts_eval import evaluate_counts
from .evaluate import evaluate
from .generate import conflict_scenario, congested, generate_scene, write_scene
from .render import DetectorModel
from .scripted import SCENES, scripted_scene


def conflicts_main(argv: list[str]) -> None:
    """``python -m simulation conflicts``: staged conflicts, found against true."""
    ap = argparse.ArgumentParser(
        prog="python -m simulation conflicts",
        description="Conflicts found on tracked trajectories against the truth's.",
    )
    ap.add_argument("--seed", type=int, default=21)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--staged", type=int, default=None, help="staged pedestrian near-misses (default 1 per 12 s)")
    ap.add_argument("--out", default=None, help="write truth.csv, trajectories.csv, staged.csv, matched.csv")
    ap.add_argument(
        "--visible-boxes", action="store_true",
        help="a partly hidden road user's box is its visible part (DetectorModel.visible_boxes), not its whole box",
    )  # fmt: skip
    args = ap.parse_args(argv)
    extra = {"detector": DetectorModel(visible_boxes=True)} if args.visible_boxes else {}
    cfg = conflict_scenario(seed=args.seed, duration_s=args.seconds, staged_conflicts=args.staged, **extra)
    t0 = time.process_time()
    scene = generate_scene(cfg)
    t_gen = time.process_time() - t0
    table = concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )
    res = run(table, mappings_from_site(scene.site))
    t_pipe = time.process_time() - t0 - t_gen
    rep = evaluate_conflicts(scene.truth, res.trajectories, scene.site, scene.layout.study_area, staged=scene.staged)
    print(
        f"scene: seed {args.seed}, {args.seconds:g} s, {len(scene.staged)} staged events "
        f"({', '.join(f'{k} {n}' for k, n in scene.staged['kind'].value_counts().items())}); "
        f"generation {t_gen:.1f} s, pipeline {t_pipe:.1f} s CPU"
    )
    print(rep.markdown())
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_trajectories(scene.truth, out / "truth.csv")
        write_trajectories(res.trajectories, out / "trajectories.csv")
        rep.staged.to_csv(out / "staged.csv", index=False, float_format="%.3f")
        rep.matched.to_csv(out / "matched.csv", index=False, float_format="%.3f")
        (out / "site.json").write_text(json.dumps(scene.site))
        (out / "study_area.json").write_text(json.dumps(np.asarray(scene.layout.study_area).tolist()))
        print(f"wrote truth.csv, trajectories.csv, staged.csv, matched.csv, site.json and study_area.json to {out}")


def counts_main(argv: list[str]) -> None:
    """``python -m simulation counts``: counts of the tracked trajectories against the truth's
    (:mod:`.counts_eval`), on the congested scene."""
    ap = argparse.ArgumentParser(
        prog="python -m simulation counts", description="Turning-movement and crosswalk counts found against true."
    )
    ap.add_argument("--seed", type=int, default=21)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--interval", type=float, default=900.0, help="count interval, s (default 900: 15 min)")
    ap.add_argument("--out", default=None, help="write site.json, truth.csv, trajectories.csv, counts CSVs")
    args = ap.parse_args(argv)
    t0 = time.process_time()
    scene = generate_scene(congested(seed=args.seed, duration_s=args.seconds))
    table = concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )
    trajectories = run(table, mappings_from_site(scene.site)).trajectories
    t_pipe = time.process_time() - t0
    rep = evaluate_counts(scene.truth, trajectories, scene.site, interval_s=args.interval)
    print(
        f"scene: seed {args.seed}, {args.seconds:g} s (congested), interval {args.interval:g} s; generation and "
        f"pipeline {t_pipe:.1f} s CPU, counting and scoring {time.process_time() - t0 - t_pipe:.1f} s CPU"
    )
    print(rep.markdown())
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_trajectories(scene.truth, out / "truth.csv")
        write_trajectories(trajectories, out / "trajectories.csv")
        (out / "site.json").write_text(json.dumps(scene.site))
        write_counts(rep.truth.table, out / "counts_true.csv")
        write_counts(rep.found.table, out / "counts.csv")
        print(f"wrote truth.csv, trajectories.csv, site.json, counts_true.csv and counts.csv to {out}")


def scripted_main(argv: list[str]) -> None:
    """``python -m simulation scripted``: each scripted scene (:mod:`.scripted`), its conflicts found against
    the truth's, and the flags of the other two lists."""
    ap = argparse.ArgumentParser(
        prog="python -m simulation scripted", description="Scripted scenes: conflicts found against true."
    )
    ap.add_argument("--seed", type=int, default=1, help="the detector's noise")
    ap.add_argument(
        "--visible-boxes", action="store_true", help="boxes of partly hidden road users cut (see conflicts)"
    )
    ap.add_argument("--only", default=None, help="one scene by name")
    args = ap.parse_args(argv)
    detector = DetectorModel(visible_boxes=args.visible_boxes)
    print("| scene | designed | true conflicts | found | matched | false alarms | needs a look | overlaps |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    details = []
    for name, (_, designed) in SCENES.items():
        if args.only and name != args.only:
            continue
        scene = scripted_scene(name, seed=args.seed, detector=detector)
        table = concat_tables([
            table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name)
            for r in scene.rigs
        ])  # fmt: skip
        traj = run(table, mappings_from_site(scene.site)).trajectories
        rep = evaluate_conflicts(scene.truth, traj, scene.site, scene.layout.study_area)
        _, found = conflict_tables(scene.truth, traj, scene.site)
        print(
            f"| {name} | {'conflict' if designed else 'none'} | {rep.n_true} | {rep.n_found} | {rep.n_matched} | "
            f"{rep.n_found - rep.n_matched} | {len(found.needs_look)} | {len(found.overlaps)} |"
        )
        for r in found.conflicts.itertuples(index=False):
            details.append(
                f"  {name}: t={r.t_min_ttc:.1f} s {r.first_class} {r.first_id}/{r.second_class} {r.second_id} "
                f"{r.conflict_type} TTC {r.ttc:.2f} s"
            )
    if details:
        print("\nconflicts found:")
        print("\n".join(details))


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (see the module docstring)."""
    args_in = sys.argv[1:] if argv is None else argv
    if args_in[:1] == ["conflicts"]:
        conflicts_main(args_in[1:])
        return
    if args_in[:1] == ["counts"]:
        counts_main(args_in[1:])
        return
    if args_in[:1] == ["before-after"]:
        before_after.main(args_in[1:])
        return
    if args_in[:1] == ["scripted"]:
        scripted_main(args_in[1:])
        return
    ap = argparse.ArgumentParser(
        prog="python -m simulation", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--vehicle-rate", type=float, default=None, help="arrivals per second per lane")
    ap.add_argument("--pedestrian-rate", type=float, default=None, help="arrivals per second")
    ap.add_argument("--group-mean", type=float, default=None)
    ap.add_argument("--chunk-s", type=float, default=None, help="process in chunks of this length")
    ap.add_argument("--no-refit", action="store_true", help="skip the vehicle box refit")
    ap.add_argument("--out", default=None, help="write site.json, <camera>.jsonl, truth.csv, trajectories.csv")
    args = ap.parse_args(args_in)
    overrides = {
        k: v
        for k, v in (
            ("vehicle_rate_per_lane", args.vehicle_rate),
            ("pedestrian_rate", args.pedestrian_rate),
            ("group_mean", args.group_mean),
        )
        if v is not None
    }
    cfg = congested(seed=args.seed, duration_s=args.seconds, **overrides)
    scene = generate_scene(cfg)
    truth = scene.truth
    inside = points_in_polygon(scene.layout.study_area, truth[["x", "y"]].to_numpy())
    per_frame = truth[inside].groupby("frame")
    peds = truth[inside & (truth["class"] == "person")].groupby("frame").size().mean()
    table = concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )
    mappings = mappings_from_site(scene.site)
    pipe = dataclasses.replace(PipelineConfig(), refine_vehicles=not args.no_refit)
    t0 = time.process_time()
    res = run(table, mappings, pipe)
    trajectories = res.trajectories
    if args.chunk_s:
        trajectories, _, _ = run_chunked(table, mappings, pipe, chunk_s=args.chunk_s)
    cpu = time.process_time() - t0
    rep = evaluate(truth, table, res.plan, res.fused, trajectories, scene.layout.study_area)
    print(
        f"scene: seed {args.seed}, {args.seconds:g} s, vehicle rate {cfg.vehicle_rate_per_lane:g}/s/lane, "
        f"pedestrian rate {cfg.pedestrian_rate:g}/s, group mean {cfg.group_mean:g}; "
        f"{per_frame.size().mean():.1f} road users in the study area on average ({peds:.1f} pedestrians); "
        f"{len(table)} detections; pipeline {cpu:.1f} s CPU"
    )
    print(rep.markdown())
    if args.out:
        paths = write_scene(scene, args.out)
        write_trajectories(trajectories, paths["site"].parent / "trajectories.csv")
        print(f"wrote {', '.join(str(p) for p in paths.values())} and trajectories.csv")


if __name__ == "__main__":
    main()
