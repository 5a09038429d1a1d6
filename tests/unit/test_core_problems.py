"""The core's one failure convention: every expected failure at its edge raises a ``CoreError`` with problems."""

from __future__ import annotations

import pytest

from core.fusion.detections import DetectionsError
from core.fusion.mapping import CalibrationError
from core.measures.problems import TrajectoryError
from core.perception.errors import ClipError, DetectionsFileError, ModelFileError, PerceptionError, RoiError
from core.problems import CoreError, Problem

ERRORS = [
    TrajectoryError([Problem("nan", "Column x is NaN at line 4."), Problem("time_backwards", "Time goes back.")]),
    DetectionsError("not an object", source="cam1.jsonl", line=3, camera="cam1", frame=7),
    CalibrationError("cam1", "no image_size; give [width, height] in pixels"),
    PerceptionError("the perception stage cannot go on"),
    ModelFileError("models/x.onnx", "the file is missing"),
    ClipError("clip.mp4: no such clip; upload it again"),
    RoiError("the region of interest lies outside the frame"),
    DetectionsFileError("cam1.jsonl", 12, "not JSON"),
]


@pytest.mark.parametrize("error", ERRORS, ids=lambda e: type(e).__name__)
def test_every_expected_failure_of_the_core_is_a_core_error_and_a_value_error(error: CoreError) -> None:
    assert isinstance(error, CoreError)
    assert isinstance(error, ValueError)
    assert error.problems
    assert all(isinstance(p, Problem) for p in error.problems)
    assert error.code == error.problems[0].code
    assert error.message == str(error) == "\n".join(p.message for p in error.problems)


def test_a_core_error_says_every_problem_one_per_line_and_its_code_is_the_first() -> None:
    error = CoreError([Problem("nan", "x is NaN at line 4."), Problem("empty_file", "The file is empty.")])
    assert error.code == "nan"
    assert error.message == "x is NaN at line 4.\nThe file is empty."
    assert str(error) == error.message
    assert error.problems == (Problem("nan", "x is NaN at line 4."), Problem("empty_file", "The file is empty."))


def test_a_core_error_needs_a_problem() -> None:
    with pytest.raises(ValueError, match="at least one problem"):
        CoreError([])


def test_the_existing_errors_keep_their_constructors_and_their_text() -> None:
    assert str(DetectionsError("bad box", source="a.jsonl", line=2, camera="cam1", frame=5)) == (
        "a.jsonl, line 2: camera 'cam1' frame 5: bad box"
    )
    assert DetectionsError("bad box").code == "detections"
    assert (
        str(CalibrationError("cam1", "H must be a finite 3x3 matrix")) == "camera 'cam1': H must be a finite 3x3 matrix"
    )
    assert CalibrationError("cam1", "x").code == "calibration"
    model = ModelFileError("models/x.onnx", "checksum mismatch")
    assert (str(model), model.code, model.problem) == (
        "models/x.onnx: checksum mismatch",
        "model_file",
        "checksum mismatch",
    )
    detections = DetectionsFileError("cam1.jsonl", 0, "no such detections file")
    assert (str(detections), detections.code, detections.line) == (
        "cam1.jsonl: no such detections file",
        "detections_file",
        0,
    )
    assert (str(ClipError("frame 3 requested")), ClipError("x").code) == ("frame 3 requested", "clip")
    assert (str(RoiError("outside")), RoiError("x").code) == ("outside", "roi")
    assert isinstance(ModelFileError("m", "p"), PerceptionError)
    trajectories = TrajectoryError([Problem("nan", "a"), Problem("no_tracks", "b")])
    assert (str(trajectories), trajectories.code) == ("a\nb", "nan")
