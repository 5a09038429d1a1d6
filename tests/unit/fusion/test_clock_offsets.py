"""Clock offsets from the data: each camera's correction against a reference, from road users both see."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.classes import CLASS_INDEX, PERSON
from core.fusion.clock_offsets import (
    OffsetConfig,
    camera_points,
    disagrees,
    estimate_offsets,
    points_of,
    restamp,
    shift_points,
    shift_table,
    stamped_offset,
)
from core.fusion.detections import table_from_arrays
from core.fusion.offsets_file import (
    CameraClock,
    OffsetsFile,
    OffsetsFileError,
    offsets_document,
    offsets_from_dict,
    offsets_to_dict,
    read_offsets,
    write_offsets,
)
from core.fusion.projection import PlanDetections
from tests.offsets_factory import PERSON_GROUP, observe, road_users


@pytest.fixture(scope="module")
def users() -> list[dict[str, object]]:
    return road_users(1, 60.0)


@pytest.fixture(scope="module")
def reference(users) -> object:
    return observe(users, start_s=0.0, duration_s=60.0, fps=10.0, seed=1)


def test_no_cameras_give_no_reference_and_no_estimate() -> None:
    estimate = estimate_offsets({})
    assert (estimate.reference, estimate.cameras) == ("", {})


def test_cameras_without_points_give_no_estimate_and_say_why() -> None:
    empty = points_of(np.arange(10) / 10.0, np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64))
    estimate = estimate_offsets({"a": empty, "b": empty})
    b = estimate.cameras["b"]
    assert b.shift_s is None and b.confidence == 0.0
    assert "no road user" in b.reason


def test_cameras_that_see_different_places_give_no_estimate_and_low_confidence(users, reference) -> None:
    elsewhere = observe(users, start_s=0.37, duration_s=50.0, fps=10.0, seed=2)
    moved = points_of(elsewhere.frame_t, elsewhere.frame, elsewhere.xy + 500.0, elsewhere.group)
    b = estimate_offsets({"a": reference, "b": moved}).cameras["b"]
    assert b.shift_s is None and b.confidence == 0.0
    assert "share no road user" in b.reason and "±3 s" in b.reason


def test_cameras_that_record_at_different_times_give_no_estimate(users, reference) -> None:
    later = observe(road_users(1, 400.0), start_s=300.0, duration_s=30.0, fps=10.0, seed=2)
    b = estimate_offsets({"a": reference, "b": later}).cameras["b"]
    assert b.shift_s is None
    assert "do not record at the same time" in b.reason


@pytest.mark.parametrize("error_s", [0.0, 0.037, -0.1, 0.5, -1.3, 2.0])
def test_an_injected_offset_is_recovered_to_a_tenth_of_a_frame(users, reference, error_s: float) -> None:
    # The camera's frames fall between the reference's (0.37 s start at 10 fps): read between its frames.
    b = observe(users, start_s=0.37, duration_s=55.0, fps=10.0, stamp_error_s=error_s, seed=2)
    found = estimate_offsets({"a": reference, "b": b}).cameras["b"]
    assert found.shift_s == pytest.approx(-error_s, abs=0.01)
    assert found.confidence >= 0.9
    assert found.pairs > 1000
    assert disagrees(found.shift_s, found.confidence, found.frame_interval_s) == (abs(error_s) > 0.1)


def test_the_reference_is_the_first_camera_by_name_unless_given(users, reference) -> None:
    b = observe(users, start_s=0.0, duration_s=55.0, fps=10.0, stamp_error_s=0.5, seed=2)
    assert estimate_offsets({"z": reference, "b": b}).reference == "b"
    turned = estimate_offsets({"a": reference, "b": b}, reference="b").cameras["a"]
    assert turned.shift_s == pytest.approx(0.5, abs=0.01)  # the other way round
    with pytest.raises(KeyError):
        estimate_offsets({"a": reference}, reference="nope")


def test_the_residual_curve_of_one_road_user_is_the_truncated_quadratic() -> None:
    """One walker at 1 m/s seen by both cameras, noise-free: at a shift s off the truth by e the reference point
    is |v e| = e metres from the other camera's, so the residual is min(e^2, cap^2) / cap^2 (Euclidean, cap 1 m)."""
    t = np.arange(0, 20.0, 0.1)
    xy = np.stack([t - 10.0, np.zeros_like(t)], axis=1)
    a = points_of(t, np.arange(t.size), xy, np.full(t.size, PERSON_GROUP))
    late = shift_points(a, 0.4)  # stamped 0.4 s late: the correction is -0.4 s
    config = OffsetConfig(min_pairs=1, full_pairs=1, mahalanobis=0.0)
    found = estimate_offsets({"a": a, "b": late}, config=config).cameras["b"]
    assert found.shift_s == pytest.approx(-0.4, abs=1e-3)
    inside = np.isfinite(found.curve)
    e = found.grid_s[inside] + 0.4
    # Away from the recording's ends (where fewer frames overlap), the formula holds exactly.
    middle = np.abs(found.grid_s[inside]) < 2.0
    assert found.curve[inside][middle] == pytest.approx(np.minimum(e**2, 1.0)[middle], abs=1e-6)


def test_a_linear_drift_is_recovered_from_windows() -> None:
    users = road_users(3, 1500.0, rate_per_s=0.3)
    a = observe(users, start_s=0.0, duration_s=1500.0, fps=5.0, seed=1)
    b = observe(users, start_s=0.1, duration_s=1490.0, fps=5.0, stamp_error_s=0.3, drift_s_per_h=6.0, seed=2)
    config = OffsetConfig(drift_window_s=300.0)
    found = estimate_offsets({"a": a, "b": b}, config=config).cameras["b"]
    assert found.windows.shape[0] >= 4
    assert found.drift_s_per_h == pytest.approx(6.0, abs=0.5)
    assert found.shift_s == pytest.approx(-0.3, abs=0.02)  # at the camera's first frame


def test_a_short_recording_fits_no_drift(users, reference) -> None:
    b = observe(users, start_s=0.0, duration_s=55.0, fps=10.0, stamp_error_s=0.2, seed=2)
    assert estimate_offsets({"a": reference, "b": b}).cameras["b"].drift_s_per_h == 0.0


def _table(offset: float, fps: float = 10.0):  # type: ignore[no-untyped-def]
    frames = np.arange(5)
    return table_from_arrays(
        cameras=["cam1"],
        frame_camera=np.zeros(5, int),
        frame_number=frames,
        frame_t=np.round(offset + frames / fps, 6),
        camera=np.zeros(5, int),
        frame=frames,
        t=np.round(offset + frames / fps, 6),
        cls=np.full(5, PERSON),
        score=np.full(5, 0.9),
        box=np.zeros((5, 4)),
        ground_px=np.zeros((5, 2)),
        from_ankles=np.ones(5, bool),
    )


def test_the_stamped_offset_of_a_detections_table_and_a_shift_of_its_times() -> None:
    table = _table(0.39)
    assert stamped_offset(table, 0, 10.0) == pytest.approx(0.39)
    assert stamped_offset(table, 0) == pytest.approx(0.39)  # the rate from the frames themselves
    moved = shift_table(table, {"cam1": -0.02})
    assert moved.frame_t == pytest.approx(table.frame_t - 0.02)
    assert moved.t == pytest.approx(table.t - 0.02)
    assert shift_table(table, {"other": 1.0}) is table
    assert restamp(table, 0.89, 10.0).frame_t == pytest.approx(table.frame_t + 0.5)  # typed half a second later
    assert restamp(table, 0.3904, 10.0) is table  # under a millisecond: the file's rounding, left alone


def test_camera_points_keep_the_valid_plan_points_and_their_frames() -> None:
    table = _table(0.0)
    xy = np.stack([0.1 * np.arange(5.0), np.zeros(5)], axis=1)
    valid = np.array([True, True, False, True, True])
    plan = PlanDetections(xy=xy, cov=np.tile(np.eye(2) * 0.01, (5, 1, 1)), valid=valid)
    points = camera_points(table, plan)["cam1"]
    assert points.frame.tolist() == [0, 1, 3, 4]
    assert points.frame_t == pytest.approx(np.arange(5) / 10.0)
    assert points.velocity[0] == pytest.approx([1.0, 0.0])  # 0.1 m per 0.1 s to the next frame's point
    assert points.velocity[1] == pytest.approx([1.0, 0.0])  # no next point: from the previous one
    assert points.cov is not None and points.cov.shape == (4, 2, 2)
    assert CLASS_INDEX["person"] == PERSON


def test_the_offsets_file_round_trips_and_its_document_adds_the_typed_offsets(users, reference, tmp_path) -> None:
    b = observe(users, start_s=0.39, duration_s=55.0, fps=10.0, stamp_error_s=0.5, seed=2)
    estimate = estimate_offsets({"cam1": reference, "cam2": b})
    doc = offsets_document(estimate, {"cam1": 0.0, "cam2": 0.89}, inputs="abc")
    assert doc.cameras["cam2"].offset_s == pytest.approx(0.39, abs=0.01)
    assert doc.cameras["cam2"].correction_s == pytest.approx(-0.5, abs=0.01)
    assert doc.cameras["cam1"].confidence == 1.0
    path = tmp_path / "offsets.json"
    write_offsets(path, doc)
    again = read_offsets(path)
    assert offsets_to_dict(again) == offsets_to_dict(doc)
    assert again.reference == "cam1" and again.inputs == "abc"
    data = json.loads(path.read_text())
    assert set(data["cameras"]["cam2"]) >= {"offset_s", "drift_s_per_h", "confidence", "typed_offset_s"}


def test_the_design_documents_example_reads() -> None:
    example = {"reference": "cam1", "cameras": {"cam2": {"offset_s": 0.39, "drift_s_per_h": 0.0, "confidence": 0.97,
                                                        "typed_offset_s": 0.40}}}  # fmt: skip
    doc = offsets_from_dict(example)
    assert doc.cameras["cam2"] == CameraClock(0.39, 0.0, 0.97, 0.40)
    assert offsets_to_dict(doc) == example


def test_a_bad_offsets_file_names_every_problem_with_its_place(tmp_path: Path) -> None:
    bad = {"reference": "", "cameras": {"cam2": {"offset_s": "soon", "confidence": 1.5, "colour": 1},
                                        "cam3": {"drift_s_per_h": 0.0}}, "extra": 1}  # fmt: skip
    with pytest.raises(OffsetsFileError) as caught:
        offsets_from_dict(bad)
    text = str(caught.value)
    for needle in ("unknown key(s) extra", "reference:", "cameras.cam2.offset_s", "cameras.cam2.confidence",
                   "unknown key(s) colour", "cameras.cam3.offset_s: missing"):  # fmt: skip
        assert needle in text
    for value in (None, [], "x"):
        with pytest.raises(OffsetsFileError):
            offsets_from_dict(value)
    path = tmp_path / "o.json"
    path.write_text("{not json")
    with pytest.raises(OffsetsFileError, match="not JSON"):
        read_offsets(path)
    with pytest.raises(OffsetsFileError, match="cannot be read"):
        read_offsets(tmp_path / "missing.json")
    with pytest.raises(OffsetsFileError):
        write_offsets(path, OffsetsFile("cam1", {"cam2": CameraClock(float("nan"))}))
