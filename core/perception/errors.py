"""Exceptions of the perception stage.

Each message says what is wrong and what to do, so a task can copy it onto the Job unchanged.
"""

from __future__ import annotations

from pathlib import Path


class PerceptionError(Exception):
    """Base class: anything the perception stage refuses to go on with."""


class ModelFileError(PerceptionError):
    """A model file (or its manifest entry) is missing, altered or unusable."""

    def __init__(self, path: Path | str, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class ClipError(PerceptionError):
    """A clip cannot be opened, stops decoding early, or changes frame size."""


class RoiError(PerceptionError):
    """A region of interest is malformed or lies (partly) outside the frame."""


class DetectionsFileError(PerceptionError):
    """A detections file (JSON Lines) is malformed; ``line`` is 1-based (0: the file as a whole)."""

    def __init__(self, path: Path | str, line: int, problem: str) -> None:
        self.path = Path(path)
        self.line = line
        self.problem = problem
        where = f"{self.path}:{line}" if line else str(self.path)
        super().__init__(f"{where}: {problem}")
