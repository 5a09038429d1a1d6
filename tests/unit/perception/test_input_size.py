"""Detector inputs sized by a pixel budget (``PipelineConfig.detector_pixels``) for models that take any size."""

from __future__ import annotations

import numpy as np
import pytest

from core.perception import FramePipeline, PipelineConfig, load_models
from core.perception.geometry import input_size_for
from core.perception.pipeline import TWO_TILES_PIXELS

BUDGET = 2 * 416 * 416


@pytest.mark.parametrize(
    ("width", "height", "expected"),
    [
        (1280, 720, (768, 448)),  # scale 0.6, where 2 × 1 tiles at 416² see 0.54
        (960, 540, (768, 448)),
        (800, 600, (672, 512)),
        (1920, 1080, (768, 448)),
        (400, 300, (672, 512)),  # a small crop is enlarged, as letterboxing into 416² did
    ],
)
def test_the_input_is_the_largest_multiple_of_32_within_the_budget(width, height, expected) -> None:
    w, h = input_size_for(width, height, BUDGET)
    assert (w, h) == expected
    assert w % 32 == 0
    assert h % 32 == 0
    assert w * h <= BUDGET
    # The view fills the input up to less than one step of padding on each axis.
    scale = min(w / width, h / height)
    assert (w - width * scale) < 32
    assert (h - height * scale) < 32


def test_the_budget_keeps_the_view_aspect_and_never_goes_below_one_step() -> None:
    assert input_size_for(3000, 40, 2048) == (64, 32)
    assert input_size_for(10, 10, 1024, max_upscale=1.0) == (32, 32)
    with pytest.raises(ValueError, match="≥ 32² pixels"):
        input_size_for(100, 100, 500)
    with pytest.raises(ValueError, match="positive size"):
        input_size_for(0, 100, BUDGET)


def test_one_view_with_a_budget_runs_the_int8_detector_once_per_frame_at_the_budgeted_size() -> None:
    config = PipelineConfig(tiles=None, detector_pixels=BUDGET)
    assert config.detector == "nanodet-int8"
    assert BUDGET == TWO_TILES_PIXELS
    models = load_models(config)
    shapes: list[tuple[int, ...]] = []
    run = models.detector.model.run

    def recording(feeds, outputs=None):  # the real model, with its input shapes noted
        shapes.extend(np.shape(v) for v in feeds.values())
        return run(feeds, outputs)

    models.detector.model.run = recording  # type: ignore[method-assign]
    FramePipeline(config, 1280, 720, models=models).process(np.full((720, 1280, 3), 90, np.uint8))
    assert shapes == [(1, 3, 448, 768)]
    shapes.clear()
    # With an ROI the crop is what gets the budget. Tiles (the default) get it each; without a budget, 416².
    assert PipelineConfig().detector_pixels is None
    crop = FramePipeline(config, 1280, 720, [[[100, 500], [500, 500], [500, 700], [100, 700]]], models=models)
    crop.process(np.full((720, 1280, 3), 90, np.uint8))
    assert len(shapes) == 1
    assert shapes[0][2] * shapes[0][3] <= BUDGET
    assert shapes[0] != (1, 3, 416, 416)


def test_a_model_with_a_fixed_input_keeps_its_size_and_refuses_another() -> None:
    config = PipelineConfig(detector="nanodet", tiles=None, detector_pixels=BUDGET)  # the float original: 416² only
    models = load_models(config)
    assert not models.detector.free_axes
    assert models.detector.size == (416, 416)
    pipeline = FramePipeline(config, 1280, 720, models=models)
    assert pipeline.input_size(pipeline.views[0][0], models.detector) is None
    with pytest.raises(ValueError, match=r"takes only 416×416 inputs"):
        models.detector.detect(np.zeros((720, 1280, 3), np.uint8), size=(768, 448))
