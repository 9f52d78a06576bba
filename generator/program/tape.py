"""Tapes: a straight-line program (generator/program/structure.py) as arrays, run by the fixed C
(templates/runtime/tape.c) without compiling anything. The same primitives in the same order as the
generated C, so the same enclosures: `ivdesign forms` measures rewritten forms this way. No sympy is
needed to run one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lowering import Program

# The operation codes of tape.c, in its order.
OPS = ("add", "sub", "neg", "mul", "div", "inv", "sqr", "powi", "powr", "sqrt", "exp", "log",
       "sin", "cos", "sincos", "tan", "asin", "acos", "atan", "abs", "min", "max", "atan2")
_CODE = {name: k for k, name in enumerate(OPS)}


@dataclass(frozen=True)
class Tape:
    """A program as arrays: ops (n_ops, 5) int32 rows (code, target, a, b, flag), slots 0..n_in-1 the
    inputs (in the order of `inputs`), then the constants (klo, khi), then the temporaries; per output
    its slot and its domain flags (flag_index[flag_start[o]:flag_start[o + 1]])."""

    inputs: tuple[str, ...]
    ops: np.ndarray
    n_slots: int
    klo: np.ndarray
    khi: np.ndarray
    n_flags: int
    out_slot: np.ndarray
    flag_start: np.ndarray
    flag_index: np.ndarray

    @property
    def n_outputs(self) -> int:
        return len(self.out_slot)


def _slots(program: Program, inputs: list[str]) -> tuple[dict[str, int], dict[str, int]]:
    """The slot of every operand (the inputs, then the constants, then the temporaries) and the index of
    every domain flag."""
    slot = {name: k for k, name in enumerate(inputs)}
    for k in program.constants:
        slot[k.name] = len(slot)
    for op in program.ops:
        for t in op.targets:
            slot[t] = len(slot)
    return slot, {f: k for k, f in enumerate(program.flags)}


def tape_of(program: Program, inputs: list[str], roots: list[str], flags_of: list[list[str]]) -> Tape:
    """The tape of `program` with the input operands `inputs` (C names, in slot order), computing the
    operands `roots` with, for each, the domain flags `flags_of` it depends on."""
    slot, flag = _slots(program, inputs)
    rows = []
    for op in program.ops:
        a = slot[op.args[0]]
        if op.func == "sincos":
            b = slot[op.targets[1]]
        elif op.func == "powi":
            b = op.power
        else:
            b = slot[op.args[1]] if len(op.args) > 1 else -1
        rows.append((_CODE[op.func], slot[op.targets[0]], a, b, flag[op.flag] if op.flag is not None else -1))
    starts = np.cumsum([0] + [len(f) for f in flags_of]).astype(np.int32)
    return Tape(tuple(inputs), np.array(rows, dtype=np.int32).reshape(-1, 5), len(slot),
                np.array([k.lo for k in program.constants]), np.array([k.hi for k in program.constants]),
                len(flag), np.array([slot[r] for r in roots], dtype=np.int32), starts,
                np.array([flag[f] for fs in flags_of for f in fs], dtype=np.int32))


# The domain guards of the contraction (templates/runtime/contract.c): for each function defined on part
# of the line, its argument (by position) and the closed sets where that argument leaves the domain
# (each a part of the complement's closure: a superset of where the function is undefined).
GUARDS = {
    "sqrt": ((0, -np.inf, 0.0),), "log": ((0, -np.inf, 0.0),), "powr": ((0, -np.inf, 0.0),),
    "inv": ((0, 0.0, 0.0),), "div": ((1, 0.0, 0.0),), "atan2": ((1, 0.0, 0.0),),
    "asin": ((0, -np.inf, -1.0), (0, 1.0, np.inf)), "acos": ((0, -np.inf, -1.0), (0, 1.0, np.inf)),
    "tan": ((0, -np.inf, np.inf),),
}


@dataclass(frozen=True)
class ContractTape:
    """A constraints tape with owners, for contraction (templates/runtime/contract.c): `tape` (its outputs
    the constraints' g), per operation the owners it is computed for (owners (n_ops, words) uint64:
    constraints 0..nc-1, then the guards), per guard its root slot, the interval where its argument
    leaves the domain (guard_lo, guard_hi) and the flag of its operation, per constraint its guards and
    whether it is strict (g < 0: the inner contraction must prove g < 0 on the faces it shares too)."""

    tape: Tape
    n_design: int
    owners: np.ndarray
    root: np.ndarray
    guard_lo: np.ndarray
    guard_hi: np.ndarray
    guard_flag: np.ndarray
    cguard_start: np.ndarray
    cguard_index: np.ndarray
    strict: np.ndarray

    @property
    def n_constraints(self) -> int:
        return self.tape.n_outputs


def contract_tape_of(program: Program, inputs: list[str], n_design: int, owner_roots: list[list[str]],
                     strict: list[bool] | None = None) -> ContractTape:
    """The contraction tape of `program`: constraint k's value is owner_roots[k][0], the others of its
    roots (the domain guards a rewritten form keeps evaluating) are part of its relation too; `strict[k]`:
    constraint k is g < 0 (default: none is)."""
    from .structure import closure, producers

    ops = program.ops
    producer = producers(ops)
    guards = []  # (operation index, argument position, lo, hi)
    for i, op in enumerate(ops):
        for position, lo, hi in GUARDS.get(op.func, ()):
            guards.append((i, position, lo, hi))
    roots = owner_roots + [[ops[i].args[position]] for i, position, _, _ in guards]
    users, flags_of = closure(ops, producer, roots)
    nc = len(owner_roots)
    tape = tape_of(program, inputs, [r[0] for r in owner_roots], flags_of[:nc])
    words = max(1, (len(roots) + 63) // 64)
    owners = np.zeros((len(ops), words), dtype=np.uint64)
    for i, u in enumerate(users):
        for j in u:
            owners[i, j // 64] |= np.uint64(1) << np.uint64(j % 64)
    # a constraint's guards: those of the domain operations it is computed with
    of = [[g for g, (i, _, _, _) in enumerate(guards) if k in users[i]] for k in range(nc)]
    slot, flag = _slots(program, inputs)
    return ContractTape(
        tape, n_design, owners,
        np.array([slot[r[0]] for r in roots], dtype=np.int32),
        np.array([lo for _, _, lo, _ in guards], dtype=np.float64),
        np.array([hi for _, _, _, hi in guards], dtype=np.float64),
        np.array([flag[ops[i].flag] for i, _, _, _ in guards], dtype=np.int32),
        np.cumsum([0] + [len(g) for g in of]).astype(np.int32),
        np.array([g for gs in of for g in gs], dtype=np.int32),
        np.array([bool(x) for x in (strict or [False] * nc)], dtype=np.int32))


_C_ARRAYS = (  # (ivd_ctape's field, the ContractTape's (or its tape's) attribute, C type), in ivd_ctape's order
    ("ops", "ops", "int32_t"), ("owners", "owners", "uint64_t"), ("klo", "klo", "double"), ("khi", "khi", "double"),
    ("root", "root", "int32_t"), ("guard_lo", "guard_lo", "double"), ("guard_hi", "guard_hi", "double"),
    ("guard_flag", "guard_flag", "int32_t"), ("cflag_start", "flag_start", "int32_t"),
    ("cflag_index", "flag_index", "int32_t"), ("cguard_start", "cguard_start", "int32_t"),
    ("cguard_index", "cguard_index", "int32_t"), ("strict", "strict", "int32_t"))


def c_arrays_of(ct: ContractTape) -> tuple[list[int], list[tuple[str, str, np.ndarray]]]:
    """The sizes (ivd_ctape's, in order) and the arrays (field name, C type, values) of `ct`."""
    t = ct.tape
    sizes = [len(t.ops), ct.owners.shape[1], t.n_slots, len(t.inputs), len(t.klo), t.n_flags, ct.n_constraints,
             len(ct.guard_lo), ct.n_design]
    return sizes, [(field, ctype, getattr(ct, attr) if hasattr(ct, attr) else getattr(t, attr))
                   for field, attr, ctype in _C_ARRAYS]


def c_arrays(ct: ContractTape) -> tuple[list[int], list[dict]]:
    """The sizes and the arrays of `ct` as C initialisers (templates/contract_tape.c.j2)."""
    from ..model.constants import c_double

    sizes, arrays = c_arrays_of(ct)
    out = []
    for name, ctype, values in arrays:
        per_row = values.shape[1] if values.ndim == 2 else 8
        flat = values.reshape(-1)
        if ctype == "double":
            text = [c_double(float(x)) for x in flat]
        elif ctype == "uint64_t":
            text = [f"0x{int(x):x}ULL" for x in flat]
        else:
            text = [str(int(x)) for x in flat]
        rows = [", ".join(text[k:k + per_row]) for k in range(0, len(text), per_row)] or ["0"]
        out.append({"name": name, "ctype": ctype, "size": max(1, len(flat)), "rows": rows})
    return sizes, out
