"""PERCEPTION_THREADS=0: a Celery worker's processes share the machine's cores (config/celery.py)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from django.conf import settings
from django.test import override_settings

from config.celery import perception_threads_for, share_cores_between_processes


@pytest.mark.parametrize(
    ("concurrency", "cores", "threads"),
    [(1, 2, 2), (2, 2, 1), (3, 2, 1), (2, 8, 4), (3, 8, 2), ("auto", 8, 1), (None, 4, 1), (0, 4, 1)],
)
def test_each_process_gets_its_share_of_the_cores_and_at_least_one(concurrency, cores, threads) -> None:
    assert perception_threads_for(concurrency, cores) == threads


def test_the_worker_signal_sets_the_share_only_when_the_setting_is_0() -> None:
    with override_settings(PERCEPTION_THREADS=0):
        share_cores_between_processes(sender=SimpleNamespace(concurrency=64))  # more processes than any core count
        assert settings.PERCEPTION_THREADS == 1
    with override_settings(PERCEPTION_THREADS=3):
        share_cores_between_processes(sender=SimpleNamespace(concurrency=64))
        assert settings.PERCEPTION_THREADS == 3
