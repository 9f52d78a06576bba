"""The round's bookkeeping, in the compiled module: numpy in, numpy out.

Between two evaluations the solver decides the fate of every pair and rebuilds the pending pairs. In
numpy that is some forty passes over the pairs (gathers, masks, a sort); the module's `ivd_triage`,
`ivd_regroup` and `ivd_inherit` (templates/bookkeeping.c.j2, the same C in every module) do it in one
or two, which is what keeps the time outside the compiled module small. The rules are the solver's
(kernel/solver.py); these wrappers only allocate the outputs and pass pointers.

Inputs: pairs sorted by owner (int64), masks (words, k) uint64, flags as numpy booleans; all
C-contiguous (the solver's arrays are; `_c` makes sure).
"""
from __future__ import annotations

import numpy as np


def _c(a: np.ndarray, dtype) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=dtype)


class Bookkeeping:
    def __init__(self, module):
        self.lib = module.lib
        self.ffi = module.ffi

    def _p(self, ctype: str, a: np.ndarray):
        assert a.flags.c_contiguous
        return self.ffi.cast(ctype, a.ctypes.data)

    def pose_axes(self, owner, piece, tlo, thi, inside, varpi, range_, factor: float, design_rel, mask,
                  prefer, monotone):
        """(axis, worth cutting) per pair (see ivd_pose_axes); prefer (n_params, words) uint64 or None,
        monotone (k,) uint64 or None."""
        k, ns = len(owner), tlo.shape[0]
        words = 0 if prefer is None else prefer.shape[1]
        owner, piece, mask = _c(owner, np.int64), _c(piece, np.int64), _c(mask, np.uint64)
        varpi, range_, rel = _c(varpi, np.float64), _c(range_, np.float64), _c(design_rel, np.float64)
        prefer = None if prefer is None else _c(prefer, np.uint64)
        monotone = None if monotone is None else _c(monotone, np.uint64)
        axis, worth = np.empty(k, dtype=np.int64), np.empty(k, dtype=bool)
        self.lib.ivd_pose_axes(k, ns, tlo.shape[1], words, self._p("int64_t *", owner), self._p("int64_t *", piece),
                               self._p("double *", tlo), self._p("double *", thi), self._p("uint8_t *", inside),
                               self._p("double *", varpi), self._p("double *", range_), float(factor),
                               self._p("double *", rel), self._p("uint64_t *", mask),
                               self.ffi.NULL if prefer is None else self._p("uint64_t *", prefer),
                               self.ffi.NULL if monotone is None else self._p("uint64_t *", monotone),
                               self._p("int64_t *", axis), self._p("uint8_t *", worth))
        return axis, worth

    def triage(self, owner, piece, inside, cls, splittable, fresh, mask, und, scan_on: bool,
               infeasible, must_bisect):
        """(new_mask, action, (kept, cut, candidates)); infeasible and must_bisect (m, bool) are updated."""
        k, words = len(owner), mask.shape[0]
        owner, piece = _c(owner, np.int64), _c(piece, np.int64)
        mask, und = _c(mask, np.uint64), _c(und, np.uint64)
        cls, splittable, inside, fresh = _c(cls, np.int8), _c(splittable, bool), _c(inside, bool), _c(fresh, bool)
        new_mask = np.empty((words, k), dtype=np.uint64)
        action = np.empty(k, dtype=np.int8)
        counts = np.zeros(3, dtype=np.int64)
        self.lib.ivd_triage(k, words, self._p("int64_t *", owner), self._p("int64_t *", piece),
                            self._p("uint8_t *", inside), self._p("int8_t *", cls),
                            self._p("uint8_t *", splittable), self._p("uint8_t *", fresh),
                            self._p("uint64_t *", mask), self._p("uint64_t *", und), int(scan_on),
                            self._p("uint8_t *", infeasible), self._p("uint8_t *", must_bisect),
                            self._p("uint64_t *", new_mask), self._p("int8_t *", action),
                            self._p("int64_t *", counts))
        return new_mask, action, tuple(int(c) for c in counts)

    def regroup(self, owner, piece, new_mask, action, m: int, kept: int, cut: int, half_kept, half_piece):
        """The next pairs (owner, piece, mask) in owner order, and each box's count (m,)."""
        k, words = len(owner), new_mask.shape[0]
        owner, piece = _c(owner, np.int64), _c(piece, np.int64)
        half_kept, half_piece = _c(half_kept, bool), _c(half_piece, np.int64)
        total = kept + len(half_piece)
        out_owner = np.empty(total, dtype=np.int64)
        out_piece = np.empty(total, dtype=np.int64)
        out_mask = np.empty((words, total), dtype=np.uint64)
        count = np.empty(m, dtype=np.int64)
        written = self.lib.ivd_regroup(k, words, m, self._p("int64_t *", owner), self._p("int64_t *", piece),
                                       self._p("uint64_t *", new_mask), self._p("int8_t *", action), cut,
                                       self._p("uint8_t *", half_kept), self._p("int64_t *", half_piece),
                                       total, self._p("int64_t *", out_owner), self._p("int64_t *", out_piece),
                                       self._p("uint64_t *", out_mask), self._p("int64_t *", count))
        assert written == total, (written, total)
        return out_owner, out_piece, out_mask, count

    def inherit(self, owner, piece, mask, new_index, copies: int, total: int):
        """The pairs of the boxes with new_index >= 0, each box's run `copies` times (owner copies * new + r)."""
        k, words = len(owner), mask.shape[0]
        owner, piece, mask = _c(owner, np.int64), _c(piece, np.int64), _c(mask, np.uint64)
        new_index = _c(new_index, np.int64)
        out_owner = np.empty(total, dtype=np.int64)
        out_piece = np.empty(total, dtype=np.int64)
        out_mask = np.empty((words, total), dtype=np.uint64)
        written = self.lib.ivd_inherit(k, words, self._p("int64_t *", owner), self._p("int64_t *", piece),
                                       self._p("uint64_t *", mask), self._p("int64_t *", new_index), copies,
                                       total, self._p("int64_t *", out_owner), self._p("int64_t *", out_piece),
                                       self._p("uint64_t *", out_mask))
        assert written == total, (written, total)
        return out_owner, out_piece, out_mask
