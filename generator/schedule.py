"""Scheduling: an Architecture -> one straight-line program for all its constraints, in guarded groups.

Common subexpressions are shared across all constraints (`sympy.cse`, canonical order). Each operation is
then tagged with the set of constraints that need it, and operations are ordered so that those needed by
the same set stand together: the generated C computes a group only when one of its constraints is still
undecided for the pair (the caller's mask), so proved constraints cost nothing. Everything here is
deterministic (no iteration over sets or dicts keyed by hash), so the C source is byte-identical across
runs and PYTHONHASHSEED values.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy

from .architecture import Architecture
from .errors import UnsupportedExpressionError
from .lowering import Constant, Lowerer, Op, find_unsupported, sincos_arguments

if TYPE_CHECKING:  # refinement imports this module
    from .refinement import GradientPlan, GuardPlan


@dataclass(frozen=True)
class Group:
    """Consecutive operations needed by the same constraints (`users`, sorted indices)."""

    users: tuple[int, ...]
    ops: tuple[Op, ...]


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
class Part:
    """Operations on one side's parameters alone (design or pose), computed once per box of that side
    and shared by all its pairs: `exports` and `flags` are what the pair evaluation reads of them."""

    ops: tuple[Op, ...]
    exports: tuple[str, ...]
    flags: tuple[str, ...]
    temps: tuple[str, ...]
    reads: frozenset[str]


def _part(ops: list[Op], read: set[str]) -> Part:
    return Part(tuple(ops), tuple(t for op in ops for t in op.targets if t in read),
                tuple(op.flag for op in ops if op.flag is not None),
                tuple(t for op in ops for t in op.targets), frozenset(a for op in ops for a in op.args))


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
    gradient: "GradientPlan | None" = None   # derivative-based forms (generator/refinement.py)
    guards: "GuardPlan | None" = None        # their guarded forms, where a constraint is partly defined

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


def _c_names(names: list[str], prefix: str) -> list[str]:
    """C identifiers for parameter names: prefix + the name with other characters replaced."""
    out, seen = [], set()
    for i, name in enumerate(names):
        base = prefix + re.sub(r"[^A-Za-z0-9_]", "_", name)
        cname = base if base not in seen else f"{base}_{i}"
        seen.add(cname)
        out.append(cname)
    return out


def _cse_symbols(taken: set[str]):
    prefix = "cse"
    while any(n.startswith(prefix) for n in taken):
        prefix = "_" + prefix
    return sympy.numbered_symbols(prefix)


@dataclass(frozen=True)
class Selection:
    """What a module computes for each constraint: the expression of g (the constraint as written, or
    one of its forms), the original's domain guards (evaluated beside a form so that it keeps the
    constraint's domain), and which derivative-based refinements are generated ("centered",
    "monotone", "best" = both, or None)."""

    name: str
    gs: tuple[sympy.Expr, ...]
    guards: tuple[tuple[sympy.Expr, ...], ...]
    derivatives: str | None = None


def natural(arch: Architecture) -> Selection:
    return Selection("natural", tuple(c.g for c in arch.constraints), tuple(() for _ in arch.constraints))


def _lower_all(exprs_by_owner: list[list[sympy.Expr]], inputs: dict, taken: set[str], prefix: str,
               labels: list[str]):
    """Lower lists of expressions (one list per owner) with shared subexpressions: (program, roots)."""
    flat = [e for exprs in exprs_by_owner for e in exprs]
    replacements, reduced = sympy.cse(flat, symbols=_cse_symbols(taken), order="canonical")
    lowerer = Lowerer(inputs, sincos_arguments([e for _, e in replacements] + list(reduced)), prefix=prefix)
    for symbol, expr in replacements:
        lowerer.context = "a sub-expression shared by constraints"
        lowerer.alias(symbol, lowerer.lower(expr))
    roots, k = [], 0
    for label, exprs in zip(labels, exprs_by_owner):
        lowerer.context = label
        roots.append([lowerer.lower(e) for e in reduced[k:k + len(exprs)]])
        k += len(exprs)
    return lowerer.program, roots


def plan(arch: Architecture, selection: Selection | None = None) -> Plan:
    """Lower and schedule every constraint of `arch` (raises UnsupportedExpressionError)."""
    selection = selection or natural(arch)
    for c, g in zip(arch.constraints, selection.gs):
        bad = find_unsupported(g)
        if bad is not None:
            raise UnsupportedExpressionError(f"{bad[1]}: {bad[0]}", item=f"constraint '{c.name}'")
    design_c = _c_names(arch.design_names, "p_")
    pose_c = _c_names(arch.pose_names, "q_")
    inputs = dict(zip(arch.design_symbols, design_c)) | dict(zip(arch.pose_symbols, pose_c))
    taken = set(arch.design_names) | set(arch.pose_names)
    labels = [f"constraint '{c.name}'" for c in arch.constraints]
    program, roots = _lower_all([[g, *guards] for g, guards in zip(selection.gs, selection.guards)],
                                inputs, taken, "", labels)
    gradient = guards = None
    if selection.derivatives:
        from .refinement import gradient_plan, guard_plan  # refinement builds on this module's helpers

        gradient = gradient_plan(arch, selection, inputs, taken, labels)
        guards = guard_plan(arch, selection, inputs, taken, labels)
    return _schedule(arch, selection, program.ops, program.constants, roots, design_c, pose_c, gradient, guards)


def _closure(ops: list[Op], producer: dict[str, int], owner_roots: list[list[str]]):
    """For every operation, the owners (constraints) needing it; for every owner, its domain flags."""
    users: list[set[int]] = [set() for _ in ops]
    flags_of: list[list[str]] = []
    for j, roots in enumerate(owner_roots):
        stack, seen = list(roots), set()
        while stack:
            operand = stack.pop()
            i = producer.get(operand)
            if i is None or i in seen:
                continue
            seen.add(i)
            users[i].add(j)
            stack.extend(ops[i].args)
        flags_of.append([ops[i].flag for i in sorted(seen) if ops[i].flag is not None])
    return users, flags_of


def _grouped(ops: list[Op], order: list[int], users: list[set[int]]) -> list[Group]:
    """Consecutive operations with the same users, in the given order."""
    groups: list[Group] = []
    for i in order:
        key = tuple(sorted(users[i]))
        if groups and groups[-1].users == key:
            groups[-1] = Group(key, groups[-1].ops + (ops[i],))
        else:
            groups.append(Group(key, (ops[i],)))
    return groups


def _own_and_shared(groups: list[Group], n_owners: int) -> tuple[list[Group], list[Group | None]]:
    """The groups used by several owners, and per owner the group only it uses (None when it has none)."""
    own: list[Group | None] = [None] * n_owners
    shared = []
    for g in groups:
        if len(g.users) == 1:
            own[g.users[0]] = g
        else:
            shared.append(g)
    return shared, own


def _by_users(users: list[set[int]], keep) -> list[int]:
    """Operations ordered by decreasing number of users (stable): an operation's users include those
    of every operation reading it, so every operation comes after its arguments."""
    order = sorted(range(len(users)), key=lambda i: (-len(users[i]), sorted(users[i]), i))
    return [i for i in order if users[i] and keep(i)]


def _schedule(arch: Architecture, selection: Selection, ops: list[Op], constants: list[Constant],
              owner_roots: list[list[str]], design_c: list[str], pose_c: list[str],
              gradient: "GradientPlan | None", guards: "GuardPlan | None") -> Plan:
    producer = {t: i for i, op in enumerate(ops) for t in op.targets}
    users, flags_of = _closure(ops, producer, owner_roots)
    roots = [r[0] for r in owner_roots]  # g itself; the rest are the domain guards
    # Operations on one side's parameters alone (design or pose): computed once per box of that side.
    side: list[str] = []
    for op in ops:  # in program order: arguments come first
        side.append(_side(op, producer, side, set(design_c), set(pose_c)))
    order = _by_users(users, lambda i: side[i] == "mixed")  # unused operations are dropped
    read = {a for i in order for a in ops[i].args} | set(roots)
    design_ops = [op for i, op in enumerate(ops) if side[i] == "design" and users[i]]
    pose_ops = [op for i, op in enumerate(ops) if side[i] == "pose" and users[i]]
    groups = _grouped(ops, order, users)
    _check_order(groups, producer, {t for op in design_ops + pose_ops for t in op.targets})
    shared, own = _own_and_shared(groups, len(roots))
    outputs = tuple(
        Output(j, c.name, c.text, str(g), c.kind, c.strict, roots[j], tuple(flags_of[j]))
        for j, (c, g) in enumerate(zip(arch.constraints, selection.gs)))
    used = [ops[i] for i in order]
    return Plan(
        design_inputs=tuple(zip(design_c, arch.design_names)),
        pose_inputs=tuple(zip(pose_c, arch.pose_names)),
        constants=tuple(constants),
        design=_part(design_ops, read),
        pose=_part(pose_ops, read),
        read_in_pairs=frozenset(read),
        shared=tuple(shared),
        own=tuple(own),
        outputs=outputs,
        flags=tuple(op.flag for op in used if op.flag is not None),
        temps=tuple(t for op in used for t in op.targets),
        selection=selection.name,
        gradient=gradient,
        guards=guards,
    )


def _side(op: Op, producer: dict[str, int], sides: list[str], design: set[str], pose: set[str]) -> str:
    """'design' or 'pose' when the operation reads only that side's parameters (and constants)."""
    seen = set()
    for a in op.args:
        if a in producer:
            seen.add(sides[producer[a]])
        elif a in design:
            seen.add("design")
        elif a in pose:
            seen.add("pose")
    if seen <= {"design"}:
        return "design"  # an operation on constants alone does not occur: constants are folded
    if seen <= {"pose"}:
        return "pose"
    return "mixed"


def _check_order(groups: list[Group], producer: dict[str, int], defined: set[str]) -> None:
    defined = set(defined)
    for g in groups:
        for op in g.ops:
            for a in op.args:
                if a in producer and a not in defined:
                    raise AssertionError(f"scheduling bug: {a} used before it is computed")
            defined.update(op.targets)
