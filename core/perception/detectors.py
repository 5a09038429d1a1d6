"""Road-user detectors: CenterNet and NanoDet (shipped), Ultralytics YOLO detectors and YOLO-pose (configured).

Each adapter takes an RGB uint8 image (H, W, 3) — a whole frame or a crop — letterboxes it into
the model's input, runs it and returns :class:`~.detections.Detections` in that image's pixels.
The ``decode_*`` functions read one model's raw output and are tested on their own.

Layouts (verified with onnxruntime on the converted files, see docs/perception.md):

* ``centernet``: input float32 (1, 512, 512, 3) RGB 0–255, image at the top-left, zero padding;
  output ``tower_0/detections`` (1, 100, 6) = x1, y1, x2, y2 in input pixels, score, COCO-80 index
  (0-based, 0 = person).
* ``nanodet`` (NanoDet-g, GFL head; decoding in :mod:`.nanodet`): input float32 (1, 3, 416, 416)
  BGR, ``(pixel − mean) / std`` with NanoDet's mean/std, image centred, zero padding (black before
  normalisation); outputs per stride 8, 16, 32: scores (1, N, 80) after sigmoid and box
  distributions (1, N, 44) = 4 sides × 11 bins (logits), COCO-80 index order.
* ``yolo_detector`` (Ultralytics YOLOv5u/v8/v11 export): input float32 (1, 3, H, W) RGB 0–1, centred,
  padded with 114; output (1, 4 + C, N) = cx, cy, w, h in input pixels, then C class scores (no
  objectness). (1, N, 4 + C) is accepted too. A model trained on other classes lists them in the
  manifest entry's ``class_names``; names that are COCO classes map onto them, others are dropped.
* ``yolov8_pose``: as above with output (1, 56, N) = cx, cy, w, h, person score, 17 × (x, y, conf).
* ``yolov7_pose``: output (1, N, 57) = cx, cy, w, h, objectness, class score, 17 × (x, y, conf).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .detections import COCO_CLASSES, PERSON, Detections
from .geometry import Affine, letterbox, nms
from .models import LoadedModel
from .nanodet import NANODET_MEAN, NANODET_STD, NANODET_STRIDES, decode_nanodet
from .tensors import Preprocess, input_hw, preprocess_for
from .timing import StageTimer

CENTERNET_DEFAULTS = Preprocess(layout="NHWC", dtype="float32", scale=1.0, pad_value=0, center=False)
YOLO_DEFAULTS = Preprocess(layout="NCHW", dtype="float32", scale=1 / 255, pad_value=114, center=True)
NANODET_DEFAULTS = Preprocess(
    layout="NCHW", dtype="float32", scale=1.0, mean=NANODET_MEAN, std=NANODET_STD, pad_value=0, center=True,
    channel_order="BGR",
)  # fmt: skip


def _cxcywh_to_xyxy(b: NDArray[np.float32]) -> NDArray[np.float32]:
    out = np.empty_like(b)
    out[:, 0] = b[:, 0] - b[:, 2] / 2
    out[:, 1] = b[:, 1] - b[:, 3] / 2
    out[:, 2] = b[:, 0] + b[:, 2] / 2
    out[:, 3] = b[:, 1] + b[:, 3] / 2
    return out


def _channels_first(output: NDArray[Any], channels: int) -> NDArray[np.float32]:
    """(1, C, N) or (1, N, C) → (N, C)."""
    a = np.asarray(output, dtype=np.float32)
    if a.ndim != 3 or a.shape[0] != 1:
        raise ValueError(f"expected a (1, C, N) output, got {a.shape}")
    rows: NDArray[np.float32] = a[0]  # (C, N) or (N, C)
    if a.shape[1] == channels:
        return rows.T
    if a.shape[2] == channels:
        return rows
    raise ValueError(f"expected {channels} channels on axis 1 or 2, got {a.shape}")


def decode_centernet(output: NDArray[Any], transform: Affine, min_score: float) -> Detections:
    """CenterNet ``detections`` (1, 100, 6) → detections in source pixels with score ≥ ``min_score``."""
    d = np.asarray(output, dtype=np.float32).reshape(-1, 6)
    d = d[d[:, 4] >= min_score]
    return Detections.create(transform.boxes_to_source(d[:, :4]), d[:, 4], np.rint(d[:, 5]).astype(np.int64))


def decode_yolo(
    output: NDArray[Any], transform: Affine, min_score: float, *, classes: int = 80, iou: float = 0.5
) -> Detections:
    """Ultralytics (1, 4 + classes, N) → class-wise NMS'd detections in source pixels."""
    rows = _channels_first(output, 4 + classes)
    scores_all = rows[:, 4:]
    cls = np.argmax(scores_all, axis=1)
    score = scores_all[np.arange(len(rows)), cls]
    keep = score >= min_score
    boxes, score, cls = _cxcywh_to_xyxy(rows[keep, :4]), score[keep], cls[keep]
    kept = nms(boxes, score, iou, groups=cls)
    return Detections.create(transform.boxes_to_source(boxes[kept]), score[kept], cls[kept])


def _pose_detections(
    boxes: NDArray[np.float32], score: NDArray[np.float32], kps: NDArray[np.float32], transform: Affine, iou: float
) -> Detections:
    boxes = _cxcywh_to_xyxy(boxes)
    kept = nms(boxes, score, iou)
    keypoints = kps[kept].reshape(-1, 17, 3).copy()
    keypoints[..., :2] = transform.to_source(keypoints[..., :2])
    classes = np.full(len(kept), PERSON, np.int64)
    return Detections.create(transform.boxes_to_source(boxes[kept]), score[kept], classes, keypoints)


def decode_yolov8_pose(output: NDArray[Any], transform: Affine, min_score: float, *, iou: float = 0.5) -> Detections:
    """Ultralytics pose (1, 56, N) → persons with 17 keypoints (x, y, conf) in source pixels."""
    rows = _channels_first(output, 56)
    rows = rows[rows[:, 4] >= min_score]
    return _pose_detections(rows[:, :4], rows[:, 4], rows[:, 5:], transform, iou)


def decode_yolov7_pose(output: NDArray[Any], transform: Affine, min_score: float, *, iou: float = 0.5) -> Detections:
    """YOLOv7-pose (1, N, 57) → persons; score = objectness × class score."""
    rows = _channels_first(output, 57)
    score = rows[:, 4] * rows[:, 5]
    keep = score >= min_score
    rows, score = rows[keep], score[keep]
    return _pose_detections(rows[:, :4], score, rows[:, 6:], transform, iou)


def _class_map(model: LoadedModel) -> NDArray[np.int64] | None:
    """Model class index → COCO-80 index (−1: not a COCO class), from the entry's ``class_names``."""
    names = model.spec.entry.get("class_names")
    if names is None:
        return None
    return np.array([COCO_CLASSES.index(n) if n in COCO_CLASSES else -1 for n in names], dtype=np.int64)


class Detector:
    """Letterbox → model → decode. Subclasses set ``defaults`` and ``decode``."""

    defaults: Preprocess = YOLO_DEFAULTS
    output_name: str | None = None

    def __init__(self, model: LoadedModel, *, min_score: float = 0.1, timer: StageTimer | None = None) -> None:
        self.model = model
        self.min_score = min_score
        self.timer = timer or StageTimer()
        model.timer = self.timer
        self.preprocess = preprocess_for(model, self.defaults)
        self.size = input_hw(model, self.preprocess)  # (width, height)
        #: Whether the model takes any input height and width (then :meth:`detect` may be given a ``size``).
        self.free_axes = not all(isinstance(d, int) and d > 0 for d in model.input_shape(0)[1:])
        self.keypoints: int | None = None
        self.class_map = _class_map(model)

    def decode(self, output: NDArray[Any], transform: Affine) -> Detections:
        raise NotImplementedError

    def run_outputs(self) -> list[str]:
        """The output names to fetch: ``output_name``, else the model's first output."""
        return [self.output_name] if self.output_name else [self.model.output_names[0]]

    def decode_outputs(
        self,
        outputs: list[NDArray[Any]],
        transform: Affine,
        class_min_scores: NDArray[np.float32] | None = None,
        size: tuple[int, int] | None = None,
    ) -> Detections:
        """Decode the fetched outputs (one by default: :meth:`decode`). ``class_min_scores``: the hint of
        :meth:`detect`, in the model's own class indices. ``size``: the (width, height) the model ran at."""
        return self.decode(outputs[0], transform)

    def detect(
        self,
        image: NDArray[np.uint8],
        class_min_scores: NDArray[np.float32] | None = None,
        size: tuple[int, int] | None = None,
    ) -> Detections:
        """Detections in ``image``'s pixels (RGB uint8, H × W × 3).

        ``class_min_scores`` (80,): each COCO-80 class's threshold (``inf``: not wanted), a hint an adapter may
        use to decode less (NanoDet returns only what passes); the pipeline applies the thresholds itself.
        ``size``: the input (width, height) to letterbox the image into, for a model with free axes
        (:attr:`free_axes`); default :attr:`size`.
        """
        if size is not None and not self.free_axes and tuple(size) != tuple(self.size):
            raise ValueError(f"{self.model.name!r} takes only {self.size[0]}×{self.size[1]} inputs, not {size}")
        used: tuple[int, int] = (int(size[0]), int(size[1])) if size is not None else self.size
        with self.timer("preprocess"):
            canvas, transform = letterbox(
                image, used, pad_value=self.preprocess.pad_value, center=self.preprocess.center
            )
            tensor = self.preprocess.tensor(canvas)
        raw = self.model.run({self.model.input_names[0]: tensor}, self.run_outputs())
        with self.timer("postprocess"):
            # The thresholds are COCO-indexed; a model with its own classes gets no hint before its class map.
            found = self.decode_outputs(raw, transform, class_min_scores if self.class_map is None else None, used)
            if self.class_map is not None:
                classes = self.class_map[np.clip(found.classes, 0, len(self.class_map) - 1)]
                found = Detections(found.boxes, found.scores, classes, found.keypoints).take(classes >= 0)
            return found


class CenterNetDetector(Detector):
    defaults = CENTERNET_DEFAULTS
    output_name = "tower_0/detections"

    def decode(self, output: NDArray[Any], transform: Affine) -> Detections:
        return decode_centernet(output, transform, self.min_score)


class NanoDetDetector(Detector):
    """NanoDet (GFL head): every output is fetched and paired by shape; see :mod:`.nanodet`.

    A manifest entry may set ``strides`` (default 8, 16, 32) and ``class_names`` (default COCO-80).
    """

    defaults = NANODET_DEFAULTS

    def run_outputs(self) -> list[str]:
        return list(self.model.output_names)

    def decode_outputs(
        self,
        outputs: list[NDArray[Any]],
        transform: Affine,
        class_min_scores: NDArray[np.float32] | None = None,
        size: tuple[int, int] | None = None,
    ) -> Detections:
        names = self.model.spec.entry.get("class_names")
        strides = tuple(int(s) for s in self.model.spec.entry.get("strides", NANODET_STRIDES))
        width, height = size or self.size
        boxes, scores, classes = decode_nanodet(
            outputs, width, height, self.min_score, classes=80 if names is None else len(names), strides=strides,
            class_min_scores=class_min_scores,
        )  # fmt: skip
        return Detections.create(transform.boxes_to_source(boxes), scores, classes)


class YoloDetector(Detector):
    def decode(self, output: NDArray[Any], transform: Affine) -> Detections:
        names = self.model.spec.entry.get("class_names")
        return decode_yolo(output, transform, self.min_score, classes=80 if names is None else len(names))


class YoloV8Pose(Detector):
    def __init__(self, model: LoadedModel, *, min_score: float = 0.1, timer: StageTimer | None = None) -> None:
        super().__init__(model, min_score=min_score, timer=timer)
        self.keypoints = 17

    def decode(self, output: NDArray[Any], transform: Affine) -> Detections:
        return decode_yolov8_pose(output, transform, self.min_score)


class YoloV7Pose(YoloV8Pose):
    def decode(self, output: NDArray[Any], transform: Affine) -> Detections:
        return decode_yolov7_pose(output, transform, self.min_score)


DETECTOR_ADAPTERS: dict[str, type[Detector]] = {
    "centernet": CenterNetDetector,
    "nanodet": NanoDetDetector,
    "yolo_detector": YoloDetector,
    "yolov8_pose": YoloV8Pose,
    "yolov7_pose": YoloV7Pose,
}
