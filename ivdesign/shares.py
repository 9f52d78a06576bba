"""Where the good designs are: for a pair of design parameters (a, b), the share of the volume that is
feasible, neglected, infeasible (and pending) at each point of the (a, b) plane.

The (a, b) plane is cut into G x G cells over the allowed ranges of a and b. A cell's *slab* is the cell
times the whole allowed range of every other parameter: the designs with those values of a and b. The
share of a category in a cell is its volume inside the slab divided by the slab's volume. For a paving
(disjoint boxes that cover the allowed box) the shares of a cell add up to 1.

Computed exactly, without a Python loop per box: a box's volume inside a slab is its overlap length with
the a-bin times its overlap with the b-bin times the product of its other widths, so with Wa (n, G) the
overlaps of n boxes with the a-bins, Wb the same for b, and scale = volume / (a-width * b-width), the
cell volumes are Wa.T @ (Wb * scale[:, None]). Boxes that share their a- and b-intervals share their
rows of Wa and Wb, so their scales are added first: a paving made by bisection has few distinct
intervals per parameter (14 for R in the wrist's 281,194 boxes), and the product shrinks from n rows
to a few hundred. Rows go by chunks to bound memory.
"""
from __future__ import annotations

import numpy as np

CATEGORIES = ("feasible", "neglected", "infeasible", "pending")
CHUNK_FLOATS = 1 << 21  # overlap matrices of one chunk: at most this many floats (16 MiB)


def bin_edges(lo: float, hi: float, grid: int) -> np.ndarray:
    return np.linspace(lo, hi, grid + 1)


def overlaps(lo: np.ndarray, hi: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(n, G): the length of each interval [lo, hi] inside each bin [edges[g], edges[g + 1]]."""
    w = np.minimum(hi[:, None], edges[None, 1:]) - np.maximum(lo[:, None], edges[None, :-1])
    return np.clip(w, 0.0, None)


def _intervals(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distinct lower ends, distinct upper ends, index of each row's interval among them)."""
    ulo, ilo = np.unique(lo, return_inverse=True)
    uhi, ihi = np.unique(hi, return_inverse=True)
    pairs, index = np.unique(ilo.astype(np.int64) * len(uhi) + ihi, return_inverse=True)
    return ulo[pairs // len(uhi)], uhi[pairs % len(uhi)], index.reshape(-1)


def slab_volumes(lo: np.ndarray, hi: np.ndarray, apb_lo: np.ndarray, apb_hi: np.ndarray,
                 pairs: list[tuple[int, int]], grid: int) -> dict[tuple[int, int], np.ndarray]:
    """{(a, b): (G, G) volume of the boxes (rows lo, hi) inside each slab, indexed [a-bin, b-bin]}.

    Boxes with the same a-interval and b-interval have the same overlap rows: they are summed first
    (their scales added), which in a paving (a bisection tree: a few distinct intervals per parameter)
    leaves a few hundred rows instead of n; the product then runs on those rows, by chunks."""
    n, d = lo.shape
    out = {p: np.zeros((grid, grid)) for p in pairs}
    if n == 0:
        return out
    widths = hi - lo
    volume = np.prod(widths, axis=1)
    used = sorted({k for p in pairs for k in p})
    rows = {}
    for k in used:
        ulo, uhi, index = _intervals(lo[:, k], hi[:, k])
        rows[k] = (overlaps(ulo, uhi, bin_edges(apb_lo[k], apb_hi[k], grid)), index)
    step = max(1, CHUNK_FLOATS // (2 * grid))
    for a, b in pairs:
        (wa, ia), (wb, ib) = rows[a], rows[b]
        across = widths[:, a] * widths[:, b]
        # the product of the other widths (0 where the box is flat in a or b: it has no volume)
        scale = np.divide(volume, across, out=np.zeros_like(volume), where=across > 0)
        combos, index = np.unique(ia.astype(np.int64) * len(wb) + ib, return_inverse=True)
        summed = np.bincount(index.reshape(-1), weights=scale, minlength=len(combos))
        ca, cb = combos // len(wb), combos % len(wb)
        for s in range(0, len(combos), step):
            out[(a, b)] += wa[ca[s:s + step]].T @ (wb[cb[s:s + step]] * summed[s:s + step, None])
    return out


def shares(boxes: dict[str, tuple[np.ndarray, np.ndarray]], apb_lo, apb_hi, pairs: list[tuple[int, int]],
           grid: int = 40) -> dict[tuple[int, int], dict[str, np.ndarray]]:
    """{(a, b): {category: (G, G) share of the slab's volume}} for the categories present in `boxes`
    (rows lo, hi per category)."""
    apb_lo, apb_hi = np.asarray(apb_lo, dtype=float), np.asarray(apb_hi, dtype=float)
    span = apb_hi - apb_lo
    out: dict[tuple[int, int], dict[str, np.ndarray]] = {p: {} for p in pairs}
    for c in CATEGORIES:
        if c not in boxes:
            continue
        lo, hi = (np.asarray(x, dtype=float).reshape(-1, len(apb_lo)) for x in boxes[c])
        for (a, b), v in slab_volumes(lo, hi, apb_lo, apb_hi, pairs, grid).items():
            slab = np.prod(np.delete(span, [a, b])) * (span[a] / grid) * (span[b] / grid)
            out[(a, b)][c] = v / slab
    return out


def all_pairs(d: int) -> list[tuple[int, int]]:
    """Every pair (a, b) with a < b."""
    return [(a, b) for b in range(d) for a in range(b)]
