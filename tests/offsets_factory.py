"""Road users seen by two or more cameras on the plan, for the clock-offset tests (no pixels: plan points).

Each road user enters at a random time and crosses a 40 m area on a straight line or a quarter turn at its own
speed (people 1-1.8 m/s, vehicles 6-14 m/s, some braking), so the true positions are known at any time; a camera
samples them at its own frame times, with plan noise, and stamps its frames as a wrong typed offset would.
"""

from __future__ import annotations

import numpy as np

from core.fusion.clock_offsets import CameraPoints, OffsetConfig, points_of

PERSON_GROUP, VEHICLE_GROUP = 0, 2


def road_users(seed: int, duration_s: float, *, rate_per_s: float = 0.4) -> list[dict[str, object]]:
    """Random road users: start time, duration, group and a path function's parameters."""
    rng = np.random.default_rng(seed)
    users = []
    t = -10.0
    while t < duration_s:
        t += rng.exponential(1.0 / rate_per_s)
        person = rng.random() < 0.5
        speed = rng.uniform(1.0, 1.8) if person else rng.uniform(6.0, 14.0)
        angle = rng.uniform(0, 2 * np.pi)
        users.append(
            {
                "t0": t,
                "group": PERSON_GROUP if person else VEHICLE_GROUP,
                "speed": speed,
                "start": -20.0 * np.array([np.cos(angle), np.sin(angle)]) + rng.normal(0, 4, 2),
                "heading": angle,
                "turn": 0.0 if person or rng.random() < 0.5 else rng.choice([-1.0, 1.0]) * np.pi / 2 / 3.0,
                "brake": 0.0 if person or rng.random() < 0.6 else rng.uniform(1.0, 3.0),
            }
        )
    return users


def _position(user: dict[str, object], t: np.ndarray) -> np.ndarray:
    """(T, 2) plan metres of ``user`` at times ``t`` (NaN outside its 40 m crossing)."""
    tau = t - float(user["t0"])  # type: ignore[arg-type]
    speed, brake = float(user["speed"]), float(user["brake"])  # type: ignore[arg-type]
    # Braking for 2 s from tau = 1 s (down to half speed), then on at that speed: an acceleration to align on.
    slow = np.clip(tau - 1.0, 0.0, 2.0)
    s = speed * tau - 0.5 * brake * slow**2 - brake * 2.0 * np.clip(tau - 3.0, 0.0, None)
    s = np.maximum(s, 0.0)
    heading = float(user["heading"]) + float(user["turn"]) * np.clip(tau, 0.0, 3.0)  # type: ignore[arg-type]
    # Integrate the heading along the path (small steps) for a turning vehicle; straight otherwise.
    start = np.asarray(user["start"], np.float64)
    if float(user["turn"]) == 0.0:  # type: ignore[arg-type]
        xy = start + s[:, None] * np.array([np.cos(heading[0] if heading.ndim else heading),
                                            np.sin(heading[0] if heading.ndim else heading)])  # fmt: skip
    else:
        xy = start + s[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    inside = (tau >= 0) & (s <= 40.0)
    xy[~inside] = np.nan
    return xy


def observe(
    users: list[dict[str, object]],
    *,
    start_s: float,
    duration_s: float,
    fps: float,
    stamp_error_s: float = 0.0,
    noise_m: float = 0.05,
    seed: int = 0,
    drift_s_per_h: float = 0.0,
    region: tuple[float, float, float, float] | None = None,
    config: OffsetConfig | None = None,
) -> CameraPoints:
    """One camera's points: frames captured at ``start_s + k / fps`` (true time), each stamped ``stamp_error_s``
    late (plus a clock running ``drift_s_per_h`` slow from its first frame); ``region`` (x0, y0, x1, y1): the
    part of the plan the camera sees."""
    rng = np.random.default_rng(seed)
    true_t = start_s + np.arange(int(duration_s * fps)) / fps
    stamped = true_t + stamp_error_s - drift_s_per_h / 3600.0 * (true_t - true_t[0])
    frames, xys, groups = [], [], []
    for user in users:
        xy = _position(user, true_t)
        seen = np.all(np.isfinite(xy), axis=1)
        if region is not None:
            x0, y0, x1, y1 = region
            seen &= (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        k = np.nonzero(seen)[0]
        frames.append(k)
        xys.append(xy[k] + rng.normal(0, noise_m, (k.size, 2)))
        groups.append(np.full(k.size, int(user["group"])))  # type: ignore[call-overload]
    return points_of(
        stamped,
        np.concatenate(frames) if frames else np.zeros(0, np.int64),
        np.concatenate(xys) if xys else np.zeros((0, 2)),
        np.concatenate(groups) if groups else np.zeros(0, np.int64),
        config,
    )
