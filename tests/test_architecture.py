"""Loading and validating architecture files: every bad input gets a one-line error naming the file and
the item, before any code is generated."""
from __future__ import annotations

import math
import textwrap

import pytest
import sympy as sp

from generator import Architecture, load_architecture
from generator.errors import ArchitectureError

HEADER = """\
import sympy as sp
from generator import Architecture
a, b = sp.symbols("a b")
q = sp.Symbol("q")
"""

GOOD = dict(design="{a: (0, 1), b: (1, 2)}", epsilon="{a: 0.1, b: 0.1}", pose="{q: (-1, 1)}",
            constraints='{"c": a*q <= b}')


def arch_file(tmp_path, body: str | None = None, **fields) -> str:
    """Write an architecture file (GOOD with some fields replaced) and return its path."""
    if body is None:
        values = dict(GOOD, **fields)
        body = "architecture = Architecture(name='toy',\n" + "".join(
            f"    {k}={v},\n" for k, v in values.items()) + ")\n"
    path = tmp_path / "toy.py"
    path.write_text(HEADER + textwrap.dedent(body))
    return str(path)


def error_of(path: str) -> str:
    with pytest.raises(ArchitectureError) as info:
        load_architecture(path)
    message = str(info.value)
    assert "\n" not in message, "errors are one line"
    assert "toy.py" in message or path in message, "errors name the file"
    return message


def test_good_file_loads_with_its_parameters(tmp_path):
    arch = load_architecture(arch_file(tmp_path))
    assert arch.design_names == ["a", "b"] and arch.pose_names == ["q"]
    assert [c.kind for c in arch.constraints] == ["mixed"]
    assert arch.constraints[0].g == sp.Symbol("a") * sp.Symbol("q") - sp.Symbol("b")
    assert len(arch.source_sha256) == 64 and arch.file.endswith("toy.py")


def test_bundled_architecture_loads_by_name():
    arch = load_architecture("active_wrist")
    assert arch.name == "active_wrist" and len(arch.constraints) == 18


def test_file_not_found(tmp_path):
    missing = str(tmp_path / "nothere.py")
    with pytest.raises(ArchitectureError, match=r"nothere\.py: file not found"):
        load_architecture(missing)


def test_unknown_name_lists_the_bundled_ones():
    with pytest.raises(ArchitectureError, match=r"no bundled architecture has this name.*active_wrist"):
        load_architecture("no_such_robot")


def test_no_architecture_object(tmp_path):
    message = error_of(arch_file(tmp_path, body="x = 1\n"))
    assert "defines no `architecture` object" in message


def test_architecture_of_the_wrong_type(tmp_path):
    message = error_of(arch_file(tmp_path, body="architecture = {'name': 'toy'}\n"))
    assert "is a dict, not an Architecture" in message


def test_syntax_error_shows_the_line(tmp_path):
    message = error_of(arch_file(tmp_path, body="x = (1,\ny = 2 +\n"))
    assert "syntax error" in message and "toy.py:" in message


def test_exception_in_the_file_names_the_line(tmp_path):
    path = arch_file(tmp_path, body="x = 1\ny = 1 / 0\n")
    message = error_of(path)
    assert "toy.py:6" in message and "ZeroDivisionError" in message  # 4 header lines + 2


def test_undeclared_symbol(tmp_path):
    message = error_of(arch_file(tmp_path, constraints='{"reach": a*sp.Symbol("zz") <= b}'))
    assert "constraint 'reach'" in message and "'zz'" in message


def test_symbol_both_design_and_pose(tmp_path):
    message = error_of(arch_file(tmp_path, pose="{a: (-1, 1), q: (0, 1)}"))
    assert "symbol 'a'" in message and "both" in message


@pytest.mark.parametrize("rng, words", [
    ("(1, 0)", "reversed"),
    ("(1, 1)", "empty"),
    ("(0, sp.oo)", "not a finite"),
    ("(0, float('nan'))", "not a finite"),
    ("(0, float('inf'))", "not a finite"),
    ("(0,)", "pair"),
    ("('0', '1')", "is not a number"),
    ("(0, sp.Symbol('t'))", "not a constant"),
])
def test_bad_design_range(tmp_path, rng, words):
    message = error_of(arch_file(tmp_path, design=f"{{a: {rng}, b: (1, 2)}}"))
    assert "design range of 'a'" in message and words in message


def test_bad_pose_range(tmp_path):
    message = error_of(arch_file(tmp_path, pose="{q: (sp.pi, 3)}"))
    assert "pose range of 'q'" in message and "reversed" in message


@pytest.mark.parametrize("eps, words", [("0", "must be > 0"), ("-0.1", "must be > 0"),
                                         ("float('inf')", "not a finite")])
def test_bad_epsilon(tmp_path, eps, words):
    message = error_of(arch_file(tmp_path, epsilon=f"{{a: {eps}, b: 0.1}}"))
    assert "epsilon of 'a'" in message and words in message


def test_missing_epsilon(tmp_path):
    message = error_of(arch_file(tmp_path, epsilon="{a: 0.1}"))
    assert "epsilon of 'b'" in message and "missing" in message


def test_epsilon_of_a_non_design_symbol(tmp_path):
    message = error_of(arch_file(tmp_path, epsilon="{a: 0.1, b: 0.1, q: 1}"))
    assert "epsilon of 'q'" in message


@pytest.mark.parametrize("value, words", [
    ('"a <= b"', "neither a sympy relational"),
    ("[a, b]", "neither a sympy relational"),
    ("sp.Eq(a, b)", "(in)equality"),
    ("sp.Integer(1) <= 2", "always True"),
    ("sp.Integer(3)", "uses no parameter"),
])
def test_constraint_that_is_not_a_relation(tmp_path, value, words):
    message = error_of(arch_file(tmp_path, constraints=f'{{"bad": {value}}}'))
    assert "constraint 'bad'" in message and words in message


@pytest.mark.parametrize("expr, name", [("sp.sinh(a)", "sinh"), ("sp.floor(a)", "floor"),
                                         ("sp.Function('f')(a)", "f"), ("a**b", "exponent")])
def test_unsupported_function(tmp_path, expr, name):
    message = error_of(arch_file(tmp_path, constraints=f'{{"odd": {expr} <= q}}'))
    assert "constraint 'odd'" in message and name in message


def test_checkpoints_are_checked(tmp_path):
    message = error_of(arch_file(tmp_path, checkpoints="[{q: 5}]"))
    assert "checkpoint 'M1'" in message and "outside the workspace" in message
    message = error_of(arch_file(tmp_path, checkpoints="[{}]"))
    assert "gives no value for 'q'" in message


def test_unknown_keyword_names_the_line(tmp_path):
    path = arch_file(tmp_path, body="architecture = Architecture(name='toy', design={a: (0, 1)}, "
                                    "epsilon={a: 1}, pose={}, constraints={'c': a}, colour='red')\n")
    message = error_of(path)
    assert "toy.py:5" in message and "colour" in message


def test_ranges_are_rounded_the_safe_way():
    """Design boxes round inward (no design outside the allowed box), pose boxes outward (the box
    always covers the exact workspace), checkpoints get enclosures."""
    a, q = sp.symbols("a q")
    arch = Architecture(name="t", design={a: (sp.pi / 9, sp.pi / 3)}, epsilon={a: sp.Rational(1, 100)},
                        pose={q: (-sp.pi / 9, sp.pi / 9)}, constraints={"c": a - q},
                        checkpoints={"home": {q: sp.pi / 10}})
    from fractions import Fraction

    import mpmath
    mpmath.mp.dps = 50
    exact = lambda v: mpmath.mpf(sp.N(v, 50))  # noqa: E731
    d, p = arch.design[0], arch.pose[0]
    assert exact(sp.pi / 9) <= mpmath.mpf(d.lo) and mpmath.mpf(d.hi) <= exact(sp.pi / 3)
    assert mpmath.mpf(p.lo) <= exact(-sp.pi / 9) and exact(sp.pi / 9) <= mpmath.mpf(p.hi)
    lo, hi = arch.checkpoints[0].lo[0], arch.checkpoints[0].hi[0]
    assert mpmath.mpf(lo) < exact(sp.pi / 10) < mpmath.mpf(hi) and math.nextafter(lo, 1) == hi
    assert Fraction(d.epsilon) <= Fraction(1, 100)
