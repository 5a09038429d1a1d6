"""Cameras on poles with known intrinsics and poses, for ground-truth scenes.

World (plan) frame: metres, x east, y north, z up, ground z = 0. Camera frame: x right, y down,
z forward (OpenCV). ``R`` maps world to camera: ``X_cam = R (X - centre)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from core.geometry import CameraModel, GeometryError, distort_points

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Points closer to the image plane than this (cosine of the off-axis angle) are not imaged;
#: a fisheye images up to ~84 degrees off axis here, a pinhole only what lands in its frame.
MIN_COS_OFF_AXIS = {"pinhole": 0.2, "fisheye": 0.1}


def look_at(centre: npt.ArrayLike, target: npt.ArrayLike) -> FloatArray:
    """(3, 3) world -> camera rotation of a camera at ``centre`` looking at ``target``, no roll."""
    c = np.asarray(centre, np.float64)
    f = np.asarray(target, np.float64) - c
    f /= np.linalg.norm(f)
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(f, right)
    return np.vstack([right, down, f])


@dataclass(frozen=True, eq=False)
class CameraRig:
    """A camera of a synthetic site.

    Attributes:
        name: camera name in the Site and Detections files.
        model: lens model (pinhole or fisheye) with K, dist and image size.
        R: (3, 3) world -> camera rotation.
        centre: (3,) camera centre, plan metres (z = pole height).
        fps: frame rate.
        start_s: common-clock time of the camera's frame 0 (clips start at different moments, so
            frames of different cameras are not simultaneous: the sync offset).
        clock_error_s: error of the camera's time stamps after sync (added to ``t`` on output).
    """

    name: str
    model: CameraModel
    R: FloatArray
    centre: FloatArray
    fps: float = 15.0
    start_s: float = 0.0
    clock_error_s: float = 0.0

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` pixels."""
        return self.model.image_size

    def project(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """World points (..., 3) -> raw pixels (..., 2) and depth along the optical axis (...).

        Points behind the camera, or too far off axis for the lens, get NaN pixels.
        """
        p = np.asarray(points, np.float64)
        shape = p.shape[:-1]
        xc = (p.reshape(-1, 3) - self.centre) @ self.R.T
        depth = xc[:, 2]
        cos_off = depth / np.maximum(np.linalg.norm(xc, axis=1), 1e-12)
        ok = cos_off > MIN_COS_OFF_AXIS[self.model.kind]
        with np.errstate(divide="ignore", invalid="ignore"):
            norm = xc[:, :2] / depth[:, None]
        norm[~ok] = np.nan
        k = self.model.K
        und = np.column_stack([k[0, 0] * norm[:, 0] + k[0, 2], k[1, 1] * norm[:, 1] + k[1, 2]])
        raw = distort_points(self.model, und)
        return raw.reshape(*shape, 2), depth.reshape(shape)

    def homography(self) -> FloatArray:
        """(3, 3) undistorted pixels -> plan metres, unit Frobenius norm, ``w > 0`` in view."""
        t = -self.R @ self.centre
        g = self.model.K @ np.column_stack([self.R[:, 0], self.R[:, 1], t])
        h: FloatArray = np.asarray(np.linalg.inv(g), np.float64)
        h /= np.linalg.norm(h)
        # Sign: w = H[2] @ [u, v, 1] must be positive for the ground seen in front of the camera.
        ahead = self.centre[:2] + 5.0 * self.R[2, :2] / max(float(np.linalg.norm(self.R[2, :2])), 1e-9)
        px = g @ np.array([ahead[0], ahead[1], 1.0])
        if h[2] @ (px / px[2]) < 0:
            h = -h
        return h

    def visible_ground(self, plan: FloatArray, margin_px: float = 0.0) -> BoolArray:
        """(N,) bool: ground points (N, 2) that land inside the image."""
        raw, _ = self.project(np.column_stack([plan, np.zeros(len(plan))]))
        w, h = self.image_size
        with np.errstate(invalid="ignore"):
            out: BoolArray = (
                (raw[:, 0] >= margin_px)
                & (raw[:, 0] <= w - margin_px)
                & (raw[:, 1] >= margin_px)
                & (raw[:, 1] <= h - margin_px)
            )
        return out

    def site_entry(self, landmarks: FloatArray) -> dict[str, Any]:
        """This camera as a Site-file ``cameras`` entry (design.md), with exact point pairs.

        ``landmarks`` (N, 2) are ground points; those in view become ``point_pairs``.
        """
        seen = landmarks[self.visible_ground(landmarks, margin_px=20.0)]
        raw, _ = self.project(np.column_stack([seen, np.zeros(len(seen))]))
        w, h = self.image_size
        return {
            "name": self.name,
            "image_size": [w, h],
            "model": self.model.kind,
            "K": self.model.K.tolist(),
            "dist": self.model.dist.tolist(),
            "point_pairs": [
                {"image": [round(float(u), 3), round(float(v), 3)], "plan": [float(x), float(y)]}
                for (u, v), (x, y) in zip(raw, seen, strict=True)
            ],
            "H": self.homography().tolist(),
            "roi": [[0, 0], [w, 0], [w, h], [0, h]],
        }


def make_rig(
    name: str,
    kind: str,
    *,
    image_size: tuple[int, int],
    focal_px: float,
    dist: Sequence[float],
    centre: Sequence[float],
    target: Sequence[float],
    fps: float = 15.0,
    start_s: float = 0.0,
    clock_error_s: float = 0.0,
) -> CameraRig:
    """A :class:`CameraRig` from a few numbers (principal point at the image centre)."""
    w, h = image_size
    k = np.array([[focal_px, 0.0, w / 2.0], [0.0, focal_px, h / 2.0], [0.0, 0.0, 1.0]])
    try:
        model = CameraModel.create(kind, k, dist, image_size)
    except GeometryError as exc:
        raise ValueError(f"camera {name!r}: {exc.message}") from exc
    c = np.asarray(centre, np.float64)
    return CameraRig(
        name=name, model=model, R=look_at(c, target), centre=c, fps=fps, start_s=start_s, clock_error_s=clock_error_s
    )


def default_rigs() -> tuple[CameraRig, ...]:
    """Three cameras for the intersection of :mod:`.layout`.

    cam1 and cam2 are pinhole (1920x1080 and 1280x720) on 10 m and 9 m corner poles, looking
    across the intersection at each other; cam3 is a fisheye (1280x960) on a 10 m mast arm
    north-west of the centre, tilted steeply down. Each sees about 80 % of the study area; about
    90 % of it is seen by two or more. Their clips start 0, 0.37 and 1.02 s into the study
    (sub-frame phases of 0, 0.037 and 0.02 s at 15 fps), and cam2's clock is still 20 ms off
    after sync.
    """
    return (
        make_rig(
            "cam1",
            "pinhole",
            image_size=(1920, 1080),
            focal_px=1150.0,
            dist=[-0.12, 0.02, 0.0, 0.0, 0.0],
            centre=[18.0, 16.0, 10.0],
            target=[-5.0, -4.0, 0.0],
            start_s=0.0,
        ),
        make_rig(
            "cam2",
            "pinhole",
            image_size=(1280, 720),
            focal_px=720.0,
            dist=[-0.1, 0.015, 0.0, 0.0],
            centre=[-17.0, -16.0, 9.0],
            target=[5.0, 4.0, 0.0],
            start_s=0.37,
            clock_error_s=0.02,
        ),
        make_rig(
            "cam3",
            "fisheye",
            image_size=(1280, 960),
            focal_px=470.0,
            dist=[0.02, -0.004, 0.0, 0.0],
            centre=[-4.0, 8.0, 10.0],
            target=[4.0, -4.0, 0.0],
            start_s=1.02,
        ),
    )
