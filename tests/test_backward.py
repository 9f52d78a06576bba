"""The backward (projection) operators of templates/runtime/ivcontract.h, and the forward atan2 of
templates/runtime/ivruntime.h, against mpmath.

A C harness (tests/c/backward_harness.c) is compiled once per session with the interval flags of
generator/build/toolchain.py and -Wall -Wextra -Werror, and loaded with cffi in ABI mode. Each batch of
hypothesis examples is one C call (plus one for the targets when they are forward images, computed by
the runtime itself):

  - soundness: for argument boxes and a target Z, every point whose exact image lies in Z (and in f's
    domain) lies in the contracted box, and the operator did not return 0; the result never
    leaves the argument. The points: end points and corners, random interior points, special points
    (0, +-1, k pi/2, next to the poles), and the exact preimages of Z's end points and of interior
    points of Z on every branch (binary operations: the solutions through each sampled point of one
    argument; atan2: the points where the ray of angle z enters and leaves the box). An infinite end
    point is the real number +-2^1100 (beyond every double), as in test_primitives.py. Images are
    computed in mpmath at 80 digits (2300 bits for +, -, *, /, which makes them exact); preimages
    carry the error of 80 digits, so their containment allows 2^-200 relative.
  - effectiveness (an operator returning its argument unchanged fails): where f is monotone, Z = f(X_sub)
    contracts X to X_sub within 64 ulps, or to a box whose image is within 64 ulps of f(X_sub) (no
    preimage of an ill-conditioned function can be tighter); binary operations on known answers.
  - forward atan2: inclusion at corners, edges and interior points, across the branch cut, around the
    origin and with infinite bounds; the domain flags; tightness (64 ulps) for finite boxes off the cut.
"""
from __future__ import annotations

import math
import struct
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cffi
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mpmath import mp, mpf

from generator.build.toolchain import INTERVAL_FLAGS, OPTIMIZE_FLAGS, find_compiler

REPO = Path(__file__).resolve().parent.parent
RUNTIME = REPO / "templates" / "runtime"
HARNESS = Path(__file__).resolve().parent / "c" / "backward_harness.c"
STRICT_CFLAGS = ("-Wall", "-Wextra", "-Werror")

DPS = 80
EXACT_PREC = 2300  # bits: sums and products of doubles (and of +-2^1100) are exact
ULPS = 64
INF = math.inf
NAN = math.nan
DBL_MAX = sys.float_info.max
BIG = mpf(2) ** 1100  # a real beyond every double: stands for an infinite end point
TINY = mpf(2) ** -1100  # a real between 0 and the smallest positive double
FUZZ = mpf(2) ** -200  # relative error allowed to computed (not exact) preimages
TRIG_LIMIT = 2.0**40
LIBM_SLACK = 2.0**-1000  # absolute slack of the tightness checks (IV_ABS = 2^-1060)
TRIG_SLACK = 2.0**-60  # IV_TRIG_ABS = 2^-70
PI_LO, PI_HI = float.fromhex("0x1.921fb54442d18p+1"), float.fromhex("0x1.921fb54442d19p+1")
MAYBE_UNDEFINED, UNDEFINED = 1, 2

UNARY_CODES = {n: i for i, n in enumerate(
    ["neg", "inv", "sqr", "powi", "powr", "sqrt", "exp", "log", "sin", "cos", "tan", "asin", "acos", "atan", "abs"])}
BINARY_CODES = {n: i for i, n in enumerate(["add", "sub", "mul", "div", "min", "max", "atan2"])}

CDEF = """
void bh_unary(int op, size_t n, const double *z, double *x, int *ok, int n_pow, const double *e);
void bh_binary(int op, size_t n, const double *z, double *x, double *y, int *ok);
void bh_sincos(size_t n, const double *s, const double *c, double *x, int *ok);
void bh_meet(size_t n, double *x, const double *y, int *ok);
void bh_forward_unary(int op, size_t n, const double *x, double *z, unsigned *dom, int n_pow, const double *e);
void bh_forward_binary(int op, size_t n, const double *x, const double *y, double *z, unsigned *dom);
void bh_pt_atan2(size_t n, const double *y, const double *x, double *out);
void bh_cold_sincos(size_t n, const double *x, double *s, double *c);
"""


# -- the harness --------------------------------------------------------------------------------
class Harness:
    """Batch calls into the compiled harness; intervals are (n, 2) float64 arrays."""

    def __init__(self, ffi: cffi.FFI, lib) -> None:
        self.ffi, self.lib = ffi, lib

    def _buf(self, a: np.ndarray, ctype: str = "double[]"):
        return self.ffi.from_buffer(ctype, a)

    @staticmethod
    def _ivs(v) -> np.ndarray:
        return np.array(v, dtype=np.float64).reshape(-1, 2).copy(order="C")

    def unary(self, op: str, z, x, n_pow: int = 0, e=(0.0, 0.0)):
        z, x, e = self._ivs(z), self._ivs(x), np.array(e, dtype=np.float64)
        ok = np.zeros(len(x), dtype=np.intc)
        self.lib.bh_unary(UNARY_CODES[op], len(x), self._buf(z), self._buf(x), self._buf(ok, "int[]"), n_pow,
                          self._buf(e))
        return x, ok

    def binary(self, op: str, z, x, y):
        z, x, y = self._ivs(z), self._ivs(x), self._ivs(y)
        ok = np.zeros(len(x), dtype=np.intc)
        self.lib.bh_binary(BINARY_CODES[op], len(x), self._buf(z), self._buf(x), self._buf(y),
                           self._buf(ok, "int[]"))
        return x, y, ok

    def sincos(self, s, c, x):
        s, c, x = self._ivs(s), self._ivs(c), self._ivs(x)
        ok = np.zeros(len(x), dtype=np.intc)
        self.lib.bh_sincos(len(x), self._buf(s), self._buf(c), self._buf(x), self._buf(ok, "int[]"))
        return x, ok

    def meet(self, x, y):
        x, y = self._ivs(x), self._ivs(y)
        ok = np.zeros(len(x), dtype=np.intc)
        self.lib.bh_meet(len(x), self._buf(x), self._buf(y), self._buf(ok, "int[]"))
        return x, ok

    def forward_unary(self, op: str, x, n_pow: int = 0, e=(0.0, 0.0)):
        x, e = self._ivs(x), np.array(e, dtype=np.float64)
        z, dom = np.zeros_like(x), np.zeros(len(x), dtype=np.uintc)
        self.lib.bh_forward_unary(UNARY_CODES[op], len(x), self._buf(x), self._buf(z), self._buf(dom, "unsigned[]"),
                                  n_pow, self._buf(e))
        return z, dom

    def forward_binary(self, op: str, x, y):
        x, y = self._ivs(x), self._ivs(y)
        z, dom = np.zeros_like(x), np.zeros(len(x), dtype=np.uintc)
        self.lib.bh_forward_binary(BINARY_CODES[op], len(x), self._buf(x), self._buf(y), self._buf(z),
                                   self._buf(dom, "unsigned[]"))
        return z, dom

    def cold_sincos(self, x):
        x = self._ivs(x)
        s, c = np.zeros_like(x), np.zeros_like(x)
        self.lib.bh_cold_sincos(len(x), self._buf(x), self._buf(s), self._buf(c))
        return s, c

    def pt_atan2(self, y, x):
        y, x = np.array(y, dtype=np.float64), np.array(x, dtype=np.float64)
        out = np.zeros_like(x)
        self.lib.bh_pt_atan2(len(x), self._buf(y), self._buf(x), self._buf(out))
        return out


def _build_harness(tmp_path_factory, *defines: str, cdef: str = CDEF) -> Harness:
    out = tmp_path_factory.mktemp("backward") / "backward_harness.so"
    cmd = [*find_compiler(), *OPTIMIZE_FLAGS, *INTERVAL_FLAGS, *STRICT_CFLAGS, *defines, "-shared", f"-I{RUNTIME}",
           str(HARNESS), str(RUNTIME / "prims.c"), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    ffi = cffi.FFI()
    ffi.cdef(cdef)
    return Harness(ffi, ffi.dlopen(str(out)))


@pytest.fixture(scope="session")
def harness(tmp_path_factory) -> Harness:
    """The harness built with exactly the modules' flags, warnings as errors."""
    return _build_harness(tmp_path_factory)


@pytest.fixture(scope="session")
def poisoned(tmp_path_factory) -> Harness:
    """The harness built with -DBH_POISON: one chosen forward call inside an operator returns NaN."""
    return _build_harness(tmp_path_factory, "-DBH_POISON",
                          cdef=CDEF + "void bh_poison(long at, int how);\nlong bh_poison_calls(void);\n")


# -- doubles and reals ----------------------------------------------------------------------------
def _ordinal(x: float) -> int:
    """Position of x among the doubles (consecutive doubles differ by 1; -0.0 and 0.0 are both 0)."""
    i = struct.unpack("<q", struct.pack("<d", x))[0]
    return i if i >= 0 else -(i & 0x7FFFFFFFFFFFFFFF)


def _from_ordinal(i: int) -> float:
    bits = i if i >= 0 else (-i) | (1 << 63)
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


def _step(x: float, n: int) -> float:
    """The double n steps above x (below for n < 0), kept finite."""
    return _from_ordinal(max(_ordinal(-DBL_MAX), min(_ordinal(DBL_MAX), _ordinal(x) + n)))


def _ulps(bound: float, exact) -> int:
    """Doubles between a bound and the double nearest a real (inf is one step past DBL_MAX)."""
    return abs(_ordinal(bound) - _ordinal(float(exact)))


def _end(v: float):
    """A double end point as a real point of the box (+-inf -> +-2^1100)."""
    return BIG if v == INF else -BIG if v == -INF else mpf(v)


def _contains(lo: float, hi: float, p, fuzzy: bool = False) -> bool:
    """p in [lo, hi] (infinite bounds contain every real); a computed point may miss by 2^-200 relative."""
    d = abs(p) * FUZZ + TINY if fuzzy else 0
    return (lo == -INF or mpf(lo) <= p + d) and (hi == INF or p - d <= mpf(hi))


def _enclosure(v) -> tuple[float, float]:
    """The tightest double interval around a real."""
    f = float(v)
    return (f if mpf(f) <= v else _step(f, -1)), (f if mpf(f) >= v else _step(f, 1))


def _lerp(a: float, b: float, t: float) -> float:
    """A finite double of [a, b] at fraction t (an infinite end counts as +-1e300, or as the other end)."""
    a2 = a if a > -INF else min(-1e300, b)
    b2 = b if b < INF else max(1e300, a)
    return min(max(a2 * (1 - t) + b2 * t, a2), b2)


def _digits(*vs) -> int:
    """Working digits so that v / pi is known far beyond its integer part."""
    m = max([abs(float(v)) for v in vs if abs(v) < BIG] + [1.0])
    return DPS + int(math.log10(m)) + 5


# -- exact functions (mpf arguments; None outside the domain) --------------------------------------
def _exp(p):
    # a stand-in real beyond every double (below every positive double) where exp over- or underflows
    return mpf(2) ** 1500 if p > 1000 else mpf(2) ** -1500 if p < -1000 else mp.exp(p)


def _log(p):
    return mp.log(p) if p > 0 else None


def _sqrt(p):
    return mp.sqrt(p) if p >= 0 else None


def _inv(p):
    return 1 / p if p != 0 else None


def _unit(f):
    return lambda p: f(p) if -1 <= p <= 1 else None


def _powr(r):
    def f(p):
        if p < 0 or (p == 0 and r < 0):
            return None
        return mpf(0) if p == 0 else mp.power(p, r)
    return f


def _root(z, n: int):
    """The real n-th root of z (odd n: of either sign)."""
    return mp.sign(z) * mp.root(abs(z), n)


# -- preimages: every real p of [lo, hi] with f(p) = z ------------------------------------------------
def _in(ps, lo, hi):
    return [p for p in ps if lo <= p <= hi]


def _branches(lo, hi, s0, s1):
    """The integers m with [(m + s0) pi, (m + s1) pi] meeting [lo, hi], or [] when more than 8 (the
    operators leave such boxes unchanged)."""
    if not (abs(lo) < BIG and abs(hi) < BIG) or hi - lo > 30:
        return []
    with mp.workdps(_digits(lo, hi)):
        m0, m1 = int(mp.ceil(lo / mp.pi - s1)), int(mp.floor(hi / mp.pi - s0))
    return list(range(m0, m1 + 1)) if m1 - m0 <= 8 else []


def _pre_sin(z, lo, hi):
    if not -1 <= z <= 1:
        return []
    with mp.workdps(_digits(lo, hi)):
        return _in([m * mp.pi + (-1) ** m * mp.asin(z) for m in _branches(lo, hi, -0.5, 0.5)], lo, hi)


def _pre_cos(z, lo, hi):
    if not -1 <= z <= 1:
        return []
    with mp.workdps(_digits(lo, hi)):
        return _in([m * mp.pi + mp.acos((-1) ** m * z) for m in _branches(lo, hi, 0, 1)], lo, hi)


def _pre_tan(z, lo, hi):
    with mp.workdps(_digits(lo, hi)):
        return _in([m * mp.pi + mp.atan(z) for m in _branches(lo, hi, -0.5, 0.5)], lo, hi)


def _pre_even(root):
    return lambda z, lo, hi: _in([root(z), -root(z)], lo, hi) if z >= 0 else []


def _multiples_half_pi(lo, hi):
    """k pi/2 inside [lo, hi], and the reals 2^-200 (relative) beside them: the extrema, zeros and poles."""
    if not (abs(lo) < BIG and abs(hi) < BIG) or hi - lo > 30:
        return []
    out = []
    with mp.workdps(_digits(lo, hi) + 70):
        h = mp.pi / 2
        for k in range(int(mp.ceil(lo / h)), int(mp.floor(hi / h)) + 1):
            c = k * h
            d = max(abs(c), 1) * mpf(2) ** -200
            out += [c - d, c, c + d]
    return _in(out, lo, hi)


def _specials(lo, hi):
    return _in([mpf(0), -TINY, TINY, mpf(1), mpf(-1), mpf(2), mpf(-2)], lo, hi)


@dataclass(frozen=True)
class Unary:
    """z = f(x): the exact f, its preimages, and how it is called."""

    name: str
    op: str  # the harness's operator
    f: Callable
    pre: Callable  # (z, lo, hi) -> the reals of [lo, hi] with f = z
    n_pow: int = 0
    r: object = None  # powr's exponent (exact)
    trig: bool = False
    regions: tuple = ()  # intervals where f is monotone and defined (effectiveness)
    slack: float = LIBM_SLACK

    @property
    def e(self) -> tuple[float, float]:
        return _enclosure(self.r) if self.r is not None else (0.0, 0.0)


def _powr_op(name: str, r) -> Unary:
    def pre(z, lo, hi):
        if z < 0 or (z == 0 and r < 0):
            return []
        return _in([mpf(0) if z == 0 else mp.power(z, 1 / r)], lo, hi)
    return Unary(name, "powr", _powr(r), pre, r=r, regions=((1e-2, 1e2),))


def _powi_op(n: int) -> Unary:
    if n % 2:
        return Unary(f"pow{n}", "powi", lambda p: p**n, lambda z, lo, hi: _in([_root(z, n)], lo, hi), n_pow=n,
                     regions=((-1e2, 1e2), (1e-3, 10.0)), slack=0.0)
    return Unary(f"pow{n}", "powi", lambda p: p**n, _pre_even(lambda z: mp.root(z, n)), n_pow=n,
                 regions=((0.0, 1e2), (-1e2, -1e-3)), slack=0.0)


with mp.workdps(DPS):  # the exponents of x^r, exact to 80 digits (their enclosures are the tightest)
    EXPONENTS = {"pow_1_3": mpf(1) / 3, "pow_4_3": mpf(4) / 3, "pow_m2_3": mpf(-2) / 3, "pow_pi": +mp.pi,
                 "pow_m3_2": mpf(-3) / 2}
_HALF_PI = math.pi / 2
UNARY = {u.name: u for u in [
    Unary("neg", "neg", lambda p: -p, lambda z, lo, hi: _in([-z], lo, hi), regions=((-1e300, 1e300),), slack=0.0),
    Unary("inv", "inv", _inv, lambda z, lo, hi: _in([1 / z], lo, hi) if z != 0 else [],
          regions=((1e-3, 1e3), (-1e3, -1e-300)), slack=0.0),
    Unary("sqr", "sqr", lambda p: p * p, _pre_even(mp.sqrt), regions=((0.0, 1e150), (-1e3, -1e-300)), slack=0.0),
    _powi_op(3), _powi_op(4), _powi_op(5), _powi_op(6),
    *[_powr_op(name, r) for name, r in EXPONENTS.items()],
    Unary("sqrt", "sqrt", _sqrt, lambda z, lo, hi: _in([z * z], lo, hi) if z >= 0 else [],
          regions=((0.0, 1e300),), slack=0.0),
    Unary("exp", "exp", _exp, lambda z, lo, hi: _in([mp.log(z)], lo, hi) if z > 0 else [],
          regions=((-700.0, 700.0), (-1e-3, 1e-3))),
    Unary("log", "log", _log, lambda z, lo, hi: _in([mp.exp(z)], lo, hi) if abs(z) < 1e5 else [],
          regions=((1e-300, 1e300), (0.5, 2.0))),
    Unary("sin", "sin", mp.sin, _pre_sin, trig=True, slack=TRIG_SLACK,
          regions=((-_HALF_PI + 1e-9, _HALF_PI - 1e-9), (_HALF_PI + 1e-9, 3 * _HALF_PI - 1e-9),
                   (-201 * _HALF_PI + 1e-7, -199 * _HALF_PI - 1e-7))),
    Unary("cos", "cos", mp.cos, _pre_cos, trig=True, slack=TRIG_SLACK,
          regions=((1e-9, math.pi - 1e-9), (-math.pi + 1e-9, -1e-9), (300 * math.pi + 1e-7, 301 * math.pi - 1e-7))),
    Unary("tan", "tan", mp.tan, _pre_tan, trig=True,
          regions=((-_HALF_PI + 1e-6, _HALF_PI - 1e-6), (_HALF_PI + 1e-6, 3 * _HALF_PI - 1e-6))),
    Unary("asin", "asin", _unit(mp.asin),
          lambda z, lo, hi: _in([mp.sin(z)], lo, hi) if abs(z) <= mp.pi / 2 else [],
          regions=((-1.0, 1.0), (-0.5, 0.5))),
    Unary("acos", "acos", _unit(mp.acos),
          lambda z, lo, hi: _in([mp.cos(z)], lo, hi) if 0 <= z <= mp.pi else [],
          regions=((-1.0, 1.0), (-0.5, 0.5))),
    Unary("atan", "atan", mp.atan, lambda z, lo, hi: _in([mp.tan(z)], lo, hi) if abs(z) < mp.pi / 2 else [],
          regions=((-1e6, 1e6), (-1.0, 1.0))),
    Unary("abs", "abs", abs, lambda z, lo, hi: _in([z, -z], lo, hi) if z >= 0 else [],
          regions=((0.0, 1e300), (-1e300, 0.0)), slack=0.0),
]}


# -- strategies -----------------------------------------------------------------------------------
FRACTIONS = st.tuples(st.floats(0, 1), st.floats(0, 1))
ORDINARY = st.floats(-1e3, 1e3, allow_nan=False)
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, -1e-300, 1e300, -1e300, DBL_MAX,
           -DBL_MAX, 1.0, -1.0, 0.5, 2.0, 1024.0, -1024.0, TRIG_LIMIT, -TRIG_LIMIT]
EDGES = [-1.0, 0.0, 1.0]
NEAR_EDGES = st.builds(lambda e, n: _step(e, n) if n else e, st.sampled_from(EDGES), st.integers(-3, 3))


@st.composite
def magnitudes(draw) -> float:
    """Doubles of every magnitude: subnormal, tiny, ordinary, huge."""
    e = draw(st.integers(-1074, 1023))
    s = draw(st.sampled_from([1.0, -1.0]))
    if e <= -1023:
        return s * math.ldexp(draw(st.integers(1, 2**52 - 1)), -1074)
    return s * math.ldexp(draw(st.floats(1, 2, exclude_max=True)), e)


EXTREME = st.one_of(magnitudes(), st.sampled_from(SPECIAL), st.floats(allow_nan=False, allow_infinity=False))
WITH_INF = st.one_of(EXTREME, st.sampled_from([INF, -INF]))


@st.composite
def near_half_pi(draw) -> float:
    """Doubles within a few ulps of k pi/2 (small k, and k up to 2^39)."""
    k = draw(st.one_of(st.integers(-8, 8), st.integers(-700, 700),
                       st.integers(0, 38).flatmap(lambda e: st.integers(2**e, 2 ** (e + 1)))))
    with mp.workdps(40):
        c = float(k * mp.pi / 2)
    return _step(c, draw(st.integers(-3, 3)))


@dataclass(frozen=True)
class Box:
    """An interval [a, b] of doubles, fractions t in [0, 1] locating interior points, and more points."""

    a: float
    b: float
    ts: tuple[float, ...] = ()
    extra: tuple[float, ...] = ()

    def points(self) -> list:
        pa, pb = _end(self.a), _end(self.b)
        return [pa, pb] + [min(max(pa + mpf(t) * (pb - pa), pa), pb) for t in self.ts] + [mpf(v) for v in self.extra]

    @property
    def iv(self) -> tuple[float, float]:
        return (self.a, self.b)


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


@st.composite
def trig_boxes(draw) -> Box:
    c = draw(near_half_pi())
    w = draw(st.one_of(st.sampled_from([0.0, 1e-12, 1e-6, 0.01, 0.5, 1.5, 3.0, 3.2, 6.2, 6.3]), st.floats(0, 7)))
    kind = draw(st.sampled_from(["right", "left", "around"]))
    a, b = (c, c + w) if kind == "right" else (c - w, c) if kind == "left" else (c - w / 2, c + w / 2)
    return Box(a, b, draw(FRACTIONS))


ARGS = st.one_of(boxes(ORDINARY), boxes(WITH_INF), boxes(st.one_of(NEAR_EDGES, st.floats(-3, 3))))
TRIG_ARGS = st.one_of(trig_boxes(), boxes(ORDINARY), boxes(WITH_INF))


@st.composite
def targets(draw, elements=WITH_INF):
    """How Z is made: ("box", Box) drawn; ("image", t0, t1) the forward image of the sub-box at fractions
    t0 <= t1 of the argument(s) (t0 = t1: of a point); ("half", side, c) the half line [-inf, c] (side -1)
    or [c, inf] (side 1); ("half_image", side, t) the same with c an end of the image of a point."""
    kind = draw(st.sampled_from(["box", "image", "image", "point", "half", "half_image"]))
    if kind == "box":
        return ("box", draw(boxes(elements)))
    if kind == "image":
        t0, t1 = sorted(draw(FRACTIONS))
        return ("image", t0, t1)
    if kind == "point":
        t = draw(st.floats(0, 1))
        return ("image", t, t)
    side = draw(st.sampled_from([-1, 1]))
    if kind == "half":
        return ("half", side, draw(st.one_of(st.just(0.0), ORDINARY)))
    return ("half_image", side, draw(st.floats(0, 1)))


def _targets(image: Callable, specs: list) -> list[tuple[float, float]]:
    """Resolve the target specs; image(fractions) gives the forward images of the sub-boxes at the given
    fractions (t0, t1) of each case's argument(s), all in one call."""
    fractions = [(s[1], s[2]) if s[0] == "image" else (s[2], s[2]) if s[0] == "half_image" else (0.5, 0.5)
                 for s in specs]
    images = image(fractions)
    out = []
    for s, im in zip(specs, images):
        lo, hi = float(im[0]), float(im[1])
        if not lo <= hi:  # NaN: no image
            lo, hi = -INF, INF
        lo, hi = min(lo, DBL_MAX), max(hi, -DBL_MAX)  # a valid interval
        if s[0] == "box":
            out.append(s[1].iv)
        elif s[0] == "image":
            out.append((lo, hi))
        else:
            c = s[2] if s[0] == "half" else (lo if s[1] < 0 else hi)
            out.append((-INF, max(c, -DBL_MAX)) if s[1] < 0 else (min(c, DBL_MAX), INF))
    return out


def _sub_boxes(boxes_: list, fractions) -> list[tuple[float, float]]:
    return [(_lerp(b.a, b.b, t0), _lerp(b.a, b.b, t1)) for b, (t0, t1) in zip(boxes_, fractions)]


def _with_sub(box: Box, spec) -> Box:
    """The box with the ends of the sub-box whose image is the target among its sample points."""
    if spec[0] not in ("image", "half_image"):
        return box
    t0, t1 = (spec[1], spec[2]) if spec[0] == "image" else (spec[2], spec[2])
    return Box(box.a, box.b, box.ts, (_lerp(box.a, box.b, t0), _lerp(box.a, box.b, t1)))


def _z_values(zl: float, zh: float, ts) -> list:
    """Reals of Z: its end points (+-2^1100 for infinite ones), interior points, and 0, +-1 inside."""
    pl, ph = _end(zl), _end(zh)
    vals = [pl, ph] + [min(max(pl + mpf(t) * (ph - pl), pl), ph) for t in ts]  # (rounding may leave Z)
    return vals + [v for v in (mpf(0), mpf(1), mpf(-1)) if pl <= v <= ph]


# -- the checks ------------------------------------------------------------------------------------
def _in_z(v, zl: float, zh: float) -> bool:
    return (zl == -INF or mpf(zl) <= v) and (zh == INF or v <= mpf(zh))


def _near_bound(v, zl: float, zh: float) -> bool:
    return any(math.isfinite(b) and abs(v - mpf(b)) <= abs(mpf(b)) * FUZZ + TINY for b in (zl, zh))


def _image_in_z(f: Callable, args: tuple, v, zl: float, zh: float) -> bool:
    """Whether the exact f(*args) (v at the working precision) lies in Z. An image within 2^-200 of a bound
    of Z is computed again at 400 and 1400 digits (cos(1e-200) is 1 - 5e-401: below 1, while 80 digits
    say 1), and taken as equal to the bound if it still cannot be told apart."""
    for dps in (400, 1400):
        if not _near_bound(v, zl, zh):
            break
        with mp.workprec(max(mp.prec, int(dps * 3.33))):
            v = f(*args)
    return _in_z(v, zl, zh)


def _valid(lo: float, hi: float, a: float, b: float) -> bool:
    """A valid interval within the argument [a, b]."""
    return lo <= hi and a <= lo and hi <= b and lo < INF and hi > -INF


def _check_unary_one(u: Unary, x: Box, z: tuple[float, float], zts, lo: float, hi: float, ok: int) -> list[str]:
    zl, zh = z
    where = f"{u.name}: X=[{x.a!r}, {x.b!r}] Z=[{zl!r}, {zh!r}] -> [{lo!r}, {hi!r}] ok={ok}"
    if ok not in (0, 1):
        return [f"{where}: bad return value"]
    if ok == 1 and not _valid(lo, hi, x.a, x.b):
        return [f"{where}: not a valid interval within the argument"]
    if ok == 1 and lo == x.a and hi == x.b:
        return []  # unchanged: every point is still there
    pa, pb = _end(x.a), _end(x.b)
    points = [(p, False) for p in x.points() + _specials(pa, pb)]
    if u.trig:
        points += [(p, False) for p in _multiples_half_pi(pa, pb)]
    for v in _z_values(zl, zh, zts):
        points += [(p, True) for p in u.pre(v, pa, pb)]
    for p, fuzzy in points:
        v = u.f(p)
        if v is None:  # outside the domain
            continue
        if fuzzy or _image_in_z(u.f, (p,), v, zl, zh):
            if ok == 0:
                return [f"{where}: returned 0, but f({mp.nstr(p, 20)}) = {mp.nstr(v, 20)} is in Z"]
            if not _contains(lo, hi, p, fuzzy):
                return [f"{where}: MISSES {mp.nstr(p, 25)} where f = {mp.nstr(v, 25)} is in Z"]
    return []


def check_unary(h: Harness, u: Unary, xs: list[Box], specs: list) -> None:
    """One batch: targets, then the backward operator; every case checked against mpmath."""
    zs = _targets(lambda fr: h.forward_unary(u.op, _sub_boxes(xs, fr), u.n_pow, u.e)[0], specs)
    res, ok = h.unary(u.op, zs, [x.iv for x in xs], u.n_pow, u.e)
    problems: list[str] = []
    with mp.workdps(DPS):
        for i, x in enumerate(xs):
            zts = specs[i][1].ts if specs[i][0] == "box" else x.ts
            problems += _check_unary_one(u, _with_sub(x, specs[i]), zs[i], zts, res[i, 0], res[i, 1], int(ok[i]))
            if len(problems) >= 6:
                break
    assert not problems, "\n".join(problems)


def cases(args=ARGS, size: int = 12):
    return st.lists(st.tuples(args, targets()), min_size=2, max_size=size)


def _split(batch):
    return [c[0] for c in batch], [c[1] for c in batch]


# -- unary soundness ----------------------------------------------------------------------------
NONTRIG = [n for n, u in UNARY.items() if not u.trig]
TRIG = [n for n, u in UNARY.items() if u.trig]


@pytest.mark.parametrize("name", NONTRIG)
@settings(max_examples=15)
@given(batch=cases())
def test_unary_sound(harness, name, batch):
    """Every point of the argument whose exact image lies in Z (and in the domain) is kept, on ordinary,
    extreme, infinite and domain-edge boxes, against drawn targets, forward images and half lines."""
    xs, specs = _split(batch)
    check_unary(harness, UNARY[name], xs, specs)


@pytest.mark.parametrize("name", TRIG)
@settings(max_examples=40)
@given(batch=cases(TRIG_ARGS))
def test_trig_sound(harness, name, batch):
    """sin, cos, tan: sound on boxes with an end point within ulps of k pi/2 (small k and up to 2^39),
    of every width around one period, and beyond the enumeration limit."""
    xs, specs = _split(batch)
    check_unary(harness, UNARY[name], xs, specs)


# -- unary effectiveness ----------------------------------------------------------------------------
@st.composite
def monotone_cases(draw, u: Unary):
    """A box X in a region where f is monotone, and a sub-box X_sub well inside it."""
    ra, rb = draw(st.sampled_from(u.regions))
    t = sorted(draw(st.lists(st.floats(0, 1), min_size=4, max_size=4)))
    pts = [_lerp(ra, rb, ti) for ti in t]
    a, s0, s1, b = pts
    if not (a < s0 <= s1 < b):
        a, s0, s1, b = ra, _lerp(ra, rb, 0.3), _lerp(ra, rb, 0.6), rb
    return Box(a, b), (s0, s1)


def _close(u: Unary, got: float, want: float) -> bool:
    """got within 64 ulps of want, or f(got) within 64 ulps (plus the documented margin) of f(want)."""
    if _ulps(got, want) <= ULPS:
        return True
    fg, fw = u.f(mpf(got)), u.f(mpf(want))
    return fg is not None and (_ulps(float(fg), fw) <= ULPS or abs(fg - fw) <= u.slack)


@pytest.mark.parametrize("name", list(UNARY))
@settings(max_examples=15)
@given(data=st.data())
def test_unary_effective(harness, name, data):
    """Z = f(X_sub) for X_sub inside a box X where f is monotone contracts X to X_sub (within 64 ulps, or
    within 64 ulps of Z in the image): an operator returning its argument unchanged fails."""
    u = UNARY[name]
    batch = data.draw(st.lists(monotone_cases(u), min_size=4, max_size=12))
    xs, subs = [c[0] for c in batch], [c[1] for c in batch]
    zs, _ = harness.forward_unary(u.op, subs, u.n_pow, u.e)
    res, ok = harness.unary(u.op, zs, [x.iv for x in xs], u.n_pow, u.e)
    problems = []
    with mp.workdps(DPS):
        for i, (x, (s0, s1)) in enumerate(zip(xs, subs)):
            lo, hi = res[i]
            where = f"{name}: X=[{x.a!r}, {x.b!r}] X_sub=[{s0!r}, {s1!r}] Z={zs[i].tolist()} -> [{lo!r}, {hi!r}]"
            if ok[i] != 1 or not (lo <= s0 and s1 <= hi):
                problems.append(f"{where}: lost part of X_sub")
            elif not (_close(u, lo, s0) and _close(u, hi, s1)):
                problems.append(f"{where}: loose")
    assert not problems, "\n".join(problems[:6])


# -- binary operations ----------------------------------------------------------------------------
def _solutions(name: str, p, z) -> list:
    """For x = p and a value z: the y with f(p, y) = z (exact where the operation is)."""
    if name == "add":
        return [z - p]
    if name == "sub":
        return [p - z]
    if name == "mul":
        return [z / p] if p != 0 else []
    if name == "div":
        return [p / z] if z != 0 and p != 0 else []
    if name == "min":
        return [z] if p >= z else []
    if name == "max":
        return [z] if p <= z else []
    raise KeyError(name)


def _solutions_x(name: str, q, z) -> list:
    """For y = q and a value z: the x with f(x, q) = z."""
    if name in ("add", "sub"):
        return [z - q] if name == "add" else [z + q]
    if name == "mul":
        return [z / q] if q != 0 else []
    if name == "div":
        return [z * q] if q != 0 else []
    return _solutions(name, q, z)  # min, max are symmetric


BINARY_F = {
    "add": lambda p, q: p + q,
    "sub": lambda p, q: p - q,
    "mul": lambda p, q: p * q,
    "div": lambda p, q: p / q if q != 0 else None,
    "min": min,
    "max": max,
}
EXACT_BINARY = {"add", "sub", "min", "max"}  # the constructed solutions are exact


def _check_binary_one(name, x: Box, y: Box, z, zts, res_x, res_y, ok) -> list[str]:
    zl, zh = z
    where = (f"{name}: X=[{x.a!r}, {x.b!r}] Y=[{y.a!r}, {y.b!r}] Z=[{zl!r}, {zh!r}] -> "
             f"[{res_x[0]!r}, {res_x[1]!r}] x [{res_y[0]!r}, {res_y[1]!r}] ok={ok}")
    if ok not in (0, 1):
        return [f"{where}: bad return value"]
    if ok == 1 and not (_valid(*res_x, x.a, x.b) and _valid(*res_y, y.a, y.b)):
        return [f"{where}: not valid intervals within the arguments"]
    if ok == 1 and tuple(res_x) == x.iv and tuple(res_y) == y.iv:
        return []
    px = x.points() + _in([mpf(0), mpf(1), mpf(-1)], _end(x.a), _end(x.b))
    py = y.points() + _in([mpf(0), mpf(1), mpf(-1)], _end(y.a), _end(y.b))
    pairs = [(p, q, False) for p in px for q in py]
    fuzzy = name not in EXACT_BINARY
    for v in _z_values(zl, zh, zts):
        pairs += [(p, q, fuzzy) for p in px for q in _solutions(name, p, v)]
        pairs += [(p, q, fuzzy) for q in py for p in _solutions_x(name, q, v)]
    lx, ly = (_end(x.a), _end(x.b)), (_end(y.a), _end(y.b))
    f = BINARY_F[name]
    for p, q, fz in pairs:
        if not (lx[0] <= p <= lx[1] and ly[0] <= q <= ly[1]):
            continue
        v = f(p, q)
        if v is None:
            continue
        if fz or _image_in_z(f, (p, q), v, zl, zh):
            if ok == 0:
                return [f"{where}: returned 0, but f({mp.nstr(p, 20)}, {mp.nstr(q, 20)}) = {mp.nstr(v, 20)} is in Z"]
            if not (_contains(*res_x, p, fz) and _contains(*res_y, q, fz)):
                return [f"{where}: MISSES ({mp.nstr(p, 25)}, {mp.nstr(q, 25)}) where f = {mp.nstr(v, 25)} is in Z"]
    return []


def check_binary(h: Harness, name: str, xs: list[Box], ys: list[Box], specs: list) -> None:
    zs = _targets(lambda fr: h.forward_binary(name, _sub_boxes(xs, fr), _sub_boxes(ys, fr))[0], specs)
    rx, ry, ok = h.binary(name, zs, [x.iv for x in xs], [y.iv for y in ys])
    problems: list[str] = []
    with mp.workprec(EXACT_PREC):
        for i in range(len(xs)):
            zts = specs[i][1].ts if specs[i][0] == "box" else xs[i].ts
            problems += _check_binary_one(name, _with_sub(xs[i], specs[i]), _with_sub(ys[i], specs[i]), zs[i], zts,
                                          rx[i], ry[i], int(ok[i]))
            if len(problems) >= 6:
                break
    assert not problems, "\n".join(problems)


BINARY_ARGS = st.one_of(boxes(ORDINARY), boxes(WITH_INF), boxes(st.one_of(NEAR_EDGES, st.floats(-3, 3))))


@pytest.mark.parametrize("name", list(BINARY_F))
@settings(max_examples=15)
@given(batch=st.lists(st.tuples(BINARY_ARGS, BINARY_ARGS, targets()), min_size=2, max_size=12))
def test_binary_sound(harness, name, batch):
    """+, -, *, /, min, max: every solution through a sampled point of either argument, and every sampled
    pair whose image is in Z, is kept."""
    xs, ys, specs = [c[0] for c in batch], [c[1] for c in batch], [c[2] for c in batch]
    check_binary(harness, name, xs, ys, specs)


KNOWN = [
    # op, Z, X, Y, expected X, expected Y (exact)
    ("add", (3, 3), (0, 10), (0, 10), (0, 3), (0, 3)),
    ("add", (15, 20), (0, 10), (0, 10), (5, 10), (5, 10)),
    ("add", (-INF, 0), (-1, 10), (2, 10), None, None),
    ("add", (-INF, 4), (-INF, INF), (2, 10), (-INF, 2), (2, 10)),
    ("sub", (8, 10), (0, 10), (0, 10), (8, 10), (0, 2)),
    ("sub", (0, INF), (0, 1), (0.5, 10), (0.5, 1), (0.5, 1)),
    ("mul", (2, 2), (1, 4), (-10, 10), (1, 4), (0.5, 2)),
    ("mul", (1, 1), (-1, 1), (2, 4), (0.25, 0.5), (2, 4)),
    ("mul", (4, 4), (-3, 10), (-1, 2), (2, 10), (0.4, 2)),  # 0 in y: two half lines, one meets x
    ("mul", (1, 2), (-1, 1), (0, 0), None, None),
    ("mul", (0, 0), (1, 2), (-5, 5), (1, 2), (0, 0)),
    ("mul", (-INF, -1), (0, INF), (0, 1), None, None),  # x y <= -1 with x, y >= 0
    ("div", (1, 1), (1, 2), (-10, 10), (1, 2), (1, 2)),
    ("div", (1, 2), (-1, 1), (0, 0), None, None),
    ("div", (2, 4), (-1, 8), (-1, 1), (-1, 4), (-0.5, 1)),
    ("min", (1, 2), (0, 10), (5, 6), (1, 2), (5, 6)),
    ("min", (1, 2), (3, 10), (5, 6), None, None),
    ("min", (1, 7), (0, 10), (-5, 6), (1, 10), (1, 6)),
    ("max", (5, 6), (0, 10), (1, 2), (5, 6), (1, 2)),
    ("max", (5, 6), (0, 3), (1, 2), None, None),
    ("max", (-INF, 3), (-INF, INF), (-INF, INF), (-INF, 3), (-INF, 3)),
]


@pytest.mark.parametrize("op, z, x, y, want_x, want_y", KNOWN)
def test_binary_known_answers(harness, op, z, x, y, want_x, want_y):
    """Simple contractions with a known answer, within 2 ulps (None: proved empty, the operator returns 0)."""
    rx, ry, ok = harness.binary(op, [z], [x], [y])
    if want_x is None:
        assert ok[0] == 0, (rx, ry)
        return
    assert ok[0] == 1
    for got, want in ((rx[0], want_x), (ry[0], want_y)):
        for g, w in zip(got, map(float, want)):
            assert g == w or (math.isfinite(w) and _ulps(g, w) <= 2), (rx[0], ry[0])


# -- atan2 ------------------------------------------------------------------------------------------
def _atan2(q, p):
    """atan2(y = q, x = p) in (-pi, pi]; None at the origin."""
    return None if p == 0 and q == 0 else mp.atan2(q, p)


def _ray_points(x: Box, y: Box, z) -> list:
    """Points of the box on the ray of angle z from the origin: where it enters, leaves, and between."""
    c, s = (mpf(-1), mpf(0)) if z == mp.pi else (mp.cos(z), mp.sin(z))  # the cut: exactly on the axis
    lo, hi = mpf(0), BIG * 4
    for d, (a, b) in ((c, (_end(x.a), _end(x.b))), (s, (_end(y.a), _end(y.b)))):
        if d == 0:
            if not a <= 0 <= b:
                return []
            continue
        t0, t1 = sorted([a / d, b / d])
        lo, hi = max(lo, t0), min(hi, t1)
    if lo > hi:
        return []
    ts = [lo, hi, (lo + hi) / 2] if hi < BIG else [lo, lo * 2 + 1, BIG]
    return [(t * c, t * s) for t in ts if t > 0]


def _atan2_specials(x: Box, y: Box) -> list:
    """Points around the branch cut and the origin: (x, +-tiny), (x, 0), (+-tiny, y), (0, y)."""
    px, py = x.points(), y.points()
    out = [(p, q) for p in px for q in (mpf(0), TINY, -TINY)] + [(p, q) for q in py for p in (mpf(0), TINY, -TINY)]
    return out


def _check_atan2_one(x: Box, y: Box, z, zts, res_x, res_y, ok) -> list[str]:
    zl, zh = z
    where = (f"atan2: X=[{x.a!r}, {x.b!r}] Y=[{y.a!r}, {y.b!r}] Z=[{zl!r}, {zh!r}] -> "
             f"X [{res_x[0]!r}, {res_x[1]!r}] Y [{res_y[0]!r}, {res_y[1]!r}] ok={ok}")
    if ok not in (0, 1):
        return [f"{where}: bad return value"]
    if ok == 1 and not (_valid(*res_x, x.a, x.b) and _valid(*res_y, y.a, y.b)):
        return [f"{where}: not valid intervals within the arguments"]
    if ok == 1 and tuple(res_x) == x.iv and tuple(res_y) == y.iv:
        return []
    lx, ly = (_end(x.a), _end(x.b)), (_end(y.a), _end(y.b))
    pairs = [(p, q, False) for p in x.points() for q in y.points()] + \
            [(p, q, False) for p, q in _atan2_specials(x, y)]
    for v in _z_values(zl, zh, zts) + [+mp.pi]:
        if -mp.pi < v <= mp.pi and _in_z(v, zl, zh):
            pairs += [(p, q, True) for p, q in _ray_points(x, y, v)]
    for p, q, fz in pairs:
        if not (lx[0] <= p <= lx[1] and ly[0] <= q <= ly[1]):
            continue
        v = _atan2(q, p)
        if v is None:
            continue
        if fz or _image_in_z(_atan2, (q, p), v, zl, zh):
            if ok == 0:
                return [f"{where}: returned 0, but atan2 at ({mp.nstr(p, 20)}, {mp.nstr(q, 20)}) is {mp.nstr(v, 20)}"]
            if not (_contains(*res_x, p, fz) and _contains(*res_y, q, fz)):
                return [f"{where}: MISSES (x, y) = ({mp.nstr(p, 25)}, {mp.nstr(q, 25)}), atan2 {mp.nstr(v, 25)}"]
    return []


ATAN2_ELEMENTS = st.one_of(ORDINARY, NEAR_EDGES, st.sampled_from([0.0, -0.0, 5e-324, -5e-324, INF, -INF]),
                           st.floats(-3, 3))
ATAN2_ARGS = st.one_of(boxes(ATAN2_ELEMENTS), boxes(WITH_INF), boxes(st.floats(-3, 3)))


@st.composite
def atan2_targets(draw):
    """Drawn targets in and around [-pi, pi], around pi (the cut) and +-pi/2, images and half lines."""
    near = st.builds(lambda c, n: _step(c, n), st.sampled_from([PI_LO, PI_HI, -PI_LO, -PI_HI, 0.0, math.pi / 2,
                                                                 -math.pi / 2, math.pi / 4, 3 * math.pi / 4]),
                     st.integers(-3, 3))
    return draw(st.one_of(targets(st.one_of(st.floats(-4, 4), near)), st.just(("box", Box(PI_LO, PI_HI)))))


def check_atan2(h: Harness, xs, ys, specs) -> None:
    zs = _targets(lambda fr: h.forward_binary("atan2", _sub_boxes(xs, fr), _sub_boxes(ys, fr))[0], specs)
    rx, ry, ok = h.binary("atan2", zs, [x.iv for x in xs], [y.iv for y in ys])
    problems: list[str] = []
    with mp.workdps(DPS):
        for i in range(len(xs)):
            zts = specs[i][1].ts if specs[i][0] == "box" else xs[i].ts
            problems += _check_atan2_one(_with_sub(xs[i], specs[i]), _with_sub(ys[i], specs[i]), zs[i], zts,
                                         rx[i], ry[i], int(ok[i]))
            if len(problems) >= 6:
                break
    assert not problems, "\n".join(problems)


@settings(max_examples=80)
@given(batch=st.lists(st.tuples(ATAN2_ARGS, ATAN2_ARGS, atan2_targets()), min_size=2, max_size=12))
def test_atan2_backward_sound(harness, batch):
    """z = atan2(y, x) backwards: every point of the box on a ray of angle in Z (entering, leaving, inside),
    every sampled pair with its angle in Z, points at the cut (y = 0, x < 0: angle pi) are kept."""
    xs, ys, specs = [c[0] for c in batch], [c[1] for c in batch], [c[2] for c in batch]
    check_atan2(harness, xs, ys, specs)


ATAN2_KNOWN = [
    # Z, X, Y, expected X, expected Y (exact reals; the result must be within 64 ulps or 2^-1000)
    ((math.pi / 4, math.pi / 4), (1, 2), (-10, 10), (1, 2), (1, 2)),
    ((math.pi / 4, math.pi / 4), (-10, 10), (1, 2), (1, 2), (1, 2)),
    ((-3 * math.pi / 4, -3 * math.pi / 4), (-10, 10), (-2, -1), (-2, -1), (-2, -1)),
    ((0.0, 0.0), (-1, 1), (-1, 1), (0, 1), (0, 0)),
    ((PI_LO, PI_HI), (-2, -1), (-1, 1), (-2, -1), (0, 0)),
    ((math.pi / 2, math.pi / 2), (-5, 5), (1, 3), (0, 0), (1, 3)),
    ((-math.pi / 2, -math.pi / 2), (-5, 5), (-3, 3), (0, 0), (-3, 0)),
    ((0.5, 1.0), (1, 1), (-10, 10), (1, 1), (lambda: mp.tan(0.5), lambda: mp.tan(1.0))),
    ((2.0, 2.5), (-1, -1), (-10, 10), (-1, -1), (lambda: -mp.tan(2.5), lambda: -mp.tan(2.0))),
]


@pytest.mark.parametrize("z, x, y, want_x, want_y", ATAN2_KNOWN)
def test_atan2_backward_known_answers(harness, z, x, y, want_x, want_y):
    """Contractions of atan2 with a known answer: the diagonals, the axes, the cut (angle pi: y = 0, x < 0)
    and strips on x = +-1. The result holds the exact answer and is within 2^-46 times the box's scale of
    it (Z's bounds are doubles, a few ulps from the exact angles)."""
    rx, ry, ok = harness.binary("atan2", [z], [x], [y])
    assert ok[0] == 1
    scale = max(abs(v) for v in (*x, *y)) * 2.0**-46
    with mp.workdps(DPS):
        for got, want in ((rx[0], want_x), (ry[0], want_y)):
            w = [v() if callable(v) else mpf(v) for v in want]
            assert mpf(got[0]) <= w[0] + scale and w[1] - scale <= mpf(got[1]), (z, x, y, rx[0], ry[0])
            assert abs(got[0] - w[0]) <= scale and abs(got[1] - w[1]) <= scale, (z, x, y, rx[0], ry[0])


ATAN2_DOMAIN = [
    # Z, X, Y, expected ok, expected X, Y (when ok)
    ((-INF, INF), (0.0, 0.0), (0.0, 0.0), 0, None, None),  # the origin alone is outside the domain
    ((4.0, 5.0), (1.0, 2.0), (1.0, 2.0), 0, None, None),  # beyond pi: no angle
    ((4.0, 5.0), (-1.0, 2.0), (-1.0, 3.0), 0, None, None),  # beyond pi, the origin in the box: no angle either
    ((-2.0, -1.0), (0.0, 1.0), (0.0, 1.0), 0, None, None),  # only the origin has x, y >= 0, y = x tan z < 0
    ((3.0, 3.2), (-1.0, 1.0), (0.0, 0.0), 1, (-1.0, 0.0), (0.0, 0.0)),  # the cut (angle pi): x <= 0 only
]


@pytest.mark.parametrize("z, x, y, want_ok, want_x, want_y", ATAN2_DOMAIN)
def test_atan2_backward_domain(harness, z, x, y, want_ok, want_x, want_y):
    """The origin is outside the domain (a box reduced to it is dropped); a Z that misses [-pi, pi]
    leaves nothing else."""
    rx, ry, ok = harness.binary("atan2", [z], [x], [y])
    assert ok[0] == want_ok, (rx[0], ry[0])
    if want_ok:
        assert tuple(rx[0]) == want_x and tuple(ry[0]) == want_y


# -- forward atan2 ------------------------------------------------------------------------------------
def _atan2_box_points(x: Box, y: Box) -> list:
    """Corners, edge and interior points, points at the cut and near the origin, and for infinite ends
    points far along each axis direction."""
    px, py = x.points(), y.points()
    pts = [(p, q) for p in px for q in py] + _atan2_specials(x, y)
    lx, ly = (_end(x.a), _end(x.b)), (_end(y.a), _end(y.b))
    for p in px:
        for q in py:
            if abs(p) == BIG and abs(q) == BIG:  # an infinite corner: every direction of its quadrant
                pts += [(p, q * mpf(2) ** -k) for k in (10, 50, 200)] + [(p * mpf(2) ** -k, q) for k in (10, 50, 200)]
    return [(p, q) for p, q in pts if lx[0] <= p <= lx[1] and ly[0] <= q <= ly[1]]


def _check_atan2_forward_one(x: Box, y: Box, lo: float, hi: float, dom: int, tight: bool) -> list[str]:
    where = f"atan2(y=[{y.a!r}, {y.b!r}], x=[{x.a!r}, {x.b!r}]) = [{lo!r}, {hi!r}] dom {dom}"
    origin = x.a <= 0 <= x.b and y.a <= 0 <= y.b
    point = x.a == x.b == 0 and y.a == y.b == 0
    want_dom = UNDEFINED if point else MAYBE_UNDEFINED if origin else 0
    if dom != want_dom:
        return [f"{where}: domain flag {dom}, expected {want_dom}"]
    if not (lo <= hi and -PI_HI <= lo and hi <= PI_HI):
        return [f"{where}: not an interval within [-pi, pi]"]
    values = []
    for p, q in _atan2_box_points(x, y):
        v = _atan2(q, p)
        if v is not None:
            values.append(v)
            if not mpf(lo) <= v <= mpf(hi):
                return [f"{where}: MISSES atan2({mp.nstr(q, 20)}, {mp.nstr(p, 20)}) = {mp.nstr(v, 25)}"]
    crosses = x.a < 0 and y.a < 0 <= y.b
    finite = all(math.isfinite(c) for c in (x.a, x.b, y.a, y.b))
    if tight and finite and not origin and not crosses:
        corners = [_atan2(_end(q), _end(p)) for p in (x.a, x.b) for q in (y.a, y.b)]
        emin, emax = min(corners), max(corners)
        if _ulps(lo, emin) > ULPS and emin - mpf(lo) > LIBM_SLACK:
            return [f"{where}: loose: exact min {mp.nstr(emin, 20)}"]
        if _ulps(hi, emax) > ULPS and mpf(hi) - emax > LIBM_SLACK:
            return [f"{where}: loose: exact max {mp.nstr(emax, 20)}"]
    if crosses and (lo, hi) != (-PI_HI, PI_HI):
        return [f"{where}: a box across the cut gives [-pi, pi]"]
    return []


def check_atan2_forward(h: Harness, xs: list[Box], ys: list[Box], tight: bool = True) -> None:
    z, dom = h.forward_binary("atan2", [x.iv for x in xs], [y.iv for y in ys])
    problems: list[str] = []
    with mp.workdps(DPS):
        for i in range(len(xs)):
            problems += _check_atan2_forward_one(xs[i], ys[i], z[i, 0], z[i, 1], int(dom[i]), tight)
            if len(problems) >= 6:
                break
    assert not problems, "\n".join(problems)


@settings(max_examples=80)
@given(batch=st.lists(st.tuples(ATAN2_ARGS, ATAN2_ARGS), min_size=4, max_size=24))
def test_atan2_forward_encloses(harness, batch):
    """iv_atan2 encloses atan2 at corners, edges, interior points, at and beside the cut (y = 0 and
    y = +-tiny with x < 0) and the origin, with infinite bounds; flags (0, 0) exactly when the box holds
    it; gives [-pi, pi] across the cut; within 64 ulps on finite boxes off the cut and the origin."""
    check_atan2_forward(harness, [c[0] for c in batch], [c[1] for c in batch])


CUT_X = st.one_of(boxes(st.floats(-10, -1e-300)), boxes(st.floats(-10, 1)), st.just(Box(-1.0, -1.0)))
CUT_Y = st.one_of(st.just(Box(0.0, 0.0, (0.5,))), st.just(Box(-0.0, 0.0)), st.just(Box(-5e-324, 0.0)),
                  st.just(Box(0.0, 5e-324)), st.just(Box(-1e-300, 1e-300)), boxes(NEAR_EDGES),
                  st.builds(lambda b: Box(0.0, b), st.floats(0, 3)), st.builds(lambda a: Box(a, 0.0), st.floats(-3, 0)))


@settings(max_examples=100)
@given(batch=st.lists(st.tuples(CUT_X, CUT_Y), min_size=4, max_size=24))
def test_atan2_forward_branch_cut(harness, batch):
    """Around the cut: y = 0 exactly (also -0.0) with x < 0 is pi; y >= 0 stays in [0, pi] (off the
    origin); a box with y < 0 and y >= 0 at x < 0 gives [-pi, pi]."""
    xs, ys = [c[0] for c in batch], [c[1] for c in batch]
    check_atan2_forward(harness, xs, ys)
    z, _ = harness.forward_binary("atan2", [x.iv for x in xs], [y.iv for y in ys])
    for i, (x, y) in enumerate(zip(xs, ys)):
        if y.a == 0 and y.b == 0 and x.b < 0:
            assert z[i, 0] <= math.pi <= z[i, 1] and z[i, 0] > 3.1, (x, y, z[i])


ATAN2_CASES = [
    # y, x, expected enclosure bounds (lo <= value <= hi, tight), domain flag
    ((0.0, 0.0), (0.0, 0.0), None, UNDEFINED),
    ((0.0, 1.0), (0.0, 1.0), (0.0, math.pi / 2), MAYBE_UNDEFINED),
    ((-1.0, 1.0), (0.0, 0.0), (-math.pi / 2, math.pi / 2), MAYBE_UNDEFINED),
    ((0.0, 0.0), (-1.0, 1.0), (0.0, math.pi), MAYBE_UNDEFINED),
    ((-1.0, 0.0), (-1.0, 0.0), (-math.pi, math.pi), MAYBE_UNDEFINED),
    ((0.0, 0.0), (-2.0, -1.0), (math.pi, math.pi), 0),
    ((-0.0, -0.0), (-2.0, -1.0), (math.pi, math.pi), 0),
    ((1.0, INF), (1.0, INF), (0.0, math.pi / 2), 0),
    ((-INF, -1.0), (-INF, -1.0), (-math.pi, -math.pi / 2), 0),
    ((1.0, 1.0), (-INF, INF), (0.0, math.pi), 0),
    ((-INF, INF), (1.0, 1.0), (-math.pi / 2, math.pi / 2), 0),
    ((-1.0, 1.0), (-2.0, -1.0), (-math.pi, math.pi), 0),
]


@pytest.mark.parametrize("y, x, want, dom", ATAN2_CASES)
def test_atan2_forward_documented_cases(harness, y, x, want, dom):
    """The cases of the header: the origin (undefined), boxes touching it, the cut, infinite corners."""
    z, d = harness.forward_binary("atan2", [x], [y])
    assert int(d[0]) == dom
    if want is None:
        return
    lo, hi = z[0]
    with mp.workdps(DPS):
        wlo = mp.pi if want[0] == math.pi else -mp.pi if want[0] == -math.pi else mpf(want[0])
        whi = mp.pi if want[1] == math.pi else -mp.pi if want[1] == -math.pi else mpf(want[1])
        wlo = mp.pi / 2 if want[0] == math.pi / 2 else -mp.pi / 2 if want[0] == -math.pi / 2 else wlo
        whi = mp.pi / 2 if want[1] == math.pi / 2 else -mp.pi / 2 if want[1] == -math.pi / 2 else whi
        assert mpf(lo) <= wlo and whi <= mpf(hi)
        assert (_ulps(lo, wlo) <= ULPS or wlo - mpf(lo) <= LIBM_SLACK) and \
            (_ulps(hi, whi) <= ULPS or mpf(hi) - whi <= LIBM_SLACK), (lo, hi)


def test_pt_atan2(harness):
    """pt_atan2: atan2 within one ulp, pi (not -pi) for y = -0.0 and x < 0, NaN at the origin."""
    rng = np.random.default_rng(7)
    ys = np.concatenate([rng.uniform(-3, 3, 200), [0.0, -0.0, -0.0, 1.0, -1.0, 0.0]])
    xs = np.concatenate([rng.uniform(-3, 3, 200), [-1.0, -1.0, 2.0, 0.0, 0.0, 0.0]])
    out = harness.pt_atan2(ys, xs)
    with mp.workdps(DPS):
        for y, x, v in zip(ys[:-1], xs[:-1], out[:-1]):
            assert _ulps(v, mp.atan2(mpf(y), mpf(x))) <= 1, (y, x, v)
    assert out[-5] == math.pi and out[-6] == math.pi and math.isnan(out[-1])


# -- sincos, meet, NaN ------------------------------------------------------------------------------
def _check_sincos_one(x: Box, s, c, lo, hi, ok) -> list[str]:
    where = f"sincos: X=[{x.a!r}, {x.b!r}] S={s} C={c} -> [{lo!r}, {hi!r}] ok={ok}"
    if ok not in (0, 1) or (ok == 1 and not _valid(lo, hi, x.a, x.b)):
        return [f"{where}: invalid"]
    if ok == 1 and (lo, hi) == x.iv:
        return []
    pa, pb = _end(x.a), _end(x.b)
    # (point, which of sin in S / cos in C holds by construction: the point is a computed preimage)
    pts = [(p, "") for p in x.points() + _specials(pa, pb) + _multiples_half_pi(pa, pb)]
    for v in _z_values(*s, x.ts):
        pts += [(p, "s") for p in _pre_sin(v, pa, pb)]
    for v in _z_values(*c, x.ts):
        pts += [(p, "c") for p in _pre_cos(v, pa, pb)]
    for p, by in pts:
        with mp.workdps(_digits(p)):
            sv, cv = mp.sin(p), mp.cos(p)
        if (by == "s" or _image_in_z(mp.sin, (p,), sv, *s)) and (by == "c" or _image_in_z(mp.cos, (p,), cv, *c)):
            if ok == 0 or not _contains(lo, hi, p, bool(by)):
                return [f"{where}: MISSES {mp.nstr(p, 25)} (sin {mp.nstr(sv, 20)}, cos {mp.nstr(cv, 20)})"]
    return []


@settings(max_examples=40)
@given(batch=st.lists(st.tuples(st.one_of(trig_boxes(), boxes(ORDINARY)), FRACTIONS,
                                st.sampled_from(["image", "point", "sin", "cos"])), min_size=2, max_size=12))
def test_sincos_sound(harness, batch):
    """s = sin x and c = cos x together: every point with sin in S and cos in C is kept, for targets that
    are the images of a sub-box or a point, or that constrain mostly one of the two."""
    xs = [b[0] for b in batch]
    subs = []
    for x, (t0, t1), kind in batch:
        t0, t1 = (t0, t0) if kind == "point" else sorted((t0, t1))
        subs.append((_lerp(x.a, x.b, t0), _lerp(x.a, x.b, t1)))
    s, _ = harness.forward_unary("sin", subs)
    c, _ = harness.forward_unary("cos", subs)
    for i, (_, _, kind) in enumerate(batch):
        if kind == "sin":
            c[i] = (-INF, INF)
        elif kind == "cos":
            s[i] = (-1.0, 1.0)
    res, ok = harness.sincos(s, c, [x.iv for x in xs])
    problems = []
    with mp.workdps(DPS):
        for i, x in enumerate(xs):
            problems += _check_sincos_one(Box(x.a, x.b, x.ts, subs[i]), tuple(s[i]), tuple(c[i]), res[i, 0],
                                          res[i, 1], int(ok[i]))
    assert not problems, "\n".join(problems[:6])


def test_sincos_effective(harness):
    """sin alone keeps both branches of a value (x and pi - x); with cos the wrong one is dropped."""
    x = [(0.0, 3.0), (0.0, 6.0), (-3.0, 3.0)]
    sub = [(0.5, 0.6), (4.0, 4.1), (-2.0, -1.9)]
    s, _ = harness.forward_unary("sin", sub)
    c, _ = harness.forward_unary("cos", sub)
    res, ok = harness.sincos(s, c, x)
    alone, ok_alone = harness.unary("sin", s, x)
    assert list(ok) == [1, 1, 1] and list(ok_alone) == [1, 1, 1]
    for i, (a, b) in enumerate(sub):
        assert res[i, 0] <= a and b <= res[i, 1]
        assert b - a <= res[i, 1] - res[i, 0] <= (b - a) + 1e-9, (res[i], sub[i])
        assert alone[i, 1] - alone[i, 0] > 0.5  # the other branch is kept by sin alone


def test_cold_sincos_remembers_exactly(harness):
    """The out-of-line sin and cos of prims.c (the derivative forms' programs) keep a table of recent
    arguments: with arguments that repeat, collide in the table and replace each other (a pool of 600
    intervals drawn 20,000 times, with points, huge, infinite, reversed and NaN ones among them, and
    200 with the same lower end), they
    give the inline primitives' enclosures bit for bit."""
    rng = np.random.default_rng(2026)
    a = rng.uniform(-10, 10, 600)
    w = 10.0 ** rng.uniform(-17, 1, 600)
    pool = np.stack([a, a + w], axis=1)
    pool[:40, 1] = pool[:40, 0]                                   # points
    pool[40:50] = [(-INF, 0.0), (0.0, INF), (-INF, INF), (NAN, 1.0), (1.0, NAN), (NAN, NAN), (1e300, 1e301),
                   (-3e15, 3e15), (2.0, 1.0), (-0.0, 0.0)]
    pool[50:60, 1] = np.nextafter(pool[50:60, 0], INF)            # one ulp apart
    pool[60:260] = np.stack([np.full(200, 0.5), 0.5 + np.arange(1, 201) * 1e-3], axis=1)  # one lower end
    x = pool[rng.integers(0, len(pool), 20_000)]
    s, c = harness.cold_sincos(x)
    want_s, _ = harness.forward_unary("sin", x)
    want_c, _ = harness.forward_unary("cos", x)
    assert s.tobytes() == want_s.tobytes() and c.tobytes() == want_c.tobytes()


def test_meet(harness):
    """x := x meet y: the intersection, 0 when it is empty, and no change when a bound is NaN."""
    xs = [(0.0, 2.0), (0.0, 2.0), (-INF, INF), (0.0, 1.0), (0.0, 1.0), (NAN, 1.0)]
    ys = [(1.0, 3.0), (3.0, 4.0), (-1.0, INF), (1.0, 1.0), (NAN, NAN), (0.0, 1.0)]
    res, ok = harness.meet(xs, ys)
    assert list(ok) == [1, 0, 1, 1, 1, 1]
    assert [tuple(r) for r in res[[0, 2, 3, 4]]] == [(1.0, 2.0), (-1.0, INF), (1.0, 1.0), (0.0, 1.0)]


def test_nan_means_no_information(harness):
    """A NaN bound in z or in an argument: the operator returns 1 and changes nothing."""
    x = (-2.0, 3.0)
    for name, u in UNARY.items():
        for z, arg in (((NAN, 1.0), x), ((0.5, NAN), x), ((0.5, 1.0), (NAN, 3.0))):
            res, ok = harness.unary(u.op, [z], [arg], u.n_pow, u.e)
            assert ok[0] == 1, (name, z, arg)
            assert np.array_equal(res[0], np.array(arg), equal_nan=True), (name, z, arg, res[0])
    for name in BINARY_CODES:
        for z, a, b in (((NAN, 1.0), x, x), ((0.5, 1.0), (NAN, NAN), x), ((0.5, 1.0), x, (1.0, NAN))):
            rx, ry, ok = harness.binary(name, [z], [a], [b])
            assert ok[0] == 1 and np.array_equal(rx[0], np.array(a), equal_nan=True) \
                and np.array_equal(ry[0], np.array(b), equal_nan=True), (name, z, a, b)
    res, ok = harness.sincos([(NAN, 1.0)], [(0.0, 1.0)], [x])
    assert ok[0] == 1 and tuple(res[0]) == x


# A case of each path of each operator: (operator, Z, arguments); unary ones on X, binary ones on X, Y
# (atan2: Z = atan2(Y, X)), sincos on S, C, X.
NAN_CASES = [
    ("neg", (1.0, 2.0), [(-5.0, 5.0)]),
    ("inv", (0.5, 1.0), [(-3.0, 3.0)]), ("inv", (2.0, 4.0), [(0.1, 1.0)]), ("inv", (-4.0, -2.0), [(-1.0, 3.0)]),
    ("sqr", (2.0, 3.0), [(-10.0, 2.5)]), ("sqr", (4.0, 9.0), [(-1.0, 1.0)]),
    ("pow3", (2.0, 3.0), [(-10.0, 10.0)]), ("pow3", (-3.0, -2.0), [(-10.0, 10.0)]),
    ("pow4", (2.0, 3.0), [(-10.0, 1.5)]), ("pow5", (-INF, 3.0), [(-10.0, 10.0)]),
    ("pow_1_3", (2.0, 3.0), [(-1.0, 100.0)]), ("pow_m2_3", (0.5, 2.0), [(-1.0, 100.0)]),
    ("pow_pi", (2.0, INF), [(0.0, 100.0)]),
    ("sqrt", (0.1, 0.2), [(-1.0, 1.0)]), ("sqrt", (2.0, 3.0), [(-1.0, 1.0)]),
    ("exp", (2.0, 3.0), [(-10.0, 10.0)]), ("exp", (0.0, 1.0), [(-INF, INF)]),
    ("log", (1.0, 2.0), [(-1.0, 100.0)]), ("log", (-INF, 0.0), [(-1.0, 0.0)]),
    ("sin", (0.5, 0.6), [(-1.0, 5.0)]), ("sin", (0.5, 0.6), [(2.0, 2.2)]),
    ("cos", (0.5, 0.6), [(-1.0, 5.0)]), ("cos", (-0.6, -0.5), [(0.0, 1.0)]),
    ("tan", (0.5, 1.0), [(-1.0, 2.0)]), ("tan", (0.5, 1.0), [(4.0, 4.5)]),
    ("asin", (0.1, 0.2), [(-2.0, 2.0)]), ("asin", (-2.0, 0.2), [(-2.0, 2.0)]),
    ("acos", (0.1, 0.2), [(-2.0, 2.0)]), ("acos", (1.0, 4.0), [(-2.0, 2.0)]),
    ("atan", (0.5, 1.0), [(-10.0, 10.0)]), ("atan", (-2.0, 1.0), [(-10.0, 10.0)]),
    ("abs", (1.0, 2.0), [(-10.0, 1.5)]),
    ("add", (0.7, 0.7), [(0.0, 1.0), (0.1, 0.3)]), ("add", (-INF, 0.0), [(-1.0, 10.0), (2.0, 10.0)]),
    ("sub", (0.7, 0.8), [(0.0, 1.0), (0.1, 0.3)]),
    ("mul", (1.0, 2.0), [(-10.0, 0.1), (-3.0, 3.0)]), ("mul", (2.0, 2.0), [(1.0, 4.0), (-10.0, 10.0)]),
    ("mul", (-2.0, -1.0), [(-10.0, 0.1), (-3.0, 3.0)]),
    ("div", (2.0, 4.0), [(-1.0, 8.0), (-1.0, 1.0)]), ("div", (1.0, 3.0), [(1.0, 2.0), (0.1, 10.0)]),
    ("min", (1.0, 2.0), [(0.0, 10.0), (5.0, 6.0)]), ("max", (5.0, 6.0), [(0.0, 10.0), (1.0, 2.0)]),
    ("atan2", (0.5, 1.0), [(1.0, 1.0), (-10.0, 10.0)]), ("atan2", (2.0, 2.5), [(-1.0, -1.0), (-10.0, 10.0)]),
    ("atan2", (3.0, 3.2), [(-1.0, 1.0), (0.0, 0.0)]), ("atan2", (-2.0, -1.0), [(-3.0, 3.0), (-3.0, 3.0)]),
    ("atan2", (-0.5, 0.5), [(-3.0, 3.0), (-3.0, 3.0)]),
    ("sincos", (0.5, 0.6), [(0.7, 0.9), (-1.0, 5.0)]), ("sincos", (0.5, 0.6), [(-0.9, -0.7), (-1.0, 5.0)]),
]


def _run_case(h: Harness, name: str, z, args) -> tuple[list[np.ndarray], int]:
    """The arguments after the operator (sincos: X), and what it returned."""
    if name == "sincos":
        res, ok = h.sincos([z], [args[0]], [args[1]])
        return [res[0]], int(ok[0])
    if name in UNARY:
        u = UNARY[name]
        res, ok = h.unary(u.op, [z], [args[0]], u.n_pow, u.e)
        return [res[0]], int(ok[0])
    rx, ry, ok = h.binary(name, [z], [args[0]], [args[1]])
    return [rx[0], ry[0]], int(ok[0])


def test_a_nan_inside_an_operator_is_no_information(poisoned):
    """A NaN produced inside an operator (the harness makes one forward call of the operator return NaN in
    its lower bound, its upper bound or both, for every call the operator makes, on a case of each of its
    paths): the operator returns 1 and leaves every argument as it was, bit for bit, or, where the
    poisoned value goes unused, gives its result without the NaN. Never 0 (which would prove the box
    empty: a false infeasible on the outer side, a false feasible on the inner), never a narrowing."""
    lib = poisoned.lib
    problems, hits = [], {}
    for name, z, case in NAN_CASES:
        lib.bh_poison(-1, 0)
        clean, ok_clean = _run_case(poisoned, name, z, case)
        calls = lib.bh_poison_calls()
        args = case[1:] if name == "sincos" else case  # (what the operator narrows)
        changed = ok_clean == 0 or any(not np.array_equal(r, np.array(a)) for r, a in zip(clean, args))
        hits.setdefault(name, 0)
        for at in range(calls):
            for how in (1, 2, 3):
                lib.bh_poison(at, how)
                res, ok = _run_case(poisoned, name, z, case)
                same = ok == 1 and all(r.tobytes() == np.array(a, dtype=np.float64).tobytes()
                                       for r, a in zip(res, args))
                as_clean = ok == ok_clean and all(r.tobytes() == c.tobytes() for r, c in zip(res, clean))
                if not (same or as_clean):
                    problems.append(f"{name} Z={z} args={args}, call {at} of {calls} NaN ({how}): returned {ok}, "
                                    f"{[tuple(r) for r in res]} (without the NaN: {ok_clean}, "
                                    f"{[tuple(c) for c in clean]})")
                hits[name] += same and changed
    lib.bh_poison(-1, 0)
    names = ", ".join(sorted({p.split()[0] for p in problems}))
    assert not problems, "\n".join(problems[:12]) + f"\n({len(problems)} in all, in {names})"
    # every operator that calls forward operations was seen turning a NaN into no information
    assert [n for n in hits if hits[n] == 0] == ["min", "max"], hits


# -- documented special cases --------------------------------------------------------------------
SPECIAL_CASES = [
    # op, Z, X, expected X or None (proved empty)
    ("sqrt", (-2.0, -1.0), (-5.0, 5.0), None),
    ("sqrt", (2.0, 3.0), (-5.0, 5.0), (4.0, 5.0)),
    ("log", (-INF, 0.0), (-1.0, 0.0), None),
    ("exp", (-INF, 0.0), (-INF, INF), None),
    ("exp", (0.0, 1.0), (-INF, INF), (-INF, 0.0)),
    ("inv", (0.5, 1.0), (-3.0, 3.0), (1.0, 2.0)),
    ("inv", (-INF, INF), (0.0, 0.0), None),
    ("inv", (1.0, INF), (-1.0, 0.0), None),
    ("inv", (-1.0, 1.0), (-3.0, 3.0), (-3.0, 3.0)),
    ("sqr", (4.0, 9.0), (-10.0, 2.5), (-3.0, 2.5)),
    ("sqr", (4.0, 9.0), (-1.0, 1.0), None),
    ("sqr", (-INF, -1.0), (-1.0, 1.0), None),
    ("abs", (1.0, 2.0), (-10.0, 1.5), (-2.0, 1.5)),
    ("abs", (-INF, -1.0), (-10.0, 1.5), None),
    ("asin", (2.0, 3.0), (-1.0, 1.0), None),
    ("acos", (-1.0, -0.5), (-1.0, 1.0), None),
    ("atan", (2.0, 3.0), (-INF, INF), None),
    ("atan", (0.0, 2.0), (-INF, INF), (0.0, INF)),
    ("sin", (1.5, 2.0), (-INF, INF), None),
    ("sin", (-0.5, 0.5), (-INF, INF), (-INF, INF)),
    ("cos", (-3.0, -1.5), (0.0, 1.0), None),
    ("cos", (0.0, 1.0), (0.0, 10.0), (0.0, 10.0)),  # spans 2 pi: unchanged
    ("tan", (0.0, 1.0), (0.0, 4.0), (0.0, 4.0)),  # spans pi: unchanged
    ("pow_1_3", (2.0, 2.0), (-10.0, 10.0), (8.0, 8.0)),
    ("pow_m2_3", (1.0, INF), (-1.0, 0.0), None),
    ("pow3", (-8.0, 27.0), (-10.0, 10.0), (-2.0, 3.0)),
    ("pow4", (16.0, 81.0), (-10.0, 2.5), (-3.0, 2.5)),
    ("pow4", (-INF, -1.0), (-10.0, 2.5), None),
    ("pow5", (-INF, INF), (-10.0, 2.5), (-10.0, 2.5)),
]


@pytest.mark.parametrize("name, z, x, want", SPECIAL_CASES)
def test_documented_special_cases(harness, name, z, x, want):
    """Domains, half lines, infinite bounds and the periodic limits, with known answers (exact, or
    within 32 ulps or 2^-1000 where the answer is a computed preimage)."""
    u = UNARY[name]
    res, ok = harness.unary(u.op, [z], [x], u.n_pow, u.e)
    if want is None:
        assert ok[0] == 0, res[0]
        return
    assert ok[0] == 1
    for got, w in zip(res[0], want):
        assert got == w or (math.isfinite(w) and (_ulps(got, w) <= 32 or abs(got - w) <= 2.0**-1000)), (res[0], want)


# -- hand-chosen cases: inexact preimages, and the edges of every operator's cases -------------------
# Each row: operator, Z, the argument boxes (unary X; binary X, Y; atan2 X, Y with Z = atan2(Y, X);
# sincos C, X with Z = S), and what the row is about. The bounds of the preimage are chosen inexact in
# binary64 (1/3, sqrt 2, log 3, sin 0.5, ...), so that a bound rounded the wrong way, even by one ulp,
# drops the exact preimage point; rows marked "unchanged" leave the argument as it is by design.
H = math.pi / 2  # (the double below pi/2)
EXPLICIT = [
    # relational division (ivb_divrel) through mul: 0 inside the divisor, each half line alone
    ("mul", (1.0, 2.0), [(-10.0, 0.1), (-3.0, 3.0)], "x <= 1 / -3: z.lo / y.lo rounded up"),
    ("mul", (1.0, 2.0), [(-0.1, 10.0), (-3.0, 3.0)], "x >= 1 / 3: z.lo / y.hi rounded down"),
    ("mul", (-2.0, -1.0), [(-0.1, 10.0), (-3.0, 3.0)], "x >= -1 / -3: z.hi / y.lo rounded down"),
    ("mul", (-2.0, -1.0), [(-10.0, 0.1), (-3.0, 3.0)], "x <= -1 / 3: z.hi / y.hi rounded up"),
    ("mul", (1.0, 2.0), [(-3.0, 3.0), (-10.0, 0.1)], "y from x / z: x meets one half line, y = 1 / x.lo"),
    ("mul", (1.0, 1.0), [(0.0, 1.0), (3.0, 3.0)], "a divisor without 0: x = 1 / 3"),
    ("mul", (0.3, 0.7), [(-10.0, 10.0), (3.0, 7.0)], "x in [0.3 / 7, 0.7 / 3]"),
    ("mul", (1.0, 2.0), [(-10.0, 10.0), (0.0, 3.0)], "0 at the divisor's lower end: x >= 1 / 3"),
    ("mul", (1.0, 2.0), [(-10.0, 10.0), (-3.0, 0.0)], "0 at its upper end: x <= -1 / 3"),
    ("mul", (-2.0, -1.0), [(-10.0, 10.0), (0.0, 3.0)], "0 at its lower end, z < 0: x <= -1 / 3"),
    ("mul", (1.0, 2.0), [(-10.0, 10.0), (0.0, 0.0)], "a divisor [0, 0], 0 not in z: empty"),
    ("mul", (0.0, 2.0), [(-10.0, 10.0), (-3.0, 3.0)], "unchanged: 0 in z and in the divisor"),
    ("mul", (1.0, INF), [(-10.0, 0.1), (-3.0, 3.0)], "an infinite z: x <= 1 / -3"),
    ("mul", (-INF, -1.0), [(-10.0, 0.1), (-3.0, 3.0)], "z up to -inf: x <= -1 / 3"),
    ("mul", (1.0, 2.0), [(0.1, 10.0), (-INF, 3.0)], "a divisor down to -inf: x >= 1 / 3"),
    ("mul", (1.0, 2.0), [(-10.0, -0.1), (-3.0, INF)], "a divisor up to +inf: x <= -1 / 3"),
    ("mul", (-INF, -1.0), [(0.0, INF), (0.0, 1.0)], "x y <= -1 with x, y >= 0: empty"),
    # division: x = z y, y = x / z (relational)
    ("div", (3.0, 3.0), [(1.0, 1.0), (-10.0, 10.0)], "y = 1 / 3"),
    ("div", (2.0, 4.0), [(-1.0, 8.0), (-1.0, 1.0)], "x in z y, y in x / z"),
    ("div", (-3.0, 3.0), [(-2.0, -1.0), (-10.0, 0.1)], "0 in z: y <= -1 / 3"),
    ("div", (-3.0, 3.0), [(1.0, 2.0), (-0.1, 10.0)], "0 in z: y >= 1 / 3"),
    ("div", (-3.0, 3.0), [(1.0, 2.0), (-10.0, 0.1)], "0 in z: y <= -1 / 3"),
    ("div", (-3.0, 3.0), [(-2.0, -1.0), (-0.1, 10.0)], "0 in z: y >= 1 / 3"),
    ("div", (0.3, 0.7), [(1.0, 1.0), (-10.0, 10.0)], "y in [1 / 0.7, 1 / 0.3]"),
    ("div", (1.0, 2.0), [(-1.0, 1.0), (0.0, 0.0)], "a divisor [0, 0]: empty"),
    ("div", (0.0, 0.0), [(-1.0, 1.0), (0.3, 0.7)], "z = 0: x = 0, y any"),
    ("div", (1.0, INF), [(1.0, 2.0), (-1.0, 1.0)], "z up to +inf: y in (0, 2]"),
    # add, sub: inexact differences
    ("add", (0.7, 0.7), [(0.0, 1.0), (0.1, 0.3)], "x = 0.7 - y"),
    ("add", (0.1, 0.2), [(-1.0, 1.0), (1e-20, 0.3)], "x in [0.1 - 0.3, 0.2 - 1e-20]"),
    ("add", (-INF, 0.0), [(-1.0, 10.0), (0.1, 10.0)], "a half line: x <= -0.1"),
    ("add", (0.1, 0.2), [(-1.0, 1.0), (-0.3, 1e-20)], "x >= 0.1 - 1e-20: rounded down"),
    ("add", (1e308, INF), [(-INF, INF), (1e308, 1.7e308)], "at the overflow: x >= 1e308 - 1.7e308"),
    ("sub", (0.7, 0.8), [(0.0, 1.0), (0.1, 0.3)], "x = z + y, y = x - z"),
    ("sub", (-0.3, -0.1), [(0.1, 0.3), (-1.0, 1.0)], "y = x - z in [0.2, 0.6]"),
    # min, max (exact)
    ("min", (0.1, 0.3), [(0.0, 1.0), (0.2, 5.0)], "both >= 0.1, y <= 0.3 unknown"),
    ("min", (0.1, 0.3), [(0.0, 1.0), (0.5, 5.0)], "y > 0.3: x <= 0.3"),
    ("min", (1.0, 2.0), [(0.0, 10.0), (2.0, 5.0)], "y's lower end at z.hi: x is not bounded above (min(5, 2) = 2)"),
    ("max", (0.1, 0.3), [(0.0, 1.0), (-5.0, 0.05)], "y < 0.1: x >= 0.1"),
    ("max", (5.0, 6.0), [(0.0, 10.0), (1.0, 5.0)], "y's upper end at z.lo: x is not bounded below (max(1, 5) = 5)"),
    ("max", (-INF, 0.3), [(-INF, INF), (-INF, INF)], "a half line"),
    # atan2: each sector, its edges, the cut
    ("atan2", (0.5, 1.0), [(1.0, 1.0), (-10.0, 10.0)], "east and north: y in [tan 0.5, tan 1]"),
    ("atan2", (0.5, 0.7), [(0.1, 10.0), (1.0, 1.0)], "east: x in [1 / tan 0.7, 1 / tan 0.5]"),
    ("atan2", (1.0, 1.2), [(-10.0, 10.0), (1.0, 1.0)], "north: x in [cot 1.2, cot 1]"),
    ("atan2", (2.0, 2.5), [(-1.0, -1.0), (-10.0, 10.0)], "north and west: y = -tan z"),
    ("atan2", (2.5, 3.0), [(-1.0, -1.0), (-10.0, 10.0)], "west: y in [-tan 2.5, -tan 3]"),
    ("atan2", (-3.0, -2.5), [(-1.0, -1.0), (-10.0, 10.0)], "west-: y in [tan 3, tan 2.5]"),
    ("atan2", (-2.0, -1.2), [(-10.0, 10.0), (-1.0, -1.0)], "south: x = -cot z"),
    ("atan2", (-PI_HI, -3.0), [(-2.0, -1.0), (-1.0, 1.0)], "at -pi: y in x [0, tan 3]"),
    ("atan2", (PI_LO, PI_HI), [(-2.0, -1.0), (-1.0, 1.0)], "the cut: y = 0"),
    ("atan2", (math.pi / 4, 0.8), [(1.0, 1.0), (-10.0, 10.0)], "the east-north edge: y from tan(pi/4 rounded)"),
    ("atan2", (-0.8, -math.pi / 4), [(1.0, 1.0), (-10.0, 10.0)], "the south-east edge"),
    ("atan2", (3 * math.pi / 4, 2.5), [(-1.0, -1.0), (-10.0, 10.0)], "the north-west edge"),
    ("atan2", (-0.5, 0.5), [(-3.0, 3.0), (-3.0, 3.0)], "a cone through the origin: x >= 0"),
    ("atan2", (-INF, INF), [(0.0, 0.0), (0.0, 0.0)], "the origin alone: empty"),
    # unary
    ("neg", (0.1, 0.3), [(-1.0, 1.0)], "exact"),
    ("inv", (0.3, 0.7), [(0.5, 10.0)], "x in [1 / 0.7, 1 / 0.3]"),
    ("inv", (-3.0, 3.0), [(-10.0, 0.1)], "0 in z: x <= -1 / 3"),
    ("inv", (-3.0, 3.0), [(-0.1, 10.0)], "0 in z: x >= 1 / 3"),
    ("inv", (0.0, 3.0), [(-10.0, 10.0)], "0 at z's lower end: x >= 1 / 3"),
    ("inv", (-3.0, 0.0), [(-10.0, 10.0)], "0 at z's upper end: x <= -1 / 3"),
    ("inv", (3.0, INF), [(-10.0, 10.0)], "x in [0, 1 / 3]"),
    ("inv", (-INF, -3.0), [(-10.0, 10.0)], "x in [-1 / 3, 0]"),
    ("inv", (-INF, INF), [(0.0, 0.0)], "x = 0 alone: outside the domain, empty"),
    ("sqr", (2.0, 3.0), [(-10.0, 1.5)], "x in [-sqrt 3, -sqrt 2], or x >= sqrt 2 (out of X)"),
    ("sqr", (2.0, 3.0), [(0.0, 10.0)], "x in [sqrt 2, sqrt 3]"),
    ("sqr", (-1.0, 2.0), [(0.5, 10.0)], "z below 0 cut: x in [0.5, sqrt 2]"),
    ("sqr", (0.0, 0.0), [(-1.0, 1.0)], "x = 0"),
    ("sqr", (-2.0, -1.0), [(-1.0, 1.0)], "z < 0: empty"),
    ("sqr", (2.0, INF), [(-10.0, 1.0)], "x <= -sqrt 2"),
    ("pow3", (2.0, 3.0), [(0.0, 10.0)], "x in [cbrt 2, cbrt 3]"),
    ("pow3", (-3.0, -2.0), [(-10.0, 10.0)], "x in [-cbrt 3, -cbrt 2]"),
    ("pow3", (-INF, 2.0), [(-10.0, 10.0)], "x <= cbrt 2"),
    ("pow3", (-2.0, 3.0), [(-10.0, 10.0)], "x in [-cbrt 2, cbrt 3]"),
    ("pow4", (2.0, 3.0), [(-10.0, 1.0)], "x in [-3^(1/4), -2^(1/4)]"),
    ("pow4", (2.0, 3.0), [(0.0, 10.0)], "x in [2^(1/4), 3^(1/4)]"),
    ("pow4", (-INF, 2.0), [(-10.0, 10.0)], "|x| <= 2^(1/4)"),
    ("pow5", (2.0, 3.0), [(-10.0, 10.0)], "x in [2^(1/5), 3^(1/5)]"),
    ("pow6", (0.3, 0.7), [(-10.0, 0.0)], "x in [-0.7^(1/6), -0.3^(1/6)]"),
    ("pow_1_3", (0.3, 0.7), [(-1.0, 10.0)], "x in [0.3^3, 0.7^3]"),
    ("pow_1_3", (-1.0, 0.7), [(-1.0, 10.0)], "z below 0 cut: x in [0, 0.7^3]"),
    ("pow_4_3", (2.0, 3.0), [(-1.0, 10.0)], "x in [2^(3/4), 3^(3/4)]"),
    ("pow_m2_3", (2.0, 3.0), [(-1.0, 10.0)], "x in [3^(-3/2), 2^(-3/2)]"),
    ("pow_m2_3", (0.5, INF), [(-1.0, 10.0)], "x in (0, 0.5^(-3/2)]"),
    ("pow_m2_3", (-INF, 0.0), [(-1.0, 10.0)], "z <= 0 and x > 0: empty"),
    ("pow_pi", (2.0, 3.0), [(0.0, 10.0)], "x in [2^(1/pi), 3^(1/pi)]"),
    ("pow_pi", (1e300, 1e301), [(0.0, INF)], "a huge z: the exponent 1 / pi's rounding weighs log z"),
    ("pow_pi", (1e-300, 1e-299), [(0.0, 1.0)], "a tiny z"),
    ("pow_m2_3", (1e200, 1e201), [(0.0, 1.0)], "a huge z: x tiny"),
    ("pow_4_3", (1e-250, 1e-249), [(0.0, 1.0)], "a tiny z"),
    ("pow_m3_2", (2.0, 3.0), [(0.0, 10.0)], "x in [3^(-2/3), 2^(-2/3)]"),
    ("sqrt", (0.1, 0.3), [(-1.0, 1.0)], "x in [0.01, 0.09]"),
    ("sqrt", (-1.0, 0.3), [(-1.0, 1.0)], "the domain edge: x in [0, 0.09]"),
    ("sqrt", (0.0, 0.0), [(-1.0, 1.0)], "x = 0"),
    ("sqrt", (-2.0, -1.0), [(-1.0, 1.0)], "z < 0: empty"),
    ("sqrt", (0.5, INF), [(-1.0, 10.0)], "x >= 0.25"),
    ("exp", (2.0, 3.0), [(-10.0, 10.0)], "x in [log 2, log 3]"),
    ("exp", (0.0, 2.0), [(-10.0, 10.0)], "x <= log 2"),
    ("exp", (-1.0, 0.0), [(-10.0, 10.0)], "z <= 0: empty"),
    ("exp", (0.5, INF), [(-10.0, 10.0)], "x >= log 0.5"),
    ("exp", (DBL_MAX, INF), [(-INF, INF)], "at the overflow: x >= log DBL_MAX"),
    ("exp", (5e-324, 1e-300), [(-INF, INF)], "at the underflow"),
    ("log", (1.0, 2.0), [(-1.0, 100.0)], "x in [e, e^2]"),
    ("log", (-INF, 0.0), [(-1.0, 100.0)], "the domain edge: x in (0, 1]"),
    ("log", (-800.0, -700.0), [(-1.0, 1.0)], "x in [e^-800, e^-700] (subnormal)"),
    ("log", (-INF, -800.0), [(-1.0, 0.0)], "x <= 0 and x > 0: empty"),
    ("log", (709.0, INF), [(0.0, INF)], "x >= e^709"),
    ("sin", (0.5, 0.6), [(0.0, 1.5)], "x in [asin 0.5, asin 0.6]"),
    ("sin", (0.5, 0.6), [(1.5, 3.0)], "the second branch: x in [pi - asin 0.6, pi - asin 0.5]"),
    ("sin", (0.5, 0.6), [(-1.0, 5.0)], "the hull of the branches"),
    ("sin", (0.999, 1.0), [(1.0, 2.0)], "around pi/2, the branch edge"),
    ("sin", (-1.0, -0.999), [(4.0, 5.5)], "around 3 pi/2"),
    ("sin", (1.0, 1.0), [(1.5, 1.6)], "x = pi/2"),
    ("sin", (-0.1, 0.1), [(3.0, 3.3)], "around pi"),
    ("sin", (0.9996, 0.9999), [(1.0, 1.6)], "the branch that begins at pi/2, just begun in X"),
    ("cos", (-0.9999, -0.9996), [(2.0, 3.16)], "the branch that begins at pi, just begun in X"),
    ("sin", (0.5, 0.6), [(1e6, 1e6 + 3.0)], "branches around 1e6"),
    ("sin", (0.5, 0.6), [(0.0, 7.0)], "unchanged: spans 2 pi"),
    ("cos", (0.5, 0.6), [(0.0, 1.5)], "x in [acos 0.6, acos 0.5]"),
    ("cos", (0.5, 0.6), [(-1.5, 0.0)], "x in [-acos 0.5, -acos 0.6]"),
    ("cos", (0.999, 1.0), [(-0.1, 0.1)], "around 0, the branch edge"),
    ("cos", (-1.0, -0.999), [(3.0, 3.3)], "around pi"),
    ("cos", (-0.1, 0.1), [(1.5, 1.7)], "around pi/2"),
    ("cos", (0.5, 0.6), [(-3.0, 3.0)], "both branches"),
    ("tan", (0.5, 1.0), [(-1.0, 1.5)], "x in [atan 0.5, atan 1]"),
    ("tan", (0.5, 1.0), [(2.0, 4.5)], "x in pi + [atan 0.5, atan 1]"),
    ("tan", (100.0, INF), [(1.0, 2.0)], "up to the pole pi/2: x >= atan 100"),
    ("tan", (-INF, -100.0), [(1.4, 2.0)], "past the pole: x <= pi - atan 100"),
    ("tan", (-0.1, 0.1), [(3.0, 3.3)], "around pi"),
    ("tan", (1e16, INF), [(H, 2.0)], "x.lo the double below the pole pi/2, tan(x.lo) = 1.6e16: branch 0's last ulp"),
    ("tan", (-INF, -1e15), [(1.0, _step(H, 1))], "x.hi the double above the pole: branch 1's first ulp"),
    ("asin", (0.1, 0.2), [(-2.0, 2.0)], "x in [sin 0.1, sin 0.2]"),
    ("asin", (1.5, 2.0), [(-2.0, 2.0)], "z past pi/2: x in [sin 1.5, 1]"),
    ("asin", (-2.0, -1.5), [(-2.0, 2.0)], "x in [-1, sin -1.5]"),
    ("asin", (H, 2.0), [(-2.0, 2.0)], "z from the double below pi/2"),
    ("asin", (2.0, 3.0), [(-2.0, 2.0)], "z beyond pi/2: empty"),
    ("acos", (0.1, 0.2), [(-2.0, 2.0)], "x in [cos 0.2, cos 0.1]"),
    ("acos", (3.0, 4.0), [(-2.0, 2.0)], "z past pi: x in [-1, cos 3]"),
    ("acos", (-1.0, 0.1), [(-2.0, 2.0)], "z below 0: x in [cos 0.1, 1]"),
    ("acos", (PI_LO, 4.0), [(-2.0, 2.0)], "z from the double below pi"),
    ("acos", (-1.0, -0.5), [(-2.0, 2.0)], "z < 0: empty"),
    ("atan", (0.5, 1.0), [(-10.0, 10.0)], "x in [tan 0.5, tan 1]"),
    ("atan", (1.5, 1.6), [(-INF, INF)], "z past pi/2: x >= tan 1.5"),
    ("atan", (-1.6, -1.5), [(-INF, INF)], "x <= tan -1.5"),
    ("atan", (H, 2.0), [(-INF, INF)], "unchanged: z from the double below pi/2, which the pole check of tan keeps"),
    ("atan", (2.0, 3.0), [(-INF, INF)], "z beyond pi/2: empty"),
    ("abs", (0.1, 0.3), [(-1.0, 0.05)], "x in [-0.3, -0.1]"),
    ("abs", (-1.0, 0.3), [(-1.0, 1.0)], "x in [-0.3, 0.3]"),
    ("abs", (-2.0, -1.0), [(-1.0, 1.0)], "z < 0: empty"),
    # sin and cos together
    ("sincos", (0.5, 0.6), [(0.7, 0.9), (-1.0, 5.0)], "x in [asin 0.5, acos 0.7]"),
    ("sincos", (0.5, 0.6), [(-0.9, -0.7), (-1.0, 5.0)], "the second branch"),
]


def _beside(lo: float, hi: float, a: float, b: float) -> tuple[float, ...]:
    """The bounds of a result [lo, hi] within [a, b], and the doubles just outside it that are still in
    [a, b]: a solution among those is one the operator dropped."""
    out = [v for v in (lo, hi) if math.isfinite(v)]
    if lo > a and math.isfinite(lo):
        out.append(_step(lo, -1))
    if hi < b and math.isfinite(hi):
        out.append(_step(hi, 1))
    return tuple(out)


def _explicit_problems(h: Harness, name: str, z, args, note: str) -> list[str]:
    res, ok = _run_case(h, name, z, args)
    boxes_ = args[1:] if name == "sincos" else args
    # (results of a proof of emptiness are unspecified: only the argument's own points are then sampled)
    extra = [_beside(*r, *a) if ok == 1 else () for r, a in zip(res, boxes_)]
    bs = [Box(a[0], a[1], (0.25, 0.5, 0.75), e) for a, e in zip(boxes_, extra)]
    if name == "sincos":
        problems = _check_sincos_one(bs[0], tuple(z), tuple(args[0]), res[0][0], res[0][1], ok)
    elif name == "atan2":
        problems = _check_atan2_one(bs[0], bs[1], z, (0.5,), res[0], res[1], ok)
    elif name in UNARY:
        problems = _check_unary_one(UNARY[name], bs[0], z, (0.5,), res[0][0], res[0][1], ok)
    else:
        with mp.workprec(EXACT_PREC):
            problems = _check_binary_one(name, bs[0], bs[1], z, (0.5,), res[0], res[1], ok)
    unchanged = ok == 1 and all(tuple(r) == tuple(a) for r, a in zip(res, boxes_))
    if unchanged != note.startswith("unchanged"):
        problems.append(f"{name} Z={z} {args}: {'unchanged' if unchanged else 'narrowed'}, unlike the row says "
                        f"({note}): the case no longer tests what it is about")
    return [f"{p} [{note}]" for p in problems]


def test_hand_chosen_cases_keep_every_solution(harness):
    """Every operator on hand-chosen cases (EXPLICIT): inexact preimage bounds, 0 inside and at either end of
    a divisor, infinite bounds, the domain edges of sqrt, log, the powers, asin, acos, atan2, the branch
    edges of sin, cos, tan. No point that satisfies the relation is removed, checked at 80 digits on the
    exact preimages of Z's ends and interior, the argument's ends and interior points, and the doubles
    just outside the result (and 0 is returned only when the sampled points have no solution): a bound
    rounded inward by one ulp fails. Deterministic: no random draw."""
    problems = []
    with mp.workdps(DPS):
        for name, z, args, note in EXPLICIT:
            problems += _explicit_problems(harness, name, z, args, note)
    assert not problems, "\n".join(problems[:12]) + f"\n({len(problems)} in all)"
