"""Vehicle-specific steps of the pipeline: headings, the box refit with the track's state.

* :func:`track_headings`: a heading for every smoothed row of every vehicle track
  (:func:`.heading.smooth_headings`), and for tracks that never moved, the axis of the
  class-sized box that best explains their image boxes (:func:`box_axes`).
* :func:`refit_boxes`: each camera's vehicle box refitted with the track's heading and class
  (:func:`..fusion.footprint.refine_centres`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping

import numpy as np

from ..classes import CLASS_INDEX, DIMENSIONS, HEIGHTS, PERSON
from ..fusion.detections import BoolArray, DetectionTable
from ..fusion.footprint import box_costs, heading_costs, refine_centres
from ..fusion.mapping import GroundMapping
from ..fusion.occlusion import edge_cover
from .heading import HeadingConfig, axis_to_motion, smooth_headings
from .kalman import FloatArray
from .smooth import IntArray, Smoothed

#: Candidate footprint axes of :func:`box_axes`, radians in [0, pi).
AXIS_CANDIDATES = np.radians(np.arange(0.0, 180.0, 7.5))


def _projector(mapping: GroundMapping) -> Callable[[FloatArray], FloatArray] | None:
    """The camera's world-to-pixel projection, or None without a pose."""
    project = getattr(mapping, "project_world", None)
    if project is None or getattr(mapping, "pose", None) is None:
        return None
    out: Callable[[FloatArray], FloatArray] = project
    return out


def _camera_rows(
    table: DetectionTable, mappings: Mapping[str, GroundMapping], rows: IntArray, use: BoolArray
) -> Iterator[tuple[GroundMapping, Callable[[FloatArray], FloatArray], IntArray]]:
    """Per camera whose pose is known: its mapping, its world-to-pixel projection and the positions (into
    ``rows`` (M,)) of the rows marked in ``use`` (M,) that it saw; cameras with none are skipped."""
    for ci, name in enumerate(table.cameras):
        mapping = mappings.get(name)
        project = _projector(mapping) if mapping is not None else None
        if project is None or mapping is None:
            continue
        sel = np.nonzero(use & (table.camera[rows] == ci))[0]
        if sel.size:
            yield mapping, project, sel


def evenly_spaced(sel: IntArray, track: IntArray, at_most: int) -> IntArray:
    """Positions ``sel`` thinned to at most ``at_most`` per track, spread over all of its positions (every
    ``ceil(n / at_most)``-th of its n, in row order), ordered by track (stable); ``track`` (M,) the track of
    every position."""
    sel = sel[np.argsort(track[sel], kind="stable")]
    tr = track[sel]
    first = np.r_[0, np.nonzero(np.diff(tr))[0] + 1] if tr.size else np.zeros(0, np.int64)
    count = np.diff(np.r_[first, tr.size])
    rank = np.arange(tr.size) - np.repeat(first, count)
    stride = np.repeat(np.maximum(-(-count // at_most), 1), count)
    out: IntArray = sel[rank % stride == 0]
    return out


def box_axes(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    rows: IntArray,
    track: IntArray,
    track_class: IntArray,
    centre: FloatArray,
    need: IntArray,
    *,
    per_camera: int = 24,
    border_margin_px: float = 2.0,
) -> FloatArray:
    """Footprint axis of each track in ``need``, from the shapes of its image boxes.

    For each candidate axis (:data:`AXIS_CANDIDATES`) every sampled detection of the track is
    refitted with a class-sized box at that axis (:func:`..fusion.footprint.heading_costs`); the
    axis with the least total cost over all cameras wins. Cameras that see the vehicle from
    different sides make the choice unambiguous; one camera alone tells along-the-view from
    across-the-view.

    Args:
        table: the detections. mappings: per camera name (cameras without a pose are skipped).
        rows: (M,) detection rows of the tracks' measurements; track: (M,) their track.
        track_class: (T,) class of each track. centre: (M, 2) smoothed position at each row, m.
        need: track indices to fit.
        per_camera: at most this many detections per track and camera (evenly spaced).

    Returns:
        (T,) axis in radians [0, pi), NaN for tracks not in ``need`` or without a usable box.
    """
    n_tracks = int(track_class.shape[0])
    out = np.full(n_tracks, np.nan)
    if need.size == 0:
        return out
    wanted = np.zeros(n_tracks, bool)
    wanted[need] = True
    total = np.zeros((n_tracks, AXIS_CANDIDATES.size))
    seen = np.zeros(n_tracks, bool)
    for mapping, project, sel_all in _camera_rows(table, mappings, rows, wanted[track]):
        sel = evenly_spaced(sel_all, track, per_camera)
        cls = track_class[track[sel]]
        dims = np.column_stack([DIMENSIONS[cls], HEIGHTS[cls]])
        cost = heading_costs(
            project,
            table.box[rows[sel]],
            centre[sel],
            dims,
            mapping.image_size,
            AXIS_CANDIDATES,
            border_margin_px=border_margin_px,
        )
        np.add.at(total, track[sel], cost)
        seen[track[sel]] = True
    fit = seen & wanted
    out[fit] = AXIS_CANDIDATES[np.argmin(total[fit], axis=1)]
    return out


def piece_headings(
    sm: Smoothed, piece_class: IntArray, config: HeadingConfig, pieces: IntArray | None = None
) -> FloatArray:
    """(len(sm.t),) radians: each vehicle piece's heading from its own smoothed motion
    (:func:`.heading.smooth_headings`, held within its class's turn), NaN for pedestrians and for rows not of
    ``pieces`` (default: every piece). Each piece is solved alone, so a subset gives the same headings."""
    heading = np.full(sm.t.shape[0], np.nan)
    take = piece_class[sm.track] != PERSON
    if pieces is not None:
        take &= np.isin(sm.track, pieces)
    r = np.nonzero(take)[0]
    if r.size:
        heading[r] = smooth_headings(sm.track[r], sm.t[r], sm.x[r, 2:4], None, config, piece_class[sm.track[r]])
    return heading


def track_headings(
    sm: Smoothed,
    piece_class: IntArray,
    link_id: IntArray,
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    rows: IntArray,
    track: IntArray,
    track_class: IntArray,
    config: HeadingConfig | None = None,
    border_margin_px: float = 2.0,
    own: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Headings of the smoothed rows, and box axes of the (linked) tracks that never moved.

    Args:
        sm: first-pass smoothing of the track pieces (before gap bridging).
        piece_class: (P,) class of each piece. link_id: (P,) linked track of each piece.
        table, mappings: the detections and the cameras.
        rows: (M,) measurement rows; track: (M,) their linked track; track_class: (T,) its class.
        own: the pieces' own headings (:func:`piece_headings` of ``sm``), when already made; else made here.

    Returns:
        ``(heading (len(sm.t),) radians or NaN for pedestrians and unresolved vehicles,
        prior (T,) radians: the oriented box axis of each linked vehicle track that never moved,
        else NaN)``.
    """
    cfg = config or HeadingConfig()
    n_tracks = int(track_class.shape[0])
    vehicle_row = piece_class[sm.track] != PERSON
    heading = np.full(sm.t.shape[0], np.nan)
    prior = np.full(n_tracks, np.nan)
    if not vehicle_row.any():
        return heading, prior
    vr = np.nonzero(vehicle_row)[0]
    heading[vr] = (piece_headings(sm, piece_class, cfg) if own is None else own)[vr]
    own = heading[vr]
    # Linked tracks none of whose pieces moved: their heading comes from their boxes.
    moved = np.zeros(n_tracks, bool)
    moved[link_id[sm.track[vr][np.isfinite(own)]]] = True
    need = np.nonzero((track_class != PERSON) & ~moved)[0]
    if need.size:
        state = sm.x[sm.order]
        axes = box_axes(
            table, mappings, rows, track, track_class, state[:, :2], need, border_margin_px=border_margin_px
        )
        # Oriented along the track's mean velocity (it matters little: it hardly moves).
        mean_v = np.zeros((n_tracks, 2))
        cnt = np.bincount(track, minlength=n_tracks).astype(float)
        for c in (0, 1):
            mean_v[:, c] = np.bincount(track, state[:, 2 + c], n_tracks) / np.maximum(cnt, 1.0)
        prior = np.where(np.isfinite(axes), axis_to_motion(np.nan_to_num(axes), mean_v), np.nan)
        fill = vehicle_row & ~np.isfinite(heading)
        heading[fill] = prior[link_id[sm.track[fill]]]
    return heading, prior


def hidden_edges(table: DetectionTable) -> FloatArray:
    """(N, 4) share of each detection's box edges that nearer boxes of its camera frame cover
    (:func:`..fusion.occlusion.edge_cover`, per camera), for every row of ``table``."""
    out = np.zeros((len(table), 4))
    for ci in range(len(table.cameras)):
        at = np.nonzero(table.camera == ci)[0]
        out[at] = edge_cover(table.box[at], table.frame[at])
    return out


def refit_boxes(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    rows: IntArray,
    track: IntArray,
    track_class: IntArray,
    sm: Smoothed,
    heading_rows: FloatArray,
    z: FloatArray,
    R: FloatArray,
    border_margin_px: float,
    occluded_edges: bool = True,
) -> None:
    """In place on ``z`` (N, 2) and ``R`` (N, 2, 2): vehicle detections refitted with the track's
    state (``sm``, first pass), heading (``heading_rows``: radians per smoothed row) and class.

    ``rows`` (M,) are measurement rows, ``track`` (M,) their track, ``track_class`` (T,). With
    ``occluded_edges`` each box edge counts by the share of it no nearer box covers (:func:`hidden_edges`).
    """
    state = sm.x[sm.order]
    held = heading_rows[sm.order]
    cls = track_class[track]
    use = (cls != PERSON) & np.isfinite(held)
    hidden = hidden_edges(table) if occluded_edges else None
    for mapping, project, sel in _camera_rows(table, mappings, rows, use):
        c_cls = cls[sel]
        dims = np.column_stack([DIMENSIONS[c_cls], HEIGHTS[c_cls]])
        centre, cov, ok = refine_centres(
            project,
            table.box[rows[sel]],
            state[sel, :2],
            held[sel],
            dims,
            mapping.image_size,
            border_margin_px=border_margin_px,
            edge_hidden=hidden[rows[sel]] if hidden is not None else None,
        )
        z[rows[sel[ok]]] = centre[ok]
        R[rows[sel[ok]]] = cov[ok]


#: The motor-vehicle classes a track's boxes choose between: the detector confuses them (a pickup or a van
#: is often a "truck"), and what they differ in is size.
SIZE_CLASSES: tuple[int, ...] = tuple(CLASS_INDEX[name] for name in ("car", "truck", "bus"))
#: The cuboids the boxes are compared with: a car's and a large vehicle's (a truck's; a bus is larger still,
#: so its boxes too are explained better by the truck's cuboid than by the car's).
SIZE_PROBES: tuple[int, ...] = tuple(CLASS_INDEX[name] for name in ("car", "truck"))
#: At most this many boxes of a track are refitted (:func:`evenly_spaced`): the sum settles long before
#: (car and truck cuboids differ by 4.6 m in length; on the demo 12 decide as every box does), and refitting
#: every box of three cuboids cost a third of the tracking (docs/benchmarks.md).
MAX_SIZE_BOXES = 12


def box_size_costs(
    table: DetectionTable,
    mappings: Mapping[str, GroundMapping],
    rows: IntArray,
    track: IntArray,
    track_class: IntArray,
    sm: Smoothed,
    heading_rows: FloatArray,
    border_margin_px: float,
) -> tuple[FloatArray, FloatArray]:
    """How well a car's and a large vehicle's cuboid (:data:`SIZE_PROBES`) explain each motor-vehicle track's boxes.

    Up to :data:`MAX_SIZE_BOXES` boxes (evenly spread) of each track of :data:`SIZE_CLASSES` whose rows have a
    heading are refitted with each cuboid at the track's state and heading (:func:`..fusion.footprint.box_costs`).

    Args:
        rows: (M,) measurement rows; track: (M,) their track; track_class: (T,).
        sm: first-pass smoothing (its rows in ``sm.order`` follow ``rows``); heading_rows: radians per
            smoothed row.

    Returns:
        ``(cost (T, K) summed box cost, best (T, K) how many boxes each probe explains best)``, K =
        ``len(SIZE_PROBES)``; zero rows for other tracks and for tracks with no usable box.
    """
    n_tracks, k = int(track_class.shape[0]), len(SIZE_PROBES)
    cost, best = np.zeros((n_tracks, k)), np.zeros((n_tracks, k))
    state = sm.x[sm.order]
    held = heading_rows[sm.order]
    fit = np.isin(track_class[track], SIZE_CLASSES) & np.isin(table.cls[rows], SIZE_CLASSES) & np.isfinite(held)
    use = np.zeros(rows.shape[0], bool)
    use[evenly_spaced(np.flatnonzero(fit), track, MAX_SIZE_BOXES)] = True
    for mapping, project, sel in _camera_rows(table, mappings, rows, use):
        per_class = np.column_stack(
            [
                box_costs(
                    project,
                    table.box[rows[sel]],
                    state[sel, :2],
                    held[sel],
                    np.tile(np.append(DIMENSIONS[c], HEIGHTS[c]), (sel.size, 1)),
                    mapping.image_size,
                    border_margin_px=border_margin_px,
                )
                for c in SIZE_PROBES
            ]
        )
        for j in range(k):
            np.add.at(cost[:, j], track[sel], per_class[:, j])
        np.add.at(best, (track[sel], np.argmin(per_class, axis=1)), 1.0)
    return cost, best
