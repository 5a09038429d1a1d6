"""The jobs app's hooks: the signal a finished job sends, and the worker's recovery of stalled jobs.

``job_finished`` lets the layer above (``worker.analysis``) move an analysis on when one of its stage jobs
ends, without this app importing it. The recovery loop runs in every Celery worker's main process
(connected to Celery's ``worker_ready``; see :func:`jobs.services.jobs_recover_stalled`).
"""

from __future__ import annotations

import logging
import threading

from celery.signals import worker_ready, worker_shutdown
from django.dispatch import Signal

log = logging.getLogger(__name__)

#: Sent by :func:`jobs.runner.run_job` after it records a job's outcome; ``job`` is the Job row as it started.
job_finished = Signal()

_recovery_stop = threading.Event()


@worker_ready.connect
def start_job_recovery(**_kwargs: object) -> None:
    """Each worker's main process queues again the jobs whose workers died (see jobs_recover_stalled)."""
    from django.conf import settings

    def loop() -> None:
        from django.db import connection

        from jobs.services import jobs_recover_stalled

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
