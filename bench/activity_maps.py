"""Open time of a site's pedestrian activity map over many studies (issue 19: < 2 s for 30 studies × 1 hour).

Builds a throw-away SQLite database and media folder (a temporary ``APP_VAR_DIR``; the real ones are never
touched), one site and ``--studies`` studies. Each study's results name a trajectories file that does not
exist, and its **activity summary is synthetic**: ``core.behaviour.activity.summarise`` over ``--pedestrians``
made-up pedestrians per hour (each walks one of four crosswalks or along a sidewalk at 1.0-1.6 m/s for
40 m, a third of them waiting 5-40 s at the kerb first; 10 Hz steps), stored where the app keeps it
(``conflicts.activity_files.activity_name``). The page must not need the trajectories (a missing summary
would be computed from them, and the request would fail).

Then it times ``/sites/<id>/activity/`` through Django's test client — the whole request: the team-scoped
site, the 30 summaries read from media storage and added, the fields, the figure, the template — once cold
and ``--repeat`` times warm (best and median; the in-process memo keeps 16 files, so a 30-study site reads
most of them again each time).

    .venv/bin/python bench/activity_maps.py [--studies 30] [--hours 1] [--pedestrians 600] [--repeat 5]
"""

from __future__ import annotations

import argparse
import datetime as dt
import io
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from page_timing import timed_get

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
VAR_DIR = Path(tempfile.mkdtemp(prefix="bench-activity-"))
os.environ["APP_VAR_DIR"] = str(VAR_DIR)
for name in ("DATABASE_URL", "MEDIA_STORAGE", "MEDIA_ROOT", "DJANGO_TEST_DB"):
    os.environ.pop(name, None)
os.environ["DJANGO_SETTINGS_MODULE"] = "config.settings_test"


def synthetic_steps(rng: np.random.Generator, pedestrians: int, hz: float = 10.0) -> tuple[np.ndarray, ...]:
    """(N,) x, y, vx, vy of ``pedestrians`` made-up walks (see the module docstring)."""
    parts = []
    for _ in range(pedestrians):
        leg = int(rng.integers(5))
        speed = rng.uniform(1.0, 1.6)
        wait = rng.uniform(5, 40) if rng.random() < 1 / 3 else 0.0
        s = np.arange(0.0, 40.0, speed / hz)
        sign = 1 if rng.random() < 0.5 else -1
        offset = rng.normal(0, 0.6)
        if leg < 4:  # across a crosswalk at x or y = ±12 m
            along, at = sign * (s - 20.0), (12.0 if leg % 2 else -12.0) + offset
            x, y = (np.full_like(s, at), along) if leg < 2 else (along, np.full_like(s, at))
            vx, vy = (np.zeros_like(s), np.full_like(s, sign * speed)) if leg < 2 else (
                np.full_like(s, sign * speed), np.zeros_like(s))  # fmt: skip
        else:  # along the north sidewalk
            x, y = sign * (s - 20.0), np.full_like(s, 16.0 + offset)
            vx, vy = np.full_like(s, sign * speed), np.zeros_like(s)
        n_wait = int(wait * hz)
        parts.append((np.r_[np.full(n_wait, x[0]), x], np.r_[np.full(n_wait, y[0]), y],
                      np.r_[np.zeros(n_wait), vx], np.r_[np.zeros(n_wait), vy]))  # fmt: skip
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(4))


def build(args: argparse.Namespace):
    from django.contrib.auth.models import User
    from django.core.files.base import ContentFile
    from django.core.files.storage import default_storage
    from django.core.management import call_command

    from accounts.services import team_create
    from calibration.services import site_create
    from conflicts.activity_files import activity_name
    from conflicts.models import StudyResults
    from core.behaviour.activity import summarise
    from video_ingest.services import study_create

    call_command("migrate", verbosity=0)
    rng = np.random.default_rng(args.seed)
    user = User.objects.create_user(username="bench", password="bench-activity-password")
    site = site_create(team=team_create(name="Bench", owner=user), name="Bench intersection",
                       camera_names=["cam1"], created_by=user)  # fmt: skip
    started, steps = time.perf_counter(), 0
    for k in range(args.studies):
        study = study_create(site=site, name=f"Study {k + 1:02d}", recorded_on=dt.date(2026, 3, 2) + dt.timedelta(k),
                             start_time=dt.time(7, 0), created_by=user)  # fmt: skip
        results = StudyResults.objects.create(study=study, tracking_fingerprint="bench")
        results.trajectories.name = f"studies/{study.pk}/results/trajectories.csv"  # never written
        results.save()
        x, y, vx, vy = synthetic_steps(rng, int(args.pedestrians * args.hours))
        steps += x.size
        summary = summarise(x, y, vx, vy, dt=0.1, seconds=3600.0 * args.hours)
        buffer = io.BytesIO()
        summary.save(buffer)
        default_storage.save(activity_name(results), ContentFile(buffer.getvalue()))
    print(f"built {args.studies} studies × {args.hours:g} h, {steps:,} pedestrian steps summarised, "
          f"in {time.perf_counter() - started:.1f} s", file=sys.stderr)  # fmt: skip
    return user, site


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--studies", type=int, default=30)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--pedestrians", type=int, default=600, help="per hour")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    import django
    from django.test.utils import setup_test_environment

    django.setup()
    setup_test_environment()
    try:
        from django.test import Client

        user, site = build(args)
        client = Client()
        client.force_login(user)
        url = f"/sites/{site.pk}/activity/"
        cold, body = timed_get(client, url)
        warm = [timed_get(client, url)[0] for _ in range(args.repeat)]
        assert f"All {args.studies} analysed".encode() in body
        print(
            f"\n{args.studies} studies × {args.hours:g} h; Django test client, warm = best / median of {args.repeat}\n"
        )
        print("| request | cold (s) | warm best (s) | warm median (s) | response |")
        print("| --- | ---: | ---: | ---: | ---: |")
        print(f"| site activity map | {cold:.3f} | {min(warm):.3f} | {statistics.median(warm):.3f} | "
              f"{len(body) / 1e3:.0f} kB |")  # fmt: skip
    finally:
        shutil.rmtree(VAR_DIR, ignore_errors=True)


if __name__ == "__main__":
    main()
