"""Problems found in input files: what is wrong, and in which rows."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

#: How many line numbers a message lists before it says "and N more".
MAX_LISTED = 10


@dataclass(frozen=True)
class Problem:
    """One problem with an input file.

    Attributes:
        code: stable machine-readable kind, e.g. ``"nan"``, ``"time_backwards"``.
        message: a sentence for the user that names the column(s), track(s) and rows.
        lines: the rows concerned: CSV line numbers (the header is line 1) when read from a
            file, else 0-based row positions of the DataFrame.
        tracks: the track ids concerned, as text.
    """

    code: str
    message: str
    lines: tuple[int, ...] = ()
    tracks: tuple[str, ...] = ()


class TrajectoryError(ValueError):
    """The trajectories cannot be analysed; ``problems`` lists every reason found."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = tuple(problems)
        super().__init__("\n".join(p.message for p in self.problems))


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
