"""Which poses are poses of the pose set: the one rule every proof of infeasibility goes through.

A design box is proved infeasible by a violation over a pose box only if that pose box holds a pose of
the pose set. This module decides it, once, for every kind of pose box a proof may use: the pieces the
evaluator and the contraction work on (kernel/table.py stores the answer as `inside`), and the witness
poses the contractors try (a piece's centre, its corners, a searched counterexample: contraction.py).

- The check points, and the points of the segments between them, are poses the user gives: poses of
  the pose set by definition (poses.py, `PoseSet.given`), inside the workspace shape or not.
- On the whole workspace box, any other pose is one where the shape holds: the pose-only constraints
  are classified over the pose box. A box satisfied there lies inside (every pose of it is a pose of the
  set), a violated one wholly outside (dropped: no pose to certify), the rest on the border: certified
  with the set (a proof of satisfaction covers the poses of the set it holds) but never a witness.
- A pose box inside a piece proved inside is inside (`within`), without evaluation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .poses import Pieces, PoseSet

OUTSIDE, BORDER, INSIDE = -1, 0, 1


@dataclass
class Members:
    """Pose boxes (n_pose, n) of some pieces and their state: INSIDE (every pose of the box is a pose of
    the set), BORDER (it may hold some, none proved), OUTSIDE (it holds none)."""

    qlo: np.ndarray
    qhi: np.ndarray
    state: np.ndarray

    @property
    def inside(self) -> np.ndarray:
        return self.state == INSIDE

    @property
    def kept(self) -> np.ndarray:
        return self.state != OUTSIDE


class Workspace:
    """The pose set `poses` of a problem, with the evaluator that classifies its workspace shape."""

    def __init__(self, poses: PoseSet, evaluator, problem, stats):
        self.poses = poses
        self.evaluator = evaluator
        self.problem = problem
        self.stats = stats
        self.has_shape = bool(problem.pose_bits.any())

    def members(self, pieces: Pieces, given: np.ndarray | None = None, within: np.ndarray | None = None) -> Members:
        """The pose boxes of `pieces` and their state. `given` (n,): pieces known to be poses the user
        gives (else PoseSet.given says); `within` (n,): pieces inside a piece proved inside."""
        n = len(pieces)
        qlo, qhi = self.poses.pose_boxes(pieces)
        known = np.zeros(n, dtype=bool) if within is None else np.array(within, dtype=bool)
        if given is not None:
            known |= given
        elif self.has_shape:  # (the pieces not known inside: few, those of the border)
            rest = np.flatnonzero(~known)
            known[rest] = self.poses.given(pieces.take(rest))
        state = np.full(n, INSIDE, dtype=np.int8)
        todo = np.flatnonzero(~known) if self.has_shape else np.empty(0, np.int64)
        if len(todo):
            state[todo] = self.shape(qlo[:, todo], qhi[:, todo])
        return Members(qlo, qhi, state)

    def shape(self, qlo: np.ndarray, qhi: np.ndarray) -> np.ndarray:
        """(n,) the pose-only constraints' class over each pose box (n_pose, n): the box inside the shape
        (1), outside it (-1), or on its border (0)."""
        n = qlo.shape[1]
        plo = np.ascontiguousarray(self.problem.design_lo[:, None])
        phi = np.ascontiguousarray(self.problem.design_hi[:, None])
        mask = np.repeat(self.problem.pose_bits[:, None], n, axis=1)
        cls, _ = self.evaluator.classify(plo, phi, np.ascontiguousarray(qlo), np.ascontiguousarray(qhi), n,
                                         np.zeros(n, dtype=np.int64), None, mask)
        self.stats.extra_evaluations += n
        return cls.astype(np.int8)


def check_points_outside(module) -> list[str]:
    """One line for each check point that the workspace shape, as evaluated over its enclosure, excludes
    (a pose-only constraint violated there): such a point is still a pose every pose set requires (they
    are poses the user gives), which is seldom what was meant."""
    meta = module.meta
    points = meta.get("checkpoints", [])
    shape = [j for j, c in enumerate(meta["constraints"]) if c["kind"] == "pose"]
    if not points or not shape:
        return []
    lo = np.array([c["lo"] for c in points], dtype=np.float64)
    hi = np.array([c["hi"] for c in points], dtype=np.float64)
    dlo = np.array([p["lo"] for p in meta["design"]], dtype=np.float64)
    dhi = np.array([p["hi"] for p in meta["design"]], dtype=np.float64)
    mask = np.zeros((len(points), module.n_constraints), dtype=bool)
    mask[:, shape] = True
    status = module.evaluate(dlo, dhi, lo, hi, mask=mask).status
    out = []
    for k, c in enumerate(points):
        failed = [meta["constraints"][j]["name"] for j in shape if status[k, j] == -1]
        if failed:
            out.append(f"check point '{c.get('name', k + 1)}' lies outside the workspace shape ({', '.join(failed)} "
                       "fails there): it is still a pose every pose set requires")
    return out
