"""The rewrite budget (generator/symbolic/budget.py): which rewrites `best` measures is decided from the
expressions alone, so that a busy machine, a slow one or a host program's SIGALRM handler builds the same
module; a large expression is cut before sympy is asked, and `gen` says so."""
from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import pytest
import sympy as sp
from sympy.core import random as sympy_random

import generator.symbolic.forms as forms_module
from generator import load_architecture
from generator.build.compile import spec_of, tape_runner
from generator.emit.render import generate
from generator.measure.best_form import choose
from generator.symbolic.budget import MAX_TERMS, expanded_terms, over_budget, product_terms, sum_pairs
from generator.symbolic.forms import REWRITES, find_forms, form_of, over_budget_rewrites
from generator.symbolic.rewrite_cache import Store

BUNDLED = ("active_wrist", "gough_stewart", "planar_3rpr")

# A product of ten sums of three terms: 59049 terms multiplied out (sympy.expand takes about 5 s on it,
# sympy.factor much longer), 29 operations as written.
HUGE = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a = sp.symbols("a0:4", positive=True)
    q = sp.symbols("q0:3", real=True)
    v = list(a) + list(q)
    huge = sp.Mul(*[v[k % 7] + v[(k + 3) % 7] + 1 for k in range(10)])
    architecture = Architecture(name="huge", design={s: (1, 2) for s in a}, epsilon={s: 0.25 for s in a},
                                pose={s: (-1, 1) for s in q},
                                constraints={"huge": huge <= 10**6, "small": a[0] * q[0] <= 1})
    """)


def test_the_estimates_count_what_the_rewrites_write():
    x, y, z = sp.symbols("x y z")
    assert expanded_terms((x + y + z) ** 2) == 6                 # the monomials of degree 2 in 3 letters
    assert expanded_terms(sp.sqrt((x + y) ** 2) + z) == 2 + 3    # 3 under the root, multiplied out there
    assert expanded_terms(sp.Mul(*[x + k for k in range(1, 11)])) >= 2 ** 10
    assert product_terms(sp.Mul(*[sp.sin(k * x) for k in range(1, 11)])) >= 2 ** 9
    assert sum_pairs(sp.Add(*[sp.Symbol(f"t{k}") for k in range(100)])) == 4950
    assert over_budget((x + y) ** 3, "expanded") is None
    assert over_budget(sp.Mul(*[x + y + k for k in range(10)]), "factored").startswith("terms multiplied out")
    assert over_budget(x ** 300 + x + 1, "factored") == "degree 300 > 100"
    assert over_budget(x ** 300 + x + 1, "natural") is None     # not a generated rewrite: no budget


@pytest.mark.parametrize("name", BUNDLED)
def test_every_rewrite_of_the_bundled_mechanisms_is_tried(name):
    """The budgets are far above what the bundled mechanisms need: none of their rewrites is cut."""
    arch = load_architecture(name)
    names = list(REWRITES)[:-1] + [f"horner-{s.name}" for s in arch.design_symbols + arch.pose_symbols]
    assert over_budget_rewrites(arch, arch.constraints, names) == ()
    assert max(expanded_terms(c.g) for c in arch.constraints) * 10 < MAX_TERMS


def _best_key(name: str, module_cache) -> tuple[str, dict]:
    """The key of `name`'s best module (no compilation), its rewrites all written now (a new architecture
    object, no cache of rewrites nor of tapes) and measured by the tape runner."""
    arch = load_architecture(name)
    choice = choose(arch, tape_runner(module_cache), None)
    generated = generate(arch, "best", choice=choice, with_accuracy=False)
    return spec_of(arch.name, generated.files).key, choice.forms


def test_no_timer_signal_is_used(monkeypatch, module_cache):
    """With the budget as the only limit (no signal may be set: a host program's SIGALRM handler stays
    its own), best writes the same module as without the patch."""
    idle = _best_key("planar_3rpr", module_cache)

    def refused(*args, **kwargs):
        raise AssertionError("the generator set a signal or a timer")

    for name in ("signal", "setitimer", "alarm"):
        monkeypatch.setattr(signal, name, refused)
    assert _best_key("planar_3rpr", module_cache) == idle


def test_a_busy_machine_builds_the_same_module(monkeypatch, module_cache):
    """The wrist's best module (rationalized for 12 constraints) on a machine 1000 times slower, as every
    clock and timer sees it: the same key as on this one."""
    idle = _best_key("active_wrist", module_cache)
    assert sorted(set(idle[1].values())) == ["natural", "rationalized"]
    real = {name: getattr(time, name) for name in ("perf_counter", "monotonic", "time", "process_time")}
    for name, clock in real.items():
        monkeypatch.setattr(time, name, lambda clock=clock: 1000 * clock())
    setitimer, alarm = signal.setitimer, signal.alarm
    monkeypatch.setattr(signal, "setitimer", lambda which, seconds, *rest: setitimer(which, seconds / 1000, *rest))
    monkeypatch.setattr(signal, "alarm", lambda seconds: alarm(max(1, seconds // 1000)) if seconds else alarm(0))
    assert _best_key("active_wrist", module_cache) == idle


def test_rewrites_do_not_depend_on_sympys_random_state():
    """sympy.factor draws random evaluation points; after sympy's generator is seeded with 9 it runs for
    minutes on leg0_assembly. The rewrite seeds it itself (and leaves it as it found it)."""
    arch = load_architecture("active_wrist")  # nothing remembered
    sympy_random.seed(9)
    state = sympy_random.rng.getstate()
    form = form_of(arch, arch.constraint("leg0_assembly"), "factored")
    assert form is not None and form.equivalence == "symbolic"
    assert sympy_random.rng.getstate() == state


def test_a_huge_constraint_is_cut_before_sympy_is_asked(tmp_path, monkeypatch):
    """The budget decides before the rewrite is written (no sympy call for the cut ones) and before the
    cache of verdicts is read: a verdict stored for a rewrite over its budget is not used."""
    (tmp_path / "huge.py").write_text(HUGE)
    arch = load_architecture(tmp_path / "huge.py")
    huge = arch.constraint("huge")
    cut = over_budget_rewrites(arch, arch.constraints, ["rationalized", "factored", "expanded", "collected"])
    assert cut == (("huge", "factored"), ("huge", "expanded"), ("huge", "collected"))
    Store(tmp_path / "cache").save(huge.g, "expanded", sp.expand(arch.constraint("small").g), "symbolic")
    rewrite = forms_module._rewrite

    def guarded(g, name, symbols):
        if g == huge.g and name != "rationalized":
            raise AssertionError(f"{name} of the huge constraint was tried")
        return rewrite(g, name, symbols)

    monkeypatch.setattr(forms_module, "_rewrite", guarded)
    find_forms(arch, arch.constraints, ["rationalized", "factored", "expanded", "collected"], tmp_path / "cache")
    assert form_of(arch, huge, "expanded") is None and form_of(arch, huge, "factored") is None
    assert form_of(arch, arch.constraint("small"), "expanded") is None   # a * q: nothing to multiply out


def test_gen_says_which_rewrites_were_not_tried(tmp_path):
    (tmp_path / "huge.py").write_text(HUGE)
    for way in ("code generated and compiled", "cache hit"):  # (the second from the index: meta says it)
        gen = subprocess.run([sys.executable, "-m", "ivdesign", "gen", "huge.py", "--cache-dir", "cache"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert gen.returncode == 0, gen.stderr
        assert way in gen.stdout
        assert "  not tried      factored, expanded, collected of huge (over the rewrite budget)\n" in gen.stdout
    natural = subprocess.run([sys.executable, "-m", "ivdesign", "gen", "huge.py", "--cache-dir", "cache",
                              "--form", "natural"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert natural.returncode == 0 and "not tried" not in natural.stdout
