"""Keypoints of a person with a known body and head yaw, seen by the harness's cameras (orientation tests)."""

from __future__ import annotations

from typing import Any

import numpy as np

from core.fusion.mapping import mappings_from_site
from simulation.cameras import CameraRig, default_rigs
from simulation.generate import site_dict
from simulation.layout import default_layout
from simulation.render import _BODY


def rigs_and_mappings() -> tuple[tuple[CameraRig, ...], dict[str, Any]]:
    """The harness's three cameras and their ground mappings (from the site file they write)."""
    rigs = default_rigs()
    return rigs, dict(mappings_from_site(site_dict(default_layout(), rigs)))


def person_keypoints(
    rig: CameraRig, xy: tuple[float, float], body_deg: float, head_deg: float = 0.0, stature: float = 1.7,
    score: float = 0.9,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """(17, 3) keypoints, (4,) box and (2,) ground pixel of a person standing at ``xy`` facing ``body_deg``
    (plan degrees) with the head turned ``head_deg`` relative to the body (the renderer's body model)."""
    fo, lo = _BODY[:, 0].copy(), _BODY[:, 1].copy()
    h = np.radians(head_deg)
    f5, l5 = fo[:5].copy(), lo[:5].copy()
    fo[:5], lo[:5] = f5 * np.cos(h) - l5 * np.sin(h), f5 * np.sin(h) + l5 * np.cos(h)
    b = np.radians(body_deg)
    fwd, left = np.array([np.cos(b), np.sin(b)]), np.array([-np.sin(b), np.cos(b)])
    plan = np.asarray(xy)[None] + fo[:, None] * fwd + lo[:, None] * left
    z = _BODY[:, 2] * stature
    z[15:17] = 0.09
    px, _ = rig.project(np.column_stack([plan, z]))
    kp = np.column_stack([px, np.full(17, score)])
    box = np.r_[px.min(0), px.max(0)]
    return kp, box, (kp[15, :2] + kp[16, :2]) / 2
