"""Scheduling: an Architecture -> one straight-line program for all its constraints, in guarded groups.

Common subexpressions are shared across all constraints (`sympy.cse`, canonical order). Each operation is
then tagged with the set of constraints that need it, and operations are ordered so that those needed by
the same set stand together: the generated C computes a group only when one of its constraints is still
undecided for the pair (the caller's mask), so proved constraints cost nothing. Everything here is
deterministic (no iteration over sets or dicts keyed by hash), so the C source is byte-identical across
runs and PYTHONHASHSEED values.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import sympy

from ..errors import UnsupportedExpressionError
from ..model.expressions import find_unsupported
from ..symbolic.forms import Selection
from .lowering import lower_all
from .structure import (Constant, Group, Inputs, Op, Part, by_users, check_order, closure, grouped, inputs_of,
                        own_and_shared, part, producers, sides)

if TYPE_CHECKING:
    from ..model.architecture import Architecture


@dataclass(frozen=True)
class Output:
    """Constraint `index`: its value g is in `root`; `flags` are the domain flags it depends on."""

    index: int
    name: str
    text: str
    g_text: str
    kind: str
    strict: bool
    root: str
    flags: tuple[str, ...]


@dataclass(frozen=True)
class Plan:
    """Everything the templates need to print one module: the design part, the pose part, then the
    operations of the pairs in guarded groups."""

    design_inputs: tuple[tuple[str, str], ...]  # (C name, parameter name), in architecture order
    pose_inputs: tuple[tuple[str, str], ...]
    constants: tuple[Constant, ...]
    design: Part
    pose: Part
    read_in_pairs: frozenset[str]   # operands the pair evaluation reads
    shared: tuple[Group, ...]  # groups used by more than one constraint, widest first
    own: tuple[Group | None, ...]  # per constraint: the operations only it uses
    outputs: tuple[Output, ...]
    flags: tuple[str, ...]
    temps: tuple[str, ...]
    selection: str = "natural"
    forms: tuple[str, ...] | None = None   # each constraint's form by name (Selection.forms)
    cut: tuple[tuple[str, str], ...] = ()  # rewrites over their budget (Selection.cut)
    values: frozenset[str] = frozenset()   # temporaries the values of g need (not the guards'): the point evaluator's
    # set by refinement.refined (which builds on this module): the derivative-based forms' programs
    gradient: Any = None   # refinement.GradientPlan | None
    guards: Any = None     # refinement.GuardPlan | None: their guarded forms, where a constraint is partly defined

    @property
    def n_ops(self) -> int:
        return (len(self.design.ops) + len(self.pose.ops) + sum(len(g.ops) for g in self.shared)
                + sum(len(g.ops) for g in self.own if g))

    @property
    def n_constraints(self) -> int:
        return len(self.outputs)

    @property
    def words(self) -> int:
        """64-bit words in a constraint mask."""
        return max(1, (len(self.outputs) + 63) // 64)

    @property
    def n_guards(self) -> int:
        """Guarded sub-expressions of the derivative-based forms (0 without them)."""
        return self.guards.n_guards if self.guards else 0

    @property
    def refine_words(self) -> int:
        """64-bit words in a mask of constraints or of guarded sub-expressions."""
        return max(self.words, (self.n_guards + 63) // 64)


def natural(arch: Architecture) -> Selection:
    return Selection("natural", tuple(c.g for c in arch.constraints), tuple(() for _ in arch.constraints))


def plan(arch: Architecture, selection: Selection | None = None) -> Plan:
    """Lower and schedule every constraint of `arch` (raises UnsupportedExpressionError). The plan has
    no derivative-based refinement: `refinement.refined` adds it."""
    selection = selection or natural(arch)
    for c, g in zip(arch.constraints, selection.gs):
        bad = find_unsupported(g)
        if bad is not None:
            raise UnsupportedExpressionError(f"{bad[1]}: {bad[0]}", item=f"constraint '{c.name}'")
    inputs = inputs_of(arch)
    program, roots = lower_all([[g, *guards] for g, guards in zip(selection.gs, selection.guards)],
                               inputs.symbols, set(inputs.taken), "", constraint_labels(arch))
    return _schedule(arch, selection, program.ops, program.constants, roots, inputs)


def constraints_tape(arch: Architecture, selection: Selection):
    """The constraints of `selection` as a tape (generator/program/tape.py: run without compiling), with the same
    enclosures and domain flags as the plan's module; its inputs are the design, then the pose parameters."""
    from .tape import tape_of

    inputs = inputs_of(arch)
    program, roots = lower_all([[g, *guards] for g, guards in zip(selection.gs, selection.guards)],
                               inputs.symbols, set(inputs.taken), "", constraint_labels(arch))
    _, flags_of = closure(program.ops, producers(program.ops), roots)
    return tape_of(program, inputs.design_c + inputs.pose_c, [r[0] for r in roots], flags_of)


def contract_tape(arch: Architecture, selection: Selection):
    """The constraints of `selection` as a contraction tape (generator/program/tape.py ContractTape), inputs the
    design, then the pose parameters."""
    from .tape import contract_tape_of

    inputs = inputs_of(arch)
    program, roots = lower_all([[g, *guards] for g, guards in zip(selection.gs, selection.guards)],
                               inputs.symbols, set(inputs.taken), "", constraint_labels(arch))
    return contract_tape_of(program, inputs.design_c + inputs.pose_c, len(inputs.design), roots,
                            [c.strict for c in arch.constraints])


def constraint_labels(arch: Architecture) -> list[str]:
    """How error messages name each constraint."""
    return [f"constraint '{c.name}'" for c in arch.constraints]


def _schedule(arch: Architecture, selection: Selection, ops: list[Op], constants: list[Constant],
              owner_roots: list[list[str]], inputs: Inputs) -> Plan:
    producer = producers(ops)
    users, flags_of = closure(ops, producer, owner_roots)
    roots = [r[0] for r in owner_roots]  # g itself; the rest are the domain guards
    # Operations on one side's parameters alone (design or pose): computed once per box of that side.
    side = sides(ops, inputs)
    order = by_users(users, lambda i: side[i] == "mixed")  # unused operations are dropped
    read = {a for i in order for a in ops[i].args} | set(roots)
    design_ops = [op for i, op in enumerate(ops) if side[i] == "design" and users[i]]
    pose_ops = [op for i, op in enumerate(ops) if side[i] == "pose" and users[i]]
    groups = grouped(ops, order, users)
    check_order(groups, producer, {t for op in design_ops + pose_ops for t in op.targets})
    shared, own = own_and_shared(groups, len(roots))
    outputs = tuple(
        Output(j, c.name, c.text, str(g), c.kind, c.strict, roots[j], tuple(flags_of[j]))
        for j, (c, g) in enumerate(zip(arch.constraints, selection.gs)))
    used = [ops[i] for i in order]
    value_users, _ = closure(ops, producer, [[r] for r in roots])
    values = frozenset(t for i, op in enumerate(ops) if value_users[i] for t in op.targets)
    return Plan(
        design_inputs=inputs.design,
        pose_inputs=inputs.pose,
        constants=tuple(constants),
        design=part(design_ops, read),
        pose=part(pose_ops, read),
        read_in_pairs=frozenset(read),
        shared=tuple(shared),
        own=tuple(own),
        outputs=outputs,
        flags=tuple(op.flag for op in used if op.flag is not None),
        temps=tuple(t for op in used for t in op.targets),
        selection=selection.name, forms=selection.forms, cut=selection.cut,
        values=values,
    )
