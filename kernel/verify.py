"""Verification of chosen designs over the whole workspace (section 8, step 3 of the paper):
`ivdesign verify FILE --design R=520,r=150,...` or `--designs samples.csv`.

Each design is a design box of zero width, solved on the whole workspace box with the kernel: certified
(every constraint holds at every pose), violated (with a pose box at every pose of which some constraint
is violated, and its centre), or undecided. The pose box is bisected down to varpi (the starting width, a
fraction of each pose range); a design still undecided there is refined: its pose boxes still undecided
are bisected further with varpi halved, level after level, until it is decided, or its budget of pose-box
evaluations is spent, or nothing finer can decide it (an undecided check point or design-only constraint:
both are points already; or varpi below FINEST_VARPI, the pose boxes at round-off). Every level continues
from the pose boxes the previous one left undecided, all of them: a design is certified only once every
pose box of the workspace is proved, violated only at a pose box proved violated. A designer verifies this
way the designs found on the check points or segments.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .errors import SolveError
from .poses import DEFAULT_VARPI, PoseSet
from .solver import Features, Problem, Solver, Work

DEFAULT_BUDGET = 1_000_000   # pose-box evaluations per design, every level included
FINEST_VARPI = 2.0 ** -30    # refining stops below (1e-9 of each range: only round-off is left to decide)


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
    varpi: float = 0.0               # the pose threshold (fraction of each range) it was decided at, or the
    #                                  finest it was refined to (undecided)
    why: str = ""                    # undecided: "budget" (spent), "finest" (varpi at FINEST_VARPI), or
    #                                  "point" (only a check point or a design-only constraint is left)

    @property
    def pose(self) -> np.ndarray | None:
        return None if self.pose_lo is None else (self.pose_lo + self.pose_hi) / 2


def check_options(varpi: float | None, budget: int | None) -> tuple[float, int]:
    """(starting varpi, budget) with their defaults; a SolveError for values that make no sense."""
    varpi = DEFAULT_VARPI["box"] if varpi is None else varpi
    budget = DEFAULT_BUDGET if budget is None else budget
    if isinstance(varpi, bool) or not (isinstance(varpi, numbers.Real) and math.isfinite(varpi) and 0 < varpi <= 1):
        raise SolveError(f"--varpi is a fraction of each pose range in (0, 1], not {varpi}")
    if isinstance(budget, bool) or not isinstance(budget, numbers.Integral) or budget < 1:
        raise SolveError(f"--budget is a number of pose-box evaluations per design, at least 1, not {budget}")
    return float(varpi), int(budget)


def verify(module, designs: np.ndarray, *, varpi: float | None = None, require: str | None = None,
           budget: int | None = None) -> list[Verdict]:
    designs = np.atleast_2d(np.asarray(designs, dtype=np.float64))
    varpi, budget = check_options(varpi, budget)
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
        out.append(_verify(module, problem, x, varpi, budget))
    return out


def _verify(module, problem: Problem, x: np.ndarray, varpi: float, budget: int) -> Verdict:
    """One design: the kernel on the whole workspace box, refined level by level (the module doc)."""
    meta = module.meta
    poses = PoseSet("box", meta, varpi)
    # (no counterexample test: it only bisects a design box early, and a point cannot be bisected)
    solver = Solver(module, problem, poses, features=Features(counterexamples=False))
    solver.witnesses, solver.undecided = [], []
    solver.start(x[:, None].copy(), x[:, None].copy())
    spent = lambda: solver.stats.pair_evaluations + sum(w.n_pairs for w in solver.stack) > budget  # noqa: E731
    fraction = varpi
    while True:
        feasible = solver.paving.count("feasible")
        done = solver.run(stop=spent)
        pairs = solver.stats.pair_evaluations
        if solver.paving.count("infeasible"):
            return _violated(module, problem, x, solver.witnesses, pairs, fraction)
        if not done:
            return Verdict(x, "undecided", pairs=pairs, varpi=fraction, why="budget")
        if not solver.undecided:
            if solver.paving.count("feasible") <= feasible:  # (cannot happen: the box is pending or decided)
                raise RuntimeError("verify: a design left neither decided nor pending")
            return _certified(module, problem, x, pairs, fraction)
        # the next level: every pair left undecided, with varpi halved
        work = Work.concat([w for w, _ in solver.undecided])
        by_design = any(bool(b.any()) for _, b in solver.undecided)
        solver.undecided = []
        if fraction / 2 < FINEST_VARPI:
            return Verdict(x, "undecided", pairs=pairs, varpi=fraction, why="finest")
        t = solver.table
        # a pose box far narrower than the finest varpi (a check point) is never cut, and its pair, undecided,
        # stops every level before any other pose box is cut: as final as a design-only constraint
        never = np.all(t.hi[:, work.piece] - t.lo[:, work.piece] <= poses.range[:, None] * (FINEST_VARPI / 2),
                       axis=0)
        if by_design or never.any():
            return Verdict(x, "undecided", pairs=pairs, varpi=fraction, why="point")
        fraction /= 2
        poses.set_varpi(fraction)
        work.fresh[:] = True  # (its design-only constraints evaluated again: the pairs do not hold them)
        solver.stack.append(work)


def _violated(module, problem: Problem, x: np.ndarray, witnesses: list, pairs: int, fraction: float) -> Verdict:
    if not witnesses:  # (only the singularity test failed: no pose box where it fails everywhere)
        return Verdict(x, "violated", pairs=pairs, reason="J^-1 is singular at some pose of the workspace",
                       varpi=fraction)
    if witnesses[0][2] is None:
        return Verdict(x, "violated", pairs=pairs, reason="a constraint on the design alone fails (at every pose)",
                       varpi=fraction)
    w = witnesses[0]
    return Verdict(x, "violated", w[2], w[3], pairs, fails=what_fails(module, problem, x, w[2], w[3]),
                   varpi=fraction)


def _certified(module, problem: Problem, x: np.ndarray, pairs: int, fraction: float) -> Verdict:
    v = Verdict(x, "certified", pairs=pairs, varpi=fraction)
    if "accuracy" in problem.tests and problem.accuracy_test == "certified":
        lo_e, hi_e = worst_pose_error(module, x, problem.accuracy_bounds, module.meta)
        if int(problem.mixed_bits[problem.words]) & 1:  # accuracy proved at every pose: <= DeltaX too
            hi_e = np.minimum(hi_e, problem.accuracy_bounds[1])
        v.worst_error_lo, v.worst_error_hi = lo_e, hi_e
    return v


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
                name = module.error_names[k]
                unit = (module.meta.get("units") or {}).get(name)
                u = f" {unit}" if unit else ""  # (shown, not converted)
                parts.append(f"accuracy: the pose error in {name} is at least "
                             f"{acc.error_lo[0, k]:.6g}{u} > {dx_hi[k]:.6g}{u} (sensor errors {signs} Delta rho)")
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
