"""Section 3.1 of the paper: the enclosure depends on how an expression is written."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from generator import Architecture


def test_equations_13_to_17(compile_strict):
    """x^2 + x on [-1, 1] encloses to [-1, 2] (equation 15); written (x + 1/2)^2 - 1/4 it encloses to
    [-1/4, 2] (equation 17), outward and to an ulp."""
    x = sp.Symbol("x")
    arch = Architecture(name="paper_forms", design={x: (-1, 1)}, epsilon={x: 0.01}, pose={},
                        constraints={"natural": x**2 + x,
                                     "rewritten": (x + sp.Rational(1, 2))**2 - sp.Rational(1, 4)})
    module = compile_strict(arch)
    ev = module.evaluate(np.array([-1.0]), np.array([1.0]), np.empty(0), np.empty(0))
    (lo13, lo16), (hi13, hi16) = ev.lo[0], ev.hi[0]
    assert lo13 <= -1 and lo13 >= math.nextafter(-1, -2)
    assert hi13 >= 2 and hi13 <= math.nextafter(2, 3)
    assert lo16 <= -0.25 and lo16 >= math.nextafter(-0.25, -1)
    assert hi16 >= 2 and hi16 <= math.nextafter(2, 3)
    assert list(ev.status[0]) == [0, 0]  # both straddle 0: undecided
