"""Detections-file dicts -> columnar table: ground-point rule, sorting, and bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from core.classes import CLASS_INDEX
from core.fusion.detections import (
    DetectionsError,
    concat_tables,
    empty_table,
    ground_points,
    table_from_records,
)
from core.perception.io import CheckedRecord, check_record, read_detections, write_detections


def person(box: list[float], ankles: tuple[tuple[float, float, float], tuple[float, float, float]] | None) -> dict:
    kp = [[0.0, 0.0, 0.9] for _ in range(17)]
    if ankles is not None:
        kp[15], kp[16] = list(ankles[0]), list(ankles[1])
    return {"class": "person", "score": 0.9, "box": box, "keypoints": kp if ankles is not None else None}


def frame(camera: str, number: int, t: float, objects: list[dict[str, Any]]) -> dict[str, Any]:
    return {"camera": camera, "frame": number, "t": t, "objects": objects}


def test_an_empty_file_gives_an_empty_table() -> None:
    table = table_from_records([], source="cam1.jsonl")
    assert len(table) == 0
    assert table.n_frames == 0
    assert table.cameras == ()


def test_frames_without_objects_are_kept_as_frames() -> None:
    table = table_from_records([frame("cam1", 0, 0.0, []), frame("cam1", 1, 0.1, [])])
    assert table.n_frames == 2
    assert len(table) == 0


@pytest.mark.parametrize(
    ("ankles", "expected", "from_ankles"),
    [
        (((100.0, 200.0, 0.9), (110.0, 204.0, 0.8)), (105.0, 202.0), True),
        (((100.0, 200.0, 0.9), (110.0, 204.0, 0.2)), (105.0, 210.0), False),  # one ankle unsure
        (None, (105.0, 210.0), False),  # no key points at all
    ],
)
def test_a_persons_ground_point_is_the_ankle_midpoint_only_when_both_ankles_are_sure(
    ankles: Any, expected: tuple[float, float], from_ankles: bool
) -> None:
    table = table_from_records([frame("cam1", 0, 0.0, [person([95.0, 100.0, 115.0, 210.0], ankles)])])
    np.testing.assert_allclose(table.ground_px[0], expected)
    assert bool(table.from_ankles[0]) is from_ankles


def test_a_vehicles_ground_point_is_its_box_bottom_centre() -> None:
    car = {"class": "car", "score": 0.8, "box": [10.0, 20.0, 50.0, 60.0], "keypoints": None}
    table = table_from_records([frame("cam1", 3, 0.3, [car])])
    np.testing.assert_allclose(table.ground_px[0], (30.0, 60.0))
    assert table.cls[0] == CLASS_INDEX["car"]
    assert table.frame[0] == 3


def test_ground_points_handles_no_rows() -> None:
    gp, used = ground_points(np.zeros(0), np.zeros((0, 4)), np.zeros((0, 2, 3)))
    assert gp.shape == (0, 2)
    assert used.shape == (0,)


def test_tables_of_several_files_concatenate_sorted_by_camera_and_frame() -> None:
    a = table_from_records([frame("cam2", 0, 0.05, [person([0, 0, 10, 30], None)])], source="b.jsonl")
    b = table_from_records(
        [frame("cam1", 0, 0.0, []), frame("cam1", 1, 0.1, [person([0, 0, 10, 30], None)])], source="a.jsonl"
    )
    both = concat_tables([a, b])
    assert both.cameras == ("cam2", "cam1")
    assert both.n_frames == 3
    assert len(both) == 2
    assert both.sources == ("b.jsonl", "a.jsonl")
    assert len(concat_tables([])) == 0
    assert len(empty_table(["cam1"])) == 0


BAD = [
    ([frame("cam1", 2, 0.2, []), frame("cam1", 1, 0.1, [])], "line 2", "frames out of order", "frame 1"),
    ([frame("cam1", 2, 0.2, []), frame("cam1", 2, 0.3, [])], "line 2", "duplicate frame", "frame 2"),
    (
        [frame("cam1", 0, 0.0, [{"class": "dog", "score": 0.5, "box": [0, 0, 1, 1], "keypoints": None}])],
        "line 1",
        "unknown class 'dog'",
        "camera 'cam1' frame 0",
    ),
    (
        [
            frame(
                "cam1", 0, 0.0, [{"class": "person", "score": 0.5, "box": [0, 0, 1, 1], "keypoints": [[0, 0, 1]] * 16}]
            )
        ],
        "line 1",
        "17 [x, y, score] triples",
        "got 16",
    ),
    (
        [frame("cam1", 0, 0.0, [{"class": "person", "score": 0.5, "box": [0, 0, 1, 1], "keypoints": [[0, 0]] * 17}])],
        "line 1",
        "every keypoint must be [x, y, score] numbers",
        "frame 0",
    ),
    (
        [frame("cam1", 0, 0.0, [{"class": "car", "score": 0.5, "box": [5, 0, 1, 1], "keypoints": None}])],
        "line 1",
        "x2 < x1",
        "object 1",
    ),
    (
        [frame("cam1", 0, 0.0, [{"class": "car", "score": 1.5, "box": [0, 0, 1, 1], "keypoints": None}])],
        "line 1",
        "from 0 to 1",
        "score",
    ),
    ([frame("cam1", 0, 0.1, []), frame("cam1", 1, 0.1, [])], "line 2", "does not increase", "frame 1"),
    ([{"camera": "cam1", "frame": -1, "t": 0.0, "objects": []}], "line 1", "whole number ≥ 0", "cam1"),
    ([{"camera": "cam1", "frame": 0, "t": "soon", "objects": []}], "line 1", "number of seconds", "frame 0"),
    (["not a dict"], "line 1", "JSON object", "line 1"),
]


@pytest.mark.parametrize(("records", "where", "what", "also"), BAD)
def test_bad_input_is_rejected_naming_the_file_line_camera_and_frame(
    records: list[Any], where: str, what: str, also: str
) -> None:
    with pytest.raises(DetectionsError) as err:
        table_from_records(records, source="cam1.jsonl")
    message = str(err.value)
    assert message.startswith("cam1.jsonl, " + where)
    assert what in message
    assert also in message


@pytest.mark.parametrize(("records", "where", "what", "also"), [b for b in BAD if len(b[0]) == 1])
def test_a_bad_record_is_refused_with_the_detections_files_own_message(
    records: list[Any], where: str, what: str, also: str
) -> None:
    with pytest.raises(DetectionsError) as err:
        table_from_records(records, source="cam1.jsonl")
    assert err.value.problem == check_record(records[0])


def test_a_vehicle_may_have_24_keypoints_and_keeps_its_box_ground_point() -> None:
    car = {"class": "car", "score": 0.8, "box": [10.0, 20.0, 50.0, 60.0], "keypoints": [[30.0, 60.0, 0.9]] * 24}
    table = table_from_records([frame("cam1", 0, 0.0, [car])])
    np.testing.assert_allclose(table.ground_px[0], (30.0, 60.0))
    assert not table.from_ankles[0]


def test_records_read_from_a_file_give_the_same_table_without_a_second_check(tmp_path: Path) -> None:
    records = [
        frame("cam1", 0, 0.0, [person([95.0, 100.0, 115.0, 210.0], ((100.0, 200.0, 0.9), (110.0, 204.0, 0.8)))]),
        frame("cam1", 1, 0.1, [{"class": "bus", "score": 0.7, "box": [0.0, 0.0, 90.0, 40.0], "keypoints": None}]),
    ]
    path = tmp_path / "cam1.jsonl"
    write_detections(path, records)
    read = list(read_detections(path))
    assert all(isinstance(r, CheckedRecord) for r in read)
    a, b = table_from_records(records, source="cam1.jsonl"), table_from_records(read, source="cam1.jsonl")
    for name in ("frame_number", "frame_t", "camera", "frame", "t", "cls", "score", "box", "ground_px", "from_ankles"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_a_file_for_one_camera_rejects_lines_of_another() -> None:
    with pytest.raises(DetectionsError, match="this file is for camera 'cam1'"):
        table_from_records([frame("cam2", 0, 0.0, [])], source="cam1.jsonl", camera="cam1")


def test_line_numbers_can_be_given_for_files_with_blank_lines() -> None:
    with pytest.raises(DetectionsError, match=r"f.jsonl, line 7: camera 'cam1' frame 0: duplicate frame"):
        table_from_records([frame("cam1", 0, 0.0, []), frame("cam1", 0, 0.1, [])], source="f.jsonl", lines=[3, 7])
