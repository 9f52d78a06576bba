"""The evaluator: the fate of (design box, pose box) pairs from the compiled module.

The constraints are classified by the module's evaluation (ivd_eval: -1 violated, 0 undecided, 1
satisfied per pair, with the constraints left undecided); the built-in tests (accuracy, singularity),
which ride in one mask word after the constraints' words, by its accuracy entry (ivd_accuracy). The
solver (solver.py) asks only this for verdicts; how boxes are cut is bisection.py's.
"""
from __future__ import annotations

import numpy as np

from .paving import BY_PARTS, UNDEFINED


class Evaluator:
    def __init__(self, module, problem, stats):
        self.module = module
        self.problem = problem
        self.stats = stats  # (counts the built-in tests' evaluations)

    def classify(self, plo, phi, qlo, qhi, n, design_index, pose_index, mask, pose_part=None, monotone=None,
                 everywhere=False):
        """(class, undecided bits (mask words, n)[, monotone bits][, everywhere]) of n pairs: boxes in C
        layout, pairs by index, mask (mask words, n) uint64; `monotone` (not None) also asks for the pose
        parameters in which each pair is monotone (derivative-based forms); `everywhere`, for the pairs
        violated at every (design, pose) of the pair (n,) bool: all those of class -1 but where only the
        singularity test failed (J^-1 singular somewhere in the pair)."""
        w = self.problem.words
        cmask = np.ascontiguousarray(mask[:w])
        ev = self.module.evaluate_soa(plo, phi, qlo, qhi, n=n, design_index=design_index,
                                      pose_index=pose_index, mask=cmask,
                                      enclosures=False, status=False, pose_part=pose_part,
                                      monotone=bool(monotone))
        cls, und = ev.pair, ev.undecided.T
        mono = ev.monotone
        every = cls == -1
        if mask.shape[0] > w:  # the built-in tests
            cls, und = cls.copy(), np.concatenate([und, np.zeros((1, n), dtype=np.uint64)])
            for test, bit in (("accuracy", 0), ("singularity", 1)):
                b = np.uint64(1) << np.uint64(bit)
                sel = np.flatnonzero(mask[w] & b)
                if len(sel) == 0:
                    continue
                acc = self.module.accuracy_soa(plo, phi, qlo, qhi, n=len(sel), bounds=self.problem.accuracy_bounds,
                                               design_index=np.ascontiguousarray(design_index[sel]),
                                               pose_index=np.ascontiguousarray(pose_index[sel]),
                                               enclosures=False)
                st = acc.regular if test == "singularity" else (
                    acc.certified if self.problem.accuracy_test == "certified" else acc.paper)
                self.stats.test_evaluations += len(sel)
                c = cls[sel]
                cls[sel] = np.where((c == -1) | (st == -1), -1, np.where((c == 1) & (st == 1), 1, 0))
                und[w, sel[st == 0]] |= b
                if test == "accuracy":  # (its violations hold at every point of the pair; singularity's not)
                    every[sel[st == -1]] = True
            if mono is not None:  # a pose parameter is not dropped while a test is undecided on the pair
                mono = np.where(und[w] != 0, np.uint64(0), mono)
        out = (cls, und) + ((mono,) if monotone is not None else ()) + ((every,) if everywhere else ())
        return out

    def accuracy_witness(self, plo, phi, qlo, qhi, design_index, pose_index) -> np.ndarray:
        """What the certified accuracy test proves on n pairs it found violated, as the paving's accuracy
        witnesses (kernel/paving.py), (2 + n_actuators, n): the error coordinate k whose pose error
        exceeds Delta X_k by the largest ratio at every point of the pair, its lower bound, and the signs
        of row k of J; or the code of a violation proved otherwise (near a singularity, J^-1 undefined);
        NaN where the pair is not violated."""
        n = len(design_index)
        acc = self.module.accuracy_soa(plo, phi, qlo, qhi, n=n, bounds=self.problem.accuracy_bounds,
                                       design_index=np.ascontiguousarray(design_index),
                                       pose_index=np.ascontiguousarray(pose_index), matrices=True)
        self.stats.test_evaluations += n
        out = np.full((2 + self.module.n_actuators, n), np.nan)
        violated = acc.certified == -1
        dx_hi = np.asarray(self.problem.accuracy_bounds[1], dtype=np.float64)
        ratio = np.where(acc.error_lo > dx_hi, acc.error_lo / dx_hi, 0.0)  # (NaN: not over)
        k = np.argmax(ratio, axis=1)
        rows = np.flatnonzero(violated & (ratio.max(axis=1, initial=0.0) > 0))
        out[0, rows], out[1, rows] = k[rows], acc.error_lo[rows, k[rows]]
        jl, jh = acc.j_lo[rows, k[rows], :], acc.j_hi[rows, k[rows], :]
        out[2:, rows] = np.where(jl > 0, 1.0, np.where(jh < 0, -1.0, 0.0)).T
        centre = rows[np.any(np.isnan(jl), axis=1)]  # (J not enclosed: the witness's own direction)
        if len(centre):
            out[2:, centre] = self._centre_signs(plo, phi, qlo, qhi, design_index[centre], pose_index[centre],
                                                 k[centre])
        other = violated & np.isnan(out[0])  # (proved without a coordinate over its bound)
        undefined = np.all(np.isnan(acc.a_lo.reshape(n, -1)), axis=1)
        out[0, other & undefined] = UNDEFINED
        out[0, other & ~undefined] = BY_PARTS
        return out

    def _centre_signs(self, plo, phi, qlo, qhi, design_index, pose_index, k) -> np.ndarray:
        """(n_actuators, n) the signs of row k of an approximate J at the centre of each pair: the sensor-error
        vertex from which the accuracy test's witness of a violation is built where J is not enclosed."""
        def centre(lo, hi, at):
            return np.ascontiguousarray(((np.take(lo, at, axis=1) + np.take(hi, at, axis=1)) / 2))
        n = len(k)
        d, q = centre(plo, phi, design_index), centre(qlo, qhi, pose_index)
        acc = self.module.accuracy_soa(d, d, q, q, n=n, bounds=self.problem.accuracy_bounds, matrices=True)
        a = (acc.a_lo + acc.a_hi) / 2
        ok = np.all(np.isfinite(a.reshape(n, -1)), axis=1)
        out = np.zeros((self.module.n_actuators, n))
        for i in np.flatnonzero(ok):  # (one small inverse per witness, off the hot path)
            try:
                out[:, i] = np.sign(np.linalg.inv(a[i])[k[i]])
            except np.linalg.LinAlgError:
                pass
        return out
