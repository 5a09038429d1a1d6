"""NanoDet against CenterNet on the annotated vtest.avi frames of test_real_footage.py.

Both run the whole stage (Lightning per person box, keypoint check) on the same six frames and
34 pedestrians, on the whole frame (no tiles); CenterNet with ``CENTERNET_MIN_SCORES``, NanoDet
with ``NANODET_MIN_SCORES`` (person 0.4). docs/perception.md has the figures (2026-12-12:
CenterNet 33/34, 0 false; NanoDet 32/34, 0 false). The default, tiled pipeline is checked on the
same frames in test_real_footage.py.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from core.perception import (
    CENTERNET_MIN_SCORES,
    NANODET_MIN_SCORES,
    FramePipeline,
    PipelineConfig,
    detect_clip,
    load_models,
)

from .footage import VISIBLE, VTEST, match, visible_frames

pytestmark = pytest.mark.slow  # real models on real footage

NANODET = PipelineConfig(detector="nanodet", min_scores=NANODET_MIN_SCORES, tiles=None)
CENTERNET = PipelineConfig(detector="centernet", min_scores=CENTERNET_MIN_SCORES, tiles=None)


def _records(config: PipelineConfig) -> dict[int, dict]:
    if not VTEST.exists():
        pytest.skip("Debian package opencv-doc is not installed (apt-get install opencv-doc)")
    models = load_models(config)
    return {r["frame"]: r for r in detect_clip(VTEST, "cam1", frames=sorted(VISIBLE), models=models, config=config)}


def _score(records: dict[int, dict]) -> tuple[int, int]:
    found = false_positives = 0
    for frame, visible in VISIBLE.items():
        hits, wrong = match([o for o in records[frame]["objects"] if o["class"] == "person"], visible)
        found, false_positives = found + hits, false_positives + wrong
    return found, false_positives


@pytest.fixture(scope="module")
def nanodet_records() -> dict[int, dict]:
    return _records(NANODET)


def test_nanodet_finds_the_pedestrians_about_as_well_as_centernet(nanodet_records) -> None:
    total = sum(len(v) for v in VISIBLE.values())
    found, false_positives = _score(nanodet_records)
    centernet_found, centernet_false = _score(_records(CENTERNET))
    assert found / total >= 0.9, f"NanoDet recall {found}/{total}"
    assert false_positives <= 1, f"NanoDet: {false_positives} false people"
    assert abs(found - centernet_found) <= 2, f"NanoDet {found}, CenterNet {centernet_found} of {total}"
    assert centernet_false <= 1


def test_at_720p_nanodet_still_finds_nine_in_ten_with_nothing_false() -> None:
    """The annotated frames stretched to 1280 × 720 like the benchmark clip: NanoDet sees them at 416 px across.

    2026-12-12: CenterNet 33/34, NanoDet 31/34 (the extra miss: frame 700, a man half behind the sign post), 0 false.
    """
    frames = {index: np.asarray(cv2.resize(frame, (1280, 720)), dtype=np.uint8)
              for index, frame in visible_frames().items()}  # fmt: skip
    sx, sy = 1280 / 768, 720 / 576
    results = {}
    for name, config in (("centernet", CENTERNET), ("nanodet", NANODET)):
        pipeline = FramePipeline(config, 1280, 720, models=load_models(config))
        found = false_positives = 0
        for index, frame in frames.items():
            people = [o for o in pipeline.process(frame) if o["class"] == "person"]
            hits, wrong = match(people, [(x * sx, y * sy) for x, y in VISIBLE[index]])
            found, false_positives = found + hits, false_positives + wrong
        results[name] = (found, false_positives)
    total = sum(len(v) for v in VISIBLE.values())
    (found, false_positives), (centernet_found, _) = results["nanodet"], results["centernet"]
    assert found / total >= 0.9, results
    assert false_positives <= 1, results
    assert centernet_found - found <= 3, results


def test_nanodet_people_have_upright_boxes_and_ankles(nanodet_records) -> None:
    people = [o for r in nanodet_records.values() for o in r["objects"] if o["class"] == "person"]
    for person in people:
        x1, y1, x2, y2 = person["box"]
        assert 0 <= x1 < x2 <= 768
        assert 0 <= y1 < y2 <= 576
        assert 25 <= y2 - y1 <= 200
        assert 0.2 <= (x2 - x1) / (y2 - y1) <= 1.0
    assert sum(p["ground_source"] == "ankles" for p in people) >= 0.8 * len(people)


def test_nanodet_finds_the_parked_van_and_car_in_every_frame_once(nanodet_records) -> None:
    for record in nanodet_records.values():
        vehicles = [o for o in record["objects"] if o["class"] in ("car", "truck", "bus", "motorcycle")]
        boxes = np.array([o["box"] for o in vehicles])
        assert len(vehicles) == 2, vehicles  # the van (NanoDet calls it a car) and the car behind it, nothing else
        assert any(b[0] > 630 and b[2] < 730 and b[3] < 110 for b in boxes)  # the white van
        assert any(b[0] > 720 and b[3] < 110 for b in boxes)  # the car at the right edge


def test_nanodet_sees_nothing_in_an_empty_scene() -> None:
    models = load_models(NANODET)
    grey = np.full((576, 768, 3), 128, np.uint8)
    assert FramePipeline(NANODET, 768, 576, models=models).process(grey) == []


def test_the_int8_default_detector_finds_the_people_its_float_original_finds() -> None:
    """nanodet-int8 (the default) against nanodet on the same views (2 × 1 tiles at 416², what the float model
    takes): the same people on the annotated frames.

    2026-12-12: both 32/34 with 0 false (docs/perception.md, *int8 NanoDet*); every float person box has an int8
    box at IoU ≥ 0.7.
    """
    from core.perception.geometry import box_iou

    assert PipelineConfig().detector == "nanodet-int8"
    int8 = PipelineConfig(tiles=(2, 1), detector_pixels=None)
    records = {name: _records(config) for name, config in (("int8", int8), ("fp32", replace(int8, detector="nanodet")))}
    scores = {name: _score(found) for name, found in records.items()}
    assert scores["int8"][0] >= scores["fp32"][0] - 1, scores
    assert scores["int8"][1] <= 1, scores
    matched = total = 0
    for frame in VISIBLE:
        boxes = {
            name: np.array([o["box"] for o in found[frame]["objects"] if o["class"] == "person"]).reshape(-1, 4)
            for name, found in records.items()
        }
        total += len(boxes["fp32"])
        if len(boxes["fp32"]) and len(boxes["int8"]):
            matched += int((box_iou(boxes["fp32"], boxes["int8"]).max(axis=1) >= 0.7).sum())
    assert matched >= total - 1, f"{matched} of {total} float person boxes have an int8 box at IoU ≥ 0.7"
