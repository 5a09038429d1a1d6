"""How the analysis time of a study changes with 1 and 2 worker processes (real models, real decoding).

Each run starts from an empty database and media folder: the demo study (three clips of
768×576 real CCTV, 300 frames each), validated, then analysed with detection on every
``--stride``-th frame, by a real ``celery worker`` with ``--concurrency N``. Reported: wall time
of the analysis job and the speed-up of 2 processes over 1, measured in the same run.

    .venv/bin/python bench/analysis_workers.py [--stride 2] [--workers 1 2]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from workers import celery_worker  # bench/workers.py (bench/ is on the path when run as a script)

REPO = Path(__file__).resolve().parent.parent


def run_once(concurrency: int, stride: int) -> dict[str, float]:
    var_dir = tempfile.mkdtemp(prefix="bench-analysis-")
    env = {**os.environ, "APP_VAR_DIR": var_dir, "DJANGO_SETTINGS_MODULE": "config.settings"}
    driver = f"""
import time, django
django.setup()
from django.core.management import call_command
call_command("migrate", verbosity=0)
from django.db import transaction
from worker.demo import demo_load
from video_ingest.models import Study
from worker.analysis import analysis_start
from jobs.models import Job
result = demo_load()
Study.objects.filter(pk=result.study.pk).update(detection_stride={stride})
def wait(ids):
    while Job.objects.filter(pk__in=ids).exclude(state__in=["succeeded", "failed", "rejected"]).exists():
        time.sleep(0.2)
wait([j.pk for j in result.jobs])
start = time.monotonic()
with transaction.atomic():
    parent = analysis_start(study=Study.objects.get(pk=result.study.pk), user=None)
wait([parent.pk])
parent.refresh_from_db()
assert parent.state == "succeeded", parent.error
print("RESULT", time.monotonic() - start)
"""
    with celery_worker(env, concurrency):
        out = subprocess.run(
            [sys.executable, "-c", driver], cwd=REPO, env=env, capture_output=True, text=True, check=True
        ).stdout
    seconds = float(next(line for line in out.splitlines() if line.startswith("RESULT")).split()[1])
    return {"workers": concurrency, "seconds": seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--stride", type=int, default=2)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    results = [run_once(n, args.stride) for n in args.workers]
    base = results[0]["seconds"]
    print("| worker processes | analysis wall time (s) | speed-up |")
    print("| ---: | ---: | ---: |")
    for r in results:
        print(f"| {r['workers']} | {r['seconds']:.1f} | {base / r['seconds']:.2f} |")


if __name__ == "__main__":
    main()
