"""Compare pipeline output with the truth of a generated scene.

Three levels are scored against the true road users inside the study area:

* each camera alone: its valid projected detections, per camera frame (truth at that frame's
  time stamp);
* fused observations: one per road user per slot after association, before tracking;
* tracks: the Trajectories table (after tracking, gap bridging and smoothing), per slot.

Reported: detection precision/recall/F1 (per camera, fused, tracks), position RMSE (m) and speed
RMSE (m/s) for pedestrians and vehicles, the mean IoU of vehicle footprints, CLEAR MOT (MOTA,
id switches, and switches per 10 true tracks), IDF1 and HOTA. See :mod:`.metrics` for the
matching rules (1 m for pedestrians, 2 m for vehicles).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from core.classes import PERSON
from core.fusion.associate import FusedObservations
from core.fusion.detections import DetectionTable
from core.fusion.footprint import rectangle_corners, rectangle_iou
from core.fusion.projection import PlanDetections
from core.geometry import points_in_polygon

from .metrics import DEFAULT_GATES, Frame, clear_mot, detection_scores, hota, idf1

FloatArray = np.ndarray


def truth_at(truth: pd.DataFrame, times: FloatArray, fps: float) -> pd.DataFrame:
    """True states at arbitrary times (linear interpolation between truth steps).

    Returns a DataFrame with ``q`` (index into ``times``), ``track_id``, ``class``, ``x``, ``y``,
    ``speed``, ``heading_deg``, ``length``, ``width`` for every road user present at both
    neighbouring steps.
    """
    s = np.asarray(times, np.float64) * fps
    i0 = np.floor(s).astype(np.int64)
    q = pd.DataFrame({"q": np.arange(s.size), "f0": i0, "a": s - i0})
    base = truth[["frame", "track_id", "class", "x", "y", "speed", "heading_deg", "length", "width"]]
    m0 = q.merge(base, left_on="f0", right_on="frame")
    nxt = base[["frame", "track_id", "x", "y", "speed"]].assign(frame=base["frame"] - 1)
    m = m0.merge(nxt, left_on=["f0", "track_id"], right_on=["frame", "track_id"], suffixes=("", "_1"))
    a = m["a"].to_numpy()
    out = pd.DataFrame(
        {
            "q": m["q"].to_numpy(),
            "track_id": m["track_id"].to_numpy(),
            "class": m["class"].to_numpy(),
            "x": m["x"].to_numpy() * (1 - a) + m["x_1"].to_numpy() * a,
            "y": m["y"].to_numpy() * (1 - a) + m["y_1"].to_numpy() * a,
            "speed": m["speed"].to_numpy() * (1 - a) + m["speed_1"].to_numpy() * a,
            "heading_deg": m["heading_deg"].to_numpy(),
            "length": m["length"].to_numpy(),
            "width": m["width"].to_numpy(),
        }
    )
    return out.sort_values(["q", "track_id"], kind="stable").reset_index(drop=True)


def _kind(cls: np.ndarray) -> np.ndarray:
    names = np.asarray(cls)
    vehicle: np.ndarray = np.not_equal(names, PERSON if names.dtype.kind in "iu" else "person")
    return vehicle.astype(np.int64)


def build_frames(
    gt: pd.DataFrame, pred: pd.DataFrame, n_frames: int, area: FloatArray
) -> tuple[list[Frame], list[pd.DataFrame], list[pd.DataFrame]]:
    """Per-frame problems from truth and predictions that both carry ``q`` (frame index 0..n-1),
    ``track_id``, ``class``, ``x``, ``y``. Also returns each frame's rows, for pairing."""
    gt = gt.sort_values("q", kind="stable")
    pred = pred.sort_values("q", kind="stable")
    gq, pq = gt["q"].to_numpy(), pred["q"].to_numpy()
    gb = np.searchsorted(gq, np.arange(n_frames + 1))
    pb = np.searchsorted(pq, np.arange(n_frames + 1))
    g_xy = gt[["x", "y"]].to_numpy()
    p_xy = pred[["x", "y"]].to_numpy()
    g_in = points_in_polygon(area, g_xy) if len(gt) else np.zeros(0, bool)
    p_in = points_in_polygon(area, p_xy) if len(pred) else np.zeros(0, bool)
    g_kind, p_kind = _kind(gt["class"].to_numpy()), _kind(pred["class"].to_numpy())
    g_id, p_id = gt["track_id"].to_numpy().astype(np.int64), pred["track_id"].to_numpy().astype(np.int64)
    frames = []
    g_rows = []
    p_rows = []
    for k in range(n_frames):
        a, b, c, d = gb[k], gb[k + 1], pb[k], pb[k + 1]
        frames.append(Frame(g_id[a:b], g_xy[a:b], g_kind[a:b], g_in[a:b], p_id[c:d], p_xy[c:d], p_kind[c:d], p_in[c:d]))
        g_rows.append(gt.iloc[a:b])
        p_rows.append(pred.iloc[c:d])
    return frames, g_rows, p_rows


@dataclass
class LevelReport:
    """Scores of one level (a camera, the fused observations, or the tracks)."""

    name: str
    precision: float
    recall: float
    f1: float
    rmse_person_m: float = float("nan")
    rmse_vehicle_m: float = float("nan")
    extra: dict[str, float] = field(default_factory=dict)


@dataclass
class Report:
    """All scores of one evaluation; :meth:`markdown` renders the tables of docs/accuracy.md."""

    levels: list[LevelReport]
    tracking: dict[str, float]
    scene: dict[str, Any]

    def level(self, name: str) -> LevelReport:
        """The level called ``name`` (a camera name, ``"fused"`` or ``"tracks"``)."""
        return next(lv for lv in self.levels if lv.name == name)

    def markdown(self) -> str:
        """Markdown tables of the report."""
        lines = ["| level | precision | recall | F1 | ped. RMSE (m) | veh. RMSE (m) |", "|---|---|---|---|---|---|"]
        for lv in self.levels:
            lines.append(
                f"| {lv.name} | {lv.precision:.3f} | {lv.recall:.3f} | {lv.f1:.3f} | "
                f"{lv.rmse_person_m:.3f} | {lv.rmse_vehicle_m:.3f} |"
            )
        lines += ["", "| tracking metric | value |", "|---|---|"]
        lines += [f"| {k} | {v:.3f} |" if isinstance(v, float) else f"| {k} | {v} |" for k, v in self.tracking.items()]
        return "\n".join(lines)


def _rmse(frames: list[Frame], pairs: list[tuple[int, int, int]], kind: int) -> float:
    errs = [frames[k].gt_xy[i] - frames[k].pr_xy[j] for k, i, j in pairs if frames[k].gt_kind[i] == kind]
    if not errs:
        return float("nan")
    e = np.array(errs)
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def _level(name: str, frames: list[Frame], gates: tuple[float, float]) -> LevelReport:
    s = detection_scores(frames, gates)
    return LevelReport(name, s.precision, s.recall, s.f1, _rmse(frames, s.pairs, 0), _rmse(frames, s.pairs, 1))


def evaluate(
    truth: pd.DataFrame,
    table: DetectionTable,
    plan: PlanDetections | None,
    fused: FusedObservations | None,
    trajectories: pd.DataFrame,
    area: FloatArray,
    *,
    fps: float = 15.0,
    gates: tuple[float, float] = DEFAULT_GATES,
) -> Report:
    """Score cameras, fused observations and tracks (see the module docstring).

    Args:
        truth: true trajectories (design.md columns) on the common clock at ``fps``.
        table: the detections that were fed to the pipeline.
        plan: their first-pass plan positions (None skips the per-camera levels).
        fused: the fused observations (None skips that level).
        trajectories: pipeline output (design.md columns; ``frame`` on the truth's grid).
        area: (M, 2) study-area polygon, plan metres.
    """
    levels: list[LevelReport] = []
    if plan is not None:
        for ci, name in enumerate(table.cameras):
            fr = np.nonzero(table.frame_camera == ci)[0]
            times = table.frame_t[fr]
            gt = truth_at(truth, times, fps)
            rows = np.nonzero((table.camera == ci) & plan.valid)[0]
            q = np.searchsorted(table.frame_number[fr], table.frame[rows])
            pred = pd.DataFrame(
                {
                    "q": q,
                    "track_id": np.arange(rows.size),
                    "class": table.cls[rows],
                    "x": plan.xy[rows, 0],
                    "y": plan.xy[rows, 1],
                }
            )
            frames, _, _ = build_frames(gt, pred, fr.size, area)
            levels.append(_level(name, frames, gates))
    if fused is not None and len(fused):
        slots = np.unique(fused.slot)
        q = np.searchsorted(slots, fused.slot)
        gt = truth_at(truth, fused.origin_s + slots / fused.rate_hz, fps)
        pred = pd.DataFrame(
            {"q": q, "track_id": np.arange(len(fused)), "class": fused.cls, "x": fused.xy[:, 0], "y": fused.xy[:, 1]}
        )
        frames, _, _ = build_frames(gt, pred, slots.size, area)
        levels.append(_level("fused", frames, gates))
    f0 = int(truth["frame"].min()) if len(truth) else 0
    n = int(truth["frame"].max()) - f0 + 1 if len(truth) else 0
    gt = truth.assign(q=truth["frame"] - f0)
    pred = trajectories.assign(q=trajectories["frame"] - f0)
    pred = pred[(pred["q"] >= 0) & (pred["q"] < n)]
    frames, g_rows, p_rows = build_frames(gt, pred, n, area)
    tracks = _level("tracks", frames, gates)
    mot = clear_mot(frames, gates)
    speed_err = []
    ious = []
    ga, pa = [], []
    for k, i, j in mot.pairs:
        g, p = g_rows[k].iloc[i], p_rows[k].iloc[j]
        speed_err.append(float(p["speed"] - g["speed"]))
        if g["class"] != "person":
            ga.append([g["x"], g["y"], np.radians(g["heading_deg"]), g["length"], g["width"]])
            h = p["heading_deg"]
            pa.append([p["x"], p["y"], np.radians(h if np.isfinite(h) else 0.0), p["length"], p["width"]])
    if ga:
        a, b = np.array(ga), np.array(pa)
        ious = rectangle_iou(
            rectangle_corners(a[:, :2], a[:, 2], a[:, 3], a[:, 4]),
            rectangle_corners(b[:, :2], b[:, 2], b[:, 3], b[:, 4]),
        ).tolist()
    inside = gt[points_in_polygon(area, gt[["x", "y"]].to_numpy())] if len(gt) else gt
    n_true = int(inside["track_id"].nunique()) if len(gt) else 0
    n_true_vehicles = int(inside.loc[inside["class"] != "person", "track_id"].nunique()) if len(gt) else 0
    h = hota(frames, gates)
    tracks.extra = {"speed_rmse_mps": float(np.sqrt(np.mean(np.square(speed_err)))) if speed_err else float("nan")}
    levels.append(tracks)
    tracking = {
        "MOTA": mot.mota,
        "IDF1": idf1(frames, gates),
        "HOTA": h["HOTA"],
        "DetA": h["DetA"],
        "AssA": h["AssA"],
        "id switches": mot.id_switches,
        "true tracks in area": n_true,
        "output tracks": int(trajectories["track_id"].nunique()) if len(trajectories) else 0,
        "id switches per 10 true tracks": 10.0 * mot.id_switches / max(n_true, 1),
        "vehicle id switches": mot.vehicle_id_switches,
        "true vehicle tracks in area": n_true_vehicles,
        "vehicle id switches per 10 true vehicle tracks": 10.0 * mot.vehicle_id_switches / max(n_true_vehicles, 1),
        "speed RMSE (m/s)": tracks.extra["speed_rmse_mps"],
        "mean vehicle footprint IoU": float(np.nanmean(ious)) if ious else float("nan"),
    }
    return Report(levels, tracking, {})
