"""The demo scene on video: road users of the harness filmed by three cameras, as real pixels.

:func:`render_scene` simulates a short scene with :func:`simulation.agents.simulate`, films
the painted plan (:mod:`.plan`) through each camera's lens (:mod:`.ground`), composites sprites of
real people and vehicles (:mod:`.sprites`) at every road user's true position at each camera's
own capture times, far to near, with the site's fixed obstacles, adds CCTV-like blur and noise,
and writes one XVID AVI per camera plus the site file, its plan image and the truth.

Distances in metres, times in seconds, pixels in the raw (distorted) image of each camera.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import pandas as pd

from core.classes import PERSON
from core.tracking.trajectories import write_trajectories

from ..agents import Population, simulate
from ..cameras import CameraRig, make_rig
from ..generate import site_dict, truth_frame
from ..layout import Layout, Obstacle, default_layout
from .ground import ground_hits, render_background
from .plan import PlanImage, paint_plan
from .sprites import SpriteBank, composite, load_bank, person_affine, vehicle_affine

FloatArray = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]

#: Metres walked per gait cycle (two steps) when choosing a sprite frame.
GAIT_CYCLE_M = 1.4
OBSTACLE_COLOURS = {"kiosk": (60, 90, 60), "cabinet": (120, 125, 128), "tree": (40, 60, 85)}


def demo_rigs(fps: float = 10.0) -> tuple[CameraRig, ...]:
    """The harness's three cameras (same poses, lenses and fields of view as
    :func:`simulation.cameras.default_rigs`) at the resolution the CPU models take without
    loss (CenterNet sees 512 px across anyway): cam1 and cam2 pinhole 960×540, cam3 fisheye 800×600;
    ``fps`` frames per second, clips starting 0, 0.37 and 1.02 s into the study, cam2's clock 20 ms off."""
    return (
        make_rig(
            "cam1",
            "pinhole",
            image_size=(960, 540),
            focal_px=575.0,
            dist=[-0.12, 0.02, 0.0, 0.0, 0.0],
            centre=[18.0, 16.0, 10.0],
            target=[-5.0, -4.0, 0.0],
            fps=fps,
            start_s=0.0,
        ),
        make_rig(
            "cam2",
            "pinhole",
            image_size=(960, 540),
            focal_px=540.0,
            dist=[-0.1, 0.015, 0.0, 0.0],
            centre=[-17.0, -16.0, 9.0],
            target=[5.0, 4.0, 0.0],
            fps=fps,
            start_s=0.37,
            clock_error_s=0.02,
        ),
        make_rig(
            "cam3",
            "fisheye",
            image_size=(800, 600),
            focal_px=294.0,
            dist=[0.02, -0.004, 0.0, 0.0],
            centre=[-4.0, 8.0, 10.0],
            target=[4.0, -4.0, 0.0],
            fps=fps,
            start_s=1.02,
        ),
    )


@dataclass(frozen=True)
class VideoSceneConfig:
    """What to simulate and how to film it.

    Attributes:
        seed: fixes the road users (and the noise of the pictures).
        duration_s: length of the study, seconds.
        vehicle_rate_per_lane, pedestrian_rate, group_mean: as :class:`simulation.generate.SceneConfig`.
        fps: camera frame rate.
        supersample: rays per output pixel along each axis for the background.
        blur_sigma_px: Gaussian blur of each frame, pixels (0: the XVID encoding softens enough; 0.7 px
            halved the recall of people under 40 px, docs/demo-scene.md).
        noise_sigma: sensor noise, grey levels.
    """

    seed: int = 22
    duration_s: float = 24.0
    vehicle_rate_per_lane: float = 0.05
    pedestrian_rate: float = 0.3
    group_mean: float = 1.5
    fps: float = 10.0
    supersample: int = 2
    blur_sigma_px: float = 0.0
    noise_sigma: float = 1.5
    sprite_dir: Path | None = field(default=None)


@dataclass(frozen=True, eq=False)
class States:
    """Road users on the simulation grid as dense arrays (steps K, users U).

    ``xy`` (K, U, 2) metres, ``heading`` (K, U) radians, ``walked`` (K, U) metres walked so far,
    ``present`` (K, U) bool.
    """

    fps: float
    xy: FloatArray
    heading: FloatArray
    walked: FloatArray
    present: npt.NDArray[np.bool_]

    @staticmethod
    def of(pop: Population) -> States:
        """Dense states of ``pop``."""
        n_k = int(pop.step.max()) + 1 if pop.step.size else 0
        n_u = pop.n_users
        xy = np.zeros((n_k, n_u, 2))
        hd = np.zeros((n_k, n_u))
        sp = np.zeros((n_k, n_u))
        present = np.zeros((n_k, n_u), bool)
        xy[pop.step, pop.user] = pop.xy
        hd[pop.step, pop.user] = pop.heading
        sp[pop.step, pop.user] = pop.speed
        present[pop.step, pop.user] = True
        walked = np.cumsum(sp / pop.fps, axis=0)
        return States(pop.fps, xy, hd, walked, present)

    def at(self, t: float) -> tuple[npt.NDArray[np.int64], FloatArray, FloatArray, FloatArray]:
        """Users present at time ``t`` (s) and their positions (N, 2), headings (N,) and distance
        walked (N,), interpolated linearly between simulation steps."""
        s = t * self.fps
        k = int(np.floor(s))
        if k < 0 or k + 1 >= self.present.shape[0]:
            return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0), np.zeros(0)
        a = s - k
        users = np.nonzero(self.present[k] & self.present[k + 1])[0]
        xy = self.xy[k, users] * (1 - a) + self.xy[k + 1, users] * a
        dh = np.angle(np.exp(1j * (self.heading[k + 1, users] - self.heading[k, users])))
        walked = self.walked[k, users] * (1 - a) + self.walked[k + 1, users] * a
        return users.astype(np.int64), xy, self.heading[k, users] + a * dh, walked


def _box_corners(xy: FloatArray, heading: float, dims: FloatArray) -> FloatArray:
    """(8, 3) corners of a box of ``dims`` (length, width, height) at ``xy`` (2,) facing ``heading``."""
    f = np.array([np.cos(heading), np.sin(heading)])
    left = np.array([-f[1], f[0]])
    out = []
    for z in (0.0, dims[2]):
        for sx, sy in ((0.5, 0.5), (0.5, -0.5), (-0.5, -0.5), (-0.5, 0.5)):
            p = xy + sx * dims[0] * f + sy * dims[1] * left
            out.append([p[0], p[1], z])
    return np.array(out)


def _edge_points(corners: FloatArray, face: list[int], n: int = 6) -> FloatArray:
    """(4 n, 3) points along the edges of a face (corner indices), so curved (fisheye) edges
    are drawn as curves."""
    pts: list[FloatArray] = []
    for i in range(4):
        a, b = corners[face[i]], corners[face[(i + 1) % 4]]
        pts.extend(a + (b - a) * s for s in np.linspace(0.0, 1.0, n, endpoint=False))
    return np.array(pts)


_FACES = ([0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7], [4, 5, 6, 7])


def draw_box(frame: U8, rig: CameraRig, corners: FloatArray, colour: tuple[int, int, int]) -> None:
    """Draw the faces of a box (8 corners (8, 3), :func:`_box_corners` order) that face the camera,
    flat-shaded (top brightest), into ``frame`` in place."""
    centre = corners.mean(axis=0)
    for idx, face in enumerate(_FACES):
        fc = corners[face].mean(axis=0)
        normal = fc - centre
        normal[2] = 1.0 if idx == 4 else 0.0
        if idx != 4:
            normal[:2] /= max(float(np.linalg.norm(normal[:2])), 1e-9)
        if normal @ (rig.centre - fc) <= 0:
            continue
        px, _ = rig.project(_edge_points(corners, face))
        if not np.all(np.isfinite(px)):
            continue
        shade = 1.15 if idx == 4 else 0.75 + 0.25 * abs(normal[0])
        col = tuple(int(min(255, c * shade)) for c in colour)
        cv2.fillPoly(frame, [np.round(px * 16).astype(np.int32)], col, lineType=cv2.LINE_AA, shift=4)


def _shadow(layer: npt.NDArray[np.float32], rig: CameraRig, ground: FloatArray) -> None:
    """Add a ground polygon (M, 2) of plan metres to the shadow ``layer`` (H, W)."""
    px, _ = rig.project(np.column_stack([ground, np.zeros(len(ground))]))
    if np.all(np.isfinite(px)):
        cv2.fillPoly(layer, [np.round(px * 16).astype(np.int32)], 1.0, lineType=cv2.LINE_AA, shift=4)


def render_frame(
    rig: CameraRig,
    background: U8,
    bank: SpriteBank,
    pop: Population,
    states: States,
    obstacles: tuple[Obstacle, ...],
    t: float,
    rng: np.random.Generator,
    config: VideoSceneConfig,
) -> U8:
    """One camera frame at common-clock time ``t``: (H, W, 3) BGR uint8."""
    frame = background.copy()
    users, xy, heading, walked = states.at(t)
    h, w = frame.shape[:2]
    shadow = np.zeros((h, w), np.float32)
    items: list[tuple[float, str, int]] = []
    for j, u in enumerate(users):
        dims = pop.dims[u]
        items.append((float(np.linalg.norm(np.array([*xy[j], dims[2] / 2]) - rig.centre)), "user", j))
        if pop.cls[u] == PERSON:
            ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
            _shadow(shadow, rig, xy[j] + 0.28 * np.column_stack([np.cos(ang), np.sin(ang)]))
        else:
            _shadow(shadow, rig, _box_corners(xy[j], float(heading[j]), dims * [1.05, 1.1, 1.0])[:4, :2])
    for k, ob in enumerate(obstacles):
        items.append((float(np.linalg.norm(np.array([*ob.centre, ob.size[2] / 2]) - rig.centre)), "obstacle", k))
    shadow = np.asarray(cv2.GaussianBlur(shadow, (0, 0), 2.0), np.float32)
    frame[:] = np.clip(frame * (1.0 - 0.4 * shadow[..., None]), 0, 255).astype(np.uint8)
    for _, kind, j in sorted(items, key=lambda it: -it[0]):
        if kind == "obstacle":
            ob = obstacles[j]
            dims = np.array(ob.size)
            draw_box(frame, rig, _box_corners(np.array(ob.centre), 0.0, dims), OBSTACLE_COLOURS.get(ob.name, (90,) * 3))
            continue
        u = int(users[j])
        dims = pop.dims[u]
        p = xy[j]
        if pop.cls[u] == PERSON:
            person = bank.people[u % len(bank.people)]
            n = len(person.frames)
            sprite = person.frames[int(walked[j] / GAIT_CYCLE_M * n) % n]
            pts, _ = rig.project(
                np.array(
                    [
                        [p[0], p[1], 0.0],
                        [p[0], p[1], dims[2]],
                        [p[0] + 0.5 * np.cos(heading[j]), p[1] + 0.5 * np.sin(heading[j]), 0.0],
                    ]
                )
            )
            if not np.all(np.isfinite(pts)):
                continue
            moving_right = (pts[2, 0] - pts[0, 0]) >= 0
            mirror = moving_right != (person.facing > 0)
            composite(frame, sprite, person_affine(sprite, pts[0], pts[1], mirror))
        else:
            corners = _box_corners(p, float(heading[j]), dims)
            cpx, _ = rig.project(corners)
            base, _ = rig.project(np.array([[p[0], p[1], 0.0], [p[0], p[1], dims[2]]]))
            if not (np.all(np.isfinite(cpx)) and np.all(np.isfinite(base))):
                continue
            to_cam = rig.centre[:2] - p
            cos_view = float(np.cos(heading[j]) * to_cam[0] + np.sin(heading[j]) * to_cam[1]) / max(
                float(np.linalg.norm(to_cam)), 1e-9
            )
            view = "front" if cos_view > 0.72 else "rear" if cos_view < -0.72 else "side"
            vehicle = bank.vehicle_for(view, u)
            front, _ = rig.project(
                np.array([[*(p + 0.5 * dims[0] * np.array([np.cos(heading[j]), np.sin(heading[j])])), 0.0]])
            )
            mirror = view == "side" and ((front[0, 0] - base[0, 0]) >= 0) != (vehicle.facing > 0)
            gain = 0.8 + 0.35 * ((u * 0.618) % 1.0)
            composite(frame, vehicle.image, vehicle_affine(vehicle.image, cpx, base[0], base[1], mirror), gain)
    return cctv(frame, rng, config)


def cctv(frame: U8, rng: np.random.Generator, config: VideoSceneConfig) -> U8:
    """Blur and sensor noise like a CCTV picture: (H, W, 3) BGR uint8 -> new array."""
    out = cv2.GaussianBlur(frame, (0, 0), config.blur_sigma_px) if config.blur_sigma_px > 0 else frame.copy()
    noise = rng.normal(0.0, config.noise_sigma, out.shape[:2])[..., None]
    res: U8 = np.clip(out.astype(np.float32) + noise, 0, 255).astype(np.uint8)
    return res


@dataclass(frozen=True, eq=False)
class RenderedScene:
    """What :func:`render_scene` wrote and what it filmed."""

    paths: dict[str, Path]
    rigs: tuple[CameraRig, ...]
    layout: Layout
    population: Population
    truth: pd.DataFrame
    site: dict[str, object]


def simulate_scene(config: VideoSceneConfig) -> Population:
    """The road users of the scene (deterministic by ``config.seed``)."""
    rng = np.random.default_rng(config.seed)
    return simulate(
        rng,
        duration_s=config.duration_s,
        fps=15.0,
        vehicle_rate_per_lane=config.vehicle_rate_per_lane,
        pedestrian_rate=config.pedestrian_rate,
        group_mean=config.group_mean,
        cyclist_share=0.0,
    )


#: The demo cameras look at the study area and this far beyond it; their regions of interest
#: stop there, as an engineer would draw them, so that queues far up an approach (where one
#: pixel is most of a metre and consecutive cars seem to touch) are not tracked at all.
ROI_MARGIN_M = 5.0


def study_area_roi(
    rig: CameraRig, area: FloatArray, margin_m: float = ROI_MARGIN_M, step_px: int = 4
) -> list[list[float]]:
    """The (M, 2) raw-pixel polygon of ``rig``'s frame whose ground lies in ``area`` grown by ``margin_m``.

    ``area`` is a convex (K, 2) plan polygon (metres). Every ``step_px``-th pixel's ray is met with
    the ground (:func:`.ground.ground_hits`, so the fisheye's curved edges come out right); the
    largest connected part of the frame that sees the grown area becomes the polygon.
    """
    w, h = rig.image_size
    us, vs = np.meshgrid(np.arange(0, w, step_px) + step_px / 2, np.arange(0, h, step_px) + step_px / 2)
    hits = ground_hits(rig, np.column_stack([us.ravel(), vs.ravel()]))[:, :2]
    centre = area.mean(axis=0)
    radius = np.linalg.norm(area - centre, axis=1).max()
    grown = centre + (area - centre) * (radius + margin_m * np.sqrt(2)) / radius
    inside = np.zeros(len(hits), bool)
    finite = np.all(np.isfinite(hits), axis=1)
    edges = np.roll(grown, -1, axis=0) - grown
    rel = hits[finite, None, :] - grown[None, :, :]
    cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
    inside[finite] = np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
    mask = inside.reshape(us.shape).astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return [[0.0, 0.0], [float(w), 0.0], [float(w), float(h)], [0.0, float(h)]]
    outline = cv2.approxPolyDP(max(contours, key=cv2.contourArea), 1.0, True).reshape(-1, 2).astype(np.float64)
    px = np.clip((outline + 0.5) * step_px, 0, [w, h])
    return [[round(float(x), 1), round(float(y), 1)] for x, y in px]


def render_scene(
    out_dir: Path,
    config: VideoSceneConfig | None = None,
    rigs: tuple[CameraRig, ...] | None = None,
    plan: PlanImage | None = None,
    *,
    reuse_clips: bool = False,
) -> RenderedScene:
    """Render the scene into ``out_dir``: ``<camera>.avi`` (XVID), ``site.json``, ``plan.png``,
    ``clips.json`` (each clip's file, offset and fps), ``truth.csv`` and ``frame_<camera>.png``
    (the middle frame of each clip). With ``reuse_clips``, clips already there are kept (the
    simulation is deterministic, so they show the same scene)."""
    cfg = config or VideoSceneConfig()
    cams = rigs or demo_rigs(cfg.fps)
    layout = default_layout()
    pop = simulate_scene(cfg)
    states = States.of(pop)
    bank = load_bank(cfg.sprite_dir) if cfg.sprite_dir else load_bank()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    site = site_dict(layout, cams, name="Demo intersection")
    for entry, rig in zip(site["cameras"], cams, strict=True):
        entry["roi"] = study_area_roi(rig, layout.study_area)
    paths = {"site": out / "site.json", "plan": out / "plan.png", "truth": out / "truth.csv"}
    todo = [r for r in cams if not (reuse_clips and (out / f"{r.name}.avi").exists())]
    if todo or not paths["plan"].exists():
        plan = plan or paint_plan()
        cv2.imwrite(str(paths["plan"]), plan.crop(40.0).image)
    for rig in cams:
        paths[rig.name] = out / f"{rig.name}.avi"
    for k, rig in enumerate(cams):
        if rig not in todo:
            continue
        assert plan is not None
        background = render_background(rig, plan, cfg.supersample)
        rng = np.random.default_rng([cfg.seed, 100 + k])
        n_frames = int(np.floor((cfg.duration_s - rig.start_s) * rig.fps - 1e-9))
        target = out / f"{rig.name}.avi"
        writer = cv2.VideoWriter(str(target), cv2.VideoWriter.fourcc(*"XVID"), rig.fps, rig.image_size)
        try:
            for f in range(n_frames):
                frame = render_frame(
                    rig, background, bank, pop, states, layout.obstacles, rig.start_s + f / rig.fps, rng, cfg
                )
                writer.write(frame)
                if f == n_frames // 2:
                    cv2.imwrite(str(out / f"frame_{rig.name}.png"), frame)
        finally:
            writer.release()
    paths["site"].write_text(json.dumps(site, indent=1))
    # The clips' offsets on the study clock, as a user would enter them after syncing (cam2's
    # residual 20 ms error included: its frames are really captured at start_s + frame / fps).
    clips = {
        r.name: {"file": f"{r.name}.avi", "start_offset_s": round(r.start_s + r.clock_error_s, 4), "fps": r.fps}
        for r in cams
    }
    paths["clips"] = out / "clips.json"
    paths["clips"].write_text(json.dumps(clips, indent=1))
    truth = truth_frame(pop)
    write_trajectories(truth, paths["truth"])
    return RenderedScene(paths, cams, layout, pop, truth, site)
