"""The perception stage: decoded frames → road users with keypoints and ground points, per frame.

Per frame: the detector runs on crops around the camera's ROIs (the whole frame without ROIs),
detections are mapped back to frame pixels, kept if they are road users above their class's
score threshold, de-duplicated across crops, pre-filtered to those standing near an ROI, then
people get 17 COCO keypoints (see :mod:`.pose` for why one single-person MoveNet run per box),
every road user gets a ground point (:mod:`.ground`), and only those whose ground point is inside
an ROI are kept. :func:`detect_clip` does this for a video file and yields records in the
detections-file shape of ``shared/design.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from core.clock import stamp_times
from core.geometry import CameraModel

from .detections import COCO_CLASSES, PERSON, ROAD_USER_IDS, VEHICLE_IDS, Detections
from .detectors import DETECTOR_ADAPTERS, Detector
from .errors import ModelFileError, RoiError
from .geometry import clip_boxes, input_size_for
from .ground import person_ground_points, vehicle_box_ground, vehicle_keypoint_ground
from .models import SessionConfig, load_model
from .motion_gate import METHODS, MotionGate, view_footprint
from .pose import POSE_ADAPTERS, VEHICLE_ADAPTERS, Apollo24Vehicle, MoveNetMultiPose, MoveNetSinglePose
from .roi import Polygon, Rect, as_polygons, check_rois, crop_rects, distance_to_rois, points_in_rois
from .tiles import Tiles, concat_flags, edge_tolerance, merge_views, stitch_fragments, truncated_sides, view_rects
from .timing import StageTimer
from .video import FrameSource
from .views import GroundPose, VirtualView, plan_views, view_truncated

#: Score thresholds per class for CenterNet, chosen on annotated vtest.avi frames (docs/perception.md):
#: people are confirmed by their keypoints as well (``min_person_keypoints``), so their threshold is lower.
CENTERNET_MIN_SCORES: dict[str, float] = {
    "person": 0.3, "bicycle": 0.35, "car": 0.35, "motorcycle": 0.35, "bus": 0.35, "truck": 0.35,
}  # fmt: skip
#: Thresholds for NanoDet, chosen the same way: at 0.3, three false people that pass the keypoint check (a traffic
#: cone, a blue post at the frame edge, one box around two walkers) score 0.31–0.37; at 0.4 none is left and no
#: pedestrian is lost (docs/perception.md).
NANODET_MIN_SCORES: dict[str, float] = {**CENTERNET_MIN_SCORES, "person": 0.4}
#: Each shipped detector's thresholds; :func:`detector_min_scores` falls back to CenterNet's for other models.
MIN_SCORES_BY_DETECTOR: dict[str, dict[str, float]] = {
    "centernet": CENTERNET_MIN_SCORES, "nanodet": NANODET_MIN_SCORES, "nanodet-int8": NANODET_MIN_SCORES,
}  # fmt: skip
#: The default detector's thresholds (``PipelineConfig().min_scores``).
DEFAULT_MIN_SCORES: dict[str, float] = NANODET_MIN_SCORES
#: What two 416² tiles cost, spent on one view (``PipelineConfig(tiles=None, detector_pixels=TWO_TILES_PIXELS)``:
#: 1280 × 720 → 768 × 448, scale 0.6 instead of the tiles' 0.54). Measured against the tiles in docs/perception.md.
TWO_TILES_PIXELS = 2 * 416 * 416


def detector_min_scores(detector: str) -> dict[str, float]:
    """A copy of the score thresholds per class for ``detector`` (a manifest name)."""
    return dict(MIN_SCORES_BY_DETECTOR.get(detector, CENTERNET_MIN_SCORES))


ProgressCallback = Callable[[int, int], None]
"""Called after each processed frame with (frames done, frames to do)."""


@dataclass(frozen=True)
class PipelineConfig:
    """Which models (manifest names) and thresholds the stage uses.

    ``detector``: ``"nanodet-int8"`` (the default: NanoDet-g 416, Apache-2.0, quantised to int8 by
    ``tools/convert_models/quantize.py`` — 1.9 × faster on one thread here, the same people found),
    ``"nanodet"`` (its float32 original), ``"centernet"`` (weights without a licence; use it with
    ``min_scores=CENTERNET_MIN_SCORES``), or a configured
    YOLO entry. The default runs NanoDet on 2 × 1 overlapping tiles of each crop instead of the
    whole crop: on the rendered demo scene that finds as many people and vehicles as CenterNet on
    the whole frame (NanoDet alone on the whole frame misses most road users under 80 px) for
    about the same CPU time; ``tiles=(3, 2)`` finds 40 % more people at 2.4 × the cost
    (docs/perception.md, *Tiled detection*).
    ``pose``: a MoveNet entry (keypoints per person box) or a YOLO-pose entry (which then finds
    the people itself, replacing the detector's people); ``None`` for boxes only.
    ``vehicle_keypoints``: an ApolloCar3D 24-keypoint entry, or ``None`` for box ground points.
    """

    detector: str = "nanodet-int8"
    pose: str | None = "movenet-lightning"
    vehicle_keypoints: str | None = None
    min_scores: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_MIN_SCORES))
    keypoint_min_score: float = 0.3
    nms_iou: float = 0.5
    crop_margin: int = 16
    crop_headroom: float = 0.25
    #: People/vehicles whose box bottom is more than this × box height outside every ROI get no pose run.
    roi_tolerance: float = 0.2
    #: With a single-person pose model, a person box needs this many keypoints scoring ≥
    #: ``keypoint_min_score`` to be kept: the detector's false people (posts, stones, cones at
    #: 0.2–0.38) get ≤ 2, real people ≥ 8 even when half hidden (docs/perception.md). 0 disables.
    min_person_keypoints: int = 5
    #: A detector that takes any input size (the int8 NanoDet) sees each view letterboxed into an input of at most
    #: this many pixels (multiples of 32, :func:`.geometry.input_size_for`), so the scale follows the view's
    #: size instead of a fixed 416². ``None`` (the default), or a model with a fixed input (CenterNet): the
    #: model's own size. One view at ``3 * TWO_TILES_PIXELS`` finds as many people as 3 × 2 tiles with far fewer
    #: unmatched vehicle boxes (docs/perception.md, *One view, sized by a pixel budget*).
    detector_pixels: int | None = None
    #: Tiled detection: the detector runs on ``(columns, rows)`` overlapping tiles of each crop, neighbours
    #: sharing ``tile_overlap`` of a tile, and the views are merged (:mod:`.tiles`). ``None``: the whole crop only.
    #: With ``detector_pixels`` each tile gets that many pixels.
    tiles: Tiles | None = (2, 1)
    tile_overlap: float = 0.2
    #: With tiles: run on the whole crop as well (costs one more detector run; road users wider than the overlap
    #: are stitched from their pieces without it).
    tile_whole: bool = False
    #: A fisheye camera with a ground pose and ROIs: the detector runs on virtual perspective views of the
    #: ROI (:mod:`.views`) instead of rectangles of the raw frame, each zoomed so that a standing person
    #: the fisheye shows at least ``view_min_fisheye_px`` tall is ``view_person_px`` tall in it (32 found more
    #: than 40 at two thirds of the cost, docs/perception.md), all views
    #: together at most ``view_pixels`` (``None``: no cap); people get their keypoints in their view.
    #: ``view_whole``: the ROI crops (untiled) as well. Other cameras, and a fisheye without a pose, as before.
    fisheye_views: bool = False
    view_person_px: float = 32.0
    view_min_fisheye_px: float = 20.0
    view_pixels: int | None = None
    view_whole: bool = False
    #: Motion gating (:mod:`.motion_gate`): skip a view on a frame where none of its pixels moved, nothing was
    #: detected in it for ``motion_hold_s`` seconds and it ran less than ``motion_refresh_s`` ago (``"diff"``: frame
    #: differencing; ``"mog2"``: OpenCV's background model). Off by default (docs/perception.md, *Motion gating*:
    #: the same recall on every clip measured; nothing to skip on busy footage, 61–70 % of the tiles on a night-like
    #: scene; the worker has no setting for it yet).
    motion_gate: bool = False
    motion_method: str = "diff"
    motion_refresh_s: float = 1.0
    motion_hold_s: float = 1.0
    session: SessionConfig = field(default_factory=SessionConfig)
    models_dir: Path | None = None

    def __post_init__(self) -> None:
        if self.tiles is not None:
            columns, rows = self.tiles
            if columns < 1 or rows < 1:
                raise ValueError(f"tiles must be at least (1, 1) columns × rows, got {self.tiles}")
        if not 0.0 <= self.tile_overlap < 1.0:
            raise ValueError(f"tile_overlap is a share of a tile in [0, 1), got {self.tile_overlap}")
        if self.detector_pixels is not None and self.detector_pixels < 32 * 32:
            raise ValueError(f"detector_pixels must be at least 32² = 1024 (or None), got {self.detector_pixels}")
        if self.motion_method not in METHODS:
            raise ValueError(f"motion_method must be one of {METHODS}, got {self.motion_method!r}")
        if self.motion_refresh_s <= 0 or self.motion_hold_s < 0:
            raise ValueError(f"motion_refresh_s must be > 0 and motion_hold_s ≥ 0, got {self.motion_refresh_s}, "
                             f"{self.motion_hold_s}")  # fmt: skip


@dataclass
class Models:
    """The loaded adapters; share one between clips to load and verify the files once."""

    detector: Detector
    person_detector: Detector | None
    pose: MoveNetSinglePose | MoveNetMultiPose | None
    vehicle: Apollo24Vehicle | None
    timer: StageTimer


def load_models(config: PipelineConfig, timer: StageTimer | None = None) -> Models:
    """Load and verify the configured models (raises :class:`~.errors.ModelFileError`)."""
    timer = timer or StageTimer()

    def open_(name: str, adapters: Mapping[str, Any], role: str) -> Any:
        model = load_model(name, models_dir=config.models_dir, config=config.session)
        adapter = adapters.get(model.spec.adapter)
        if adapter is None:
            raise ModelFileError(
                model.path, f"{name!r} has adapter {model.spec.adapter!r}, which cannot serve as the {role} "
                f"(usable: {', '.join(sorted(adapters))}); pick another model for it",
            )  # fmt: skip
        return adapter(model, timer=timer)

    detector = open_(config.detector, DETECTOR_ADAPTERS, "detector")
    person_detector = pose = None
    if config.pose is not None:
        opened = open_(config.pose, {**POSE_ADAPTERS, **DETECTOR_ADAPTERS}, "pose model")
        if isinstance(opened, Detector):
            if opened.keypoints != 17:
                raise ModelFileError(opened.model.path, f"{config.pose!r} gives no person keypoints; use a pose model")
            person_detector = opened
        else:
            pose = opened
    vehicle = None
    if config.vehicle_keypoints:
        vehicle = open_(config.vehicle_keypoints, VEHICLE_ADAPTERS, "vehicle keypoint model")
    return Models(detector, person_detector, pose, vehicle, timer)


def _round(values: NDArray[np.floating], digits: int) -> list[Any]:
    return np.round(np.asarray(values, dtype=np.float64), digits).tolist()  # type: ignore[no-any-return]


class FramePipeline:
    """Runs the stage on frames of one camera: fixed frame size and ROIs (raw-image pixels)."""

    def __init__(
        self,
        config: PipelineConfig,
        width: int,
        height: int,
        rois: Sequence[Sequence[Sequence[float]]] | Sequence[Polygon] | None = None,
        *,
        models: Models | None = None,
        lens: CameraModel | None = None,
        pose: GroundPose | None = None,
    ) -> None:
        self.config = config
        self.width, self.height = width, height
        self.rois = as_polygons(rois)
        problem = check_rois(self.rois, width, height)
        if problem:
            raise RoiError(problem)
        self.crops = crop_rects(self.rois, width, height, margin=config.crop_margin, headroom=config.crop_headroom)
        #: Virtual perspective views of a fisheye (empty for every other camera: the rectangles below then).
        self.virtual: list[VirtualView] = []
        self.models = models or load_models(config)
        if config.fisheye_views and lens is not None and lens.kind == "fisheye" and pose is not None and self.rois \
                and self.models.person_detector is None:  # fmt: skip
            self.virtual = plan_views(
                lens, self.rois, pose, min_person_px=config.view_person_px,
                min_fisheye_px=config.view_min_fisheye_px, max_pixels=config.view_pixels,
            )  # fmt: skip
        #: What the detector runs on: (view, the crop it belongs to, whether the view is a tile of it).
        self.views: list[tuple[Rect, Rect, bool]] = [
            (view, crop, is_tile)
            for crop in self.crops
            for view, is_tile in view_rects(crop, config.tiles, config.tile_overlap, config.tile_whole)
        ]
        if self.virtual:
            self.views = [(crop, crop, False) for crop in self.crops] if config.view_whole else []
        self._input_sizes: dict[tuple[Rect, int], tuple[int, int]] = {}
        self.timer = self.models.timer
        #: With ``config.motion_gate``: which views run on each frame, ``self.views`` then ``self.virtual`` in order.
        self.gate: MotionGate | None = None
        if config.motion_gate:
            rects = [view for view, _, _ in self.views] + [view_footprint(v, width, height) for v in self.virtual]
            self.gate = MotionGate(rects, width, height, refresh_s=config.motion_refresh_s,
                                   hold_s=config.motion_hold_s, method=config.motion_method)  # fmt: skip
        self._processed = 0
        unknown = set(config.min_scores) - set(ROAD_USER_IDS)
        if unknown:
            raise ValueError(f"min_scores for unknown classes {sorted(unknown)}; use {list(ROAD_USER_IDS)}")
        self._min_score = np.full(len(COCO_CLASSES), np.inf, np.float32)
        fallback = detector_min_scores(config.detector)
        for name, class_id in ROAD_USER_IDS.items():
            self._min_score[class_id] = config.min_scores.get(name, fallback[name])

    def _detect(
        self, rgb: NDArray[np.uint8], detector: Detector, active: NDArray[np.bool_] | None = None
    ) -> tuple[Detections, NDArray[np.bool_], NDArray[np.int64]]:
        """The detector on every view (``active``: on those marked), in frame pixels, with (N, 4) flags: cut by a
        tile side (left, top, right, bottom), and (N,) view ids: the tile's index in ``self.views``, −1 for a whole
        crop."""
        parts, flags, ids = [], [], []
        for index, (view, crop, is_tile) in enumerate(self.views):
            if active is not None and not active[index]:
                continue
            x1, y1, x2, y2 = view
            found = detector.detect(rgb[y1:y2, x1:x2], self._min_score, self.input_size(view, detector))
            with self.timer("postprocess"):
                shift = np.array([x1, y1, x1, y1], np.float32)
                kps = None
                if found.keypoints is not None:
                    kps = found.keypoints.copy()
                    kps[..., :2] += shift[:2]
                boxes = found.boxes + shift
                parts.append(Detections(boxes, found.scores, found.classes, kps))
                cut = truncated_sides(boxes, view, crop, edge_tolerance(view)) if is_tile else None
                flags.append(np.zeros((len(boxes), 4), bool) if cut is None else cut)
                ids.append(np.full(len(boxes), index if is_tile else -1, np.int64))
        ids.append(np.zeros(0, np.int64))  # every view may be gated off
        return Detections.concat(parts), concat_flags(flags), np.concatenate(ids)

    def input_size(self, view: Rect, detector: Detector) -> tuple[int, int] | None:
        """The detector input (width, height) for ``view``: from ``detector_pixels`` when the model takes any
        size, else ``None`` (the model's own)."""
        if self.config.detector_pixels is None or not getattr(detector, "free_axes", False):
            return None
        key = (view, id(detector))
        if key not in self._input_sizes:  # the views are fixed per camera: work it out once
            x1, y1, x2, y2 = view
            self._input_sizes[key] = input_size_for(x2 - x1, y2 - y1, self.config.detector_pixels)
        return self._input_sizes[key]

    def _merge(
        self, found: Detections, cut: NDArray[np.bool_], views: NDArray[np.int64], groups: NDArray[np.int64]
    ) -> Detections:
        """Stitch road users cut by tile sides, then class-group NMS across views, untruncated first (:mod:`.tiles`)."""
        if cut.any():
            boxes, scores, cut, source = stitch_fragments(found.boxes, found.scores, groups, cut)
            taken = found.take(source)
            found = Detections(boxes, scores, taken.classes, taken.keypoints)
            groups, views = groups[source], views[source]
        kept = merge_views(found.boxes, found.scores, groups, cut, iou=self.config.nms_iou, views=views)
        return found.take(kept)

    def _detect_views(
        self, images: Sequence[NDArray[np.uint8] | None], detector: Detector
    ) -> tuple[Detections, NDArray[np.bool_], NDArray[np.int64], NDArray[np.float32]]:
        """The detector on every virtual view (but those whose image is ``None``: gated off): detections in raw
        frame pixels, (N, 4) flags (column 0: touches its view's border), (N,) view ids (index in
        ``self.virtual``), (N, 4) boxes in their view's pixels."""
        parts, flags, ids, local = [], [], [], []
        for index, (view, image) in enumerate(zip(self.virtual, images, strict=True)):
            if image is None:
                continue
            size = view.size if getattr(detector, "free_axes", False) else None
            found = detector.detect(image, self._min_score, size)
            with self.timer("postprocess"):
                kps = None if found.keypoints is None else view.keypoints_to_fisheye(found.keypoints)
                boxes = view.boxes_to_fisheye(found.boxes).astype(np.float32)
                parts.append(Detections(boxes, found.scores, found.classes, kps))
                cut = np.zeros((len(boxes), 4), bool)
                cut[:, 0] = view_truncated(found.boxes, view.size)
                flags.append(cut)
                ids.append(np.full(len(boxes), index, np.int64))
                local.append(np.asarray(found.boxes, np.float32).reshape(-1, 4))
        local.append(np.zeros((0, 4), np.float32))  # every view may be gated off
        ids.append(np.zeros(0, np.int64))
        return Detections.concat(parts), concat_flags(flags), np.concatenate(ids), np.concatenate(local)

    def _detect_objects_in_views(self, rgb: NDArray[np.uint8], active: NDArray[np.bool_] | None = None) -> Detections:
        """:meth:`detect_objects` for a fisheye's virtual views (and the ROI crops with ``view_whole``): merged by
        the views' NMS (no stitching: a view's sides are curves in the frame), people near an ROI with their
        MoveNet keypoints found in the view they were detected in, mapped back (:mod:`.views`)."""
        on = np.ones(len(self.views) + len(self.virtual), bool) if active is None else active
        shown = on[len(self.views) :]
        with self.timer("preprocess"):
            images = [view.render(rgb) if run else None for view, run in zip(self.virtual, shown, strict=True)]
        found, cut, ids, local = self._detect_views(images, self.models.detector)
        if self.views:
            whole, whole_cut, whole_ids = self._detect(rgb, self.models.detector, on[: len(self.views)])
            found = Detections.concat([whole, found])
            cut, ids = concat_flags([whole_cut, cut]), np.concatenate([whole_ids, ids])
            local = np.concatenate([np.asarray(whole.boxes, np.float32).reshape(-1, 4), local])
        with self.timer("postprocess"):
            keep = (found.classes >= 0) & (found.classes < len(COCO_CLASSES))
            keep &= np.all(np.isfinite(found.boxes), axis=1)
            keep[keep] = found.scores[keep] >= self._min_score[found.classes[keep]]
            kps = None if found.keypoints is None else found.keypoints[keep]
            boxes = clip_boxes(found.boxes[keep], self.width, self.height)
            found = Detections(boxes, found.scores[keep], found.classes[keep], kps)
            cut, ids, local = cut[keep], ids[keep], local[keep]
            heights = found.boxes[:, 3] - found.boxes[:, 1]
            bottoms = np.stack([(found.boxes[:, 0] + found.boxes[:, 2]) / 2, found.boxes[:, 3]], axis=1)
            near = distance_to_rois(bottoms, self.rois) >= -self.config.roi_tolerance * heights
            groups = np.where(found.classes == PERSON, 0, np.where(np.isin(found.classes, list(VEHICLE_IDS)), 2, 1))
            kept = np.flatnonzero(near)[
                merge_views(
                    found.boxes[near],
                    found.scores[near],
                    groups[near],
                    cut[near],
                    iou=self.config.nms_iou,
                    views=ids[near],
                )
            ]
            found, ids, local = found.take(kept), ids[kept], local[kept]
        if not isinstance(self.models.pose, MoveNetSinglePose) or found.keypoints is not None:
            return found  # MultiPose (or none) runs on the frame in process()
        people = np.flatnonzero(found.classes == PERSON)
        kps = np.zeros((len(found), 17, 3), np.float32)
        for index, view in enumerate(self.virtual):
            members = people[ids[people] == index]
            image = images[index]
            if members.size and image is not None:
                kps[members] = view.keypoints_to_fisheye(self.models.pose.estimate(image, local[members]))
        members = people[ids[people] < 0]
        if members.size:
            kps[members] = self.models.pose.estimate(rgb, found.boxes[members])
        with self.timer("postprocess"):
            keep = np.ones(len(found), bool)
            if self.config.min_person_keypoints > 0:
                confident = (kps[people, :, 2] >= self.config.keypoint_min_score).sum(axis=1)
                keep[people] = confident >= self.config.min_person_keypoints
            return Detections(found.boxes, found.scores, found.classes, kps).take(keep)

    def detect_objects(self, rgb: NDArray[np.uint8], active: NDArray[np.bool_] | None = None) -> Detections:
        """Road users in the frame (before ROI filtering); people keep YOLO-pose keypoints if any (or, with virtual
        views, the MoveNet keypoints found in their view). ``active``: (len(views) + len(virtual),) the views to
        run (the motion gate's decision); ``None``: all."""
        if self.virtual:
            return self._detect_objects_in_views(rgb, active)
        found, cut, views = self._detect(rgb, self.models.detector, active)
        people: Detections | None = None
        if self.models.person_detector is not None:
            people, people_cut, people_views = self._detect(rgb, self.models.person_detector, active)
        with self.timer("postprocess"):
            keep = (found.classes >= 0) & (found.classes < len(COCO_CLASSES))
            if people is not None:
                keep &= found.classes != PERSON
            found, cut, views = found.take(keep), cut[keep], views[keep]
            keep = found.scores >= self._min_score[found.classes]
            found, cut, views = found.take(keep), cut[keep], views[keep]
            found = Detections(clip_boxes(found.boxes, self.width, self.height), found.scores, found.classes)
            groups = np.where(found.classes == PERSON, 0, np.where(np.isin(found.classes, list(VEHICLE_IDS)), 2, 1))
            found = self._merge(found, cut, views, groups.astype(np.int64))
            if people is not None:
                keep = people.scores >= self._min_score[PERSON]
                people, people_cut, people_views = people.take(keep), people_cut[keep], people_views[keep]
                people = Detections(
                    clip_boxes(people.boxes, self.width, self.height), people.scores, people.classes, people.keypoints
                )
                people = self._merge(people, people_cut, people_views, np.zeros(len(people), np.int64))
        return found if people is None else _with_people(found, people)

    def process(self, frame_bgr: NDArray[np.uint8], t: float | None = None) -> list[dict[str, Any]]:
        """One BGR frame (height, width, 3) → the ``objects`` list of its detections-file record.

        ``t``: the frame's time on the clip's clock, seconds, for the motion gate's refresh and hold (``None``:
        frames processed so far ÷ 10 fps, the demo's rate)."""
        t = self._processed / 10.0 if t is None else float(t)
        self._processed += 1
        active = None
        if self.gate is not None:
            with self.timer("motion_gate"):
                active = self.gate.decide(frame_bgr, t)
        with self.timer("preprocess"):
            rgb = np.asarray(cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        objects = self._process(rgb, active)
        if self.gate is not None:
            self.gate.observe(np.array([o["box"] for o in objects], np.float64).reshape(-1, 4), t)
        return objects

    def _process(self, rgb: NDArray[np.uint8], active: NDArray[np.bool_] | None) -> list[dict[str, Any]]:
        found = self.detect_objects(rgb, active)
        with self.timer("postprocess"):
            heights = found.boxes[:, 3] - found.boxes[:, 1]
            bottoms = np.stack([(found.boxes[:, 0] + found.boxes[:, 2]) / 2, found.boxes[:, 3]], axis=1)
            near = distance_to_rois(bottoms, self.rois) >= -self.config.roi_tolerance * heights
            found = found.take(near)
            is_person = found.classes == PERSON
        person_kps = found.keypoints[is_person] if found.keypoints is not None else None
        if person_kps is None and self.models.pose is not None:
            person_kps = self.models.pose.estimate(rgb, found.boxes[is_person])
            if isinstance(self.models.pose, MoveNetSinglePose) and self.config.min_person_keypoints > 0:
                with self.timer("postprocess"):
                    confident = (person_kps[:, :, 2] >= self.config.keypoint_min_score).sum(axis=1)
                    looks_human = confident >= self.config.min_person_keypoints
                    keep = ~is_person
                    keep[np.flatnonzero(is_person)[looks_human]] = True
                    found, person_kps = found.take(keep), person_kps[looks_human]
                    is_person = found.classes == PERSON
        vehicle_kps = None
        is_vehicle = np.isin(found.classes, list(VEHICLE_IDS))
        if self.models.vehicle is not None:
            vehicle_kps = self.models.vehicle.estimate(rgb, found.boxes[is_vehicle])
        with self.timer("postprocess"):
            return self._records(found, is_person, person_kps, is_vehicle, vehicle_kps)

    def _records(
        self,
        found: Detections,
        is_person: NDArray[np.bool_],
        person_kps: NDArray[np.float32] | None,
        is_vehicle: NDArray[np.bool_],
        vehicle_kps: NDArray[np.float32] | None,
    ) -> list[dict[str, Any]]:
        n = len(found)
        ground = np.zeros((n, 2), np.float32)
        sources: list[str] = ["box"] * n
        ground_points: list[NDArray[np.float32] | None] = [None] * n
        keypoints: list[NDArray[np.float32] | None] = [None] * n
        people = np.flatnonzero(is_person)
        points, from_ankles = person_ground_points(
            found.boxes[people], person_kps, min_score=self.config.keypoint_min_score
        )
        for j, i in enumerate(people):
            ground[i] = points[j]
            sources[i] = "ankles" if from_ankles[j] else "box"
            keypoints[i] = None if person_kps is None else person_kps[j]
        others = np.flatnonzero(~is_person)
        corners, bottom = vehicle_box_ground(found.boxes[others])
        for j, i in enumerate(others):
            ground[i], ground_points[i] = bottom[j], corners[j]
        if vehicle_kps is not None:
            vehicles = np.flatnonzero(is_vehicle)
            used, centre, vsources = vehicle_keypoint_ground(
                found.boxes[vehicles], vehicle_kps, min_score=self.config.keypoint_min_score
            )
            for j, i in enumerate(vehicles):
                ground[i], sources[i] = centre[j], vsources[j]
                ground_points[i], keypoints[i] = used[j], vehicle_kps[j]
        keep = points_in_rois(ground, self.rois)
        objects = []
        for i in np.flatnonzero(keep):
            kps = keypoints[i]
            on_ground = ground_points[i]
            record: dict[str, Any] = {
                "class": COCO_CLASSES[int(found.classes[i])],
                "score": round(float(found.scores[i]), 4),
                "box": _round(found.boxes[i], 1),
                "keypoints": None if kps is None else _round(kps, 3),
                "ground": _round(ground[i], 1),
                "ground_source": sources[i],
            }
            if on_ground is not None:
                record["ground_points"] = _round(on_ground, 1)
            objects.append(record)
        return objects


def _with_people(found: Detections, people: Detections) -> Detections:
    """Detector results without keypoints plus YOLO-pose people with them (others get zeros)."""
    kps = np.zeros((len(found), 17, 3), np.float32)
    return Detections.concat([Detections(found.boxes, found.scores, found.classes, kps), people])


def detect_clip(
    video_path: Path | str,
    camera: str,
    *,
    stride: int = 1,
    frames: Sequence[int] | None = None,
    rois: Sequence[Sequence[Sequence[float]]] | Sequence[Polygon] | None = None,
    on_progress: ProgressCallback | None = None,
    config: PipelineConfig | None = None,
    models: Models | None = None,
    t_offset: float = 0.0,
    fps: float | None = None,
    lens: CameraModel | None = None,
    pose: GroundPose | None = None,
    drift_s_per_h: float = 0.0,
) -> Iterator[dict[str, Any]]:
    """Detections-file records ``{"camera", "frame", "t", "objects"}`` for a clip, in frame order.

    Every ``stride``-th frame from 0, or exactly ``frames`` (0-based indices; ``stride`` is then ignored). ``t`` is
    the frame's study-clock time ``core.clock.stamp_times(frame, t_offset, fps, drift_s_per_h)`` seconds —
    ``t_offset + frame / fps * (1 + drift_s_per_h / 3600)``, the clip's start offset (s) and clock drift (s/h) —
    rounded to 1 µs (``fps`` defaults to the clip's own; pass the probed value to override it). ``lens`` and
    ``pose`` (the camera's lens model and ground pose) serve ``config.fisheye_views``; without them the views are
    the frame's rectangles. The clip is opened, the ROIs checked and the models loaded
    *before* this returns, so those errors (:class:`~.errors.ClipError`, :class:`~.errors.RoiError`,
    :class:`~.errors.ModelFileError`) come at once; a clip that stops decoding early or changes
    frame size raises :class:`~.errors.ClipError` while iterating — write the records with
    :func:`~.io.write_detections`, which leaves no half-written file behind.
    """
    config = config or PipelineConfig()
    source = FrameSource(video_path, stride=stride, frames=frames, fps=fps)
    try:
        pipeline = FramePipeline(config, source.width, source.height, rois, models=models, lens=lens, pose=pose)
    except BaseException:
        source.close()
        raise
    return _records(source, pipeline, camera, (t_offset, drift_s_per_h), on_progress)


def _records(
    source: FrameSource,
    pipeline: FramePipeline,
    camera: str,
    clock: tuple[float, float],
    on_progress: ProgressCallback | None,
) -> Iterator[dict[str, Any]]:
    """The records of :func:`detect_clip`; ``clock``: the clip's start offset (s) and drift (s/h)."""
    offset_s, drift_s_per_h = clock
    with source:
        total = len(source.indices)
        for done, (index, frame) in enumerate(source.read(pipeline.timer), start=1):
            objects = pipeline.process(frame, index / source.fps)
            t = round(float(stamp_times(index, offset_s, source.fps, drift_s_per_h)), 6)
            yield {"camera": camera, "frame": index, "t": t, "objects": objects}
            if on_progress is not None:
                on_progress(done, total)
