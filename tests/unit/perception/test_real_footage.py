"""The shipped models on real CCTV footage (Debian's vtest.avi, and the demo clip cut from it).

``VISIBLE`` lists, for six frames, every pedestrian a person can see in the frame (body centre in
pixels, read off the frames by eye, including people half hidden behind the sign post that no
model finds). Recall and false positives are measured against it; docs/perception.md has the
figures and the frames.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from core.perception import (
    ClipError,
    FramePipeline,
    Models,
    PipelineConfig,
    RoiError,
    check_record,
    detect_clip,
    load_models,
    read_detections,
    write_detections,
)
from core.perception.pipeline import TWO_TILES_PIXELS
from core.perception.pose import MoveNetMultiPose
from core.perception.tiles import tile_rects

from .footage import DEMO_CLIP, VISIBLE, VTEST, match, unmatched, visible_frames

pytestmark = pytest.mark.slow  # real models on real footage


@pytest.fixture(scope="module")
def models() -> Models:
    return load_models(PipelineConfig())


@pytest.fixture(scope="module")
def vtest_records(models: Models) -> dict[int, dict]:
    if not VTEST.exists():
        pytest.skip("Debian package opencv-doc is not installed (apt-get install opencv-doc)")
    return {r["frame"]: r for r in detect_clip(VTEST, "cam1", frames=sorted(VISIBLE), models=models)}


def test_the_pipeline_finds_nearly_every_visible_pedestrian_and_almost_nothing_else(vtest_records) -> None:
    found = false_positives = 0
    for frame, visible in VISIBLE.items():
        people = [o for o in vtest_records[frame]["objects"] if o["class"] == "person"]
        hits, wrong = match(people, visible)
        found, false_positives = found + hits, false_positives + wrong
    total = sum(len(v) for v in VISIBLE.values())
    assert found / total >= 0.9, f"recall {found}/{total}"
    assert false_positives <= 1


def test_people_have_plausible_boxes_and_keypoints_inside_them(vtest_records) -> None:
    people = [o for r in vtest_records.values() for o in r["objects"] if o["class"] == "person"]
    assert len(people) >= 25
    inside = total = 0
    for person in people:
        x1, y1, x2, y2 = person["box"]
        assert 0 <= x1 < x2 <= 768
        assert 0 <= y1 < y2 <= 576
        assert 25 <= y2 - y1 <= 200
        assert 0.2 <= (x2 - x1) / (y2 - y1) <= 1.0  # upright people of this scene
        kps = np.array(person["keypoints"])
        assert kps.shape == (17, 3)
        confident = kps[kps[:, 2] >= 0.3, :2]
        mx, my = np.median(confident, axis=0)
        # A person half hidden behind a post has a narrow box and keypoints reaching behind the post.
        w, h = x2 - x1, y2 - y1
        assert x1 - 0.25 * h <= mx <= x2 + 0.25 * h
        assert y1 <= my <= y2
        inside += int(np.sum((abs(confident[:, 0] - mx) <= w / 2 + 0.15 * w) & (confident[:, 1] >= y1 - 0.15 * h)
                             & (confident[:, 1] <= y2 + 0.15 * h)))  # fmt: skip
        total += len(confident)
    assert inside >= 0.95 * total
    from_ankles = [p for p in people if p["ground_source"] == "ankles"]
    assert len(from_ankles) >= 0.8 * len(people)  # feet are visible for most people in this scene


def test_parked_vehicles_are_found_with_their_bottom_edge(vtest_records) -> None:
    for record in vtest_records.values():
        vehicles = [o for o in record["objects"] if o["class"] in ("car", "truck")]
        boxes = [o["box"] for o in vehicles]
        assert any(b[0] > 630 and b[2] < 730 and b[3] < 110 for b in boxes)  # the white van
        for vehicle in vehicles:
            x1, _, x2, y2 = vehicle["box"]
            assert vehicle["ground_points"] == [[x1, y2], [x2, y2]]


def test_rois_keep_only_road_users_standing_in_them(models: Models, vtest_records) -> None:
    capture = cv2.VideoCapture(str(VTEST))
    capture.set(cv2.CAP_PROP_POS_FRAMES, 250)
    ok, frame = capture.read()
    assert ok
    right_half = [[[384, 120], [768, 120], [768, 576], [384, 576]]]
    objects = FramePipeline(PipelineConfig(), 768, 576, right_half, models=models).process(np.asarray(frame))
    everyone = [o for o in vtest_records[250]["objects"] if o["class"] == "person"]
    expected = sorted(o["box"][0] for o in everyone if o["ground"][0] >= 384 and o["ground"][1] >= 120)
    kept = sorted(o["box"][0] for o in objects if o["class"] == "person")
    assert len(kept) == len(expected) >= 4
    # The same people, seen in a crop at another scale: boxes agree within a few pixels.
    np.testing.assert_allclose(kept, expected, atol=8)
    assert all(o["ground"][0] >= 384 and o["ground"][1] >= 120 for o in objects)


def test_an_empty_scene_gives_no_objects(models: Models) -> None:
    grey = np.full((576, 768, 3), 128, np.uint8)
    assert FramePipeline(PipelineConfig(), 768, 576, models=models).process(grey) == []
    lower_half = [[[0, 300], [768, 300], [768, 576]]]
    assert FramePipeline(PipelineConfig(), 768, 576, lower_half, models=models).process(grey) == []


def test_multipose_on_windows_finds_people_in_a_group(models: Models) -> None:
    from core.perception import load_model

    capture = cv2.VideoCapture(str(DEMO_CLIP))
    capture.set(cv2.CAP_PROP_POS_FRAMES, 250)
    ok, frame = capture.read()
    assert ok
    rgb = np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    people = models.detector.detect(rgb)
    boxes = people.boxes[(people.classes == 0) & (people.scores >= 0.5)]
    kps = MoveNetMultiPose(load_model("movenet-multipose")).estimate(rgb, boxes)
    matched = kps[:, :, 2].max(axis=1) > 0
    assert matched.sum() >= len(boxes) // 2


def test_a_clip_is_read_by_stride_with_times_from_its_frame_rate(models: Models, tmp_path: Path) -> None:
    progress: list[tuple[int, int]] = []
    records = detect_clip(DEMO_CLIP, "cam2", stride=100, models=models, t_offset=12.5,
                          on_progress=lambda done, total: progress.append((done, total)))  # fmt: skip
    path = tmp_path / "cam2.jsonl"
    assert write_detections(path, records) == 3
    back = list(read_detections(path))
    assert [(r["frame"], r["t"]) for r in back] == [(0, 12.5), (100, 22.5), (200, 32.5)]
    assert all(check_record(r) is None and r["camera"] == "cam2" for r in back)
    assert progress == [(1, 3), (2, 3), (3, 3)]


def test_a_clip_with_a_drifting_clock_is_stamped_with_its_offset_and_drift(models: Models) -> None:
    # 36 s/h: each second of the clip's own clock is 1.01 s of the study's (core.clock.stamp_times).
    records = detect_clip(DEMO_CLIP, "cam2", stride=100, models=models, t_offset=12.5, drift_s_per_h=36.0)
    assert [(r["frame"], r["t"]) for r in records] == [(0, 12.5), (100, 22.6), (200, 32.7)]


def test_a_clip_that_stops_decoding_midway_is_an_error_and_writes_nothing(
    models: Models, truncated_clip: Path, tmp_path: Path
) -> None:
    out = tmp_path / "cut.jsonl"
    records = detect_clip(truncated_clip, "cam1", stride=50, models=models)
    with pytest.raises(ClipError, match=r"stops decoding at frame \d+ of 300.*truncated or damaged"):
        write_detections(out, records)
    assert not out.exists()
    assert list(tmp_path.glob("*.tmp")) == []


def test_a_frame_of_another_size_is_an_error(models: Models, tmp_path: Path) -> None:
    for i in range(4):
        size = (96, 64) if i != 2 else (128, 96)
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), np.full((size[1], size[0], 3), 90, np.uint8))
    records = detect_clip(tmp_path / "f%03d.png", "cam1", fps=10, models=models)
    with pytest.raises(ClipError, match="frame 2 is 128×96, the clip started at 96×64"):
        list(records)


def test_an_roi_outside_the_frame_is_refused_before_any_work(models: Models) -> None:
    with pytest.raises(RoiError, match=r"ROI 1 has a vertex at \(900, 100\), outside the 768×576 frame"):
        detect_clip(DEMO_CLIP, "cam1", rois=[[[100, 100], [900, 100], [500, 400]]], models=models)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"frames": [0, 300]}, "frame 300 requested but the clip has 300 frames"),
        ({"frames": [-1]}, "frame numbers start at 0"),
    ],
)
def test_frames_outside_the_clip_are_refused(models: Models, kwargs, message) -> None:
    with pytest.raises(ClipError, match=message):
        detect_clip(DEMO_CLIP, "cam1", models=models, **kwargs)


def test_a_missing_or_unreadable_clip_is_refused(models: Models, tmp_path: Path, text_as_mp4: Path) -> None:
    with pytest.raises(ClipError, match="no such clip"):
        detect_clip(tmp_path / "gone.mp4", "cam1", models=models)
    with pytest.raises(ClipError, match="cannot open this file as a video"):
        detect_clip(text_as_mp4, "cam1", models=models)


def test_tiles_find_the_people_of_a_shrunken_frame_that_the_whole_frame_misses_each_once(models: Models) -> None:
    """The annotated frames at half size (people 17–70 px) in the middle of a 960 × 540 grey frame, across the
    seam of the default 2 × 1 tiles. At the model's own 416² input, NanoDet sees the whole frame at 416 px
    across (people 8–30 px) and misses many; tiles find them. Two tiles' pixels spent on one view instead
    (768 × 448, people 14–56 px) find as many, with no seam to mend."""
    canvases = {}
    for index, frame in visible_frames().items():
        canvas = np.full((540, 960, 3), 110, np.uint8)
        canvas[126:414, 288:672] = cv2.resize(frame, (384, 288), interpolation=cv2.INTER_AREA)
        canvases[index] = canvas
    (_, seam_start, _, _), (seam_end, _, _, _) = tile_rects((0, 0, 960, 540), (2, 1), 0.2)  # x 427 … 533
    results, on_seam = {}, []
    runs = (("whole at 416²", PipelineConfig(tiles=None)),
            ("tiles at 416²", PipelineConfig()),
            ("one view, 2 × 416²", PipelineConfig(tiles=None, detector_pixels=TWO_TILES_PIXELS)))  # fmt: skip
    for name, config in runs:
        pipeline = FramePipeline(config, 960, 540, models=models)
        found = false_positives = 0
        for index, canvas in canvases.items():
            people = [o for o in pipeline.process(canvas) if o["class"] == "person"]
            hits, false = unmatched(people, [(288 + x / 2, 126 + y / 2) for x, y in VISIBLE[index]])
            found, false_positives = found + hits, false_positives + len(false)
            if config.tiles is not None:
                on_seam += [p["box"] for p in false if p["box"][2] > seam_start and p["box"][0] < seam_end]
        results[name] = (found, false_positives)
    assert results["tiles at 416²"][0] >= results["whole at 416²"][0] + 5, results
    assert not on_seam, on_seam  # a person across the seam is not counted twice
    # Elsewhere, 17–30 px people: the int8 detector gives one more box around two walkers side by side and a second,
    # taller box on one person than its float original on 416² tiles (docs/perception.md, *int8 NanoDet*).
    assert results["tiles at 416²"][1] <= 2, results
    # 2026-12-12: whole 416² 23–24, tiles 31 (2 false), one view at 2 × 416² 31 (0 false) of 34.
    one_view = results["one view, 2 × 416²"]
    assert one_view[0] >= results["tiles at 416²"][0] - 1, results
    assert one_view[1] <= 1, results
