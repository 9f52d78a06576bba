"""Array helpers for the hot path, where numpy's general forms are slow on (few rows x many columns)
arrays: the kernel stores boxes and pieces column-wise."""
from __future__ import annotations

import numpy as np


def argmax_rows(a: np.ndarray) -> np.ndarray:
    """np.argmax(a, axis=0) (the first maximum) for a few rows and many columns, about twice as fast:
    numpy's arg-reduction along the first axis of a wide array is slow."""
    top = a.max(axis=0)
    arg = np.full(a.shape[1], a.shape[0] - 1, dtype=np.int64)
    for i in range(a.shape[0] - 2, -1, -1):
        np.copyto(arg, i, where=a[i] == top)
    return arg


def ranges(start: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ranges start[i], ..., start[i] + counts[i] - 1 one after the other: (which i, the element)."""
    offset = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    return np.repeat(np.arange(len(counts)), counts), np.repeat(start, counts) + offset
