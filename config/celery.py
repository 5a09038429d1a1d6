"""The Celery application. Workers start with ``celery -A config.celery worker``."""

from __future__ import annotations

import logging
import os
from typing import Any

from celery import Celery
from celery.signals import worker_init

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
