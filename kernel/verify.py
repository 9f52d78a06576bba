"""Verification of chosen designs over the whole workspace (section 8, step 3 of the paper):
`ivdesign verify FILE --design R=520,r=150,...` or `--designs samples.csv`.

Each design is a design box of zero width, solved on the whole workspace box with the kernel (the pose
box bisected down to varpi): certified (every constraint holds at every pose), violated (with a pose box
at every pose of which some constraint is violated, and its centre), or undecided (some piece stayed
undecided at varpi). A designer verifies this way the designs found on the check points or segments.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SolveError
from .poses import PoseSet
from .solver import Problem, Solver


@dataclass
class Verdict:
    design: np.ndarray
    status: str                      # "certified", "violated", "undecided"
    pose_lo: np.ndarray | None = None  # violated: a pose box where the design fails everywhere
    pose_hi: np.ndarray | None = None
    pairs: int = 0
    reason: str = ""                 # violated without a pose box: why
    fails: str = ""                  # violated with a pose box: what fails there (constraints, accuracy)
    # certified with the accuracy requirement: the worst pose error over the workspace per error coordinate,
    # certified bounds (worst_error_lo <= max over poses <= worst_error_hi; see worst_pose_error)
    worst_error_lo: np.ndarray | None = None
    worst_error_hi: np.ndarray | None = None

    @property
    def pose(self) -> np.ndarray | None:
        return None if self.pose_lo is None else (self.pose_lo + self.pose_hi) / 2


def verify(module, designs: np.ndarray, *, varpi: float | None = None, require: str | None = None,
           max_pairs: int = 5_000_000) -> list[Verdict]:
    designs = np.atleast_2d(np.asarray(designs, dtype=np.float64))
    meta = module.meta
    lo = np.array([p["lo"] for p in meta["design"]])
    hi = np.array([p["hi"] for p in meta["design"]])
    if designs.shape[1] != len(lo):
        raise SolveError(f"a design has {len(lo)} parameters ({', '.join(p['name'] for p in meta['design'])}), "
                         f"not {designs.shape[1]}")
    out = []
    for x in designs:
        if np.any(x < lo) or np.any(x > hi):
            names = [p["name"] for p, a, b, v in zip(meta["design"], lo, hi, x) if not a <= v <= b]
            raise SolveError(f"design {x.tolist()}: outside the allowed box in {', '.join(names)}")
        problem = Problem.from_module(module, 1.0, require, "box")
        solver = Solver(module, problem, PoseSet("box", meta, varpi))
        solver.witnesses = []
        solver.start(x[:, None].copy(), x[:, None].copy())
        solver.run(stop=lambda: solver.stats.pair_evaluations >= max_pairs)
        p = solver.paving
        if p.count("infeasible"):
            if not solver.witnesses:  # (only the singularity test failed: no pose box where it fails everywhere)
                out.append(Verdict(x, "violated", pairs=solver.stats.pair_evaluations,
                                   reason="J^-1 is singular at some pose of the workspace"))
            elif solver.witnesses[0][2] is None:
                out.append(Verdict(x, "violated", pairs=solver.stats.pair_evaluations,
                                   reason="a constraint on the design alone fails (at every pose)"))
            else:
                w = solver.witnesses[0]
                out.append(Verdict(x, "violated", w[2], w[3], solver.stats.pair_evaluations,
                                   fails=what_fails(module, problem, x, w[2], w[3])))
        elif p.count("feasible"):
            v = Verdict(x, "certified", pairs=solver.stats.pair_evaluations)
            if "accuracy" in problem.tests and problem.accuracy_test == "certified":
                lo_e, hi_e = worst_pose_error(module, x, problem.accuracy_bounds, meta)
                if int(problem.mixed_bits[problem.words]) & 1:  # accuracy proved at every pose: <= DeltaX too
                    hi_e = np.minimum(hi_e, problem.accuracy_bounds[1])
                v.worst_error_lo, v.worst_error_hi = lo_e, hi_e
            out.append(v)
        else:
            out.append(Verdict(x, "undecided", pairs=solver.stats.pair_evaluations))
    return out


def what_fails(module, problem: Problem, design: np.ndarray, qlo: np.ndarray, qhi: np.ndarray) -> str:
    """What the design violates at every pose of the witness box: the required constraints proved
    violated there, and the accuracy requirement with its error coordinate, a lower bound of its pose
    error against Delta X, and the sensor errors that give it (the signs of row k of J where they are
    fixed: +, -, or 0 where J_ki may be 0). '' when the plain evaluation proves none of them (the pose box
    came from a contraction's sharper forms)."""
    d, lo, hi = design[None, :], qlo[None, :], qhi[None, :]
    parts = []
    ev = module.evaluate(d, d, lo, hi)
    required = np.zeros(module.n_constraints, dtype=bool)
    for j in range(module.n_constraints):
        word, bit = divmod(j, 64)
        required[j] = bool(int(problem.mixed_bits[word] | problem.design_bits[word] | problem.point_bits[word])
                           >> bit & 1)
    failed = [n for n, st, r in zip(module.constraint_names, ev.status[0], required) if st == -1 and r]
    if failed:
        parts.append("constraint " + ", ".join(failed))
    if "accuracy" in problem.tests and problem.accuracy_test == "certified":
        acc = module.accuracy_soa(np.ascontiguousarray(d.T), np.ascontiguousarray(d.T), np.ascontiguousarray(lo.T),
                                  np.ascontiguousarray(hi.T), n=1, bounds=problem.accuracy_bounds,
                                  design_index=np.zeros(1, np.int64), pose_index=np.zeros(1, np.int64),
                                  matrices=True)
        if acc.certified[0] == -1:
            dx_hi = problem.accuracy_bounds[1]
            over = [k for k in range(len(dx_hi)) if acc.error_lo[0, k] > dx_hi[k]]
            for k in over:
                jl, jh = acc.j_lo[0, k], acc.j_hi[0, k]
                signs = "".join("+" if a > 0 else "-" if b < 0 else "0" for a, b in zip(jl, jh))
                parts.append(f"accuracy: the pose error in {module.error_names[k]} is at least "
                             f"{acc.error_lo[0, k]:.6g} > {dx_hi[k]:.6g} (sensor errors {signs} Delta rho)")
            if not over and acc.a_lo is not None and np.all(np.isnan(acc.a_lo[0])):
                parts.append("accuracy: J^-1 is undefined there (a leg cannot be assembled)")
            elif not over:  # (proved without J: near a singularity, by a pose error the sensors allow)
                parts.append("accuracy: near a singularity (a pose error the sensors allow exceeds Delta X)")
    return "; ".join(parts)


def worst_pose_error(module, design: np.ndarray, bounds, meta: dict, budget: int = 40_000,
                     batch: int = 1_000) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (n_error,): certified bounds of the worst pose error of one design over the whole workspace
    box, max over poses of sum_i |J_ki| Delta rho^m_i per error coordinate k, by best-first branch and bound
    on pose boxes (at most `budget` evaluations of the certified accuracy test): hi is the largest upper
    bound of the error over the boxes (a box where J^-1 is not proved regular has none: inf), lo the largest
    certified lower bound found at the boxes' centres. Each round cuts in two, along its widest side relative
    to the workspace, the boxes of largest upper bound (relative to Delta X) that may still hold a larger
    error than found."""
    d = np.ascontiguousarray(design[:, None], dtype=np.float64)
    dx = np.asarray(bounds[0], dtype=np.float64)
    wlo = np.array([q["lo"] for q in meta["pose"]])
    whi = np.array([q["hi"] for q in meta["pose"]])
    width = np.where(whi > wlo, whi - wlo, 1.0)

    def errors(a, b):  # (lower bounds at the centres (n, nx), upper bounds over the boxes (n, nx))
        n = a.shape[1]
        m = (a + b) / 2
        both = [module.accuracy_soa(d, d, np.ascontiguousarray(x), np.ascontiguousarray(y), n=n, bounds=bounds,
                                    design_index=np.zeros(n, np.int64), pose_index=np.arange(n, dtype=np.int64))
                for x, y in ((m, m), (a, b))]
        return (np.where(np.isnan(both[0].error_lo), 0.0, both[0].error_lo),
                np.where(np.isnan(both[1].error_hi), np.inf, both[1].error_hi))

    qlo, qhi = wlo[:, None].copy(), whi[:, None].copy()
    low, ehi = errors(qlo, qhi)
    best = low.max(axis=0)
    used = 2
    while used < budget:
        open_ = np.flatnonzero(np.any(ehi > best, axis=1))
        if not len(open_):
            break
        ratio = np.max(ehi[open_] / dx, axis=1)
        cut = open_[np.argsort(-ratio, kind="stable")[:min(batch, (budget - used) // 4 or 1)]]
        a, b = qlo[:, cut], qhi[:, cut]
        axis = np.argmax((b - a) / width[:, None], axis=0)
        at = np.arange(len(cut))
        mid = (a[axis, at] + b[axis, at]) / 2
        left_hi, right_lo = b.copy(), a.copy()
        left_hi[axis, at], right_lo[axis, at] = mid, mid
        na, nb = np.hstack([a, right_lo]), np.hstack([left_hi, b])
        low, high = errors(na, nb)
        used += 2 * na.shape[1]
        best = np.maximum(best, low.max(axis=0))
        keep = np.ones(qlo.shape[1], dtype=bool)
        keep[cut] = False
        qlo, qhi = np.hstack([qlo[:, keep], na]), np.hstack([qhi[:, keep], nb])
        ehi = np.vstack([ehi[keep], high])
    return best, np.maximum(ehi.max(axis=0), best)
