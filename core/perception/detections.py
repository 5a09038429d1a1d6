"""Detections as columns of numpy arrays, and the COCO names the models use."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..classes import CLASSES

#: The 80 COCO detection classes in the contiguous 0-based order that CenterNet and Ultralytics
#: YOLO use (verified on the converted CenterNet: people are 0, cars 2, vans come out as truck 7).
COCO_CLASSES: tuple[str, ...] = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
    "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard",
    "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase",
    "scissors", "teddy bear", "hair drier", "toothbrush",
)  # fmt: skip

#: Road users kept by the pipeline (the detections-file contract's classes: :data:`core.classes.CLASSES`).
ROAD_USER_CLASSES: tuple[str, ...] = CLASSES
ROAD_USER_IDS: dict[str, int] = {name: COCO_CLASSES.index(name) for name in ROAD_USER_CLASSES}
PERSON = ROAD_USER_IDS["person"]
VEHICLE_IDS: frozenset[int] = frozenset(ROAD_USER_IDS[n] for n in ("car", "motorcycle", "bus", "truck"))

#: COCO's 17 person keypoints, the order of MoveNet and YOLO-pose outputs.
COCO_KEYPOINTS: tuple[str, ...] = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
    "right_knee", "left_ankle", "right_ankle",
)  # fmt: skip
LEFT_ANKLE, RIGHT_ANKLE = 15, 16


@dataclass(frozen=True)
class Detections:
    """N detections in one image's pixels (corner coordinates).

    boxes (N, 4) float32 x1, y1, x2, y2; scores (N,) float32 0–1; classes (N,) int64 COCO-80 index;
    keypoints (N, K, 3) float32 x, y, score, or ``None`` when the model gives none.
    """

    boxes: NDArray[np.float32]
    scores: NDArray[np.float32]
    classes: NDArray[np.int64]
    keypoints: NDArray[np.float32] | None = None

    def __post_init__(self) -> None:
        n = len(self.boxes)
        if self.boxes.shape != (n, 4) or self.scores.shape != (n,) or self.classes.shape != (n,):
            shapes = f"{self.boxes.shape} {self.scores.shape} {self.classes.shape}"
            raise ValueError(f"inconsistent detection arrays {shapes}")
        if self.keypoints is not None and (self.keypoints.ndim != 3 or len(self.keypoints) != n):
            raise ValueError(f"keypoints of shape {self.keypoints.shape} for {n} boxes")

    def __len__(self) -> int:
        return len(self.boxes)

    @classmethod
    def empty(cls, keypoints: int | None = None) -> Detections:
        kps = None if keypoints is None else np.zeros((0, keypoints, 3), np.float32)
        return cls(np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.zeros(0, np.int64), kps)

    @classmethod
    def create(
        cls,
        boxes: NDArray[np.floating],
        scores: NDArray[np.floating],
        classes: NDArray[np.integer],
        keypoints: NDArray[np.floating] | None = None,
    ) -> Detections:
        return cls(
            np.asarray(boxes, np.float32).reshape(-1, 4),
            np.asarray(scores, np.float32).reshape(-1),
            np.asarray(classes, np.int64).reshape(-1),
            None if keypoints is None else np.asarray(keypoints, np.float32),
        )

    def take(self, index: NDArray[np.intp] | NDArray[np.bool_]) -> Detections:
        kps = None if self.keypoints is None else self.keypoints[index]
        return Detections(self.boxes[index], self.scores[index], self.classes[index], kps)

    @staticmethod
    def concat(parts: Sequence[Detections]) -> Detections:
        """Join detections; keypoints survive only if every part has them with the same K."""
        if not parts:
            return Detections.empty()
        kps: NDArray[np.float32] | None = None
        shapes = {None if p.keypoints is None else p.keypoints.shape[1] for p in parts}
        if None not in shapes and len(shapes) == 1:
            kps = np.concatenate([p.keypoints for p in parts if p.keypoints is not None])
        return Detections(
            np.concatenate([p.boxes for p in parts]),
            np.concatenate([p.scores for p in parts]),
            np.concatenate([p.classes for p in parts]),
            kps,
        )
