"""Shared fixtures: named users in two teams, real media files, and a real Celery worker.

The people: ``owner`` and ``teammate`` are in team "North"; ``outsider`` is in team "South"
and must never see North's sites, studies, clips, jobs or files.
"""

from __future__ import annotations

import datetime as dt
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DEMO_CLIP = REPO / "demo" / "assets" / "vtest-30s.avi"
OPENCV_DATA = Path("/usr/share/doc/opencv-doc/examples/data")
PASSWORD = "correct-horse-battery"


@pytest.fixture(scope="session", autouse=True)
def session_var_dir() -> Iterator[Path]:
    """The session's own folder (config/settings_test.py): removed when the session ends."""
    from django.conf import settings

    var_dir = Path(settings.VAR_DIR)
    Path(settings.MEDIA_ROOT).mkdir(parents=True, exist_ok=True)
    yield var_dir
    if var_dir.name.startswith("conflicts-test-"):
        shutil.rmtree(var_dir, ignore_errors=True)


@pytest.fixture(autouse=True)
def isolated_media(request, settings, tmp_path):
    """Each in-process test gets its own media folder, so file assertions see only its files.

    Tests marked ``worker`` or ``browser`` keep the session's folder: the worker process,
    started once, reads and writes there.
    """
    if request.node.get_closest_marker("worker") or request.node.get_closest_marker("browser"):
        return
    settings.MEDIA_ROOT = tmp_path / "media"
    settings.UPLOAD_PARTIAL_DIR = tmp_path / "media" / "partial-uploads"


@pytest.fixture
def owner(django_user_model):
    return django_user_model.objects.create_user(username="olivia", password=PASSWORD)


@pytest.fixture
def teammate(django_user_model):
    return django_user_model.objects.create_user(username="tomas", password=PASSWORD)


@pytest.fixture
def outsider(django_user_model):
    return django_user_model.objects.create_user(username="uma", password=PASSWORD)


@pytest.fixture
def north_team(owner, teammate):
    from accounts.services import membership_add, team_create

    team = team_create(name="North", owner=owner)
    membership_add(team=team, user=teammate)
    return team


@pytest.fixture
def client_of(owner, north_team):
    """A test client logged in as ``owner``, a member of ``north_team`` (which owns the ``site`` fixtures)."""
    from django.test import Client

    client = Client()
    client.force_login(owner)
    return client


@pytest.fixture
def south_team(outsider):
    from accounts.services import team_create

    return team_create(name="South", owner=outsider)


@pytest.fixture
def site(north_team, owner):
    from calibration.services import site_create

    return site_create(team=north_team, name="Main & 1st", camera_names=["cam1", "cam2", "cam3"], created_by=owner)


@pytest.fixture
def study(site, owner):
    from video_ingest.services import study_create

    return study_create(
        site=site,
        name="Tuesday AM peak",
        recorded_on=dt.date(2026, 3, 10),
        start_time=dt.time(7, 30),
        created_by=owner,
    )


@pytest.fixture
def demo_clip() -> Path:
    """A real 30 s CCTV clip (768×576, 10 fps, 300 frames) committed with the repo."""
    return DEMO_CLIP


@pytest.fixture
def vtest_avi() -> Path:
    path = OPENCV_DATA / "vtest.avi"
    if not path.exists():
        pytest.skip("Debian package opencv-doc is not installed (apt-get install opencv-doc)")
    return path


@pytest.fixture
def truncated_clip(tmp_path: Path) -> Path:
    """The first half of the demo clip's bytes: opens, then stops decoding mid-way."""
    data = DEMO_CLIP.read_bytes()
    path = tmp_path / "cut-short.avi"
    path.write_bytes(data[: len(data) // 2])
    return path


@pytest.fixture
def text_as_mp4(tmp_path: Path) -> Path:
    path = tmp_path / "notes.mp4"
    path.write_text("These are my field notes, not a video.\n" * 20)
    return path


def _database_url_for_worker() -> str:
    from django.db import connection

    config = connection.settings_dict
    if config["ENGINE"].endswith("sqlite3"):
        return f"sqlite:///{Path(config['NAME']).resolve()}"
    return (
        f"postgresql://{config['USER']}:{config['PASSWORD']}@{config['HOST'] or 'localhost'}:"
        f"{config['PORT'] or 5432}/{config['NAME']}"
    )


def _purge_broker() -> None:
    from django.conf import settings

    from config.celery import app

    if settings.CELERY_BROKER_URL.startswith("filesystem://"):
        shutil.rmtree(settings.BROKER_DIR, ignore_errors=True)
        from config.celery import ensure_broker_folders

        ensure_broker_folders()
    else:
        app.control.purge()


class WorkerProcess:
    """A real ``celery worker`` subprocess on the test database and broker."""

    def __init__(self, log_path: Path, *, queues: str = "celery", env: dict[str, str] | None = None) -> None:
        environment = dict(os.environ)
        environment.update(
            DJANGO_SETTINGS_MODULE="config.settings_test",
            DATABASE_URL=_database_url_for_worker(),
            **(env or {}),
        )
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "celery",
                "-A",
                "config.celery",
                "worker",
                "--loglevel",
                "INFO",
                "--concurrency",
                "1",
                "--pool",
                "prefork",
                "--without-gossip",
                "--without-mingle",
                "--queues",
                queues,
                "--hostname",
                f"test-{uuid.uuid4().hex[:8]}@%h",
            ],
            cwd=REPO,
            env=environment,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group, so kill() takes the pool children too
        )

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"celery worker exited early:\n{self.log_path.read_text()}")
            if " ready." in self.log_path.read_text():
                return
            time.sleep(0.2)
        raise RuntimeError(f"celery worker not ready after {timeout_s} s:\n{self.log_path.read_text()}")

    def kill(self) -> None:
        """SIGKILL the worker and its pool processes at once, as a crashed machine would."""
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait()
        self._log.close()

    def stop(self) -> None:
        if self.process.poll() is not None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self._log.close()


@pytest.fixture(scope="session")
def celery_worker_process(django_db_setup, django_db_blocker, tmp_path_factory) -> Iterator[WorkerProcess]:
    """One real worker for the whole session; tests using it need ``django_db(transaction=True)``."""
    _purge_broker()
    worker = WorkerProcess(tmp_path_factory.mktemp("worker") / "worker.log")
    try:
        worker.wait_ready()
        yield worker
    finally:
        worker.stop()


def wait_for_job(job_id: int, timeout_s: float = 60.0):
    """Poll the Job row until the worker finishes it; returns the finished job."""
    from jobs.models import Job

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = Job.objects.get(pk=job_id)
        if job.is_finished:
            return job
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} still {Job.objects.get(pk=job_id).state} after {timeout_s} s")
