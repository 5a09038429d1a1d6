"""Keypoints for boxes the detector found: people (MoveNet, 17 COCO points) and vehicles (24 points).

Why one single-person MoveNet run per person box is the default (measured on vtest.avi, see
docs/perception.md): people on intersection CCTV are small (40–150 px tall in a 720p frame). A
square crop around each detector box, resized to 192 × 192 for MoveNet Lightning, shows each
person at 150+ px, so the ankles — the ground points — are found on nearly every visible person.
MoveNet MultiPose on the whole region at 256 px sees the same people at 15–60 px and misses most
of them; it is also capped at 6 people per input, and its people must be matched back to the
detector's boxes. Lightning costs ≈4 ms per person on 2 cores, so 10 people cost less than one
detector run; there is no cap and no matching. MultiPose stays available (``movenet_multipose``):
it is run on square windows around groups of at most 6 person boxes (so a crowded crosswalk is
covered by as many windows as it needs), and its people are matched to the boxes by IoU.

All functions take an RGB uint8 image (H, W, 3) and boxes (N, 4) x1, y1, x2, y2 in its pixels and
return keypoints (N, K, 3) x, y (pixels of that image) and score 0–1.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .geometry import Affine, box_iou, letterbox, square_crop
from .models import LoadedModel
from .tensors import Preprocess, input_hw, preprocess_for
from .timing import StageTimer

MOVENET_DEFAULTS = Preprocess(layout="NHWC", dtype="int32", scale=1.0, pad_value=0, center=False)
#: OpenPifPaf's normalisation (ImageNet mean/std on 0–1 RGB), NCHW.
APOLLO_DEFAULTS = Preprocess(
    layout="NCHW", dtype="float32", scale=1 / 255, mean=(0.485, 0.456, 0.406), std=(0.229, 0.224, 0.225), pad_value=0
)

#: ApolloCar3D 24-keypoint layout (OpenPifPaf ``CAR_KEYPOINTS_24``, numbered 1–24 there). The
#: ground-level points 5, 6, 8, 9, 15, 16, 19, 20 — front_low_right, front_low_left,
#: front_wheel_left, rear_wheel_left, rear_low_left, rear_low_right, rear_wheel_right,
#: front_wheel_right — are these 0-based array indices:
APOLLO_GROUND_KEYPOINTS: tuple[int, ...] = (4, 5, 7, 8, 14, 15, 18, 19)


def decode_movenet_single(output: NDArray[Any], transform: Affine, size: int) -> NDArray[np.float32]:
    """MoveNet SinglePose (1, 1, 17, 3) y, x, score normalised to the crop → (17, 3) x, y, score in source px."""
    k = np.asarray(output, dtype=np.float32).reshape(17, 3)
    xy = np.stack([k[:, 1] * size, k[:, 0] * size], axis=1)
    return np.concatenate([transform.to_source(xy), k[:, 2:3]], axis=1)


def decode_movenet_multipose(
    output: NDArray[Any], transform: Affine, width: int, height: int
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
    """MoveNet MultiPose (1, 6, 56) → boxes (6, 4), scores (6,), keypoints (6, 17, 3), source px.

    Each row: 17 × (y, x, score) normalised to the input, then ymin, xmin, ymax, xmax, score.
    """
    rows = np.asarray(output, dtype=np.float32).reshape(-1, 56)
    k = rows[:, :51].reshape(-1, 17, 3)
    xy = np.stack([k[..., 1] * width, k[..., 0] * height], axis=-1)
    keypoints = np.concatenate([transform.to_source(xy), k[..., 2:3]], axis=-1)
    b = rows[:, 51:55]
    corners = np.stack([b[:, 1] * width, b[:, 0] * height, b[:, 3] * width, b[:, 2] * height], axis=1)
    return transform.boxes_to_source(corners), rows[:, 55].copy(), keypoints


def decode_apollo24(output: NDArray[Any], transform: Affine) -> NDArray[np.float32]:
    """A vehicle-keypoint model's (1, 24, 3) x, y in input pixels, score → (24, 3) in source px."""
    k = np.asarray(output, dtype=np.float32).reshape(24, 3)
    return np.concatenate([transform.to_source(k[:, :2]), k[:, 2:3]], axis=1)


class MoveNetSinglePose:
    """MoveNet Lightning/Thunder on a square crop around each box (side 1.25 × the longer side)."""

    keypoints = 17

    def __init__(self, model: LoadedModel, *, enlarge: float = 1.25, timer: StageTimer | None = None) -> None:
        self.model = model
        self.timer = timer or StageTimer()
        model.timer = self.timer
        self.preprocess = preprocess_for(model, MOVENET_DEFAULTS)
        width, height = input_hw(model, self.preprocess)
        if width != height:
            raise ValueError(f"{model.name}: MoveNet SinglePose expects a square input, got {width}×{height}")
        self.size = width
        self.enlarge = enlarge

    def estimate(self, image: NDArray[np.uint8], boxes: NDArray[np.floating]) -> NDArray[np.float32]:
        out = np.zeros((len(boxes), 17, 3), np.float32)
        for i, box in enumerate(np.asarray(boxes, np.float32).reshape(-1, 4)):
            with self.timer("preprocess"):
                crop, transform = square_crop(image, box, self.size, enlarge=self.enlarge)
                tensor = self.preprocess.tensor(crop)
            raw = self.model.run({self.model.input_names[0]: tensor})[0]
            with self.timer("postprocess"):
                out[i] = decode_movenet_single(raw, transform, self.size)
        return out


def plan_windows(
    boxes: NDArray[np.floating], *, context: float = 2.0, max_people: int = 6
) -> list[tuple[NDArray[np.float32], list[int]]]:
    """Square windows (x1, y1, x2, y2) covering every box, each holding at most ``max_people`` boxes.

    Boxes are taken largest first; a window is ``context`` × the box's longer side, centred on it,
    and takes every still-unassigned box lying wholly inside it (up to ``max_people``).
    """
    boxes = np.asarray(boxes, np.float32).reshape(-1, 4)
    sides = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    unassigned = list(np.argsort(-sides, kind="stable"))
    windows: list[tuple[NDArray[np.float32], list[int]]] = []
    while unassigned:
        first = unassigned[0]
        half = sides[first] * context / 2
        cx, cy = (boxes[first, 0] + boxes[first, 2]) / 2, (boxes[first, 1] + boxes[first, 3]) / 2
        window = np.array([cx - half, cy - half, cx + half, cy + half], np.float32)
        within: NDArray[np.bool_] = np.all(boxes[:, :2] >= window[:2], axis=1)
        within &= np.all(boxes[:, 2:] <= window[2:], axis=1)
        inside = [int(j) for j in unassigned if within[j]]
        members = [int(first), *[j for j in inside if j != first][: max_people - 1]]
        windows.append((window, members))
        unassigned = [j for j in unassigned if j not in members]
    return windows


class MoveNetMultiPose:
    """MoveNet MultiPose on windows around groups of ≤ 6 person boxes; people matched to boxes by IoU."""

    keypoints = 17

    def __init__(
        self, model: LoadedModel, *, input_size: int = 256, context: float = 2.0, min_iou: float = 0.3,
        timer: StageTimer | None = None,
    ) -> None:  # fmt: skip
        if input_size % 32:
            raise ValueError(f"MoveNet MultiPose input size must be a multiple of 32, got {input_size}")
        self.model = model
        self.timer = timer or StageTimer()
        model.timer = self.timer
        self.preprocess = preprocess_for(model, MOVENET_DEFAULTS)
        self.size, self.context, self.min_iou = input_size, context, min_iou

    def run_window(
        self, image: NDArray[np.uint8], window: NDArray[np.floating]
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
        """The 6 people of one square window: boxes (6, 4), scores (6,), keypoints (6, 17, 3) in image px."""
        with self.timer("preprocess"):
            crop, transform = square_crop(image, window, self.size, enlarge=1.0)
            tensor = self.preprocess.tensor(crop)
        raw = self.model.run({self.model.input_names[0]: tensor})[0]
        with self.timer("postprocess"):
            return decode_movenet_multipose(raw, transform, self.size, self.size)

    def estimate(self, image: NDArray[np.uint8], boxes: NDArray[np.floating]) -> NDArray[np.float32]:
        boxes = np.asarray(boxes, np.float32).reshape(-1, 4)
        out = np.zeros((len(boxes), 17, 3), np.float32)
        for window, members in plan_windows(boxes, context=self.context):
            people_boxes, people_scores, people_kps = self.run_window(image, window)
            with self.timer("postprocess"):
                iou = box_iou(boxes[members], people_boxes) * (people_scores[None, :] > 0.05)
                while iou.size and iou.max() >= self.min_iou:
                    i, j = np.unravel_index(int(np.argmax(iou)), iou.shape)
                    out[members[i]] = people_kps[j]
                    iou[i, :] = 0
                    iou[:, j] = 0
        return out


class Apollo24Vehicle:
    """A 24-keypoint vehicle model (ApolloCar3D layout) on a letterboxed crop of each vehicle box.

    Expected export: input (1, 3, H, W) float (OpenPifPaf normalisation by default), output
    (1, 24, 3) = x, y in input pixels and a 0–1 score per keypoint, in ``CAR_KEYPOINTS_24`` order.
    """

    keypoints = 24

    def __init__(self, model: LoadedModel, *, enlarge: float = 1.1, timer: StageTimer | None = None) -> None:
        self.model = model
        self.timer = timer or StageTimer()
        model.timer = self.timer
        self.preprocess = preprocess_for(model, APOLLO_DEFAULTS)
        self.size = input_hw(model, self.preprocess)
        self.enlarge = enlarge

    def estimate(self, image: NDArray[np.uint8], boxes: NDArray[np.floating]) -> NDArray[np.float32]:
        out = np.zeros((len(boxes), 24, 3), np.float32)
        h, w = image.shape[:2]
        for i, box in enumerate(np.asarray(boxes, np.float32).reshape(-1, 4)):
            with self.timer("preprocess"):
                cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
                hw, hh = (box[2] - box[0]) * self.enlarge / 2, (box[3] - box[1]) * self.enlarge / 2
                x1, y1 = max(0, int(np.floor(cx - hw))), max(0, int(np.floor(cy - hh)))
                x2, y2 = min(w, int(np.ceil(cx + hw))), min(h, int(np.ceil(cy + hh)))
                if x2 <= x1 or y2 <= y1:
                    continue
                canvas, transform = letterbox(
                    image[y1:y2, x1:x2], self.size, pad_value=self.preprocess.pad_value, center=self.preprocess.center
                )
                tensor = self.preprocess.tensor(canvas)
            raw = self.model.run({self.model.input_names[0]: tensor})[0]
            with self.timer("postprocess"):
                k = decode_apollo24(raw, transform)
                k[:, 0] += x1
                k[:, 1] += y1
                out[i] = k
        return out


POSE_ADAPTERS: dict[str, type[MoveNetSinglePose] | type[MoveNetMultiPose]] = {
    "movenet_singlepose": MoveNetSinglePose,
    "movenet_multipose": MoveNetMultiPose,
}
VEHICLE_ADAPTERS: dict[str, type[Apollo24Vehicle]] = {"apollocar3d_24": Apollo24Vehicle}
