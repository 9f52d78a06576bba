"""Tapes: a straight-line program (generator/program.py) as arrays, run by the fixed C (templates/runtime/
tape.c) without compiling anything. The same primitives in the same order as the generated C, so the
same enclosures: `ivdesign forms` measures rewritten forms this way. No sympy is needed to run one.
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


def tape_of(program: Program, inputs: list[str], roots: list[str], flags_of: list[list[str]]) -> Tape:
    """The tape of `program` with the input operands `inputs` (C names, in slot order), computing the
    operands `roots` with, for each, the domain flags `flags_of` it depends on."""
    slot = {name: k for k, name in enumerate(inputs)}
    for k in program.constants:
        slot[k.name] = len(slot)
    flag = {f: k for k, f in enumerate(program.flags)}
    rows = []
    for op in program.ops:
        for t in op.targets:
            slot[t] = len(slot)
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
