"""Score pedestrian orientation and Safe / Watch / Risk against the harness truth.

``python -m simulation.attention_eval --seed 21 --seconds 180`` generates the conflict scenario with
turning heads (``DetectorModel(head_turns=True)``, :mod:`.heads`), tracks it (``core.tracking.pipeline``),
estimates each pedestrian's body and head heading from the rendered keypoints
(``core.behaviour.orientation.track_orientation``) and reports:

* the **body orientation error**: per pedestrian track step matched to a true pedestrian (CLEAR-MOT
  matching, :func:`.conflict_eval.track_identities`), the angle between the estimated body heading and
  the true one (the walking direction; a waiting pedestrian faces the crossing); median, 90th percentile
  and the share of matched steps that have an estimate (coverage). The head's error likewise, against
  the true head yaw (:func:`.heads.head_offsets`).
* **Safe / Watch / Risk accuracy**: every pedestrian–vehicle interaction of the tracks (within 25 m) whose
  two tracks are matched to true road users is analysed twice with ``core.behaviour.attention.analyse``:
  on the tracks with the estimated orientation, and on the true states with the true orientation over
  the same time steps. Accuracy per step and per interaction (its worst level), and the agreement of
  "looked before stepping out".
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from core.behaviour.attention import AttentionConfig, analyse, angle_diff_deg
from core.behaviour.orientation import CameraKeypoints, track_orientation
from core.classes import CLASS_CATEGORY, PERSON
from core.fusion.mapping import mappings_from_site
from core.measures import PEDESTRIAN, VEHICLE
from core.measures.interactions import find_interactions
from core.measures.settings import ConflictSettings
from core.measures.trajectories import Trajectories, trajectories_from_frame
from core.tracking.pipeline import run

from .agents import Population
from .conflict_eval import track_identities
from .generate import Scene, conflict_scenario, generate_scene
from .heads import head_offsets
from .render import DetectorModel, Rendered, _dense

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
#: The issue's targets: body orientation median error (degrees), Safe / Watch / Risk accuracy.
BODY_ERROR_TARGET_DEG = 20.0
LEVEL_ACCURACY_TARGET = 0.87


def true_head_yaw(pop: Population, chunk: int = 300) -> FloatArray:
    """(S,) the true head heading of every state of ``pop`` (radians; the body's heading for non-pedestrians)."""
    out = pop.heading.copy()
    last = int(pop.step.max(initial=-1))
    for k0 in range(int(pop.step.min(initial=0)), last + 1, chunk):
        k1 = min(k0 + chunk - 1, last)
        users, xy, hd, sp, present = _dense(pop, k0, k1)
        if not users.size:
            continue
        t = np.arange(k0, k1 + 1) / pop.fps
        off = head_offsets(pop.cls[users], users, t, np.where(present[..., None], xy, 0.0), hd, sp, present)
        sel = np.flatnonzero((pop.step >= k0) & (pop.step <= k1))
        col = np.searchsorted(users, pop.user[sel])
        out[sel] = pop.heading[sel] + off[pop.step[sel] - k0, col]
    return out


def camera_keypoints(name: str, r: Rendered) -> CameraKeypoints:
    """One camera's rendered people with keypoints as :class:`CameraKeypoints`."""
    if r.keypoints is None:
        raise ValueError("render with keep_keypoints=True")
    person = r.cls == PERSON
    return CameraKeypoints(name, r.t[r.obj_frame[person]], r.box[person], r.keypoints[person])


@dataclass(frozen=True)
class LevelScores:
    """How the Safe / Watch / Risk levels and the "looked" flag of the tracks agree with the truth's."""

    step_accuracy: float
    balanced_accuracy: float
    interaction_accuracy: float
    looked_agreement: float
    n_interactions: int
    alert_accuracy: float
    n_alert: int
    confusion: pd.DataFrame
    interaction_confusion: pd.DataFrame


@dataclass(frozen=True)
class AttentionReport:
    """The scores of one scene (see the module docstring): orientation errors and the levels' agreement."""

    seed: int
    body_median_deg: float
    body_p90_deg: float
    head_median_deg: float
    coverage: float
    n_steps: int
    levels: LevelScores

    def markdown(self) -> str:
        lv = self.levels
        return "\n".join(
            [
                f"seed {self.seed}: body orientation error median {self.body_median_deg:.1f}° "
                f"(p90 {self.body_p90_deg:.1f}°, target ≤ {BODY_ERROR_TARGET_DEG:g}°), head median "
                f"{self.head_median_deg:.1f}°, coverage {self.coverage:.0%} of {self.n_steps} matched pedestrian steps",
                f"Safe/Watch/Risk accuracy per step {lv.step_accuracy:.3f} (balanced over the three levels "
                f"{lv.balanced_accuracy:.3f}), per interaction "
                f"{lv.interaction_accuracy:.3f} (target ≥ {LEVEL_ACCURACY_TARGET}) over {lv.n_interactions} "
                f"pedestrian-vehicle interactions; over the {lv.n_alert} interactions that are Watch or Risk in the "
                f"truth or the estimate: {lv.alert_accuracy:.3f}; 'looked before stepping out' agrees in "
                f"{lv.looked_agreement:.0%}",
                "per-step confusion (rows truth, columns estimate):",
                lv.confusion.to_string(),
                "per-interaction confusion of the worst level held (rows truth, columns estimate):",
                lv.interaction_confusion.to_string(),
            ]
        )


def _truth_table(scene: Scene, head: FloatArray) -> pd.DataFrame:
    truth = scene.truth.copy()
    truth["body_heading_deg"] = truth["heading_deg"]
    truth["head_heading_deg"] = np.degrees(head) % 360.0
    truth["orientation_conf"] = 1.0
    return truth


def evaluate_attention(seed: int = 21, duration_s: float = 180.0) -> AttentionReport:
    """Generate, track and score one scene (see the module docstring)."""
    cfg = conflict_scenario(seed=seed, duration_s=duration_s, detector=DetectorModel(head_turns=True))
    scene = generate_scene(cfg)
    mappings = mappings_from_site(scene.site)
    traj = run(scene.detections, mappings).trajectories
    traj["heading_deg"] = traj["heading_deg"].fillna(0.0)  # as the track stage writes it
    cams = [camera_keypoints(name, r) for name, r in scene.rendered.items()]
    person = (traj["class"] == "person").to_numpy()
    cols = track_orientation(
        traj["track_id"].to_numpy(), person, traj["t"].to_numpy(float), traj[["x", "y"]].to_numpy(float),
        cams, mappings,
    )  # fmt: skip
    traj = traj.assign(body_heading_deg=cols[:, 0], head_heading_deg=cols[:, 1], orientation_conf=cols[:, 2])
    truth = _truth_table(scene, true_head_yaw(scene.population))
    ident = track_identities(scene.truth, traj)
    joined = ident.merge(traj, on=["track_id", "frame"], suffixes=("", "_e")).merge(
        truth.rename(columns={"track_id": "true_id"}), on=["true_id", "frame"], suffixes=("", "_t")
    )
    joined = joined[(joined["class"] == "person") & (joined["class_t"] == "person")]
    body_err = angle_diff_deg(joined["body_heading_deg"].to_numpy(float), joined["body_heading_deg_t"].to_numpy(float))
    head_err = angle_diff_deg(joined["head_heading_deg"].to_numpy(float), joined["head_heading_deg_t"].to_numpy(float))
    known = np.isfinite(body_err)
    levels = _levels(traj, truth, ident)
    return AttentionReport(
        seed=seed,
        body_median_deg=float(np.median(body_err[known])) if known.any() else float("nan"),
        body_p90_deg=float(np.percentile(body_err[known], 90)) if known.any() else float("nan"),
        head_median_deg=float(np.nanmedian(head_err)) if np.isfinite(head_err).any() else float("nan"),
        coverage=float(known.mean()) if known.size else 0.0,
        n_steps=int(known.size),
        levels=levels,
    )


def _confusion(truth: IntArray, estimate: IntArray) -> pd.DataFrame:
    """3 x 3 counts, rows the true level, columns the estimated one (Safe, Watch, Risk)."""
    names = ["Safe", "Watch", "Risk"]
    counts = np.zeros((3, 3), np.int64)
    np.add.at(counts, (truth, estimate), 1)
    return pd.DataFrame(counts, index=names, columns=names)


def _levels(traj: pd.DataFrame, truth: pd.DataFrame, ident: pd.DataFrame) -> LevelScores:
    """Safe / Watch / Risk and "looked" agreement over the tracks' pedestrian-vehicle interactions."""
    est = trajectories_from_frame(traj)
    settings = replace(ConflictSettings(), max_distance_m=25.0)
    inter = find_interactions(est, settings)
    key = ident.set_index(["track_id", "frame"])["true_id"]
    truth_by = truth.set_index(["track_id", "frame"]).sort_index()
    cfg = AttentionConfig()
    step_t, step_e, worst_t, worst_e, looked = [], [], [], [], []
    for a, b, s0, s1 in zip(inter.track_a, inter.track_b, inter.start_step, inter.end_step, strict=True):
        cats = est.track_category[[a, b]]
        if sorted(cats.tolist()) != sorted([PEDESTRIAN, VEHICLE]):
            continue
        p, v = (a, b) if cats[0] == PEDESTRIAN else (b, a)
        rp, rv = _common_rows(est, p, v, int(s0), int(s1))
        if rp.size < 2:
            continue
        frames = est.frame[rp]
        tp = key.reindex(pd.MultiIndex.from_arrays([np.full(frames.size, est.track_ids[p]), frames]))
        tv = key.reindex(pd.MultiIndex.from_arrays([np.full(frames.size, est.track_ids[v]), frames]))
        if tp.isna().any() or tv.isna().any() or tp.nunique() != 1 or tv.nunique() != 1:
            continue  # only interactions whose tracks follow one true road user throughout
        try:
            gp = truth_by.loc[[(int(tp.iloc[0]), int(f)) for f in frames]]
            gv = truth_by.loc[[(int(tv.iloc[0]), int(f)) for f in frames]]
        except KeyError:
            continue
        if CLASS_CATEGORY[str(gv["class"].iloc[0])] != VEHICLE:
            continue
        o = est.orientation if est.orientation is not None else np.full((est.n_rows, 3), np.nan)
        e = analyse(
            est.t[rp], np.column_stack([est.x[rp], est.y[rp]]), np.column_stack([est.vx[rp], est.vy[rp]]),
            o[rp, 0], o[rp, 1], np.nan_to_num(o[rp, 2]), np.column_stack([est.x[rv], est.y[rv]]), est.speed[rv],
            float(est.half_width[rv].mean()), config=cfg,
        )  # fmt: skip
        g = analyse(
            est.t[rp], gp[["x", "y"]].to_numpy(float), gp[["vx", "vy"]].to_numpy(float),
            gp["body_heading_deg"].to_numpy(float), gp["head_heading_deg"].to_numpy(float), np.ones(len(gp)),
            gv[["x", "y"]].to_numpy(float), gv["speed"].to_numpy(float), float(gv["width"].mean()) / 2, config=cfg,
        )  # fmt: skip
        step_t.append(g.level)
        step_e.append(e.level)
        worst_t.append(g.worst)
        worst_e.append(e.worst)
        if g.entry is not None and e.entry is not None:
            looked.append(g.looked == e.looked)
    lt = np.concatenate(step_t) if step_t else np.zeros(0, np.int64)
    le = np.concatenate(step_e) if step_e else np.zeros(0, np.int64)
    wt, we = np.asarray(worst_t, np.int64), np.asarray(worst_e, np.int64)
    alert = (wt > 0) | (we > 0)
    return LevelScores(
        step_accuracy=float(np.mean(lt == le)) if lt.size else float("nan"),
        balanced_accuracy=float(np.mean([np.mean(le[lt == k] == k) for k in range(3) if (lt == k).any()]))
        if lt.size
        else float("nan"),
        interaction_accuracy=float(np.mean(np.equal(worst_t, worst_e))) if worst_t else float("nan"),
        looked_agreement=float(np.mean(looked)) if looked else float("nan"),
        n_interactions=len(worst_t),
        alert_accuracy=float(np.mean(wt[alert] == we[alert])) if alert.any() else float("nan"),
        n_alert=int(alert.sum()),
        confusion=_confusion(lt, le),
        interaction_confusion=_confusion(wt, we),
    )


def _common_rows(est: Trajectories, a: int, b: int, s0: int, s1: int) -> tuple[IntArray, IntArray]:
    """The rows (T,) of tracks ``a`` and ``b`` at the steps ``s0..s1`` both have, in step order."""
    ra, rb = np.arange(est.rows(a).start, est.rows(a).stop), np.arange(est.rows(b).start, est.rows(b).stop)
    ra = ra[(est.step[ra] >= s0) & (est.step[ra] <= s1)]
    rb = rb[(est.step[rb] >= s0) & (est.step[rb] <= s1)]
    _, ia, ib = np.intersect1d(est.step[ra], est.step[rb], return_indices=True)
    return ra[ia], rb[ib]


def demo_orientation(folder: Path) -> str:
    """The body orientation error of the real models' keypoints on the demo scene (``python -m simulation.video
    --out FOLDER``: its ``site.json``, ``<camera>.jsonl`` and ``truth.csv``) against the walking direction of the
    true tracks, over matched pedestrian steps whose true speed is at least 0.5 m/s."""
    from core.fusion.detections import concat_tables, table_from_records
    from core.perception import read_detections

    from .video.__main__ import truth_on_grid

    site = json.loads((folder / "site.json").read_text())
    truth = pd.read_csv(folder / "truth.csv")
    records = {c["name"]: list(read_detections(folder / f"{c['name']}.jsonl")) for c in site["cameras"]}
    table = concat_tables([table_from_records(r, camera=name) for name, r in records.items()])
    mappings = mappings_from_site(site)
    res = run(table, mappings)
    traj = res.trajectories
    rate = float(res.fused.rate_hz)
    cams = [CameraKeypoints.from_records(name, r) for name, r in records.items()]
    cols = track_orientation(
        traj["track_id"].to_numpy(), (traj["class"] == "person").to_numpy(), traj["t"].to_numpy(float),
        traj[["x", "y"]].to_numpy(float), cams, mappings,
    )  # fmt: skip
    traj = traj.assign(body_heading_deg=cols[:, 0], orientation_conf=cols[:, 2])
    grid = truth_on_grid(truth, rate, int(truth["t"].max() * rate) + 1)
    ident = track_identities(grid, traj)
    joined = ident.merge(traj, on=["track_id", "frame"]).merge(
        grid.rename(columns={"track_id": "true_id"}), on=["true_id", "frame"], suffixes=("", "_t")
    )
    joined = joined[(joined["class"] == "person") & (joined["class_t"] == "person") & (joined["speed_t"] >= 0.5)]
    walking = joined["heading_deg_t"].to_numpy(float)  # the truth's heading: its direction of travel
    err = angle_diff_deg(joined["body_heading_deg"].to_numpy(float), walking)
    known = np.isfinite(err)
    if not known.any():
        return f"demo {folder}: no orientation estimate on {len(err)} matched walking pedestrian steps"
    e = err[known]
    return (
        f"demo {folder}: body orientation error against the walking direction, real-model keypoints: median "
        f"{np.median(e):.1f}°, p90 {np.percentile(e, 90):.1f}°, within 45° {np.mean(e <= 45):.0%}, reversed (> 135°) "
        f"{np.mean(e > 135):.0%}; coverage {known.mean():.0%} of {len(err)} matched walking pedestrian steps"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m simulation.attention_eval", description=__doc__)
    ap.add_argument("--seed", type=int, action="append", help="scene seed (repeat for several; default 21 and 7)")
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument(
        "--demo", type=Path, default=None, help="score the demo scene's real-model keypoints in this folder"
    )
    args = ap.parse_args(argv)
    if args.demo is not None:
        print(demo_orientation(args.demo))
        return
    for seed in args.seed or [21, 7]:
        t0 = time.process_time()
        report = evaluate_attention(seed, args.seconds)
        print(report.markdown())
        print(f"({time.process_time() - t0:.0f} s CPU)\n")


if __name__ == "__main__":
    main()
