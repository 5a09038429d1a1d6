"""A real ``celery worker`` process runs the footage checks queued from the study page's action (issue 20)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tests.footage_factory import validated_clip
from video_ingest.footage import footage_checks_queue
from video_ingest.footage_models import ClipCheck

pytestmark = [pytest.mark.worker, pytest.mark.django_db(transaction=True)]


def test_the_worker_runs_the_queued_checks_of_a_study(celery_worker_process, study, owner, demo_clip: Path) -> None:
    clip = validated_clip(study, demo_clip, user=owner)
    assert footage_checks_queue(study=study) == [clip]
    deadline = time.monotonic() + 120
    check = ClipCheck.objects.get(clip=clip)
    while check.state in (ClipCheck.State.QUEUED, ClipCheck.State.RUNNING) and time.monotonic() < deadline:
        time.sleep(0.5)
        check.refresh_from_db()
    assert check.state == ClipCheck.State.DONE, check.error
    assert check.motion["verdict"] == "still" and check.usable_s == pytest.approx(30.0)
    assert "video_ingest.footage_check" in celery_worker_process.log_path.read_text()
