"""The Celery application. Workers start with ``celery -A config.celery worker``."""

from __future__ import annotations

import logging
import os
import threading
from typing import Any

from celery import Celery
from celery.signals import worker_init, worker_ready, worker_shutdown

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "config.settings")

app = Celery("conflicts")
app.config_from_object("django.conf:settings", namespace="CELERY")
app.autodiscover_tasks()


def ensure_broker_folders() -> None:
    """Create the filesystem broker's folders; kombu expects them to exist."""
    from django.conf import settings

    for folder in getattr(settings, "CELERY_BROKER_TRANSPORT_OPTIONS", {}).values():
        if isinstance(folder, str) and os.path.isabs(folder):
            os.makedirs(folder, exist_ok=True)


log = logging.getLogger(__name__)
_recovery_stop = threading.Event()


def perception_threads_for(concurrency: object, cores: int) -> int:
    """onnxruntime threads per worker process when ``PERCEPTION_THREADS=0``: the cores shared by the processes
    (``concurrency``; anything but a positive int, e.g. Celery's ``"auto"``, counts as one per core)."""
    processes = concurrency if isinstance(concurrency, int) and concurrency > 0 else cores
    return max(1, cores // processes)


@worker_init.connect
def share_cores_between_processes(sender: Any = None, **_kwargs: object) -> None:
    """``PERCEPTION_THREADS=0`` (the default): each of this worker's processes gets its share of the cores.

    ``celery worker --concurrency 2`` on 2 cores then runs 1 onnxruntime thread per process instead of 2
    each (4 threads on 2 cores): 20.8 against 19.3 camera-frames/s at 720p in the same run
    (docs/perception.md). The pool's processes are forked after this signal and inherit the value.
    """
    from django.conf import settings

    if settings.PERCEPTION_THREADS == 0:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        settings.PERCEPTION_THREADS = perception_threads_for(getattr(sender, "concurrency", None), cores)
        log.info("PERCEPTION_THREADS=0: %d onnxruntime thread(s) per worker process", settings.PERCEPTION_THREADS)


@worker_ready.connect
def start_job_recovery(**_kwargs: object) -> None:
    """Each worker's main process queues again the jobs whose workers died (see jobs_recover_stalled)."""
    from django.conf import settings

    def loop() -> None:
        from django.db import connection

        from worker.services import jobs_recover_stalled

        while True:
            try:
                recovered = jobs_recover_stalled()
                if recovered:
                    log.warning("queued again jobs whose worker stopped: %s", recovered)
            except Exception:  # the loop must survive a database hiccup
                log.exception("job recovery failed; trying again later")
            finally:
                connection.close()
            if _recovery_stop.wait(settings.JOB_RECOVERY_INTERVAL_SECONDS):
                return

    threading.Thread(target=loop, name="job-recovery", daemon=True).start()


@worker_shutdown.connect
def stop_job_recovery(**_kwargs: object) -> None:
    _recovery_stop.set()
