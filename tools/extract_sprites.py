#!/usr/bin/env python
"""Cut the demo scene's sprites of real people and vehicles into demo/assets/sprites/ (run once).

    .venv/bin/python tools/extract_sprites.py [--source-dir /usr/share/doc/opencv-doc]

Needs Debian's ``opencv-doc`` package (vtest.avi and a few documentation photos); the result is
committed, so rendering the demo does not. People: six walking cycles of ten frames from
vtest.avi (background subtraction inside CenterNet's person boxes, see
simulation/video/extract.py). Vehicles: GrabCut inside hand-picked rectangles of four photos
(see demo/assets/ATTRIBUTION.md for sources and licences). Writes PNG (BGRA) files and
``sprites.json`` (kind, view, facing, file names).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from core.perception.pipeline import PipelineConfig, load_models  # noqa: E402
from simulation.video.extract import cut_out, person_sprites  # noqa: E402

#: name: (file under the source dir, rectangle x, y, w, h, view, facing (+1: front towards +x),
#: erase the blue tracking box drawn on the tutorial image first).
VEHICLES = {
    "car_front_white": ("opencv4/html/meanshift_result.jpg", (145, 615, 160, 118), "front", 0, True),
    "car_front_blue": ("opencv4/html/camshift_result.jpg", (117, 304, 51, 40), "front", 0, False),
    "van_rear_white": ("examples/data/vtest.avi", (648, 40, 80, 62), "rear", 0, False),
    "car_side_silver": ("examples/text/scenetext01.jpg", (396, 418, 300, 170), "side", -1, False),
}


def erase_blue_lines(image: np.ndarray) -> np.ndarray:
    """Inpaint the pure-blue rectangle a tutorial drew over the photo."""
    b, g, r = (image[..., i].astype(int) for i in range(3))
    mask = cv2.dilate(((b - np.maximum(g, r)) > 60).astype(np.uint8) * 255, np.ones((3, 3), np.uint8))
    return cv2.inpaint(image, mask, 3, cv2.INPAINT_TELEA)


def read_image(path: Path) -> np.ndarray:
    if path.suffix == ".avi":
        capture = cv2.VideoCapture(str(path))
        ok, frame = capture.read()
        capture.release()
        if not ok:
            raise SystemExit(f"cannot read {path}")
        return frame
    image = cv2.imread(str(path))
    if image is None:
        raise SystemExit(f"cannot read {path}")
    return image


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source-dir", type=Path, default=Path("/usr/share/doc/opencv-doc"))
    ap.add_argument("--out", type=Path, default=ROOT / "demo" / "assets" / "sprites")
    args = ap.parse_args()
    video = args.source_dir / "examples" / "data" / "vtest.avi"
    capture = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    if not frames:
        raise SystemExit(f"cannot read {video}: install Debian's opencv-doc")
    models = load_models(PipelineConfig(pose=None, models_dir=ROOT / "models"))

    def detect(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        found = models.detector.detect(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
        person = found.classes == 0
        return found.boxes[person].astype(np.float64), found.scores[person].astype(np.float64)

    args.out.mkdir(parents=True, exist_ok=True)
    manifest: dict[str, list[dict[str, object]]] = {"people": [], "vehicles": []}
    for i, person in enumerate(person_sprites(frames, detect, n_people=6, cycle=10)):
        names = []
        for k, sprite in enumerate(person.frames):
            name = f"person{i}_{k}.png"
            cv2.imwrite(str(args.out / name), sprite, [cv2.IMWRITE_PNG_COMPRESSION, 9])
            names.append(name)
        manifest["people"].append(
            {"frames": names, "facing": person.facing, "source": "vtest.avi", "source_frames": person.source_frames}
        )
    for name, (rel, rect, view, facing, erase) in VEHICLES.items():
        image = read_image(args.source_dir / rel)
        if erase:
            image = erase_blue_lines(image)
        sprite = cut_out(image, rect)
        if sprite is None:
            raise SystemExit(f"{name}: GrabCut found nothing in {rect}")
        cv2.imwrite(str(args.out / f"{name}.png"), sprite, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        manifest["vehicles"].append(
            {"file": f"{name}.png", "view": view, "facing": facing, "source": Path(rel).name, "rect": list(rect)}
        )
    (args.out / "sprites.json").write_text(json.dumps(manifest, indent=1) + "\n")
    total = sum(p.stat().st_size for p in args.out.iterdir())
    print(
        f"wrote {len(manifest['people'])} people and {len(manifest['vehicles'])} vehicles to {args.out} "
        f"({total / 1e6:.2f} MB)"
    )


if __name__ == "__main__":
    main()
