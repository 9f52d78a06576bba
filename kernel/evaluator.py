"""The evaluator: the fate of (design box, pose box) pairs from the compiled module.

The constraints are classified by the module's evaluation (ivd_eval: -1 violated, 0 undecided, 1
satisfied per pair, with the constraints left undecided); the built-in tests (accuracy, singularity),
which ride in one mask word after the constraints' words, by its accuracy entry (ivd_accuracy). The
solver (solver.py) asks only this for verdicts; how boxes are cut is bisection.py's.
"""
from __future__ import annotations

import numpy as np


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
