"""The accuracy plan: the interval programs of the inverse Jacobian J^-1(P, Q) of section 2.3 of the paper.

J^-1 maps pose errors to actuator errors (equation 23: Delta rho = J^-1 Delta X). It is the file's
explicit matrix when it gives one (e.g. the rows of equation 12), else d rho / d X, X the error
coordinates (analysis.inverse_jacobian). Its entries are lowered and scheduled like the constraints (shared
subexpressions, operations on design or pose parameters alone computed once per box of that side),
into an `AccuracyPlan` that templates/accuracy.c.j2 prints; the linear algebra over the interval
matrix (regularity, the enclosure of J = (J^-1)^-1, the two accuracy tests) is fixed C in that template.

For the centred forms of that template (used where the natural enclosure leaves the certified test
undecided), the plan also holds one program per parameter J^-1 depends on: the derivatives of the
entries by it (sympy), scheduled the same way (`JinvGradient`). The template also cuts the design box
of a pair left undecided (`split_depth`), and reuses results across pairs that differ only in design
parameters none of the programs reads (`design_read`).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy

from ..cores import fork_map
from ..symbolic.analysis import inverse_jacobian, smooth
from .structure import Inputs, SidedProgram, inputs_of, sided_program


@dataclass(frozen=True)
class AccuracyPlan:
    """The interval program of J^-1's entries, in three parts (design, pose, pair), and what the
    accuracy templates need to print around it."""

    n_act: int
    n_err: int
    actuators: tuple[str, ...]     # labels for comments
    errors: tuple[str, ...]
    explicit: bool
    program: SidedProgram           # the entries' program (constants, design, pose and pair parts)
    entries: tuple[tuple[int, int, str], ...]   # (row, column, operand) of the entries that are not 0
    design_inputs: tuple[tuple[str, str], ...]
    pose_inputs: tuple[tuple[str, str], ...]
    gradients: tuple["JinvGradient", ...] = ()  # derivative programs for the centred form
    split_depth: int = 0           # cuts of the design box inside the certified test (0: none)
    design_read: tuple[bool, ...] = ()  # per design parameter: does any of the programs read it?

    # the program's parts, as the templates read them
    constants = property(lambda self: self.program.constants)
    design = property(lambda self: self.program.design)
    pose = property(lambda self: self.program.pose)
    ops = property(lambda self: self.program.ops)
    temps = property(lambda self: self.program.temps)
    flags = property(lambda self: self.program.flags)
    reads = property(lambda self: self.program.reads)

    @property
    def n_ops(self) -> int:
        return len(self.design.ops) + len(self.pose.ops) + len(self.ops)


@dataclass(frozen=True)
class JinvGradient:
    """The derivatives d J^-1_ik / d v over the pair for one parameter v (of the design or the pose), for
    the mean-value (centred) form of J^-1: slot i * NX + k. One program per parameter keeps the
    generated functions small (compile time); parameters J^-1 does not depend on have none."""

    side: str                      # "design" or "pose"
    index: int                     # of the parameter on its side
    name: str
    program: SidedProgram

    @property
    def cname(self) -> str:
        return f"{self.side}{self.index}"


# How many times the certified test may cut a design box it leaves undecided (in two, along the parameter
# that moves C J^-1 most, as the centred forms measure it): up to 2**SPLIT_DEPTH parts. Only with the
# centred forms (the cut is chosen from them).
SPLIT_DEPTH = 4

_ROUGH = "rough"  # a derivative that is not smooth where it is defined: no centred form at all


def _gradient(task) -> JinvGradient | str | None:
    """The derivative program of J^-1's entries by one parameter (task: (side, j)), None when J^-1 does
    not depend on it, _ROUGH when a derivative is not smooth. Reads the job's context (_GRADIENT_JOB)."""
    side, j = task
    arch, inputs, matrix, cells, labels, act_labels, err_labels = _GRADIENT_JOB[0]
    symbols, names, prefix = ((arch.design_symbols, arch.design_names, "ag") if side == "design"
                              else (arch.pose_symbols, arch.pose_names, "ah"))
    v, n_err = symbols[j], matrix.shape[1]
    exprs, slots, comments, glabels = [], [], [], []
    for (i, k), label in zip(cells, labels):
        if v not in matrix[i, k].free_symbols:
            continue
        d = sympy.diff(matrix[i, k], v)
        if d == 0:
            continue
        if not smooth(d):
            return _ROUGH
        exprs.append(d)
        slots.append(i * n_err + k)
        comments.append(f"d ({act_labels[i]}, {err_labels[k]}) / d {names[j]}")
        glabels.append(f"the derivative of the {label} by {names[j]}")
    if not exprs:
        return None
    return JinvGradient(side, j, names[j], sided_program(inputs, exprs, slots, comments, glabels, f"{prefix}{j}_"))


_GRADIENT_JOB: list = []  # the context of _gradient, inherited by forked workers


def _gradients(arch, inputs: Inputs, matrix: sympy.Matrix, cells: list[tuple[int, int]], labels: list[str],
               act_labels, err_labels) -> tuple[JinvGradient, ...]:
    """The derivative programs of the entries, one per parameter J^-1 depends on; () when an entry is
    not smooth where it is defined (expressions.NOT_SMOOTH). The parameters' programs are derived (sympy,
    the longest part of generating a module with accuracy code) by forked processes, one per core: each
    is a function of the matrix alone, so the result does not depend on how they are shared out."""
    if not all(smooth(matrix[i, k]) for i, k in cells):
        return ()
    tasks = [("design", j) for j in range(len(arch.design))] + [("pose", j) for j in range(len(arch.pose))]
    _GRADIENT_JOB[:] = [(arch, inputs, matrix, cells, labels, act_labels, err_labels)]
    try:
        results = fork_map(_gradient, tasks)
    finally:
        _GRADIENT_JOB.clear()
    if any(r == _ROUGH for r in results):
        return ()
    return tuple(r for r in results if r is not None)


def accuracy_plan(arch) -> AccuracyPlan | None:
    """The program of `arch`'s inverse Jacobian, or None when it declares neither actuators nor an
    explicit J^-1 (its module then has no accuracy entry point)."""
    matrix = inverse_jacobian(arch)
    if matrix is None:
        return None
    inputs = inputs_of(arch)
    n_act, n_err = matrix.shape
    if arch.actuators:
        act_labels = tuple(f"rho{i}" for i in range(n_act))
    else:
        act_labels = tuple(f"row {i}" for i in range(n_act))
    err_labels = tuple(arch.error_coordinates)
    cells = [(i, k) for i in range(n_act) for k in range(n_err) if matrix[i, k] != 0]
    labels = [f"inverse Jacobian entry ({i}, {k})" for i, k in cells]
    gradients = _gradients(arch, inputs, matrix, cells, labels, act_labels, err_labels)
    prog = sided_program(inputs, [matrix[i, k] for i, k in cells], [i * n_err + k for i, k in cells],
                         [f"({act_labels[i]}, {err_labels[k]})" for i, k in cells], labels, "a")
    return AccuracyPlan(
        n_act=n_act, n_err=n_err, actuators=act_labels, errors=err_labels,
        explicit=arch.explicit_inverse_jacobian is not None, program=prog,
        entries=tuple((i, k, r) for (i, k), (_, r, _) in zip(cells, prog.entries)),
        design_inputs=inputs.design,
        pose_inputs=inputs.pose,
        gradients=gradients,
        split_depth=SPLIT_DEPTH if gradients else 0,
        design_read=_design_read(inputs.design_c, (prog,) + tuple(g.program for g in gradients)),
    )


def _design_read(design_c: list[str], programs) -> tuple[bool, ...]:
    """Which design inputs the C of these programs reads (in any of their parts): the accuracy tests
    depend on the others not at all, so the batch may reuse the results of a pair for another that
    differs only in those (the solver bisects them too: the stroke s for the wrist)."""
    read: set[str] = set()
    for p in programs:
        read |= set(p.reads) | set(p.design.reads) | set(p.pose.reads)
    return tuple(c in read for c in design_c)
