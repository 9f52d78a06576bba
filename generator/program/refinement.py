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

import dataclasses
from dataclasses import dataclass

import sympy

from ..symbolic.analysis import domain_guards, gradients, guard_argument, smooth_atan2
from ..symbolic.forms import Selection
from .schedule import Plan, constraint_labels
from .structure import Inputs, Owned, inputs_of, owned


@dataclass(frozen=True)
class GradientPlan:
    """d g_j / d x_v over a pair, for every constraint j and variable v (design, then pose parameters),
    and g_j itself owner by owner (`value`): the forms evaluate one constraint at a time on its faces, and
    the module's own pair evaluation would compute every constraint's design and pose parts for it."""

    program: Owned
    design: Owned   # the derivatives in the design parameters only, the pose slots 0 (`design_only`)
    value: Owned
    form_bits: int  # 1 centred, 2 monotone (0: the programs only, for contraction)


def refined(arch, selection: Selection, plan: Plan) -> Plan:
    """The plan with the derivative-based refinements its selection asks for (unchanged without)."""
    if not selection.derivatives:
        return plan
    inputs = inputs_of(arch)
    labels = constraint_labels(arch)
    return dataclasses.replace(plan, gradient=gradient_plan(arch, selection, inputs, labels),
                               guards=guard_plan(arch, selection, inputs, labels))


def gradient_plan(arch, selection: Selection, inputs: Inputs, labels: list[str]) -> GradientPlan:
    variables = arch.design_symbols + arch.pose_symbols
    ranges = {p.symbol: (p.lo, p.hi) for p in arch.design + arch.pose}
    # (atan2 off its branch cut over the whole allowed box and workspace: derived in its atan form)
    derivs, where, rough = gradients([smooth_atan2(g, ranges) for g in selection.gs], variables)
    program = owned(derivs, where, inputs.symbols, variables, set(inputs.taken), "g", labels, len(variables), rough)
    dd, wd = design_only(derivs, where, len(arch.design_symbols), len(arch.pose_symbols))
    design = owned(dd, wd, inputs.symbols, variables, set(inputs.taken), "gp", labels, len(variables), rough)
    gs = list(selection.gs)
    value = owned([[g] for g in gs], [[0]] * len(gs), inputs.symbols, variables, set(inputs.taken), "gv", labels, 1)
    return GradientPlan(program, design, value, {"gradient": 0, "centered": 1, "monotone": 2, "best": 3}[selection.derivatives])


def design_only(derivs: list[list], where: list[list[int]], n_design: int, n_pose: int):
    """The derivatives by the variables that are not pose parameters (slots n_design .. n_design + n_pose
    - 1 are): where the pose is a point (the check points), the pose derivatives multiply 0 in the
    mean-value form and fix nothing on a face, and the contractors' gradient step uses the design ones
    alone. Without them a program is about half as long."""
    keep = [[k for k, v in enumerate(ws) if not n_design <= v < n_design + n_pose] for ws in where]
    return [[d[k] for k in ks] for d, ks in zip(derivs, keep)], [[ws[k] for k in ks] for ws, ks in zip(where, keep)]


@dataclass(frozen=True)
class GuardPlan:
    """The guarded forms: `nodes[k]` is the text of the domain-restricted sub-expression w_k = f_k(b_k),
    `of[j]` the indices k of constraint j's (empty: j has none, or its guarded form is not generated)."""

    nodes: tuple[str, ...]
    of: tuple[tuple[int, ...], ...]
    args: Owned        # b_k over X (owners k)
    args_grad: Owned   # d b_k / d x_v
    args_grad_design: Owned  # the same, the pose slots 0
    apply: Owned       # u_k = f_k(b_k) from the refined enclosures of b (input array B)
    h: Owned           # H_j(x, u) (owners j; inputs X then U)
    h_grad: Owned      # d H_j / d (x, u)
    h_grad_design: Owned  # the same, the pose slots 0

    @property
    def n_guards(self) -> int:
        return len(self.nodes)


def guard_plan(arch, selection: Selection, inputs: Inputs, labels: list[str]) -> GuardPlan | None:
    """The guarded forms of the constraints whose original expression has domain-restricted
    sub-expressions (None when no constraint has any)."""
    per = [domain_guards(c.g) for c in arch.constraints]
    taken = set(inputs.taken)
    nodes = list(dict.fromkeys(n for guards in per for n in guards))
    if not nodes:
        return None
    variables = arch.design_symbols + arch.pose_symbols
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
    args = owned([[b] for b in arguments], [[0]] * len(nodes), inputs.symbols, variables, taken, "ga", node_labels, 1)
    darg, wherea, rougha = gradients(arguments, variables)
    args_grad = owned(darg, wherea, inputs.symbols, variables, taken, "gb", node_labels, len(variables), rougha)
    n_design, n_pose = len(arch.design_symbols), len(arch.pose_symbols)
    args_grad_design = owned(*design_only(darg, wherea, n_design, n_pose), inputs.symbols, variables, taken, "gd",
                             node_labels, len(variables), rougha)
    applied = [n.func(beta, *n.args[1:]) if isinstance(n, sympy.Pow) else n.func(beta)
               for n, beta in zip(nodes, betas)]
    apply = owned([[a] for a in applied], [[0]] * len(nodes), beta_in, betas, taken, "gc", node_labels, 1)
    index = {n: k for k, n in enumerate(nodes)}
    hs, of = [], []
    for guards, g in zip(per, selection.gs):
        hs.append(g.xreplace({n: us[index[n]] for n in guards}))
        of.append(tuple(index[n] for n in guards))
    h_inputs = dict(inputs.symbols) | u_in
    h_vars = variables + us
    h = owned([[e] for e in hs], [[0]] * len(hs), h_inputs, h_vars, taken, "gh", labels, 1)
    dh, whereh, roughh = gradients(hs, h_vars)
    h_grad = owned(dh, whereh, h_inputs, h_vars, taken, "gi", labels, len(h_vars), roughh)
    h_grad_design = owned(*design_only(dh, whereh, n_design, n_pose), h_inputs, h_vars, taken, "gj", labels,
                          len(h_vars), roughh)
    return GuardPlan(tuple(str(n) for n in nodes), tuple(of), args, args_grad, args_grad_design, apply, h, h_grad,
                     h_grad_design)
