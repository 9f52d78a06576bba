"""The generator without a compiler: printed operations, constants, CSE and deterministic source."""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from fractions import Fraction

import mpmath
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from generator import Architecture, generate
from generator.emit.render import _iv_statement
from generator.errors import UnsupportedExpressionError
from generator.model.constants import c_double, enclose, enclose_fraction
from generator.program.lowering import Lowerer, sincos_arguments
from generator.program.schedule import plan

x, y = sp.symbols("x y")


def printed(expr) -> str:
    lowerer = Lowerer({x: "p_x", y: "p_y"}, sincos_arguments([expr]))
    root = lowerer.lower(expr)
    return " ".join(_iv_statement(op) for op in lowerer.program.ops) + f" -> {root}"


@pytest.mark.parametrize("expr, text", [
    (x**2 + x, "t0 = iv_sqr(p_x); t1 = iv_add(p_x, t0); -> t1"),
    ((x + sp.Rational(1, 2))**2 - sp.Rational(1, 4),
     "t0 = iv_add(p_x, K0); t1 = iv_sqr(t0); t2 = iv_sub(t1, K1); -> t2"),
    (x / y, "t0 = iv_div(p_x, p_y, &d0); -> t0"),
    (2 * x / y**2, "t0 = iv_mul(K0, p_x); t1 = iv_sqr(p_y); t2 = iv_div(t0, t1, &d0); -> t2"),
    (-x - y, "t0 = iv_neg(p_x); t1 = iv_sub(t0, p_y); -> t1"),
    (1 - x, "t0 = iv_sub(K0, p_x); -> t0"),
    (x**3, "t0 = iv_powi(p_x, 3); -> t0"),
    (x**-1, "t0 = iv_inv(p_x, &d0); -> t0"),
    (x**-2, "t0 = iv_sqr(p_x); t1 = iv_inv(t0, &d0); -> t1"),
    (x**-3, "t0 = iv_powi(p_x, 3); t1 = iv_inv(t0, &d0); -> t1"),   # (powi never has a negative power)
    (sp.sqrt(x), "t0 = iv_sqrt(p_x, &d0); -> t0"),
    (x**sp.Rational(3, 2), "t0 = iv_sqrt(p_x, &d0); t1 = iv_powi(t0, 3); -> t1"),
    (x**sp.Rational(1, 3), "t0 = iv_powr(p_x, K0, &d0); -> t0"),
    (x**0.5, "t0 = iv_sqrt(p_x, &d0); -> t0"),
    (sp.sin(x) * sp.cos(x), "iv_sincos(p_x, &t0, &t1); t2 = iv_mul(t1, t0); -> t2"),
    (sp.tan(x) + sp.atan(y), "t0 = iv_atan(p_y); t1 = iv_tan(p_x, &d0); t2 = iv_add(t0, t1); -> t2"),
    (sp.Min(x, y, 1), "t0 = iv_min(K0, p_x); t1 = iv_min(t0, p_y); -> t1"),
    (sp.Abs(x - y), "t0 = iv_sub(p_x, p_y); t1 = iv_abs(t0); -> t1"),
    (sp.exp(-x) + sp.log(y), "t0 = iv_neg(p_x); t1 = iv_exp(t0); t2 = iv_log(p_y, &d0); t3 = iv_add(t1, t2); -> t3"),
])
def test_printed_operations(expr, text):
    """One runtime call per operation; x**2 is sqr, x**n powi, x**-1 inv, x**(1/2) sqrt."""
    assert printed(expr) == text


def test_constant_subexpressions_become_one_enclosure():
    lowerer = Lowerer({x: "p_x"})
    lowerer.lower(sp.pi * x / 3 + sp.sqrt(2))
    texts = [k.text for k in lowerer.program.constants]
    assert texts == ["pi/3", "sqrt(2)"]
    for k in lowerer.program.constants:
        with mpmath.workdps(60):
            exact = mpmath.mpf(sp.N(sp.sympify(k.text), 60))
            assert mpmath.mpf(k.lo) < exact < mpmath.mpf(k.hi)
        assert Fraction(k.hi) - Fraction(k.lo) <= Fraction(abs(k.hi)) * Fraction(1, 2**51)


@given(st.fractions(min_value=-10**6, max_value=10**6, max_denominator=10**12))
def test_rational_enclosures_are_tight_and_outward(q):
    lo, hi = enclose_fraction(q)
    assert Fraction(lo) <= q <= Fraction(hi)
    assert lo == hi or hi == __import__("math").nextafter(lo, float("inf"))


@pytest.mark.parametrize("value", [sp.pi, sp.E, sp.sqrt(2), sp.rad(10), -sp.pi / 9, sp.Rational(1, 3),
                                   sp.cos(sp.pi / 7), sp.log(3), sp.Float("0.1")])
def test_irrational_and_float_enclosures(value):
    lo, hi = enclose(value)
    if not isinstance(value, sp.Float):
        with mpmath.workdps(60):
            assert mpmath.mpf(lo) <= mpmath.mpf(sp.N(value, 60)) <= mpmath.mpf(hi)
    else:  # a float written 0.1: both the double 0.1 and the decimal 1/10 are inside
        assert Fraction(lo) <= Fraction(1, 10) <= Fraction(hi) and lo <= 0.1 <= hi
    assert c_double(lo).startswith(("0x", "-0x")) or c_double(lo).endswith(".0")
    assert float.fromhex(c_double(lo)) == lo if "x" in c_double(lo) else float(c_double(lo)) == lo


def test_unsupported_node_names_constraint_and_subexpression():
    arch = Architecture(name="t", design={x: (0, 1)}, epsilon={x: 0.1}, pose={}, constraints={"ok": x - 1})
    # Validation refuses sinh on construction; the printer refuses it too if handed one directly.
    lowerer = Lowerer({x: "p_x"})
    lowerer.context = "constraint 'odd'"
    with pytest.raises(UnsupportedExpressionError, match=r"constraint 'odd'.*sinh\(x\)"):
        lowerer.lower(sp.sinh(x) + 1)
    assert arch.constraints[0].name == "ok"


def _small_arch():
    r, l_, s = sp.symbols("r l s", positive=True)
    q1, q2 = sp.symbols("q1 q2")
    common = sp.sqrt(l_**2 - (r * sp.cos(q1) - q2)**2)
    return Architecture(
        name="small", design={r: (1, 2), l_: (3, 4), s: (1, 5)}, epsilon={r: 0.1, l_: 0.1, s: 0.1},
        pose={q1: (-1, 1), q2: (-0.5, 0.5)},
        constraints={"low": common + r * sp.sin(q1) >= 0, "high": common + r * sp.sin(q1) <= s,
                     "size": r <= l_ / 2, "shape": q1**2 + q2**2 <= 1})


def test_common_subexpressions_are_shared_and_guarded():
    p = plan(_small_arch())
    sqrt_ops = [op for g in p.shared for op in g.ops if op.func == "sqrt"]
    assert len(sqrt_ops) == 1, "the square root used by two constraints is computed once"
    users = [g.users for g in p.shared if any(op.func == "sqrt" for op in g.ops)]
    assert users == [(0, 1)]
    assert [o.kind for o in p.outputs] == ["mixed", "mixed", "design", "pose"]


def test_generated_c_is_readable():
    gen = generate(_small_arch())
    c = gen.files["small.c"]
    assert "/* constraint 0 'low': " in c and "/* constraint 3 'shape': " in c
    assert "static const iv K" in c and "0x" in c  # constants as hex floats
    body = c[c.index("static inline void eval_pair"):c.index("static inline void point_pair")]
    calls = [line for line in body.splitlines() if "iv_" in line and "=" in line]
    assert calls and all(line.count("iv_") == 1 for line in calls), "one operation a line"
    assert "-ffast-math" not in c


def test_source_is_deterministic_across_hash_seeds(tmp_path):
    """Byte-identical C for the active wrist whatever PYTHONHASHSEED is (no set or hash order leaks)."""
    script = ("import hashlib; from generator import load_architecture, generate; "
              "g = generate(load_architecture('active_wrist')); "
              "print(hashlib.sha256(''.join(k + v for k, v in sorted(g.files.items())).encode()).hexdigest())")
    digests = set()
    for seed in ("4242",):  # (and this process's own seed, below)
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                             check=True)
        digests.add(out.stdout.strip())
    here = generate(__import__("generator").load_architecture("active_wrist"))
    digests.add(hashlib.sha256("".join(k + v for k, v in sorted(here.files.items())).encode()).hexdigest())
    assert len(digests) == 1
