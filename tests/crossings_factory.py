"""An analysed study whose pedestrians cross the road on, near and away from the crosswalks of the harness's
site (``simulation.layout``), for the crossings' services, page and browser tests.

``crossing_study`` gives the study's site the harness's zones and stores a trajectories file (the only result
file the crossings need) of:

* tracks 1-3 on the West crosswalk (x = -12, two northbound, one southbound), track 1 after waiting 4 s at the
  kerb;
* track 4 near it (x = -15.5, northbound);
* tracks 5-7 mid-block at x = -25 (a hot spot of 3), track 8 diagonally through the intersection;
* track 9 along the sidewalk (no crossing), and car 20 driving east toward the West crosswalk.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from django.core.files.base import ContentFile

from calibration.services import zone_save
from conflicts.models import StudyResults
from simulation.layout import default_layout

HZ = 10.0


def walk(track_id: str, points: list[tuple[float, float]], t0: float = 0.0, wait_s: float = 0.0,
         speed: float = 1.4, cls: str = "person") -> pd.DataFrame:  # fmt: skip
    """A road user walking the polyline ``points`` at ``speed`` m/s from ``t0``, standing ``wait_s`` seconds at
    its second point; rows every 0.1 s with the trajectories file's columns."""
    xs, ys, vxs, vys = [], [], [], []
    pos = np.array(points[0], dtype=float)
    for k, target in enumerate(points[1:]):
        goal = np.array(target, dtype=float)
        d = goal - pos
        n = max(round(float(np.hypot(*d)) / (speed / HZ)), 1)
        for i in range(n):
            p = pos + d * i / n
            xs.append(p[0]), ys.append(p[1]), vxs.append(d[0] / n * HZ), vys.append(d[1] / n * HZ)
        pos = goal
        if k == 0 and wait_s:
            for _ in range(round(wait_s * HZ)):
                xs.append(pos[0]), ys.append(pos[1]), vxs.append(0.0), vys.append(0.0)
    xs.append(pos[0]), ys.append(pos[1]), vxs.append(vxs[-1]), vys.append(vys[-1])
    t = t0 + np.arange(len(xs)) / HZ
    vx, vy = np.array(vxs), np.array(vys)
    return pd.DataFrame({
        "track_id": track_id, "class": cls, "t": np.round(t, 3), "frame": np.rint(t * HZ).astype(int), "x": xs,
        "y": ys, "vx": vx, "vy": vy, "speed": np.hypot(vx, vy), "accel": 0.0,
        "heading_deg": np.degrees(np.arctan2(vy, vx)) % 360, "length": 0.6 if cls == "person" else 4.5,
        "width": 0.6 if cls == "person" else 1.8,
    })  # fmt: skip


def crossing_tracks(t0: float = 0.0) -> pd.DataFrame:
    """The tracks of the module docstring, starting at ``t0``."""
    parts = [
        walk("1", [(-20.0, -9.0), (-12.0, -8.5), (-12.0, 12.0)], t0, wait_s=4.0),
        walk("2", [(-12.5, -12.0), (-12.5, 12.0)], t0 + 20),
        walk("3", [(-11.5, 12.0), (-11.5, -12.0)], t0 + 40),
        walk("4", [(-15.5, -10.0), (-15.5, 10.0)], t0 + 60),
        *[walk(str(5 + k), [(-25.0 + 0.4 * k, -10.0), (-25.0 + 0.4 * k, 10.0)], t0 + 80 + 20 * k) for k in range(3)],
        walk("8", [(-9.0, -9.0), (9.0, 9.0)], t0 + 140),
        walk("9", [(-40.0, -9.0), (-9.5, -9.0)], t0 + 160),
        walk("20", [(-60.0, -1.75), (30.0, -1.75)], t0, speed=10.0, cls="car"),
    ]
    return pd.concat(parts, ignore_index=True)


def harness_zones(site) -> None:
    """Give ``site`` the harness's zones (crosswalks, approaches, sidewalks, the intersection)."""
    for z in default_layout().zones:
        zone_save(site=site, name=z["name"], kind=z["kind"], polygon=z["polygon"])


def crossing_study(study, *, t0: float = 0.0, zones: bool = True) -> StudyResults:
    """Store the tracks of :func:`crossing_tracks` as ``study``'s analysis (module docstring)."""
    if zones and not study.site.zones.exists():
        harness_zones(study.site)
    results = StudyResults.objects.create(study=study)
    text = crossing_tracks(t0).to_csv(index=False).encode()
    results.trajectories.save("trajectories.csv", ContentFile(text), save=True)
    return results
