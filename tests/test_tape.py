"""A program run from a tape (templates/runtime/tape.c) gives the compiled module's enclosures bit for bit:
`ivdesign forms` measures rewritten forms that way, without compiling them."""
from __future__ import annotations

import numpy as np
import pytest
from test_primitives import _architecture

from generator import load_architecture
from generator.program.schedule import constraints_tape
from generator.symbolic.forms import selection


def _boxes(arch, n: int, seed: int):
    """Random boxes of the parameters (design then pose), of widths from the whole range to points."""
    rng = np.random.default_rng(seed)
    params = arch.design + arch.pose
    lo0 = np.array([p.lo for p in params])
    hi0 = np.array([p.hi for p in params])
    width = (hi0 - lo0) * rng.choice([1.0, 0.3, 0.01, 1e-9, 0.0], size=(n, 1))
    lo = lo0 + rng.uniform(size=(n, len(params))) * (hi0 - lo0 - width)
    return lo, lo + width


def _same(arch, module, form: str, seed: int) -> None:
    tape = constraints_tape(arch, selection(arch, form))
    lo, hi = _boxes(arch, 3000, seed)
    nd = len(arch.design)
    ev = module.evaluate(lo[:, :nd], hi[:, :nd], lo[:, nd:], hi[:, nd:])
    tlo, thi, dom = module.run_tape(tape, lo, hi)
    assert np.array_equal(ev.lo, tlo, equal_nan=True) and np.array_equal(ev.hi, thi, equal_nan=True)
    # the domain flags give the statuses' "defined nowhere"
    assert np.array_equal(np.isnan(tlo), (dom & 2) != 0)


def test_every_primitive_from_a_tape_is_the_compiled_one(compile_strict):
    arch = _architecture()
    module = compile_strict(arch)
    for seed in range(3):
        _same(arch, module, "natural", seed)


@pytest.mark.parametrize("name, form", [("active_wrist", "natural"), ("active_wrist", "rationalized"),
                                        ("planar_3rpr", "expanded"), ("gough_stewart", "natural")])
def test_bundled_forms_from_a_tape_are_the_compiled_ones(compile_strict, name, form):
    from generator import compile_architecture

    arch = load_architecture(name)
    module = compile_architecture(arch, form=form, extra_cflags=("-Wall", "-Wextra", "-Werror"))
    _same(arch, module, form, 7)
