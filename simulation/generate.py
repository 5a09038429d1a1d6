"""Ground-truth scenes: site, per-camera detections and true trajectories, fixed by a seed.

``generate_scene(SceneConfig(seed=1, duration_s=60))`` simulates the road users
(:mod:`.agents`) at the intersection of :mod:`.layout`, films them with the cameras of
:mod:`.cameras` and a simulated detector (:mod:`.render`), and returns a :class:`Scene` with

* ``site``: a Site-file dict (design.md), cameras with K, dist, exact H and point pairs;
* ``detections``: the columnar :class:`~core.fusion.detections.DetectionTable` of all cameras;
* ``records(camera)``: the same detections as Detections-file dicts (one per camera frame);
* ``truth``: a DataFrame with the Trajectories-file columns, sampled on the common clock.

:func:`write_scene` writes ``site.json``, ``<camera>.jsonl`` and ``truth.csv``.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from core.classes import CLASSES
from core.fusion.detections import DetectionTable, concat_tables, ground_points, table_from_arrays
from core.tracking.trajectories import TRAJECTORY_COLUMNS, write_trajectories

from .agents import Population, simulate
from .cameras import CameraRig, default_rigs
from .layout import Layout, default_layout
from .render import DetectorModel, Rendered, render_camera
from .staging import ConflictStaging


@dataclass(frozen=True)
class SceneConfig:
    """What to simulate.

    Attributes:
        seed: fixes everything.
        duration_s: length of the study, seconds.
        fps: common-clock rate of the truth (the cameras run at their own ``fps``).
        vehicle_rate_per_lane: vehicle arrivals per second per approach lane (8 lanes).
        pedestrian_rate: pedestrian arrivals per second over the site.
        group_mean: mean size of a group of pedestrians walking together.
        cyclist_share: share of kerb-lane arrivals that are cyclists.
        detector: the simulated detector's quality.
        keep_keypoints: keep all 17 key points (needed for :meth:`Scene.records`).
        staged_conflicts: number of staged pedestrian near-misses (:mod:`.staging`); above 0 the
            vehicles are also courteous (yield to pedestrians and oncoming traffic) and a few make
            the staged mistakes below. 0 keeps the plain simulation, draw for draw.
        late_braker_share: with staging, the share of cars, trucks and buses that brake late
            behind their leader (rear-end near-misses).
        aggressive_turn_share: with staging, the share of left-turners that accept too short a
            gap in oncoming traffic (crossing near-misses).
    """

    seed: int = 0
    duration_s: float = 60.0
    fps: float = 15.0
    vehicle_rate_per_lane: float = 0.05
    pedestrian_rate: float = 0.25
    group_mean: float = 1.6
    cyclist_share: float = 0.08
    detector: DetectorModel = field(default_factory=DetectorModel)
    keep_keypoints: bool = True
    staged_conflicts: int = 0
    late_braker_share: float = 0.06
    aggressive_turn_share: float = 0.25


def congested(seed: int = 7, duration_s: float = 180.0, **overrides: Any) -> SceneConfig:
    """The congested scenario of docs/accuracy.md: queues on every approach, crowds at the kerbs
    (about 30 road users in the study area at a time, half of them pedestrians)."""
    params: dict[str, Any] = {"vehicle_rate_per_lane": 0.14, "pedestrian_rate": 0.45, "group_mean": 2.0}
    params.update(overrides)
    return SceneConfig(seed=seed, duration_s=duration_s, **params)


def conflict_scenario(
    seed: int = 21, duration_s: float = 180.0, staged_conflicts: int | None = None, **overrides: Any
) -> SceneConfig:
    """The congested scenario with staged conflicts (docs/measures.md): courteous traffic and, by
    default, one staged pedestrian near-miss per 12 s plus the staged rear-end and left-turn
    mistakes of :mod:`.behaviour`."""
    n = max(1, round(duration_s / 12.0)) if staged_conflicts is None else staged_conflicts
    return congested(seed=seed, duration_s=duration_s, staged_conflicts=n, **overrides)


@dataclass(frozen=True, eq=False)
class Scene:
    """A generated scene (see the module docstring); ``staged`` is the staging's design log
    (:meth:`.staging.ConflictStaging.events`, empty without staging)."""

    config: SceneConfig
    layout: Layout
    rigs: tuple[CameraRig, ...]
    population: Population
    rendered: dict[str, Rendered]
    site: dict[str, Any]
    detections: DetectionTable
    truth: pd.DataFrame
    staged: pd.DataFrame = field(
        default_factory=lambda: pd.DataFrame({"kind": [], "first_id": [], "second_id": [], "t": [], "design_s": []})
    )

    def records(self, camera: str) -> Iterator[dict[str, Any]]:
        """Detections-file dicts of ``camera``, one per frame, in order (needs key points)."""
        r = self.rendered[camera]
        if r.keypoints is None:
            raise ValueError("generate the scene with keep_keypoints=True to write records")
        bounds = np.searchsorted(r.obj_frame, r.frame, side="left")
        ends = np.searchsorted(r.obj_frame, r.frame, side="right")
        for f, t, a, b in zip(r.frame.tolist(), r.t.tolist(), bounds.tolist(), ends.tolist(), strict=True):
            objects = []
            for i in range(a, b):
                name = CLASSES[int(r.cls[i])]
                objects.append(
                    {
                        "class": name,
                        "score": round(float(r.score[i]), 3),
                        "box": [round(float(v), 2) for v in r.box[i]],
                        "keypoints": np.round(r.keypoints[i], 2).tolist() if name == "person" else None,
                    }
                )
            yield {"camera": camera, "frame": f, "t": round(t, 4), "objects": objects}


def truth_frame(pop: Population) -> pd.DataFrame:
    """The true trajectories as a Trajectories-file DataFrame (design.md columns).

    ``frame`` is the common-clock step, ``t = frame / fps``; ``accel`` is the time derivative of
    the speed; a pedestrian's ``length`` and ``width`` are the class's (:mod:`core.classes`).
    """
    if pop.user.size == 0:
        return pd.DataFrame({c: pd.Series(dtype=float) for c in TRAJECTORY_COLUMNS})
    accel = np.zeros_like(pop.speed)
    starts = np.r_[0, np.nonzero(np.diff(pop.user))[0] + 1, pop.user.size]
    for a, b in itertools.pairwise(starts):
        if b - a > 1:
            accel[a:b] = np.gradient(pop.speed[a:b], 1.0 / pop.fps)
    dims = pop.dims[pop.user]
    return pd.DataFrame(
        {
            "track_id": pop.user,
            "class": np.array(CLASSES, dtype=object)[pop.cls[pop.user]],
            "t": pop.step / pop.fps,
            "frame": pop.step,
            "x": pop.xy[:, 0],
            "y": pop.xy[:, 1],
            "vx": pop.speed * np.cos(pop.heading),
            "vy": pop.speed * np.sin(pop.heading),
            "speed": pop.speed,
            "accel": accel,
            "heading_deg": np.degrees(pop.heading) % 360.0,
            "length": dims[:, 0],
            "width": dims[:, 1],
        }
    )


def _table(rig: CameraRig, r: Rendered, source: str) -> DetectionTable:
    gp, from_ankles = ground_points(r.cls, r.box, r.ankles)
    return table_from_arrays(
        cameras=[rig.name],
        sources=[source],
        frame_camera=np.zeros(r.frame.size, np.int64),
        frame_number=r.frame,
        frame_t=r.t,
        frame_line=r.frame + 1,
        camera=np.zeros(r.cls.size, np.int64),
        frame=r.obj_frame,
        t=r.t[r.obj_frame],
        cls=r.cls,
        score=r.score,
        box=r.box,
        ground_px=gp,
        from_ankles=from_ankles,
    )


def site_dict(layout: Layout, rigs: tuple[CameraRig, ...], name: str = "Synthetic Square") -> dict[str, Any]:
    """Site-file dict (design.md) of the layout and cameras; landmarks on a 5 m grid."""
    g = np.arange(-30.0, 30.1, 5.0)
    landmarks = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    return {
        "name": name,
        "plan": {"image": "plan.png", "pixel_to_plan": [[0.05, 0.0, -40.0], [0.0, -0.05, 40.0], [0.0, 0.0, 1.0]]},
        "cameras": [rig.site_entry(landmarks) for rig in rigs],
        "zones": list(layout.zones),
    }


def scene_population(cfg: SceneConfig) -> tuple[Population, ConflictStaging | None]:
    """The road users of a scene, simulated but not filmed (deterministic by seed), and its staging (None without
    staged conflicts): what :func:`generate_scene` films, and what the checks on true trajectories use alone."""
    staging = None
    if cfg.staged_conflicts > 0:
        staging = ConflictStaging(
            cfg.seed,
            pedestrian_events=cfg.staged_conflicts,
            late_braker_share=cfg.late_braker_share,
            aggressive_turn_share=cfg.aggressive_turn_share,
        )
    pop = simulate(
        np.random.default_rng(cfg.seed),
        duration_s=cfg.duration_s,
        fps=cfg.fps,
        vehicle_rate_per_lane=cfg.vehicle_rate_per_lane,
        cyclist_share=cfg.cyclist_share,
        pedestrian_rate=cfg.pedestrian_rate,
        group_mean=cfg.group_mean,
        staging=staging,
    )
    return pop, staging


def generate_scene(config: SceneConfig | None = None, rigs: tuple[CameraRig, ...] | None = None) -> Scene:
    """Simulate, film and detect a scene (see the module docstring); deterministic by seed."""
    cfg = config or SceneConfig()
    pop, staging = scene_population(cfg)
    staged = _in_study(staging.events(), cfg.duration_s) if staging is not None else None
    return film(cfg, default_layout(), rigs or default_rigs(), pop, staged)


def film(
    cfg: SceneConfig,
    layout: Layout,
    cams: tuple[CameraRig, ...],
    pop: Population,
    staged: pd.DataFrame | None = None,
) -> Scene:
    """The :class:`Scene` of a simulated population ``pop``: every camera of ``cams`` films it and its
    detector (``cfg.detector``, seeded by ``cfg.seed`` and the camera) reports it over ``cfg.duration_s``."""
    rendered = {}
    tables = []
    for k, rig in enumerate(cams):
        cam_rng = np.random.default_rng([cfg.seed, k + 1])
        r = render_camera(
            rig,
            pop,
            layout.obstacles,
            cfg.detector,
            cam_rng,
            duration_s=cfg.duration_s,
            keep_keypoints=cfg.keep_keypoints,
        )
        rendered[rig.name] = r
        tables.append(_table(rig, r, f"{rig.name}.jsonl"))
    return Scene(
        config=cfg,
        layout=layout,
        rigs=cams,
        population=pop,
        rendered=rendered,
        site=site_dict(layout, cams),
        detections=concat_tables(tables),
        truth=truth_frame(pop),
        **({"staged": staged} if staged is not None else {}),
    )


def _in_study(events: pd.DataFrame, duration_s: float) -> pd.DataFrame:
    """Staged events of the study period (the warm-up's are dropped)."""
    return events[(events["t"] >= 0.0) & (events["t"] < duration_s)].reset_index(drop=True)


def write_scene(scene: Scene, out_dir: str | Path) -> dict[str, Path]:
    """Write ``site.json``, one ``<camera>.jsonl`` per camera and ``truth.csv`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"site": out / "site.json", "truth": out / "truth.csv"}
    paths["site"].write_text(json.dumps(scene.site, indent=1))
    for rig in scene.rigs:
        p = out / f"{rig.name}.jsonl"
        with p.open("w") as fh:
            for rec in scene.records(rig.name):
                fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
        paths[rig.name] = p
    write_trajectories(scene.truth, paths["truth"])
    return paths
