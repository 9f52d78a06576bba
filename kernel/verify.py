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
            out.append(Verdict(x, "certified", pairs=solver.stats.pair_evaluations))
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
            if not over:  # (proved without J: near a singularity, by a pose error the sensors allow)
                parts.append("accuracy: near a singularity (a pose error the sensors allow exceeds Delta X)")
    return "; ".join(parts)
