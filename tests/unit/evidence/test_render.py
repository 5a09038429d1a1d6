"""Evidence clips: the window, the frame mapping, track lookup, labels and the written video."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from core.evidence import (
    ClipSource,
    EvidenceSpec,
    TrackWindow,
    clip_frame_indices,
    label_objects,
    output_times,
    render_evidence,
)
from core.evidence.render import footprint_outline
from core.fusion.mapping import HomographyMapping, camera_pose
from core.geometry import CameraModel
from core.perception.errors import ClipError
from tests import scene_factory as scene

FPS = 10.0


def mapping() -> HomographyMapping:
    camera = CameraModel.create("pinhole", scene.K, [0, 0, 0, 0, 0], (scene.WIDTH, scene.HEIGHT))
    assert isinstance(camera, CameraModel)
    H = scene.true_homography()
    pose = camera_pose(scene.K, H)
    return HomographyMapping(camera=camera, H=H, image_size=(scene.WIDTH, scene.HEIGHT), pose=pose)  # type: ignore[arg-type]


def write_indexed_clip(path: Path, frames: int, size: tuple[int, int] = (scene.WIDTH, scene.HEIGHT)) -> Path:
    """Frame k is grey level 10 + 6k (so a reader can tell which frame it got)."""
    width, height = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"XVID"), FPS, (width, height))
    for k in range(frames):
        image = np.full((height, width, 3), 10 + 6 * k, np.uint8)
        writer.write(image)
    writer.release()
    return path


def trajectories(rows: list[tuple[str, str, float, float, float]]) -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=["track_id", "class", "t", "x", "y"])
    frame["heading_deg"], frame["length"], frame["width"] = 90.0, 0.5, 0.5
    return frame


def person_box(x: float, y: float) -> list[float]:
    """A 1.7 m person standing at plan (x, y), as a pixel box of the scene camera."""
    foot = scene.project(np.array([[x, y]]))[0]
    m = mapping()
    head = m.project_world(np.array([[x, y, 1.7]]))[0]
    h = foot[1] - head[1]
    return [foot[0] - h / 5, head[1], foot[0] + h / 5, foot[1]]


def test_window_is_symmetric_around_the_minimum_and_sampled_at_the_output_rate() -> None:
    times = output_times(12.0, 3.0, 10.0)
    assert len(times) == 61
    assert times[30] == pytest.approx(12.0)
    np.testing.assert_allclose(np.diff(times), 0.1)
    assert len(output_times(5.0, 0.0, 10.0)) == 1
    with pytest.raises(ValueError):
        output_times(5.0, 3.0, 0.0)


def test_study_times_map_to_the_nearest_clip_frame_and_outside_the_clip_to_minus_one() -> None:
    clip = ClipSource(Path("x.avi"), start_offset_s=2.0, fps=10.0, n_frames=30, width=320, height=240)
    idx = clip_frame_indices(np.array([1.0, 1.99, 2.0, 2.26, 4.9, 5.0, 9.0]), clip)
    assert idx.tolist() == [-1, 0, 0, 3, 29, -1, -1]
    assert clip_frame_indices(np.zeros(0), clip).shape == (0,)


def test_track_states_interpolate_between_rows_and_stop_at_gaps() -> None:
    window = TrackWindow(
        trajectories(
            [
                ("1", "person", 0.0, 0.0, 0.0),
                ("1", "person", 0.2, 2.0, 0.0),
                ("2", "car", 0.0, 5.0, 5.0),
                ("2", "car", 2.0, 9.0, 5.0),
            ]
        ),
        0.0,
        2.0,
    )
    states = window.at(0.1)
    assert states.ids == ["1"]  # track 2's rows are 2 s apart: no state in between
    np.testing.assert_allclose(states.xy, [[1.0, 0.0]])
    assert window.at(2.0).ids == ["2"]
    assert window.at(7.0).ids == []
    empty = TrackWindow(trajectories([]), 0.0, 1.0).at(0.5)
    assert empty.ids == []
    assert empty.xy.shape == (0, 2)


def test_a_detection_takes_the_id_of_the_nearest_track_of_its_group_within_the_gate() -> None:
    objects = [
        {"class": "person", "score": 0.9, "box": person_box(2.0, 6.0), "keypoints": None},
        {"class": "person", "score": 0.8, "box": person_box(-4.0, 10.0), "keypoints": None},
    ]
    window = TrackWindow(
        trajectories([("7", "person", 0.0, 2.3, 6.1), ("8", "car", 0.0, -4.0, 10.0), ("9", "person", 0.0, -4.0, 13.0)]),
        0.0,
        0.0,
    )
    labels = label_objects(objects, mapping(), window.at(0.0))
    # Person 1 → track 7 (0.3 m away); person 2: the car is a different group, track 9 is 3 m away.
    assert labels == ["7", None]
    assert label_objects([], mapping(), window.at(0.0)) == []
    assert label_objects(objects, None, window.at(0.0)) == [None, None]


def test_footprints_are_discs_for_people_and_heading_aligned_rectangles_for_vehicles() -> None:
    disc = footprint_outline(1.0, 2.0, 0.0, 0.6, 0.6, person=True)
    np.testing.assert_allclose(np.hypot(disc[:, 0] - 1.0, disc[:, 1] - 2.0), 0.3)
    box = footprint_outline(0.0, 0.0, 90.0, 4.0, 2.0, person=False)
    np.testing.assert_allclose(np.abs(box[:, :2]).max(axis=0), [1.0, 2.0], atol=1e-9)  # long side north


def read_all(path: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


@pytest.mark.parametrize("encoder", ["ffmpeg", "opencv"])
def test_evidence_video_is_synchronized_to_the_study_clock_and_annotated(tmp_path: Path, encoder: str) -> None:
    if encoder == "ffmpeg" and shutil.which("ffmpeg") is None:
        pytest.skip("no ffmpeg program (apt-get install ffmpeg); the OpenCV writer is tested below")
    clip_path = write_indexed_clip(tmp_path / "clip.avi", frames=40)
    # The clip starts 1 s into the study; the window 2.0–6.0 s covers clip frames 10–39, then no video.
    clip = ClipSource(clip_path, start_offset_s=1.0, fps=FPS, n_frames=40, width=scene.WIDTH, height=scene.HEIGHT)
    box = person_box(2.0, 6.0)
    records = {
        k: {
            "camera": "cam1",
            "frame": k,
            "t": 1.0 + k / FPS,
            "objects": [{"class": "person", "score": 0.9, "box": box, "keypoints": None}],
        }
        for k in range(0, 40, 2)
    }  # detector stride 2
    tracks = TrackWindow(trajectories([("5", "person", t, 2.0, 6.0) for t in np.arange(0.0, 8.0, 0.1)]), 1.0, 7.0)
    out = tmp_path / "evidence" / "cam1.webm"
    info = render_evidence(
        spec=EvidenceSpec("cam1", t_min=4.0, first_id="5", second_id="6", window_s=2.0, fps=FPS),
        clip=clip,
        records=records,
        mapping=mapping(),
        tracks=tracks,
        out_path=out,
        encoder=encoder,
    )
    assert info.frames == 41
    assert info.frames_with_video == 30
    assert info.frames_with_detections == 30
    assert sorted(p.name for p in out.parent.iterdir()) == ["cam1.webm"]  # no temporary file left
    frames = read_all(out)
    assert len(frames) == 41
    # Output frame j shows clip frame 10 + j: its grey level (after two lossy codecs) says which frame it is.
    source = np.array([float(np.median(f[400:, 600:])) for f in read_all(clip_path)])
    for j in (0, 5, 29):
        assert int(np.argmin(np.abs(source - float(np.median(frames[j][400:, 600:]))))) == 10 + j
    assert float(frames[35][200:].mean()) < 40  # past the clip's end: the dark "no video" frame
    # The first road user's box is drawn in orange (BGR ≈ 0, 150, 255) on its left edge.
    x1, y1, _, y2 = (int(v) for v in box)
    edge = frames[0][int((y1 + y2) / 2), x1 - 1 : x1 + 2].astype(int)
    assert (edge[:, 2] > 180).any()
    assert (edge[:, 0] < 90).any()


def test_a_clip_that_stops_decoding_in_the_window_raises_and_leaves_nothing(tmp_path: Path) -> None:
    clip_path = write_indexed_clip(tmp_path / "short.avi", frames=10)
    clip = ClipSource(clip_path, start_offset_s=0.0, fps=FPS, n_frames=40, width=scene.WIDTH, height=scene.HEIGHT)
    out = tmp_path / "evidence" / "cam1.webm"
    with pytest.raises(ClipError, match="stops decoding"):
        render_evidence(
            spec=EvidenceSpec("cam1", t_min=1.5, first_id="1", second_id="2", window_s=1.0, fps=FPS),
            clip=clip,
            records={},
            mapping=None,
            tracks=TrackWindow(trajectories([]), 0, 3),
            out_path=out,
        )
    assert list(out.parent.iterdir()) == []


def test_outlines_far_outside_the_frame_or_not_finite_are_skipped_not_an_error() -> None:
    from core.evidence.overlay import DrawnObject, draw_objects, draw_polygon

    frame = np.zeros((100, 200, 3), np.uint8)
    # A footprint corner near the camera's plane projects to ~1e12 px: OpenCV's int32 cannot take it.
    draw_polygon(frame, np.array([[10.0, 10.0], [1e12, 5.0], [50.0, np.nan], [60.0, 80.0]]), (0, 0, 255))
    draw_polygon(frame, np.array([[10.0, 10.0], [150.0, 10.0], [150.0, 90.0]]), (0, 0, 255), dashed=True)
    assert frame[10, 80, 2] == 255, "the finite, in-range edges are drawn"
    keypoints = np.full((17, 3), 0.9)
    keypoints[:, :2] = [[1e13, 1e13]] * 17
    draw_objects(
        frame,
        [
            DrawnObject("person", np.array([20.0, 20.0, 40.0, 90.0]), keypoints, "3"),
            DrawnObject("car", np.array([np.nan, 0.0, 1.0, 1.0]), None, None),
        ],
        {},
    )
