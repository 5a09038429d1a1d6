"""Exceptions of the perception stage.

Each message says what is wrong and what to do, so a task can copy it onto the Job unchanged. They are
:class:`core.problems.CoreError` subclasses (the core's one failure convention), with one problem whose
code names the class (``"clip"``, ``"model_file"``, ...).
"""

from __future__ import annotations

from pathlib import Path

from ..problems import CoreError, Problem


class PerceptionError(CoreError):
    """Base class: anything the perception stage refuses to go on with."""

    #: The code of the error's one problem.
    kind = "perception"

    def __init__(self, message: str) -> None:
        super().__init__([Problem(self.kind, message)])


class ModelFileError(PerceptionError):
    """A model file (or its manifest entry) is missing, altered or unusable."""

    kind = "model_file"

    def __init__(self, path: Path | str, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class ClipError(PerceptionError):
    """A clip cannot be opened, stops decoding early, or changes frame size."""

    kind = "clip"


class RoiError(PerceptionError):
    """A region of interest is malformed or lies (partly) outside the frame."""

    kind = "roi"


class DetectionsFileError(PerceptionError):
    """A detections file (JSON Lines) is malformed; ``line`` is 1-based (0: the file as a whole)."""

    kind = "detections_file"

    def __init__(self, path: Path | str, line: int, problem: str) -> None:
        self.path = Path(path)
        self.line = line
        self.problem = problem
        where = f"{self.path}:{line}" if line else str(self.path)
        super().__init__(f"{where}: {problem}")
