"""Lowering: sympy expressions -> a straight-line program of interval operations.

Every operation of the program is one call of the interval runtime (`templates/runtime/ivruntime.h`) with one
result, so the C can be printed one operation a line, and the same program can be printed again as a
double-precision point evaluator. The printer dispatches on the class MRO of each sympy node
(`_lower_<Class>`); a node without a handler is an error naming the constraint and the sub-expression,
never a silent fallback.

Choices that matter for tight enclosures: x**2 is `sqr` (never x*x), x**n (n >= 3) a dedicated integer
power `powi`, x**(1/2) is `sqrt`, x**-n the inverse of x**n (powi's power is never negative), a/b a
single division; sin(u) and cos(u) of the same u share one `sincos`; every constant sub-expression (1/3,
pi/9, sqrt(2)) becomes one outward-rounded enclosure.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import sympy

from ..errors import UnsupportedExpressionError
from ..model.constants import enclose, nearest
from ..model.expressions import UNARY, unsupported_reason

# Runtime functions that may be undefined on part of their argument (they set a domain flag).
DOMAIN_FUNCS = frozenset({"sqrt", "log", "asin", "acos", "tan", "inv", "div", "powr", "atan2"})


@dataclass(frozen=True)
class Constant:
    """An outward-rounded enclosure [lo, hi] of an exact constant, and its nearest double."""

    name: str
    lo: float
    hi: float
    nearest: float
    text: str


@dataclass(frozen=True)
class Op:
    """One runtime call: `targets = func(args)`; `power` is the integer exponent of `powi`."""

    targets: tuple[str, ...]
    func: str
    args: tuple[str, ...]
    power: int | None = None
    flag: str | None = None


@dataclass
class Program:
    """A straight-line program computing each root from the inputs, constants and earlier results."""

    inputs: dict[sympy.Symbol, str]
    constants: list[Constant] = field(default_factory=list)
    ops: list[Op] = field(default_factory=list)
    roots: list[str] = field(default_factory=list)

    @property
    def flags(self) -> list[str]:
        return [op.flag for op in self.ops if op.flag is not None]


# -- exponents ----------------------------------------------------------------------------------
def _exponent(e: sympy.Expr) -> Fraction | None:
    """The exponent as an exact rational when it is one (integers, rationals, floats like 0.5)."""
    if isinstance(e, sympy.Rational):
        return Fraction(int(e.p), int(e.q))
    if isinstance(e, sympy.Float):
        exact = sympy.Rational(e)
        if exact.q <= 1024:  # 0.5, 1.5, 0.25: the user meant the rational
            return Fraction(int(exact.p), int(exact.q))
    return None


# -- lowering -----------------------------------------------------------------------------------
class Lowerer:
    """Builds a `Program` from sympy expressions; `lower(expr)` returns the operand holding its value."""

    def __init__(self, inputs: dict[sympy.Symbol, str], sincos_args: set[sympy.Expr] | None = None,
                 prefix: str = ""):
        self.program = Program(inputs=dict(inputs))
        self._memo: dict[sympy.Expr, str] = {}
        self._constants: dict[tuple[float, float], Constant] = {}
        self._sincos = sincos_args or set()
        self._temps = 0
        self._flags = 0
        self._prefix = prefix  # names of temporaries, flags and constants: a second program beside another
        self.context = ""  # the constraint(s) being lowered, for error messages

    # operands ------------------------------------------------------------------------------
    def _temp(self) -> str:
        name = f"{self._prefix}t{self._temps}"
        self._temps += 1
        return name

    def _emit(self, func: str, *args: str, power: int | None = None) -> str:
        target = self._temp()
        flag = None
        if func in DOMAIN_FUNCS:
            flag = f"{self._prefix}d{self._flags}"
            self._flags += 1
        self.program.ops.append(Op((target,), func, tuple(args), power, flag))
        return target

    def constant(self, value: sympy.Expr) -> str:
        lo, hi = enclose(value)
        key = (lo, hi)
        if key not in self._constants:
            const = Constant(f"{self._prefix}K{len(self._constants)}", lo, hi, nearest(value), str(value))
            self._constants[key] = const
            self.program.constants.append(const)
        return self._constants[key].name

    def alias(self, symbol: sympy.Symbol, operand: str) -> None:
        """Let `symbol` (a CSE temporary) stand for an operand already computed."""
        self._memo[symbol] = operand

    def lower(self, expr: sympy.Expr) -> str:
        if expr in self._memo:
            return self._memo[expr]
        if not expr.free_symbols:
            operand = self.constant(expr)
        else:
            operand = self._dispatch(expr)
        self._memo[expr] = operand
        return operand

    def _dispatch(self, expr: sympy.Expr) -> str:
        for cls in type(expr).__mro__:
            method = getattr(self, f"_lower_{cls.__name__}", None)
            if method is not None:
                return method(expr)
        why = unsupported_reason(expr) or "no printer for this node"
        raise UnsupportedExpressionError(f"{why}: {expr}", item=self.context or None)

    # nodes ----------------------------------------------------------------------------------
    def _lower_Symbol(self, expr: sympy.Symbol) -> str:
        if expr not in self.program.inputs:
            raise UnsupportedExpressionError(f"unknown symbol '{expr}'", item=self.context or None)
        return self.program.inputs[expr]

    def _lower_Add(self, expr: sympy.Add) -> str:
        constant = sympy.Add(*[t for t in expr.args if not t.free_symbols])
        plus, minus = [], []
        for term in expr.args:
            if not term.free_symbols:
                continue
            coeff, _ = term.as_coeff_Mul()
            (minus if coeff.is_negative else plus).append(-term if coeff.is_negative else term)
        operands = [self.lower(t) for t in plus]
        negatives = [self.lower(t) for t in minus]
        if constant != 0:
            if constant.is_negative:
                negatives.append(self.constant(-constant))
            else:
                operands.append(self.constant(constant))
        if operands:
            acc = operands[0]
            for o in operands[1:]:
                acc = self._emit("add", acc, o)
        else:
            acc = self._emit("neg", negatives.pop(0))
        for o in negatives:
            acc = self._emit("sub", acc, o)
        return acc

    def _lower_Mul(self, expr: sympy.Mul) -> str:
        coeff = sympy.Mul(*[f for f in expr.args if not f.free_symbols])
        num, den = [], []
        for factor in expr.args:
            if not factor.free_symbols:
                continue
            if isinstance(factor, sympy.Pow) and factor.exp.is_number and factor.exp.is_negative:
                den.append(sympy.Pow(factor.base, -factor.exp))
            else:
                num.append(factor)
        negate = coeff == -1
        scale = None if coeff in (1, -1) else self.constant(coeff)
        acc = None
        for f in num:
            o = self.lower(f)
            acc = o if acc is None else self._emit("mul", acc, o)
        if scale is not None:
            acc = scale if acc is None else self._emit("mul", scale, acc)
        if den:
            d = None
            for f in den:
                o = self.lower(f)
                d = o if d is None else self._emit("mul", d, o)
            acc = self._emit("inv", d) if acc is None else self._emit("div", acc, d)
        if negate:
            acc = self._emit("neg", acc)
        return acc

    def _lower_Pow(self, expr: sympy.Pow) -> str:
        base, exp = expr.base, expr.exp
        q = _exponent(exp)
        if q is None:
            if exp.free_symbols:
                raise UnsupportedExpressionError(
                    f"power with a non-constant exponent is not supported: {expr}",
                    item=self.context or None)
            return self._emit("powr", self.lower(base), self.constant(exp))
        if q.denominator == 1:
            return self._int_power(self.lower(base), q.numerator)
        if q.denominator == 2:
            return self._int_power(self._emit("sqrt", self.lower(base)), q.numerator)
        return self._emit("powr", self.lower(base), self.constant(sympy.Rational(q.numerator, q.denominator)))

    def _int_power(self, operand: str, n: int) -> str:
        if n == 0:
            return self.constant(sympy.Integer(1))
        if n < 0:
            return self._emit("inv", self._int_power(operand, -n))
        if n == 1:
            return operand
        if n == 2:
            return self._emit("sqr", operand)
        return self._emit("powi", operand, power=n)

    def _lower_Function(self, expr: sympy.Function) -> str:
        for cls, name in UNARY.items():
            if isinstance(expr, cls) and len(expr.args) == 1:
                if name in ("sin", "cos") and expr.args[0] in self._sincos:
                    return self._sincos_pair(expr.args[0], name)
                return self._emit(name, self.lower(expr.args[0]))
        raise UnsupportedExpressionError(f"{unsupported_reason(expr)}: {expr}", item=self.context or None)

    def _sincos_pair(self, arg: sympy.Expr, which: str) -> str:
        x = self.lower(arg)
        s, c = self._temp(), self._temp()
        self.program.ops.append(Op((s, c), "sincos", (x,)))
        self._memo[sympy.sin(arg)] = s
        self._memo[sympy.cos(arg)] = c
        return s if which == "sin" else c

    def _minmax(self, expr: sympy.Expr, func: str) -> str:
        operands = [self.lower(a) for a in expr.args]
        acc = operands[0]
        for o in operands[1:]:
            acc = self._emit(func, acc, o)
        return acc

    def _lower_atan2(self, expr: sympy.atan2) -> str:
        return self._emit("atan2", self.lower(expr.args[0]), self.lower(expr.args[1]))

    def _lower_Min(self, expr: sympy.Min) -> str:
        return self._minmax(expr, "min")

    def _lower_Max(self, expr: sympy.Max) -> str:
        return self._minmax(expr, "max")


def sincos_arguments(exprs: list[sympy.Expr]) -> set[sympy.Expr]:
    """Arguments u for which both sin(u) and cos(u) occur: they are computed by one sincos."""
    sines, cosines = set(), set()
    for e in exprs:
        for node in sympy.preorder_traversal(e):
            if isinstance(node, sympy.sin) and node.free_symbols:
                sines.add(node.args[0])
            elif isinstance(node, sympy.cos) and node.free_symbols:
                cosines.add(node.args[0])
    return sines & cosines


def cse_symbols(taken: set[str]):
    """Fresh symbols for common subexpressions, named apart from `taken` (the parameters' names)."""
    prefix = "cse"
    while any(n.startswith(prefix) for n in taken):
        prefix = "_" + prefix
    return sympy.numbered_symbols(prefix)


def lower_all(exprs_by_owner: list[list[sympy.Expr]], inputs: dict, taken: set[str], prefix: str,
              labels: list[str]) -> tuple[Program, list[list[str]]]:
    """Lower lists of expressions (one list per owner, e.g. per constraint) into one program with their
    common subexpressions shared (sympy.cse, canonical order): (program, per owner its roots' operands).
    `labels` name the owners in error messages."""
    flat = [e for exprs in exprs_by_owner for e in exprs]
    replacements, reduced = sympy.cse(flat, symbols=cse_symbols(taken), order="canonical")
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
