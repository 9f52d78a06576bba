"""Relaxable criteria (section 7.1 of the paper) evaluated on sampled designs, vectorised with numpy.

The architecture's `criteria={name: (expression, "min" | "max")}`: an expression of design parameters
alone is evaluated as is; one that depends on pose parameters is taken at its worst over the check
points (the largest value for a criterion to minimise, the smallest for one to maximise). Files with
actuators (or an inverse Jacobian) also get the built-in "conditioning": the worst 2-norm condition
number of J^-1 over the check points, to minimise (a dexterity index: 1 is isotropic), and, with
accuracy bounds, "pose_error": the worst pose error over the check points relative to its bound,
max_k sum_i |J_ki| Delta rho_i / DeltaX_k (below 1: the accuracy requirement holds at the check points).
These are point evaluations in double precision; `criteria_architecture` gives the file's criteria to the
generator for certified bounds over design boxes (kernel/criteria.py).
"""
from __future__ import annotations

import numpy as np
import sympy

from .architecture import Architecture


def _checkpoint_values(arch: Architecture) -> np.ndarray:
    return np.array([[(lo + hi) / 2 for lo, hi in zip(c.lo, c.hi)] for c in arch.checkpoints]).reshape(
        -1, len(arch.pose))


def evaluate(arch: Architecture, designs: np.ndarray) -> dict[str, tuple[np.ndarray, str]]:
    """{criterion: (values (n,), direction)} for designs (n, n_design) in the architecture's order."""
    designs = np.atleast_2d(np.asarray(designs, dtype=np.float64))
    n = len(designs)
    symbols = arch.design_symbols + arch.pose_symbols
    cols = [designs[:, k] for k in range(designs.shape[1])]
    points = _checkpoint_values(arch)
    out: dict[str, tuple[np.ndarray, str]] = {}
    with np.errstate(all="ignore"):
        for c in arch.criteria:
            f = sympy.lambdify(symbols, c.expr, "numpy")
            if not c.pose_dependent:
                v = np.broadcast_to(np.asarray(f(*cols, *([0.0] * len(arch.pose))), dtype=float), (n,)).copy()
            else:
                per = np.array([np.broadcast_to(np.asarray(f(*cols, *pt), dtype=float), (n,)) for pt in points])
                v = np.nanmax(per, axis=0) if c.direction == "min" else np.nanmin(per, axis=0)
            out[c.name] = (v, c.direction)
        jinv = arch.inverse_jacobian_matrix()
        if jinv is not None and len(points):
            f = sympy.lambdify(symbols, jinv.tolist(), "numpy")  # nested lists: entries may be scalars
            acc = arch.accuracy
            dx = None if acc is None else np.array([float(v) for v in acc.delta_x])
            drho = None if acc is None else np.array([float(v) for v in acc.delta_rho])
            worst_cond, worst_err = np.zeros(n), np.zeros(n)
            for pt in points:
                rows = [[np.broadcast_to(np.asarray(e, dtype=float), (n,)) for e in row] for row in f(*cols, *pt)]
                m = np.moveaxis(np.array(rows), -1, 0)  # (n, actuators, error coordinates)
                ok = np.all(np.isfinite(m), axis=(1, 2))
                safe = np.where(ok[:, None, None], m, np.eye(m.shape[1]))
                worst_cond = np.maximum(worst_cond, np.where(ok, np.linalg.cond(safe), np.inf))
                if dx is not None:
                    # the worst pose error over sensor errors |Delta rho_i| <= Delta rho^m_i, relative to
                    # its bound: max_k sum_i |J_ki| Delta rho_i / DeltaX_k, with J = (J^-1)^-1
                    with np.errstate(all="ignore"):
                        j = np.linalg.pinv(safe)
                    err = np.max((np.abs(j) @ drho) / dx, axis=1)
                    worst_err = np.maximum(worst_err, np.where(ok & (np.linalg.cond(safe) < 1e12), err, np.inf))
            out.setdefault("conditioning", (worst_cond, "min"))
            if dx is not None:
                out.setdefault("pose_error", (worst_err, "min"))
    return out


def criteria_architecture(arch: Architecture) -> Architecture | None:
    """The file's criteria as an architecture of their own, each one a "constraint" g = its expression (meaning
    nothing as a constraint: its module's enclosures of g are what is used), so that the generator prints
    their outward-rounded interval code like any constraint's: `ivdesign select`'s certified criteria
    (kernel/criteria.py) enclose them over each design's tolerance box. None when the file has none (or
    only constant ones, whose value needs no enclosure)."""
    crit = [c for c in arch.criteria if c.expr.free_symbols]
    if not crit:
        return None
    return Architecture(
        name=f"{arch.name}-criteria",
        description=f"the criteria of '{arch.name}', for certified bounds (ivdesign select)",
        design={p.symbol: (p.exact_lo, p.exact_hi) for p in arch.design},
        epsilon={p.symbol: p.epsilon for p in arch.design},
        pose={p.symbol: (p.exact_lo, p.exact_hi) for p in arch.pose},
        constraints={c.name: c.expr for c in crit})
