"""Detections' ground points -> plan metres, with a 2x2 covariance per point.

For each object of a :class:`~.detections.DetectionTable`:

* person: the raw-pixel ground point (ankle midpoint, or box bottom-centre) is undistorted and
  mapped to the plan by the camera's :class:`~.mapping.GroundMapping`. Ankles are ~9 cm above the
  ground (``core.classes.ANKLE_HEIGHT_M``), so the point is slid along the camera ray down to the ground
  (a 9 cm height at 10 m camera height and 30 m range is 27 cm on the ground).
* vehicle (every other class): the box centre is, to first order, the image of the vehicle's
  3D centre, which is at half the class height. The ray through it is cut at that height. This
  needs no heading and no visible ground contact, and it is what the seed's key points give
  after averaging (the footprint centre); :mod:`.footprint` then builds the oriented rectangle.

Covariance: pixel noise ``sigma_px`` (a floor plus a share of the box height: a detector's box
edges and key points wander in proportion to the object's size) is pushed through the mapping's
Jacobian, ``J diag(s^2) J^T``: a point far from the camera, where one pixel covers more ground,
gets a larger, elongated ellipse. Vehicles add the uncertainty of their true mid-height (along
the ray) and a model floor (a box centre is not exactly the image of the 3D centre).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..classes import ANKLE_HEIGHT_M, DIMENSIONS, HEIGHTS, PERSON, per_class
from .detections import BoolArray, DetectionTable, FloatArray, IntArray
from .mapping import CalibrationError, GroundMapping, in_roi, plan_jacobian


@dataclass(frozen=True)
class ProjectionConfig:
    """Settings of :func:`project_detections`.

    Attributes:
        pixel_sigma_px: noise floor of a key point or box edge, pixels (1-sigma).
        pixel_sigma_rel: extra noise as a share of the box height (1-sigma, dimensionless).
        box_bottom_factor: a box bottom-centre is this many times noisier than an ankle midpoint
            (1.8: on the scene harness box-based points scatter 0.16-0.24 m along the line of sight
            against 0.09-0.16 m for ankles, once their offset is removed).
        ankle_height_m: height of the ankle key points above the ground.
        vehicle_height_sigma_rel: relative 1-sigma spread of a vehicle's height around its class
            average (0.08 = 8 %).
        model_sigma_m: per-class 1-sigma floor in metres added to every point (model error).
        border_margin_px: a box within this many pixels of the image edge is truncated; its
            box-based ground point (or centre) is then not trusted.
        occluded_edges: the vehicle refit counts each box edge by the share of it that no nearer
            road user covers (:mod:`.occlusion`), as a detector that draws the visible part needs.
            Off by default: measured on the demo and harness seeds 21 and 7 it did not help
            (docs/measures.md, "Session 12").
        box_foot_offset_m: a person's box bottom is the foot nearest the camera, not the point
            between the feet: box-based ground points are moved this far away from the camera
            along the line of sight (0.2 m: measured on the scene harness, where it removes a
            -0.20 to -0.22 m radial bias in all three cameras; measure it for a real detector).
        min_score: objects with a lower detection score are dropped.
        debias_iterations: rounds of the vehicle bias correction (0 = off; needs a mapping
            with ``project_world``, see :func:`debias_vehicles`).
    """

    pixel_sigma_px: float = 1.0
    pixel_sigma_rel: float = 0.015
    box_bottom_factor: float = 1.8
    ankle_height_m: float = ANKLE_HEIGHT_M
    vehicle_height_sigma_rel: float = 0.08
    model_sigma_m: dict[str, float] = field(
        default_factory=lambda: {
            "person": 0.05,
            "bicycle": 0.15,
            "motorcycle": 0.15,
            "car": 0.2,
            "bus": 0.35,
            "truck": 0.35,
        }
    )
    border_margin_px: float = 2.0
    occluded_edges: bool = False
    box_foot_offset_m: float = 0.2
    min_score: float = 0.0
    debias_iterations: int = 1


@dataclass(frozen=True, eq=False)
class PlanDetections:
    """Plan positions of the objects of a :class:`DetectionTable`, row for row.

    Attributes:
        xy: (N, 2) float64 plan metres (x east, y north): a pedestrian's ground point between the
            feet, a vehicle's footprint centre. NaN where ``valid`` is False.
        cov: (N, 2, 2) float64 covariance of ``xy``, square metres.
        valid: (N,) bool; False for points above the horizon, outside the ROI, with a truncated
            box and no usable ankles, or below ``min_score``.
    """

    xy: FloatArray
    cov: FloatArray
    valid: BoolArray

    def __len__(self) -> int:
        return int(self.valid.shape[0])


def check_calibrated(table: DetectionTable, mappings: Mapping[str, GroundMapping]) -> None:
    """Raise :class:`CalibrationError` for the first camera in ``table`` that has no mapping.

    The message names the camera, its detections source and the first line of it.
    """
    for ci, name in enumerate(table.cameras):
        if name not in mappings:
            line = table.first_line(ci)
            where = f"{table.sources[ci]}, line {line}" if line else table.sources[ci]
            raise CalibrationError(
                name, f"has detections ({where}) but no calibration; calibrate it or leave its detections out"
            )


def _truncated(box: FloatArray, size: tuple[int, int], margin: float) -> BoolArray:
    w, h = size
    out: BoolArray = (
        (box[:, 0] <= margin) | (box[:, 1] <= margin) | (box[:, 2] >= w - margin) | (box[:, 3] >= h - margin)
    )
    return out


def _slide_to_height(xy: FloatArray, position: FloatArray | None, height: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Move ground intersections ``xy`` (N, 2) to where the camera ray is at ``height`` (N,).

    Returns the moved points and the shrink factor ``1 - height / camera_height`` (N,), which also
    scales the pixel-noise covariance. Without a camera position nothing moves.
    """
    if position is None:
        return xy, np.ones(xy.shape[0])
    factor = 1.0 - height / position[2]
    return position[None, :2] + (xy - position[None, :2]) * factor[:, None], factor


def box_foot_points(mapping: GroundMapping, box: FloatArray, mid_height_m: float = 0.85) -> FloatArray:
    """Where a standing person's feet are on their box (N, 4), raw pixels (N, 2).

    A person stands along the image of the vertical through them, which is only image-down for a
    level pinhole camera: a steep fisheye sees people radiating from the nadir, feet inward. The
    local vertical is found by projecting a point at mid-height above the box centre's ground
    point and one 0.4 m below it; the feet are where that direction leaves the box. Without a
    camera pose, the box bottom-centre.
    """
    bottom = np.column_stack([(box[:, 0] + box[:, 2]) / 2, box[:, 3]])
    project = getattr(mapping, "project_world", None)
    if project is None or getattr(mapping, "pose", None) is None or box.shape[0] == 0:
        return bottom
    centre = np.column_stack([(box[:, 0] + box[:, 2]) / 2, (box[:, 1] + box[:, 3]) / 2])
    xy, _ = _slide_to_height(mapping.to_plan(centre), mapping.camera_position, np.full(box.shape[0], mid_height_m))
    top = project(np.column_stack([xy, np.full(box.shape[0], mid_height_m)]))
    low = project(np.column_stack([xy, np.full(box.shape[0], mid_height_m - 0.4)]))
    d = low - top
    norm = np.hypot(d[:, 0], d[:, 1])
    ok = np.isfinite(norm) & (norm > 1e-6)
    d = np.where(ok[:, None], d / np.where(ok, norm, 1.0)[:, None], [0.0, 1.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = np.where(d[:, 0] > 0, (box[:, 2] - centre[:, 0]) / d[:, 0], (box[:, 0] - centre[:, 0]) / d[:, 0])
        sy = np.where(d[:, 1] > 0, (box[:, 3] - centre[:, 1]) / d[:, 1], (box[:, 1] - centre[:, 1]) / d[:, 1])
    s = np.fmin(np.where(np.abs(d[:, 0]) > 1e-9, sx, np.inf), np.where(np.abs(d[:, 1]) > 1e-9, sy, np.inf))
    foot = centre + s[:, None] * d
    return np.where(np.all(np.isfinite(foot), axis=1)[:, None], foot, bottom)


def _centre_ray(mapping: GroundMapping, box: FloatArray, height: FloatArray) -> FloatArray:
    """Plan point where the ray through each box centre (N, 4) is at ``height`` (N,) metres."""
    centre_px = np.column_stack([(box[:, 0] + box[:, 2]) / 2, (box[:, 1] + box[:, 3]) / 2])
    xy, _ = _slide_to_height(mapping.to_plan(centre_px), mapping.camera_position, height)
    return xy


def debias_vehicles(
    mapping: GroundMapping,
    project: Callable[[FloatArray], FloatArray],
    xy: FloatArray,
    cls: IntArray,
    iterations: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """Remove the perspective bias of box-centre vehicle positions, without knowing the heading.

    The box centre of a vehicle is not the image of its centre: the near end looks bigger, so the
    first estimate lands closer to the camera. A class-sized box is placed at the estimate, once
    along and once across the line of sight (the two extreme headings), projected, and put
    through the same estimator; the mean of the two apparent shifts is subtracted, and half
    their difference goes into the covariance (the heading is unknown here; the track's heading
    is used later, in :func:`~.footprint.refine_centres`).

    Args:
        mapping: the camera's mapping. project: its ``project_world`` (M, 3) -> (M, 2) pixels.
        xy: (N, 2) first estimates, plan metres. cls: (N,) class indices.
        iterations: fixed-point rounds.

    Returns:
        ``(xy (N, 2), extra covariance (N, 2, 2))``.
    """
    from .footprint import _predicted_boxes

    pos = mapping.camera_position
    dims = np.column_stack([DIMENSIONS[cls], HEIGHTS[cls]])
    height = HEIGHTS[cls] / 2.0
    out = xy.copy()
    spread = np.zeros_like(xy)
    for _ in range(iterations):
        sight = out - (pos[None, :2] if pos is not None else 0.0)
        phi = np.arctan2(sight[:, 1], sight[:, 0])
        shifts = []
        for theta in (phi, phi + np.pi / 2):
            apparent = _centre_ray(mapping, _predicted_boxes(project, out, theta, dims), height)
            shifts.append(apparent - out)
        shift = 0.5 * (shifts[0] + shifts[1])
        ok = np.all(np.isfinite(shift), axis=1) & (np.hypot(shift[:, 0], shift[:, 1]) < 5.0)
        out = np.where(ok[:, None], xy - np.where(ok[:, None], shift, 0.0), out)
        spread = np.where(ok[:, None], 0.5 * (shifts[0] - shifts[1]), 0.0)
    return out, spread[:, :, None] * spread[:, None, :]


def project_camera(
    mapping: GroundMapping,
    cls: FloatArray,
    box: FloatArray,
    ground_px: FloatArray,
    from_ankles: BoolArray,
    config: ProjectionConfig,
) -> PlanDetections:
    """Project the objects of one camera (arrays as in :class:`DetectionTable`, N rows)."""
    n = cls.shape[0]
    person = cls == PERSON
    box_h = box[:, 3] - box[:, 1]
    centre_px = np.column_stack([(box[:, 0] + box[:, 2]) / 2, (box[:, 1] + box[:, 3]) / 2])
    px = np.where(person[:, None], ground_px, centre_px)
    boxed = np.nonzero(person & ~from_ankles)[0]
    if boxed.size:
        px[boxed] = box_foot_points(mapping, box[boxed])
    sigma = np.hypot(config.pixel_sigma_px, config.pixel_sigma_rel * box_h)
    # The ankle midpoint and a vehicle's box centre average two measurements; a person's box
    # edge is a poorer ground point than the ankles (shoes, shadows, a box drawn loosely).
    sigma = np.where(person & ~from_ankles, sigma * config.box_bottom_factor, sigma / np.sqrt(2.0))

    both = getattr(mapping, "to_plan_with_jacobian", None)
    if both is not None:
        ground, jac = both(px)
    else:
        ground = mapping.to_plan(px)
        jac = plan_jacobian(mapping, px, at=ground)
    height = np.where(person, config.ankle_height_m, HEIGHTS[cls.astype(np.int64)] / 2.0)
    xy, factor = _slide_to_height(ground, mapping.camera_position, height)
    jac = jac * factor[:, None, None]
    if boxed.size and mapping.camera_position is not None and config.box_foot_offset_m:
        # Along the line of sight, away from the camera (a walking person's nearer foot is the
        # lowest point of the box; biased tracks of side-by-side walkers end up swapping).
        sight = xy[boxed] - mapping.camera_position[None, :2]
        norm = np.hypot(sight[:, 0], sight[:, 1])
        xy[boxed] += config.box_foot_offset_m * sight / np.where(norm > 1e-9, norm, 1.0)[:, None]
    cov = (jac * (sigma**2)[:, None, None]) @ np.swapaxes(jac, 1, 2)

    if mapping.camera_position is not None:
        # The true mid-height of a vehicle varies; an error dz moves the point along the ray's
        # ground direction by dz * range / camera height.
        pos = mapping.camera_position
        ray = (ground - pos[None, :2]) / pos[2]
        dz = np.where(person, 0.0, config.vehicle_height_sigma_rel * height)
        cov = cov + (dz**2)[:, None, None] * ray[:, :, None] * ray[:, None, :]
    project = getattr(mapping, "project_world", None)
    if config.debias_iterations > 0 and project is not None and getattr(mapping, "pose", None) is not None:
        veh = np.nonzero(~person & np.all(np.isfinite(xy), axis=1))[0]
        if veh.size:
            xy[veh], extra = debias_vehicles(
                mapping, project, xy[veh], cls[veh].astype(np.int64), config.debias_iterations
            )
            cov[veh] += extra
    floor = per_class(config.model_sigma_m, default=0.1)[cls.astype(np.int64)]
    cov[:, 0, 0] += floor**2
    cov[:, 1, 1] += floor**2

    valid = np.all(np.isfinite(xy), axis=1) & np.all(np.isfinite(cov), axis=(1, 2))
    valid &= in_roi(mapping, px)
    trunc = _truncated(box, mapping.image_size, config.border_margin_px)
    valid &= ~(trunc & ~(person & from_ankles))
    xy[~valid] = np.nan
    cov[~valid] = np.nan
    return PlanDetections(xy=xy.reshape(n, 2), cov=cov.reshape(n, 2, 2), valid=valid)


def project_detections(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    config: ProjectionConfig | None = None,
) -> PlanDetections:
    """Plan positions and covariances of every object of ``table``.

    Args:
        table: detections of any number of cameras.
        mappings: one :class:`GroundMapping` per camera name.
        config: settings (defaults: :class:`ProjectionConfig`).

    Returns:
        :class:`PlanDetections` aligned row for row with ``table``.

    Raises:
        CalibrationError: if a camera of ``table`` has no mapping (naming camera, source and line).
    """
    cfg = config or ProjectionConfig()
    check_calibrated(table, mappings)
    n = len(table)
    xy = np.full((n, 2), np.nan)
    cov = np.full((n, 2, 2), np.nan)
    valid = np.zeros(n, dtype=bool)
    for ci, name in enumerate(table.cameras):
        rows = np.nonzero(table.camera == ci)[0]
        if rows.size == 0:
            continue
        out = project_camera(
            mappings[name],
            table.cls[rows].astype(np.float64),
            table.box[rows],
            table.ground_px[rows],
            table.from_ankles[rows],
            cfg,
        )
        xy[rows], cov[rows], valid[rows] = out.xy, out.cov, out.valid
    valid &= table.score >= cfg.min_score
    return PlanDetections(xy=xy, cov=cov, valid=valid)


def camera_origins(table: DetectionTable, mappings: Mapping[str, GroundMapping]) -> FloatArray:
    """(N, 3) centre ``x, y, height`` (plan metres) of the camera that saw each row of ``table``;
    NaN rows for cameras whose mapping does not know its position."""
    out = np.full((len(table), 3), np.nan)
    for ci, name in enumerate(table.cameras):
        mapping = mappings.get(name)
        pos = mapping.camera_position if mapping is not None else None
        if pos is not None:
            out[table.camera == ci] = np.asarray(pos, np.float64)[:3]
    return out


def at_class_height(
    xy: FloatArray, cov: FloatArray, origin: FloatArray, det_cls: IntArray, new_cls: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Vehicle positions as if the detector had said ``new_cls`` instead of ``det_cls``.

    A vehicle's first-pass position is where the ray through its box centre is at half the
    class height (:func:`project_camera`); a car called "truck" (1.7 m instead of 0.75 m) lands
    ``dz * range / camera height`` nearer the camera, 2-3 m at 30 m range. Here each point
    slides along its camera ray to half the height of ``new_cls`` (the track's class): the
    ground direction scales by ``(H - h_new) / (H - h_det)`` about the camera's foot, and so does
    the covariance (squared). Pedestrian rows, rows already of ``new_cls`` and rows without a
    camera position are returned unchanged.

    Args:
        xy: (N, 2) plan metres. cov: (N, 2, 2) m^2. origin: (N, 3) camera centre per row
            (:func:`camera_origins`). det_cls, new_cls: (N,) class indices.

    Returns:
        New ``(xy (N, 2), cov (N, 2, 2))`` arrays.
    """
    det_cls = det_cls.astype(np.int64)
    new_cls = new_cls.astype(np.int64)
    h_det = HEIGHTS[det_cls] / 2.0
    h_new = HEIGHTS[new_cls] / 2.0
    H = origin[:, 2]
    move = (det_cls != PERSON) & (new_cls != PERSON) & (det_cls != new_cls) & np.isfinite(H)
    xy_out = xy.copy()
    cov_out = cov.copy()
    if move.any():
        s = (H[move] - h_new[move]) / (H[move] - h_det[move])
        foot = origin[move, :2]
        xy_out[move] = foot + (xy[move] - foot) * s[:, None]
        cov_out[move] = cov[move] * (s * s)[:, None, None]
    return xy_out, cov_out
