"""The core's one failure convention: every expected failure at its edge raises a ``CoreError`` with problems."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.site_file import SiteFileError, parse_site_file
from core.fusion.detections import DetectionsError
from core.fusion.mapping import CalibrationError
from core.geometry import GeometryError, fit_homography
from core.measures.problems import TrajectoryError
from core.perception.errors import ClipError, DetectionsFileError, ModelFileError, PerceptionError, RoiError
from core.problems import CoreError, Problem
from video_ingest.probe import ProbeError

ERRORS = [
    TrajectoryError([Problem("nan", "Column x is NaN at line 4."), Problem("time_backwards", "Time goes back.")]),
    DetectionsError("not an object", source="cam1.jsonl", line=3, camera="cam1", frame=7),
    CalibrationError("cam1", "no image_size; give [width, height] in pixels"),
    PerceptionError("the perception stage cannot go on"),
    ModelFileError("models/x.onnx", "the file is missing"),
    ClipError("clip.mp4: no such clip; upload it again"),
    RoiError("the region of interest lies outside the frame"),
    DetectionsFileError("cam1.jsonl", 12, "not JSON"),
    GeometryError("collinear_points", "The image points of all pairs lie (nearly) on one line."),
    SiteFileError(["name: the site needs a name", "zones[0] (z).kind: use one of crosswalk, sidewalk"]),
    ProbeError("empty", "clip.mp4 is empty (0 bytes); copy the clip again from the recorder."),
]


@pytest.mark.parametrize("error", ERRORS, ids=lambda e: type(e).__name__)
def test_every_expected_failure_of_the_core_is_a_core_error_and_a_value_error(error: CoreError) -> None:
    assert isinstance(error, CoreError)
    assert isinstance(error, ValueError)
    assert error.problems
    assert all(isinstance(p, Problem) for p in error.problems)
    assert error.code == error.problems[0].code
    assert str(error) == "\n".join(p.message for p in error.problems)
    assert all(p.message in error.message for p in error.problems)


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


def test_a_geometry_error_is_built_from_a_code_and_a_message() -> None:
    error = GeometryError("too_few_points", "At least 4 point pairs are needed to fit a homography, got 3.")
    assert error.problems == (
        Problem("too_few_points", "At least 4 point pairs are needed to fit a homography, got 3."),
    )
    assert error.code == "too_few_points"
    assert error.message == str(error) == "At least 4 point pairs are needed to fit a homography, got 3."


def test_a_homography_from_collinear_points_raises_the_code_it_used_to_return() -> None:
    image = np.column_stack([np.linspace(100.0, 1000.0, 6), np.linspace(200.0, 600.0, 6)])
    plan = image * 0.01
    with pytest.raises(GeometryError) as raised:
        fit_homography(image, plan, None)
    assert raised.value.code == "collinear_points"
    assert raised.value.message == (
        "The image points of all pairs lie (nearly) on one line, so the homography is not determined (it needs 4 "
        "points with no three collinear). Move points off the line or add pairs spread over the area."
    )
    assert isinstance(raised.value, CoreError)


def test_a_bad_site_file_raises_a_site_file_error_listing_every_problem() -> None:
    data = {
        "name": "",
        "cameras": [
            {"name": "cam1", "model": "omni", "image_size": [640, 480], "K": [[1, 0], [0, 1]]},
            {
                "name": "cam2",
                "image_size": [640, 480],
                "K": [[500, 0, 320], [0, 500, 240], [0, 0, 1]],
                "dist": [0, 0, 0],
            },
        ],
        "zones": [{"name": "z", "kind": "lake", "polygon": [[0, 0], [1, 0], [0, 1]]}],
    }
    with pytest.raises(SiteFileError) as raised:
        parse_site_file(data)
    problems = [
        "name: the site needs a name",
        "cameras[0] (cam1).model: 'omni' is not one of pinhole, fisheye",
        "cameras[0] (cam1).K: must be a 3×3 matrix of finite numbers",
        "cameras[1] (cam2): A pinhole camera needs 4 or 5 distortion coefficients (k1 k2 p1 p2 [k3]), got 3; "
        "supply k1 k2 p1 p2 [k3] or choose the fisheye model.",
        "zones[0] (z).kind: use one of crosswalk, sidewalk, roadway, approach",
    ]
    assert raised.value.problems == tuple(Problem("site_file", p) for p in problems)
    assert raised.value.code == "site_file"
    assert raised.value.message == "The site file has problems: " + "; ".join(problems)
    assert str(raised.value) == "\n".join(problems)


def test_a_site_file_that_is_not_an_object_is_one_problem() -> None:
    with pytest.raises(SiteFileError) as raised:
        parse_site_file([1, 2])
    assert len(raised.value.problems) == 1
    assert raised.value.message == (
        'The site file has problems: the file must hold one JSON object {"name": ..., "cameras": [...]}'
    )
