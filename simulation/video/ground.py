"""What each camera sees of the ground: the plan image through the lens.

For every output pixel the ray through the lens (pinhole with OpenCV's distortion, or the
equidistant fisheye) is cut with the ground plane z = 0 and the plan image is sampled there with
``cv2.remap``. Cameras are fixed, so the maps — and the whole empty background — are computed
once per camera. Rays that miss the ground show a sky gradient; a fisheye's pixels beyond the
angle it images (``MIN_COS_OFF_AXIS`` of :mod:`simulation.cameras`) are black, like the dark
corners outside a real fisheye's image circle. Distant ground fades into haze.

Pixel convention (design.md): pixel (i, j) covers [i, i+1) × [j, j+1); its centre is (i + ½, j + ½).
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from ..cameras import MIN_COS_OFF_AXIS, CameraRig
from .plan import PlanImage

FloatArray = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]

SKY_TOP = np.array([205.0, 180.0, 160.0])
SKY_HORIZON = np.array([225.0, 220.0, 215.0])
HAZE = np.array([170.0, 172.0, 170.0])
HAZE_M = 260.0
MAX_RANGE_M = 400.0


def _fisheye_theta(theta_d: FloatArray, k: FloatArray) -> FloatArray:
    """Invert ``theta_d = theta (1 + k1 theta² + k2 theta⁴ + k3 theta⁶ + k4 theta⁸)`` (Newton)."""
    theta = theta_d.copy()
    for _ in range(12):
        t2 = theta * theta
        f = theta * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])))) - theta_d
        df = 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])))
        theta = theta - f / np.where(np.abs(df) > 1e-9, df, 1e-9)
    return theta


def pixel_rays(rig: CameraRig, px: npt.ArrayLike) -> FloatArray:
    """Unit rays (N, 3) in the world frame through raw pixels (N, 2); NaN where the lens does
    not image that pixel (beyond the fisheye's field or where undistortion fails)."""
    p = np.asarray(px, np.float64).reshape(-1, 2)
    model = rig.model
    kinv = np.linalg.inv(model.K)
    xy = p @ kinv[:2, :2].T + kinv[:2, 2]
    if model.kind == "fisheye":
        theta_d = np.hypot(xy[:, 0], xy[:, 1])
        theta = _fisheye_theta(theta_d, np.asarray(model.dist, np.float64)[:4])
        ok = (theta >= 0) & (theta < np.pi) & (np.abs(theta_d) < 4.0)
        scale = np.where(theta_d > 1e-12, np.sin(theta) / np.maximum(theta_d, 1e-12), 1.0)
        d = np.column_stack([xy * scale[:, None], np.cos(theta)])
    else:
        und = cv2.undistortPoints(
            xy.reshape(-1, 1, 2),
            np.eye(3),
            np.asarray(model.dist, np.float64),
            criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10),
        )
        und = np.asarray(und, np.float64).reshape(-1, 2)
        d = np.column_stack([und, np.ones(len(und))])
        # Where the iteration failed, re-distorting misses the pixel: drop those rays.
        back = cv2.projectPoints(
            d.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), model.K, np.asarray(model.dist, np.float64)
        )[0].reshape(-1, 2)
        ok = np.hypot(*(back - p).T) < 0.05
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ok &= d[:, 2] > MIN_COS_OFF_AXIS[model.kind]
    world = d @ rig.R  # camera -> world: R.T @ d for each row
    world[~ok] = np.nan
    out: FloatArray = world
    return out


def ground_hits(rig: CameraRig, px: npt.ArrayLike) -> FloatArray:
    """Plan points (N, 3) where rays through raw pixels (N, 2) meet z = 0; NaN rows for rays that
    miss the ground, leave the lens's field or hit it beyond ``MAX_RANGE_M``."""
    rays = pixel_rays(rig, px)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = -rig.centre[2] / rays[:, 2]
    s = np.where((rays[:, 2] < -1e-9) & (s * 1.0 < MAX_RANGE_M), s, np.nan)
    out: FloatArray = rig.centre[None, :] + s[:, None] * rays
    return out


def render_background(rig: CameraRig, plan: PlanImage, supersample: int = 3) -> U8:
    """The empty scene as the camera films it: (H, W, 3) BGR uint8 at the rig's image size.

    Each output pixel averages ``supersample``² rays (a box filter against aliasing of far
    markings); the plan is sampled bilinearly; sky above the horizon, haze with distance.
    """
    w, h = rig.image_size
    ss = max(int(supersample), 1)
    sub = (np.arange(ss) + 0.5) / ss
    us = (np.arange(w)[:, None] + sub[None, :]).ravel()
    vs = (np.arange(h)[:, None] + sub[None, :]).ravel()
    rows = []
    for v0 in range(0, vs.size, 240):
        vv = vs[v0 : v0 + 240]
        uu, vg = np.meshgrid(us, vv)
        px = np.column_stack([uu.ravel(), vg.ravel()])
        rays = pixel_rays(rig, px)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = -rig.centre[2] / rays[:, 2]
        hit = (rays[:, 2] < -1e-9) & (s < MAX_RANGE_M)
        pts = rig.centre[None, :2] + np.where(hit, s, 0.0)[:, None] * rays[:, :2]
        ppx = plan.plan_to_pixel(pts).astype(np.float32)
        shape = (vv.size, us.size)
        tex = (
            cv2.remap(
                plan.image,
                ppx[:, 0].reshape(shape),
                ppx[:, 1].reshape(shape),
                cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REPLICATE,
            )
            .reshape(-1, 3)
            .astype(np.float64)
        )
        dist = np.where(hit, s, MAX_RANGE_M)
        fog = (1.0 - np.exp(-dist / HAZE_M))[:, None]
        col = tex * (1 - fog) + HAZE * fog
        up = np.clip(np.nan_to_num(rays[:, 2], nan=0.0), 0.0, 1.0)[:, None] ** 0.5
        sky = SKY_HORIZON * (1 - up) + SKY_TOP * up
        col = np.where(hit[:, None], col, sky)
        col[np.isnan(rays[:, 0])] = 0.0
        rows.append(col.reshape((*shape, 3)))
    big = np.concatenate(rows, axis=0)
    small = big.reshape(h, ss, w, ss, 3).mean(axis=(1, 3))
    out: U8 = np.clip(small, 0, 255).astype(np.uint8)
    return out
