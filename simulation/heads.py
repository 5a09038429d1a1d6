"""Where a simulated pedestrian's head points: the head-yaw truth of the attention harness.

A pedestrian's body faces the walking direction (its heading; a waiting one faces the crossing).
The head turns toward traffic now and then, as people do at a kerb: a *looker* (three in four
pedestrians, chosen by their id) who stands or walks slowly (under 0.5 m/s: waiting at the kerb,
starting to step out) looks at the nearest approaching motor vehicle within 30 m; walking, a looker
glances at it one second in every five. The head turns at most 80° from the body (a neck's range);
everyone else, and everyone when no vehicle approaches, looks straight ahead.

The rule is a function of the true states at one instant, so the renderer (``render.py``, when
``DetectorModel.head_turns``) and the scoring (``attention_eval.py``) compute the same truth; it draws
no random numbers, so turning it on changes no other key point, box or detection.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.classes import CLASS_INDEX, PERSON

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

LOOKER_SHARE = 0.75
SLOW_MPS = 0.5
LOOK_RANGE_M = 30.0
GLANCE_PERIOD_S, GLANCE_S = 5.0, 1.0
MAX_TURN_RAD = np.radians(80.0)
MOTOR = np.array([CLASS_INDEX[c] for c in ("car", "truck", "bus", "motorcycle")], np.int64)


def is_looker(users: IntArray) -> BoolArray:
    """(U,) whether each pedestrian id is a looker (a fixed hash of the id, about 3 in 4)."""
    h = (np.asarray(users, np.int64) * 2654435761) % 1000
    out: BoolArray = h < LOOKER_SHARE * 1000
    return out


def head_offsets(
    cls: IntArray, users: IntArray, t: FloatArray, xy: FloatArray, heading: FloatArray, speed: FloatArray,
    present: BoolArray,
) -> FloatArray:  # fmt: skip
    """The head's yaw relative to the body, radians (F, U), counter-clockwise; 0 for non-pedestrians.

    Args:
        cls: (U,) class index of each road user; users: (U,) their ids. t: (F,) seconds.
        xy: (F, U, 2) plan metres; heading: (F, U) radians; speed: (F, U) m/s; present: (F, U).
    """
    f, u = heading.shape
    out = np.zeros((f, u))
    ped = np.flatnonzero((cls == PERSON) & is_looker(users))
    veh = np.flatnonzero(np.isin(cls, MOTOR))
    if not ped.size or not veh.size:
        return out
    glance = ((t[:, None] + 1.3 * users[ped][None, :]) % GLANCE_PERIOD_S) < GLANCE_S
    active = present[:, ped] & ((speed[:, ped] < SLOW_MPS) | glance)
    d = xy[:, veh][:, None, :, :] - xy[:, ped][:, :, None, :]  # (F, P, V, 2) pedestrian -> vehicle
    dist = np.hypot(d[..., 0], d[..., 1])
    vel = np.stack([np.cos(heading[:, veh]), np.sin(heading[:, veh])], -1) * speed[:, veh][..., None]
    closing = -np.einsum("fpvi,fvi->fpv", d, vel) > 0
    ok = present[:, veh][:, None, :] & closing & (speed[:, veh][:, None, :] > 1.0) & (dist <= LOOK_RANGE_M)
    dist = np.where(ok, dist, np.inf)
    nearest = np.argmin(dist, axis=2)
    found = np.isfinite(np.take_along_axis(dist, nearest[..., None], 2)[..., 0])
    dn = np.take_along_axis(d, nearest[..., None, None].repeat(2, -1), 2)[:, :, 0]
    bearing = np.arctan2(dn[..., 1], dn[..., 0])
    rel = np.angle(np.exp(1j * (bearing - heading[:, ped])))
    look = active & found & (np.abs(rel) <= np.radians(100.0))
    out[:, ped] = np.where(look, np.clip(rel, -MAX_TURN_RAD, MAX_TURN_RAD), 0.0)
    return out
