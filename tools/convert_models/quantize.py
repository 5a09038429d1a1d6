"""Derive ``models/nanodet-int8.onnx`` from the committed ``models/nanodet.onnx`` and write its manifest entry.

Runs in the project's virtualenv (onnxruntime, numpy, OpenCV and the ``onnx`` development
dependency; no TensorFlow), after ``convert.sh nanodet`` or on the committed file:

    .venv/bin/python tools/convert_models/quantize.py [--models-dir models] [--frames 20]

What it does, in order:

1. checks ``nanodet.onnx`` against its manifest sha256 (the source of the derived file);
2. frees the input's H and W (NanoDet's graph is fully convolutional and its PAN resizes by
   *scales* of 2 and ½ in the ONNX graph, so any H, W that are multiples of 32 work; the manifest
   entry keeps 416 × 416 as ``preprocess.input_size``, the model's design size);
3. static int8 quantisation with onnxruntime (QDQ format, per-channel int8 weights, uint8
   activations, convolutions only, MinMax calibration). The calibration inputs are what the stage
   feeds the model: Debian's vtest.avi (``opencv-doc``), every 40th frame, at its own 768 × 576
   and scaled to 1280 × 720, cut into the views the pipeline runs (the whole frame, 2 × 1 and
   3 × 2 overlapping tiles), letterboxed and normalised by the adapter's own code;
4. verifies the result with onnxruntime: the six GFL outputs at 416 × 416 and at 736 × 416, and
   how many of the fp32 model's people (score ≥ 0.4) on the calibration views the int8 model also
   finds (IoU ≥ 0.5); refuses to write the entry below 90 %;
5. writes (or replaces) the ``nanodet-int8`` entry of ``models/manifest.json``.

Why int8 for NanoDet and not the others (docs/perception.md, *int8 NanoDet*): on this CPU
(AVX-512 VNNI) onnxruntime runs the quantised NanoDet-g 1.9 × faster on one thread than the fp32
graph, with the same people found on the annotated vtest frames; MoveNet Lightning quantised the
same way is slower and moves keypoints by up to a whole crop, and CenterNet's int8 (QOperator)
was slower and lost a fifth of the people.

The output is reproducible on the same onnxruntime and CPU family (two runs here gave the same
bytes); another CPU may compute the calibration activations in a different order of float
operations, giving slightly different scales and so a new sha256 — commit it with the file.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from core.perception.detectors import NANODET_DEFAULTS  # noqa: E402
from core.perception.geometry import box_iou, letterbox  # noqa: E402
from core.perception.nanodet import decode_nanodet  # noqa: E402
from core.perception.tiles import view_rects  # noqa: E402

VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
SOURCE, TARGET = "nanodet", "nanodet-int8"
DESIGN_SIZE = (416, 416)  # (width, height)
CALIBRATION_SIZES = ((768, 576), (1280, 720))
CALIBRATION_VIEWS = (None, (2, 1), (3, 2))  # the whole frame, then tiles (columns, rows), overlap 0.2


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def calibration_images(frames: int) -> list[np.ndarray]:
    """RGB uint8 views (h, w, 3): every 40th vtest frame at each calibration size, cut into each view layout."""
    capture = cv2.VideoCapture(str(VTEST))
    if not capture.isOpened():
        sys.exit(f"{VTEST} is missing: apt-get install opencv-doc")
    images: list[np.ndarray] = []
    index = taken = 0
    while taken < frames:
        ok, frame = capture.read()
        if not ok:
            break
        if index % 40 == 0:
            taken += 1
            for width, height in CALIBRATION_SIZES:
                rgb = cv2.cvtColor(cv2.resize(frame, (width, height), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
                for tiles in CALIBRATION_VIEWS:
                    for (x1, y1, x2, y2), _ in view_rects((0, 0, width, height), tiles, 0.2, False):
                        images.append(np.ascontiguousarray(rgb[y1:y2, x1:x2]))
        index += 1
    return images


def model_input(image: np.ndarray, size: tuple[int, int] = DESIGN_SIZE) -> tuple[np.ndarray, Any]:
    """The adapter's own letterbox and normalisation → ((1, 3, H, W) float32, the source→input transform)."""
    canvas, transform = letterbox(image, size, pad_value=NANODET_DEFAULTS.pad_value, center=NANODET_DEFAULTS.center)
    return NANODET_DEFAULTS.tensor(canvas), transform


def free_spatial_axes(source: Path, target: Path) -> str:
    """Copy of ``source`` with the input's H and W named ``height``/``width`` (inferred shapes dropped)."""
    import onnx

    model = onnx.load(str(source))
    dims = model.graph.input[0].type.tensor_type.shape.dim
    dims[2].dim_param, dims[3].dim_param = "height", "width"
    del model.graph.value_info[:]  # shapes inferred at 416² no longer hold
    onnx.save(model, str(target))
    return str(model.graph.input[0].name)


def quantise(free: Path, target: Path, input_name: str, images: list[np.ndarray]) -> None:
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.items = (({input_name: model_input(image)[0]}) for image in images)

        def get_next(self) -> dict[str, np.ndarray] | None:
            return next(self.items, None)

    prepared = free.with_suffix(".pre.onnx")
    quant_pre_process(str(free), str(prepared), skip_symbolic_shape=True)
    quantize_static(
        str(prepared), str(target), Reader(), quant_format=QuantFormat.QDQ, per_channel=True,
        op_types_to_quantize=["Conv"], activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
    )  # fmt: skip


def people(session: Any, input_name: str, image: np.ndarray, min_score: float) -> np.ndarray:
    """(N, 4) person boxes (input pixels) the model finds in ``image`` at 416²."""
    tensor, _ = model_input(image)
    boxes, _, classes = decode_nanodet(session.run(None, {input_name: tensor}), *DESIGN_SIZE, min_score)
    return boxes[classes == 0]


def verify(fp32: Path, int8: Path, input_name: str, images: list[np.ndarray]) -> tuple[int, int]:
    """Check the int8 outputs' layout at two sizes; (fp32 people also found by int8, fp32 people)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    reference = ort.InferenceSession(str(fp32), options, providers=["CPUExecutionProvider"])
    quantised = ort.InferenceSession(str(int8), options, providers=["CPUExecutionProvider"])
    for width, height in (DESIGN_SIZE, (736, 416)):
        shapes = sorted(o.shape for o in quantised.run(None, {input_name: np.zeros((1, 3, height, width), np.float32)}))
        cells = [(height // s) * (width // s) for s in (32, 16, 8)]
        expected = sorted([(1, n, c) for n in cells for c in (80, 44)])
        if shapes != expected:
            sys.exit(f"{int8.name} at {width}×{height}: outputs {shapes}, expected {expected}")
        print(f"  {int8.name} at {width}×{height}: outputs {shapes}")
    found = total = 0
    for image in images:
        ref, cand = people(reference, input_name, image, 0.4), people(quantised, input_name, image, 0.4)
        total += len(ref)
        if len(ref) and len(cand):
            found += int((box_iou(ref, cand).max(axis=1) >= 0.5).sum())
    return found, total


def manifest_entry(source: dict[str, Any], path: Path, frames: int, agreement: tuple[int, int]) -> dict[str, Any]:
    import onnxruntime as ort

    entry = json.loads(json.dumps(source))  # a deep copy: inputs/outputs layouts, licence
    entry.update(
        name=TARGET, file=path.name, sha256=sha256(path), bytes=path.stat().st_size,
        task="COCO-80 object detection (int8)", precision="int8",
        preprocess={"input_size": list(DESIGN_SIZE)},
    )  # fmt: skip
    entry["source"] = {
        "derived_from": SOURCE,
        "derived_from_sha256": source["sha256"],
        "tool": "tools/convert_models/quantize.py",
        "upstream": source["source"]["upstream"],
        "original": source["source"],
    }
    entry["conversion"] = {
        "onnxruntime": ort.__version__,
        "method": "free input H/W, then onnxruntime quantize_static: QDQ, per-channel QInt8 weights, QUInt8 "
        "activations, Conv only, MinMax calibration",
        "calibration": f"vtest.avi (Debian opencv-doc), every 40th of the first {40 * frames} frames, at "
        + " and ".join(f"{w}×{h}" for w, h in CALIBRATION_SIZES)
        + ", as the whole frame and 2×1 and 3×2 overlapping tiles, letterboxed to 416² by the adapter",
        "agreement": f"{agreement[0]}/{agreement[1]} of the fp32 model's people (score ≥ 0.4) on the calibration "
        "views found by the int8 model at IoU ≥ 0.5",
    }
    entry["inputs"][0]["shape"] = [1, 3, -1, -1]
    entry["inputs"][0]["layout"] = entry["inputs"][0]["layout"].replace(
        "416 × 416", "H and W free, multiples of 32 (416 × 416 is the design size and the default input_size)"
    )
    return entry


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--models-dir", type=Path, default=REPO / "models")
    parser.add_argument("--frames", type=int, default=20, help="vtest frames for calibration (every 40th)")
    args = parser.parse_args()
    manifest_path = args.models_dir / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    entries = {e["name"]: e for e in manifest["models"]}
    source = entries[SOURCE]
    fp32 = args.models_dir / source["file"]
    if sha256(fp32) != source["sha256"]:
        sys.exit(f"{fp32} does not match its manifest sha256; restore it (git checkout models/) first")
    images = calibration_images(args.frames)
    print(f"== {len(images)} calibration views from {args.frames} vtest frames")
    target = args.models_dir / f"{TARGET}.onnx"
    with tempfile.TemporaryDirectory(prefix="quantize-") as work:
        free = Path(work) / "nanodet-free.onnx"
        input_name = free_spatial_axes(fp32, free)
        quantised = Path(work) / target.name
        quantise(free, quantised, input_name, images)
        found, total = verify(fp32, quantised, input_name, images)
        print(f"  int8 finds {found}/{total} of the fp32 model's people")
        if found < 0.9 * total:
            sys.exit("the int8 model loses more than a tenth of the people; not written")
        target.write_bytes(quantised.read_bytes())
    entry = manifest_entry(source, target, args.frames, (found, total))
    entries[TARGET] = entry
    manifest["models"] = list(entries.values())
    manifest_path.write_text(json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {target} ({entry['bytes'] / 1e6:.1f} MB, sha256 {entry['sha256']}) and its manifest entry")


if __name__ == "__main__":
    main()
