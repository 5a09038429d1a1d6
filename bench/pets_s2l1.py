"""The app's pipeline on real footage scored against a public ground truth: PETS 2009 S2L1, View 001.

OpenCV's sample ``vtest.avi`` (Debian ``opencv-doc``) is PETS 2009 S2L1 View 001 (795 frames,
768×576). Its person annotations (A. Milan's boxes) and Tsai calibration are committed under
``simulation/data/pets2009_s2l1/`` (see ATTRIBUTION.md there). This command

1. detects with ``manage.py detect`` (the worker's perception code and settings), or reuses a
   detections file (``--detections PATH``: read when it exists, written there when it does not);
2. writes a one-camera site file whose camera is the Tsai calibration (K, an OpenCV lens fitted
   to kappa1, the exact ground homography; :mod:`simulation.pets.tsai`) and runs
   ``manage.py analyze`` on it (fusion, chunked tracking, smoothing: the analysis as a user runs it);
3. scores the pedestrian trajectories on the ground plane (PETS world metres) with a 1 m gate:
   MOTA, IDF1, precision, recall, id switches (CLEAR MOT), HOTA, the ground RMSE over matched
   pairs and the signed error along the line of sight by distance from the camera
   (:mod:`simulation.pets.score`, on the harness's own metrics);
4. checks that the annotation's frame numbers are the video's (mean best IoU of annotated boxes
   with detected person boxes at frame offsets -3..3);
5. as a diagnostic below the tracker, scores the detections of each frame projected alone
   (every detection its own id, so only precision, recall and ground error mean anything), once
   with the ground point the detector reports (COCO ankles) and once with its box's bottom centre
   (the convention of the annotation's boxes).

    .venv/bin/python bench/pets_s2l1.py [--detections /tmp/pets_s2l1/view001.detections.jsonl]
        [--gate 1.0] [--json] [--keep DIR]

Nothing here is tuned to this sequence: the pipeline runs with its defaults.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from core.fusion.mapping import mapping_from_site_camera  # noqa: E402
from core.perception import read_detections  # noqa: E402
from simulation.pets.groundtruth import ANNOTATIONS, load, read_boxes  # noqa: E402
from simulation.pets.score import PetsScores, frame_alignment, predictions_on_frames, score  # noqa: E402

VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
CAMERA = "view001"
DEFAULT_CACHE = Path(tempfile.gettempdir()) / "pets_s2l1" / f"{CAMERA}.detections.jsonl"

#: The outside probe's figures quoted in issue 15 (same sequence, 1 m gate), for the comparison line.
PROBE = {"mota": 0.864, "idf1": 0.745, "precision": 0.897, "recall": 0.981, "id_switches": 20, "rmse_m": 0.41}


def manage(*args: str) -> None:
    """Run ``manage.py`` with this interpreter; its output goes to stderr (stdout is the report)."""
    env = {**os.environ, "DJANGO_SETTINGS_MODULE": os.environ.get("DJANGO_SETTINGS_MODULE", "config.settings")}
    subprocess.run([sys.executable, str(REPO / "manage.py"), *args], check=True, env=env, stdout=sys.stderr, cwd=REPO)


def clip_fps(records: list[dict[str, Any]]) -> float:
    """The frame rate the detections were stamped with (``t = frame / fps``)."""
    later = [r for r in records if r["frame"] > 0 and r["t"] > 0]
    return float(np.median([r["frame"] / r["t"] for r in later])) if later else 10.0


def person_boxes(records: list[dict[str, Any]]) -> dict[int, np.ndarray]:
    """Video frame -> (M, 4) detected person boxes."""
    return {
        int(r["frame"]): np.array([o["box"] for o in r["objects"] if o["class"] == "person"], np.float64).reshape(-1, 4)
        for r in records
    }


def detection_level(
    records: list[dict[str, Any]],
    mapping: Any,
    source: str,
    gt: pd.DataFrame,
    camera_xy: npt.ArrayLike,
    n_frames: int,
    gate: float,
) -> PetsScores:
    """Each frame's person detections projected through ``mapping`` with no tracking, scored like tracks.

    ``source`` is ``"ground"`` (the record's ground point: the ankles' midpoint, or the box bottom
    when the ankles are not seen) or ``"box_bottom"`` (the bottom centre of the detector's box).
    """
    rows = []
    for r in records:
        for o in r["objects"]:
            if o["class"] == "person":
                x0, _, x1, y1 = o["box"]
                rows.append((int(r["frame"]), *(o["ground"] if source == "ground" else ((x0 + x1) / 2, y1))))
    table = pd.DataFrame(rows, columns=["frame", "u", "v"])
    xy = mapping.to_plan(table[["u", "v"]].to_numpy(np.float64))
    pred = pd.DataFrame({"frame": table["frame"], "track_id": np.arange(len(table)), "x": xy[:, 0], "y": xy[:, 1]})
    return score(gt, pred.dropna(), camera_xy, n_frames=n_frames, gate_m=gate)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Detect (or reuse), analyse and score; the figures as a dict."""
    detections: Path = args.detections
    timings: dict[str, float] = {}
    if not detections.exists():
        if not args.video.exists():
            raise SystemExit(f"{args.video} is missing (apt-get install opencv-doc) and {detections} does not exist.")
        detections.parent.mkdir(parents=True, exist_ok=True)
        t0 = time.monotonic()
        manage("detect", "--video", str(args.video), "--camera", CAMERA, "--out", str(detections))
        timings["detect_s"] = time.monotonic() - t0
    gt, camera = load()
    site: dict[str, Any] = {"name": "PETS 2009 S2L1 View 001", "cameras": [camera.site_camera(CAMERA)], "zones": []}
    with tempfile.TemporaryDirectory(prefix="pets-s2l1-") as tmp:
        out = Path(args.keep) if args.keep else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        (out / "site.json").write_text(json.dumps(site, indent=1))
        t0 = time.monotonic()
        manage("analyze", "--site", str(out / "site.json"), "--detections", f"{CAMERA}={detections}", "--out", str(out))
        timings["analyze_s"] = time.monotonic() - t0
        trajectories = pd.read_csv(out / "trajectories.csv")
    records: list[dict[str, Any]] = [dict(r) for r in read_detections(detections)]  # checked as read
    fps = clip_fps(records)
    n_frames = max(int(gt["frame"].max()), max(int(r["frame"]) for r in records)) + 1
    pred = predictions_on_frames(trajectories, fps)
    scores = score(gt, pred, camera.centre_m[:2], n_frames=n_frames, gate_m=args.gate)
    alignment = frame_alignment(read_boxes(ANNOTATIONS), person_boxes(records))
    mapping = mapping_from_site_camera(site["cameras"][0])
    per_frame = {
        source: detection_level(records, mapping, source, gt, camera.centre_m[:2], n_frames, args.gate)
        for source in ("ground", "box_bottom")
    }
    other = trajectories[trajectories["class"] != "person"]
    return {
        "sequence": "PETS 2009 S2L1 View 001 (vtest.avi)",
        "gate_m": args.gate,
        "frames": n_frames,
        "fps_of_clip": fps,
        "camera_centre_m": [round(float(v), 3) for v in camera.centre_m],
        "lens_fit_error_px": camera.lens_fit_error_px(),
        "scores": scores.as_dict(),
        "non_person_tracks": {str(k): int(v) for k, v in other.groupby("class")["track_id"].nunique().items()},
        "frame_alignment_mean_best_iou": alignment,
        "detections_projected_alone": {k: v.as_dict() for k, v in per_frame.items()},
        "timings_s": timings,
        "machine": f"{platform.node()} {platform.machine()}, {os.cpu_count()} CPUs",
        "date": time.strftime("%Y-%m-%d"),
    }


def table(result: dict[str, Any]) -> str:
    """The report as Markdown tables."""
    s = result["scores"]
    lines = [
        f"{result['sequence']}, full-view annotation, {result['frames']} frames, "
        f"{result['gate_m']:g} m gate on the ground; {s['gt_tracks']} true people, {s['pred_tracks']} person tracks",
        "",
        "| metric | this run | outside probe (issue 15) |",
        "|---|---|---|",
    ]
    for key, name, fmt in [
        ("mota", "MOTA", ".3f"),
        ("idf1", "IDF1", ".3f"),
        ("precision", "precision", ".3f"),
        ("recall", "recall", ".3f"),
        ("id_switches", "id switches", "d"),
        ("rmse_m", "ground RMSE (m)", ".3f"),
    ]:
        probe = PROBE.get(key)
        lines.append(f"| {name} | {s[key]:{fmt}} | {'' if probe is None else format(probe, fmt)} |")
    lines += [
        f"| TP / FP / FN (of {s['n_gt']}) | {s['tp']} / {s['fp']} / {s['fn']} | |",
        f"| mean ground error (m) | {s['mean_error_m']:.3f} | 0.36 |",
        f"| mean error along the line of sight (m, + = too far) | {s['along_m']:+.3f} | +0.28 |",
        f"| HOTA / DetA / AssA | {s['hota']['HOTA']:.3f} / {s['hota']['DetA']:.3f} / {s['hota']['AssA']:.3f} | |",
        "",
        "| distance from camera (m) | pairs | RMSE (m) | mean along sight (m) | RMS across (m) |",
        "|---|---|---|---|---|",
    ]
    for b in s["bins"]:
        lines.append(f"| {b['label']} | {b['n']} | {b['rmse_m']:.3f} | {b['along_m']:+.3f} | {b['across_rms_m']:.3f} |")
    lines += [
        "",
        "detections projected alone, no tracking (each its own id):",
        "",
        "| ground point | precision | recall | ground RMSE (m) | mean along sight (m) | along sight by distance (m) |",
        "|---|---|---|---|---|---|",
    ]
    for source, d in result["detections_projected_alone"].items():
        by_bin = ", ".join(f"{b['label']}: {b['along_m']:+.2f}" for b in d["bins"] if b["n"])
        lines.append(
            f"| {source} | {d['precision']:.3f} | {d['recall']:.3f} | {d['rmse_m']:.3f} | {d['along_m']:+.3f} "
            f"| {by_bin} |"
        )
    align = result["frame_alignment_mean_best_iou"]
    lines += [
        "",
        "frame alignment (mean best IoU, annotated vs detected boxes, by offset): "
        + ", ".join(f"{k:+d}: {v:.3f}" for k, v in align.items()),
        f"non-person tracks (not scored): {result['non_person_tracks'] or 'none'}; "
        f"lens fit error {result['lens_fit_error_px']:.4f} px; clip stamped at {result['fps_of_clip']:g} fps",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--video", type=Path, default=VTEST)
    ap.add_argument(
        "--detections", type=Path, default=DEFAULT_CACHE,
        help=f"detections file to reuse, written there first when missing (default {DEFAULT_CACHE})",
    )  # fmt: skip
    ap.add_argument("--gate", type=float, default=1.0, help="match gate on the ground, metres")
    ap.add_argument("--keep", type=Path, help="keep the site file and analyze's outputs in this folder")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    result = run(args)
    print(json.dumps(result, indent=1, default=float) if args.json else table(result))


if __name__ == "__main__":
    main()
