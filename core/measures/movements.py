"""The site's movements, learned from its trajectories: one path per lane of each approach × turn.

After the lane-identification method of the seed paper (roadside LiDAR: aggregate many trajectories,
drop the background by density, cluster the rest into lanes with DBSCAN), here on plan-view tracks:

1. **Paths.** Every vehicle or cyclist track that travels at least :data:`MIN_PATH_M` at >= 1 m/s gives
   its path: its moving positions resampled every :data:`STEP_M` metres of arc length.
2. **Groups.** Paths are grouped by movement label (:func:`~.zones.movement_label`: the approach zone, or
   compass direction, of entry and the net turn: ``"EB right"``, ``"NB through"``, …).
3. **Lanes.** Within a group, DBSCAN on a path-to-path distance — the smaller of the two medians of the
   distances from one path's points to the other's (so a track seen over part of its movement is close to
   a whole one of the same lane, and a track of the next lane, ~3.5 m over, is not) — with ``eps``
   :data:`LANE_EPS_M` (under half a lane) and ``min_samples`` :data:`MIN_TRACKS` (at most
   :data:`MAX_CLUSTERED` tracks per group: an even sample of a busy one). Each cluster is one
   movement path; paths in no cluster (ghost tracks, rare manoeuvres) are noise, not movements.
4. **Centreline and width.** The centreline follows the cluster's longest path, each point moved to the
   median of the members' points within :data:`CENTRE_RADIUS_M`, smoothed over 5 m and kept only where it
   advances along the reference path; the width is twice
   the 90th percentile of the distances from it of the members' points alongside it (metres).
5. **Assignment.** A track is on the movement of its cluster; a track in no cluster (noise, too short, a
   group too small) is on the movement path that 80 % of its moving positions lie within
   ``width / 2 + 1 m`` of, travelling within 45° of the path's direction (the closest if several; only
   paths of its own movement label are tried when it has one), else on none. Pedestrians are on none.

The result is a :class:`SiteMovements`: the paths and, per track of the trajectories it was learned
from, the path it follows (-1: none). Prediction along these paths is :mod:`.path_ttc`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
from scipy.spatial import cKDTree

from ._types import PEDESTRIAN, FloatArray, IntArray
from .kinematics import hold_heading
from .settings import ConflictSettings
from .trajectories import Trajectories
from .zones import Zone, compass, movement_label, track_movement

#: A track gives a path when it travels at least this far (m) at >= :data:`MOVING_MPS`.
MIN_PATH_M: Final[float] = 15.0
MOVING_MPS: Final[float] = 1.0
#: Arc-length spacing of paths and centrelines, metres.
STEP_M: Final[float] = 1.0
#: DBSCAN radius of the path distance (m): well under half a lane (3–3.7 m).
LANE_EPS_M: Final[float] = 1.2
#: DBSCAN ``min_samples``: a movement needs this many tracks (counting the core track).
MIN_TRACKS: Final[int] = 3
#: A movement path wider than this (m; twice the 90th percentile of its tracks' distances from the centreline)
#: holds more than one lane.
MAX_LANE_WIDTH_M: Final[float] = 4.0
#: A centreline turning by more than this between two of its 1-m steps is no drivable path: the tightest
#: vehicle turn (4.4 m radius) is 13 deg per metre; the margin is for the centreline's noise.
MAX_BEND_DEG: Final[float] = 20.0
#: A cluster chained across lanes tries at most this many of its longest members as the reference of its lanes.
MAX_REFERENCES: Final[int] = 5
#: At most this many tracks of one movement label are clustered (an even sample of them); the rest are assigned.
MAX_CLUSTERED: Final[int] = 40
#: :func:`path_distance` queries every this-many points of each path (3 m apart).
DISTANCE_STRIDE: Final[int] = 3
#: Members' points within this distance (m) of a reference point pull it to their mean.
CENTRE_RADIUS_M: Final[float] = 2.5
#: Assignment of a track in no cluster: share of its moving points near the path, margin (m), angle (deg).
ASSIGN_SHARE: Final[float] = 0.8
ASSIGN_MARGIN_M: Final[float] = 1.0
ASSIGN_MAX_ANGLE_DEG: Final[float] = 45.0


@dataclass(frozen=True, eq=False)
class MovementPath:
    """One movement (one lane of an approach × turn).

    Attributes:
        name: ``"EB right"``, or ``"EB through, lane 2"`` when the movement has several lanes (numbered
            from the right of the direction of travel).
        label: the movement label its tracks share (``"EB through"``).
        centreline: (M, 2) plan metres in the direction of travel, :data:`STEP_M` apart, M >= 2.
        width_m: twice the 90th percentile of its tracks' distances from the centreline, metres.
        n_tracks: tracks it was learned from.
    """

    name: str
    label: str
    centreline: FloatArray
    width_m: float
    n_tracks: int
    arc: FloatArray = field(init=False, repr=False)
    tangent: FloatArray = field(init=False, repr=False)
    _tree: cKDTree = field(init=False, repr=False)
    _unit: FloatArray = field(init=False, repr=False)
    _seg: FloatArray = field(init=False, repr=False)
    _len2: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = np.asarray(self.centreline, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2 or len(c) < 2:
            raise ValueError("a movement's centreline needs at least two (x, y) points")
        seg = np.diff(c, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        if not np.all(length > 0):
            raise ValueError("a movement's centreline has repeated points")
        object.__setattr__(self, "centreline", c)
        object.__setattr__(self, "arc", np.concatenate([[0.0], np.cumsum(length)]))
        # (M - 1,) direction of each segment, radians, unwrapped along the path.
        object.__setattr__(self, "tangent", np.unwrap(np.arctan2(seg[:, 1], seg[:, 0])))
        object.__setattr__(self, "_tree", cKDTree(c))
        object.__setattr__(self, "_unit", seg / length[:, None])
        object.__setattr__(self, "_seg", seg)
        object.__setattr__(self, "_len2", seg[:, 0] * seg[:, 0] + seg[:, 1] * seg[:, 1])

    @property
    def length_m(self) -> float:
        return float(self.arc[-1])

    def project(self, points: FloatArray) -> tuple[FloatArray, FloatArray, IntArray]:
        """Closest point of the centreline to each of ``points`` (N, 2).

        Returns:
            ``(s, offset, segment)``: (N,) arc length of the closest point (m, clipped to the path),
            (N,) signed distance from it (m, positive to the left of the direction of travel), (N,) its segment.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        n_seg = len(self.tangent)
        # The closest point lies on a segment next to the nearest few vertices (points are STEP_M apart and
        # the centreline bends gently); the k nearest vertices' segments on either side are the candidates.
        k = min(4, len(self.centreline))
        _, near = self._tree.query(p, k=k)
        near = np.asarray(near).reshape(len(p), k)
        cand = np.clip(np.concatenate([near - 1, near], axis=1), 0, n_seg - 1)  # (N, 2k) segment indices
        # Per coordinate (no (N, 2k, 2) temporaries): this is the cost of assigning tracks to movements.
        ab_x, ab_y = self._seg[cand, 0], self._seg[cand, 1]
        rel_x = p[:, 0, None] - self.centreline[cand, 0]
        rel_y = p[:, 1, None] - self.centreline[cand, 1]
        seg_len2 = self._len2[cand]
        u = np.clip((rel_x * ab_x + rel_y * ab_y) / seg_len2, 0.0, 1.0)
        d2 = (rel_x - u * ab_x) ** 2 + (rel_y - u * ab_y) ** 2
        best = np.argmin(d2, axis=1)
        rows = np.arange(len(p))
        seg = cand[rows, best]
        s = self.arc[seg] + u[rows, best] * np.sqrt(seg_len2[rows, best])
        cross = ab_x[rows, best] * rel_y[rows, best] - ab_y[rows, best] * rel_x[rows, best]
        offset = np.sign(cross) * np.sqrt(d2[rows, best])
        return s, offset, seg.astype(np.int64)

    def at(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Points (…, 2) and directions (…, radians) of the centreline at arc lengths ``s`` (m).

        Beyond either end the path goes on straight along its end segment.
        """
        s = np.asarray(s, dtype=np.float64)
        seg = np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.tangent) - 1)
        along = s - self.arc[seg]
        xy = self.centreline[seg] + along[..., None] * self._unit[seg]
        return xy, self.tangent[seg]


@dataclass(frozen=True, eq=False)
class SiteMovements:
    """The movements of a site and which one each track follows.

    Attributes:
        paths: the movement paths.
        track_path: (K,) index into ``paths`` per track of the trajectories (-1: on none).
    """

    paths: tuple[MovementPath, ...]
    track_path: IntArray

    @classmethod
    def none(cls, n_tracks: int) -> SiteMovements:
        return cls((), np.full(n_tracks, -1, np.int64))

    def path_of(self, k: int) -> MovementPath | None:
        """The movement path track ``k`` follows, or None."""
        i = int(self.track_path[k]) if 0 <= k < len(self.track_path) else -1
        return self.paths[i] if i >= 0 else None


def track_path(traj: Trajectories, k: int) -> FloatArray:
    """(P, 2) the positions of track ``k`` moving at >= :data:`MOVING_MPS`, resampled every :data:`STEP_M`
    of arc length (P = 0 when it travels less than :data:`MIN_PATH_M`)."""
    rows = traj.rows(k)
    moving = traj.speed[rows] >= MOVING_MPS
    xy = np.column_stack([traj.x[rows], traj.y[rows]])[moving]
    if len(xy) < 2:
        return np.zeros((0, 2))
    step = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    if arc[-1] < MIN_PATH_M:
        return np.zeros((0, 2))
    keep = np.concatenate([[True], step > 1e-9])
    arc, xy = arc[keep], xy[keep]
    s = np.arange(0.0, arc[-1] + 1e-9, STEP_M)
    return np.column_stack([np.interp(s, arc, xy[:, 0]), np.interp(s, arc, xy[:, 1])])


def path_distance(a: FloatArray, b: FloatArray, tree_a: cKDTree | None = None, tree_b: cKDTree | None = None) -> float:
    """The smaller of the medians of the distances from each path's points (P, 2) to the other's (metres);
    ``tree_a``, ``tree_b``: the paths' KD-trees when already built. Every :data:`DISTANCE_STRIDE`-th point is
    queried (the median of a path's distances hardly moves; the query is the cost of learning)."""
    d_ab = (tree_b or cKDTree(b)).query(a[::DISTANCE_STRIDE])[0]
    d_ba = (tree_a or cKDTree(a)).query(b[::DISTANCE_STRIDE])[0]
    return float(min(np.median(d_ab), np.median(d_ba)))


def path_distances(paths: Sequence[FloatArray]) -> FloatArray:
    """(n, n) :func:`path_distance` of every pair of the ``paths`` (each (P, 2)), 0 on the diagonal: one KD-tree
    query per path for every other path's points at once, and the medians per path by one sort (the same
    numbers as pair by pair, at a fraction of the calls)."""
    n = len(paths)
    sampled = [p[::DISTANCE_STRIDE] for p in paths]
    counts = np.array([len(p) for p in sampled], np.int64)
    points = np.concatenate(sampled) if n else np.zeros((0, 2))
    owner = np.repeat(np.arange(n), counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    lo, hi = starts + (counts - 1) // 2, starts + counts // 2  # the middle one or two of each path's points
    median = np.zeros((n, n))  # median[i, j]: from path i's points to path j
    for j, path in enumerate(paths):
        d = cKDTree(path).query(points)[0]
        d_sorted = d[np.lexsort((d, owner))]
        median[:, j] = 0.5 * (d_sorted[lo] + d_sorted[hi])
    out: FloatArray = np.minimum(median, median.T)
    np.fill_diagonal(out, 0.0)
    return out


def dbscan(distance: FloatArray, eps: float, min_samples: int) -> IntArray:
    """DBSCAN on a precomputed (n, n) distance matrix: (n,) cluster label 0.., -1 for noise.

    A point with at least ``min_samples`` points (itself included) within ``eps`` is a core point; clusters
    are the core points connected through such neighbourhoods plus the border points they reach.
    """
    n = len(distance)
    labels = np.full(n, -1, np.int64)
    near = distance <= eps
    core = near.sum(axis=1) >= min_samples
    cluster = 0
    for seed in range(n):
        if not core[seed] or labels[seed] >= 0:
            continue
        labels[seed] = cluster
        frontier = [seed]
        while frontier:
            i = frontier.pop()
            for j in np.flatnonzero(near[i]):
                if labels[j] < 0:
                    labels[j] = cluster
                    if core[j]:
                        frontier.append(int(j))
        cluster += 1
    return labels


def centreline_of(paths: Sequence[FloatArray]) -> tuple[FloatArray, float]:
    """``(centreline (M, 2), width_m)`` of a cluster of paths (see the module docstring, step 4)."""
    reference = max(paths, key=len)
    points = np.vstack(paths)
    tree = cKDTree(points)
    centre = np.array([np.median(points[idx], axis=0) for idx in tree.query_ball_point(reference, CENTRE_RADIUS_M)])
    kernel = np.ones(5) / 5.0
    if len(centre) >= 5:
        padded = np.pad(centre, ((2, 2), (0, 0)), mode="edge")
        centre = np.column_stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(2)])
    centre = _forward_only(centre, reference)
    if len(centre) < 2:
        return centre, 0.0
    # The spread across the centreline of the members' points alongside it (not of those beyond its ends).
    s, offset, _ = MovementPath("", "", centre, 1.0, 0).project(points)
    beside = (s > 0.0) & (s < float(np.hypot(*np.diff(centre, axis=0).T).sum()))
    return centre, float(2.0 * np.percentile(np.abs(offset[beside]), 90)) if beside.any() else 0.0


def _drivable(centre: FloatArray) -> bool:
    """Whether no step of the centreline (M, 2) turns by more than :data:`MAX_BEND_DEG` (a sharper bend is a
    centreline built from tracks of different lanes or directions, not a path a vehicle can drive)."""
    step = np.diff(centre, axis=0)
    direction = np.unwrap(np.arctan2(step[:, 1], step[:, 0]))
    return bool(len(direction) < 2 or np.degrees(np.abs(np.diff(direction))).max() <= MAX_BEND_DEG)


def _forward_only(centre: FloatArray, reference: FloatArray) -> FloatArray:
    """The centre points (M, 2) that each advance at least half a step along the reference path's direction
    from the last one kept (a mean of nearby points can fall back where the members spread)."""
    direction = np.gradient(reference, axis=0) if len(reference) >= 2 else np.zeros_like(reference)
    keep = [0] if len(centre) else []
    for i in range(1, len(centre)):
        d = direction[min(i, len(direction) - 1)]
        if float(np.dot(centre[i] - centre[keep[-1]], d)) / max(float(np.hypot(*d)), 1e-9) >= STEP_M / 2:
            keep.append(i)
    return centre[keep]


def _clusters(
    tracks: list[int], dist: FloatArray, paths: dict[int, FloatArray], eps: float, depth: int = 0
) -> list[tuple[FloatArray, float, IntArray]]:
    """DBSCAN of ``tracks`` (distances ``dist``) into ``(centreline, width, members)``. A cluster wider than a
    lane (:data:`MAX_LANE_WIDTH_M`: two lanes chained by a few tracks between them — lane changers, tracks
    passed between neighbours) is clustered again at half the radius, once; still too wide, it is dropped
    (its tracks then follow no movement: straight-line prediction)."""
    labels = dbscan(dist, eps, MIN_TRACKS)
    out = []
    for c in range(int(labels.max(initial=-1)) + 1):
        rows = np.flatnonzero(labels == c)
        in_c = np.array([tracks[i] for i in rows], dtype=np.int64)
        centre, width = centreline_of([paths[int(k)] for k in in_c])
        if width > MAX_LANE_WIDTH_M and depth == 0:
            out += _clusters([tracks[i] for i in rows], dist[np.ix_(rows, rows)], paths, eps / 2, depth + 1)
        elif width > MAX_LANE_WIDTH_M:
            out += _lanes_by_offset(in_c, paths)
        elif len(centre) >= 2 and _drivable(centre):
            out.append((centre, width, in_c))
    return out


def _steady_offsets(tracks: IntArray, paths: dict[int, FloatArray], ref: MovementPath) -> FloatArray:
    """(n,) each track's median offset (m) beside ``ref``, NaN where it is not steady (the 10th to 90th
    percentile of its offsets more than ``2 LANE_EPS_M`` apart) or has fewer than 3 points beside it."""
    median = np.full(len(tracks), np.nan)
    for i, k in enumerate(tracks):
        s, offset, _ = ref.project(paths[int(k)])
        beside = offset[(s > 1e-6) & (s < ref.length_m - 1e-6)]
        if len(beside) >= 3:
            q10, q50, q90 = np.percentile(beside, [10, 50, 90])
            median[i] = q50 if q90 - q10 <= 2 * LANE_EPS_M else np.nan
    return median


def _lanes_by_offset(tracks: IntArray, paths: dict[int, FloatArray]) -> list[tuple[FloatArray, float, IntArray]]:
    """The lanes of a cluster that DBSCAN chained across lanes even at half the radius, split by each member's
    offset from a reference path (as the seed paper separates lanes by lateral position).

    Tracks that switch lanes chain the lanes: a track passed between road users in adjacent lanes (or a lane
    changer) is within the radius of the shorter tracks of both lanes, and a median distance cannot tell. Here
    the reference is the one of the :data:`MAX_REFERENCES` longest members that most members keep a steady
    offset from, at least half of them (the 10th to 90th percentile of their points' offsets beside it within
    ``2 LANE_EPS_M``, under the 3–3.7 m between lanes: a member that switches lanes does not, and is left out
    of every lane; a reference that switches lanes itself leaves most members unsteady); the steady members are
    sorted by their median offset and split where two neighbours are more than :data:`LANE_EPS_M` apart; each
    group of :data:`MIN_TRACKS` or more whose centreline is one lane wide and drivable is a lane. The
    left-out tracks are assigned afterwards like every track in no cluster (step 5)."""
    best = np.full(len(tracks), np.nan)
    for reference in sorted((int(k) for k in tracks), key=lambda k: -len(paths[k]))[:MAX_REFERENCES]:
        median = _steady_offsets(tracks, paths, MovementPath("", "", paths[reference], 1.0, 0))
        if np.isfinite(median).sum() > np.isfinite(best).sum():
            best = median
    if np.isfinite(best).sum() * 2 < len(tracks):
        return []
    median = best
    steady = np.flatnonzero(np.isfinite(median))
    steady = steady[np.argsort(median[steady])]
    groups = np.split(steady, np.flatnonzero(np.diff(median[steady]) > LANE_EPS_M) + 1)
    out = []
    for group in groups:
        if len(group) < MIN_TRACKS:
            continue
        members = np.asarray(tracks, dtype=np.int64)[group]
        centre, width = centreline_of([paths[int(k)] for k in members])
        if len(centre) >= 2 and width <= MAX_LANE_WIDTH_M and _drivable(centre):
            out.append((centre, width, members))
    return out


def _lane_names(label: str, members: list[tuple[FloatArray, float, IntArray]]) -> list[str]:
    """Names of one group's lanes, numbered from the right of the direction of travel."""
    if len(members) <= 1:
        return [label] * len(members)
    # Order by the mean signed offset from the first lane's centreline (left positive).
    base = MovementPath("", label, members[0][0], 1.0, 0)
    offsets = [float(np.median(base.project(c)[1])) for c, _, _ in members]
    order = np.argsort(offsets)
    names = [""] * len(members)
    for rank, i in enumerate(order):
        names[int(i)] = f"{label}, lane {rank + 1}"
    return names


def learn_movements(
    traj: Trajectories, zones: Sequence[Zone] = (), settings: ConflictSettings | None = None
) -> SiteMovements:
    """The movements of the trajectories' site and each track's (see the module docstring)."""
    settings = settings or ConflictSettings()
    paths, labels = paths_by_label(traj, zones, settings)
    found: list[MovementPath] = []
    track_of = np.full(traj.n_tracks, -1, np.int64)
    for label in sorted(labels):
        for lane in _lanes(label, labels[label], paths):
            track_of[lane[1]] = len(found)
            found.append(lane[0])
    assign_rest(traj, found, track_of, {k: label for label, ks in labels.items() for k in ks})
    return SiteMovements(tuple(found), track_of)


def paths_by_label(
    traj: Trajectories, zones: Sequence[Zone], settings: ConflictSettings
) -> tuple[dict[int, FloatArray], dict[str, list[int]]]:
    """Steps 1–2: each vehicle or cyclist track's path (by track) and the tracks of each movement label."""
    labels: dict[str, list[int]] = {}
    paths: dict[int, FloatArray] = {}
    for k in range(traj.n_tracks):
        if int(traj.track_category[k]) == PEDESTRIAN:
            continue
        path = track_path(traj, k)
        if not len(path):
            continue
        paths[k] = path
        movement = track_movement(traj, k, zones)
        label = movement_label(
            movement, int(traj.track_category[k]), turn_min_deg=settings.turn_min_deg,
            u_turn_min_deg=settings.u_turn_min_deg,
        )  # fmt: skip
        labels.setdefault(label, []).append(k)
    return paths, labels


def _lanes(label: str, tracks: list[int], paths: dict[int, FloatArray]) -> list[tuple[MovementPath, IntArray]]:
    """Steps 3–4 for one movement label: its lanes as movement paths, each with its member tracks."""
    if len(tracks) < MIN_TRACKS:
        return []
    if len(tracks) > MAX_CLUSTERED:
        # The distances are all pairs: cluster an even sample; the others are assigned in step 5.
        tracks = [tracks[i] for i in np.linspace(0, len(tracks) - 1, MAX_CLUSTERED).round().astype(int)]
    members = _clusters(tracks, path_distances([paths[k] for k in tracks]), paths, LANE_EPS_M)
    names = _lane_names(label, members)
    return [
        (MovementPath(name, label, centre, width, len(in_c)), in_c)
        for name, (centre, width, in_c) in zip(names, members, strict=True)
    ]


def assign_rest(
    traj: Trajectories, found: Sequence[MovementPath], track_of: IntArray, label_of: dict[int, str]
) -> None:
    """Put each vehicle track in no cluster on the path it follows, if one (module docstring, step 5): a path
    of its own movement label (``label_of``: track -> label; tracks too short for a path have none and are
    tried on every path)."""
    if not found:
        return
    for k in np.flatnonzero(track_of < 0):
        if int(traj.track_category[k]) == PEDESTRIAN:
            continue
        label = label_of.get(int(k))
        candidates = [i for i, p in enumerate(found) if label is None or p.label == label]
        rows = traj.rows(int(k))
        moving = traj.speed[rows] >= MOVING_MPS
        if moving.sum() < 2:
            continue
        xy = np.column_stack([traj.x[rows], traj.y[rows]])[moving]
        heading = hold_heading(traj.vx[rows], traj.vy[rows], np.array([0, rows.stop - rows.start]))[moving]
        best, best_distance = -1, np.inf
        for i in candidates:
            path = found[i]
            _, offset, seg = path.project(xy)
            angle = np.abs((heading - path.tangent[seg] + np.pi) % (2 * np.pi) - np.pi)
            ok = (np.abs(offset) <= path.width_m / 2 + ASSIGN_MARGIN_M) & (angle <= np.radians(ASSIGN_MAX_ANGLE_DEG))
            if ok.mean() >= ASSIGN_SHARE and np.mean(np.abs(offset)) < best_distance:
                best, best_distance = i, float(np.mean(np.abs(offset)))
        track_of[k] = best


#: Version of the movements file (``movements.json``: :func:`movements_to_json`).
MOVEMENTS_FILE_VERSION: Final[int] = 1


def movement_ends(path: MovementPath) -> tuple[str, str, str]:
    """``(entry, exit, turn)`` of a movement as the movements file's contract names them: the entry approach and
    the turn of its label (``"EB left"`` -> ``EB``, ``left``) and the compass direction of travel at the end of
    its centreline (``NB``; the contract's ``"NB left"`` exits ``WB``)."""
    entry, _, turn = path.label.rpartition(" ")
    return entry, compass(float(np.degrees(path.tangent[-1]))), turn


def movements_to_json(movements: SiteMovements, track_ids: Sequence[object]) -> dict[str, Any]:
    """The movements file (``../shared/design.md``): ``{"version": 1, "movements": [{"name", "entry", "exit",
    "turn", "path": [[x, y], ...] (m), "width_m", "label", "n_tracks"}, ...], "tracks": {track id: movement
    name}}`` (tracks on no movement left out; :func:`movement_ends` for ``entry``, ``exit``, ``turn``)."""
    return {
        "version": MOVEMENTS_FILE_VERSION,
        "movements": [
            {
                "name": p.name,
                **dict(zip(("entry", "exit", "turn"), movement_ends(p), strict=True)),
                "path": np.round(p.centreline, 2).tolist(),
                "width_m": round(p.width_m, 2),
                "label": p.label,
                "n_tracks": p.n_tracks,
            }
            for p in movements.paths
        ],
        "tracks": {
            str(track_ids[k]): movements.paths[int(i)].name for k, i in enumerate(movements.track_path) if i >= 0
        },
    }


def movements_from_json(data: Mapping[str, Any]) -> tuple[tuple[MovementPath, ...], dict[str, str]]:
    """The paths and the track -> movement name mapping of a movements file.

    Raises:
        ValueError: not a movements file of this version, or a movement without a usable centreline.
    """
    if not isinstance(data, Mapping) or data.get("version") != MOVEMENTS_FILE_VERSION:
        raise ValueError(f"not a movements file of version {MOVEMENTS_FILE_VERSION}")
    paths = []
    for k, m in enumerate(data.get("movements", [])):
        try:
            # Files written before the contract's names hold "centreline" for "path".
            centre = m["centreline"] if "centreline" in m else m["path"]
            label = str(m["label"]) if "label" in m else f"{m['entry']} {m['turn']}"
            paths.append(MovementPath(str(m["name"]), label, np.asarray(centre, dtype=np.float64),
                                      float(m["width_m"]), int(m.get("n_tracks", 0))))  # fmt: skip
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"movement {k + 1} of the movements file: {exc}") from exc
    return tuple(paths), {str(k): str(v) for k, v in dict(data.get("tracks", {})).items()}
