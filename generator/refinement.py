"""Refinement programs: what the derivative-based forms (`--form centered|monotone|best`) evaluate
beside the natural enclosure of each constraint.

- The interval gradient of every constraint g_j over a pair, for the mean-value form and monotonicity
  (`GradientPlan`).
- The guarded form of a constraint that is only partly defined over a pair (`GuardPlan`): a square root
  whose argument dips below 0 somewhere in the pair, say. There, g's derivatives are undefined and the
  plain enclosure of the argument decides the domain. The guarded form splits g at its domain-restricted
  sub-expressions w_k = f_k(b_k) (the sqrt, log, division, ... nodes of the constraint as written):
  1. each argument b_k is refined by the derivative forms (it is defined and smooth where w_k is not);
  2. u_k = f_k(b_k) over that refined enclosure decides the domain (all defined, nowhere, or in part);
  3. g = H(x, u) with the u_k treated as variables of their own, ranging over their enclosures U_k:
     H is refined over X x U by the derivative forms again.
  This is sound at every defined point x of the pair: b_k(x) lies in b_k's enclosure, so (x, u(x))
  lies in X x U.

Each program is a straight-line program with outputs per owner (a constraint, or a guarded
sub-expression), in groups that the generated C computes only for the owners asked for (`Owned`).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy

from .lowering import Constant, find_unsupported
from .schedule import Group, _by_users, _check_order, _closure, _grouped, _lower_all, _own_and_shared

NOT_SMOOTH = (sympy.Abs, sympy.Min, sympy.Max)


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
    program, roots = _lower_all(exprs_by_owner, inputs, taken, prefix, labels)
    ops = program.ops
    producer = {t: i for i, op in enumerate(ops) for t in op.targets}
    users, flags_of = _closure(ops, producer, roots)
    groups = _grouped(ops, _by_users(users, lambda i: True), users)
    _check_order(groups, producer, set())
    shared, own = _own_and_shared(groups, len(roots))
    outputs = tuple((j, v, r) for j, (vs, rs) in enumerate(zip(slots_by_owner, roots)) for v, r in zip(vs, rs))
    used = [op for grp in groups for op in grp.ops]
    reads = {a for op in used for a in op.args} | {r for _, _, r in outputs}
    loads = tuple((inputs[s], i) for i, s in enumerate(order) if inputs[s] in reads)
    return Owned(tuple(program.constants), tuple(shared), tuple(own), outputs, tuple(tuple(f) for f in flags_of),
                 tuple(op.flag for op in used if op.flag is not None), tuple(t for op in used for t in op.targets),
                 loads, stride, frozenset(rough))


def _gradients(exprs: list[sympy.Expr], variables: list[sympy.Symbol]):
    """Per expression: its nonzero partial derivatives and their variables' indices; and the indices of
    the expressions whose derivatives cannot all be enclosed (then none is used)."""
    derivs, where, rough = [], [], []
    for j, g in enumerate(exprs):
        row, pos = [], []
        if g.has(*NOT_SMOOTH):
            rough.append(j)
        else:
            for v, sym in enumerate(variables):
                if g.has(sym):
                    d = sympy.diff(g, sym)
                    if d == 0:
                        continue
                    if find_unsupported(d) is not None or d.has(*NOT_SMOOTH):
                        rough.append(j)
                        row, pos = [], []
                        break
                    row.append(d)
                    pos.append(v)
        derivs.append(row)
        where.append(pos)
    return derivs, where, rough


@dataclass(frozen=True)
class GradientPlan:
    """d g_j / d x_v over a pair, for every constraint j and variable v (design, then pose parameters)."""

    program: Owned
    form_bits: int  # 1 centred, 2 monotone


def gradient_plan(arch, selection, inputs: dict, taken: set[str], labels: list[str]) -> GradientPlan:
    variables = arch.design_symbols + arch.pose_symbols
    derivs, where, rough = _gradients(list(selection.gs), variables)
    program = owned(derivs, where, inputs, variables, taken, "g", labels, len(variables), rough)
    return GradientPlan(program, {"centered": 1, "monotone": 2, "best": 3}[selection.derivatives])


def guard_argument(node: sympy.Expr) -> sympy.Expr:
    """b in w = f(b): the base of a power, the argument of a function."""
    return node.base if isinstance(node, sympy.Pow) else node.args[0]


@dataclass(frozen=True)
class GuardPlan:
    """The guarded forms: `nodes[k]` is the text of the domain-restricted sub-expression w_k = f_k(b_k),
    `of[j]` the indices k of constraint j's (empty: j has none, or its guarded form is not generated)."""

    nodes: tuple[str, ...]
    of: tuple[tuple[int, ...], ...]
    args: Owned        # b_k over X (owners k)
    args_grad: Owned   # d b_k / d x_v
    apply: Owned       # u_k = f_k(b_k) from the refined enclosures of b (input array B)
    h: Owned           # H_j(x, u) (owners j; inputs X then U)
    h_grad: Owned      # d H_j / d (x, u)

    @property
    def n_guards(self) -> int:
        return len(self.nodes)


def guard_plan(arch, selection, inputs: dict, taken: set[str], labels: list[str]) -> GuardPlan | None:
    """The guarded forms of the constraints whose original expression has domain-restricted
    sub-expressions (None when no constraint has any)."""
    from .forms import domain_guards

    per = [domain_guards(c.g) for c in arch.constraints]
    nodes = list(dict.fromkeys(n for guards in per for n in guards))
    if not nodes:
        return None
    variables = arch.design_symbols + arch.pose_symbols
    taken = set(taken)
    names = {str(s) for c in arch.constraints for s in c.g.free_symbols} | taken
    fresh = "_w"
    while any(n.startswith(fresh) for n in names):
        fresh = "_" + fresh
    # plain symbols (not Dummy, whose sort key depends on a counter): the C stays byte-identical
    betas = [sympy.Symbol(f"{fresh}b{k}", real=True) for k in range(len(nodes))]
    us = [sympy.Symbol(f"{fresh}u{k}", real=True) for k in range(len(nodes))]
    beta_in = {b: f"b{k}" for k, b in enumerate(betas)}
    u_in = {u: f"u{k}" for k, u in enumerate(us)}
    taken |= set(beta_in.values()) | set(u_in.values())
    node_labels = [f"sub-expression {n}" for n in nodes]
    arguments = [guard_argument(n) for n in nodes]
    args = owned([[b] for b in arguments], [[0]] * len(nodes), inputs, variables, taken, "ga", node_labels, 1)
    darg, wherea, rougha = _gradients(arguments, variables)
    args_grad = owned(darg, wherea, inputs, variables, taken, "gb", node_labels, len(variables), rougha)
    applied = [n.func(beta, *n.args[1:]) if isinstance(n, sympy.Pow) else n.func(beta)
               for n, beta in zip(nodes, betas)]
    apply = owned([[a] for a in applied], [[0]] * len(nodes), beta_in, betas, taken, "gc", node_labels, 1)
    index = {n: k for k, n in enumerate(nodes)}
    hs, of = [], []
    for guards, g in zip(per, selection.gs):
        hs.append(g.xreplace({n: us[index[n]] for n in guards}))
        of.append(tuple(index[n] for n in guards))
    h_inputs = dict(inputs) | u_in
    h_vars = variables + us
    h = owned([[e] for e in hs], [[0]] * len(hs), h_inputs, h_vars, taken, "gh", labels, 1)
    dh, whereh, roughh = _gradients(hs, h_vars)
    h_grad = owned(dh, whereh, h_inputs, h_vars, taken, "gi", labels, len(h_vars), roughh)
    return GuardPlan(tuple(str(n) for n in nodes), tuple(of), args, args_grad, apply, h, h_grad)
