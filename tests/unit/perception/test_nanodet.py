"""The NanoDet adapter (GFL head) on a tiny ONNX model of NanoDet's output layout, and its pieces.

The tiny model takes (1, 3, 64, 64) and returns six constant tensors — per stride 8, 16, 32, class
scores (1, N, 80) and box distributions (1, N, 44) = 4 sides × 11 bins — under names that say
nothing and in a shuffled order, as the converted graph's ``Identity_*`` outputs do. The image is
128 × 64; NanoDet letterboxes centred, so it is scaled by 0.5 and padded 16 px above and below: a
point (x, y) of the model input is (2x, 2(y − 16)) in the image.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.perception import FramePipeline, PipelineConfig, load_model
from core.perception.detectors import NANODET_DEFAULTS, NanoDetDetector
from core.perception.nanodet import cell_centres, decode_nanodet, distribution_distances, split_levels

from .tiny_models import constant_outputs_model, write_manifest

IMAGE = np.zeros((64, 128, 3), np.uint8)  # height 64, width 128
BINS = 11  # reg_max 10
PERSON, CAR, TRUCK = 0, 2, 7


def _to_image(x: float, y: float) -> tuple[float, float]:
    return 2 * x, 2 * (y - 16)


def _sides(*bins_per_side: tuple[int, ...]) -> np.ndarray:
    """44 logits: for each side (left, top, right, bottom), 20 at the given bins, 0 elsewhere.

    Two equal bins give their mean as the expected distance (softmax mass e^-20 ≈ 2e-9 elsewhere).
    """
    logits = np.zeros((4, BINS), np.float32)
    for side, bins in enumerate(bins_per_side):
        logits[side, list(bins)] = 20.0
    return logits.reshape(-1)


def _levels() -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """stride → (scores (N, 80), distributions (N, 44)) for a 64 × 64 input."""
    levels = {s: (np.zeros(((64 // s) ** 2, 80), np.float32), np.zeros(((64 // s) ** 2, 44), np.float32))
              for s in (8, 16, 32)}  # fmt: skip
    scores8, dist8 = levels[8]
    # A person at stride 8, cell row 3, col 4 (centre 36, 28): left 1.5 bins, top 1, right 0.5, bottom 2 (× 8 px)
    # → box (24, 20, 40, 44) in input pixels.
    scores8[3 * 8 + 4, PERSON] = 0.8
    dist8[3 * 8 + 4] = _sides((1, 2), (1,), (0, 1), (2,))
    # The same person from the next cell (centre 44, 28): box (24, 20, 44, 44), IoU 0.8 with it → suppressed.
    scores8[3 * 8 + 5, PERSON] = 0.6
    dist8[3 * 8 + 5] = _sides((2, 3), (1,), (0,), (2,))
    # A vehicle at stride 16, cell row 1, col 1 (centre 24, 24), scoring as car and as truck: 1, 0.5, 1, 1 bins
    # (× 16 px) → box (8, 16, 40, 40). Class-wise NMS keeps both; the pipeline keeps the car.
    scores16, dist16 = levels[16]
    scores16[1 * 4 + 1, CAR] = 0.7
    scores16[1 * 4 + 1, TRUCK] = 0.65
    dist16[1 * 4 + 1] = _sides((1,), (0, 1), (1,), (1,))
    # A person below the threshold at stride 32.
    levels[32][0][3, PERSON] = 0.05
    return levels


def _outputs() -> dict[str, np.ndarray]:
    levels = _levels()
    return {  # shuffled, and named like the converted graph's outputs: by nothing that says which is which
        "Identity_5:0": levels[32][1][None],
        "Identity:0": levels[8][0][None],
        "Identity_4:0": levels[16][1][None],
        "Identity_2:0": levels[32][0][None],
        "Identity_3:0": levels[8][1][None],
        "Identity_1:0": levels[16][0][None],
    }


@pytest.fixture
def models_dir(tmp_path: Path) -> Path:
    constant_outputs_model(tmp_path / "nanodet.onnx", _outputs(), input_name="input_1:0")
    write_manifest(tmp_path, [{"name": "tiny-nanodet", "file": "nanodet.onnx", "adapter": "nanodet"}])
    return tmp_path


def test_the_adapter_decodes_gfl_distributions_into_boxes_in_image_pixels(models_dir: Path) -> None:
    found = NanoDetDetector(load_model("tiny-nanodet", models_dir=models_dir), min_score=0.25).detect(IMAGE)
    order = np.argsort(-found.scores)
    assert found.classes[order].tolist() == [PERSON, CAR, TRUCK]  # the duplicate person is suppressed
    np.testing.assert_allclose(found.scores[order], [0.8, 0.7, 0.65], atol=1e-6)
    np.testing.assert_allclose(found.boxes[order[0]], [*_to_image(24, 20), *_to_image(40, 44)], atol=1e-3)
    np.testing.assert_allclose(found.boxes[order[1]], [*_to_image(8, 16), *_to_image(40, 40)], atol=1e-3)
    np.testing.assert_allclose(found.boxes[order[2]], found.boxes[order[1]])
    assert found.keypoints is None


def test_nanodet_runs_through_the_pipeline_as_the_configured_detector(models_dir: Path) -> None:
    config = PipelineConfig(
        detector="tiny-nanodet", pose=None, models_dir=models_dir,
        min_scores={"person": 0.25, "car": 0.25, "truck": 0.25}, tiles=None,
    )  # fmt: skip
    objects = FramePipeline(config, 128, 64).process(IMAGE)
    by_class = {o["class"]: o for o in objects}
    assert sorted(by_class) == ["car", "person"]  # car and truck on one spot: the motor-vehicle NMS keeps the car
    person = by_class["person"]
    assert person["box"] == pytest.approx([*_to_image(24, 20), *_to_image(40, 44)], abs=0.1)
    assert person["ground"] == pytest.approx([64.0, 56.0], abs=0.1)
    assert person["ground_source"] == "box"
    assert by_class["car"]["box"] == pytest.approx([16.0, 0.0, 80.0, 48.0], abs=0.1)


def test_the_expected_distance_is_the_mean_of_the_softmax_not_its_argmax() -> None:
    logits = np.full((1, 4, BINS), -np.inf, np.float32)
    logits[0, 0, [2, 4]] = [0.0, np.log(3.0)]  # left: bins 2 and 4 with probabilities 1/4 and 3/4
    logits[0, 1:, 7] = 0.0  # the other sides: a sure 7
    d = distribution_distances(logits.reshape(1, -1))
    np.testing.assert_allclose(d, [[0.25 * 2 + 0.75 * 4, 7, 7, 7]], atol=1e-5)  # 3.5, where the argmax says 4


def test_cell_centres_are_at_half_a_stride_row_major() -> None:
    np.testing.assert_allclose(cell_centres(3, 2, 16), [[8, 8], [24, 8], [40, 8], [8, 24], [24, 24], [40, 24]])


def test_outputs_that_miss_a_level_are_refused_with_what_was_found() -> None:
    outputs = [v for k, v in _outputs().items() if k not in ("Identity_5:0", "Identity_2:0")]  # no stride 32
    with pytest.raises(ValueError, match=r"stride 32: expected a \(4, 80\) score"):
        split_levels(outputs, 64, 64, 80)
    assert len(split_levels(list(_outputs().values()), 64, 64, 80)) == 3


def test_a_low_threshold_is_bounded_by_the_candidate_cap() -> None:
    levels = _levels()
    for scores, _ in levels.values():
        scores[:, PERSON] = np.maximum(scores[:, PERSON], 0.2)  # every cell a weak person
    outputs = [a[None] for pair in levels.values() for a in pair]
    boxes, scores, classes = decode_nanodet(outputs, 64, 64, 0.1, max_candidates=10, max_detections=5)
    assert len(boxes) <= 5
    assert scores[0] == pytest.approx(0.8)
    assert classes[0] == PERSON
    assert np.all((boxes >= 0) & (boxes <= 64))  # clipped to the input, as upstream does


def test_per_class_thresholds_before_nms_keep_exactly_the_boxes_thresholding_after_it_keeps() -> None:
    """Random heads: thresholding each class before the class-wise NMS equals thresholding the NMS'd boxes after."""
    rng = np.random.default_rng(3)
    outputs = []
    for stride in (8, 16, 32):
        cells = (64 // stride) ** 2
        outputs += [rng.uniform(0, 0.6, (1, cells, 80)).astype(np.float32), rng.normal(0, 2, (1, cells, 44))]
    floors = np.full(80, np.inf, np.float32)
    floors[[PERSON, CAR, TRUCK]] = [0.4, 0.35, 0.5]
    after = decode_nanodet(outputs, 64, 64, 0.1, max_candidates=100_000, max_detections=100_000)
    keep = after[1] >= floors[after[2]]
    before = decode_nanodet(outputs, 64, 64, 0.1, class_min_scores=floors, max_candidates=100_000)
    assert len(before[0]) == keep.sum() > 10
    assert set(before[2].tolist()) == {PERSON, CAR, TRUCK}
    order_after, order_before = np.lexsort((after[1][keep], after[2][keep])), np.lexsort((before[1], before[2]))
    for a, b in zip((x[keep][order_after] for x in after), (x[order_before] for x in before), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="3 thresholds for 80 classes"):
        decode_nanodet(outputs, 64, 64, 0.1, class_min_scores=np.ones(3))


def test_the_detector_returns_only_what_passes_its_class_thresholds(models_dir: Path) -> None:
    detector = NanoDetDetector(load_model("tiny-nanodet", models_dir=models_dir), min_score=0.25)
    floors = np.full(80, np.inf, np.float32)
    floors[[PERSON, TRUCK]] = [0.85, 0.6]  # the person (0.8) is under its threshold; cars are not wanted
    found = detector.detect(IMAGE, floors)
    assert found.classes.tolist() == [TRUCK]
    assert found.scores.tolist() == pytest.approx([0.65])


def test_the_input_is_bgr_normalised_by_nanodets_mean_and_std() -> None:
    canvas = np.zeros((2, 3, 3), np.uint8)
    canvas[..., 0] = 255  # pure red in RGB
    tensor = NANODET_DEFAULTS.tensor(canvas)
    assert tensor.shape == (1, 3, 2, 3)
    assert tensor.dtype == np.float32
    np.testing.assert_allclose(tensor[0, :, 0, 0], [-103.53 / 57.375, -116.28 / 57.12, (255 - 123.675) / 58.395],
                               rtol=1e-6)  # fmt: skip


def test_the_normalisation_table_gives_the_same_numbers_as_the_per_pixel_maths() -> None:
    canvas = np.random.default_rng(3).integers(0, 256, (40, 56, 3), dtype=np.uint8)
    bgr = canvas[..., ::-1].astype(np.float32)
    reference = (bgr - np.asarray(NANODET_DEFAULTS.mean, np.float32)) / np.asarray(NANODET_DEFAULTS.std, np.float32)
    assert np.array_equal(NANODET_DEFAULTS.tensor(canvas)[0], reference.transpose(2, 0, 1))  # bit for bit
