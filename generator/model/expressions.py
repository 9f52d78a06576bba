"""What an architecture's expressions may contain: the one definition of what the generator can print as
interval code, and of what has no derivative everywhere.

- `find_unsupported`: the first sub-expression (pre-order) that the generator cannot print, with the reason
  (`unsupported_reason`); the functions of one argument it prints (`UNARY`) and their list for messages
  (`SUPPORTED`).
- NOT_SMOOTH: the functions whose derivative formula does not prove differentiability where they are
  defined.
- `exact_numbers`: an expression with each floating-point number (sympy Float, a Python float in the file)
  replaced by the exact rational it is, so that the normal form, the rewrites and the derivatives do
  their arithmetic exactly: with Floats, sympy adds and multiplies coefficients in floating point (a
  rewrite that merges 1.0 x and 1e-20 x would be a slightly different function than the constraint).

The architecture checks its expressions against these on construction (a located error before any code is
generated); lowering, the analyses and the schedule use the same definitions.
"""
from __future__ import annotations

import sympy

from .constants import NotAConstantError, enclose

# Functions of one argument printed as a runtime call; those with a domain take a flag argument.
UNARY = {
    sympy.exp: "exp",
    sympy.log: "log",
    sympy.sin: "sin",
    sympy.cos: "cos",
    sympy.tan: "tan",
    sympy.asin: "asin",
    sympy.acos: "acos",
    sympy.atan: "atan",
    sympy.Abs: "abs",
}
SUPPORTED = ("+ - * /, integer and rational powers, sqrt, exp, log, sin, cos, tan, asin, acos, atan, "
             "atan2, Abs, Min, Max")

# Functions whose derivative formula does not prove differentiability where the function is defined
# (|x|, min, max, the piecewise functions, and atan2, which jumps by 2 pi across its branch cut): an
# expression with any of them gets no derivative form.
NOT_SMOOTH = (sympy.Abs, sympy.Min, sympy.Max, sympy.atan2, sympy.sign, sympy.Heaviside, sympy.floor, sympy.ceiling,
              sympy.Piecewise, sympy.Derivative, sympy.Subs)


# -- what can be printed ------------------------------------------------------------------------
def unsupported_reason(node: sympy.Basic, constant: bool | None = None) -> str | None:
    """Why a node cannot be printed (None when it can); constant sub-trees are always printable.
    `constant`: whether the node has no free symbol, when the caller knows."""
    if constant is None:
        constant = not node.free_symbols
    if constant:
        if isinstance(node, sympy.Expr):
            try:
                enclose(node)
                return None
            except NotAConstantError as exc:
                return f"constant that cannot be enclosed ({exc})"
        return f"'{type(node).__name__}' is not a real expression"
    if isinstance(node, (sympy.Symbol, sympy.Add, sympy.Mul)):
        return None
    if isinstance(node, sympy.Pow):
        if node.exp.free_symbols:
            return "power with a non-constant exponent is not supported (write exp(y*log(x)))"
        if not isinstance(node.exp, (sympy.Rational, sympy.Float)):
            try:
                enclose(node.exp)
            except NotAConstantError:
                return "power with an exponent that is not a real constant"
        return None
    if isinstance(node, (sympy.Min, sympy.Max)):
        return None
    if isinstance(node, sympy.atan2):  # atan2(y, x): the angle of the point (x, y), in (-pi, pi]
        return None
    for cls, _ in UNARY.items():
        if isinstance(node, cls):
            return None if len(node.args) == 1 else f"'{type(node).__name__}' with several arguments"
    name = getattr(type(node), "__name__", str(type(node)))
    return f"function '{name}' is not supported by the interval generator (supported: {SUPPORTED})"


def find_unsupported(expr: sympy.Basic) -> tuple[sympy.Basic, str] | None:
    """The first sub-expression (pre-order) that cannot be printed, with the reason."""
    return _first_unsupported(expr, {}, {})


def _constant(node: sympy.Basic, memo: dict) -> bool:
    """Whether a sub-tree has no free symbol (memo: per sub-tree, so that the walk stays linear)."""
    found = memo.get(node)
    if found is None:
        found = memo[node] = not isinstance(node, sympy.Symbol) and all(_constant(a, memo) for a in node.args)
    return found


def _first_unsupported(node: sympy.Basic, seen: dict, constant: dict) -> tuple[sympy.Basic, str] | None:
    """find_unsupported on a sub-tree; `seen` holds the sub-trees already checked (a shared sub-tree is
    checked once)."""
    if node in seen:
        return seen[node]
    is_constant = _constant(node, constant)
    why = unsupported_reason(node, is_constant)
    found = (node, why) if why is not None else None
    if found is None and not is_constant:  # a constant sub-tree is enclosed whole
        for arg in node.args:
            found = _first_unsupported(arg, seen, constant)
            if found is not None:
                break
    seen[node] = found
    return found


def exact_numbers(expr: sympy.Expr) -> sympy.Expr:
    """expr with every sympy Float replaced by the exact rational of its binary value (a Float is a binary
    number of its precision: 0.1 is 3602879701896397 / 2**55), the function unchanged; the lowering
    encloses those rationals outward, as it does the Floats."""
    floats = expr.atoms(sympy.Float)
    return expr.xreplace({f: sympy.Rational(f) for f in floats}) if floats else expr

