"""Pedestrian crossings found against crossings designed: :mod:`core.behaviour` scored on generated scenes.

    python -m simulation.crossing_eval --seeds 21 7 --seconds 240     # the figures of docs/pedestrian-crossings.md

**The scene** (:func:`crossing_scene`, a scene kind of its own, so no other scene changes): the harness's plain
traffic (:func:`.agents.simulate`, no pedestrians of its own), its ordinary pedestrians
(:func:`.pedestrians.simulate_pedestrians`: sidewalks and crosswalks, waiting for the walk signal) and, on top,
the pedestrians of :func:`.pedestrians.simulate_crossers`, who cross at the four off-crosswalk regions of
:data:`.pedestrians.CROSSING_REGIONS` (near the West crosswalk, mid-block on the south and east arms, diagonally
through the intersection), half of them after standing 2-10 s at the kerb. Each of these walks carries its
:class:`.pedestrians.CrossingDesign`: the truth of its crossing's kind, crosswalk, direction and wait. Drivers do
not yield to the crossers (the plain simulation's drivers yield to nobody).

**The truth's crossings**: each designed crossing whose true track is on the road from one kerb to the other inside
the study period, with the times of its first and last row on the road (:class:`core.behaviour.Roadway`).

**Found**: :func:`core.behaviour.study_crossings` on the trajectories the production pipeline
(:func:`core.tracking.pipeline.run`) makes from the scene's detections. A found crossing is the true road user its
track is matched to most often over the crossing (the CLEAR-MOT identities of :func:`.conflict_eval.track_identities`)
and matches that user's true crossing when their times on the road overlap (one to one).

**Scores** (:class:`CrossingReport`): recall and precision of the crossings; among the matched, the **accuracy** of
the classification (kind and crosswalk both right; target 0.95), the direction's accuracy on crosswalks, the
kerb wait's error (found - designed, s); the **hot spots** (:func:`core.behaviour.hot_spots`) of the found
crossings against the designed regions: a region is recovered when a hot spot's line is within
:data:`REGION_MATCH_M` of the region's (:func:`core.behaviour.hotspots.line_distance`); a hot spot that recovers
none is a false region (targets: 0.9 of the regions, at most 1 false region per site). The same scores on the true
trajectories check the definitions against the design.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from core.behaviour import hot_spots, roadway_of, study_crossings, track_road_crossings
from core.behaviour.hotspots import HotSpot, line_distance
from core.classes import DIMENSIONS, PERSON
from core.fusion.detections import concat_tables, table_from_records
from core.fusion.mapping import mappings_from_site
from core.measures import trajectories_from_frame, zones_from_site
from core.tracking.pipeline import run

from .agents import Population, simulate
from .cameras import default_rigs
from .conflict_eval import track_identities
from .generate import Scene, SceneConfig, film
from .layout import default_layout
from .pedestrians import (
    CROSSING_REGIONS,
    CrossingDesign,
    CrossingRegion,
    Walk,
    separate_pedestrians,
    simulate_crossers,
    simulate_pedestrians,
)

#: A hot spot recovers a region when their lines are this close (m, :func:`~core.behaviour.hotspots.line_distance`).
REGION_MATCH_M = 4.0
#: The crossers' arrivals per second over the four regions.
CROSSER_RATE = 0.1
WARMUP_S = 60.0


def _population(
    vehicles: Population, statures: list[float], walks: list[Walk], n_steps: int
) -> tuple[Population, list[int]]:
    """``vehicles`` with the pedestrians ``walks`` added (the part of each inside steps ``0 .. n_steps - 1``), and
    each walk's user id (-1: not in the study period)."""
    cls, dims = [vehicles.cls], [vehicles.dims]
    user, step, xy, heading, speed = (
        [vehicles.user],
        [vehicles.step],
        [vehicles.xy],
        [vehicles.heading],
        [vehicles.speed],
    )
    ids: list[int] = []
    n = vehicles.n_users
    for stature, (st, p, hd, sp) in zip(statures, walks, strict=True):
        keep = (st >= 0) & (st < n_steps)
        if np.count_nonzero(keep) < 2:
            ids.append(-1)
            continue
        ids.append(n)
        cls.append(np.array([PERSON], np.int64))
        dims.append(np.array([[*DIMENSIONS[PERSON], stature]]))
        user.append(np.full(int(np.count_nonzero(keep)), n, np.int64))
        step.append(st[keep])
        xy.append(p[keep])
        heading.append(hd[keep])
        speed.append(sp[keep])
        n += 1
    pop = Population(
        fps=vehicles.fps,
        cls=np.concatenate(cls),
        dims=np.vstack(dims),
        user=np.concatenate(user),
        step=np.concatenate(step),
        xy=np.vstack(xy),
        heading=np.concatenate(heading),
        speed=np.concatenate(speed),
    )
    return pop, ids


def crossing_scene(
    seed: int, duration_s: float = 240.0, *, crosser_rate: float = CROSSER_RATE, wait_share: float = 0.5
) -> tuple[Scene, pd.DataFrame]:
    """The scene of the module docstring and its true crossings: columns ``true_id, t_start, t_end, kind,
    crosswalk, direction, wait_s, region`` (one row per designed crossing made inside the study period)."""
    cfg = SceneConfig(seed=seed, duration_s=duration_s)
    rng_v, rng_p, rng_c = np.random.default_rng(seed).spawn(3)
    vehicles = simulate(
        rng_v,
        duration_s=duration_s,
        fps=cfg.fps,
        warmup_s=WARMUP_S,
        vehicle_rate_per_lane=cfg.vehicle_rate_per_lane,
        cyclist_share=cfg.cyclist_share,
        pedestrian_rate=0.0,
    )
    log: list[CrossingDesign | None] = []
    statures, walks = simulate_pedestrians(
        rng_p,
        t_start=-WARMUP_S,
        t_end=duration_s,
        fps=cfg.fps,
        rate=cfg.pedestrian_rate,
        group_mean=cfg.group_mean,
        log=log,
    )
    s2, w2, d2 = simulate_crossers(
        rng_c, t_start=-WARMUP_S, t_end=duration_s, fps=cfg.fps, rate=crosser_rate, wait_share=wait_share
    )
    walks = separate_pedestrians(walks + w2, cfg.fps)
    pop, ids = _population(vehicles, statures + s2, walks, round(duration_s * cfg.fps))
    layout = default_layout()
    scene = film(cfg, layout, default_rigs(), pop)
    road = roadway_of(zones_from_site(scene.site))
    rows = []
    for uid, design in zip(ids, log + d2, strict=True):
        if uid < 0 or design is None:
            continue
        mine = scene.truth[scene.truth["track_id"] == uid]
        xy, t = mine[["x", "y"]].to_numpy(), mine["t"].to_numpy()
        # Only the times come from the geometry (the longest run on the road from kerb to kerb); the labels are
        # the design's. None: the crossing is not wholly inside the study period.
        runs = track_road_crossings(xy, t, mine["speed"].to_numpy(), road)
        if not runs:
            continue
        c = max(runs, key=lambda r: float(np.hypot(*(r.end - r.start))))
        # A wait that began before the study did is not seen whole: its truth is unknown (NaN).
        wait = design.wait_s if c.t_start - design.wait_s > t[0] + 1.0 else float("nan")
        rows.append((uid, c.t_start, c.t_end, design.kind, design.crosswalk, design.direction, wait, design.region))
    truth = pd.DataFrame(
        rows, columns=["true_id", "t_start", "t_end", "kind", "crosswalk", "direction", "wait_s", "region"]
    )
    return scene, truth


def match_crossings(truth: pd.DataFrame, found: pd.DataFrame, identities: pd.DataFrame) -> pd.DataFrame:
    """The found crossings with the true crossing each matches (columns ``true_*``; NaN where none), one to one.

    ``identities``: per (track, time) the true road user (:func:`.conflict_eval.track_identities`); with the
    truth's own trajectories pass the identity (``track_id == true_id``)."""
    out = found.reset_index(drop=True).copy()
    for column in ("true_row", "true_id"):
        out[column] = -1
    used: set[int] = set()
    by_track = {k: g for k, g in identities.groupby("track_id")}
    for i, c in out.iterrows():
        ident = by_track.get(c["track_id"])
        if ident is None:
            continue
        during = ident[(ident["t"] >= c["t_start"] - 0.5) & (ident["t"] <= c["t_end"] + 0.5)]
        if during.empty:
            continue
        true_id = int(during["true_id"].mode().iloc[0])
        cand = truth[(truth["true_id"] == true_id) & (truth["t_start"] <= c["t_end"] + 1.0)]
        cand = cand[cand["t_end"] >= c["t_start"] - 1.0]
        cand = cand[~cand.index.isin(used)]
        if cand.empty:
            continue
        j = int((cand["t_start"] - c["t_start"]).abs().idxmin())
        used.add(j)
        out.loc[i, "true_row"] = j
        out.loc[i, "true_id"] = true_id
    matched = out["true_row"] >= 0
    for column in ("kind", "crosswalk", "direction", "wait_s", "region"):
        out[f"true_{column}"] = pd.Series(
            [truth.loc[j, column] if j >= 0 else None for j in out["true_row"]], index=out.index, dtype=object
        )
    out["correct"] = matched & (out["kind"] == out["true_kind"]) & (out["crosswalk"] == out["true_crosswalk"])
    return out


def recovered_regions(
    spots: list[HotSpot], regions: tuple[CrossingRegion, ...] = CROSSING_REGIONS
) -> tuple[list[str], int]:
    """The regions that a hot spot recovers (module docstring) and the number of false hot spots."""
    found: set[str] = set()
    false = 0
    for s in spots:
        d = [float(line_distance(s.a[None], s.b[None], np.array([r.a]), np.array([r.b]))[0]) for r in regions]
        best = int(np.argmin(d))
        if d[best] <= REGION_MATCH_M:
            found.add(regions[best].name)
        else:
            false += 1
    return sorted(found), false


@dataclass(frozen=True)
class CrossingReport:
    """The scores of one scene (module docstring) from one source of trajectories (``tracks`` or ``truth``)."""

    source: str
    n_true: int
    n_found: int
    n_matched: int
    n_correct: int
    direction_right: int
    direction_n: int
    wait_mae_s: float
    wait_bias_s: float
    regions: list[str]
    false_regions: int
    confusion: pd.DataFrame
    matched: pd.DataFrame

    @property
    def recall(self) -> float:
        return self.n_matched / self.n_true if self.n_true else float("nan")

    @property
    def precision(self) -> float:
        return self.n_matched / self.n_found if self.n_found else float("nan")

    @property
    def accuracy(self) -> float:
        return self.n_correct / self.n_matched if self.n_matched else float("nan")

    def row(self, label: str, *, regions: bool = True) -> str:
        """One Markdown table row (``regions``: the scene has designed off-crosswalk regions to recover)."""
        recovered = f"{len(self.regions)}/{len(CROSSING_REGIONS)}" if regions else "-"
        return (
            f"| {label} | {self.source} | {self.n_true} | {self.n_found} | {self.recall:.3f} | {self.precision:.3f} | "
            f"{self.accuracy:.3f} | {self.direction_right}/{self.direction_n} | {self.wait_mae_s:.2f} | "
            f"{self.wait_bias_s:+.2f} | {recovered} | {self.false_regions} |"
        )


HEADER = (
    "| scene | trajectories | true crossings | found | recall | precision | accuracy (kind + crosswalk) | "
    "direction on crosswalks | wait MAE s | wait bias s | regions recovered | false regions |\n"
    "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
)


def score(truth: pd.DataFrame, found: pd.DataFrame, identities: pd.DataFrame, source: str) -> CrossingReport:
    """The :class:`CrossingReport` of ``found`` crossings against the ``truth``'s."""
    m = match_crossings(truth, found, identities)
    ok = m[m["true_row"] >= 0]
    on_cw = ok[ok["true_kind"] == "crosswalk"]
    err = ok["wait_s"].to_numpy(float) - ok["true_wait_s"].to_numpy(float)
    err = err[np.isfinite(err)]
    spots, _ = hot_spots(found)
    regions, false = recovered_regions(spots)
    confusion = pd.crosstab(ok["true_kind"], ok["kind"]) if len(ok) else pd.DataFrame()
    return CrossingReport(
        source,
        len(truth),
        len(found),
        len(ok),
        int(ok["correct"].sum()),
        int((on_cw["direction"] == on_cw["true_direction"]).sum()),
        len(on_cw),
        float(np.mean(np.abs(err))) if len(err) else float("nan"),
        float(np.mean(err)) if len(err) else float("nan"),
        regions,
        false,
        confusion,
        m,
    )


def evaluate_scene(seed: int, duration_s: float) -> tuple[CrossingReport, CrossingReport, pd.DataFrame, float]:
    """Scores on the tracked and on the true trajectories of one seed's :func:`crossing_scene`, the tracked
    crossings (with a ``study`` column: the seed) and the pipeline's CPU seconds."""
    scene, truth = crossing_scene(seed, duration_s)
    zones = zones_from_site(scene.site)
    t0 = time.process_time()
    table = concat_tables(
        [table_from_records(list(scene.records(r.name)), source=f"{r.name}.jsonl", camera=r.name) for r in scene.rigs]
    )
    tracks = run(table, mappings_from_site(scene.site)).trajectories
    cpu = time.process_time() - t0
    tracked = tracks.assign(heading_deg=tracks["heading_deg"].fillna(0.0))  # as `analyze` does
    found = study_crossings(trajectories_from_frame(tracked), zones)
    on_truth = study_crossings(trajectories_from_frame(scene.truth), zones)
    identity = scene.truth[["track_id", "t"]].assign(true_id=scene.truth["track_id"])
    return (
        score(truth, found, track_identities(scene.truth, tracks), "tracks"),
        score(truth, on_truth, identity, "truth"),
        found.assign(study=seed),
        cpu,
    )


def evaluate_files(folder: Path) -> tuple[CrossingReport, pd.DataFrame, pd.DataFrame]:
    """The crossings of a scene written as files (``site.json``, ``truth.csv``, ``<camera>.jsonl``: the demo scene
    of ``python -m simulation.video``, whose detections come from the real models): the tracked crossings scored
    against those of the true trajectories (no design there: the truth's labels are the definitions applied to
    the true tracks), the found and the true crossings."""
    import json

    from core.perception import read_detections
    from core.tracking.trajectories import read_trajectories_table

    from .video.__main__ import truth_on_grid

    site = json.loads((folder / "site.json").read_text())
    zones = zones_from_site(site)
    tables = [
        table_from_records(list(read_detections(p)), source=p.name, camera=p.stem)
        for p in sorted(folder.glob("*.jsonl"))
    ]
    res = run(concat_tables(tables), mappings_from_site(site))
    tracks = res.trajectories
    truth_frame = read_trajectories_table(folder / "truth.csv")
    # The tracks' slots follow the cameras' clock (the demo's 10 fps), the truth is on 15 Hz: match identities on
    # the slots, as the demo's own scoring does.
    rate = float(res.fused.rate_hz) if res.fused is not None else 15.0
    grid = truth_on_grid(truth_frame, rate, int(truth_frame["t"].max() * rate) + 1)
    true_crossings = study_crossings(trajectories_from_frame(truth_frame), zones)
    truth = true_crossings.rename(columns={"track_id": "true_id"}).assign(region="")
    found = study_crossings(
        trajectories_from_frame(tracks.assign(heading_deg=tracks["heading_deg"].fillna(0.0))), zones
    )
    return score(truth, found, track_identities(grid, tracks), "tracks"), found, true_crossings


def main(argv: list[str] | None = None) -> None:
    """``python -m simulation.crossing_eval``: the scores of each seed and of the site over all of them."""
    ap = argparse.ArgumentParser(prog="python -m simulation.crossing_eval", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=[21, 7])
    ap.add_argument("--seconds", type=float, default=240.0)
    ap.add_argument("--out", default=None, help="write each seed's truth and found crossings (CSV) here")
    ap.add_argument(
        "--demo", type=Path, default=None,
        help="also score the demo scene written by `python -m simulation.video --out DIR` (its detections reused)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.demo is not None:
        rep, found, true_crossings = evaluate_files(args.demo)
        print(HEADER)
        print(rep.row(f"demo ({args.demo.name})", regions=False))
        print(f"true crossings by kind: {true_crossings['kind'].value_counts().to_dict()}; found: "
              f"{found['kind'].value_counts().to_dict()}")  # fmt: skip
        if not args.seeds:
            return
    print(HEADER)
    all_found = []
    out = Path(args.out) if args.out else None
    for seed in args.seeds:
        tracked, truth, found, cpu = evaluate_scene(seed, args.seconds)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            tracked.matched.to_csv(out / f"matched-{seed}.csv", index=False, float_format="%.3f")
            truth.matched.to_csv(out / f"matched-truth-{seed}.csv", index=False, float_format="%.3f")
        print(tracked.row(f"seed {seed}, {args.seconds:g} s"))
        print(truth.row(f"seed {seed}, {args.seconds:g} s"))
        all_found.append(found)
        print(f"<!-- seed {seed}: pipeline {cpu:.0f} s CPU; tracked confusion (rows true, columns found):\n"
              f"{tracked.confusion.to_string()} -->")  # fmt: skip
    site = pd.concat(all_found, ignore_index=True)
    spots, _ = hot_spots(site)
    regions, false = recovered_regions(spots)
    print(
        f"\nsite, {len(args.seeds)} studies: {len(site)} crossings, {len(spots)} hot spots; regions recovered "
        f"{len(regions)}/{len(CROSSING_REGIONS)} ({', '.join(regions)}), {false} false"
    )
    for s in spots:
        print(
            f"  hot spot {s.label}: {s.count} crossings ({s.near} near, {s.away} away) from {s.studies} studies, "
            f"({s.a[0]:.1f}, {s.a[1]:.1f}) - ({s.b[0]:.1f}, {s.b[1]:.1f}), median wait {s.wait_s:.1f} s"
        )


if __name__ == "__main__":
    main()
