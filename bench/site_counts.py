"""Load time of a site's counts and rates page and its CSV over many studies (issue 18, item 5).

Target: the site-level counts and rate pages < 2 s for 30 studies × 1 hour at 10,000 road users each.

Builds a throw-away SQLite database (a temporary ``APP_VAR_DIR``; the real database and media are never
touched), one site with four approach zones and four crosswalks, and ``--studies`` studies of ``--hours`` each.
The studies are **synthetic rows written straight into the summary tables**, not analyses: per study,
``--road-users`` road users (75 % vehicles and cyclists on 4 approaches × 5 movements × 5 classes, 25 %
pedestrian crossings on 4 crosswalks × 3 directions) drawn into 15-minute intervals as the counts file's
rows (``StudyCountSummary`` / ``StudyCountRow``, as the measures stage stores them), and ``--conflicts``
conflict rows (``Conflict``, mixed types, severities, movements and review states). The results name a counts
file that does not exist: the page must not need it (a missing file would show as a study without counts).

The studies start at different times of day (``--starts spread``, the default: study ``k`` at 06:00 + ``5k mod
13`` hours, so the site's time of day spans 06:00–19:00 with two or three studies per hour; ``same``: all at
07:00, the layout before the time of day was on the page).

Then it times the page (``/sites/<id>/counts/``, with its time of day by the local clock in 15-minute intervals,
and again in 60-minute ones) and its two CSVs through Django's test client — the whole request: middleware,
team-scoped selectors, the three summary queries, the tables, the template — once cold (the first request) and
``--repeat`` times warm (best and median), and counts the queries of one request. A request whose URL this
version of the app does not have (the time-of-day CSV before it existed) is listed as such, so the same script
times an older checkout for a before/after in one run.

    .venv/bin/python bench/site_counts.py [--studies 30] [--hours 1] [--road-users 10000] [--conflicts 300]
        [--repeat 7] [--seed 1] [--starts spread|same]
"""

from __future__ import annotations

import argparse
import datetime as dt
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
VAR_DIR = Path(tempfile.mkdtemp(prefix="bench-site-counts-"))
os.environ["APP_VAR_DIR"] = str(VAR_DIR)
for name in ("DATABASE_URL", "MEDIA_STORAGE", "MEDIA_ROOT", "DJANGO_TEST_DB"):
    os.environ.pop(name, None)
os.environ["DJANGO_SETTINGS_MODULE"] = "config.settings_test"

APPROACHES = ("EB", "NB", "WB", "SB")
TURNS = ("left", "through", "right", "u-turn", "unassigned")
TURN_SHARE = (0.15, 0.6, 0.15, 0.02, 0.08)
CLASSES = ("car", "truck", "bus", "motorcycle", "bicycle")
CLASS_SHARE = (0.8, 0.07, 0.03, 0.03, 0.07)
CROSSWALKS = ("Crosswalk N", "Crosswalk E", "Crosswalk S", "Crosswalk W")
WALKS = ("NB", "SB", "unassigned")
TYPES = ("rear_end", "crossing", "left_turn", "pedestrian", "lane_change")
SEVERITY = ("serious", "conflict", "interaction")
REVIEW = ("unreviewed", "confirmed", "rejected")


def _series() -> list[tuple[str, str, str, float]]:
    """(approach, movement, class, share of the road users) of every series of the synthetic counts."""
    out = []
    for a in APPROACHES:
        for turn, t_share in zip(TURNS, TURN_SHARE, strict=True):
            for cls, c_share in zip(CLASSES, CLASS_SHARE, strict=True):
                out.append((a, turn, cls, 0.75 / len(APPROACHES) * t_share * c_share))
    for name in CROSSWALKS:
        for walk, share in zip(WALKS, (0.45, 0.45, 0.1), strict=True):
            out.append(("", f"crosswalk:{name}:{walk}", "person", 0.25 / len(CROSSWALKS) * share))
    return out


def build(args: argparse.Namespace):
    from django.contrib.auth.models import User
    from django.core.management import call_command

    from accounts.services import team_create
    from calibration.services import site_create, zone_save
    from conflicts.models import Conflict, StudyCountRow, StudyCountSummary, StudyResults
    from video_ingest.services import study_create

    call_command("migrate", verbosity=0)
    rng = np.random.default_rng(args.seed)
    user = User.objects.create_user(username="bench", password="bench-site-counts-password")
    site = site_create(team=team_create(name="Bench", owner=user), name="Bench intersection",
                       camera_names=["cam1"], created_by=user)  # fmt: skip
    for k, name in enumerate(CROSSWALKS):
        zone_save(site=site, name=name, kind="crosswalk", polygon=[[k, 0], [k + 1, 0], [k + 1, 1]])
    series = _series()
    shares = np.array([s[3] for s in series])
    n_intervals = round(args.hours * 4)
    started = time.perf_counter()
    for k in range(args.studies):
        start = dt.time(6 + 5 * k % 13, 0) if args.starts == "spread" else dt.time(7, 0)
        study = study_create(site=site, name=f"Study {k + 1:02d}", recorded_on=dt.date(2026, 3, 2) + dt.timedelta(k),
                             start_time=start, created_by=user)  # fmt: skip
        results = StudyResults.objects.create(study=study, tracking_fingerprint="bench")
        results.counts_csv.name = f"studies/{study.pk}/results/counts.csv"  # never written: the page must not read it
        results.save()
        summary = StudyCountSummary.objects.create(study=study, counts_file=results.counts_csv.name,
                                                   interval_s=900.0, observed_s=900.0 * n_intervals)  # fmt: skip
        per_interval = rng.multinomial(args.road_users, np.tile(shares / n_intervals, n_intervals))
        rows = [
            StudyCountRow(summary=summary, interval_start=900.0 * q, interval_s=900.0, approach=a, movement=m,
                          road_user_class=c, count=int(per_interval[q * len(series) + j]))
            for q in range(n_intervals) for j, (a, m, c, _) in enumerate(series)
        ]  # fmt: skip
        StudyCountRow.objects.bulk_create(rows, batch_size=2000)
        conflicts = []
        for n in range(args.conflicts):
            kind = TYPES[rng.integers(len(TYPES))]
            a, b = rng.choice(APPROACHES, 2)
            ped = kind == "pedestrian"
            conflicts.append(Conflict(
                study=study, conflict_id=f"{n}-{n + 1}-{n * 10}", t_min_ttc=float(rng.uniform(0, 3600 * args.hours)),
                x=float(rng.uniform(0, 40)), y=float(rng.uniform(0, 40)), conflict_type=kind, first_id=str(n),
                second_id=str(n + 1), first_class="person" if ped else "car", second_class="car",
                first_movement=f"walk {WALKS[rng.integers(2)]}" if ped else f"{a} {TURNS[rng.integers(3)]}, lane 1",
                second_movement=f"{b} {TURNS[rng.integers(3)]}", severity=SEVERITY[rng.integers(3)],
                zone=CROSSWALKS[rng.integers(len(CROSSWALKS))] if ped else "",
                review_status=REVIEW[rng.integers(3)],
            ))  # fmt: skip
        Conflict.objects.bulk_create(conflicts, batch_size=2000)
    print(
        f"built {args.studies} studies × {args.hours:g} h × {args.road_users:,} road users "
        f"({StudyCountRow.objects.count():,} count rows, {Conflict.objects.count():,} conflicts) "
        f"in {time.perf_counter() - started:.1f} s",
        file=sys.stderr,
    )
    return user, site


def _time_of_day_alone(site, repeat: int) -> None:
    """The page's time-of-day section alone (its table and figure from the tables the page reads), in-process."""
    try:
        from conflicts.exposure_plots import site_time_of_day_figure
        from conflicts.site_time_of_day import site_time_of_day
    except ImportError:  # a checkout from before the time of day
        return
    from conflicts.site_summaries import site_study_tables

    tables = site_study_tables(site=site)
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        clock = site_time_of_day(tables, minutes=15, min_rate_hours=1.0)
        site_time_of_day_figure(labels=clock.labels, table=clock.on_axis, interval_minutes=15)
        times.append(time.perf_counter() - start)
    print(f"\ntime-of-day section alone (15 min, {len(clock.rows)} clock intervals): best {min(times):.3f} s, "
          f"median {statistics.median(times):.3f} s of {repeat}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--studies", type=int, default=30)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--road-users", type=int, default=10_000)
    parser.add_argument("--conflicts", type=int, default=300, help="conflict rows per study")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--starts", choices=("spread", "same"), default="spread", help="the studies' start times")
    args = parser.parse_args()
    if round(args.hours * 4) < 1:
        parser.error("--hours must cover at least one 15-minute count interval (0.25 h)")
    import django
    from django.db import connection
    from django.test.utils import CaptureQueriesContext, setup_test_environment
    from django.urls import Resolver404, resolve

    django.setup()
    setup_test_environment()  # the test client's host, as in the test suite
    try:
        from django.test import Client

        user, site = build(args)
        client = Client()
        client.force_login(user)
        print(f"\n{args.studies} studies × {args.hours:g} h × {args.road_users:,} road users, {args.conflicts} "
              f"conflicts each; Django test client, warm = best / median of {args.repeat}\n")  # fmt: skip
        print("| request | cold (s) | warm best (s) | warm median (s) | queries | response |")
        print("| --- | ---: | ---: | ---: | ---: | ---: |")
        for name, url in (
            ("site counts and rates page", f"/sites/{site.pk}/counts/"),
            ("the same, confirmed only", f"/sites/{site.pk}/counts/?scope=confirmed"),
            ("the same, time of day in 60-minute intervals", f"/sites/{site.pk}/counts/?interval=60"),
            ("site counts CSV", f"/sites/{site.pk}/counts.csv"),
            ("site time-of-day CSV", f"/sites/{site.pk}/time-of-day.csv"),
        ):
            try:
                resolve(url.partition("?")[0])
            except Resolver404:
                print(f"| {name} | – | – | – | – | not in this version |")
                continue
            cold, body = timed_get(client, url)
            warm = [timed_get(client, url)[0] for _ in range(args.repeat)]
            with CaptureQueriesContext(connection) as queries:
                timed_get(client, url)
            assert b"no counts:" not in body, "a study was read without its summary"
            print(f"| {name} | {cold:.3f} | {min(warm):.3f} | {statistics.median(warm):.3f} | {len(queries)} | "
                  f"{len(body) / 1e3:.0f} kB |")  # fmt: skip
        _time_of_day_alone(site, args.repeat)
    finally:
        shutil.rmtree(VAR_DIR, ignore_errors=True)


if __name__ == "__main__":
    main()
