"""A small analysed study stored in the database and media, for the services, page and browser tests.

``build_results`` stores six road users moving in straight lines at 10 Hz, three conflicts at different
times of day, a TTC curves file for two of them, a conflicts file with the extra columns, and a plan image
with its scale; ``CID`` and ``NUMBER`` map the conflicts' numbers 1–3 to their stable ids and back.
"""

from __future__ import annotations

import datetime as dt
import json

import cv2
import numpy as np
import pandas as pd
from django.core.files.base import ContentFile

from calibration.services import zone_save
from conflicts.models import StudyResults
from conflicts.services import results_store
from core.measures import CONFLICT_COLUMNS
from tests.unit.measures.scenes import CAR, straight, ticks
from video_ingest.services import study_create

HZ = 10.0
PIXEL_TO_PLAN = [[0.1, 0.0, 0.0], [0.0, -0.1, 30.0], [0.0, 0.0, 1.0]]  # 400 × 300 px = 40 × 30 m, north up
# (track id, class, t0, duration, start x, y, velocity vx, vy): the study starts 07:30 on a Tuesday.
ROAD_USERS = [
    ("1", "person", 0.0, 14.0, 10.0, 2.0, 0.0, 1.4),
    ("2", "car", 3.0, 5.0, 0.0, 10.0, 8.0, 0.0),
    ("3", "car", 5400.0, 10.0, 38.0, 20.0, -3.0, 0.0),  # 09:00 → off-peak
    ("4", "bicycle", 5400.0, 10.0, 20.0, 2.0, 0.0, 2.5),
    ("5", "person", 34200.0, 10.0, 30.0, 5.0, 0.0, 1.2),  # 17:00 → evening peak
    ("6", "car", 34200.0, 8.0, 40.0, 12.0, -5.0, 0.0),
]
CONFLICTS = [
    # id (the measures': first-second-frame), t, first, second, type, severity, ttc, pet, zone, cameras
    ("1-2-70", 7.0, "1", "2", "pedestrian", "serious", 0.8, 1.2, "Crosswalk N", "cam1,cam2"),
    ("3-4-54050", 5405.0, "3", "4", "crossing", "conflict", 1.3, None, "", "cam3"),
    ("5-6-342050", 34205.0, "5", "6", "pedestrian", "conflict", 1.4, 2.5, "Crosswalk S", ""),
]
#: The scene's conflicts by their number in time order (1, 2, 3), for readable tests.
CID = {k + 1: row[0] for k, row in enumerate(CONFLICTS)}
NUMBER = {cid: k for k, cid in CID.items()}


def trajectories_frame(road_users=ROAD_USERS, *, cameras: bool = True) -> pd.DataFrame:
    parts = []
    for track_id, cls, t0, duration, x0, y0, vx, vy in road_users:
        t = t0 + np.arange(int(duration * HZ) + 1) / HZ
        size = (0.6, 0.6) if cls == "person" else (1.8, 0.6) if cls == "bicycle" else (4.5, 1.8)
        part = pd.DataFrame(
            {
                "track_id": track_id,
                "class": cls,
                "t": t,
                "frame": np.rint(t * HZ).astype(int),
                "x": x0 + vx * (t - t0),
                "y": y0 + vy * (t - t0),
                "vx": vx,
                "vy": vy,
                "speed": float(np.hypot(vx, vy)),
                "accel": 0.0,
                "heading_deg": float(np.degrees(np.arctan2(vy, vx)) % 360),
                "length": size[0],
                "width": size[1],
            }
        )
        if cameras:  # the first pedestrian is unseen between 5 and 6 s: a gap that tracking bridged
            part["cameras"] = np.where((t >= 5.0) & (t < 6.0), "", np.where(t < 5.0, "cam1;cam2", "cam2"))
            part.loc[part["cameras"] == "", "cameras"] = None
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _curve(t_min: float, ttc_min: float, first_speed: float, second_speed: float) -> dict[str, list]:
    t = np.round(t_min + np.arange(-30, 31) / HZ, 3)
    ttc: list[float | None] = [round(ttc_min + abs(v - t_min) * 0.5, 3) for v in t]
    ttc[0] = None  # no collision course at the very start
    return {
        "t": t.tolist(),
        "ttc": ttc,
        "first_speed": [first_speed] * len(t),
        "second_speed": [second_speed - 0.5 * max(0.0, v - t_min) for v in t],
    }


def plan_png() -> bytes:
    image = np.full((300, 400, 3), 200, dtype=np.uint8)
    cv2.rectangle(image, (0, 180), (400, 220), (90, 90, 90), -1)  # an east-west road at y = 8–12 m
    return cv2.imencode(".png", image)[1].tobytes()


#: With ``other_lists``: one flag that needs a look and one overlap, beside the three conflicts.
OTHER_LISTS = [
    ("1-2-80", 8.0, "needs_look", 0.6, "no camera saw the first road user (person 1) within 0.5 s of the minimum"),
    ("3-4-54090", 5409.0, "overlap", 0.0, "the footprints overlap (TTC 0): a collision or a tracking error"),
]


def build_results(
    study, *, curves: bool = True, cameras: bool = True, extra_conflicts: int = 0, other_lists: bool = False
) -> StudyResults:
    """Store the scene's tracks, conflicts and files for ``study`` (see the module docstring); ``other_lists``
    adds the flags of :data:`OTHER_LISTS` (on the needs-a-look and overlap lists, with their reasons)."""
    site = study.site
    site.plan_image.save("plan.png", ContentFile(plan_png()), save=False)
    site.plan_pixel_to_plan = PIXEL_TO_PLAN
    site.save()
    zone_save(site=site, name="Crosswalk N", kind="crosswalk", polygon=[[8, 0], [12, 0], [12, 20], [8, 20]])
    frame = trajectories_frame(cameras=cameras)
    tracks = [
        {
            "track_id": tid,
            "class": cls,
            "t_first": t0,
            "t_last": t0 + dur,
            "length_m": float(np.hypot(vx, vy) * dur),
            "mean_speed": float(np.hypot(vx, vy)),
            "cameras": "cam1,cam2" if tid == "1" else "cam3",
        }
        for tid, cls, t0, dur, _x, _y, vx, vy in ROAD_USERS
    ]
    classes = {r[0]: r[1] for r in ROAD_USERS}
    rows = [
        {
            "conflict_id": cid,
            "t_min_ttc": t,
            "x": 10.0 + t / 10000,
            "y": 10.0,
            "conflict_type": kind,
            "first_id": a,
            "second_id": b,
            "first_class": classes[a],
            "second_class": classes[b],
            "first_movement": "crossing",
            "second_movement": "through EB",
            "ttc": ttc,
            "pet": pet,
            "max_s": 8.0,
            "delta_s": 6.6,
            "dr": -2.0,
            "max_d": -3.0,
            "severity": severity,
            "zone": zone,
            "cameras": cams,
        }
        for cid, t, a, b, kind, severity, ttc, pet, zone, cams in CONFLICTS
    ]
    rows += [
        {
            **rows[0],
            "conflict_id": f"1-2-{200 + 10 * k}",
            "t_min_ttc": 20.0 + k,
            "ttc": 1.0 + (k % 5) / 10,
            "severity": "conflict" if k % 5 else "serious",
        }
        for k in range(extra_conflicts)
    ]
    listed = [
        {
            **rows[0 if listing == "needs_look" else 1],
            "conflict_id": cid,
            "t_min_ttc": t,
            "ttc": ttc,
            "severity": "serious",
            "listing": listing,
            "reason": reason,
        }
        for cid, t, listing, ttc, reason in (OTHER_LISTS if other_lists else [])
    ]
    results_store(study=study, tracks=tracks, conflicts=rows + listed)
    extras = pd.DataFrame(rows)[list(CONFLICT_COLUMNS[:-1])].assign(
        review_status="unreviewed",
        frame=[int(r["t_min_ttc"] * HZ) for r in rows],
        drac=3.1,
        first_speed=[1.4 if r["first_class"] == "person" else 3.0 for r in rows],
        second_speed=8.0,
        conflict_angle=90.0,
    )
    results = StudyResults.objects.create(study=study)
    results.trajectories.save("trajectories.csv", ContentFile(frame.to_csv(index=False).encode()), save=False)
    results.conflicts_csv.save("conflicts.csv", ContentFile(extras.to_csv(index=False).encode()), save=False)
    if curves:
        payload = {"conflicts": {CID[1]: _curve(7.0, 0.8, 1.4, 8.0), CID[3]: _curve(34205.0, 1.4, 1.2, 5.0)}}
        results.curves.save("curves.json", ContentFile(json.dumps(payload).encode()), save=False)
    results.save()
    return results


# --- Site movements: several analysed studies of one lane ------------------------------------------------


def eastbound_cars(first_id: int, n: int, seed: int) -> pd.DataFrame:
    """``n`` cars driving east in one lane (y = 0) at 10 m/s for 11 s from x = -10 m, 3 m apart, with 0.1 m
    lateral noise: one study's tracks of one movement (a movement needs three)."""
    rng = np.random.default_rng(seed)
    parts = []
    for k in range(n):
        part = straight(first_id + k, "car", at=(-10.0 + 3 * k, 0.0), velocity=(10.0, 0.0), t=ticks(0, 11), size=CAR)
        parts.append(part.assign(y=part["y"] + rng.normal(0, 0.1, len(part))))
    return pd.concat(parts, ignore_index=True)


def analysed_study(site, owner, name: str, frame: pd.DataFrame):
    """A study of ``site`` whose stored results hold ``frame`` as its trajectories file (nothing else yet)."""
    study = study_create(
        site=site, name=name, recorded_on=dt.date(2026, 3, 10), start_time=dt.time(7, 30), created_by=owner
    )
    results = StudyResults.objects.create(study=study, tracking_fingerprint=f"tracks-{name}")
    results.trajectories.save("trajectories.csv", ContentFile(frame.to_csv(index=False).encode()), save=True)
    return study
