"""Calibration accuracy figures for docs/calibration.md (all synthetic except the chessboard).

1. Plan-position error of the homography and of the camera pose (solvePnP + LM with the known
   intrinsics) fitted from the same clicked pairs with pixel noise, for a pinhole and a fisheye
   camera on an 8 m pole (per-cell RMS over noise draws), which of the two the automatic choice
   took, and the error map PNGs docs/img/calibration-error-map-{pinhole,fisheye}.png (homography)
   and docs/img/calibration-error-map-pose-{pinhole,fisheye}.png (pose).
2. Plumb-line recovery: how close the distortion fitted from traced straight lines comes to
   the true one, over random sets of traces.
3. The chessboard photos of Debian's opencv-doc against the published left_intrinsics.yml.

    .venv/bin/python bench/calibration_accuracy.py [--trials 20] [--no-png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from core.geometry import (
    CameraModel,
    GeometryError,
    calibrate_from_images,
    distort_points,
    load_intrinsics,
    undistort_points,
)
from core.geometry.accuracy import ErrorMap, compare_ground_models, render_error_map_png, view_of_area
from core.geometry.plumb_line import fit_plumb_line

ROOT = Path(__file__).resolve().parent.parent

W, H = 1920, 1080
POLE_M = (-4.0, -4.0, 8.0)  # 8 m up, 4 m back from the south-west corner of the area
DATA = Path("/usr/share/doc/opencv-doc/examples/data")


def cameras() -> dict[str, CameraModel]:
    f_fisheye = float(np.hypot(W, H) / 2 / np.radians(85.0))  # corners 85 degrees off-axis
    return {
        "pinhole": CameraModel.create(
            "pinhole", [[960, 0, W / 2], [0, 960, H / 2], [0, 0, 1]], [-0.3, 0.1, 0, 0, 0], (W, H)
        ),
        "fisheye": CameraModel.create(
            "fisheye", [[f_fisheye, 0, W / 2], [0, f_fisheye, H / 2], [0, 0, 1]], [0.02, -0.01, 0.002, -0.0005], (W, H)
        ),
    }


def layouts(size: float) -> dict[str, np.ndarray]:
    g = np.linspace(0.0, size, 4)
    grid = np.array([[a, b] for a in g for b in g])
    edge = np.linspace(0.0, size, 4)[:-1]
    perimeter = np.vstack(
        [
            np.column_stack([edge, 0 * edge]),
            np.column_stack([0 * edge + size, edge]),
            np.column_stack([size - edge, 0 * edge + size]),
            np.column_stack([0 * edge, size - edge]),
        ]
    )
    far = size * np.array([[1.0, 0.5], [0.5, 1.0], [0.75, 1.0], [1.0, 0.75]])
    return {"perimeter (12)": perimeter, "4x4 grid (16)": grid, "4x4 grid + 4 far (20)": np.vstack([grid, far])}


def _stats(m: ErrorMap) -> str:
    within = float(np.mean(m.valid <= 0.1)) * 100 if m.valid.size else float("nan")
    return f"{m.max_m:.3f} | {m.p95_m:.3f} | {m.rms_m:.3f} | {within:.0f} %"


def homography_table(trials: int, png: bool) -> None:
    print("## Plan-position error, homography vs camera pose (per-cell RMS over noise draws), metres\n")
    print(
        "Same clicks for both models; *≤ 0.1 m*: share of the calibrated area within 0.1 m; *pose chosen*: "
        "trials in which the automatic choice (F-test) took the pose.\n"
    )
    print(
        "| camera | area | pairs | σ (px) | H max | H p95 | H RMS | H ≤ 0.1 m | pose max | pose p95 | pose RMS "
        "| pose ≤ 0.1 m | chosen max | pose chosen |"
    )
    print("| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    written = []
    for name, cam in cameras().items():
        for size in (20.0, 30.0):
            area = np.array([[0, 0], [size, 0], [size, size], [0, size]], dtype=float)
            view = view_of_area(cam, POLE_M, area)
            for label, pairs in layouts(size).items():
                for noise in (1.0, 0.5):
                    try:
                        r = compare_ground_models(view, pairs, noise, trials, seed=0, spacing_m=0.25)
                    except GeometryError as exc:
                        print(f"| {name} | {size:.0f}×{size:.0f} m | {label} | {noise} | {exc} |")
                        continue
                    h, pose, chosen = r.maps["homography"], r.maps["pose"], r.maps["chosen"]
                    print(
                        f"| {name} | {size:.0f}×{size:.0f} m | {label} | {noise} | {_stats(h)} | {_stats(pose)} | "
                        f"{chosen.max_m:.3f} | {r.pose_chosen}/{r.n_trials} |"
                    )
                    if png and size == 30.0 and label.startswith("4x4 grid +") and noise == 1.0:
                        for model, m, suffix in (("homography", h, ""), ("camera pose", pose, "pose-")):
                            out = ROOT / "docs" / "img" / f"calibration-error-map-{suffix}{name}.png"
                            title = (
                                f"{name} {W}x{H} on an 8 m pole at (-4, -4) m, 30 x 30 m area, 20 pairs (dots)\n"
                                f"{model}; 1 px noise per axis: per-cell RMS of {trials} draws; "
                                "white: 0.1 m contour"
                            )
                            data = render_error_map_png(m, out, vmax_m=0.2, threshold_m=0.1, title=title)
                            written.append(f"wrote {out.relative_to(ROOT)} ({len(data) // 1024} KB)")
    print("\n" + "\n".join(written) + "\n")


def chord(cam: CameraModel, a: np.ndarray, b: np.ndarray, m: int) -> np.ndarray:
    """Raw pixels (m, 2) of the 3D segment between the rays through raw pixels a and b."""
    und = undistort_points(cam, np.array([a, b]))
    rays = np.column_stack([(und - cam.K[:2, 2]) / cam.fx, np.ones(2)])
    s = np.linspace(0.0, 1.0, 4000)[:, None]
    pts = (1 - s) * rays[0] + s * rays[1]
    if cam.kind == "pinhole":
        raw = distort_points(cam, pts[:, :2] / pts[:, 2:3] * cam.fx + cam.K[:2, 2])
    else:
        raw = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, cam.dist)[0]
        raw = np.asarray(raw, dtype=np.float64).reshape(-1, 2)
    w, h = cam.image_size
    raw = raw[(raw[:, 0] >= 0) & (raw[:, 0] <= w) & (raw[:, 1] >= 0) & (raw[:, 1] <= h)]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(raw, axis=0), axis=1))])
    return raw[np.searchsorted(arc, np.linspace(0.0, arc[-1], m)).clip(0, len(raw) - 1)]


def traces(cam: CameraModel, n: int, seed: int, noise: float = 0.5) -> list[np.ndarray]:
    """n traces from one image edge to another (the same generator as the unit tests)."""
    rng = np.random.default_rng(seed)
    w, h = cam.image_size
    out = []
    for i in range(n):
        sides = (i % 4, (i % 4 + 1 + int(rng.integers(0, 3))) % 4)
        ends = []
        for side in sides:
            t = rng.uniform(0.02, 0.98)
            ends.append(np.array([(t * w, 4.0), (w - 4.0, t * h), (t * w, h - 4.0), (4.0, t * h)][side]))
        line = chord(cam, ends[0], ends[1], 30)
        out.append(np.clip(line + rng.normal(0.0, noise, line.shape), 0, [w, h]))
    return out


def plumb_line_table(trials: int) -> None:
    print("## Plumb-line recovery (1280×720, traces of 30 points with 0.5 px noise, default options)\n")
    print("Median / 90th percentile over random trace sets of the largest error over the image.\n")
    print(
        "| camera | traces | undistortion error, whole image (px) | undistortion error, < 360 px from centre "
        "(px) | ray error, whole image (raw px) | straightness RMS before → after (px) | fits |"
    )
    print("| --- | ---: | --- | --- | --- | --- | ---: |")
    w, h = 1280, 720
    true = {
        "pinhole k1=-0.3 k2=0.08 f=800": CameraModel.create(
            "pinhole", [[800, 0, 640], [0, 800, 360], [0, 0, 1]], [-0.3, 0.08, 0, 0], (w, h)
        ),
        "fisheye f=500": CameraModel.create(
            "fisheye", [[500, 0, 640], [0, 500, 360], [0, 0, 1]], [0.02, -0.01, 0.002, -0.0005], (w, h)
        ),
    }
    u, v = np.meshgrid(np.linspace(0, w, 65), np.linspace(0, h, 37))
    grid = np.column_stack([u.ravel(), v.ravel()])
    central = np.linalg.norm(grid - [w / 2, h / 2], axis=1) < 360

    def cell(values: list[float], digits: int = 2) -> str:
        return f"{np.median(values):.{digits}f} / {np.percentile(values, 90):.{digits}f}"

    for name, cam in true.items():
        assert isinstance(cam, CameraModel)
        for n in (8, 12, 16):
            rows: list[tuple[float, ...]] = []
            for seed in range(trials):
                try:
                    fit = fit_plumb_line(traces(cam, n, seed), (w, h), cam.kind)
                except GeometryError:
                    continue
                est = undistort_points(fit.camera, grid)
                und = np.linalg.norm(est - undistort_points(cam, grid), axis=1)
                ray = np.linalg.norm(distort_points(cam, est) - grid, axis=1)
                rows.append((und.max(), und[central].max(), ray.max(), fit.rms_before_px, fit.rms_after_px))
            a = np.array(rows)
            print(
                f"| {name} | {n} | {cell(a[:, 0])} | {cell(a[:, 1])} | {cell(a[:, 2])} | "
                f"{a[:, 3].mean():.1f} → {a[:, 4].mean():.2f} | {len(a)}/{trials} |"
            )
    print()


def chessboard() -> None:
    files = sorted(DATA.glob("left[0-9][0-9].jpg"))
    try:
        published = load_intrinsics(DATA / "left_intrinsics.yml")
    except GeometryError:
        published = None
    if not files or published is None:
        print("opencv-doc sample photos not installed; skipping the chessboard check")
        return
    try:
        report = calibrate_from_images([cv2.imread(str(f)) for f in files], (9, 6), 0.025)
    except GeometryError as exc:
        print(f"chessboard calibration failed: {exc}")
        return
    ours = report.camera
    print(f"## Chessboard: {len(files)} photos, {len(report.used_views)} used, RMS {report.rms_px:.3f} px\n")
    print("| | ours | published | difference |")
    print("| --- | ---: | ---: | ---: |")
    for key, a, b in [
        ("fx", ours.fx, published.fx),
        ("fy", ours.fy, published.fy),
        ("cx", ours.principal_point[0], published.principal_point[0]),
        ("cy", ours.principal_point[1], published.principal_point[1]),
    ]:
        print(f"| {key} | {a:.2f} | {b:.2f} | {100 * (a - b) / b:+.2f} % |")
    print(f"\ndist ours {np.round(ours.dist, 4).tolist()}, published {np.round(published.dist, 4).tolist()}\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20, help="noise draws / trace sets per row")
    parser.add_argument("--no-png", action="store_true", help="do not rewrite docs/img/*.png")
    args = parser.parse_args()
    homography_table(args.trials, not args.no_png)
    plumb_line_table(args.trials)
    chessboard()


if __name__ == "__main__":
    main()
