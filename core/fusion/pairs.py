"""Index pairs of rows that share a key, vectorised (the join under cross-camera matching and box overlaps)."""

from __future__ import annotations

import numpy as np

from .detections import IntArray


def key_pairs(key_a: IntArray, key_b: IntArray) -> tuple[IntArray, IntArray]:
    """All index pairs ``(i, j)`` with ``key_a[i] == key_b[j]`` (any order of the keys)."""
    oa = np.argsort(key_a, kind="stable")
    ob = np.argsort(key_b, kind="stable")
    sa, sb = key_a[oa], key_b[ob]
    keys, start_a, count_a = np.unique(sa, return_index=True, return_counts=True)
    lo = np.searchsorted(sb, keys, side="left")
    count_b = np.searchsorted(sb, keys, side="right") - lo
    n = count_a * count_b
    total = int(n.sum())
    if total == 0:
        empty = np.zeros(0, np.int64)
        return empty, empty
    q = np.repeat(np.arange(keys.size), n)
    r = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
    ia: IntArray = oa[start_a[q] + r // count_b[q]]
    ib: IntArray = ob[lo[q] + r % count_b[q]]
    return ia, ib
