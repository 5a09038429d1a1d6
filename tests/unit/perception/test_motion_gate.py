"""Motion gating: which views the detector runs on, frame by frame, from small synthetic frames.

The gate (:mod:`core.perception.motion_gate`) is checked alone on grey numpy frames with two side-by-side
"tiles", then through ``FramePipeline`` with a detector that finds white rectangles and counts its runs.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.fusion.mapping import camera_pose
from core.geometry import CameraModel
from core.perception import FramePipeline, PipelineConfig
from core.perception.detections import Detections
from core.perception.detectors import Detector
from core.perception.motion_gate import GateStats, MotionGate, footprint_rect
from core.perception.pipeline import Models
from core.perception.timing import StageTimer
from core.perception.views import GroundPose

W, H = 160, 80
LEFT, RIGHT = (0, 0, 90, 80), (70, 0, 160, 80)  # two tiles sharing 20 px, like 2 × 1 tiles


def _still(value: int = 60) -> np.ndarray:
    """A (H, W) grey frame of one flat value."""
    return np.full((H, W), value, np.uint8)


def _blob_at(x: int, y: int = 30, size: int = 12) -> np.ndarray:
    """The still frame with a bright square at (x, y) (top-left corner), ``size`` px."""
    frame = _still()
    frame[y : y + size, x : x + size] = 220
    return frame


def _gate(**changes) -> MotionGate:
    return MotionGate([LEFT, RIGHT], W, H, **{"refresh_s": 1.0, "hold_s": 1.0, **changes})


def _run_frames(gate: MotionGate, frames: list[np.ndarray], fps: float = 10.0) -> np.ndarray:
    """(F, V) the gate's decisions for ``frames`` taken at ``fps``."""
    return np.array([gate.decide(frame, i / fps) for i, frame in enumerate(frames)])


def test_the_first_frame_runs_every_view() -> None:
    assert _gate().decide(_still(), 0.0).tolist() == [True, True]
    assert _gate(method="mog2").decide(_still(), 0.0).tolist() == [True, True]


def test_no_views_no_decisions() -> None:
    gate = MotionGate([], W, H)
    assert gate.decide(_still(), 0.0).shape == (0,)
    gate.observe(np.zeros((0, 4)), 0.0)  # nothing to hold: no error
    assert gate.stats == GateStats()
    assert gate.stats.skipped_share == 0.0


@pytest.mark.parametrize("method", ["diff", "mog2"])
def test_a_still_scene_runs_only_at_the_periodic_refresh(method: str) -> None:
    gate = _gate(method=method)
    runs = _run_frames(gate, [_still()] * 25)  # 2.5 s at 10 fps
    # The first frame, then every view once per second (frames 10 and 20), nothing in between.
    assert np.flatnonzero(runs[:, 0]).tolist() == [0, 10, 20]
    assert np.flatnonzero(runs[:, 1]).tolist() == [0, 10, 20]
    assert gate.stats.views_total == 50
    assert gate.stats.views_run == 6
    assert gate.stats.skipped_share == pytest.approx(1 - 6 / 50)


def test_the_refresh_follows_the_clock_not_the_frame_count() -> None:
    """At stride 5 of a 10-fps clip the frames are 0.5 s apart: every second processed frame refreshes."""
    gate = _gate()
    runs = np.array([gate.decide(_still(), t) for t in (0.0, 0.5, 1.0, 1.5, 2.0)])
    assert runs[:, 0].tolist() == [True, False, True, False, True]


def test_sensor_noise_below_the_threshold_is_no_motion() -> None:
    rng = np.random.default_rng(3)
    frames = [np.clip(_still().astype(int) + rng.integers(-8, 9, (H, W)), 0, 255).astype(np.uint8) for _ in range(9)]
    runs = _run_frames(_gate(), frames)
    assert runs[1:].sum() == 0


@pytest.mark.parametrize("method", ["diff", "mog2"])
def test_a_moving_blob_keeps_its_tile_and_only_its_tile(method: str) -> None:
    # A 12-px square walks 2 px per frame through the left tile only (x 4 … 38, well left of x = 70).
    frames = [_blob_at(4 + 2 * i) for i in range(18)]
    gate = _gate(method=method)
    runs = _run_frames(gate, frames)
    assert runs[:, 0].all()  # moving: every frame
    assert np.flatnonzero(runs[:, 1]).tolist() == [0, 10]  # still: the first frame and the refresh
    assert gate.stats.by_motion >= 17


def test_a_blob_in_the_shared_strip_moves_both_tiles() -> None:
    runs = _run_frames(_gate(), [_blob_at(72 + i) for i in range(6)])
    assert runs.all()


def test_a_tile_with_a_recent_detection_keeps_being_detected() -> None:
    """A pedestrian waiting at the kerb does not move: the right tile runs while it was seen in the last second."""
    gate = _gate()
    standing = (120.0, 20.0, 130.0, 60.0)  # inside the right tile only
    runs = []
    for i in range(25):
        t = i / 10
        run = gate.decide(_still(), t)
        runs.append(run)
        if run[1] and i <= 4:  # the detector finds the person on frames 0 … 4, then loses it
            gate.observe(np.array([standing]), t)
    runs_arr = np.array(runs)
    # Held until 1 s after the last detection (t = 0.4 → 1.4), then the refresh at 2.4 s (last run at 1.4 s).
    assert np.flatnonzero(runs_arr[:, 1]).tolist() == [*range(15), 24]
    assert np.flatnonzero(runs_arr[:, 0]).tolist() == [0, 10, 20]
    assert gate.stats.by_hold == 14


def test_a_box_over_the_shared_strip_holds_both_tiles() -> None:
    gate = _gate()
    gate.decide(_still(), 0.0)
    gate.observe(np.array([[75.0, 10.0, 85.0, 50.0], [np.nan, 0, 1, 1]]), 0.0)  # a NaN row is ignored
    assert gate.decide(_still(), 0.1).tolist() == [True, True]
    assert gate.decide(_still(), 1.05).tolist() == [False, False]  # hold over, refresh not yet due


def test_bad_settings_and_frames_are_refused() -> None:
    with pytest.raises(ValueError, match="method"):
        MotionGate([LEFT], W, H, method="optical-flow")
    with pytest.raises(ValueError, match="refresh_s"):
        MotionGate([LEFT], W, H, refresh_s=0)
    with pytest.raises(ValueError, match="160×80"):
        _gate().decide(np.zeros((10, 10), np.uint8), 0.0)
    with pytest.raises(ValueError, match="motion_method"):
        PipelineConfig(motion_gate=True, motion_method="flow")
    with pytest.raises(ValueError, match="motion_refresh_s"):
        PipelineConfig(motion_refresh_s=-1.0)


def test_a_footprint_is_the_clipped_bounding_rectangle() -> None:
    points = np.array([[10.2, 5.7], [50.5, 30.1], [np.nan, np.nan], [-4.0, 12.0]])
    assert footprint_rect(points, 40, 25) == (0, 5, 40, 25)
    assert footprint_rect(np.full((3, 2), np.nan), 40, 25) == (0, 0, 40, 25)


# --- through the pipeline -------------------------------------------------------------------------------------


class CountingBlobDetector(Detector):
    """Finds white rectangles (person, score 0.9) in whatever view it is given and counts its runs."""

    def __init__(self) -> None:  # no ONNX model: the picture itself is the "model output"
        self.timer = StageTimer()
        self.size = (640, 640)
        self.keypoints = None
        self.class_map = None
        self.runs = 0

    def detect(
        self, image: np.ndarray, class_min_scores: np.ndarray | None = None, size: tuple[int, int] | None = None
    ) -> Detections:
        self.runs += 1
        count, _, stats, _ = cv2.connectedComponentsWithStats((image[..., 0] > 200).astype(np.uint8))
        boxes = np.array([[x, y, x + w, y + h] for x, y, w, h, _ in stats[1:count]], np.float32).reshape(-1, 4)
        return Detections.create(boxes, np.full(len(boxes), 0.9), np.zeros(len(boxes), np.int64))


def _pipeline(**changes) -> tuple[FramePipeline, CountingBlobDetector]:
    config = PipelineConfig(pose=None, min_scores={"person": 0.5}, tiles=(2, 1), tile_overlap=0.2, **changes)
    detector = CountingBlobDetector()
    return FramePipeline(config, 640, 360, models=Models(detector, None, None, None, detector.timer)), detector


def _bgr(*boxes: tuple[int, int, int, int]) -> np.ndarray:
    frame = np.full((360, 640, 3), 40, np.uint8)
    for x1, y1, x2, y2 in boxes:
        frame[y1:y2, x1:x2] = 255
    return frame


def test_the_gate_is_off_by_default_and_every_tile_runs() -> None:
    assert PipelineConfig().motion_gate is False
    pipeline, detector = _pipeline()
    assert pipeline.gate is None
    for i in range(5):
        pipeline.process(_bgr(), i / 10)
    assert detector.runs == 10


def test_a_standing_person_is_seen_every_frame_and_the_empty_tile_is_skipped() -> None:
    person = (60, 100, 90, 220)  # in the left tile only (tiles x 0–356 and 284–640)
    pipeline, detector = _pipeline(motion_gate=True)
    assert pipeline.gate is not None
    found = [pipeline.process(_bgr(person), i / 10) for i in range(20)]
    assert all(len(objects) == 1 and objects[0]["box"] == [60, 100, 90, 220] for objects in found)
    # Left tile: every frame (held by its detection); right tile: frames 0 and 10 (start, refresh).
    assert detector.runs == 20 + 2
    assert pipeline.gate.stats.views_run == 22
    assert pipeline.timer.calls["motion_gate"] == 20


def test_an_empty_still_scene_runs_the_detector_once_a_second() -> None:
    pipeline, detector = _pipeline(motion_gate=True, motion_refresh_s=0.5)
    found = [pipeline.process(_bgr(), i / 10) for i in range(10)]
    assert found == [[]] * 10
    assert detector.runs == 2 * 2  # both tiles at t = 0 and t = 0.5
    # Without times the pipeline counts frames at 10 fps: the same.
    pipeline, detector = _pipeline(motion_gate=True, motion_refresh_s=0.5)
    for _ in range(10):
        pipeline.process(_bgr())
    assert detector.runs == 4


def test_someone_walking_into_an_empty_tile_is_found_on_the_frame_they_move() -> None:
    pipeline, detector = _pipeline(motion_gate=True)
    for i in range(3):
        assert pipeline.process(_bgr(), i / 10) == []
    runs_before = detector.runs
    objects = pipeline.process(_bgr((500, 100, 530, 220)), 0.3)  # appears in the right tile
    assert [o["box"] for o in objects] == [[500, 100, 530, 220]]
    assert detector.runs == runs_before + 1  # the right tile alone


# --- a fisheye's virtual views ----------------------------------------------------------------------------------

# The demo scene's fisheye (as in test_views.py): 800 × 600, 10 m up, looking down the study area.
FISHEYE = CameraModel.create(
    "fisheye", np.array([[294.0, 0, 400.0], [0, 294.0, 300.0], [0, 0, 1]]), [0.02, -0.004, 0, 0], (800, 600)
)
FISHEYE_H = np.array(
    [
        [-0.0013390597867274977, -0.0010376801714238218, 0.9547685803619351],
        [-0.0008927065244849989, 0.0018210269674986683, -0.29706609469939],
        [-4.151467228147523e-21, 0.0001322533551814675, -0.012715852993492932],
    ]
)
FISHEYE_ROI = np.array([[20.0, 200.0], [780.0, 200.0], [790.0, 590.0], [10.0, 590.0]])


def test_a_fisheyes_virtual_views_are_gated_by_their_footprints() -> None:
    pose = camera_pose(FISHEYE.K, FISHEYE_H)
    config = PipelineConfig(pose=None, min_scores={"person": 0.5}, fisheye_views=True, motion_gate=True)
    detector = CountingBlobDetector()
    pipeline = FramePipeline(config, 800, 600, [FISHEYE_ROI], models=Models(detector, None, None, None, detector.timer),
                             lens=FISHEYE, pose=GroundPose(pose.R, pose.centre))  # fmt: skip
    assert pipeline.gate is not None and not pipeline.views
    n = len(pipeline.virtual)
    assert n >= 2
    footprints = pipeline.gate.rects
    assert all(0 <= x1 < x2 <= 800 and 0 <= y1 < y2 <= 600 for x1, y1, x2, y2 in footprints)
    still = np.full((600, 800, 3), 40, np.uint8)
    for i in range(10):
        pipeline.process(still, i / 10)
    assert detector.runs == n  # the first frame only: nothing moves, nothing was found
    # A bright square appearing at the bottom of the frame runs exactly the views whose footprints hold it.
    moved = still.copy()
    moved[520:560, 390:410] = 255
    pipeline.process(moved, 0.95)  # before the refresh (due at 1 s)
    holding = [x1 < 410 and x2 > 390 and y1 < 560 and y2 > 520 for x1, y1, x2, y2 in footprints]
    assert 1 <= sum(holding) < n
    assert detector.runs == n + sum(holding)
