"""Outward-rounded double enclosures of exact constants (rationals, floats, pi, sqrt(2), ...).

A constant written in an architecture file is an exact real number; the generated C must never take a
nearby double for it. Every constant becomes a pair (lo, hi) of doubles with lo <= value <= hi, printed as
C hex floats, which the compiler reads exactly.
"""
from __future__ import annotations

import math
import sys
from fractions import Fraction

import sympy

# Irrational constants are evaluated to this many digits, then widened by a relative margin far above
# the evaluation error and far below a double's spacing, before rounding outward to doubles.
_DIGITS = 60
_MARGIN = Fraction(1, 10**40)


class NotAConstantError(ValueError):
    """The value is not a finite real constant."""


def enclose_fraction(q: Fraction) -> tuple[float, float]:
    """Tightest doubles lo <= q <= hi (lo == hi when q is a double)."""
    try:
        f = float(q)  # correctly rounded: Fraction -> float divides two ints exactly rounded
    except OverflowError:
        f = math.inf if q > 0 else -math.inf
    if math.isinf(f):
        big = sys.float_info.max
        return (big, math.inf) if q > 0 else (-math.inf, -big)
    exact = Fraction(f)
    if exact == q:
        return f, f
    if exact < q:
        return f, math.nextafter(f, math.inf)
    return math.nextafter(f, -math.inf), f


def _float_values(value: sympy.Float) -> list[Fraction]:
    """The binary value of a sympy Float and the decimal it prints as: the user may have meant either."""
    exact = sympy.Rational(value)
    binary = Fraction(int(exact.p), int(exact.q))
    decimal = Fraction(str(value))
    return [binary, decimal]


def exact_values(value) -> list[Fraction]:
    """Rationals that bracket the exact value: for an exact number one rational, else a hull."""
    value = sympy.sympify(value)
    if value.free_symbols:
        raise NotAConstantError(f"{value} depends on {sorted(map(str, value.free_symbols))}")
    if value in (sympy.oo, -sympy.oo, sympy.zoo, sympy.nan) or value.has(sympy.oo, sympy.zoo, sympy.nan):
        raise NotAConstantError(f"{value} is not finite")
    if isinstance(value, sympy.Rational):
        return [Fraction(int(value.p), int(value.q))]
    if isinstance(value, sympy.Float):
        return _float_values(value)
    if value.is_real is False:
        raise NotAConstantError(f"{value} is not real")
    if value.is_zero:
        return [Fraction(0)]
    try:
        approx = value.evalf(_DIGITS, strict=True)
    except Exception as exc:  # PrecisionExhausted and friends
        raise NotAConstantError(f"cannot evaluate {value} to {_DIGITS} digits ({exc})") from None
    if not isinstance(approx, sympy.Float) or not approx.is_finite:
        raise NotAConstantError(f"{value} is not a finite real number")
    centre = Fraction(str(approx))
    margin = abs(centre) * _MARGIN
    if margin == 0:
        raise NotAConstantError(f"cannot tell whether {value} is zero")
    return [centre - margin, centre + margin]


_ENCLOSED: dict = {}  # enclosures already computed (the same pi/3 occurs many times in an architecture)


def enclose(value) -> tuple[float, float]:
    """Outward-rounded double enclosure [lo, hi] of an exact constant (sympy number or expression)."""
    value = sympy.sympify(value)
    cacheable = isinstance(value, sympy.Basic) and not value.has(sympy.Float)  # (a Float equals no rational)
    if cacheable and value in _ENCLOSED:
        return _ENCLOSED[value]
    result = _enclose(value)
    if cacheable:
        _ENCLOSED[value] = result
    return result


def _enclose(value) -> tuple[float, float]:
    values = exact_values(value)
    lo = enclose_fraction(min(values))[0]
    hi = enclose_fraction(max(values))[1]
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise NotAConstantError(f"{value} is outside the range of doubles")
    return lo, hi


def nearest(value) -> float:
    """The double nearest the exact value (for point evaluation, not for certificates)."""
    values = exact_values(value)
    return float(sum(values, Fraction(0)) / len(values))


def c_double(x: float) -> str:
    """A C literal read back exactly: a hex float (with the decimal value kept for people)."""
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    if x == 0:
        return "-0.0" if math.copysign(1.0, x) < 0 else "0.0"
    if x == int(x) and abs(x) < 2**53:
        return f"{int(x)}.0"
    return x.hex()
