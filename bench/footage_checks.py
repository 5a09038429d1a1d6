"""Footage checks on variants of the demo render (issue 20 items 2–3; docs/footage-checks.md).

1. **Moved cameras.** Each demo camera turned on its pole by a known small rotation (an image homography of its
   *undistorted* picture, ``K R K⁻¹``-like: a rotation about the centre plus a shift, 1–10 px), applied to every
   raw frame through its lens model (raw → undistorted → H → raw, ``cv2.remap``), written as a clip and checked
   against the unmodified clip's middle frame (the calibration frame) by ``core.perception.camera_motion``: the
   homography's error at the study-area corners (px), the shift found against the true one, and the calibration
   carried over (pairs through the estimated homography, re-fitted by ``core.geometry.pose.fit_ground_model``,
   the calibration's own fitting) against the original carried exactly (m, over a grid of the study area). The
   unmodified clips must not be flagged.
2. **Picture quality.** cam1 darkened (× 0.15) from 8 to 16 s and blurred (Gaussian σ 2.5 px, rain on the lens)
   from 16 s to the end; the windows of ``core.perception.image_quality`` (4 s here: the demo lasts 24 s) flagged
   against the truth, and the unmodified clips' windows (none flagged). With ``--detect``: the detector's
   image-level recall (``simulation.video.recall``) on the variant's frames of each period against the unmodified
   clip's stored detections.

    .venv/bin/python bench/footage_checks.py --demo /tmp/demo2 [--out var/footage-bench] [--detect]

``--demo`` is a rendered demo (``python -m simulation.video --out DIR``: clips, site.json, clips.json); it is
only read (the variants go to ``--out``).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from core.geometry import CameraModel
from core.geometry.camera import distort_points, undistort_points
from core.geometry.homography import image_to_plan, plan_to_image
from core.geometry.pose import fit_ground_model
from core.perception.camera_motion import (
    carry_over_points,
    check_clip_motion,
    displacement_px,
    homography_distance_px,
)
from core.perception.image_quality import QualitySettings, assess_quality, measure_video
from core.perception.video import FrameSource

#: (dx px, dy px, rotation degrees) of the undistorted picture: a camera bumped on its pole.
MOVES = [(1.0, 0.0, 0.0), (0.0, -2.0, 0.0), (3.0, 2.0, 0.0), (0.0, 0.0, 0.3), (-4.0, 3.0, 0.4), (7.0, -2.0, 0.0),
         (0.0, 0.0, 1.0), (10.0, 0.0, 0.0)]  # fmt: skip
DARK = (80, 160)  # frames darkened (8–16 s at 10 fps)
BLUR = (160, 10**9)  # frames blurred (16 s to the end)
WINDOW_S = 4.0


def lens_of(camera: dict[str, Any]) -> CameraModel:
    return CameraModel.create(camera["model"], camera["K"], camera["dist"], tuple(camera["image_size"]))


def undistort_image(lens: CameraModel, frame: np.ndarray) -> np.ndarray:
    """The frame as an ideal pinhole with the same K sees it (the workbench's rule)."""
    K, dist = np.asarray(lens.K), np.asarray(lens.dist)
    if lens.kind == "fisheye":
        return np.asarray(cv2.fisheye.undistortImage(frame, K, dist, Knew=K))
    return np.asarray(cv2.undistort(frame, K, dist))


def motion(size: tuple[int, int], dx: float, dy: float, deg: float) -> np.ndarray:
    width, height = size
    affine = cv2.getRotationMatrix2D((width / 2, height / 2), deg, 1.0)
    affine[0, 2] += dx
    affine[1, 2] += dy
    return np.vstack([affine, [0.0, 0.0, 1.0]])


def lens_remap(lens: CameraModel, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap`` maps giving, for each raw pixel of the moved camera, the raw pixel of the original frame that
    shows the same ray: raw → undistorted → H⁻¹ → raw."""
    width, height = (int(v) for v in lens.image_size)
    grid = np.stack(np.meshgrid(np.arange(width), np.arange(height)), axis=-1).reshape(-1, 2).astype(np.float64)
    und = undistort_points(lens, grid)
    Hi = np.linalg.inv(H)
    w = und @ Hi[2, :2] + Hi[2, 2]
    back = (und @ Hi[:2, :2].T + Hi[:2, 2]) / w[:, None]
    src = distort_points(lens, back)
    src[~np.all(np.isfinite(src), axis=1)] = -1
    maps = src.reshape(height, width, 2).astype(np.float32)
    return maps[..., 0], maps[..., 1]


def write_variant(source: Path, target: Path, change: Callable[[int, np.ndarray], np.ndarray]) -> Path:
    capture = cv2.VideoCapture(str(source))
    fps = capture.get(cv2.CAP_PROP_FPS)
    writer = None
    index = 0
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        out = change(index, frame)
        if writer is None:
            writer = cv2.VideoWriter(str(target), cv2.VideoWriter.fourcc(*"MJPG"), fps, (out.shape[1], out.shape[0]))
            writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
        writer.write(out)
        index += 1
    capture.release()
    assert writer is not None
    writer.release()
    return target


def raw_path(lens: CameraModel) -> bool:
    """A fisheye is compared on its raw frames (its undistorted picture is stretched beyond use at the edges);
    a pinhole on its undistorted frames (ECC refines). The service's rule too (video_ingest.footage)."""
    return lens.kind == "fisheye"


def clip_motion(path: Path, reference: np.ndarray, lens: CameraModel, points: np.ndarray, H_plan: np.ndarray) -> Any:
    """``reference`` and ``points`` as :func:`raw_path` wants them (raw or undistorted)."""
    with FrameSource(path) as source:
        frame_count, fps = source.declared, source.fps
    raw = raw_path(lens)

    def read(index: int) -> np.ndarray | None:
        with FrameSource(path, frames=[index]) as source:
            got = next(iter(source.read()), None)
        if got is None:
            return None
        return got[1] if raw else undistort_image(lens, got[1])

    return check_clip_motion(
        reference,
        read,
        frame_count=frame_count,
        fps=fps,
        points=points,
        to_plan=lambda p: image_to_plan(lens if raw else None, H_plan, p),
        lens=lens if raw else None,
    )


def study_area(camera: dict[str, Any]) -> np.ndarray:
    """Raw px of the study area's corners (the demo's ROI), else the pairs' image points."""
    if camera.get("roi"):
        return np.asarray(camera["roi"], dtype=np.float64)
    return np.asarray([p["image"] for p in camera["point_pairs"]], dtype=np.float64)


def moved_cameras(
    demo: Path, out: Path, site: dict[str, Any], clips: dict[str, Any], names: list[str]
) -> list[dict[str, Any]]:
    rows = []
    for camera in site["cameras"]:
        name, lens = camera["name"], lens_of(camera)
        clip = demo / clips[name]["file"]
        with FrameSource(clip) as source:
            middle = source.declared // 2
        if names and name not in names:
            continue
        raw = raw_path(lens)
        with FrameSource(clip, frames=[middle]) as source:
            frame = next(iter(source.read()))[1]
            reference = frame if raw else undistort_image(lens, frame)
        points = study_area(camera) if raw else undistort_points(lens, study_area(camera))
        points = points[np.all(np.isfinite(points), axis=1)]
        measured_in = lens if raw else None  # the lens the shifts are measured through
        H_plan = np.asarray(camera["H"], dtype=np.float64)
        pairs_img = np.asarray([p["image"] for p in camera["point_pairs"]], dtype=np.float64)
        pairs_plan = np.asarray([p["plan"] for p in camera["point_pairs"]], dtype=np.float64)
        t0 = time.time()
        still = clip_motion(clip, reference, lens, points, H_plan)
        rows.append({"camera": name, "move": "none", "true_px": 0.0, "verdict": still.verdict,
                     "found_px": still.shift_px, "error_px": still.shift_px, "carry_m": None, "stale_m": None,
                     "seconds": time.time() - t0})  # fmt: skip
        print(f"{name} unmodified: {still.verdict}, {still.shift_px:.3f} px")
        # A grid of plan points over the study area (where the pairs are), through the old calibration to raw px.
        lo, hi = pairs_plan.min(axis=0), pairs_plan.max(axis=0)
        grid = np.array([[x, y] for x in np.linspace(lo[0], hi[0], 9) for y in np.linspace(lo[1], hi[1], 9)])
        raw_grid = plan_to_image(lens, H_plan, grid)
        ok = np.all(np.isfinite(raw_grid), axis=1)
        size = tuple(int(v) for v in camera["image_size"])
        ok &= (raw_grid[:, 0] >= 0) & (raw_grid[:, 1] >= 0) & (raw_grid[:, 0] < size[0]) & (raw_grid[:, 1] < size[1])
        grid, raw_grid = grid[ok], raw_grid[ok]
        for dx, dy, deg in MOVES:
            truth = motion(size, dx, dy, deg)
            map_x, map_y = lens_remap(lens, truth)
            target = out / f"{name}-moved-{dx:g}-{dy:g}-{deg:g}.avi"
            write_variant(
                clip,
                target,
                lambda i, f, mx=map_x, my=map_y: cv2.remap(f, mx, my, cv2.INTER_LINEAR, cv2.BORDER_REPLICATE),
            )
            t0 = time.time()
            report = clip_motion(target, reference, lens, points, H_plan)
            seconds = time.time() - t0
            H = report.segments[0].H if report.segments else None
            true_px = displacement_px(truth, points, measured_in)
            row = {"camera": name, "move": f"{dx:+g},{dy:+g} px {deg:+g}°", "true_px": true_px,
                   "verdict": report.verdict, "found_px": report.shift_px, "seconds": seconds,
                   "error_px": homography_distance_px(H, truth, points, measured_in) if H is not None else None,
                   "shift_m": report.shift_m}  # fmt: skip
            if H is not None:
                carried = carry_over_points(H, pairs_img, lens)
                keep = np.all(np.isfinite(carried), axis=1)
                fit = fit_ground_model(carried[keep], pairs_plan[keep], lens)
                seen = distort_points(lens, _apply(truth, undistort_points(lens, raw_grid)))
                new_plan = image_to_plan(lens, fit.H, seen) if fit.H is not None else np.full_like(grid, np.nan)
                row["carry_m"] = float(np.nanmax(np.linalg.norm(new_plan - grid, axis=1)))
                row["stale_m"] = float(np.nanmax(np.linalg.norm(image_to_plan(lens, H_plan, seen) - grid, axis=1)))
                row["model"] = fit.model
            rows.append(row)
            print(
                f"{name} {row['move']}: {report.verdict}, true {true_px:.2f} px found {report.shift_px or 0:.2f} px, "
                f"H error {row['error_px'] or float('nan'):.3f} px, carried {row.get('carry_m', float('nan')):.3f} m "
                f"(stale {row.get('stale_m', float('nan')):.3f} m), {seconds:.1f} s"
            )
            target.unlink()
    return rows


def _apply(H: np.ndarray, pts: np.ndarray) -> np.ndarray:
    w = pts @ H[2, :2] + H[2, 2]
    return (pts @ H[:2, :2].T + H[:2, 2]) / w[:, None]


def quality(demo: Path, out: Path, site: dict[str, Any], clips: dict[str, Any], detect: bool) -> dict[str, Any]:
    settings = QualitySettings(window_s=WINDOW_S)
    result: dict[str, Any] = {"unmodified": {}}
    for camera in site["cameras"]:
        stats, fps = measure_video(demo / clips[camera["name"]]["file"])
        report = assess_quality(stats, fps=fps, settings=settings)
        result["unmodified"][camera["name"]] = [w.reasons for w in report.windows]
        print(f"{camera['name']} unmodified: {sum(not w.usable for w in report.windows)} of {len(report.windows)} "
              "windows flagged")  # fmt: skip

    def change(i: int, frame: np.ndarray) -> np.ndarray:
        if DARK[0] <= i < DARK[1]:
            return (frame * 0.15).astype(np.uint8)
        if BLUR[0] <= i < BLUR[1]:
            return np.asarray(cv2.GaussianBlur(frame, (0, 0), 2.5))
        return frame

    variant = write_variant(demo / clips["cam1"]["file"], out / "cam1-dark-blur.avi", change)
    stats, fps = measure_video(variant)
    report = assess_quality(stats, fps=fps, settings=settings)
    result["variant"] = [
        {"start_s": w.start_s, "end_s": w.end_s, "usable": w.usable, "reasons": w.reasons,
         "luma": w.luma, "sharpness_ratio": w.sharpness_ratio}
        for w in report.windows
    ]  # fmt: skip
    for w in report.windows:
        print(f"cam1 variant {w.start_s:4.0f}–{w.end_s:4.0f} s: {'usable' if w.usable else '; '.join(w.reasons)}")
    if detect:
        result["recall"] = recall_drop(demo, variant, site, clips)
    return result


def recall_drop(demo: Path, variant: Path, site: dict[str, Any], clips: dict[str, Any]) -> list[dict[str, Any]]:
    """Image-level recall of the production detector on the variant against the unmodified clip, per period."""
    from core.perception import PipelineConfig, detect_clip, read_detections
    from simulation.video.recall import camera_recall
    from simulation.video.scene import States, VideoSceneConfig, render_scene

    copy = variant.parent / "demo"
    if not copy.exists():
        shutil.copytree(demo, copy)
    scene = render_scene(copy, VideoSceneConfig(), reuse_clips=True)  # the scene's truth (clips kept)
    rig = next(r for r in scene.rigs if r.name == "cam1")
    states = States.of(scene.population)
    roi = next(c["roi"] for c in site["cameras"] if c["name"] == "cam1")
    config = PipelineConfig(models_dir=Path(__file__).resolve().parent.parent / "models")
    t0 = time.time()
    found = list(detect_clip(variant, "cam1", rois=[roi], t_offset=clips["cam1"]["start_offset_s"], config=config))
    print(f"detected the variant in {time.time() - t0:.0f} s")
    original = list(read_detections(demo / "cam1.jsonl"))
    rows = []
    for label, (a, b) in (("as rendered", (0, DARK[0])), ("darkened", DARK), ("blurred", (BLUR[0], 10**9))):
        pick = [r for r in original if a <= r["frame"] < b], [r for r in found if a <= r["frame"] < b]
        before, after = (camera_recall(rig, scene.population, states, recs) for recs in pick)
        row = {"period": label, "frames": [a, min(b, len(original))], "people_before": before.rate("person"),
               "people_after": after.rate("person"), "vehicles_before": before.rate("vehicle"),
               "vehicles_after": after.rate("vehicle")}  # fmt: skip
        rows.append(row)
        print(f"recall {label}: people {row['people_before']:.2f} → {row['people_after']:.2f}, vehicles "
              f"{row['vehicles_before']:.2f} → {row['vehicles_after']:.2f}")  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--demo", type=Path, default=Path("/tmp/demo2"))
    ap.add_argument("--out", type=Path, default=Path("var/footage-bench"))
    ap.add_argument("--detect", action="store_true", help="also measure the detector's recall drop (slow)")
    ap.add_argument("--skip-motion", action="store_true")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--cameras", default="", help="comma-separated cameras for the moved-camera part (all)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    site = json.loads((args.demo / "site.json").read_text())
    clips = json.loads((args.demo / "clips.json").read_text())
    result: dict[str, Any] = {}
    if not args.skip_motion:
        names = [n for n in args.cameras.split(",") if n]
        result["motion"] = moved_cameras(args.demo, args.out, site, clips, names)
    if not args.skip_quality:
        result["quality"] = quality(args.demo, args.out, site, clips, args.detect)
    (args.out / "footage-checks.json").write_text(json.dumps(result, indent=1, default=float))
    print(f"wrote {args.out / 'footage-checks.json'}")


if __name__ == "__main__":
    main()
