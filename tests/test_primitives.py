"""Every interval primitive of the C runtime (templates/runtime/ivruntime.h) encloses the exact range.

One architecture holds one constraint per primitive (g = the primitive applied to the parameters, so
the module reports the primitive's enclosure as g's lo/hi). Hypothesis draws batches of boxes, the
compiled module evaluates each batch in one call, and every enclosure is compared with reference
values computed by mpmath at 80 digits on the exact double inputs:

  - soundness: lo <= f(p) <= hi at both end points, at the critical points inside the box (0 for even
    powers and abs, k pi/2 for sin and cos, points next to the poles of tan, 1/x and x/y, the domain
    edges of sqrt, log, asin, acos, x^r) and at random interior points. An infinite end point is
    represented by the real number +-2^1100 (beyond every double), a neighbourhood of 0 by +-2^-1100.
    +, -, *, /, sqrt and integer powers are correctly rounded in mpmath, and 80 digits hold a double
    exactly, so for these a reference value lies between the two doubles around the exact value and
    the comparison with a double bound is exact; transcendental values are 80-digit accurate.
  - tightness: for finite boxes inside the domain, each bound is within 64 ulps of the exact range (or
    within the runtime's documented absolute margin, 2^-1060 for the C library and 2^-70 for sin and
    cos), so a primitive returning the whole line would fail. Not checked: x^r outside 1e-3 <= |x| <= 1e3
    (the enclosure of r costs |log x| ulps of r), trigonometry beyond 2^40 and tan next to a pole,
    composites with a cancelling subtraction; sin and cos may count an extremum within |x| 2^-49 of the
    box (the rounding of x / pi), which the check allows for.
  - domains and status: an argument wholly outside the domain is violated (-1) with NaN bounds, one
    partly outside is never satisfied; status 1 only when every sampled value satisfies g <= 0 (g < 0
    when strict) and hi <= 0; status -1 only when every sampled value where g is defined violates it.
"""
from __future__ import annotations

import math
import struct
import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st
from mpmath import mp, mpf

from generator import Architecture, generate
from generator.build.module import SATISFIED, VIOLATED

DPS = 80
ULPS = 64
INF = math.inf
DBL_MAX = sys.float_info.max
BIG = mpf(2) ** 1100  # a real number beyond every double: stands for an infinite end point
TINY = mpf(2) ** -1100  # a real number between 0 and the smallest positive double
TRIG_LIMIT = 2.0**40  # IV_TRIG_LIMIT: beyond it sin, cos give [-1, 1] and tan the whole line
LIBM_SLACK = 2.0**-1000  # absolute slack of the tightness check: IV_ABS = 2^-1060 (plus subnormal ulps)
TRIG_SLACK = 2.0**-60  # IV_TRIG_ABS = 2^-70

X, Y, Z = sympy.symbols("x y z")

# name -> (g, the runtime functions the generated code must call for it, in any order)
CONSTRAINTS = {
    "add": (X + Y, ["add"]),
    "sub": (X - Y, ["sub"]),
    "lt": (X < Y, ["sub"]),  # strict: g = x - y < 0
    "mul": (X * Y, ["mul"]),
    "div": (X / Y, ["div"]),
    "min": (sympy.Min(X, Y), ["min"]),
    "max": (sympy.Max(X, Y), ["max"]),
    "neg": (-X, ["neg"]),
    "sqr": (X**2, ["sqr"]),
    "cube": (X**3, ["powi"]),
    "pow4": (X**4, ["powi"]),
    "pow5": (X**5, ["powi"]),
    "inv": (1 / X, ["inv"]),
    "sqrt": (sympy.sqrt(X), ["sqrt"]),
    "pow_1_3": (X ** sympy.Rational(1, 3), ["powr"]),
    "pow_4_3": (X ** sympy.Rational(4, 3), ["powr"]),
    "pow_m2_3": (X ** sympy.Rational(-2, 3), ["powr"]),
    "pow_pi": (X**sympy.pi, ["powr"]),
    "pow_m3_2": (X ** sympy.Rational(-3, 2), ["sqrt", "powi", "inv"]),
    "exp": (sympy.exp(X), ["exp"]),
    "exp_m1": (sympy.exp(X) - 1, ["exp", "sub"]),
    "log": (sympy.log(X), ["log"]),
    "abs": (sympy.Abs(X), ["abs"]),
    "sin": (sympy.sin(X), ["sin"]),
    "cos": (sympy.cos(Y), ["cos"]),
    "sincos_sin": (sympy.sin(Z), ["sincos"]),
    "sincos_cos": (sympy.cos(Z), ["sincos"]),
    "tan": (sympy.tan(X), ["tan"]),
    "asin": (sympy.asin(X), ["asin"]),
    "acos": (sympy.acos(X), ["acos"]),
    "atan": (sympy.atan(X), ["atan"]),
    # f(x) - C with C above f's whole range: the status then depends only on the domain flag
    "asin_m2": (sympy.asin(X) - 2, ["asin", "sub"]),
    "acos_m4": (sympy.acos(X) - 4, ["acos", "sub"]),
    "log_m800": (sympy.log(X) - 800, ["log", "sub"]),
    "sqrt_m1e200": (sympy.sqrt(X) - sympy.Integer(10) ** 200, ["sqrt", "sub"]),
    "pow_1_3_m1e110": (X ** sympy.Rational(1, 3) - sympy.Integer(10) ** 110, ["powr", "sub"]),
}
POWERS = {"cube": 3, "pow4": 4, "pow5": 5}


def _architecture() -> Architecture:
    return Architecture(name="primitives", design={X: (-1, 1), Y: (-1, 1)},
                        epsilon={X: sympy.Rational(1, 10), Y: sympy.Rational(1, 10)}, pose={Z: (-1, 1)},
                        constraints={name: g for name, (g, _) in CONSTRAINTS.items()})


@pytest.fixture(scope="module")
def arch() -> Architecture:
    return _architecture()


@pytest.fixture(scope="module")
def module(arch, compile_strict):
    return compile_strict(arch)


# -- doubles ------------------------------------------------------------------------------------
def _ordinal(x: float) -> int:
    """Position of x among the doubles (consecutive doubles differ by 1; -0.0 and 0.0 are both 0)."""
    i = struct.unpack("<q", struct.pack("<d", x))[0]
    return i if i >= 0 else -(i & 0x7FFFFFFFFFFFFFFF)


def _from_ordinal(i: int) -> float:
    bits = i if i >= 0 else (-i) | (1 << 63)
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


def _step(x: float, n: int) -> float:
    """The double n steps above x (below for n < 0), kept finite."""
    i = max(_ordinal(-DBL_MAX), min(_ordinal(DBL_MAX), _ordinal(x) + n))
    return _from_ordinal(i)


def _ulps(bound: float, exact) -> int:
    """Doubles between a bound and the double nearest an exact value (inf is one step past DBL_MAX)."""
    return abs(_ordinal(bound) - _ordinal(float(exact)))


# -- reference sets: points, critical points, domains -------------------------------------------
def _end(v: float):
    return BIG if v == INF else -BIG if v == -INF else mpf(v)


def _digits(*vs: float) -> int:
    """Working digits so that v / pi is known far beyond its integer part."""
    m = max([abs(v) for v in vs if math.isfinite(v)] + [1.0])
    return DPS + int(math.log10(m)) + 5


def _multiples(a: float, b: float, period, offset) -> list[int] | None:
    """The integers k with (k + offset) * period in [a, b], or None when there are more than 4."""
    if not (math.isfinite(a) and math.isfinite(b)) or b - a > 20:
        return None
    with mp.workdps(_digits(a, b)):
        p = period()
        k0 = int(mp.ceil(mpf(a) / p - offset))
        k1 = int(mp.floor(mpf(b) / p - offset))
    if k1 - k0 > 4:
        return None
    return list(range(k0, k1 + 1))


def _half_pi():
    return mp.pi / 2


def _pi():
    return +mp.pi


def _inside(a, b):
    return "inside"


def _dom_sqrt(a, b):  # x >= 0
    return "outside" if b < 0 else "partial" if a < 0 else "inside"


def _dom_pos(a, b):  # x > 0
    return "outside" if b <= 0 else "partial" if a <= 0 else "inside"


def _dom_unit(a, b):  # -1 <= x <= 1
    return "outside" if b < -1 or a > 1 else "partial" if a < -1 or b > 1 else "inside"


def _dom_nonzero(a, b):  # x != 0
    return "outside" if a == 0 and b == 0 else "partial" if a <= 0 <= b else "inside"


def _dom_tan(a, b):  # no pole (k + 1/2) pi
    ks = _multiples(a, b, _pi, mpf(1) / 2)
    return "partial" if ks is None or ks else "inside"


def _none(a, b):
    return []


def _zero_inside(a, b):
    return [mpf(0)] if a < 0 < b else []


def _next_to_zero(a, b):  # points of the box on both sides of the pole 0
    return ([-TINY] if a < 0 <= b else []) + ([TINY] if a <= 0 < b else [])


def _edge_sqrt(a, b):
    return [mpf(0)] if a < 0 <= b else []


def _edge_pos(a, b):
    return [TINY] if a <= 0 < b else []


def _edge_unit(a, b):
    return ([mpf(-1)] if a < -1 <= b else []) + ([mpf(1)] if a <= 1 < b else [])


def _tan_poles(a, b):
    """Points of the box just before and just after a pole of tan (found from either end)."""
    out = []
    with mp.workdps(_digits(a, b) + 70):
        ks = []
        if math.isfinite(a):
            ks.append(int(mp.ceil(mpf(a) / mp.pi - mpf(1) / 2)))
        if math.isfinite(b):
            ks.append(int(mp.floor(mpf(b) / mp.pi - mpf(1) / 2)))
        if not ks:
            ks = [0]
        for k in sorted(set(ks)):
            pole = (k + mpf(1) / 2) * mp.pi
            delta = max(abs(pole), 1) * mpf(2) ** -200
            out.extend(p for p in (pole - delta, pole + delta) if _end(a) <= p <= _end(b))
    return out


def _attained_sin(a, b):
    ks = _multiples(a, b, _half_pi, 0)
    return [mpf(-1), mpf(1)] if ks is None else [mpf((0, 1, 0, -1)[k % 4]) for k in ks]


def _attained_cos(a, b):
    ks = _multiples(a, b, _half_pi, 0)
    return [mpf(-1), mpf(1)] if ks is None else [mpf((1, 0, -1, 0)[k % 4]) for k in ks]


def _always(a, b):
    return True


def _never(a, b):
    return False


def _tight_powr(a, b):  # the exponent's enclosure widens x^r by |log x| ulps of r
    return all(v == 0 or 1e-3 <= abs(v) <= 1e3 for v in (a, b))


def _tight_trig(a, b):
    return max(abs(a), abs(b)) <= TRIG_LIMIT


def _tight_tan(a, b):  # no pole within rounding distance of the box (the runtime may count it in)
    w = max(abs(a), abs(b), 1.0) * 2.0**-40
    return _tight_trig(a, b) and _dom_tan(a - w, b + w) == "inside"


# -- reference functions (mpf arguments; None where undefined) ------------------------------------
def _sqrt(p):
    return mp.sqrt(p) if p >= 0 else None


def _log(p):
    return mp.log(p) if p > 0 else None


def _inv(p):
    return 1 / p if p != 0 else None


def _div(p, q):
    return p / q if q != 0 else None


def _asin(p):
    return mp.asin(p) if -1 <= p <= 1 else None


def _acos(p):
    return mp.acos(p) if -1 <= p <= 1 else None


def _pow_1_3(p):
    return mp.cbrt(p) if p >= 0 else None


def _pow_4_3(p):
    return mp.cbrt(p) ** 4 if p >= 0 else None


def _pow_m2_3(p):
    return 1 / mp.cbrt(p) ** 2 if p > 0 else None


def _pow_pi(p):
    return mp.power(p, mp.pi) if p > 0 else (mpf(0) if p == 0 else None)


def _shift(v, c):
    return None if v is None else v - c


def _pow_m3_2(p):
    return 1 / mp.sqrt(p) ** 3 if p > 0 else None


@dataclass(frozen=True)
class Prim:
    """A constraint g = f(argument(s)) and what is known of f exactly.

    slot: the box the (first) argument comes from (0 x, 1 y, 2 z); binary functions take x and y.
    domain, extra, attained, tight take the end points (a, b) of the argument (of the divisor for div).
    """

    name: str
    f: Callable
    slot: int = 0
    arity: int = 1
    domain: Callable = _inside
    extra: Callable = _none  # real points of the box where f has an extremum, pole or domain edge
    attained: Callable = _none  # exact values f attains on the box (extrema of sin, cos)
    tight: Callable = _always  # whether the enclosure should be within ULPS of the exact range
    slack: float = 0.0  # absolute slack of the tightness check (documented absolute margins)
    strict: bool = False
    extremum_test: bool = False  # sin, cos: an extremum near the box may be counted in (see _check_one)


_SINCOS = dict(extremum_test=True, tight=_tight_trig, slack=TRIG_SLACK)
PRIMS = {p.name: p for p in [
    Prim("add", lambda p, q: p + q, arity=2),
    Prim("sub", lambda p, q: p - q, arity=2),
    Prim("lt", lambda p, q: p - q, arity=2, strict=True),
    Prim("mul", lambda p, q: p * q, arity=2),
    Prim("div", _div, arity=2, domain=_dom_nonzero, extra=_next_to_zero),
    Prim("min", lambda p, q: min(p, q), arity=2),
    Prim("max", lambda p, q: max(p, q), arity=2),
    Prim("neg", lambda p: -p),
    Prim("sqr", lambda p: p**2, extra=_zero_inside),
    Prim("cube", lambda p: p**3),
    Prim("pow4", lambda p: p**4, extra=_zero_inside),
    Prim("pow5", lambda p: p**5),
    Prim("inv", _inv, domain=_dom_nonzero, extra=_next_to_zero),
    Prim("abs", lambda p: abs(p), extra=_zero_inside),
    Prim("sqrt", _sqrt, domain=_dom_sqrt, extra=_edge_sqrt),
    Prim("pow_1_3", _pow_1_3, domain=_dom_sqrt, extra=_edge_sqrt, tight=_tight_powr, slack=LIBM_SLACK),
    Prim("pow_4_3", _pow_4_3, domain=_dom_sqrt, extra=_edge_sqrt, tight=_tight_powr, slack=LIBM_SLACK),
    Prim("pow_m2_3", _pow_m2_3, domain=_dom_pos, extra=_edge_pos, tight=_tight_powr, slack=LIBM_SLACK),
    Prim("pow_pi", _pow_pi, domain=_dom_sqrt, extra=_edge_sqrt, tight=_tight_powr, slack=LIBM_SLACK),
    Prim("pow_m3_2", _pow_m3_2, domain=_dom_pos, extra=_edge_pos, tight=_tight_powr),  # x^1.5 may overflow
    Prim("exp", mp.exp, slack=LIBM_SLACK),
    Prim("exp_m1", lambda p: mp.exp(p) - 1, tight=_never),  # composite: for the status checks
    Prim("log", _log, domain=_dom_pos, extra=_edge_pos, slack=LIBM_SLACK),
    Prim("sin", mp.sin, attained=_attained_sin, **_SINCOS),
    Prim("cos", mp.cos, slot=1, attained=_attained_cos, **_SINCOS),
    Prim("sincos_sin", mp.sin, slot=2, attained=_attained_sin, **_SINCOS),
    Prim("sincos_cos", mp.cos, slot=2, attained=_attained_cos, **_SINCOS),
    Prim("tan", mp.tan, domain=_dom_tan, extra=_tan_poles, tight=_tight_tan, slack=LIBM_SLACK),
    Prim("asin", _asin, domain=_dom_unit, extra=_edge_unit, slack=LIBM_SLACK),
    Prim("acos", _acos, domain=_dom_unit, extra=_edge_unit, slack=LIBM_SLACK),
    Prim("atan", mp.atan, slack=LIBM_SLACK),
    # composites for the status checks (a subtraction may cancel: no tightness check)
    Prim("asin_m2", lambda p: _shift(_asin(p), 2), domain=_dom_unit, extra=_edge_unit, tight=_never),
    Prim("acos_m4", lambda p: _shift(_acos(p), 4), domain=_dom_unit, extra=_edge_unit, tight=_never),
    Prim("log_m800", lambda p: _shift(_log(p), 800), domain=_dom_pos, extra=_edge_pos, tight=_never),
    Prim("sqrt_m1e200", lambda p: _shift(_sqrt(p), mpf(10) ** 200), domain=_dom_sqrt, extra=_edge_sqrt,
         tight=_never),
    Prim("pow_1_3_m1e110", lambda p: _shift(_pow_1_3(p), mpf(10) ** 110), domain=_dom_sqrt, extra=_edge_sqrt,
         tight=_never),
]}
BINARY = [n for n, p in PRIMS.items() if p.arity == 2]
UNARY = [n for n, p in PRIMS.items() if p.arity == 1]
TRIG = ["sin", "cos", "sincos_sin", "sincos_cos", "tan"]
DOMAIN = ["inv", "sqrt", "pow_1_3", "pow_4_3", "pow_m2_3", "pow_pi", "pow_m3_2", "log", "tan", "asin", "acos",
          "asin_m2", "acos_m4", "log_m800", "sqrt_m1e200", "pow_1_3_m1e110"]


# -- evaluation and checking ----------------------------------------------------------------------
@dataclass(frozen=True)
class Box:
    """An interval [a, b] of doubles and fractions t in [0, 1] locating random interior points."""

    a: float
    b: float
    ts: tuple[float, ...] = ()

    def points(self) -> list:
        pa, pb = _end(self.a), _end(self.b)
        return [pa, pb] + [min(max(pa + mpf(t) * (pb - pa), pa), pb) for t in self.ts]


def evaluate(module, xs: list[Box], ys: list[Box] | None = None, zs: list[Box] | None = None):
    """One call of the module for the whole batch: x, y design boxes and z pose boxes."""
    ys, zs = ys or xs, zs or xs
    lo = np.array([[bx.a, by.a] for bx, by in zip(xs, ys)])
    hi = np.array([[bx.b, by.b] for bx, by in zip(xs, ys)])
    return module.evaluate(lo, hi, np.array([[bz.a] for bz in zs]), np.array([[bz.b] for bz in zs]))


def _fmt(boxes) -> str:
    return " x ".join(f"[{b.a!r}, {b.b!r}]" for b in boxes)


def check(module, names: list[str], xs: list[Box], ys: list[Box] | None = None,
          zs: list[Box] | None = None, tight: bool = False) -> None:
    """Evaluate the batch once; check enclosure, domain, status (and tightness) of each named constraint."""
    ys, zs = ys or xs, zs or xs
    ev = evaluate(module, xs, ys, zs)
    index = {n: j for j, n in enumerate(module.constraint_names)}
    problems: list[str] = []
    with mp.workdps(DPS):
        for name in names:
            prim, j = PRIMS[name], index[name]
            for i in range(len(xs)):
                boxes = [xs[i], ys[i]] if prim.arity == 2 else [(xs, ys, zs)[prim.slot][i]]
                problems.extend(_check_one(prim, boxes, ev.lo[i, j], ev.hi[i, j], int(ev.status[i, j]),
                                           tight))
                if len(problems) >= 8:
                    break
    assert not problems, "\n".join(problems)


def _check_one(prim: Prim, boxes: list[Box], lo: float, hi: float, status: int, tight: bool) -> list[str]:
    arg = boxes[-1]  # the divisor for div, the argument otherwise
    where = f"{prim.name} on {_fmt(boxes)}: returned [{lo!r}, {hi!r}] status {status}"
    domain = prim.domain(arg.a, arg.b)
    if domain == "outside":
        if not (status == VIOLATED and math.isnan(lo) and math.isnan(hi)):
            return [f"{where}; wholly outside the domain: expected status -1 and NaN bounds"]
        return []
    if math.isnan(lo) or math.isnan(hi) or not lo <= hi:
        return [f"{where}; expected a valid interval (the argument meets the domain)"]
    if domain == "partial" and status == SATISFIED:
        return [f"{where}; partly outside the domain: must not be satisfied"]
    extra = prim.extra(arg.a, arg.b)
    if prim.arity == 2:
        points = [(p, q) for p in boxes[0].points() for q in boxes[1].points() + extra]
    else:
        points = [(p,) for p in boxes[0].points() + extra]
    values = []
    for p in points:
        v = prim.f(*p)
        if v is None:
            if domain == "inside":
                return [f"{where}; reference undefined at {p} inside the domain (test bug)"]
            continue
        values.append((v, p))
    values += [(v, "extremum") for v in prim.attained(arg.a, arg.b)]
    out = []
    mlo, mhi = mpf(lo), mpf(hi)
    for v, p in values:
        if not mlo <= v <= mhi:
            out.append(f"{where}; MISSES f({', '.join(mp.nstr(c, 20) for c in p) if p != 'extremum' else p})"
                       f" = {mp.nstr(v, 25)}")
    if out:
        return out[:2]
    bad = (lambda v: v >= 0) if prim.strict else (lambda v: v > 0)
    if status == SATISFIED and not ((hi < 0 if prim.strict else hi <= 0) and domain == "inside"
                                    and not any(bad(v) for v, _ in values)):
        out.append(f"{where}; satisfied but g {'>=' if prim.strict else '>'} 0 at a point or hi too large")
    if status == VIOLATED and not ((lo >= 0 if prim.strict else lo > 0) and all(bad(v) for v, _ in values)):
        out.append(f"{where}; violated but g satisfies the constraint at a sampled point")
    finite = all(math.isfinite(c) for b in boxes for c in (b.a, b.b))
    if tight and not out and finite and domain == "inside" and all(prim.tight(b.a, b.b) for b in boxes):
        emin = min(v for v, _ in values)
        emax = max(v for v, _ in values)
        slack = mpf(prim.slack)
        if prim.extremum_test:
            # x / pi is bounded with a relative error of about 2^-52, so an extremum within |x| 2^-49 of
            # the box may be counted in: the bound is then +-1 where the exact range reaches
            # +-(1 - (|x| 2^-49)^2 / 2) only.
            slack += (mpf(max(abs(arg.a), abs(arg.b))) * mpf(2) ** -49) ** 2
        if _ulps(lo, emin) > ULPS and emin - mlo > slack:
            out.append(f"{where}; loose: exact min {mp.nstr(emin, 20)} is {_ulps(lo, emin)} ulps above lo")
        if _ulps(hi, emax) > ULPS and mhi - emax > slack:
            out.append(f"{where}; loose: exact max {mp.nstr(emax, 20)} is {_ulps(hi, emax)} ulps below hi")
    return out


# -- strategies -----------------------------------------------------------------------------------
FRACTIONS = st.tuples(st.floats(0, 1), st.floats(0, 1))
ORDINARY = st.floats(-1e3, 1e3, allow_nan=False)
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, -1e-300, 1e300, -1e300, DBL_MAX,
           -DBL_MAX, 1.0, -1.0, 0.5, 2.0, 1024.0, -1024.0, TRIG_LIMIT, -TRIG_LIMIT]


@st.composite
def magnitudes(draw) -> float:
    """Doubles of every magnitude: subnormal, tiny (1e-300), ordinary, huge (1e300)."""
    e = draw(st.integers(-1074, 1023))
    m = draw(st.floats(1, 2, exclude_max=True))
    return math.copysign(math.ldexp(m, e), draw(st.sampled_from([1.0, -1.0]))) if e > -1023 else \
        draw(st.sampled_from([1.0, -1.0])) * math.ldexp(draw(st.integers(1, 2**52 - 1)), -1074)


EXTREME = st.one_of(magnitudes(), st.sampled_from(SPECIAL), st.floats(allow_nan=False))
WITH_INF = st.one_of(EXTREME, st.sampled_from([INF, -INF]))


@st.composite
def boxes(draw, elements=ORDINARY) -> Box:
    """Random, degenerate, zero-straddling and narrow (a few ulps, or relative 1e-9) intervals."""
    kind = draw(st.sampled_from(["pair", "pair", "point", "zero", "ulps", "narrow"]))
    a = draw(elements)
    if kind == "pair":
        a, b = sorted([a, draw(elements)])
    elif kind == "point":
        b = a
    elif kind == "zero":
        a, b = -abs(a), abs(draw(elements))
    elif kind == "ulps":
        b = _step(a, draw(st.integers(0, 16))) if math.isfinite(a) else a
    else:
        b = a + abs(a) * 1e-9 if math.isfinite(a) else a
    a = DBL_MAX if a == INF else a  # a valid interval has lo < inf and hi > -inf
    b = -DBL_MAX if b == -INF else b
    if not a <= b:
        a, b = b, a
    return Box(a, b, draw(FRACTIONS))


def batch(strategy, size: int = 24):
    return st.lists(strategy, min_size=4, max_size=size)


# -- the generated code -------------------------------------------------------------------------
def test_each_constraint_calls_its_primitive(arch):
    """The generated C computes each constraint with the runtime primitive it is meant to test."""
    gen = generate(arch)
    parts = [getattr(gen.plan, side, None) for side in ("design", "pose")]  # per-side precomputation
    ops = [op for part in parts if part is not None for op in part.ops]
    ops += [op for g in gen.plan.shared for op in g.ops] + [op for g in gen.plan.own if g for op in g.ops]
    producer = {t: op for op in ops for t in op.targets}
    for out in gen.plan.outputs:
        seen, stack, funcs = set(), [out.root], []
        while stack:
            op = producer.get(stack.pop())
            if op is None or id(op) in seen:
                continue
            seen.add(id(op))
            funcs.append(op)
            stack.extend(op.args)
        expected = CONSTRAINTS[out.name][1]
        assert sorted(op.func for op in funcs) == sorted(expected), (out.name, [op.func for op in funcs])
        if out.name in POWERS:
            assert [op.power for op in funcs] == [POWERS[out.name]]
    assert gen.plan.outputs[list(CONSTRAINTS).index("lt")].strict
    module_c = gen.files[gen.module_file]
    for call in ("iv_sin(p_x)", "iv_cos(p_y)", "iv_sincos(q_z, ", "iv_div(p_x, p_y, ", "iv_inv(p_x, "):
        assert call in module_c
    assert set(PRIMS) == set(CONSTRAINTS)


# -- soundness over random boxes ----------------------------------------------------------------
@settings(max_examples=120)
@given(batch(boxes(ORDINARY)))
def test_unary_ordinary_boxes(module, xs):
    """Every one-argument primitive encloses its exact range on ordinary, point and zero-straddling boxes,
    and is within 64 ulps of it."""
    check(module, UNARY, xs, tight=True)


@settings(max_examples=150)
@given(batch(boxes(WITH_INF)))
def test_unary_extreme_boxes(module, xs):
    """Every one-argument primitive encloses its exact range on subnormal, tiny, huge and infinite boxes."""
    check(module, UNARY, xs, tight=True)


@settings(max_examples=150)
@given(batch(st.tuples(boxes(ORDINARY), boxes(ORDINARY))))
def test_binary_ordinary_boxes(module, pairs):
    """+, -, *, /, min, max (and the strict x < y) enclose their exact range on ordinary boxes, tightly."""
    xs, ys = [p[0] for p in pairs], [p[1] for p in pairs]
    check(module, BINARY, xs, ys, tight=True)


@settings(max_examples=200)
@given(batch(st.tuples(boxes(WITH_INF), boxes(WITH_INF))))
def test_binary_extreme_boxes(module, pairs):
    """+, -, *, /, min, max enclose their exact range with subnormal, huge and infinite end points
    (overflow, underflow, 0 * inf)."""
    xs, ys = [p[0] for p in pairs], [p[1] for p in pairs]
    check(module, BINARY, xs, ys, tight=True)


# -- trigonometry ---------------------------------------------------------------------------------
@st.composite
def near_half_pi_multiples(draw) -> Box:
    """Boxes with an end point within a few ulps of k pi/2: small k, the kernel's |x| <= 1024 and the
    C library's 1024 < |x| <= 2^40."""
    k = draw(st.one_of(st.integers(-8, 8), st.integers(-700, 700),
                       st.integers(0, 38).flatmap(lambda e: st.integers(2**e, 2 ** (e + 1))),
                       st.integers(0, 38).flatmap(lambda e: st.integers(-(2 ** (e + 1)), -(2**e))),
                       st.sampled_from([651, 652, 653, 2**20 - 1, 2**20, 2**30, 7 * 10**11])))
    with mp.workdps(40):
        c = float(k * mp.pi / 2)
    c = _step(c, draw(st.one_of(st.sampled_from([0, 0, -1, 1]), st.integers(-4, 4))))
    kind = draw(st.sampled_from(["point", "ulps", "right", "left", "around"]))
    width = st.one_of(st.sampled_from([1e-12, 1e-6, 0.01, 0.5, 1.5, 3.0, 3.2, 6.3]), st.floats(0, 7))
    if kind == "point":
        a, b = c, c
    elif kind == "ulps":
        a, b = c, _step(c, draw(st.integers(0, 8)))
    elif kind == "right":
        a, b = c, c + draw(width)
    elif kind == "left":
        a, b = c - draw(width), c
    else:
        a, b = c - draw(width), c + draw(width)
    return Box(min(a, b), max(a, b), draw(FRACTIONS))


@settings(max_examples=200)
@given(batch(near_half_pi_multiples()))
def test_trig_near_multiples_of_half_pi(module, xs):
    """sin, cos (alone and as one sincos) and tan enclose their exact range, within 64 ulps (or 2^-60),
    when end points lie within a few ulps of an extremum or pole k pi/2."""
    check(module, TRIG, xs, tight=True)


def _sweep_boxes() -> list[Box]:
    """For every k in -700..700 (both sides of the kernel limit 1024): the doubles around k pi/2 as points
    and as a two-ulp box; for k of every magnitude up to 2^39: boxes whose end point is the double
    just below or just above k pi/2, so that the extremum or pole lies inside by less than one ulp."""
    out = []
    rng = np.random.default_rng(20240611)
    with mp.workdps(60):
        for k in range(-700, 701):
            c = float(k * mp.pi / 2)
            out += [Box(_step(c, n), _step(c, n)) for n in (-1, 0, 1)] + [Box(_step(c, -1), _step(c, 1))]
        for e in range(8, 39):
            for k in rng.integers(2**e, 2 ** (e + 1), size=12).tolist():
                k *= int(rng.choice([-1, 1]))
                exact = k * mp.pi / 2
                c = float(exact)
                below = c if c < exact else _step(c, -1)
                above = _step(below, 1)
                w = float(rng.uniform(0.01, 1.5))
                out += [Box(below, below + w), Box(above - w, above), Box(below, above)]
    return out


SWEEP = _sweep_boxes()


def test_trig_sweep_of_half_pi_multiples(module):
    """sin, cos, sincos and tan at and around every k pi/2 for |k| <= 700, and with an extremum or pole
    less than one ulp inside an end of the box for k up to 2^39: sound and within 64 ulps (or 2^-60)."""
    for i in range(0, len(SWEEP), 2048):
        check(module, TRIG, SWEEP[i:i + 2048], tight=True)


@st.composite
def huge_trig_boxes(draw) -> Box:
    """Boxes with an end point beyond +-2^40 (or infinite), wide or a single point."""
    a = draw(st.one_of(st.floats(2**40, 1e300), st.floats(-1e300, -(2**40)), st.sampled_from([INF, -INF]),
                       st.floats(-10, 10)))
    b = draw(st.one_of(st.floats(2**40, 1e300, exclude_min=True),
                       st.floats(-1e300, -(2**40), exclude_max=True), st.sampled_from([INF, -INF])))
    a, b = sorted([a, b])
    if a == INF:
        a = DBL_MAX
    if b == -INF:
        b = -DBL_MAX
    if draw(st.booleans()) and math.isfinite(b) and abs(b) > TRIG_LIMIT:
        a = b  # a point beyond the limit
    return Box(a, b, draw(FRACTIONS))


@settings(max_examples=60)
@given(batch(huge_trig_boxes()))
def test_trig_beyond_limit(module, xs):
    """Beyond |x| = 2^40 sin and cos give exactly [-1, 1] and tan the whole line (never satisfied)."""
    check(module, TRIG, xs)
    ev = evaluate(module, xs)
    names = module.constraint_names
    for name in ("sin", "cos", "sincos_sin", "sincos_cos"):
        j = names.index(name)
        assert np.all(ev.lo[:, j] == -1.0) and np.all(ev.hi[:, j] == 1.0), name
    j = names.index("tan")
    assert np.all(ev.lo[:, j] == -INF) and np.all(ev.hi[:, j] == INF) and np.all(ev.status[:, j] == 0)


# -- domains -----------------------------------------------------------------------------------
EDGES = [-1.0, 0.0, 1.0]
NEAR_EDGES = st.builds(lambda e, n: _step(e, n) if n else e, st.sampled_from(EDGES), st.integers(-3, 3))
DOMAIN_ELEMENTS = st.one_of(NEAR_EDGES, st.floats(-3, 3), st.sampled_from([-0.0, 5e-324, -5e-324]),
                            st.floats(-1e6, -1), st.floats(1, 1e6))


@settings(max_examples=200)
@given(batch(boxes(DOMAIN_ELEMENTS)))
def test_domain_edges(module, xs):
    """sqrt, log, asin, acos, 1/x, x^r, tan on boxes partly or wholly outside their domain: wholly
    outside is violated with NaN bounds, partly outside is never satisfied and encloses the part inside."""
    check(module, DOMAIN, xs)


@settings(max_examples=100)
@given(batch(st.tuples(boxes(st.one_of(ORDINARY, st.sampled_from([0.0, -0.0, INF, -INF]))),
                       boxes(DOMAIN_ELEMENTS))))
def test_division_by_boxes_containing_zero(module, pairs):
    """x / y with 0 in y: the whole line when 0 is inside y (or in x), a half line when 0 is an end of y,
    never satisfied; y = [0, 0] is violated with NaN bounds."""
    xs, ys = [p[0] for p in pairs], [p[1] for p in pairs]
    check(module, ["div"], xs, ys)
    ev = evaluate(module, xs, ys)
    j = module.constraint_names.index("div")
    for i, (x, y) in enumerate(pairs):
        lo, hi = ev.lo[i, j], ev.hi[i, j]
        if not y.a <= 0 <= y.b:
            continue
        assert ev.status[i, j] != SATISFIED
        where = f"[{x.a!r}, {x.b!r}] / [{y.a!r}, {y.b!r}] = [{lo!r}, {hi!r}]"
        if y.a == 0 and y.b == 0:
            assert ev.status[i, j] == VIOLATED and math.isnan(lo) and math.isnan(hi), where
        elif y.a < 0 < y.b or x.a <= 0 <= x.b:
            assert lo == -INF and hi == INF, where
        elif (x.a > 0) == (y.b > 0):  # positive quotients: [min, +inf)
            assert hi == INF and lo > -INF, where
        else:
            assert lo == -INF and hi < INF, where


# -- status ----------------------------------------------------------------------------------------
SIGN_ELEMENTS = st.one_of(st.floats(-2, 2), st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0]),
                          NEAR_EDGES, st.floats(-100, 100))


@settings(max_examples=200)
@given(batch(st.tuples(boxes(SIGN_ELEMENTS), boxes(SIGN_ELEMENTS))))
def test_status_matches_sign_of_g(module, pairs):
    """Status of g <= 0 over boxes near the zeros of g: 1 only when every sampled value is <= 0 (< 0 when
    strict) and g is defined on the whole box; -1 only when every sampled value where g is defined is > 0."""
    xs, ys = [p[0] for p in pairs], [p[1] for p in pairs]
    check(module, list(PRIMS), xs, ys, xs)


# -- documented special cases ----------------------------------------------------------------------
SPECIAL_CASES = [
    # name, x, y, expected (lo, hi) or None (only the general checks), expected status or None
    ("mul", (0.0, 0.0), (-INF, INF), (0.0, 0.0), SATISFIED),
    ("mul", (0.0, 2.0), (-INF, -1.0), (-INF, 0.0), SATISFIED),
    ("mul", (-INF, 0.0), (0.0, INF), (-INF, 0.0), SATISFIED),
    ("mul", (0.0, INF), (0.0, 0.0), (0.0, 0.0), SATISFIED),
    ("mul", (-INF, INF), (0.0, 0.0), (0.0, 0.0), SATISFIED),
    ("mul", (-INF, -1.0), (-INF, -1.0), (1.0, INF), VIOLATED),
    ("mul", (1e300, 1e300), (1e300, 1e300), (DBL_MAX, INF), VIOLATED),
    ("div", (1.0, 2.0), (-1.0, 1.0), (-INF, INF), 0),
    ("div", (1.0, 2.0), (0.0, 4.0), (0.25, INF), VIOLATED),
    ("div", (-2.0, -1.0), (0.0, 4.0), (-INF, -0.25), 0),
    ("div", (1.0, 2.0), (-4.0, 0.0), (-INF, -0.25), 0),
    ("div", (1.0, 2.0), (0.0, 0.0), None, VIOLATED),
    ("div", (0.0, 0.0), (0.0, 0.0), None, VIOLATED),
    ("div", (1.0, INF), (1.0, INF), (0.0, INF), 0),
    ("inv", (0.0, 0.0), None, None, VIOLATED),
    ("inv", (0.0, 2.0), None, (0.5, INF), VIOLATED),
    ("inv", (-2.0, 0.0), None, (-INF, -0.5), 0),
    ("inv", (1.0, INF), None, (0.0, 1.0), 0),
    ("sqrt", (-2.0, -1.0), None, None, VIOLATED),
    ("sqrt", (-1.0, 4.0), None, (0.0, 2.0), 0),
    ("sqrt", (1.0, INF), None, None, VIOLATED),
    ("sqrt", (0.0, 0.0), None, (0.0, 0.0), SATISFIED),
    ("exp", (1.0, INF), None, None, VIOLATED),
    ("exp", (-INF, 0.0), None, None, 0),
    ("log", (-1.0, 0.0), None, None, VIOLATED),
    ("log", (0.0, 1.0), None, None, 0),
    ("log", (0.5, 1.0), None, None, 0),
    ("log", (0.25, 0.5), None, None, SATISFIED),
    ("asin", (1.5, 2.0), None, None, VIOLATED),
    ("asin", (-2.0, -1.5), None, None, VIOLATED),
    ("asin", (-2.0, -0.5), None, None, 0),
    ("acos", (-3.0, -2.0), None, None, VIOLATED),
    ("acos", (2.0, 3.0), None, None, VIOLATED),
    ("pow_1_3", (-2.0, -1.0), None, None, VIOLATED),
    ("pow_m2_3", (-1.0, 0.0), None, None, VIOLATED),
    ("pow_m2_3", (0.0, 1.0), None, None, VIOLATED),
    ("pow_m3_2", (0.0, 0.0), None, None, VIOLATED),
    ("atan", (1.0, INF), None, None, VIOLATED),
    ("tan", (1.0, 2.0), None, (-INF, INF), 0),
    ("sin", (1.0, INF), None, (-1.0, 1.0), 0),
    ("cos", (-INF, INF), None, (-1.0, 1.0), 0),
]


@pytest.mark.parametrize("name, x, y, expected, status", SPECIAL_CASES)
def test_documented_special_cases(module, name, x, y, expected, status):
    """The cases of the runtime's header: 0 * inf = 0, division by intervals containing 0, infinite end
    points, arguments outside the domain; each is also checked against mpmath as above."""
    bx = Box(*x, (0.25, 0.75))
    by = Box(*y, (0.25, 0.75)) if y is not None else bx
    check(module, [name], [bx], [by], [bx])
    ev = evaluate(module, [bx], [by], [bx])
    j = module.constraint_names.index(name)
    lo, hi, st_ = ev.lo[0, j], ev.hi[0, j], int(ev.status[0, j])
    if expected is not None:
        assert (lo, hi) == expected
    if status is not None:
        assert st_ == status
