"""A real ``celery worker`` for the benchmarks: started in its own process group, stopped without hanging."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


@contextmanager
def celery_worker(env: dict[str, str], concurrency: int) -> Iterator[subprocess.Popen[bytes]]:
    """``celery -A config.celery worker --concurrency N`` with ``env`` for the duration of the block."""
    worker = subprocess.Popen(
        [sys.executable, "-m", "celery", "-A", "config.celery", "worker", "--concurrency", str(concurrency),
         "--loglevel", "WARNING", "--without-gossip", "--without-mingle"],
        cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        yield worker
    finally:
        # SIGTERM to the main process only: it stops its pool itself. A SIGTERM to the whole group kills idle
        # pool children that may hold the pool's queue lock, and the warm shutdown then waits for it forever
        # (README, "Stopping a worker").
        worker.terminate()
        try:
            worker.wait(timeout=60)
        except subprocess.TimeoutExpired:  # whatever the reason, a benchmark must not hang
            os.killpg(worker.pid, signal.SIGKILL)
            worker.wait()
