"""Symbolic analyses of an architecture's expressions (sympy): what the plans need to know about them.

- `smooth`: whether an expression has none of the functions of expressions.NOT_SMOOTH (the one definition
  of "a derivative formula does not prove differentiability here").
- `gradients`: the partial derivatives of expressions, or none where they cannot be enclosed.
- `domain_guards`: the sub-expressions that may leave the real domain (square roots, logarithms,
  divisions, ...), which a rewritten form keeps evaluating beside it and the guarded forms split at.
- `inverse_jacobian`: J^-1 of section 2.3 of the paper, the file's explicit matrix or d rho / d X.

Pure functions of sympy expressions: no code is printed here.
"""
from __future__ import annotations

import sympy

from ..cores import fork_map
from ..errors import ArchitectureError
from ..model.expressions import NOT_SMOOTH, find_unsupported


def smooth(expr: sympy.Expr) -> bool:
    """Whether no part of expr is one of the NOT_SMOOTH functions."""
    return not expr.has(*NOT_SMOOTH)


def _gradient(task) -> tuple[list, list, bool]:
    """(derivatives, their variables' indices, rough) of one expression (task: (expression, variables))."""
    g, variables = task
    if not smooth(g):
        return [], [], True
    row, pos = [], []
    for v, sym in enumerate(variables):
        if g.has(sym):
            d = sympy.diff(g, sym)
            if d == 0:
                continue
            if find_unsupported(d) is not None or not smooth(d):
                return [], [], True
            row.append(d)
            pos.append(v)
    return row, pos, False


# Expressions with more operations than this in all (sympy.count_ops) are differentiated by one process
# per core (cores.fork_map); fewer are not worth the processes.
PARALLEL_OPS = 1000


def gradients(exprs: list[sympy.Expr], variables: list[sympy.Symbol]):
    """Per expression: its nonzero partial derivatives and their variables' indices; and the indices of
    the expressions whose derivatives cannot all be enclosed (then none of theirs is used)."""
    tasks = [(g, variables) for g in exprs]
    big = sum(sympy.count_ops(g) for g in exprs) > PARALLEL_OPS
    found = fork_map(_gradient, tasks) if big else [_gradient(t) for t in tasks]
    derivs = [row for row, _, _ in found]
    where = [pos for _, pos, _ in found]
    rough = [j for j, (_, _, r) in enumerate(found) if r]
    return derivs, where, rough


def _interval_of(expr: sympy.Expr, ranges: dict):
    """mpmath's outward-rounded interval of expr over the box `ranges` {symbol: (lo, hi)} (doubles), or None
    where it cannot be computed here (a symbol without a range, a function mpmath's intervals lack)."""
    import mpmath

    iv = mpmath.iv
    symbols = sorted(expr.free_symbols, key=lambda x: x.name)
    if any(x not in ranges for x in symbols):
        return None
    allowed = {sympy.Add, sympy.Mul, sympy.Pow, sympy.sin, sympy.cos, sympy.exp, sympy.log, sympy.Abs}
    for node in sympy.preorder_traversal(expr):
        if isinstance(node, sympy.Function) and node.func not in allowed:
            return None
        if isinstance(node, sympy.Float):
            return None  # (mpmath's intervals do not take a Float's mpf tuple as printed)
    names = {"sin": iv.sin, "cos": iv.cos, "exp": iv.exp, "log": iv.log, "Abs": abs, "pi": iv.pi, "E": iv.e,
             "sqrt": iv.sqrt, "mpf": iv.mpf}
    try:
        f = sympy.lambdify(symbols, expr, modules=[names, "mpmath"])
        out = f(*[iv.mpf([float(ranges[x][0]), float(ranges[x][1])]) for x in symbols])
        return out if isinstance(out, iv.mpf) else None
    except Exception:  # noqa: BLE001 - any failure only means no proof
        return None


def smooth_atan2(expr: sympy.Expr, ranges: dict) -> sympy.Expr:
    """expr with each atan2(y, x) whose branch cut (x <= 0, y = 0, where atan2 jumps by 2 pi) is proved
    outside the box `ranges` {symbol: (lo, hi)} by interval evaluation of x and y over the whole box,
    replaced by the arctangent form equal to it on that box: atan(y/x) where x > 0, pi/2 - atan(x/y) where
    y > 0, -pi/2 - atan(x/y) where y < 0 (issue 26). Those forms are smooth there, so the derivative-based
    forms and contraction steps apply to the constraint; used for derivatives only (the values keep
    atan2), over sub-boxes of `ranges` (the allowed design box and the workspace box)."""
    def rewrite(node):
        y, x = node.args
        xs, ys = _interval_of(x, ranges), _interval_of(y, ranges)
        if xs is not None and xs.a > 0:
            return sympy.atan(y / x)
        if ys is not None and ys.a > 0:
            return sympy.pi / 2 - sympy.atan(x / y)
        if ys is not None and ys.b < 0:
            return -sympy.pi / 2 - sympy.atan(x / y)
        return node
    nodes = [n for n in sympy.preorder_traversal(expr) if isinstance(n, sympy.atan2)]
    if not nodes:
        return expr
    return expr.xreplace({n: rewrite(n) for n in nodes if not n.args[0].has(sympy.atan2)
                          and not n.args[1].has(sympy.atan2)})


def domain_guards(g: sympy.Expr) -> list[sympy.Expr]:
    """The sub-expressions of g whose argument may leave the real domain (in a canonical order)."""
    guards = []
    for node in sympy.preorder_traversal(g):
        if not node.free_symbols:
            continue
        if isinstance(node, (sympy.log, sympy.asin, sympy.acos, sympy.tan)):
            guards.append(node)
        elif isinstance(node, sympy.Pow) and node.exp.is_number and (
                node.exp.is_negative or not node.exp.is_integer):
            guards.append(node)
    unique = list(dict.fromkeys(guards))
    return sorted(unique, key=sympy.default_sort_key)


def guard_argument(node: sympy.Expr) -> sympy.Expr:
    """b in w = f(b): the base of a power, the argument of a function."""
    return node.base if isinstance(node, sympy.Pow) else node.args[0]


def derive(actuators: list[sympy.Expr], coordinates: list[sympy.Symbol]) -> sympy.Matrix:
    """d rho_i / d X_k: row i for actuator i, column k for error coordinate k."""
    return sympy.Matrix([[sympy.diff(rho, x) for x in coordinates] for rho in actuators])


def inverse_jacobian(arch) -> sympy.Matrix | None:
    """J^-1 of an architecture (rows: actuators, columns: error coordinates): its explicit matrix, else
    d rho / d X; None without actuators. Raises ArchitectureError for a derivative that cannot be
    printed (the architecture's validation refuses the usual causes before)."""
    if arch.explicit_inverse_jacobian is not None:
        return arch.explicit_inverse_jacobian
    if not arch.actuators:
        return None
    matrix = derive(arch.actuators, arch.error_symbols)
    for i in range(matrix.rows):
        for k in range(matrix.cols):
            bad = find_unsupported(matrix[i, k])
            if bad is not None:
                raise ArchitectureError(f"its derivative with respect to '{arch.error_symbols[k]}' cannot be "
                                        f"printed ({bad[1]}: {bad[0]}); give an explicit inverse_jacobian",
                                        item=f"actuator {i}")
    return matrix
