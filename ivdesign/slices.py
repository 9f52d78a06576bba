"""Slices of a paving through a design: fix every design parameter but two (a, b) at the design's values,
and the plane of (a, b) so defined cuts some boxes of the paving, each in a rectangle.

Exact, with no sampling: a box meets the plane when lo <= design <= hi on every axis other than a and b
(closed boxes: a design on a face shared by two boxes meets both, and both rectangles are drawn), and
its rectangle is its own [lo, hi] on a and b. One comparison of every box with the design serves every
pair: per box, on how many axes the design lies within its range; the box meets the plane of (a, b) when
that count, less a and b's own, is the number of the other axes (numpy, no loop over boxes).
"""
from __future__ import annotations

import numpy as np


def slices(boxes: dict, design: np.ndarray, pairs) -> dict:
    """{(a, b): {category: (lo, hi)}}: for each pair of axes, the rectangles (arrays (n, 2), columns a and
    b) of the boxes of each category that the plane through `design` meets. `boxes`: {category: (lo, hi)},
    arrays (n, d)."""
    x = np.asarray(design, dtype=np.float64)
    d = len(x)
    out: dict = {tuple(p): {} for p in pairs}
    for c, (lo, hi) in boxes.items():
        lo, hi = np.asarray(lo, dtype=np.float64).reshape(-1, d), np.asarray(hi, dtype=np.float64).reshape(-1, d)
        within = (lo <= x) & (x <= hi)                      # (n, d): the design within the box's range there
        count = within.sum(axis=1, dtype=np.int64)
        for a, b in out:
            keep = (count - within[:, a] - within[:, b]) == d - 2
            out[(a, b)][c] = (lo[keep][:, [a, b]], hi[keep][:, [a, b]])
    return out


def area(rectangles: tuple[np.ndarray, np.ndarray]) -> float:
    """The summed area of rectangles (lo, hi)."""
    lo, hi = rectangles
    return float(np.prod(hi - lo, axis=1).sum()) if len(lo) else 0.0
