"""The inverse Jacobian J^-1(P, Q) of section 2.3 of the paper, and its interval program.

J^-1 maps pose errors to actuator errors (equation 23: Delta rho = J^-1 Delta X). It is the file's
explicit matrix when it gives one (e.g. the rows of equation 12), else derived here as d rho / d X,
X the error coordinates. Its entries are lowered and scheduled like the constraints (shared
subexpressions, operations on design or pose parameters alone computed once per box of that side),
into an `AccuracyPlan` that templates/accuracy.c.j2 prints; the linear algebra over the interval
matrix (regularity, the enclosure of J = (J^-1)^-1, the two accuracy tests) is fixed C in that template.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy

from .lowering import Constant, Op

if TYPE_CHECKING:  # schedule imports architecture, which imports this module
    from .schedule import Part


def derive(actuators: list[sympy.Expr], coordinates: list[sympy.Symbol]) -> sympy.Matrix:
    """d rho_i / d X_k: row i for actuator i, column k for error coordinate k."""
    return sympy.Matrix([[sympy.diff(rho, x) for x in coordinates] for rho in actuators])


@dataclass(frozen=True)
class AccuracyPlan:
    """The interval program of J^-1's entries, in three parts (design, pose, pair), and what the
    accuracy templates need to print around it."""

    n_act: int
    n_err: int
    actuators: tuple[str, ...]     # labels for comments
    errors: tuple[str, ...]
    explicit: bool
    constants: tuple[Constant, ...]
    design: Part
    pose: Part
    ops: tuple[Op, ...]            # the operations on both sides
    temps: tuple[str, ...]
    flags: tuple[str, ...]
    entries: tuple[tuple[int, int, str], ...]   # (row, column, operand) of the entries that are not 0
    reads: frozenset[str]          # operands the pair function reads (inputs among them)
    design_inputs: tuple[tuple[str, str], ...]
    pose_inputs: tuple[tuple[str, str], ...]

    @property
    def n_ops(self) -> int:
        return len(self.design.ops) + len(self.pose.ops) + len(self.ops)


def accuracy_plan(arch) -> AccuracyPlan | None:
    """The program of `arch`'s inverse Jacobian, or None when it declares neither actuators nor an
    explicit J^-1 (its module then has no accuracy entry point)."""
    from .schedule import _c_names, _lower_all, _part, _side

    matrix = arch.inverse_jacobian_matrix()
    if matrix is None:
        return None
    design_c = _c_names(arch.design_names, "p_")
    pose_c = _c_names(arch.pose_names, "q_")
    inputs = dict(zip(arch.design_symbols, design_c)) | dict(zip(arch.pose_symbols, pose_c))
    taken = set(arch.design_names) | set(arch.pose_names)
    n_act, n_err = matrix.shape
    cells = [(i, k) for i in range(n_act) for k in range(n_err) if matrix[i, k] != 0]
    labels = [f"inverse Jacobian entry ({i}, {k})" for i, k in cells]
    program, roots = _lower_all([[matrix[i, k]] for i, k in cells], inputs, taken, "a", labels)
    ops = program.ops
    producer = {t: j for j, op in enumerate(ops) for t in op.targets}
    # keep only the operations some entry needs (in program order: arguments first)
    needed: set[int] = set()
    stack = [r[0] for r in roots]
    while stack:
        j = producer.get(stack.pop())
        if j is None or j in needed:
            continue
        needed.add(j)
        stack.extend(ops[j].args)
    side: list[str] = []
    for op in ops:
        side.append(_side(op, producer, side, set(design_c), set(pose_c)))
    mixed = [op for j, op in enumerate(ops) if j in needed and side[j] == "mixed"]
    entries = tuple((i, k, r[0]) for (i, k), r in zip(cells, roots))
    read = {a for op in mixed for a in op.args} | {r for _, _, r in entries}
    design_ops = [op for j, op in enumerate(ops) if j in needed and side[j] == "design"]
    pose_ops = [op for j, op in enumerate(ops) if j in needed and side[j] == "pose"]
    if arch.actuators:
        act_labels = tuple(f"rho{i}" for i in range(n_act))
    else:
        act_labels = tuple(f"row {i}" for i in range(n_act))
    return AccuracyPlan(
        n_act=n_act, n_err=n_err, actuators=act_labels, errors=tuple(arch.error_coordinates),
        explicit=arch.explicit_inverse_jacobian is not None,
        constants=tuple(program.constants),
        design=_part(design_ops, read), pose=_part(pose_ops, read),
        ops=tuple(mixed), temps=tuple(t for op in mixed for t in op.targets),
        flags=tuple(op.flag for op in mixed if op.flag is not None),
        entries=entries, reads=frozenset(read),
        design_inputs=tuple(zip(design_c, arch.design_names)),
        pose_inputs=tuple(zip(pose_c, arch.pose_names)),
    )

