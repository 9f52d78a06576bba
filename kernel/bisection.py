"""The bisection of design boxes: one rule, for the solver, the exact intersection of pavings (vpb.py) and
the contractors.

A box is narrow when every side is narrower than its parameter's epsilon (then it is neglected rather
than cut: epsilon is twice the manufacturing tolerance). Otherwise it is cut in two at the middle of
the side that is widest relative to its epsilon (the first of equal ones). The rule depends on the box
alone, so the boxes of every paving of one allowed box and epsilon are nodes of one binary tree, each
with a heap index (1 for the allowed box, 2h and 2h + 1 for the halves of h): `heap_index` replays the
cuts. Boxes are columns: bounds of shape (n_params, m).
"""
from __future__ import annotations

import numpy as np

from .arrays import argmax_rows

MAX_DEPTH = 62  # heap indices are uint64


class Bisector:
    def __init__(self, epsilon):
        self.epsilon = np.asarray(epsilon, dtype=np.float64)

    def narrow(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(m,) True where every side is narrower than epsilon."""
        return np.all(hi - lo < self.epsilon[:, None], axis=0)

    def axis(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(m,) the side each box is cut along."""
        return argmax_rows((hi - lo) / self.epsilon[:, None])

    def halves(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lo, hi, axis): both halves of every box, the lower half of box c in column 2c, the upper in 2c + 1."""
        m = lo.shape[1]
        cols = np.arange(m)
        axis = self.axis(lo, hi)
        mid = (lo[axis, cols] + hi[axis, cols]) / 2
        out_lo = np.repeat(lo, 2, axis=1)
        out_hi = np.repeat(hi, 2, axis=1)
        out_hi[axis, 2 * cols] = mid
        out_lo[axis, 2 * cols + 1] = mid
        return out_lo, out_hi, axis

    def descend(self, clo: np.ndarray, chi: np.ndarray, node: np.ndarray, rlo: np.ndarray,
                rhi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cells (clo, chi, heap index node) of regions rlo, rhi inside them, made as small as the rule
        allows: each cell is replaced by its half while the region lies in one half (a region flat on the
        cut goes to the upper half, as `split_region` sends it). New arrays."""
        clo, chi, node = clo.copy(), chi.copy(), node.copy()
        active = np.ones(clo.shape[1], dtype=bool)
        for _ in range(MAX_DEPTH):
            idx = np.flatnonzero(active)
            if len(idx) == 0:
                break
            cl, ch = clo[:, idx], chi[:, idx]
            axis = self.axis(cl, ch)
            cols = np.arange(len(idx))
            mid = (cl[axis, cols] + ch[axis, cols]) / 2
            upper = rlo[axis, idx] >= mid
            lower = ~upper & (rhi[axis, idx] <= mid)
            one = upper | lower
            cl[axis[upper], cols[upper]] = mid[upper]
            ch[axis[lower], cols[lower]] = mid[lower]
            clo[:, idx], chi[:, idx] = cl, ch
            node[idx[one]] = node[idx[one]] * np.uint64(2) + upper[one].astype(np.uint64)
            active[idx[~one]] = False
        return clo, chi, node

    def split_region(self, clo: np.ndarray, chi: np.ndarray, rlo: np.ndarray, rhi: np.ndarray):
        """Both halves of every cell (as `halves`) and the parts of its region in each: (cell lo, cell hi,
        region lo, region hi, kept) with kept False for a half the region does not reach (or only on the
        cut, which the other half holds)."""
        m = clo.shape[1]
        cols = np.arange(m)
        lo, hi, axis = self.halves(clo, chi)
        mid = lo[axis, 2 * cols + 1]
        r_lo, r_hi = np.repeat(rlo, 2, axis=1), np.repeat(rhi, 2, axis=1)
        r_hi[axis, 2 * cols] = np.minimum(rhi[axis, cols], mid)
        r_lo[axis, 2 * cols + 1] = np.maximum(rlo[axis, cols], mid)
        kept = np.empty(2 * m, dtype=bool)
        kept[2 * cols] = rlo[axis, cols] < mid
        kept[2 * cols + 1] = (rhi[axis, cols] > mid) | ~kept[2 * cols]
        return lo, hi, r_lo, r_hi, kept

    def enclosing(self, lo: np.ndarray, hi: np.ndarray, apb_lo: np.ndarray,
                  apb_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cell lo, cell hi, heap index) of the smallest cell of the allowed box's tree holding each box."""
        n = lo.shape[1]
        clo = np.repeat(np.asarray(apb_lo, dtype=np.float64)[:, None], n, axis=1)
        chi = np.repeat(np.asarray(apb_hi, dtype=np.float64)[:, None], n, axis=1)
        return self.descend(clo, chi, np.ones(n, dtype=np.uint64), lo, hi)

    def heap_index(self, lo: np.ndarray, hi: np.ndarray, apb_lo: np.ndarray,
                   apb_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(heap index, depth) of each box (columns) in the tree of the allowed box, replaying the cuts (the
        same floating-point operations); ValueError for a box that is not a node of it."""
        n = lo.shape[1]
        node_lo = np.repeat(np.asarray(apb_lo, dtype=np.float64)[:, None], n, axis=1)
        node_hi = np.repeat(np.asarray(apb_hi, dtype=np.float64)[:, None], n, axis=1)
        key = np.ones(n, dtype=np.uint64)
        depth = np.zeros(n, dtype=np.int64)
        active = ~(np.all(node_lo == lo, axis=0) & np.all(node_hi == hi, axis=0))
        for _ in range(MAX_DEPTH):
            idx = np.flatnonzero(active)
            if len(idx) == 0:
                break
            nl, nh = node_lo[:, idx], node_hi[:, idx]
            axis = self.axis(nl, nh)
            cols = np.arange(len(idx))
            mid = (nl[axis, cols] + nh[axis, cols]) / 2
            upper = lo[axis, idx] >= mid
            nl[axis[upper], cols[upper]] = mid[upper]
            nh[axis[~upper], cols[~upper]] = mid[~upper]
            node_lo[:, idx], node_hi[:, idx] = nl, nh
            key[idx] = key[idx] * np.uint64(2) + upper.astype(np.uint64)
            depth[idx] += 1
            if (np.any(lo[:, idx] < nl, axis=0) | np.any(hi[:, idx] > nh, axis=0)).any():
                raise ValueError("a box is not a node of this allowed box's bisection tree")
            active[idx] = ~(np.all(nl == lo[:, idx], axis=0) & np.all(nh == hi[:, idx], axis=0))
        if active.any():
            raise ValueError(f"a box lies deeper than {MAX_DEPTH} bisections")
        return key, depth
