"""Body orientation from real keypoints on real footage, against the walking direction of a public ground truth.

The harness scores the orientation on synthetic key points, and the demo's people are flat cut-outs; neither says
how the method (:func:`core.behaviour.orientation.estimate_orientation`) does on real people. PETS 2009 S2L1 View
001 (OpenCV's ``vtest.avi``, 795 frames at 7 fps) has real people walking across a campus and a public annotation
of where each one is on the ground (A. Milan's boxes, the Tsai calibration; ``simulation/data/pets2009_s2l1/``).
A person walking faces the way they walk, so the true walking direction is the reference:

1. the detections with their 17 keypoints (the worker's models, ``manage.py detect``; ``--detections PATH``
   reused when it exists, as ``bench/pets_s2l1.py`` writes it);
2. each annotated person's walking direction from the ground truth: the displacement from ``k`` frames before
   to ``k`` after (``--half-window``, default 3: ±0.43 s), where that is at least ``--min-speed`` (0.5 m/s:
   people standing or turning on the spot have no walking direction);
3. per frame, the person detections' ground points (the mapping of the site camera) matched to the annotated
   people within ``--gate`` (1 m; Hungarian on the distance);
4. the body heading of each matched detection (one camera, one frame: no fusion, no smoothing) and its error
   against the walking direction.

Reported: how many matched walking people got a heading (coverage), the median absolute error, the share within
45° and the share reversed (over 135°: the front taken for the back), all, for confidence ≥ 0.5, and for people
walking toward the camera (it sees their face) and away from it (their back).

    .venv/bin/python bench/pets_orientation.py [--detections /tmp/pets_s2l1/view001.detections.jsonl] [--json]

Nothing here is tuned to this sequence: the method runs with its defaults.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bench.pets_s2l1 import CAMERA, VTEST, manage  # noqa: E402
from core.behaviour.orientation import estimate_orientation  # noqa: E402
from core.fusion.mapping import mapping_from_site_camera  # noqa: E402
from core.perception import read_detections  # noqa: E402
from simulation.pets.groundtruth import load  # noqa: E402

DEFAULT_CACHE = Path(tempfile.gettempdir()) / "pets_s2l1" / f"{CAMERA}.detections.jsonl"


def walking_directions(gt: pd.DataFrame, half_window: int, fps: float, min_speed: float) -> pd.DataFrame:
    """``frame, track_id, x, y, walk_deg`` (plan degrees) of the annotated people walking at ``min_speed`` m/s
    or more over ``±half_window`` frames (rows where the annotation has both neighbours)."""
    out = []
    for _, one in gt.sort_values(["track_id", "frame"]).groupby("track_id"):
        by_frame = one.set_index("frame")[["x", "y"]]
        ahead = by_frame.reindex(by_frame.index + half_window).to_numpy()
        behind = by_frame.reindex(by_frame.index - half_window).to_numpy()
        d = ahead - behind
        speed = np.hypot(d[:, 0], d[:, 1]) * fps / (2 * half_window)
        ok = np.isfinite(speed) & (speed >= min_speed)
        part = one.iloc[np.flatnonzero(ok)][["frame", "track_id", "x", "y"]].copy()
        part["walk_deg"] = np.degrees(np.arctan2(d[ok, 1], d[ok, 0]))
        out.append(part)
    return (
        pd.concat(out, ignore_index=True) if out else pd.DataFrame(columns=["frame", "track_id", "x", "y", "walk_deg"])
    )


def matched_estimates(
    records: list[dict[str, Any]], mapping: Any, walking: pd.DataFrame, gate: float, camera_xy: np.ndarray
) -> pd.DataFrame:
    """Per matched walking person: ``walk_deg, body_deg, conf`` (NaN body where the keypoints gave none) and
    ``away`` (walking away from the camera at ``camera_xy``, plan metres: the camera sees their back)."""
    rows = []
    by_frame = {f: g for f, g in walking.groupby("frame")}
    for r in records:
        truth = by_frame.get(int(r["frame"]))
        people = [o for o in r["objects"] if o["class"] == "person" and o.get("keypoints")]
        if truth is None or not people:
            continue
        ground = np.array([o["ground"] for o in people], np.float64)
        xy = mapping.to_plan(ground)
        cost = np.hypot(xy[:, None, 0] - truth["x"].to_numpy()[None], xy[:, None, 1] - truth["y"].to_numpy()[None])
        cost = np.where(np.isfinite(cost), cost, 1e6)
        det, tru = linear_sum_assignment(cost)
        keep = cost[det, tru] <= gate
        det, tru = det[keep], tru[keep]
        if not det.size:
            continue
        est = estimate_orientation(
            mapping,
            np.array([people[i]["keypoints"] for i in det], np.float64),
            ground[det],
            np.array([people[i]["box"] for i in det], np.float64),
        )
        for j, i in enumerate(tru):
            walk = np.radians(float(truth["walk_deg"].iloc[i]))
            out_of_view = np.array([truth["x"].iloc[i], truth["y"].iloc[i]]) - camera_xy
            away = bool(np.cos(walk) * out_of_view[0] + np.sin(walk) * out_of_view[1] > 0)
            rows.append((float(truth["walk_deg"].iloc[i]), float(est.body_deg[j]), float(est.body_conf[j]), away))
    return pd.DataFrame(rows, columns=["walk_deg", "body_deg", "conf", "away"])


def summary(est: pd.DataFrame) -> dict[str, Any]:
    """Coverage and error figures of :func:`matched_estimates`' rows."""
    known = est.dropna(subset=["body_deg"])
    err = np.abs((known["body_deg"] - known["walk_deg"] + 180.0) % 360.0 - 180.0).to_numpy()

    def figures(e: np.ndarray) -> dict[str, Any]:
        return {
            "n": int(e.size),
            "median_abs_deg": round(float(np.median(e)), 1) if e.size else None,
            "within_45": round(float(np.mean(e <= 45.0)), 3) if e.size else None,
            "reversed_over_135": round(float(np.mean(e > 135.0)), 3) if e.size else None,
        }

    confident = known["conf"].to_numpy() >= 0.5
    away = known["away"].to_numpy(bool)
    return {
        "matched_walking": len(est),
        "coverage": round(len(known) / max(len(est), 1), 3),
        "all": figures(err),
        "confidence_at_least_0.5": figures(err[confident]),
        "walking_toward_the_camera": figures(err[~away]),
        "walking_away_from_it": figures(err[away]),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--detections", type=Path, default=DEFAULT_CACHE)
    parser.add_argument("--video", type=Path, default=VTEST)
    parser.add_argument("--gate", type=float, default=1.0, help="match radius on the ground, m")
    parser.add_argument("--half-window", type=int, default=3, help="frames each side for the walking direction")
    parser.add_argument("--min-speed", type=float, default=0.5, help="walking at least this, m/s")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if not args.detections.exists():
        if not args.video.exists():
            raise SystemExit(
                f"{args.video} is missing (apt-get install opencv-doc) and {args.detections} does not exist."
            )
        args.detections.parent.mkdir(parents=True, exist_ok=True)
        manage("detect", "--video", str(args.video), "--camera", CAMERA, "--out", str(args.detections))
    records = [dict(r) for r in read_detections(args.detections)]
    later = [r for r in records if r["frame"] > 0 and r["t"] > 0]
    fps = float(np.median([r["frame"] / r["t"] for r in later]))
    gt, camera = load()
    mapping = mapping_from_site_camera(camera.site_camera(CAMERA))
    walking = walking_directions(gt, args.half_window, fps, args.min_speed)
    camera_xy = np.asarray(camera.centre_m, np.float64)[:2]
    result = summary(matched_estimates(records, mapping, walking, args.gate, camera_xy))
    result |= {"sequence": "PETS 2009 S2L1 View 001 (vtest.avi)", "fps": round(fps, 3), "gate_m": args.gate}
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(f"{result['sequence']}: {result['matched_walking']} matched walking people (frames × people)")
    print(f"body heading from the key points for {result['coverage']:.1%} of them")
    print("| estimates | n | median abs error (deg) | within 45° | reversed (> 135°) |")
    print("| --- | --- | --- | --- | --- |")
    for name in ("all", "confidence_at_least_0.5", "walking_toward_the_camera", "walking_away_from_it"):
        f = result[name]
        cells = (name.replace("_", " "), f["n"], f["median_abs_deg"], f["within_45"], f["reversed_over_135"])
        print("| " + " | ".join(map(str, cells)) + " |")


if __name__ == "__main__":
    main()
