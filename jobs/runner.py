"""Run a job's service and record its outcome on the Job row.

Services take ``job`` and ``report`` and return ``JobOutcome``. An expected failure of the input
(a corrupt clip) is a ``rejected`` outcome with the message for the user; any exception is a
``failed`` job that the user can retry, with the traceback in the worker log.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from django.conf import settings
from django.db import connection
from django.utils import timezone

from jobs.models import Job
from jobs.services import ProgressReporter, job_finish, job_start

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JobOutcome:
    state: str  # Job.State.SUCCEEDED or Job.State.REJECTED
    message: str = ""
    stage: str = ""


Service = Callable[..., JobOutcome]


@contextmanager
def heartbeat(job_id: int) -> Iterator[None]:
    """Touch the job's heartbeat every JOB_HEARTBEAT_SECONDS while the body runs.

    A separate thread, so a long step with no progress to report (one big model call) still
    shows the job is alive; when the process is killed the beats stop and recovery takes over.
    """
    if connection.in_atomic_block:
        # Called inside a transaction (a test, or a command wrapped in atomic): the job row's
        # updates are not visible to other connections until it commits, and a second
        # connection's heartbeat would only wait on this one's lock. Nothing to beat for.
        yield
        return
    stop = threading.Event()

    def beat() -> None:
        try:
            while not stop.wait(settings.JOB_HEARTBEAT_SECONDS):
                Job.objects.filter(pk=job_id, state=Job.State.RUNNING).update(heartbeat_at=timezone.now())
        finally:
            connection.close()  # this thread's own connection

    thread = threading.Thread(target=beat, name=f"heartbeat-job-{job_id}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def run_job(*, job_id: int, service: Service) -> None:
    job = job_start(job_id=job_id)
    if job is None:
        log.info("job %s is finished, running elsewhere, or gone; nothing to do", job_id)
        return
    try:
        with heartbeat(job_id):
            outcome = service(job=job, make_reporter=lambda stages: ProgressReporter(job_id, stages))
    except Exception as exc:
        log.exception("job %s failed", job_id)
        job_finish(
            job_id=job_id,
            state=Job.State.FAILED,
            error=f"The worker hit an internal error ({type(exc).__name__}: {exc}). "
            "Press Retry; if it fails again, send this message to your administrator.",
        )
        _announce_finished(job)
        return
    job_finish(job_id=job_id, state=outcome.state, error=outcome.message, stage=outcome.stage)
    _announce_finished(job)


def _announce_finished(job: Job) -> None:
    """Tell the layers above that ``job`` ended (``worker.analysis`` moves its analysis on)."""
    from jobs.signals import job_finished

    job_finished.send(sender=Job, job=job)
