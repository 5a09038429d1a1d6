"""The detections file: round trip, atomic writes, and an error naming file and line for each fault."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from core.perception import DetectionsFileError, check_record, read_detections, write_detections
from core.perception.io import end_records

PERSON = {
    "class": "person", "score": 0.91, "box": [10.0, 20.0, 30.0, 80.0],
    "keypoints": [[20.0, 30.0 + i, 0.8] for i in range(17)], "ground": [20.0, 79.0], "ground_source": "ankles",
}  # fmt: skip
CAR = {
    "class": "car", "score": 0.84, "box": [100.0, 50.0, 180.0, 90.0], "keypoints": None,
    "ground": [140.0, 90.0], "ground_source": "box", "ground_points": [[100.0, 90.0], [180.0, 90.0]],
}  # fmt: skip


def _records() -> list[dict]:
    return [
        {"camera": "cam1", "frame": 0, "t": 0.0, "objects": [copy.deepcopy(PERSON), copy.deepcopy(CAR)]},
        {"camera": "cam1", "frame": 5, "t": 0.5, "objects": []},
        {"camera": "cam1", "frame": 10, "t": 1.0, "objects": [copy.deepcopy(CAR)]},
    ]


def _write_lines(path: Path, records: list) -> Path:
    path.write_text("".join((r if isinstance(r, str) else json.dumps(r)) + "\n" for r in records))
    return path


def test_records_written_are_read_back_unchanged(tmp_path: Path) -> None:
    path = tmp_path / "out" / "cam1.jsonl"
    assert write_detections(path, iter(_records())) == 3
    assert list(read_detections(path)) == _records()
    assert [p.name for p in path.parent.iterdir()] == ["cam1.jsonl"]  # no temporary file left


def test_an_empty_clip_gives_an_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.jsonl"
    assert write_detections(path, []) == 0
    assert path.read_text() == ""
    assert list(read_detections(path)) == []


def test_a_failure_while_writing_leaves_the_old_file_and_no_temporary_file(tmp_path: Path) -> None:
    path = tmp_path / "cam1.jsonl"
    path.write_text("previous run\n")

    def records_then_a_broken_clip():
        yield _records()[0]
        raise RuntimeError("the clip stops decoding at frame 3")

    with pytest.raises(RuntimeError, match="stops decoding"):
        write_detections(path, records_then_a_broken_clip())
    assert path.read_text() == "previous run\n"
    assert [p.name for p in tmp_path.iterdir()] == ["cam1.jsonl"]


def test_an_invalid_record_is_never_written(tmp_path: Path) -> None:
    bad = _records()
    bad[1]["objects"] = [dict(CAR, **{"class": "tram"})]
    with pytest.raises(DetectionsFileError, match="refusing to write record 2: object 1: unknown class 'tram'"):
        write_detections(tmp_path / "x.jsonl", bad)
    assert list(tmp_path.iterdir()) == []


def _with(change) -> list:
    records = copy.deepcopy(_records())
    change(records)
    return records


@pytest.mark.parametrize(
    ("records", "line", "message"),
    [
        (_with(lambda r: r.__setitem__(2, {**r[2], "frame": 3})), 3, "out of order frame 3 for camera 'cam1'"),
        (_with(lambda r: r.__setitem__(2, {**r[2], "frame": 5})), 3, "duplicate frame 5"),
        (_with(lambda r: r[0]["objects"][1].__setitem__("class", "tram")), 1, "unknown class 'tram'"),
        (_with(lambda r: r[0]["objects"][0].__setitem__("keypoints", [[0, 0, 1]] * 16)), 1,
         "person: keypoints must be 17 [x, y, score] triples, got 16"),
        (_with(lambda r: r[2]["objects"][0].__setitem__("keypoints", [[0, 0, 1]] * 17)), 3,
         "car: keypoints must be 24 [x, y, score] triples, got 17"),
        (_with(lambda r: r[0]["objects"][0].__setitem__("keypoints", [[0, 0]] * 17)), 1, "every keypoint must be"),
        (_with(lambda r: r[0]["objects"][0].__setitem__("box", [1, 2, 3])), 1, "box must be [x1, y1, x2, y2]"),
        (_with(lambda r: r[0]["objects"][0].__setitem__("score", 1.5)), 1, "score must be a number from 0 to 1"),
        (_with(lambda r: r[0]["objects"][0].__setitem__("ground_source", "guess")), 1, "ground_source must be one of"),
        (_with(lambda r: r[0]["objects"][0].pop("keypoints")), 1, "'keypoints' is missing"),
        (_with(lambda r: r[1].pop("t")), 2, "missing t"),
        (_with(lambda r: r.__setitem__(1, '{"camera": "cam1", "frame": 5,')), 2, "not JSON"),
    ],
)  # fmt: skip
def test_a_malformed_file_names_the_file_line_and_fault(tmp_path: Path, records, line, message) -> None:
    path = _write_lines(tmp_path / "bad.jsonl", records)
    with pytest.raises(DetectionsFileError) as error:
        list(read_detections(path))
    assert error.value.line == line
    assert str(error.value).startswith(f"{path}:{line}: ")
    assert message in str(error.value)


def test_frames_are_ordered_per_camera_so_two_cameras_may_interleave(tmp_path: Path) -> None:
    records = [
        {"camera": "cam1", "frame": 0, "t": 0.0, "objects": []},
        {"camera": "cam2", "frame": 0, "t": 0.0, "objects": []},
        {"camera": "cam1", "frame": 1, "t": 0.1, "objects": []},
    ]
    assert len(list(read_detections(_write_lines(tmp_path / "two.jsonl", records)))) == 3


def test_files_from_other_tools_need_no_ground_fields() -> None:
    imported = {"camera": "c", "frame": 1, "t": 2.0, "objects": [{"class": "bus", "score": 0.5, "box": [0, 0, 9, 9],
                                                                  "keypoints": None}]}  # fmt: skip
    assert check_record(imported) is None


def test_a_missing_file_is_reported(tmp_path: Path) -> None:
    with pytest.raises(DetectionsFileError, match="no such detections file"):
        list(read_detections(tmp_path / "nope.jsonl"))


@pytest.mark.parametrize("block", [16, 65536])
def test_the_ends_of_a_file_are_its_first_and_last_records(tmp_path: Path, block: int) -> None:
    path = tmp_path / "cam1.jsonl"
    write_detections(path, iter(_records()))
    first, last = end_records(path, block=block)  # type: ignore[misc]
    assert (first["frame"], last["frame"]) == (0, 10) and last == _records()[-1]
    with path.open("a") as stream:
        stream.write("\n\n")  # blank lines at the end are no record
    assert end_records(path, block=block)[1]["frame"] == 10  # type: ignore[index]
    one = _write_lines(tmp_path / "one.jsonl", _records()[:1])
    assert end_records(one, block=block) == (_records()[0], _records()[0])
    assert end_records(_write_lines(tmp_path / "empty.jsonl", [])) is None
    with pytest.raises(DetectionsFileError, match="not a JSON line"):
        end_records(_write_lines(tmp_path / "bad.jsonl", [_records()[0], "{oops"]), block=block)
