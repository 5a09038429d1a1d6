"""Scripted scenes: one situation each, whose answer is known, filmed and detected like the random scenes.

The random scenes (:mod:`.generate`) mix every situation; these isolate the ones where the conflict table
was wrong on real pixels (issue 14), so that a false alarm in one of them has one cause:

* ``queue_pass`` — four cars queue in the inner eastbound lane while two cars pass them in the kerb lane, with
  four people waiting on the south sidewalk beside the kerb lane. No conflict: the passing cars drive
  straight, 2.3 m from the people; a heading that the queued cars' boxes swing sends a straight-line
  prediction onto the kerb.
* ``kerb_turners`` — three cars turn right from the kerb eastbound lane round the south-west corner, where
  four people wait on the sidewalk, not crossing.
* ``left_behind_opposing`` — a westbound car drives through; an eastbound left-turner waits for it and turns
  2.5 s after it has passed the centre. No conflict.
* ``side_by_side`` — a car and a truck drive east in the two lanes side by side at the same speed, then two
  cars. No conflict.
* ``left_turn_conflict`` — the eastbound left-turner turns just ahead of the westbound through car: a true
  conflict (the truth's minimum TTC 1.09 s, PET 0.25 s).

Each scene is a :class:`~.agents.Population` (20 s at 15 steps/s) built from the site's lane paths
(:func:`.layout.vehicle_path`) and speed profiles, rendered by the same cameras and detector model as the
random scenes (:func:`.render.render_camera`). ``python -m simulation scripted`` runs the pipeline on each and
scores its conflicts against the truth's (:func:`.conflict_eval.evaluate_conflicts`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.classes import CLASS_INDEX, DIMENSIONS, HEIGHTS

from .agents import Population
from .cameras import default_rigs
from .generate import Scene, SceneConfig, film
from .layout import Path, default_layout, vehicle_path
from .render import DetectorModel

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

FPS = 15.0
DURATION_S = 20.0
#: Eastbound (approach 0) lanes: 0 the inner one (y = -1.75 m), 1 the kerb one (y = -5.25 m).
EB, NB, WB, SB = 0, 1, 2, 3


@dataclass(frozen=True)
class _User:
    cls: int
    step: IntArray
    xy: FloatArray
    heading: FloatArray
    speed: FloatArray


def _driving(cls: str, path: Path, s0: float, t0: float, speed: Callable[[FloatArray], FloatArray]) -> _User:
    """A vehicle on ``path`` from arc length ``s0`` (m) at ``t0`` (s) to the end of the scene or of the path,
    at ``speed(t)`` (m/s, t the scene's seconds)."""
    step = np.arange(round(t0 * FPS), int(DURATION_S * FPS))
    t = step / FPS
    v = np.maximum(np.asarray(speed(t), np.float64), 0.0)
    s = s0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / FPS)])
    keep = s <= path.length
    xy, heading = path.at(s[keep])
    return _User(CLASS_INDEX[cls], step[keep], xy, heading, v[keep])


def _standing(cls: str, xy: tuple[float, float], heading_deg: float, t0: float = 0.0) -> _User:
    step = np.arange(round(t0 * FPS), int(DURATION_S * FPS))
    n = step.size
    return _User(CLASS_INDEX[cls], step, np.tile(np.asarray(xy, np.float64), (n, 1)),
                 np.full(n, np.radians(heading_deg)), np.zeros(n))  # fmt: skip


def _population(users: list[_User]) -> Population:
    """The scene's :class:`Population`: each user's true size is its class's (no spread: one cause each)."""
    cls = np.array([u.cls for u in users], np.int64)
    dims = np.column_stack([DIMENSIONS[cls], HEIGHTS[cls]])
    return Population(
        fps=FPS,
        cls=cls,
        dims=dims,
        user=np.concatenate([np.full(u.step.size, k, np.int64) for k, u in enumerate(users)]),
        step=np.concatenate([u.step for u in users]).astype(np.int64),
        xy=np.concatenate([u.xy for u in users]),
        heading=np.concatenate([u.heading for u in users]),
        speed=np.concatenate([u.speed for u in users]),
    )


def _const(v: float) -> Callable[[FloatArray], FloatArray]:
    return lambda t: np.full(np.shape(t), v)


def _stop_then_go(
    v: float, stop_s: float, go_s: float, decel: float = 2.5, accel: float = 2.0
) -> Callable[[FloatArray], FloatArray]:
    """``v`` m/s, braking at ``decel`` to a stop from ``stop_s``, off again at ``accel`` from ``go_s`` (s)."""

    def speed(t: FloatArray) -> FloatArray:
        slowing = np.clip(v - decel * (t - stop_s), 0.0, v)
        going = np.clip(accel * (t - go_s), 0.0, v)
        return np.where(t < go_s, np.where(t < stop_s, v, slowing), going)

    return speed


def _people_waiting(xs: list[float], y: float, heading_deg: float = 90.0) -> list[_User]:
    return [_standing("person", (x, y), heading_deg) for x in xs]


def queue_pass() -> Population:
    inner, kerb = vehicle_path(EB, 0, "straight"), vehicle_path(EB, 1, "straight")
    stop = inner.stop_s - DIMENSIONS[CLASS_INDEX["car"]][0] / 2
    queue = [_driving("car", inner, stop - 6.5 * k, 0.0, _const(0.0)) for k in range(4)]
    passing = [_driving("car", kerb, 20.0, t0, _const(9.0)) for t0 in (0.0, 8.0)]
    return _population([*queue, *passing, *_people_waiting([-30.0, -26.0, -21.0, -17.0], -8.6)])


def kerb_turners() -> Population:
    turn = vehicle_path(EB, 1, "right")
    cars = [_driving("car", turn, 30.0, t0, _const(7.0)) for t0 in (0.0, 6.0, 12.0)]
    corner = [_standing("person", xy, 45.0) for xy in ((-9.5, -9.0), (-8.6, -9.8), (-10.2, -8.2), (-9.0, -8.8))]
    return _population([*cars, *corner])


def left_behind_opposing() -> Population:
    through = _driving("car", vehicle_path(WB, 0, "straight"), 25.0, 0.0, _const(10.0))
    # The WB car passes the centre at about (70 - 25) / 10 = 4.5 s; the left-turner is at its stop line by
    # then, waits, and sets off at 7 s.
    left = vehicle_path(EB, 0, "left")
    turner = _driving("car", left, left.stop_s - 12.0, 0.0, _stop_then_go(6.0, 0.5, 7.0))
    return _population([through, turner])


def side_by_side() -> Population:
    inner, kerb = vehicle_path(EB, 0, "straight"), vehicle_path(EB, 1, "straight")
    return _population([
        _driving("car", inner, 20.0, 0.0, _const(8.0)), _driving("truck", kerb, 20.0, 0.0, _const(8.0)),
        _driving("car", inner, 20.0, 9.0, _const(10.0)), _driving("car", kerb, 20.0, 9.0, _const(10.0)),
    ])  # fmt: skip


def left_turn_conflict() -> Population:
    # Timed so that the truth's minimum TTC is 1.09 s (PET 0.27 s) with no contact: the westbound car enters
    # 0.4 s after the scene starts (the turn's transition curves start it 4.4 m before a circular arc would).
    through = _driving("car", vehicle_path(WB, 0, "straight"), 0.0, 0.4, _const(10.0))
    left = vehicle_path(EB, 0, "left")
    turner = _driving("car", left, left.stop_s - 22.0, 0.0, _const(6.0))
    return _population([through, turner])


#: The scripted scenes by name, and whether the truth has a conflict by design.
SCENES: dict[str, tuple[Callable[[], Population], bool]] = {
    "queue_pass": (queue_pass, False),
    "kerb_turners": (kerb_turners, False),
    "left_behind_opposing": (left_behind_opposing, False),
    "side_by_side": (side_by_side, False),
    "left_turn_conflict": (left_turn_conflict, True),
}


def scripted_scene(name: str, *, seed: int = 1, detector: DetectorModel | None = None) -> Scene:
    """The scripted scene ``name`` (:data:`SCENES`), filmed by the harness's cameras; ``seed`` fixes the
    detector's noise."""
    make, _ = SCENES[name]
    cfg = SceneConfig(seed=seed, duration_s=DURATION_S, fps=FPS, detector=detector or DetectorModel())
    return film(cfg, default_layout(), default_rigs(), make())
