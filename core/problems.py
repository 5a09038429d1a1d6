"""The one convention for expected failures at the pure core's edge.

Input that a user gave (a file, clicked points, typed numbers) and that the core cannot use raises a
subclass of :class:`CoreError`. It carries one or more :class:`Problem`, each with a stable ``code``
and a ``message`` for the user that says what is wrong and what to do; the layers above show the
message unchanged (a page, a job's error, a command's error) and may branch on the code.

Not covered: programming errors (an array of the wrong shape passed by code, not by a user) raise
``TypeError`` / ``ValueError`` as usual, and a per-point result that cannot be computed (a pixel
that cannot be undistorted, a point above the horizon) is a NaN row of the result, not a failure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One problem with an input.

    Attributes:
        code: stable machine-readable kind, e.g. ``"nan"``, ``"collinear_points"``.
        message: a sentence for the user: what is wrong (naming the column(s), track(s), rows or
            points concerned) and what to do about it.
        lines: the rows concerned: CSV line numbers (the header is line 1) when read from a
            file, else 0-based row positions of the DataFrame.
        tracks: the track ids concerned, as text.
    """

    code: str
    message: str
    lines: tuple[int, ...] = ()
    tracks: tuple[str, ...] = ()


class CoreError(ValueError):
    """An expected failure at the core's edge; ``problems`` lists every reason found (at least one).

    ``str(error)`` is the problems' messages, one per line.
    """

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        if not self.problems:
            raise ValueError(f"{type(self).__name__} needs at least one problem")
        super().__init__("\n".join(p.message for p in self.problems))

    @property
    def code(self) -> str:
        """The first problem's code."""
        return self.problems[0].code

    @property
    def message(self) -> str:
        """What the user is shown: the problems' messages, one per line (the same as ``str()``).

        A subclass may word them as one sentence instead (``calibration.site_file.SiteFileError``).
        """
        return "\n".join(p.message for p in self.problems)
