"""What each camera's detector reports for a simulated scene.

Per camera frame (at the camera's own capture times, so cameras are not simultaneous):
road users are placed at their true state at that instant; a pedestrian's 17 COCO key points
(at their heights on a walking body: ankles ~9 cm up (core.classes.ANKLE_HEIGHT_M), knees, hips, shoulders, head) and a
vehicle's 8 box corners are projected through the lens; then

* field of view: objects mostly outside the frame, behind the camera or too small are missed,
  boxes are clipped to the frame;
* occlusion: by nearer road users and fixed obstacles (share of the box covered); heavily
  occluded objects are missed, occluded key points get low scores;
* detector errors: pixel noise proportional to object size, correlated missed detections
  (a detector loses the same person for several frames), low-score ankles, vehicle class
  confusions, and false positives shaped like real road users;
* time stamps: each camera's frame 0 is at its own start time (a sync offset) and its clock
  may carry a residual error.

Detectors are modelled as amodal (a partly occluded object's box covers the whole object).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter
from scipy.special import ndtr

from core.classes import ANKLE_HEIGHT_M, CLASS_GROUP, CLASS_INDEX, DIMENSIONS, HEIGHTS, PERSON

from .agents import Population
from .cameras import CameraRig
from .heads import head_offsets
from .layout import Obstacle

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Key point offsets in the body frame: (forward m, left m, height as a share of stature).
#: The last column flags points that swing with the gait (1 = leg/arm swings forward).
_BODY = np.array(
    [
        [0.10, 0.00, 0.930, 0],
        [0.08, 0.03, 0.945, 0],
        [0.08, -0.03, 0.945, 0],
        [0.00, 0.07, 0.930, 0],
        [0.00, -0.07, 0.930, 0],
        [0.00, 0.19, 0.820, 0],
        [0.00, -0.19, 0.820, 0],
        [0.02, 0.22, 0.630, -0.5],
        [0.02, -0.22, 0.630, 0.5],
        [0.04, 0.23, 0.480, -0.8],
        [0.04, -0.23, 0.480, 0.8],
        [0.00, 0.11, 0.530, 0],
        [0.00, -0.11, 0.530, 0],
        [0.00, 0.10, 0.280, 0.5],
        [0.00, -0.10, 0.280, -0.5],
        [0.00, 0.09, 0.0, 1.0],
        [0.00, -0.09, 0.0, -1.0],
    ]
)
STRIDE_M = 1.4
SWING_M = 0.3


@dataclass(frozen=True)
class DetectorModel:
    """How good the simulated detector is.

    Attributes:
        p_detect: detection probability of a fully visible, large enough object.
        miss_correlation: frame-to-frame correlation of the latent miss process (0 = independent).
        max_occlusion: objects with more of their box covered are never detected.
        min_height_px: (person, vehicle) smallest box height detected.
        keypoint_sigma_rel: key point noise as a share of the box height (floor 1 px).
        box_sigma_rel: box edge noise as a share of the box size (floor 1 px).
        ankle_dropout: chance that an ankle's score falls below 0.3 although visible.
        class_confusion: chance a vehicle is reported with another class of its group.
        fp_rate: false positives per camera frame.
        fp_mean_frames: mean number of consecutive frames a false positive lasts.
        head_turns: pedestrians turn their heads toward traffic (:mod:`.heads`; the nose, eyes and ears turn
            about the head's axis; boxes and occlusion are those of the unturned head, so every other output and
            random draw stays the same); off, every head faces the walking direction, as before this option.
        visible_boxes: a partly hidden road user's box is the bounding box of its part that nearer road users
            and obstacles leave visible (as a real detector's is: a car passing a queue has its box cut by the
            queued cars), instead of its whole (amodal) box.
    """

    p_detect: float = 0.93
    miss_correlation: float = 0.85
    max_occlusion: float = 0.6
    min_height_px: tuple[float, float] = (22.0, 14.0)
    keypoint_sigma_rel: float = 0.012
    box_sigma_rel: float = 0.02
    ankle_dropout: float = 0.08
    class_confusion: float = 0.04
    fp_rate: float = 0.1
    fp_mean_frames: float = 2.0
    visible_boxes: bool = False
    head_turns: bool = False


@dataclass(frozen=True, eq=False)
class Rendered:
    """One camera's detections as arrays (the columnar form of its Detections file).

    Frames (M): ``frame`` (M,) int64 camera frame numbers, ``t`` (M,) time stamps written.
    Objects (N): ``obj_frame`` (N,) row into the frame arrays, ``cls`` (N,), ``score`` (N,),
    ``box`` (N, 4), ``keypoints`` (N, 17, 3) or None when not kept, ``ankles`` (N, 2, 3),
    ``user`` (N,) true road user (-1 for a false positive).
    """

    frame: IntArray
    t: FloatArray
    obj_frame: IntArray
    cls: IntArray
    score: FloatArray
    box: FloatArray
    keypoints: FloatArray | None
    ankles: FloatArray
    user: IntArray


def _dense(pop: Population, k0: int, k1: int) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, BoolArray]:
    """States of users present in steps ``k0..k1`` (inclusive) as (steps, users) arrays."""
    sel = (pop.step >= k0) & (pop.step <= k1)
    users = np.unique(pop.user[sel])
    n_k, n_u = k1 - k0 + 1, users.size
    col = np.searchsorted(users, pop.user[sel])
    row = pop.step[sel] - k0
    xy = np.full((n_k, n_u, 2), np.nan)
    hd = np.zeros((n_k, n_u))
    sp = np.zeros((n_k, n_u))
    present = np.zeros((n_k, n_u), bool)
    xy[row, col] = pop.xy[sel]
    hd[row, col] = pop.heading[sel]
    sp[row, col] = pop.speed[sel]
    present[row, col] = True
    return users, xy, hd, sp, present


def _points_3d(
    pop: Population, users: IntArray, xy: FloatArray, hd: FloatArray, phase: FloatArray, head: FloatArray | None = None
) -> FloatArray:
    """(F, U, 19, 3) world points: 17 key points + head top + mid-soles for a person, or the 8
    corners of a vehicle (padded by repeating the last corner). ``head`` (F, U) radians turns the face
    points (COCO 0-4) about the head's vertical axis, relative to the body; None: no turn."""
    f, u = xy.shape[:2]
    out = np.empty((f, u, 19, 3))
    cls = pop.cls[users]
    dims = pop.dims[users]
    fwd = np.stack([np.cos(hd), np.sin(hd)], axis=-1)
    left = np.stack([-np.sin(hd), np.cos(hd)], axis=-1)
    person = cls == PERSON
    # Person: body-frame offsets; the gait swings ankles, knees and wrists in opposition.
    swing = SWING_M * np.sin(phase)[..., None] * _BODY[None, None, :, 3]
    fo = _BODY[None, None, :, 0] + swing
    lo = np.broadcast_to(_BODY[None, None, :, 1], fo.shape)
    if head is not None:
        c, s = np.cos(head)[..., None], np.sin(head)[..., None]
        fo, lo = fo.copy(), lo.copy()
        f5, l5 = fo[..., :5].copy(), lo[..., :5].copy()
        fo[..., :5], lo[..., :5] = f5 * c - l5 * s, f5 * s + l5 * c
    body_xy = xy[:, :, None, :] + fo[..., None] * fwd[:, :, None, :] + lo[..., None] * left[:, :, None, :]
    z = _BODY[None, None, :, 2] * dims[None, :, 2, None]
    z = np.broadcast_to(z, fo.shape).copy()
    z[:, :, 15:17] = ANKLE_HEIGHT_M
    out[:, :, :17, :2] = body_xy
    out[:, :, :17, 2] = z
    out[:, :, 17, :2] = xy
    out[:, :, 17, 2] = dims[None, :, 2]
    out[:, :, 18, :2] = body_xy[:, :, 15:17].mean(axis=2)
    out[:, :, 18, 2] = 0.0
    # Vehicle: cuboid corners.
    sx = np.array([1, 1, -1, -1, 1, 1, -1, -1]) * 0.5
    sy = np.array([1, -1, -1, 1, 1, -1, -1, 1]) * 0.5
    sz = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    corners_xy = (
        xy[:, :, None, :]
        + (sx[None, None, :, None] * dims[None, :, 0, None, None]) * fwd[:, :, None, :]
        + (sy[None, None, :, None] * dims[None, :, 1, None, None]) * left[:, :, None, :]
    )
    vz = sz[None, None, :] * dims[None, :, 2, None]
    veh = np.empty((f, u, 19, 3))
    veh[:, :, :8, :2] = corners_xy
    veh[:, :, :8, 2] = vz
    veh[:, :, 8:] = veh[:, :, 7:8]
    return np.where(person[None, :, None, None], out, veh)


def _boxes(px: FloatArray, person: BoolArray) -> FloatArray:
    """(..., 4) bounding boxes of projected points (..., 19, 2); persons get a 4 % margin."""
    lo = px.min(axis=-2)
    hi = px.max(axis=-2)
    box = np.concatenate([lo, hi], axis=-1)
    pad = 0.04 * (hi[..., 0] - lo[..., 0]) * person
    box[..., 0] -= pad
    box[..., 2] += pad
    return box


def _covered(samples: FloatArray, occ: FloatArray) -> BoolArray:
    """(F, U, S) bool: samples (F, U, S, 2) inside any occluder box (F, U, V, 4) of the same row."""
    x, y = samples[..., 0][..., None], samples[..., 1][..., None]
    o = occ[:, :, None, :, :]
    inside = (x >= o[..., 0]) & (x <= o[..., 2]) & (y >= o[..., 1]) & (y <= o[..., 3])
    out: BoolArray = np.asarray(inside.any(axis=-1), dtype=bool)
    return out


def render_camera(
    rig: CameraRig,
    pop: Population,
    obstacles: tuple[Obstacle, ...],
    model: DetectorModel,
    rng: np.random.Generator,
    *,
    duration_s: float,
    keep_keypoints: bool = True,
    chunk_frames: int = 150,
) -> Rendered:
    """Simulate camera ``rig``'s detector over the study (see the module docstring).

    The frames are rendered ``chunk_frames`` at a time (:func:`_render_chunk`); the false positives
    (:func:`_false_positives`) are drawn after all of them, then every object is sorted by frame.
    """
    n_frames = int(np.floor((duration_s - rig.start_s) * rig.fps - 1e-9))
    obstacle_boxes = _obstacle_boxes(rig, obstacles)
    latent: dict[int, float] = {}
    rows: dict[str, list[npt.NDArray[np.generic]]] = {k: [] for k in ("frame", "cls", "score", "box", "kp", "user")}
    for f0 in range(0, max(n_frames, 0), chunk_frames):
        frames = np.arange(f0, min(f0 + chunk_frames, n_frames))
        chunk = _render_chunk(rig, pop, obstacle_boxes, model, rng, frames, latent)
        for key, value in (chunk or {}).items():
            rows[key].append(value)
    fp = _false_positives(rig, model, rng, n_frames)
    for key, value in fp.items():
        rows[key].append(value)
    return _rendered(rig, rows, n_frames, keep_keypoints)


def _obstacle_boxes(rig: CameraRig, obstacles: tuple[Obstacle, ...]) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Per obstacle (O): its image box (O, 4) in pixels, the distance of its centre from the camera (O,) in
    metres, and whether the box is finite (O,)."""
    obst_px = [rig.project(o.corners()) for o in obstacles]
    obst_box = np.array([_boxes(p[None], np.zeros(1, bool))[0] for p, _ in obst_px]).reshape(-1, 4)
    obst_depth = np.array([np.linalg.norm(np.array([*o.centre, o.size[2] / 2]) - rig.centre) for o in obstacles])
    obst_ok = np.all(np.isfinite(obst_box), axis=1)
    return obst_box, obst_depth, obst_ok


def _render_chunk(
    rig: CameraRig,
    pop: Population,
    obstacle_boxes: tuple[FloatArray, FloatArray, BoolArray],
    model: DetectorModel,
    rng: np.random.Generator,
    frames: IntArray,
    latent: dict[int, float],
) -> dict[str, npt.NDArray[np.generic]] | None:
    """The detections of the camera ``frames`` (F,): per object (N), its ``frame`` (N,), ``cls`` (N,),
    ``score`` (N,), ``box`` (N, 4) px, ``kp`` (N, 17, 3) key points (px, px, score) and true ``user`` (N,);
    None when no road user is present, or none is detected. ``latent`` (user -> the miss process's last
    value) carries over from chunk to chunk."""
    t_true = rig.start_s + frames / rig.fps
    state = _states_at(pop, t_true)
    if state is None:
        return None
    users, xy, hd, sp, present = state
    phase = 2 * np.pi * (t_true[:, None] * sp / STRIDE_M) + users[None, :] * 1.7
    phase = np.where(sp > 0.05, phase, 0.0)
    xy = np.where(present[..., None], xy, 0.0)
    px, _ = rig.project(_points_3d(pop, users, xy, hd, phase))
    face = None
    if model.head_turns:  # only the face keypoints turn: boxes, occlusion and the random draws stay as they were
        head = head_offsets(pop.cls[users], users, t_true, xy, hd, sp, present)
        face = rig.project(_points_3d(pop, users, xy, hd, phase, head)[:, :, :5])[0]
    person = pop.cls[users] == PERSON
    full, ok, vis, height_px, min_h = _visible_boxes(rig, model, px, person, present)
    centre3 = np.concatenate([xy, (pop.dims[users, 2] / 2)[None, :, None].repeat(len(frames), 0)], -1)
    depth = np.linalg.norm(centre3 - rig.centre, axis=-1)
    f_occ, kp_occ, occ = _occlusion(full, ok, person, depth, px, obstacle_boxes)
    det = _detected(model, rng, users, latent, ok, f_occ, vis, height_px, min_h)
    fi, ui = np.nonzero(det)
    if fi.size == 0:
        return None
    seen = visible_part(full[fi, ui], occ[fi, ui]) if model.visible_boxes else full[fi, ui]
    points = px[fi, ui, :17] if face is None else np.concatenate([face[fi, ui], px[fi, ui, 5:17]], axis=1)
    box, keypoints = _noisy_detections(rig, model, rng, seen, points, kp_occ[fi, ui])
    cls = _confused_classes(model, rng, pop.cls[users[ui]].copy())
    score = rng.uniform(0.5, 0.95, fi.size) * (1 - 0.5 * f_occ[fi, ui])
    return {"frame": frames[fi], "cls": cls, "score": score, "box": box, "kp": keypoints, "user": users[ui]}


def _states_at(
    pop: Population, t_true: FloatArray
) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, BoolArray] | None:
    """The true states at the capture times ``t_true`` (F,) s, interpolated between simulation steps, of the
    U road users present around them: ``(users (U,), xy (F, U, 2) m, heading (F, U) rad, speed (F, U) m/s,
    present (F, U))``; None when there are none."""
    steps_f = t_true * pop.fps
    k0, k1 = int(np.floor(steps_f[0])), int(np.floor(steps_f[-1])) + 1
    users, xy_d, hd_d, sp_d, pr_d = _dense(pop, k0, k1)
    if users.size == 0:
        return None
    i0 = (np.floor(steps_f) - k0).astype(int)
    a = (steps_f - np.floor(steps_f))[:, None]
    present = pr_d[i0] & pr_d[i0 + 1]
    xy = xy_d[i0] * (1 - a[..., None]) + xy_d[i0 + 1] * a[..., None]
    dh = np.angle(np.exp(1j * (hd_d[i0 + 1] - hd_d[i0])))
    hd = hd_d[i0] + a * dh
    sp = sp_d[i0] * (1 - a) + sp_d[i0 + 1] * a
    return users, xy, hd, sp, present


def _visible_boxes(
    rig: CameraRig, model: DetectorModel, px: FloatArray, person: BoolArray, present: BoolArray
) -> tuple[FloatArray, BoolArray, FloatArray, FloatArray, FloatArray]:
    """The amodal boxes of the projected points ``px`` (F, U, 19, 2) and which objects can be detected.

    Returns ``(full (F, U, 4) px, zero where not ok; ok (F, U): present, in view, at least half inside the
    frame and tall enough; vis (F, U) share of the box inside the frame; height_px (F, U); min_h (1, U) the
    smallest height detected, px)``.
    """
    w, h = rig.image_size
    full = _boxes(px, person[None, :])
    ok = present & np.all(np.isfinite(full), axis=-1)
    full = np.where(ok[..., None], full, 0.0)
    clip = np.stack(
        [full[..., 0].clip(0, w), full[..., 1].clip(0, h), full[..., 2].clip(0, w), full[..., 3].clip(0, h)], -1
    )
    area = np.maximum((full[..., 2] - full[..., 0]) * (full[..., 3] - full[..., 1]), 1e-9)
    vis = np.maximum(clip[..., 2] - clip[..., 0], 0) * np.maximum(clip[..., 3] - clip[..., 1], 0) / area
    height_px = full[..., 3] - full[..., 1]
    min_h = np.where(person, model.min_height_px[0], model.min_height_px[1])[None, :]
    ok &= (vis >= 0.5) & (height_px >= min_h)
    return full, ok, vis, height_px, min_h


def _occlusion(
    full: FloatArray,
    ok: BoolArray,
    person: BoolArray,
    depth: FloatArray,
    px: FloatArray,
    obstacle_boxes: tuple[FloatArray, FloatArray, BoolArray],
) -> tuple[FloatArray, BoolArray, FloatArray]:
    """How much each object is hidden: ``(f_occ (F, U), the share of a 5 x 5 grid over its box covered;
    kp_occ (F, U, 17), which key points are covered; occ (F, U, V, 4) px its occluders' boxes, NaN rows
    where none)``.

    Occluders: nearer road users (their boxes shrunk: a person's box is mostly background) and obstacles;
    ``full`` (F, U, 4) px the boxes, ``ok`` (F, U) the objects that can be seen, ``depth`` (F, U) their
    distances from the camera (m), ``px`` (F, U, 19, 2) their projected points.
    """
    obst_box, obst_depth, obst_ok = obstacle_boxes
    shrink = np.where(person, 0.3, 0.08)[None, :, None]
    bw = (full[..., 2] - full[..., 0])[..., None]
    solid = full + np.concatenate([shrink * bw, 0 * bw, -shrink * bw, 0 * bw], -1)
    nearer = (depth[:, None, :] < depth[:, :, None]) & ok[:, None, :]
    occ = np.where(nearer[..., None], solid[:, None, :, :], np.nan)
    if obst_box.size:
        ob = np.where(
            (obst_depth[None, None, :] < depth[..., None])[..., None] & obst_ok[None, None, :, None],
            obst_box[None, None],
            np.nan,
        )
        occ = np.concatenate([occ, ob], axis=2)
    g = (np.arange(5) + 0.5) / 5
    gx, gy = np.meshgrid(g, g)
    samples = np.stack(
        [
            full[..., None, 0] + gx.ravel() * (full[..., None, 2] - full[..., None, 0]),
            full[..., None, 1] + gy.ravel() * (full[..., None, 3] - full[..., None, 1]),
        ],
        -1,
    )
    f_occ = _covered(samples, occ).mean(axis=-1)
    kp_occ = _covered(px[:, :, :17], occ)
    return f_occ, kp_occ, occ


#: Cells per side of the raster over a box of which :func:`visible_part` keeps the uncovered ones.
VISIBLE_GRID = 10


def visible_part(full: FloatArray, occ: FloatArray) -> FloatArray:
    """(N, 4) px the bounding box of the part of each box ``full`` (N, 4) px that its occluders ``occ``
    (N, V, 4) px (NaN rows: none) leave visible, to a cell of a :data:`VISIBLE_GRID`-square raster; the whole
    box where nothing is visible (the detector then hardly ever reports it, :func:`_detected`)."""
    if full.shape[0] == 0:
        return full.copy()
    g = (np.arange(VISIBLE_GRID) + 0.5) / VISIBLE_GRID
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    w, h = full[:, 2] - full[:, 0], full[:, 3] - full[:, 1]
    sx = full[:, 0, None] + gx[None, :] * w[:, None]
    sy = full[:, 1, None] + gy[None, :] * h[:, None]
    free = ~_covered(np.stack([sx, sy], -1)[None], occ[None])[0]
    half_w, half_h = 0.5 * w / VISIBLE_GRID, 0.5 * h / VISIBLE_GRID
    part = np.stack(
        [
            np.where(free, sx, np.inf).min(axis=1) - half_w,
            np.where(free, sy, np.inf).min(axis=1) - half_h,
            np.where(free, sx, -np.inf).max(axis=1) + half_w,
            np.where(free, sy, -np.inf).max(axis=1) + half_h,
        ],
        axis=1,
    )
    out: FloatArray = np.where(free.any(axis=1)[:, None], part, full)
    return out


def _detected(
    model: DetectorModel,
    rng: np.random.Generator,
    users: IntArray,
    latent: dict[int, float],
    ok: BoolArray,
    f_occ: FloatArray,
    vis: FloatArray,
    height_px: FloatArray,
    min_h: FloatArray,
) -> BoolArray:
    """(F, U) which objects the detector reports: a latent AR(1) Gaussian per user (``latent``, updated)
    makes misses come in runs; the detection probability falls with occlusion ``f_occ``, the share in the
    frame ``vis`` and a box height (``height_px``) near the smallest detected (``min_h``)."""
    p = model.p_detect * np.clip(1 - (f_occ / model.max_occlusion) ** 2, 0, 1) * np.clip((vis - 0.5) / 0.3, 0, 1)
    p *= np.clip(height_px / (2 * min_h), 0.5, 1.0)
    rho = model.miss_correlation
    z0 = np.array([latent.get(int(u), rng.normal()) for u in users])
    noise = rng.normal(size=(ok.shape[0], users.size)) * np.sqrt(1 - rho**2)
    z, _ = lfilter([1.0], [1.0, -rho], noise, axis=0, zi=(rho * z0)[None, :])
    latent.update({int(u): float(v) for u, v in zip(users, z[-1], strict=True)})
    det: BoolArray = ok & (ndtr(z) < p)
    return det


def _noisy_detections(
    rig: CameraRig, model: DetectorModel, rng: np.random.Generator, full: FloatArray, kp: FloatArray, hidden: BoolArray
) -> tuple[FloatArray, FloatArray]:
    """The N detected objects' boxes (N, 4) px and key points (N, 17, 3) (px, px, score), with noise
    proportional to the object's size; ``full`` (N, 4) px the true boxes, ``kp`` (N, 17, 2) px the true key
    points, ``hidden`` (N, 17) the occluded ones (more noise, low scores). Ankles sometimes score low."""
    w, h = rig.image_size
    n = full.shape[0]
    bh = full[:, 3] - full[:, 1]
    bwid = full[:, 2] - full[:, 0]
    sb = np.maximum(1.0, model.box_sigma_rel * np.stack([bwid, bh, bwid, bh], -1))
    box = full + rng.normal(size=(n, 4)) * sb
    box = np.stack([box[:, 0].clip(0, w), box[:, 1].clip(0, h), box[:, 2].clip(0, w), box[:, 3].clip(0, h)], -1)
    box[:, 2] = np.maximum(box[:, 2], box[:, 0])
    box[:, 3] = np.maximum(box[:, 3], box[:, 1])
    kp = kp.copy()
    sk = np.maximum(1.0, model.keypoint_sigma_rel * bh)[:, None, None]
    kp += rng.normal(size=kp.shape) * sk * np.where(hidden, 4.0, 1.0)[..., None]
    score_kp = np.where(hidden, rng.uniform(0.02, 0.25, hidden.shape), rng.uniform(0.6, 0.98, hidden.shape))
    inside = (kp[..., 0] >= 0) & (kp[..., 0] <= w) & (kp[..., 1] >= 0) & (kp[..., 1] <= h)
    score_kp = np.where(inside, score_kp, 0.0)
    drop = rng.random((n, 2)) < model.ankle_dropout
    score_kp[:, 15:17] = np.where(drop, rng.uniform(0.05, 0.29, drop.shape), score_kp[:, 15:17])
    return box, np.concatenate([kp, score_kp[..., None]], -1)


def _confused_classes(model: DetectorModel, rng: np.random.Generator, cls: IntArray) -> IntArray:
    """The reported classes (N,) of the true ``cls`` (N,) (changed in place): a vehicle is reported, with
    chance ``model.class_confusion``, as another class of its group."""
    confuse = (cls != PERSON) & (rng.random(cls.size) < model.class_confusion)
    for i in np.nonzero(confuse)[0]:
        same = np.nonzero((CLASS_GROUP[cls[i]] == CLASS_GROUP) & (np.arange(len(CLASS_GROUP)) != cls[i]))[0]
        if same.size:
            cls[i] = int(rng.choice(same))
    return cls


def _rendered(
    rig: CameraRig, rows: dict[str, list[npt.NDArray[np.generic]]], n_frames: int, keep_keypoints: bool
) -> Rendered:
    """The :class:`Rendered` of the objects' ``rows`` (per key, the chunks' arrays), sorted by frame
    (stable), for the camera's ``n_frames`` frames."""
    frame = np.concatenate(rows["frame"]).astype(np.int64) if rows["frame"] else np.zeros(0, np.int64)
    order = np.argsort(frame, kind="stable")
    cat = {k: np.concatenate(v)[order] if v else None for k, v in rows.items()}
    kp_all = cat["kp"] if cat["kp"] is not None else np.zeros((0, 17, 3))
    all_frames = np.arange(max(n_frames, 0))
    return Rendered(
        frame=all_frames,
        t=rig.start_s + all_frames / rig.fps + rig.clock_error_s,
        obj_frame=frame[order],
        cls=(cat["cls"] if cat["cls"] is not None else np.zeros(0)).astype(np.int64),
        score=cat["score"] if cat["score"] is not None else np.zeros(0),
        box=cat["box"] if cat["box"] is not None else np.zeros((0, 4)),
        keypoints=kp_all if keep_keypoints else None,
        ankles=kp_all[:, 15:17].copy(),
        user=(cat["user"] if cat["user"] is not None else np.zeros(0)).astype(np.int64),
    )


def _false_positives(
    rig: CameraRig, model: DetectorModel, rng: np.random.Generator, n_frames: int
) -> dict[str, npt.NDArray[np.generic]]:
    """Ghost detections shaped like a standing person or a parked car on the visible ground."""
    n_events = rng.poisson(model.fp_rate * max(n_frames, 0) / model.fp_mean_frames)
    w, h = rig.image_size
    frames: list[int] = []
    cls: list[int] = []
    boxes: list[FloatArray] = []
    kps: list[FloatArray] = []
    # Candidate ground points in view (sampled once).
    cand = rng.uniform(-30, 30, (4000, 2))
    cand = cand[rig.visible_ground(cand, margin_px=30.0)]
    if cand.size == 0 or n_events == 0:
        empty: dict[str, npt.NDArray[np.generic]] = {
            "frame": np.zeros(0, np.int64),
            "cls": np.zeros(0, np.int64),
            "score": np.zeros(0),
            "box": np.zeros((0, 4)),
            "kp": np.zeros((0, 17, 3)),
            "user": np.zeros(0, np.int64),
        }
        return empty
    for _ in range(n_events):
        start = int(rng.integers(n_frames))
        length = 1 + int(rng.geometric(1 / model.fp_mean_frames)) - 1
        g = cand[rng.integers(len(cand))]
        is_person = rng.random() < 0.6
        c = PERSON if is_person else CLASS_INDEX["car"]
        dims = np.array([*DIMENSIONS[c], HEIGHTS[c]])
        pop = Population(
            15.0,
            np.array([c]),
            dims[None],
            np.zeros(1, np.int64),
            np.zeros(1, np.int64),
            g[None],
            np.zeros(1),
            np.zeros(1),
        )
        pts = _points_3d(
            pop, np.zeros(1, np.int64), g[None, None], np.full((1, 1), rng.uniform(-np.pi, np.pi)), np.zeros((1, 1))
        )
        px, _ = rig.project(pts)
        box = _boxes(px, np.array([[is_person]]))[0, 0]
        if not np.all(np.isfinite(box)):
            continue
        for f in range(start, min(start + length, n_frames)):
            b = box + rng.normal(0, 2.0, 4)
            b = np.array([b[0].clip(0, w), b[1].clip(0, h), max(b[2].clip(0, w), b[0]), max(b[3].clip(0, h), b[1])])
            k = np.concatenate([px[0, 0, :17] + rng.normal(0, 2.0, (17, 2)), rng.uniform(0.3, 0.9, (17, 1))], -1)
            frames.append(f)
            cls.append(c)
            boxes.append(b)
            kps.append(k)
    n = len(frames)
    return {
        "frame": np.array(frames, np.int64),
        "cls": np.array(cls, np.int64),
        "score": rng.uniform(0.3, 0.7, n),
        "box": np.array(boxes).reshape(n, 4),
        "kp": np.array(kps).reshape(n, 17, 3),
        "user": np.full(n, -1, np.int64),
    }
