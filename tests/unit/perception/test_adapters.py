"""Adapters for configured models (YOLOv8-pose, YOLOv7-pose, YOLO detector, ApolloCar3D 24 keypoints).

Each is run on a tiny ONNX model that returns a known tensor in that model family's layout; the
test checks that boxes, classes and keypoints come back in the source image's pixels. The image is
128 × 64 and the models take 64 × 64, so Ultralytics letterboxing scales by 0.5 and pads 16 px
above and below: a point (x, y) of the model input is (2x, 2(y − 16)) in the image.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from onnx import TensorProto

from core.perception import FramePipeline, PipelineConfig, load_model
from core.perception.detectors import YoloDetector, YoloV7Pose, YoloV8Pose
from core.perception.pose import APOLLO_GROUND_KEYPOINTS, Apollo24Vehicle

from .tiny_models import constant_model, write_manifest

IMAGE = np.zeros((64, 128, 3), np.uint8)  # height 64, width 128


def _to_image(x: float, y: float) -> tuple[float, float]:
    return 2 * x, 2 * (y - 16)


def _pose_rows() -> np.ndarray:
    """Three candidates × 56: a person, a weaker duplicate (NMS drops it), one below threshold."""
    rows = np.zeros((3, 56), np.float32)
    for row, (cx, score) in zip(rows, [(32, 0.9), (33, 0.6), (10, 0.05)], strict=True):
        row[:5] = [cx, 32, 16, 32, score]
        kps = row[5:].reshape(17, 3)
        kps[:] = [[cx, 20 + i, 0.8] for i in range(17)]
        kps[15] = [cx - 4, 46, 0.9]
        kps[16] = [cx + 4, 46, 0.9]
    return rows


def _detector_rows() -> np.ndarray:
    """Three candidates × 84: a car, a truck on the same spot (weaker), a person."""
    rows = np.zeros((3, 84), np.float32)
    rows[0, :4], rows[0, 4 + 2] = [32, 40, 24, 12], 0.8
    rows[1, :4], rows[1, 4 + 7] = [32, 40, 24, 12], 0.5
    rows[2, :4], rows[2, 4 + 0] = [10, 30, 8, 16], 0.7
    return rows


def _apollo_output() -> np.ndarray:
    kps = np.tile(np.array([16.0, 16.0, 0.1], np.float32), (24, 1))
    for n, index in enumerate(APOLLO_GROUND_KEYPOINTS):
        kps[index] = [4 + 3 * n, 24, 0.9]
    return kps[None]


@pytest.fixture
def models_dir(tmp_path: Path) -> Path:
    constant_model(tmp_path / "pose8.onnx", _pose_rows().T[None])  # (1, 56, 3)
    v7_rows = np.concatenate([_pose_rows()[:, :5], np.ones((3, 1), np.float32), _pose_rows()[:, 5:]], axis=1)
    constant_model(tmp_path / "pose7.onnx", v7_rows[None])  # (1, 3, 57): class score 1, so score = objectness
    constant_model(tmp_path / "yolo.onnx", _detector_rows().T[None])  # (1, 84, 3)
    constant_model(tmp_path / "apollo.onnx", _apollo_output(), input_shape=(1, 3, 32, 32))
    constant_model(
        tmp_path / "named.onnx", np.array([[[32, 40, 24, 12, 0.1, 0.9]]], np.float32).transpose(0, 2, 1)
    )  # (1, 6, 1): a vehicle model with two classes of its own
    write_manifest(tmp_path, [
        {"name": "tiny-pose8", "file": "pose8.onnx", "adapter": "yolov8_pose"},
        {"name": "tiny-pose7", "file": "pose7.onnx", "adapter": "yolov7_pose"},
        {"name": "tiny-yolo", "file": "yolo.onnx", "adapter": "yolo_detector"},
        {"name": "tiny-apollo", "file": "apollo.onnx", "adapter": "apollocar3d_24"},
        {"name": "tiny-named", "file": "named.onnx", "adapter": "yolo_detector", "class_names": ["van", "bus"]},
    ])  # fmt: skip
    return tmp_path


@pytest.mark.parametrize(("name", "adapter"), [("tiny-pose8", YoloV8Pose), ("tiny-pose7", YoloV7Pose)])
def test_a_yolo_pose_export_gives_one_person_with_keypoints_in_image_pixels(models_dir: Path, name, adapter) -> None:
    found = adapter(load_model(name, models_dir=models_dir), min_score=0.25).detect(IMAGE)
    assert len(found) == 1  # the duplicate is suppressed, the weak one dropped
    assert found.classes.tolist() == [0]
    assert found.scores[0] == pytest.approx(0.9)
    np.testing.assert_allclose(found.boxes[0], [*_to_image(24, 16), *_to_image(40, 48)], atol=1e-4)
    assert found.keypoints is not None
    assert found.keypoints.shape == (1, 17, 3)
    np.testing.assert_allclose(found.keypoints[0, 15], [*_to_image(28, 46), 0.9], atol=1e-4)
    np.testing.assert_allclose(found.keypoints[0, 0], [*_to_image(32, 20), 0.8], atol=1e-4)


def test_a_yolo_detector_gives_classes_and_boxes_in_image_pixels(models_dir: Path) -> None:
    found = YoloDetector(load_model("tiny-yolo", models_dir=models_dir), min_score=0.25).detect(IMAGE)
    order = np.argsort(-found.scores)
    assert found.classes[order].tolist() == [2, 0, 7]  # car, person, truck (class-wise NMS keeps both vehicles)
    np.testing.assert_allclose(found.boxes[order[0]], [*_to_image(20, 34), *_to_image(44, 46)], atol=1e-4)
    assert found.keypoints is None


def test_a_detector_with_its_own_class_names_maps_them_to_coco_and_drops_the_rest(models_dir: Path) -> None:
    found = YoloDetector(load_model("tiny-named", models_dir=models_dir), min_score=0.25).detect(IMAGE)
    assert found.classes.tolist() == [5]  # "bus" is COCO 5; "van" is not a COCO class


def test_the_apollo_model_gives_24_keypoints_in_image_pixels(models_dir: Path) -> None:
    vehicle = Apollo24Vehicle(load_model("tiny-apollo", models_dir=models_dir))
    box = np.array([[40, 36, 88, 60]], np.float32)
    kps = vehicle.estimate(IMAGE, box)
    assert kps.shape == (1, 24, 3)
    # Crop = box widened 1.1× → x 37..91, y 34..62 (54 × 28 px), scaled by 32/54 into the 32 × 32 input.
    scale = 32 / 54
    first = APOLLO_GROUND_KEYPOINTS[0]
    np.testing.assert_allclose(kps[0, first], [37 + 4 / scale, 34 + 24 / scale, 0.9], atol=1e-3)


def test_configured_models_run_through_the_pipeline_with_their_ground_points(models_dir: Path) -> None:
    config = PipelineConfig(
        detector="tiny-yolo", pose="tiny-pose8", vehicle_keypoints="tiny-apollo", models_dir=models_dir,
        min_scores={"person": 0.25, "car": 0.25, "truck": 0.25}, tiles=None,
    )  # fmt: skip
    objects = FramePipeline(config, 128, 64).process(IMAGE)
    by_class = {o["class"]: o for o in objects}
    # The detector's own person is replaced by the pose model's; car and truck overlap: the car wins.
    assert sorted(by_class) == ["car", "person"]
    person, car = by_class["person"], by_class["car"]
    assert len(person["keypoints"]) == 17
    assert person["ground_source"] == "ankles"
    assert person["ground"] == pytest.approx(list(_to_image(32, 46)), abs=0.1)
    assert car["ground_source"] == "keypoints"
    assert len(car["keypoints"]) == 24
    assert len(car["ground_points"]) == len(APOLLO_GROUND_KEYPOINTS)
    scale = 32 / 54
    xs = [37 + (4 + 3 * n) / scale for n in range(len(APOLLO_GROUND_KEYPOINTS))]
    assert car["ground"] == pytest.approx([float(np.mean(xs)), 34 + 24 / scale], abs=0.1)


def test_a_model_whose_adapter_cannot_serve_the_role_is_refused(models_dir: Path) -> None:
    from core.perception import ModelFileError, load_models

    with pytest.raises(ModelFileError, match="cannot serve as the detector"):
        load_models(PipelineConfig(detector="tiny-apollo", pose=None, models_dir=models_dir))
    with pytest.raises(ModelFileError, match="gives no person keypoints"):
        load_models(PipelineConfig(detector="tiny-yolo", pose="tiny-yolo", models_dir=models_dir))


def test_an_int_input_model_is_fed_ints(tmp_path: Path) -> None:
    """The MoveNet defaults feed int32; a model declaring int32 input runs with them."""
    from core.perception.pose import MoveNetSinglePose

    out = np.zeros((1, 1, 17, 3), np.float32)
    out[0, 0, :, :] = [0.5, 0.25, 0.7]  # y, x normalised, score
    constant_model(
        tmp_path / "single.onnx", out, input_name="input:0", input_shape=(1, 64, 64, 3), input_type=TensorProto.INT32
    )
    write_manifest(tmp_path, [{"name": "tiny-single", "file": "single.onnx", "adapter": "movenet_singlepose"}])
    pose = MoveNetSinglePose(load_model("tiny-single", models_dir=tmp_path))
    kps = pose.estimate(np.zeros((100, 100, 3), np.uint8), np.array([[40, 20, 60, 80]], np.float32))
    # Square crop: side 1.25 × 60 = 75 px centred on (50, 50) → x = 12.5 + 0.25 × 75, y = 12.5 + 0.5 × 75.
    np.testing.assert_allclose(kps[0, 0], [12.5 + 0.25 * 75, 12.5 + 0.5 * 75, 0.7], atol=1e-3)
