"""Small vectorised helpers on index arrays."""

from __future__ import annotations

import numpy as np

from ._types import FloatArray, IntArray


def expand_ranges(start: IntArray, count: IntArray) -> tuple[IntArray, IntArray]:
    """For ranges ``[start_i, start_i + count_i)``: (owner index, value) of every element, in order.

    ``expand_ranges([10, 20], [2, 3])`` is ``([0, 0, 1, 1, 1], [10, 11, 20, 21, 22])``.
    """
    count = np.maximum(np.asarray(count, dtype=np.int64), 0)
    owner = np.repeat(np.arange(len(count)), count)
    offset = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    return owner.astype(np.int64), (np.repeat(np.asarray(start, dtype=np.int64), count) + offset).astype(np.int64)


def first_per_group(group: IntArray, key: FloatArray, n_groups: int) -> IntArray:
    """(n_groups,) index (into ``group``) of each group's smallest ``key``; -1 for empty groups."""
    best = np.full(n_groups, -1, dtype=np.int64)
    if len(group):
        order = np.lexsort((key, group))
        lead = np.ones(len(order), dtype=bool)
        lead[1:] = group[order][1:] != group[order][:-1]
        best[group[order][lead]] = order[lead]
    return best
