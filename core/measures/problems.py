"""Problems found in input files: what is wrong, and in which rows.

:class:`~core.problems.Problem` and :class:`~core.problems.CoreError` live in :mod:`core.problems` (the
core's one failure convention); they are re-exported here with the trajectories' own error.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from core.problems import CoreError, Problem

__all__ = ["MAX_LISTED", "CoreError", "Problem", "TrajectoryError", "listing", "where"]

#: How many line numbers a message lists before it says "and N more".
MAX_LISTED = 10


class TrajectoryError(CoreError):
    """The trajectories cannot be analysed; ``problems`` lists every reason found."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        super().__init__(problems)


def listing(values: Iterable[object], *, limit: int = MAX_LISTED) -> str:
    """``"4, 9, 12"`` or ``"4, 9, 12, … (7 more)"``."""
    items = [str(v) for v in values]
    head = ", ".join(items[:limit])
    return head if len(items) <= limit else f"{head}, … ({len(items) - limit} more)"


def where(lines: np.ndarray, unit: str) -> str:
    """``"lines 4, 9"`` / ``"row 3"``: the rows concerned, in the unit of the source."""
    values = [int(v) for v in np.unique(lines)]
    plural = unit + ("s" if len(values) != 1 else "")
    return f"{plural} {listing(values)}"
