"""Body and head orientation of pedestrians in the plan, from their 17 COCO keypoints.

Method (after the crossing-intention paper, ``shared/papers/pedestrian-crossing-intention.txt``: the
body's orientation is the normal of the left-to-right shoulder vector, on the side of the face, in a
top view of the points). Here the "depth" of each keypoint comes from the camera's geometry instead of
a stereo camera:

1. **To the plan.** Each upper-body keypoint (nose, eyes, ears, shoulders) is cut out of its camera
   ray at its height on a standing body (a share of the class's stature, :data:`KEYPOINT_HEIGHT_SHARE`):
   the ray's ground point (``mapping.to_plan``) slides toward the camera by ``1 - h / camera_height``
   (exact for a pinhole camera, the correction :mod:`core.fusion.projection` makes for ankles). A camera
   whose position is unknown maps the keypoint's image offset from the ground point through the local
   Jacobian of the ground mapping at the ground point (:func:`core.fusion.mapping.plan_jacobian`): the
   direction error of that first-order map is small for a person far from the camera.
2. **Body.** The plan vector from the right to the left shoulder is the body's left; forward is that
   vector turned 90° clockwise. A pose model labels left and right from the face, and may swap them for
   a person seen from behind, so the side is checked by the nose: it lies ahead of the ears' midpoint by
   about 10 cm; when it lies behind it, the labels were swapped and the heading turns by 180°.
3. **Head.** Forward of the ear line (right to left ear, turned clockwise), disambiguated the same way,
   averaged with the direction from the ears' midpoint to the nose.
4. **Confidence** (0–1): the smaller keypoint score of the pair times how much of its full length the
   pair shows in the image (a side view foreshortens the shoulder line, so its normal is less certain).
   Keypoints scoring under ``min_score`` give no estimate (NaN, confidence 0).
5. **Fusion and smoothing** (:func:`fuse_circular`, :func:`smooth_circular`): the estimates of several
   cameras at one time step are a confidence-weighted circular mean (unit vectors weighted by their
   confidence), as positions are fused across cameras; then each track's series is smoothed by a
   Gaussian kernel over time, again on unit vectors (so 359° and 1° average to 0°).

Angles are plan degrees, 0° = east, counter-clockwise (the trajectories file's convention).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..classes import HEIGHTS, PERSON
from ..fusion.detections import ground_points
from ..fusion.mapping import GroundMapping, plan_jacobian
from ..fusion.stamps import stamp_shift

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR, LEFT_SHOULDER, RIGHT_SHOULDER = range(7)
#: The keypoints used (COCO 0–6), and their height on a standing body as a share of the stature
#: (the simulation's body model, ``simulation/render.py``, and anthropometric tables agree within 2 %).
UPPER_BODY: Final[tuple[int, ...]] = (NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR, LEFT_SHOULDER, RIGHT_SHOULDER)
KEYPOINT_HEIGHT_SHARE: Final[FloatArray] = np.array([0.93, 0.945, 0.945, 0.93, 0.93, 0.82, 0.82])
#: Shoulder and ear widths as a share of the stature: the image length of a pair seen square-on.
SHOULDER_SHARE, EAR_SHARE = 0.22, 0.08


@dataclass(frozen=True)
class OrientationConfig:
    """Settings of the orientation estimate.

    Attributes:
        min_score: a keypoint under this score is not used (a pair needs both).
        stature_m: the assumed height of a pedestrian (metres), for the keypoints' heights.
        smooth_sigma_s: standard deviation of the Gaussian time kernel of :func:`smooth_circular` (s).
        min_conf: a smoothed estimate under this confidence is dropped (NaN).
        match_m: a detection is a track's when its ground point is within this distance (m) of the
            track's position at the same time step (:func:`assign_to_tracks`).
    """

    min_score: float = 0.3
    stature_m: float = float(HEIGHTS[PERSON])
    smooth_sigma_s: float = 0.35
    min_conf: float = 0.15
    match_m: float = 1.0


@dataclass(frozen=True, eq=False)
class Orientation:
    """N orientation estimates.

    Attributes:
        body_deg, head_deg: (N,) plan degrees in [0, 360), NaN where unknown.
        body_conf, head_conf: (N,) confidences in [0, 1] (0 where unknown).
    """

    body_deg: FloatArray
    head_deg: FloatArray
    body_conf: FloatArray
    head_conf: FloatArray

    def __len__(self) -> int:
        return int(self.body_deg.shape[0])

    @classmethod
    def unknown(cls, n: int) -> Orientation:
        nan, zero = np.full(n, np.nan), np.zeros(n)
        return cls(nan, nan.copy(), zero, zero.copy())


def _turn_cw(v: FloatArray) -> FloatArray:
    """(..., 2) vectors turned 90° clockwise: a body's left -> its forward."""
    return np.stack([v[..., 1], -v[..., 0]], axis=-1)


def plan_keypoints(
    mapping: GroundMapping, keypoints: FloatArray, ground_px: FloatArray, *, stature_m: float
) -> FloatArray:
    """The upper-body keypoints in the plan at their heights on the body.

    Args:
        mapping: the camera's raw pixels -> plan mapping.
        keypoints: (N, 17, 3) raw pixels x, y and score (COCO order).
        ground_px: (N, 2) raw-pixel ground point of each person (between the feet).
        stature_m: the person's height (m).

    Returns:
        (N, 7, 2) plan metres of :data:`UPPER_BODY`, NaN where a ray misses the plane.
    """
    n = keypoints.shape[0]
    px = keypoints[:, : len(UPPER_BODY), :2].reshape(-1, 2).astype(np.float64)
    heights = np.tile(KEYPOINT_HEIGHT_SHARE * stature_m, n)
    position = mapping.camera_position
    if position is not None and float(position[2]) > 0:
        ground = mapping.to_plan(px)
        factor = 1.0 - heights / float(position[2])
        out = position[None, :2] + (ground - position[None, :2]) * factor[:, None]
        return np.asarray(out, np.float64).reshape(n, len(UPPER_BODY), 2)
    g = np.asarray(ground_px, np.float64).reshape(-1, 2)
    base = mapping.to_plan(g)
    jac = plan_jacobian(mapping, g, at=base)
    offsets = keypoints[:, : len(UPPER_BODY), :2] - g[:, None, :]
    return np.asarray(base[:, None, :] + np.einsum("nij,nkj->nki", jac, offsets), np.float64)


def _pair_forward(
    plan: FloatArray, kps: FloatArray, box_h: FloatArray, left: int, right: int, share: float, min_score: float
) -> tuple[FloatArray, FloatArray]:
    """Forward unit vectors (N, 2) from a left/right pair (as labelled), and their confidences (N,)."""
    vec = plan[:, left] - plan[:, right]
    length = np.hypot(vec[:, 0], vec[:, 1])
    score = np.minimum(kps[:, left, 2], kps[:, right, 2])
    image_len = np.hypot(*(kps[:, left, :2] - kps[:, right, :2]).T)
    shown = np.clip(image_len / np.maximum(share * box_h, 1e-9), 0.1, 1.0)
    ok = (score >= min_score) & np.isfinite(length) & (length > 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        fwd = _turn_cw(vec) / length[:, None]
    fwd[~ok] = np.nan
    return fwd, np.where(ok, score * shown, 0.0)


def estimate_orientation(
    mapping: GroundMapping,
    keypoints: npt.NDArray[np.floating[Any]],
    ground_px: FloatArray,
    box: FloatArray,
    config: OrientationConfig | None = None,
) -> Orientation:
    """Body and head orientation of N people seen by one camera (see the module docstring).

    Args:
        mapping: the camera's ground mapping.
        keypoints: (N, 17, 3) raw pixels and scores, COCO order.
        ground_px: (N, 2) raw-pixel ground points.
        box: (N, 4) x1, y1, x2, y2 raw pixels (its height scales the foreshortening check).

    Returns:
        The N estimates; NaN (confidence 0) where the keypoints do not allow one.
    """
    cfg = config or OrientationConfig()
    kps = np.asarray(keypoints, np.float64).reshape(-1, 17, 3)
    n = kps.shape[0]
    if n == 0:
        return Orientation.unknown(0)
    box = np.asarray(box, np.float64).reshape(-1, 4)
    box_h = box[:, 3] - box[:, 1]
    plan = plan_keypoints(mapping, kps, ground_px, stature_m=cfg.stature_m)
    body, body_conf = _pair_forward(plan, kps, box_h, LEFT_SHOULDER, RIGHT_SHOULDER, SHOULDER_SHARE, cfg.min_score)
    head, head_conf = _pair_forward(plan, kps, box_h, LEFT_EAR, RIGHT_EAR, EAR_SHARE, cfg.min_score)
    ears_mid = (plan[:, LEFT_EAR] + plan[:, RIGHT_EAR]) / 2
    ears_score = np.minimum(kps[:, LEFT_EAR, 2], kps[:, RIGHT_EAR, 2])
    nose_ok = (kps[:, NOSE, 2] >= cfg.min_score) & (ears_score >= cfg.min_score)
    nose_vec = np.where(nose_ok[:, None], plan[:, NOSE] - ears_mid, np.nan)
    # The nose lies ahead of the ears: a pair whose forward points away from it had its labels swapped.
    for fwd in (body, head):
        behind = np.einsum("ni,ni->n", np.nan_to_num(fwd), np.nan_to_num(nose_vec)) < 0
        fwd[behind] *= -1
    # The head: the ear line's normal and the ears-to-nose direction, averaged as unit vectors.
    nose_len = np.hypot(nose_vec[:, 0], nose_vec[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        nose_dir = nose_vec / nose_len[:, None]
    nose_w = np.where(np.isfinite(nose_len) & (nose_len > 1e-9), np.minimum(kps[:, NOSE, 2], 1.0) * 0.5, 0.0)
    head_sum = np.nan_to_num(head) * head_conf[:, None] + np.nan_to_num(nose_dir) * nose_w[:, None]
    head_w = head_conf + nose_w
    head_deg = np.where(head_w > 0, np.degrees(np.arctan2(head_sum[:, 1], head_sum[:, 0])) % 360.0, np.nan)
    body_deg = np.where(body_conf > 0, np.degrees(np.arctan2(body[:, 1], body[:, 0])) % 360.0, np.nan)
    return Orientation(body_deg, head_deg, body_conf, np.clip(head_w, 0.0, 1.0) * (head_w > 0))


def fuse_circular(group: IntArray, deg: FloatArray, conf: FloatArray, n_groups: int) -> tuple[FloatArray, FloatArray]:
    """Confidence-weighted circular mean of the estimates of each group (a track's time step, all cameras).

    Args:
        group: (N,) group index of each estimate, 0..n_groups-1.
        deg: (N,) plan degrees (NaN: none). conf: (N,) confidences in [0, 1].

    Returns:
        ``(deg (G,), conf (G,))``: the mean direction (NaN for a group without an estimate) and its
        confidence ``R × (1 - Π(1 - conf_i))``: the agreement of the estimates (the mean resultant
        length R of the weighted unit vectors) times the chance that at least one of them is right.
    """
    ok = np.isfinite(deg) & (conf > 0)
    g, d, c = group[ok], np.radians(deg[ok]), conf[ok]
    cx = np.bincount(g, c * np.cos(d), minlength=n_groups)
    sy = np.bincount(g, c * np.sin(d), minlength=n_groups)
    w = np.bincount(g, c, minlength=n_groups)
    miss = np.ones(n_groups)
    np.multiply.at(miss, g, 1.0 - np.clip(c, 0.0, 1.0))
    r = np.hypot(cx, sy)
    out = np.where(w > 0, np.degrees(np.arctan2(sy, cx)) % 360.0, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        agreement = np.where(w > 0, r / w, 0.0)
    return out, agreement * (1.0 - miss)


def smooth_circular(
    t: FloatArray, deg: FloatArray, conf: FloatArray, sigma_s: float, min_conf: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """One track's series (T,) smoothed over time by a Gaussian kernel on confidence-weighted unit vectors.

    Args:
        t: (T,) seconds, increasing. deg: (T,) plan degrees (NaN: none). conf: (T,) in [0, 1].
        sigma_s: the kernel's standard deviation (s); 0 keeps the series.
        min_conf: smoothed values under this confidence become NaN (confidence 0).

    Returns:
        ``(deg (T,), conf (T,))``; the confidence is the kernel-weighted mean confidence times the
        resultant length (how well the neighbours agree). Times more than 3 sigma from any estimate
        stay unknown.
    """
    ok = np.isfinite(deg) & (conf > 0)
    if not ok.any() or sigma_s <= 0:
        return np.where(ok, deg, np.nan), np.where(ok, conf, 0.0)
    tt, rad, c = t[ok], np.radians(deg[ok]), conf[ok]
    lo = np.searchsorted(tt, t - 3 * sigma_s)
    hi = np.searchsorted(tt, t + 3 * sigma_s, side="right")
    out_d, out_c = np.full(t.shape, np.nan), np.zeros(t.shape)
    for i in np.flatnonzero(hi > lo):
        k = np.exp(-0.5 * ((tt[lo[i] : hi[i]] - t[i]) / sigma_s) ** 2)
        w = k * c[lo[i] : hi[i]]
        x, y = float(w @ np.cos(rad[lo[i] : hi[i]])), float(w @ np.sin(rad[lo[i] : hi[i]]))
        total = float(w.sum())
        value = np.hypot(x, y) / total * (total / float(k.sum()))
        if value >= min_conf:
            out_d[i], out_c[i] = np.degrees(np.arctan2(y, x)) % 360.0, value
    return out_d, out_c


def assign_to_tracks(
    det_slot: IntArray,
    det_xy: FloatArray,
    row_slot: IntArray,
    row_xy: FloatArray,
    max_m: float,
) -> IntArray:
    """The trajectory row each detection belongs to: the nearest row at the same slot within ``max_m``.

    Args:
        det_slot: (N,) common-clock slot of each detection; det_xy: (N, 2) its plan ground point (m).
        row_slot: (R,) slot of each candidate trajectory row (pedestrians only); row_xy: (R, 2) metres.

    Returns:
        (N,) index into the rows, -1 where no row is near enough. Two detections of one camera may
        take the same row (a split person); fusion averages them.
    """
    out = np.full(det_slot.shape[0], -1, np.int64)
    if not det_slot.size or not row_slot.size:
        return out
    order = np.argsort(row_slot, kind="stable")
    slots = row_slot[order]
    lo = np.searchsorted(slots, det_slot, side="left")
    hi = np.searchsorted(slots, det_slot, side="right")
    for i in np.flatnonzero((hi > lo) & np.all(np.isfinite(det_xy), axis=1)):
        cand = order[lo[i] : hi[i]]
        d = np.hypot(*(row_xy[cand] - det_xy[i]).T)
        j = int(np.argmin(d))
        if d[j] <= max_m:
            out[i] = cand[j]
    return out


@dataclass(frozen=True, eq=False)
class CameraKeypoints:
    """One camera's person detections with keypoints (N rows).

    Attributes:
        camera: the camera's name (a key of the mappings).
        t: (N,) capture time on the study clock (s). box: (N, 4) raw pixels.
        keypoints: (N, 17, 3) raw pixels and scores, COCO order (float32 from records: 200 bytes a person).
    """

    camera: str
    t: FloatArray
    box: FloatArray
    keypoints: npt.NDArray[np.floating[Any]]

    @classmethod
    def from_records(
        cls,
        camera: str,
        records: Iterable[Mapping[str, Any]],
        *,
        offset_s: float | None = None,
        fps: float | None = None,
        drift_s_per_h: float = 0.0,
    ) -> CameraKeypoints:
        """The people with 17 keypoints of a Detections file's records (dicts of ``shared/design.md``).

        ``offset_s``: the clip's start offset now (study clock, s), ``drift_s_per_h`` its clock drift now (s/h):
        the times are re-stamped ``core.fusion.stamps.stamp_times`` of them as the tracking stage re-stamps the
        detections (``core.fusion.stamps.restamp``), since the file carries the offset the clip had when it was
        detected; ``fps`` None: the file's own rate. None: the file's times as they are."""
        t: list[float] = []
        frames: list[int] = []
        boxes: list[Sequence[float]] = []
        kps: list[Sequence[Sequence[float]]] = []
        for record in records:
            for obj in record.get("objects") or ():
                points = obj.get("keypoints")
                if obj.get("class") == "person" and points is not None and len(points) == 17:
                    t.append(float(record["t"]))
                    frames.append(int(record.get("frame", 0)))
                    boxes.append(obj["box"])
                    kps.append(points)
        times = np.asarray(t, np.float64)
        if offset_s is not None and times.size:
            times = times + stamp_shift(np.asarray(frames, np.int64), times, offset_s, fps, drift_s_per_h)
        return cls(
            camera,
            times,
            np.asarray(boxes, np.float64).reshape(-1, 4),
            np.asarray(kps, np.float32).reshape(-1, 17, 3),  # an hour of three cameras: millions of people
        )


#: The trajectories file's orientation columns (``core.tracking.trajectories.ORIENTATION_COLUMNS``).
ORIENTATION_FIELDS: Final[tuple[str, str, str]] = ("body_heading_deg", "head_heading_deg", "orientation_conf")


def track_orientation(
    track_id: npt.NDArray[np.generic],
    is_person: BoolArray,
    t: FloatArray,
    xy: FloatArray,
    cameras: Sequence[CameraKeypoints],
    mappings: Mapping[str, GroundMapping],
    config: OrientationConfig | None = None,
) -> FloatArray:
    """The orientation columns of a trajectories table: per row, body and head heading and a confidence.

    Args:
        track_id: (R,) track of each row; rows of a track are in time order. is_person: (R,) pedestrian rows.
        t: (R,) seconds on the study clock; xy: (R, 2) plan metres.
        cameras: each camera's person detections with keypoints; mappings: each camera's ground mapping.

    Returns:
        (R, 3) ``body_heading_deg, head_heading_deg, orientation_conf`` (the body's confidence); NaN
        (confidence NaN) on vehicles' rows and where no camera saw a pedestrian's shoulders.
    """
    cfg = config or OrientationConfig()
    n = t.shape[0]
    out = np.full((n, 3), np.nan)
    people = np.flatnonzero(is_person)
    if not people.size:
        return out
    codes = pd.factorize(pd.Series(track_id[people]))[0]
    people = people[np.lexsort((t[people], codes))]
    dt = float(np.median(np.diff(np.unique(np.round(t[people], 6))))) if people.size > 1 else 1.0
    dt = dt if np.isfinite(dt) and dt > 0 else 1.0
    t0 = float(t[people].min())
    row_slot = np.rint((t[people] - t0) / dt).astype(np.int64)
    groups, body_d, body_c, head_d, head_c = [], [], [], [], []
    for cam in cameras:
        mapping = mappings.get(cam.camera)
        if mapping is None or not len(cam.t):
            continue
        cls = np.full(len(cam.t), PERSON, np.int64)
        ground, _ = ground_points(cls, cam.box, cam.keypoints[:, 15:17])
        det_xy = mapping.to_plan(ground)
        slot = np.rint((cam.t - t0) / dt).astype(np.int64)
        row = assign_to_tracks(slot, det_xy, row_slot, xy[people], cfg.match_m)
        hit = row >= 0
        if not hit.any():
            continue
        est = estimate_orientation(mapping, cam.keypoints[hit], ground[hit], cam.box[hit], cfg)
        groups.append(row[hit])
        body_d.append(est.body_deg)
        body_c.append(est.body_conf)
        head_d.append(est.head_deg)
        head_c.append(est.head_conf)
    if not groups:
        return out
    g = np.concatenate(groups)
    fused_body = fuse_circular(g, np.concatenate(body_d), np.concatenate(body_c), people.size)
    fused_head = fuse_circular(g, np.concatenate(head_d), np.concatenate(head_c), people.size)
    ids = track_id[people]
    bounds = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1], True])
    tp = t[people]
    for a, b in itertools.pairwise(bounds):
        bd, bc = smooth_circular(tp[a:b], fused_body[0][a:b], fused_body[1][a:b], cfg.smooth_sigma_s, cfg.min_conf)
        hd, _ = smooth_circular(tp[a:b], fused_head[0][a:b], fused_head[1][a:b], cfg.smooth_sigma_s, cfg.min_conf)
        out[people[a:b], 0], out[people[a:b], 1], out[people[a:b], 2] = bd, hd, np.where(np.isfinite(bd), bc, np.nan)
    return out
