"""Wall-clock time per stage, accumulated over many frames (for progress logs and the benchmark)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class StageTimer:
    """Seconds and call counts per stage name (``decode``, ``preprocess``, ``model:<name>``, …).

    ``clock`` is wall time by default; ``time.thread_time`` measures CPU time of the calling
    thread instead (what a stage costs on a shared, busy machine, when onnxruntime runs in that
    thread, i.e. with one intra-op thread).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}

    def add(self, stage: str, seconds: float) -> None:
        self.seconds[stage] = self.seconds.get(stage, 0.0) + seconds
        self.calls[stage] = self.calls.get(stage, 0) + 1

    @contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        start = self.clock()
        try:
            yield
        finally:
            self.add(stage, self.clock() - start)

    def reset(self) -> None:
        self.seconds.clear()
        self.calls.clear()
