"""The inverse Jacobian J^-1(P, Q) of section 2.3 of the paper, and its interval program.

J^-1 maps pose errors to actuator errors (equation 23: Delta rho = J^-1 Delta X). It is the file's
explicit matrix when it gives one (e.g. the rows of equation 12), else derived here as d rho / d X,
X the error coordinates. Its entries are lowered and scheduled like the constraints (shared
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
    program: "EntryProgram"        # the entries' program (constants, design, pose and pair parts)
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
class EntryProgram:
    """One interval program over (design box, pose box) pairs, scheduled in three parts (design, pose,
    pair): `entries` are (slot, operand, comment) of the values it writes, the other slots being 0."""

    constants: tuple[Constant, ...]
    design: Part
    pose: Part
    ops: tuple[Op, ...]            # the operations on both sides
    temps: tuple[str, ...]
    flags: tuple[str, ...]
    entries: tuple[tuple[int, str, str], ...]
    reads: frozenset[str]          # operands the pair function reads (inputs among them)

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
    program: EntryProgram

    @property
    def cname(self) -> str:
        return f"{self.side}{self.index}"


# How many times the certified test may cut a design box it leaves undecided (in two, along the parameter
# that moves C J^-1 most, as the centred forms measure it): up to 2**SPLIT_DEPTH parts. Only with the
# centred forms (the cut is chosen from them).
SPLIT_DEPTH = 4

# Functions whose derivative formula does not prove differentiability where it is defined: a J^-1 with
# any of them gets no centred form (the natural enclosure only).
_NOT_SMOOTH = (sympy.Abs, sympy.Min, sympy.Max, sympy.sign, sympy.Heaviside, sympy.floor, sympy.ceiling,
               sympy.Piecewise, sympy.Derivative, sympy.Subs)


def _entry_program(arch, exprs: list[sympy.Expr], slots: list[int], comments: list[str], labels: list[str],
                   prefix: str) -> EntryProgram:
    from .schedule import _c_names, _lower_all, _part, _side

    design_c = _c_names(arch.design_names, "p_")
    pose_c = _c_names(arch.pose_names, "q_")
    inputs = dict(zip(arch.design_symbols, design_c)) | dict(zip(arch.pose_symbols, pose_c))
    taken = set(arch.design_names) | set(arch.pose_names)
    program, roots = _lower_all([[e] for e in exprs], inputs, taken, prefix, labels)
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
    entries = tuple((slot, r[0], c) for slot, r, c in zip(slots, roots, comments))
    read = {a for op in mixed for a in op.args} | {r for _, r, _ in entries}
    design_ops = [op for j, op in enumerate(ops) if j in needed and side[j] == "design"]
    pose_ops = [op for j, op in enumerate(ops) if j in needed and side[j] == "pose"]
    return EntryProgram(
        constants=tuple(program.constants), design=_part(design_ops, read), pose=_part(pose_ops, read),
        ops=tuple(mixed), temps=tuple(t for op in mixed for t in op.targets),
        flags=tuple(op.flag for op in mixed if op.flag is not None), entries=entries, reads=frozenset(read))


def _gradients(arch, matrix: sympy.Matrix, cells: list[tuple[int, int]], labels: list[str],
               act_labels, err_labels) -> tuple[JinvGradient, ...]:
    """The derivative programs of the entries, one per parameter J^-1 depends on; () when an entry is
    not smooth where it is defined (see _NOT_SMOOTH)."""
    if any(matrix[i, k].has(*_NOT_SMOOTH) for i, k in cells):
        return ()
    n_err = matrix.shape[1]
    out = []
    for side, symbols, names, prefix in (("design", arch.design_symbols, arch.design_names, "ag"),
                                         ("pose", arch.pose_symbols, arch.pose_names, "ah")):
        for j, v in enumerate(symbols):
            exprs, slots, comments, glabels = [], [], [], []
            for (i, k), label in zip(cells, labels):
                if v not in matrix[i, k].free_symbols:
                    continue
                d = sympy.diff(matrix[i, k], v)
                if d == 0:
                    continue
                if d.has(*_NOT_SMOOTH):
                    return ()
                exprs.append(d)
                slots.append(i * n_err + k)
                comments.append(f"d ({act_labels[i]}, {err_labels[k]}) / d {names[j]}")
                glabels.append(f"the derivative of the {label} by {names[j]}")
            if exprs:
                out.append(JinvGradient(side, j, names[j], _entry_program(arch, exprs, slots, comments, glabels,
                                                                          f"{prefix}{j}_")))
    return tuple(out)


def accuracy_plan(arch) -> AccuracyPlan | None:
    """The program of `arch`'s inverse Jacobian, or None when it declares neither actuators nor an
    explicit J^-1 (its module then has no accuracy entry point)."""
    from .schedule import _c_names

    matrix = arch.inverse_jacobian_matrix()
    if matrix is None:
        return None
    design_c = _c_names(arch.design_names, "p_")
    pose_c = _c_names(arch.pose_names, "q_")
    n_act, n_err = matrix.shape
    if arch.actuators:
        act_labels = tuple(f"rho{i}" for i in range(n_act))
    else:
        act_labels = tuple(f"row {i}" for i in range(n_act))
    err_labels = tuple(arch.error_coordinates)
    cells = [(i, k) for i in range(n_act) for k in range(n_err) if matrix[i, k] != 0]
    labels = [f"inverse Jacobian entry ({i}, {k})" for i, k in cells]
    gradients = _gradients(arch, matrix, cells, labels, act_labels, err_labels)
    prog = _entry_program(arch, [matrix[i, k] for i, k in cells], [i * n_err + k for i, k in cells],
                          [f"({act_labels[i]}, {err_labels[k]})" for i, k in cells], labels, "a")
    return AccuracyPlan(
        n_act=n_act, n_err=n_err, actuators=act_labels, errors=err_labels,
        explicit=arch.explicit_inverse_jacobian is not None, program=prog,
        entries=tuple((i, k, r) for (i, k), (_, r, _) in zip(cells, prog.entries)),
        design_inputs=tuple(zip(design_c, arch.design_names)),
        pose_inputs=tuple(zip(pose_c, arch.pose_names)),
        gradients=gradients,
        split_depth=SPLIT_DEPTH if gradients else 0,
        design_read=_design_read(design_c, (prog,) + tuple(g.program for g in gradients)),
    )


def _design_read(design_c: list[str], programs) -> tuple[bool, ...]:
    """Which design inputs the C of these programs reads (in any of their parts): the accuracy tests
    depend on the others not at all, so the batch may reuse the results of a pair for another that
    differs only in those (the solver bisects them too: the stroke s for the wrist)."""
    read: set[str] = set()
    for p in programs:
        read |= set(p.reads) | set(p.design.reads) | set(p.pose.reads)
    return tuple(c in read for c in design_c)
