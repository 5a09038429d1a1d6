"""Load times of the review and reporting pages on a large study (10,000 road users, 2,000 conflicts).

Builds a throw-away SQLite database and media folder (a temporary ``APP_VAR_DIR``; the real
database and media are never touched), one site with a plan image, and one study whose analysis
has ``--tracks`` road users moving in straight lines at ``--hz`` over ``--hours`` (pedestrians
15 ± 5 s, vehicles 8 ± 3 s in view: about 1.1 million time steps, a ~100 MB trajectories CSV),
``--conflicts`` conflicts (each between a pedestrian and a car present at the same time), a TTC
curves file for every conflict and a conflicts file with the extra columns.

Then it times each page through Django's test client — the whole request: middleware, team-
scoped selectors, figures, template or JSON — once cold (the first request after the analysis:
the overview data builds the trajectories cache from the CSV) and ``--repeat`` times warm (best
and median). ``--browser`` also times Chromium (Debian's, via Playwright) against a live server,
from navigation until the plot reports it has drawn (``data-ready``), first with an empty browser
cache and no server-side cache (the first visit after an analysis: plotly.min.js downloaded, the
trajectories cache built), then again with both warm, and counts the bytes each visit transferred
(``tests/browser/transfer.py``: what DevTools shows as "transferred"; what came from the cache is 0).

    .venv/bin/python bench/pages.py [--tracks 10000] [--conflicts 2000] [--hours 8] [--hz 10]
        [--repeat 5] [--browser] [--seed 1]
"""

from __future__ import annotations

import argparse
import datetime as dt
import io
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
VAR_DIR = Path(tempfile.mkdtemp(prefix="bench-pages-"))
os.environ["APP_VAR_DIR"] = str(VAR_DIR)
for name in ("DATABASE_URL", "MEDIA_STORAGE", "MEDIA_ROOT", "DJANGO_TEST_DB"):
    os.environ.pop(name, None)
os.environ["DJANGO_SETTINGS_MODULE"] = "config.settings_test"
PASSWORD = "bench-pages-password"

SPEED = {"person": 1.3, "bicycle": 4.0, "car": 9.0, "motorcycle": 10.0, "bus": 7.0, "truck": 7.0}
SIZE = {
    "person": (0.6, 0.6),
    "bicycle": (1.8, 0.6),
    "car": (4.5, 1.8),
    "motorcycle": (2.2, 0.8),
    "bus": (12.0, 2.55),
    "truck": (10.0, 2.5),
}
OTHER_CLASSES = ["person"] * 35 + ["car"] * 50 + ["bicycle"] * 7 + ["truck"] * 4 + ["bus"] * 2 + ["motorcycle"] * 2


def scene(n_tracks: int, n_conflicts: int, hours: float, hz: float, rng: np.random.Generator):
    """(trajectories frame, track summaries, conflict rows, curves) of the synthetic study."""
    span = hours * 3600.0
    classes = np.array(rng.choice(OTHER_CLASSES, n_tracks), dtype=object)
    classes[0 : 2 * n_conflicts : 2], classes[1 : 2 * n_conflicts : 2] = "person", "car"
    t0 = rng.uniform(0, span - 30, n_tracks)
    meet = t0[0 : 2 * n_conflicts : 2] + 7.0
    t0[1 : 2 * n_conflicts : 2] = meet - 4.0  # the car arrives 4 s after it enters
    is_person = classes == "person"
    duration = np.where(is_person, rng.normal(15, 5, n_tracks), rng.normal(8, 3, n_tracks)).clip(3, 40)
    duration[: 2 * n_conflicts] = np.where(is_person[: 2 * n_conflicts], 14.0, 8.0)
    speed = np.array([SPEED[c] for c in classes]) * rng.uniform(0.8, 1.2, n_tracks)
    heading = rng.uniform(0, 2 * np.pi, n_tracks)
    heading[0 : 2 * n_conflicts : 2], heading[1 : 2 * n_conflicts : 2] = np.pi / 2, 0.0
    x0, y0 = rng.uniform(0, 60, n_tracks), rng.uniform(0, 45, n_tracks)
    x0[0 : 2 * n_conflicts : 2], y0[0 : 2 * n_conflicts : 2] = 30.0, 22.0 - 7.0 * speed[0 : 2 * n_conflicts : 2]
    x0[1 : 2 * n_conflicts : 2], y0[1 : 2 * n_conflicts : 2] = 30.0 - 4.0 * speed[1 : 2 * n_conflicts : 2], 22.0
    steps = (duration * hz).astype(np.int64) + 1
    starts = np.concatenate([[0], np.cumsum(steps)])
    track = np.repeat(np.arange(n_tracks), steps)
    local = (np.arange(starts[-1]) - starts[track]) / hz
    vx, vy = speed * np.cos(heading), speed * np.sin(heading)
    t = t0[track] + local
    sizes = np.array([SIZE[c] for c in classes])
    frame = pd.DataFrame(
        {
            "track_id": (track + 1).astype(str),
            "class": classes[track],
            "t": t.round(3),
            "frame": np.rint(t * hz).astype(np.int64),
            "x": (x0[track] + vx[track] * local).round(3),
            "y": (y0[track] + vy[track] * local).round(3),
            "vx": vx[track].round(3),
            "vy": vy[track].round(3),
            "speed": speed[track].round(3),
            "accel": 0.0,
            "heading_deg": np.degrees(heading[track]).round(2) % 360,
            "length": sizes[track, 0],
            "width": sizes[track, 1],
        }
    )
    tracks = [
        {
            "track_id": str(k + 1),
            "class": classes[k],
            "t_first": t0[k],
            "t_last": t0[k] + duration[k],
            "length_m": speed[k] * duration[k],
            "mean_speed": speed[k],
            "cameras": "cam1,cam2",
        }
        for k in range(n_tracks)
    ]
    severity = rng.choice(["serious", "conflict"], n_conflicts, p=[0.3, 0.7])
    ttc = np.where(severity == "serious", rng.uniform(0.3, 1.0, n_conflicts), rng.uniform(1.0, 1.5, n_conflicts))
    conflicts, curves = [], {}
    for i in range(n_conflicts):
        a, b = 2 * i + 1, 2 * i + 2
        cid = f"{a}-{b}-{int(np.rint(meet[i] * hz))}"
        conflicts.append(
            {
                "conflict_id": cid,
                "t_min_ttc": meet[i],
                "x": 30.0,
                "y": 22.0,
                "conflict_type": "pedestrian",
                "first_id": str(a),
                "second_id": str(b),
                "first_class": "person",
                "second_class": "car",
                "first_movement": "crossing",
                "second_movement": rng.choice(["through EB", "right turn from SB"]),
                "ttc": ttc[i],
                "pet": rng.uniform(0.5, 4.0),
                "max_s": speed[b - 1],
                "delta_s": speed[b - 1] - 1.3,
                "dr": -2.0,
                "max_d": -3.5,
                "severity": severity[i],
                "zone": rng.choice(["Crosswalk N", "Crosswalk E"]),
                "cameras": "cam1,cam2",
                "first_speed": speed[a - 1],
                "second_speed": speed[b - 1],
                "drac": 3.0,
            }
        )
        window = np.round(meet[i] + np.arange(-30, 31) / hz, 3)
        curves[cid] = {
            "t": window.tolist(),
            "ttc": (ttc[i] + np.abs(window - meet[i]) * 0.4).round(3).tolist(),
            "first_speed": [round(speed[a - 1], 3)] * len(window),
            "second_speed": (speed[b - 1] - 0.8 * np.clip(window - meet[i] + 1, 0, None)).round(3).tolist(),
        }
    return frame, tracks, conflicts, {"conflicts": curves}


def build(args: argparse.Namespace):
    import cv2
    from django.contrib.auth.models import User
    from django.core.files.base import ContentFile
    from django.core.management import call_command

    from accounts.services import team_create
    from calibration.services import site_create
    from conflicts.models import StudyResults
    from conflicts.services import results_store
    from core.measures import write_conflicts
    from video_ingest.services import study_create

    call_command("migrate", verbosity=0)
    user = User.objects.create_user(username="bench", password=PASSWORD)
    site = site_create(
        team=team_create(name="Bench", owner=user),
        name="Bench intersection",
        camera_names=["cam1", "cam2", "cam3"],
        created_by=user,
    )
    # Textured like a painted or photographed plan (the demo's is a 4.7 MB PNG): a flat one would hide its weight.
    plan = cv2.GaussianBlur((np.random.default_rng(7).random((900, 1200, 3)) * 60 + 140).astype(np.uint8), (3, 3), 0)
    site.plan_image.save("plan.png", ContentFile(cv2.imencode(".png", plan)[1].tobytes()), save=False)
    site.plan_pixel_to_plan = [[0.05, 0.0, 0.0], [0.0, -0.05, 45.0], [0.0, 0.0, 1.0]]
    site.save()
    study = study_create(
        site=site, name="Weekday", recorded_on=dt.date(2026, 3, 10), start_time=dt.time(7, 0), created_by=user
    )
    started = time.perf_counter()
    frame, tracks, conflicts, curves = scene(
        args.tracks, args.conflicts, args.hours, args.hz, np.random.default_rng(args.seed)
    )
    csv = frame.to_csv(index=False).encode()
    results_store(study=study, tracks=tracks, conflicts=conflicts)
    results = StudyResults.objects.create(study=study)
    results.trajectories.save("trajectories.csv", ContentFile(csv), save=False)
    buffer = io.StringIO()
    write_conflicts(pd.DataFrame(conflicts), buffer)
    results.conflicts_csv.save("conflicts.csv", ContentFile(buffer.getvalue().encode()), save=False)
    results.curves.save("curves.json", ContentFile(json.dumps(curves).encode()), save=False)
    results.save()
    print(
        f"built {args.tracks} road users ({len(frame):,} time steps, {len(csv) / 1e6:.0f} MB CSV) and "
        f"{args.conflicts} conflicts in {time.perf_counter() - started:.1f} s",
        file=sys.stderr,
    )
    return user, study, len(frame)


def timed(call: Callable[[], object]) -> tuple[float, object]:
    start = time.perf_counter()
    value = call()
    return time.perf_counter() - start, value


def bench_client(user, study, repeat: int) -> list[tuple[str, float, float, float, int]]:
    from django.test import Client

    from conflicts.models import Conflict

    client = Client()
    client.force_login(user)
    conflict = Conflict.objects.filter(study=study).order_by("t_min_ttc")[1000]
    pages = [
        ("conflict table, page 1", f"/studies/{study.pk}/conflicts/"),
        (
            "conflict table, filtered + sorted, page 5",
            f"/studies/{study.pk}/conflicts/?severity=conflict&zone=Crosswalk+N&sort=-ttc&page=5",
        ),
        ("conflict table, evening peak", f"/studies/{study.pk}/conflicts/?period=evening+peak&per_page=200"),
        ("overview plan plot data (JSON)", f"/studies/{study.pk}/results/overview.json"),
        ("overview plan plot data (JSON, gzipped)", f"/studies/{study.pk}/results/overview.json", "gzip"),
        ("overview page (HTML + heat map)", f"/studies/{study.pk}/results/"),
        ("conflict page", f"/conflicts/{conflict.pk}/"),
        ("road-user page", f"/studies/{study.pk}/tracks/{conflict.first_id}/"),
        ("summary page", f"/studies/{study.pk}/summary/"),
        ("printable report (first 500 rows)", f"/studies/{study.pk}/report/?scope=not_rejected"),
        ("conflicts CSV (2,000 rows)", f"/studies/{study.pk}/conflicts.csv"),
    ]
    rows = []
    for name, url, *encoding in pages:

        def get(url: str = url, encoding: list[str] = encoding) -> bytes:
            response = client.get(url, headers={"accept-encoding": encoding[0]} if encoding else None)
            assert response.status_code == 200, (url, response.status_code)
            return b"".join(response.streaming_content) if response.streaming else response.content

        cold, body = timed(get)
        warm = [timed(get)[0] for _ in range(repeat)]
        rows.append((name, cold, min(warm), statistics.median(warm), len(body)))  # type: ignore[arg-type]
    seconds, response = timed(lambda: client.get(f"/studies/{study.pk}/traffic-intelligence.sqlite"))
    size = sum(len(chunk) for chunk in response.streaming_content)  # type: ignore[attr-defined]
    rows.append(("Traffic Intelligence SQLite (all road users)", seconds, seconds, seconds, size))
    return rows


def reset_server_caches() -> None:
    """Forget the trajectories cache and the parsed results files, as after a new analysis."""
    from conflicts import results_files

    results_files._STORES.clear()
    results_files._MEMO.clear()
    shutil.rmtree(VAR_DIR / "cache", ignore_errors=True)


def bench_browser(study) -> list[tuple[str, float, float, int, int]]:
    from django.contrib.staticfiles.handlers import StaticFilesHandler
    from django.test.testcases import LiveServerThread
    from playwright.sync_api import sync_playwright

    from conflicts.models import Conflict
    from tests.browser.conftest import CHROMIUM_FLAGS, chromium_path
    from tests.browser.transfer import Transfers

    server = LiveServerThread("localhost", StaticFilesHandler, port=0)
    server.daemon = True
    server.start()
    server.is_ready.wait()
    if server.error:
        raise server.error
    base = f"http://localhost:{server.port}"
    conflict = Conflict.objects.filter(study=study).order_by("t_min_ttc")[1000]
    pages = [
        ("conflict table", f"/studies/{study.pk}/conflicts/", "#conflict-table"),
        ("overview plan plot drawn", f"/studies/{study.pk}/results/", "#overview-plot[data-ready='1']"),
        ("conflict page plots drawn", f"/conflicts/{conflict.pk}/", "#replay-plot[data-ready='1']"),
    ]
    rows = []
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_FLAGS)
            context = browser.new_context(base_url=base, viewport={"width": 1400, "height": 1000})
            page = context.new_page()
            page.set_default_timeout(60_000)
            page.goto("/login/")
            page.fill("input[name=username]", "bench")
            page.fill("input[name=password]", PASSWORD)
            page.click("button[type=submit]")
            page.wait_for_url("**/")
            transfers = Transfers(page)
            for name, url, ready in pages:
                times, sizes = [], []
                transfers.clear_cache()
                reset_server_caches()
                for _ in range(2):  # nothing cached, then everything cached

                    def go(url: str = url, ready: str = ready, times: list[float] = times) -> None:
                        start = time.perf_counter()
                        page.goto(url)
                        page.wait_for_selector(ready)
                        times.append(time.perf_counter() - start)

                    sizes.append(transfers.visit(go, settle_ms=500))
                rows.append((name, times[0], times[1], sizes[0], sizes[1]))
            browser.close()
    finally:
        server.terminate()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tracks", type=int, default=10_000)
    parser.add_argument("--conflicts", type=int, default=2_000)
    parser.add_argument("--hours", type=float, default=8.0)
    parser.add_argument("--hz", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--browser", action="store_true", help="also time Chromium against a live server")
    args = parser.parse_args()
    import django
    from django.test.utils import setup_test_environment

    django.setup()
    setup_test_environment()  # the test client's host, as in the test suite
    try:
        user, study, steps = build(args)
        rows = bench_client(user, study, args.repeat)
        print(
            f"\n{args.tracks:,} road users, {steps:,} time steps, {args.conflicts:,} conflicts; Django test client, "
            f"warm = best / median of {args.repeat}\n"
        )
        print("| request | cold (s) | warm best (s) | warm median (s) | response |")
        print("| --- | ---: | ---: | ---: | ---: |")
        for name, cold, best, median, size in rows:
            print(f"| {name} | {cold:.3f} | {best:.3f} | {median:.3f} | {size / 1e6:.2f} MB |")
        if args.browser:
            print("\nChromium, navigation until drawn; bytes transferred (DevTools' count: headers and bodies)\n")
            print("| page | first visit, nothing cached (s) | again, caches warm (s) | first visit | again |")
            print("| --- | ---: | ---: | ---: | ---: |")
            for name, first, second, first_bytes, again_bytes in bench_browser(study):
                sizes = f"{first_bytes / 1e6:.2f} MB | {again_bytes / 1e6:.2f} MB"
                print(f"| {name} | {first:.2f} | {second:.2f} | {sizes} |")
    finally:
        shutil.rmtree(VAR_DIR, ignore_errors=True)


if __name__ == "__main__":
    main()
