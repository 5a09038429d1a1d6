"""Tiled detection: tile layout, truncation at tile sides, stitching, and the merge through the pipeline.

Two kinds of detector run through ``FramePipeline``:

* a tiny ONNX model (the ``yolo_detector`` layout, a constant output as in ``test_adapters.py``):
  it reports the same boxes in every view, so each view's box must come back at that view's place
  in frame pixels, and a box that fills a tile from side to side is one road user cut by the tile
  edge: its two halves are stitched into one;
* a detector that really looks at the picture: it finds white rectangles, but like the real models
  only those at least ``MIN_INPUT_PX`` tall *in its input* (the letterboxed view), so a small
  person is found only in a tile, and a person standing across a tile edge is seen whole in one
  tile and cut in the other — it must come back once, with the whole box.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from core.perception import FramePipeline, PipelineConfig
from core.perception.detections import Detections
from core.perception.detectors import Detector
from core.perception.geometry import nms
from core.perception.pipeline import Models
from core.perception.tiles import (
    merge_views,
    parse_tiles,
    stitch_fragments,
    tile_rects,
    truncated_sides,
    view_rects,
)
from core.perception.timing import StageTimer

from .tiny_models import constant_model, write_manifest


@pytest.mark.parametrize(
    ("crop", "tiles", "overlap", "expected"),
    [
        ((0, 0, 180, 100), (1, 1), 0.2, [(0, 0, 180, 100)]),
        ((0, 0, 180, 100), (2, 1), 0.2, [(0, 0, 100, 100), (80, 0, 180, 100)]),  # 100-px tiles, 20 px shared
        ((0, 0, 200, 100), (2, 1), 0.0, [(0, 0, 100, 100), (100, 0, 200, 100)]),
        ((10, 20, 270, 220), (3, 2), 0.25, [  # tiles 104 × 114.3, steps 78 and 85.7
            (10, 20, 114, 134), (88, 20, 192, 134), (166, 20, 270, 134),
            (10, 106, 114, 220), (88, 106, 192, 220), (166, 106, 270, 220),
        ]),
    ],
)  # fmt: skip
def test_tiles_cover_the_crop_and_overlap_by_the_share_asked(crop, tiles, overlap, expected) -> None:
    assert tile_rects(crop, tiles, overlap) == expected


def test_bad_tilings_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 1 × 1"):
        tile_rects((0, 0, 10, 10), (0, 1), 0.2)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        tile_rects((0, 0, 10, 10), (2, 1), 1.0)
    with pytest.raises(ValueError, match="tile_overlap"):
        PipelineConfig(tiles=(2, 1), tile_overlap=-0.1)
    with pytest.raises(ValueError, match="at least"):
        PipelineConfig(tiles=(2, 0))


@pytest.mark.parametrize(
    ("text", "tiles"), [("off", None), ("", None), ("1x1", None), ("2x1", (2, 1)), (" 3X2 ", (3, 2)), ("4×3", (4, 3))]
)
def test_tile_settings_are_read_as_columns_by_rows(text, tiles) -> None:
    assert parse_tiles(text) == tiles


@pytest.mark.parametrize("text", ["2", "2x", "x1", "2x1x1", "two", "9x1", "0x1"])
def test_a_tile_setting_that_is_not_columns_by_rows_is_refused(text) -> None:
    with pytest.raises(ValueError):
        parse_tiles(text)


def test_the_whole_crop_is_a_view_only_when_asked_and_one_tile_is_the_crop() -> None:
    crop = (0, 0, 180, 100)
    assert view_rects(crop, None, 0.2, False) == [(crop, False)]
    assert view_rects(crop, (1, 1), 0.2, False) == [(crop, False)]
    assert [v for v, _ in view_rects(crop, (2, 1), 0.2, True)] == [crop, (0, 0, 100, 100), (80, 0, 180, 100)]
    assert [t for _, t in view_rects(crop, (2, 1), 0.2, False)] == [True, True]


def test_only_tile_sides_inside_the_crop_cut_a_box() -> None:
    crop, tile = (0, 0, 180, 100), (80, 0, 180, 100)  # the right tile: its left side is inside the crop
    boxes = np.array([[80.5, 10, 120, 60], [120, 0, 180, 100], [100, 20, 140, 80]], np.float32)
    cut = truncated_sides(boxes, tile, crop, tolerance=2.0)
    assert cut.tolist() == [[True, False, False, False], [False] * 4, [False] * 4]  # frame borders cut nothing


def test_without_truncation_the_merge_is_class_group_nms() -> None:
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 200, (40, 2))
    boxes = np.concatenate([xy, xy + rng.uniform(10, 60, (40, 2))], axis=1).astype(np.float32)
    scores = rng.uniform(0.3, 1.0, 40).astype(np.float32)
    groups = rng.integers(0, 3, 40)
    kept = merge_views(boxes, scores, groups, np.zeros((40, 4), bool), iou=0.5)
    np.testing.assert_array_equal(kept, nms(boxes, scores, 0.5, groups))
    assert merge_views(np.zeros((0, 4)), np.zeros(0), np.zeros(0, int), None, iou=0.5).size == 0


def test_a_fragment_cut_by_a_tile_side_gives_way_to_the_whole_box_even_when_it_scores_higher() -> None:
    whole = [90, 10, 110, 70]  # a person seen whole in the left tile
    fragment = [100, 10, 110, 70]  # its right half, cut by the right tile's left side: IoU 0.5, all inside
    other_group = [100, 10, 110, 70]  # a bicycle at the same place is not the person
    boxes = np.array([whole, fragment, other_group], np.float32)
    cut = np.array([[False] * 4, [True, False, False, False], [True, False, False, False]])
    kept = merge_views(boxes, np.array([0.6, 0.9, 0.5]), np.array([0, 0, 1]), cut, iou=0.5)
    assert kept.tolist() == [0, 2]


def test_a_small_person_seen_at_two_scales_is_one_but_two_people_side_by_side_in_one_view_stay_two() -> None:
    whole_view = [613, 174, 627, 194]  # the whole frame's box of a 20-px person
    tile_view = [617, 175, 625, 191]  # the tile's box of the same person: IoU 0.46, inside the other
    boxes = np.array([whole_view, tile_view], np.float32)
    scores, groups = np.array([0.5, 0.7]), np.array([0, 0])
    assert merge_views(boxes, scores, groups, None, iou=0.5, views=np.array([-1, 3])).tolist() == [1]
    assert merge_views(boxes, scores, groups, None, iou=0.5, views=np.array([3, 3])).tolist() == [1, 0]
    assert merge_views(boxes, scores, groups, None, iou=0.5).tolist() == [1, 0]  # one view: plain NMS


def test_fragments_of_a_bus_across_three_tiles_are_stitched_into_one_box() -> None:
    boxes = np.array([
        [40, 20, 100, 60],  # left tile: cut on its right
        [80, 22, 160, 61],  # middle tile: cut on both sides
        [140, 21, 170, 60],  # right tile: cut on its left
        [85, 70, 95, 90],  # a person below: not part of it
    ], np.float32)  # fmt: skip
    cut = np.array([[0, 0, 1, 0], [1, 0, 1, 0], [1, 0, 0, 0], [0, 0, 0, 0]], bool)
    out, scores, flags, source = stitch_fragments(boxes, np.array([0.5, 0.8, 0.4, 0.9]), np.array([2, 2, 2, 0]), cut)
    assert len(out) == 2
    np.testing.assert_allclose(out[0], [40, 20, 170, 61])
    assert scores[0] == pytest.approx(0.8)
    assert source.tolist() == [1, 3]
    assert not flags.any(), "the stitched bus is not cut any more"


def test_fragments_that_do_not_line_up_across_the_cut_stay_apart() -> None:
    boxes = np.array([[40, 20, 100, 40], [80, 60, 160, 90]], np.float32)  # cut on facing sides, but one above
    cut = np.array([[0, 0, 1, 0], [1, 0, 0, 0]], bool)
    out, *_ = stitch_fragments(boxes, np.array([0.5, 0.5]), np.array([2, 2]), cut)
    assert len(out) == 2


# --- a tiny ONNX model through the pipeline --------------------------------------------------------------------

#: A 180 × 100 frame: 2 × 1 tiles with 20 % overlap are 100 × 100 at x 0 and 80, each shown at 0.64 in the
#: 64 × 64 input; the whole frame is shown at 64 / 180 with 14 px of padding above and below.
FRAME_W, FRAME_H = 180, 100


def _tile_to_frame(x: float, y: float, tile_x: float) -> tuple[float, float]:
    return tile_x + x / 0.64, y / 0.64


def _constant_rows() -> np.ndarray:
    """(1, 84, 2): a person at the input's centre, and a truck filling the input from side to side."""
    rows = np.zeros((2, 84), np.float32)
    rows[0, :4], rows[0, 4 + 0] = [32, 32, 8, 24], 0.9  # person: x 28..36, y 20..44 in the input
    rows[1, :4], rows[1, 4 + 7] = [32, 32, 62, 40], 0.8  # truck: x 1..63, y 12..52
    return rows.T[None]


@pytest.fixture
def tiny_dir(tmp_path: Path) -> Path:
    constant_model(tmp_path / "yolo.onnx", _constant_rows())
    write_manifest(tmp_path, [{"name": "tiny-yolo", "file": "yolo.onnx", "adapter": "yolo_detector"}])
    return tmp_path


def _tiny_config(models_dir: Path, **changes) -> PipelineConfig:
    return PipelineConfig(detector="tiny-yolo", pose=None, models_dir=models_dir, tiles=(2, 1), tile_overlap=0.2,
                          min_scores={"person": 0.5, "truck": 0.5}, **changes)  # fmt: skip


def test_tiny_model_boxes_come_back_once_per_view_in_frame_pixels(tiny_dir: Path) -> None:
    pipeline = FramePipeline(_tiny_config(tiny_dir, tile_whole=False), FRAME_W, FRAME_H)
    assert [v for v, _, _ in pipeline.views] == [(0, 0, 100, 100), (80, 0, 180, 100)]
    found = pipeline.detect_objects(np.zeros((FRAME_H, FRAME_W, 3), np.uint8))
    people = found.boxes[found.classes == 0]
    people = people[np.argsort(people[:, 0])]
    # The model "sees" a person at its input's centre in each tile: one per tile, at that tile's centre.
    expected = [[*_tile_to_frame(28, 20, tx), *_tile_to_frame(36, 44, tx)] for tx in (0, 80)]
    np.testing.assert_allclose(people, expected, atol=1e-3)
    # The truck fills each tile from side to side: cut by the shared tile edge in both, stitched into one box.
    trucks = found.boxes[found.classes == 7]
    assert len(trucks) == 1
    np.testing.assert_allclose(trucks[0], [*_tile_to_frame(1, 12, 0), *_tile_to_frame(63, 52, 80)], atol=1e-3)
    assert pipeline.timer.calls["model:tiny-yolo"] == 2


def test_with_the_whole_frame_too_the_truck_still_comes_back_once(tiny_dir: Path) -> None:
    pipeline = FramePipeline(_tiny_config(tiny_dir, tile_whole=True), FRAME_W, FRAME_H)
    found = pipeline.detect_objects(np.zeros((FRAME_H, FRAME_W, 3), np.uint8))
    assert int(np.sum(found.classes == 7)) == 1
    # Three people: the whole frame's centre (x 90) and each tile's (x 50, 130); none overlaps another.
    centres = np.sort((found.boxes[found.classes == 0, 0] + found.boxes[found.classes == 0, 2]) / 2)
    np.testing.assert_allclose(centres, [50, 90, 130], atol=1e-3)
    assert pipeline.timer.calls["model:tiny-yolo"] == 3


# --- a detector that looks at the picture --------------------------------------------------------------------

MIN_INPUT_PX = 12  # the blob detector misses anything shorter than this in its 128 × 128 input


class BlobDetector(Detector):
    """Finds white rectangles (person class, score 0.9 − 0.001 × area rank), like a real model only when
    they are ≥ ``MIN_INPUT_PX`` tall after letterboxing the view to 128 × 128 (top-left, no upscaling)."""

    def __init__(self) -> None:  # no ONNX model: the picture itself is the "model output"
        self.timer = StageTimer()
        self.size = (128, 128)
        self.keypoints = None
        self.class_map = None

    def detect(
        self, image: np.ndarray, class_min_scores: np.ndarray | None = None, size: tuple[int, int] | None = None
    ) -> Detections:
        assert class_min_scores is None or class_min_scores[0] == 0.5  # the pipeline passes its thresholds
        assert size is None  # no free_axes attribute: a fixed-size model
        scale = min(128 / image.shape[1], 128 / image.shape[0], 1.0)
        count, _, stats, _ = cv2.connectedComponentsWithStats((image[..., 0] > 200).astype(np.uint8))
        rows = [s for s in stats[1:count] if s[3] * scale >= MIN_INPUT_PX]
        boxes = np.array([[x, y, x + w, y + h] for x, y, w, h, _ in rows], np.float32).reshape(-1, 4)
        self.timer.add("model:blobs", 0.0)
        return Detections.create(boxes, np.full(len(boxes), 0.9), np.zeros(len(boxes), np.int64))


def _blob_pipeline(**changes) -> FramePipeline:
    config = PipelineConfig(pose=None, min_scores={"person": 0.5}, **changes)
    detector = BlobDetector()
    return FramePipeline(config, 640, 360, models=Models(detector, None, None, None, detector.timer))


def _picture(*boxes: tuple[int, int, int, int]) -> np.ndarray:
    rgb = np.zeros((360, 640, 3), np.uint8)
    for x1, y1, x2, y2 in boxes:
        rgb[y1:y2, x1:x2] = 255
    return rgb


# The whole 640 × 360 frame is shown at 0.2 in the 128-px input, a 356 × 360 tile (2 × 1) at 0.356.
SMALL = (100, 200, 110, 240)  # 40 px tall: 8 px in the whole frame's input, 14 px in a tile's
ACROSS = (340, 150, 370, 206)  # 56 px tall (11 px in the whole frame's input), across the left tile's right side
TALL = (500, 20, 560, 340)  # 320 px tall: found in every view that holds it


def test_a_small_person_is_found_only_with_tiles() -> None:
    rgb = _picture(SMALL)
    assert len(_blob_pipeline(tiles=None).detect_objects(rgb)) == 0
    found = _blob_pipeline(tiles=(2, 1)).detect_objects(rgb)
    np.testing.assert_allclose(found.boxes, [SMALL])


@pytest.mark.parametrize("whole", [True, False])
def test_a_person_across_a_tile_edge_comes_back_once_with_the_box_of_the_tile_that_saw_it_whole(whole) -> None:
    pipeline = _blob_pipeline(tiles=(2, 1), tile_overlap=0.2, tile_whole=whole)
    assert [v for v, _, t in pipeline.views if t] == [(0, 0, 356, 360), (284, 0, 640, 360)]
    found = pipeline.detect_objects(_picture(SMALL, ACROSS, TALL))
    order = np.argsort(found.boxes[:, 0])
    np.testing.assert_allclose(found.boxes[order], [SMALL, ACROSS, TALL])


def test_a_person_cut_in_both_of_two_rows_is_stitched_when_only_tiles_run() -> None:
    pipeline = _blob_pipeline(tiles=(2, 2), tile_overlap=0.2, tile_whole=False)
    found = pipeline.detect_objects(_picture(TALL))
    np.testing.assert_allclose(found.boxes, [TALL])  # taller than a tile: cut in the top and bottom rows
