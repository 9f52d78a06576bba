"""The program layer: straight-line interval programs and their structure, shared by every plan.

A program (lowering.Program) is a list of operations, each one runtime call with its result in a
temporary. The plans (schedule.py for the constraints, refinement.py for the derivative forms,
accuracy.py for J^-1) all cut programs the same ways, defined here:

- by side: operations on design parameters alone, on pose parameters alone, or on both (`sides`): the
  first two are computed once per design box or pose box (`Part`), not once per pair;
- by owner: each output belongs to an owner (a constraint, a guarded sub-expression, ...); every
  operation is tagged with the owners that need it (`closure`) and the operations needed by the same
  owners stand together (`Group`), so that the C computes a group only for the owners asked for.

`Inputs` are the C names of the design and pose parameters. Nothing here iterates over sets or
hash-ordered dicts: the C is byte-identical across runs and PYTHONHASHSEED values.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import sympy

from .lowering import Constant, Op, Program, lower_all

__all__ = ["Constant", "Op", "Program", "Inputs", "inputs_of", "Group", "Part", "part", "closure", "grouped",
           "own_and_shared", "by_users", "check_order", "sides", "producers", "Owned", "owned",
           "SidedProgram", "sided_program"]


# -- the inputs ----------------------------------------------------------------------------------------
def c_names(names: list[str], prefix: str) -> list[str]:
    """C identifiers for parameter names: prefix + the name with other characters replaced."""
    out, seen = [], set()
    for i, name in enumerate(names):
        base = prefix + re.sub(r"[^A-Za-z0-9_]", "_", name)
        cname = base if base not in seen else f"{base}_{i}"
        seen.add(cname)
        out.append(cname)
    return out


@dataclass(frozen=True)
class Inputs:
    """The C names of an architecture's parameters: design ones p_<name>, pose ones q_<name>."""

    design: tuple[tuple[str, str], ...]   # (C name, parameter name), in architecture order
    pose: tuple[tuple[str, str], ...]
    symbols: dict                         # sympy symbol -> C name
    taken: frozenset[str]                 # the parameters' names (fresh names avoid them)

    @property
    def design_c(self) -> list[str]:
        return [c for c, _ in self.design]

    @property
    def pose_c(self) -> list[str]:
        return [c for c, _ in self.pose]


def inputs_of(arch) -> Inputs:
    design_c = c_names(arch.design_names, "p_")
    pose_c = c_names(arch.pose_names, "q_")
    symbols = dict(zip(arch.design_symbols, design_c)) | dict(zip(arch.pose_symbols, pose_c))
    return Inputs(tuple(zip(design_c, arch.design_names)), tuple(zip(pose_c, arch.pose_names)), symbols,
                  frozenset(arch.design_names) | frozenset(arch.pose_names))


# -- structure -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Group:
    """Consecutive operations needed by the same owners (`users`, sorted indices)."""

    users: tuple[int, ...]
    ops: tuple[Op, ...]


@dataclass(frozen=True)
class Part:
    """Operations on one side's parameters alone (design or pose), computed once per box of that side
    and shared by all its pairs: `exports` and `flags` are what the pair evaluation reads of them."""

    ops: tuple[Op, ...]
    exports: tuple[str, ...]
    flags: tuple[str, ...]
    temps: tuple[str, ...]
    reads: frozenset[str]


def part(ops: list[Op], read: set[str]) -> Part:
    """The Part of `ops`, exporting the temporaries in `read` (what the operations on both sides read)."""
    return Part(tuple(ops), tuple(t for op in ops for t in op.targets if t in read),
                tuple(op.flag for op in ops if op.flag is not None),
                tuple(t for op in ops for t in op.targets), frozenset(a for op in ops for a in op.args))


def producers(ops: list[Op]) -> dict[str, int]:
    """Temporary -> index of the operation computing it."""
    return {t: i for i, op in enumerate(ops) for t in op.targets}


def closure(ops: list[Op], producer: dict[str, int], owner_roots: list[list[str]]):
    """For every operation, the owners needing it; for every owner, its domain flags (program order)."""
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


def grouped(ops: list[Op], order: list[int], users: list[set[int]]) -> list[Group]:
    """Consecutive operations with the same users, in the given order."""
    groups: list[Group] = []
    for i in order:
        key = tuple(sorted(users[i]))
        if groups and groups[-1].users == key:
            groups[-1] = Group(key, groups[-1].ops + (ops[i],))
        else:
            groups.append(Group(key, (ops[i],)))
    return groups


def own_and_shared(groups: list[Group], n_owners: int) -> tuple[list[Group], list[Group | None]]:
    """The groups used by several owners, and per owner the group only it uses (None when it has none)."""
    own: list[Group | None] = [None] * n_owners
    shared = []
    for g in groups:
        if len(g.users) == 1:
            own[g.users[0]] = g
        else:
            shared.append(g)
    return shared, own


def by_users(users: list[set[int]], keep) -> list[int]:
    """Operations ordered by decreasing number of users (stable): an operation's users include those
    of every operation reading it, so every operation comes after its arguments."""
    order = sorted(range(len(users)), key=lambda i: (-len(users[i]), sorted(users[i]), i))
    return [i for i in order if users[i] and keep(i)]


def check_order(groups: list[Group], producer: dict[str, int], defined: set[str]) -> None:
    """Every operand is computed before it is read (an assertion on the scheduling, not on user input)."""
    defined = set(defined)
    for g in groups:
        for op in g.ops:
            for a in op.args:
                if a in producer and a not in defined:
                    raise AssertionError(f"scheduling bug: {a} used before it is computed")
            defined.update(op.targets)


def sides(ops: list[Op], inputs: Inputs) -> list[str]:
    """Per operation (in program order): 'design' or 'pose' when it reads only that side's parameters
    (and constants, which are folded, so an operation on constants alone does not occur), else 'mixed'."""
    producer = producers(ops)
    design, pose = set(inputs.design_c), set(inputs.pose_c)
    out: list[str] = []
    for op in ops:  # arguments come first
        seen = set()
        for a in op.args:
            if a in producer:
                seen.add(out[producer[a]])
            elif a in design:
                seen.add("design")
            elif a in pose:
                seen.add("pose")
        out.append("design" if seen <= {"design"} else ("pose" if seen <= {"pose"} else "mixed"))
    return out


# -- programs with outputs per owner ------------------------------------------------------------------------
@dataclass(frozen=True)
class Owned:
    """A program computing outputs per owner: OUT[owner * stride + slot] for each (owner, slot, operand)
    of `outputs`, OF[owner] the domain flags they depend on. `loads` are the inputs it reads, as (C name,
    index in the input array X). Owners in `rough` have a derivative that cannot be enclosed (|x|, min,
    max, or a function without a printer): their flag is always set, so that no refinement uses them."""

    constants: tuple[Constant, ...]
    shared: tuple[Group, ...]
    own: tuple[Group | None, ...]
    outputs: tuple[tuple[int, int, str], ...]
    flags: tuple[tuple[str, ...], ...]
    all_flags: tuple[str, ...]
    temps: tuple[str, ...]
    loads: tuple[tuple[str, int], ...]
    stride: int
    rough: frozenset[int] = frozenset()

    @property
    def n_owners(self) -> int:
        return len(self.own)

    def flag_of(self, owner: int) -> str:
        if owner in self.rough:
            return "IV_MAYBE_UNDEFINED"
        return " | ".join(self.flags[owner]) if self.flags[owner] else "0u"


def owned(exprs_by_owner: list[list[sympy.Expr]], slots_by_owner: list[list[int]], inputs: dict,
          order: list[sympy.Symbol], taken: set[str], prefix: str, labels: list[str], stride: int,
          rough=()) -> Owned:
    """Lower one list of expressions per owner into an Owned program; `order` gives each input's index."""
    program, roots = lower_all(exprs_by_owner, inputs, taken, prefix, labels)
    ops = program.ops
    producer = producers(ops)
    users, flags_of = closure(ops, producer, roots)
    groups = grouped(ops, by_users(users, lambda i: True), users)
    check_order(groups, producer, set())
    shared, own = own_and_shared(groups, len(roots))
    outputs = tuple((j, v, r) for j, (vs, rs) in enumerate(zip(slots_by_owner, roots)) for v, r in zip(vs, rs))
    used = [op for grp in groups for op in grp.ops]
    reads = {a for op in used for a in op.args} | {r for _, _, r in outputs}
    loads = tuple((inputs[s], i) for i, s in enumerate(order) if inputs[s] in reads)
    return Owned(tuple(program.constants), tuple(shared), tuple(own), outputs, tuple(tuple(f) for f in flags_of),
                 tuple(op.flag for op in used if op.flag is not None), tuple(t for op in used for t in op.targets),
                 loads, stride, frozenset(rough))


# -- programs in three parts (design, pose, pair) writing slots ------------------------------------------
@dataclass(frozen=True)
class SidedProgram:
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


def sided_program(inputs: Inputs, exprs: list[sympy.Expr], slots: list[int], comments: list[str],
                  labels: list[str], prefix: str) -> SidedProgram:
    """Lower expressions (one per slot) into a SidedProgram, keeping only the operations they need."""
    program, roots = lower_all([[e] for e in exprs], inputs.symbols, set(inputs.taken), prefix, labels)
    ops = program.ops
    producer = producers(ops)
    needed: set[int] = set()  # the operations some entry needs (in program order: arguments first)
    stack = [r[0] for r in roots]
    while stack:
        j = producer.get(stack.pop())
        if j is None or j in needed:
            continue
        needed.add(j)
        stack.extend(ops[j].args)
    side = sides(ops, inputs)
    mixed = [op for j, op in enumerate(ops) if j in needed and side[j] == "mixed"]
    entries = tuple((slot, r[0], c) for slot, r, c in zip(slots, roots, comments))
    read = {a for op in mixed for a in op.args} | {r for _, r, _ in entries}
    design_ops = [op for j, op in enumerate(ops) if j in needed and side[j] == "design"]
    pose_ops = [op for j, op in enumerate(ops) if j in needed and side[j] == "pose"]
    return SidedProgram(
        constants=tuple(program.constants), design=part(design_ops, read), pose=part(pose_ops, read),
        ops=tuple(mixed), temps=tuple(t for op in mixed for t in op.targets),
        flags=tuple(op.flag for op in mixed if op.flag is not None), entries=entries, reads=frozenset(read))
