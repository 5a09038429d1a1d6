"""TTC with prediction along the movement: a road user on its movement's path follows the path's curve.

The standard TTC (SSAM's, :mod:`.ttc`) extrapolates both road users in straight lines at their current
velocities. A vehicle turning left is then predicted to leave its turn on today's tangent, and a car whose
tracked heading swings a few degrees as it passes a queue is predicted to drive onto the kerb. Here a road
user that follows a learned movement (:mod:`.movements`) and is *on* it at a tick — within
``width / 2 + 1 m`` of the centreline, travelling within 45° of its direction, not past its end — is
predicted along the path instead:

* it keeps its current speed ``v`` and its lateral offset ``d`` from the centreline: after ``tau`` seconds it
  is at arc length ``s0 + v tau``, ``d`` to the side (beyond the path's end it goes on straight along the last
  segment);
* its footprint turns with the path: heading ``h + (theta(s) - theta(s0))``, ``theta`` the centreline's
  direction, so at ``tau = 0`` the footprint is exactly where and how the track has it.

Everyone else (pedestrians, vehicles on no movement or off theirs) keeps the constant-velocity prediction.
The TTC of a pair is then the first ``tau`` in ``[0, horizon]`` at which the two predicted footprints overlap:
the footprints are tested every :data:`STEP_S` (the separating-axis and disc tests of :func:`.ttc.overlapping`),
and the first overlapping step is refined by :data:`BISECTIONS` bisections (to < 0.5 ms). Pairs where neither
road user is on a path keep the exact constant-velocity TTC. Like SUMO's SSM device, each vehicle follows its
future path at its current speed (here the path learned from the site's own tracks rather than a road network);
unlike it, the TTC is to the footprints' contact, not to a conflict area as long as the other's width, and a
braking vehicle's deceleration is not carried forward (docs/sumo-turning.md measures both differences).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ._types import VEHICLE, BoolArray, FloatArray, IntArray
from .movements import ASSIGN_MARGIN_M, ASSIGN_MAX_ANGLE_DEG, MOVING_MPS, MovementPath, SiteMovements
from .trajectories import Trajectories
from .ttc import Footprints, Placed, overlapping

#: Time step of the footprint tests (s); contact between two steps is found by bisection. A contact shorter
#: than a step (a corner grazing past at > 20 m/s relative) can be missed at one tick; the next tick (1/15 s
#: later) samples other instants.
STEP_S: Final[float] = 0.1
#: Bisections of the first overlapping step: STEP_S / 2**8, under half a millisecond.
BISECTIONS: Final[int] = 8
#: Row pairs predicted together (bounds the (rows × steps) arrays).
BATCH: Final[int] = 4000


@dataclass(frozen=True, eq=False)
class Motion:
    """How N road users (one per row) are predicted: along ``paths[path[i]]`` or (``path[i] < 0``) straight.

    Attributes:
        pos, vel: (N, 2) m, m/s. footprint: the N current footprints (heading = footprint orientation).
        path: (N,) index into ``paths``, -1 = constant velocity. paths: the movement paths.
        s0, offset: (N,) arc length (m) and signed lateral offset (m) on the path (0 where straight).
        here, here_dir: (N, 2) the point ``offset`` beside the centreline at ``s0`` and (N,) the centreline's
            direction there (radians): what the predictions are displacements from.
    """

    pos: FloatArray
    vel: FloatArray
    footprint: Footprints
    path: IntArray
    paths: tuple[MovementPath, ...]
    s0: FloatArray
    offset: FloatArray
    here: FloatArray
    here_dir: FloatArray

    def take(self, index: IntArray) -> Motion:
        return Motion(
            self.pos[index], self.vel[index], self.footprint.take(index), self.path[index], self.paths,
            self.s0[index], self.offset[index], self.here[index], self.here_dir[index],
        )  # fmt: skip

    def at(self, tau: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Predicted centres (N, S, 2) and footprint headings (N, S) at ``tau`` (S,) or (N, S) seconds."""
        n = len(self.path)
        tau = np.broadcast_to(np.asarray(tau, dtype=np.float64), (n, np.shape(tau)[-1]))
        pos = self.pos[:, None, :] + self.vel[:, None, :] * tau[..., None]
        heading = np.repeat(self.footprint.heading[:, None], tau.shape[1], axis=1)
        speed = np.hypot(self.vel[:, 0], self.vel[:, 1])
        for i in np.unique(self.path[self.path >= 0]):
            rows = np.flatnonzero(self.path == i)
            s = self.s0[rows, None] + speed[rows, None] * tau[rows]
            xy, direction = self.paths[int(i)].at(s)
            d = self.offset[rows, None, None]
            shifted = xy + d * np.stack([-np.sin(direction), np.cos(direction)], axis=-1)
            pos[rows] = self.pos[rows, None, :] + (shifted - self.here[rows, None, :])
            heading[rows] = self.footprint.heading[rows, None] + (direction - self.here_dir[rows, None])
        return pos, heading


def on_path(path: MovementPath, pos: FloatArray, direction: FloatArray) -> tuple[BoolArray, FloatArray, FloatArray]:
    """Whether road users at ``pos`` (N, 2) travelling at ``direction`` (N,) radians are on ``path``.

    Returns ``(on (N,), s0 (N,), offset (N,))`` (see the module docstring for the rule).
    """
    s0, offset, seg = path.project(pos)
    angle = np.abs((direction - path.tangent[seg] + np.pi) % (2 * np.pi) - np.pi)
    on = (
        (np.abs(offset) <= path.width_m / 2 + ASSIGN_MARGIN_M)
        & (angle <= np.radians(ASSIGN_MAX_ANGLE_DEG))
        & (s0 < path.length_m - 1e-6)
    )
    return on, s0, offset


def lane_headings(traj: Trajectories, movements: SiteMovements) -> FloatArray:
    """(N,) the lane's direction (radians) at each row of a slow vehicle standing in a lane with its footprint
    turned off it; NaN at every other row.

    A tracked vehicle's heading comes from its motion, and a vehicle keeps it while it stands. When the motion
    it was taken from was not the vehicle's own (a track born on the detections of two vehicles in adjacent
    lanes, a queued car's track that a passing car pulled sideways for a moment), a queued car keeps a heading
    60–80° off its lane for as long as it stands, and every car passing in the next lane "hits" the corner of
    its turned footprint. So a vehicle (not a cyclist) slower than :data:`~.movements.MOVING_MPS` at a row is
    taken to stand along its lane when

    * the row lies in the lane of a movement path (within ``width / 2 + ASSIGN_MARGIN_M`` of its centreline,
      strictly between its ends): its own track's path when it has one, else every path whose lane holds the
      row, and those paths' directions there agree within ``ASSIGN_MAX_ANGLE_DEG`` (one lane: where lanes of
      different directions cross, in the intersection, nothing is assumed);
    * its footprint is more than ``ASSIGN_MAX_ANGLE_DEG`` off that direction (within it, the vehicle keeps
      its own heading: a left-turner waiting at the turn's start is on its turning path's own tangent).
    """
    out = np.full(traj.n_rows, np.nan)
    if traj.n_rows == 0 or not movements.paths:
        return out
    own = movements.track_path[traj.track] if len(movements.track_path) else np.full(traj.n_rows, -1)
    slow = np.flatnonzero((traj.category == VEHICLE) & (traj.speed < MOVING_MPS) & np.isfinite(traj.heading_deg))
    if not slow.size:
        return out
    xy = np.column_stack([traj.x[slow], traj.y[slow]])
    # (P, n) the direction of each path's lane at each slow row, NaN where the row is not in that lane.
    lane = np.full((len(movements.paths), slow.size), np.nan)
    for i, path in enumerate(movements.paths):
        s0, offset, seg = path.project(xy)
        inside = (np.abs(offset) <= path.width_m / 2 + ASSIGN_MARGIN_M) & (s0 > 1e-6) & (s0 < path.length_m - 1e-6)
        lane[i, inside] = path.tangent[seg[inside]]
    mine = own[slow]
    has_own = mine >= 0
    # A track with a path is judged by its path alone (NaN where the row is off it).
    lane[:, has_own] = np.where(
        np.arange(len(movements.paths))[:, None] == mine[None, has_own], lane[:, has_own], np.nan
    )
    found = np.isfinite(lane)
    unit = np.where(found[..., None], np.stack([np.cos(lane), np.sin(lane)], axis=-1), 0.0)
    mean = np.arctan2(unit[..., 1].sum(axis=0), unit[..., 0].sum(axis=0))
    spread = np.nanmax(np.abs((lane - mean + np.pi) % (2 * np.pi) - np.pi), axis=0, initial=0.0)
    one_lane = found.any(axis=0) & (spread <= np.radians(ASSIGN_MAX_ANGLE_DEG))
    off = np.abs((traj.heading_rad[slow] - mean + np.pi) % (2 * np.pi) - np.pi)
    turned = one_lane & (off > np.radians(ASSIGN_MAX_ANGLE_DEG))
    out[slow[turned]] = mean[turned]
    return out


def motion_of(
    movements: SiteMovements,
    track: IntArray,
    pos: FloatArray,
    vel: FloatArray,
    direction: FloatArray,
    footprint: Footprints,
) -> Motion:
    """The :class:`Motion` of N rows: each row's track's movement path where the row is on it.

    Args:
        track: (N,) track index of each row (into ``movements.track_path``).
        pos, vel: (N, 2). direction: (N,) direction of travel, radians. footprint: the rows' footprints.
    """
    n = len(track)
    path = np.full(n, -1, np.int64)
    s0, offset = np.zeros(n), np.zeros(n)
    wanted = movements.track_path[track] if len(movements.track_path) else np.full(n, -1)
    here, here_dir = np.zeros((n, 2)), np.zeros(n)
    for i in np.unique(wanted[wanted >= 0]):
        rows = np.flatnonzero(wanted == i)
        on, s, d = on_path(movements.paths[int(i)], pos[rows], direction[rows])
        rows, s, d = rows[on], s[on], d[on]
        path[rows], s0[rows], offset[rows] = i, s, d
        xy, here_dir[rows] = movements.paths[int(i)].at(s)
        here[rows] = xy + d[:, None] * np.column_stack([-np.sin(here_dir[rows]), np.cos(here_dir[rows])])
    return Motion(pos, vel, footprint, path, movements.paths, s0, offset, here, here_dir)


def _overlap(a: Motion, b: Motion, tau: FloatArray) -> BoolArray:
    """(N, S) whether the predicted footprints overlap at ``tau`` (S,) or (N, S)."""
    pa, ha = a.at(tau)
    pb, hb = b.at(tau)
    n, s = ha.shape

    def flat(fp: Footprints, heading: FloatArray) -> Footprints:
        rep = np.repeat
        return Footprints(rep(fp.is_disc, s), rep(fp.half_length, s), rep(fp.half_width, s), heading.reshape(-1))

    out = overlapping(pa.reshape(-1, 2), flat(a.footprint, ha), pb.reshape(-1, 2), flat(b.footprint, hb))
    return out.reshape(n, s)


def predicted_ttc(a: Motion, b: Motion, horizon_s: float) -> FloatArray:
    """(N,) seconds to the first overlap of the predicted footprints of row pairs, inf beyond ``horizon_s``."""
    n = len(a.path)
    out = np.full(n, np.inf)
    steps = np.arange(0.0, horizon_s + STEP_S / 2, STEP_S)
    # Along a path or a line a road user moves at most ``speed * tau`` from where it is: pairs further apart
    # than their bounding discs plus both reaches over the horizon cannot touch in it (no prediction needed).
    gap = np.hypot(*(b.pos - a.pos).T) - a.footprint.bounding_radius - b.footprint.bounding_radius
    reach = (np.hypot(*a.vel.T) + np.hypot(*b.vel.T)) * horizon_s
    near = np.flatnonzero(gap <= reach)
    for lo in range(0, len(near), BATCH):
        idx = near[lo : lo + BATCH]
        ab, bb = a.take(idx), b.take(idx)
        hit = _overlap(ab, bb, steps)
        any_hit = hit.any(axis=1)
        first = np.argmax(hit, axis=1)
        out[idx[any_hit & (first == 0)]] = 0.0
        todo = np.flatnonzero(any_hit & (first > 0))
        if not len(todo):
            continue
        left, right = steps[first[todo] - 1], steps[first[todo]]
        at, bt = ab.take(todo), bb.take(todo)
        for _ in range(BISECTIONS):
            mid = (left + right) / 2.0
            touch = _overlap(at, bt, mid[:, None])[:, 0]
            right = np.where(touch, mid, right)
            left = np.where(touch, left, mid)
        out[idx[todo]] = right
    return out


def predicted_placements(a: Motion, b: Motion, i: int, tau_s: float) -> tuple[Placed, Placed]:
    """Row ``i``'s two footprints as predicted ``tau_s`` seconds ahead (for the conflict point)."""
    out = []
    for m in (a, b):
        one = m.take(np.array([i]))
        pos, heading = one.at(np.array([tau_s]))
        fp = one.footprint
        out.append(Placed(float(pos[0, 0, 0]), float(pos[0, 0, 1]), bool(fp.is_disc[0]), float(fp.half_length[0]),
                          float(fp.half_width[0]), float(heading[0, 0])))  # fmt: skip
    return out[0], out[1]
