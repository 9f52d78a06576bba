"""Rewritten forms and derivative-based forms: equivalent, sound, as tight as promised."""
from __future__ import annotations

import math
import subprocess
import sys

import mpmath
import numpy as np
import pytest
import sympy as sp

from generator import Architecture, compile_architecture
from generator.errors import ArchitectureError
from generator.measure.tightness import measure
from generator.symbolic.forms import candidate_forms, selection

x, y = sp.symbols("x y")


def paper_arch():
    """Section 3.1: x^2 + x on [-1, 1], and the file's own alternative (x + 1/2)^2 - 1/4."""
    return Architecture(name="paper_forms", design={x: (-1, 1)}, epsilon={x: 0.01}, pose={},
                        constraints={"f": x**2 + x},
                        forms={"f": {"square": (x + sp.Rational(1, 2))**2 - sp.Rational(1, 4)}})


def test_the_papers_alternative_is_measured_exact():
    table = measure(paper_arch(), sizes=(1.0, 0.25), boxes=10, samples=500)
    rows = {r.form: r for r in table["f"]}
    assert rows["square"].median[0] == pytest.approx(1.0, abs=1e-6)   # [-1/4, 2]: the exact range
    assert rows["natural"].median[0] == pytest.approx(3 / 2.25, rel=1e-6)   # [-1, 2] over [-1/4, 2]
    assert rows["natural+best"].median[0] <= rows["natural"].median[0] + 1e-12


def test_a_form_that_is_not_equivalent_is_refused():
    arch = Architecture(name="wrong", design={x: (-1, 1)}, epsilon={x: 0.01}, pose={},
                        constraints={"f": x**2 + x}, forms={"f": {"typo": (x + sp.Rational(1, 3))**2}})
    with pytest.raises(ArchitectureError, match=r"form 'typo' of constraint 'f': is not equivalent"):
        selection(arch, "typo")
    with pytest.raises(ArchitectureError, match="unknown form 'nosuch'"):
        selection(arch, "nosuch")


def test_generated_rewrites_are_equivalent(wrist_arch):
    """Every rewrite offered for the wrist's three kinds of constraint agrees with it to 30 digits at
    random points of APB x workspace (where it is defined)."""
    rng = np.random.default_rng(5)
    params = wrist_arch.design + wrist_arch.pose
    syms = [p.symbol for p in params]
    for name in ("rho0_min", "rho0_max", "leg0_assembly"):
        c = wrist_arch.constraint(name)
        forms = candidate_forms(wrist_arch, c)
        assert {"natural", "expanded", "trig-expanded"} <= {f.name for f in forms}
        g0 = sp.lambdify(syms, c.g, "mpmath")
        for f in forms:
            g1 = sp.lambdify(syms, f.g, "mpmath")
            with mpmath.workdps(50):
                for _ in range(10):
                    pt = [mpmath.mpf(p.lo + rng.uniform() * (p.hi - p.lo)) for p in params]
                    a, b = g0(*pt), g1(*pt)
                    if isinstance(a, mpmath.mpc):
                        continue
                    assert abs(a - b) <= mpmath.mpf(10) ** -30 * (1 + abs(a)), (name, f.name)


@pytest.fixture(scope="module")
def wrist_forms(wrist_arch, compile_strict):
    from generator.build.compile import build
    from generator.emit.render import generate
    from conftest import STRICT_CFLAGS

    # the constraints' forms only: the accuracy code is the same for every form (tests/test_accuracy.py)
    return {f: build(generate(wrist_arch, f, with_accuracy=False), extra_cflags=STRICT_CFLAGS)
            for f in ("natural", "rationalized", "centered", "monotone", "natural+best", "rationalized+best")}


@pytest.mark.parametrize("form", ["rationalized", "centered", "monotone", "natural+best", "rationalized+best"])
def test_every_form_encloses_the_true_range(wrist_arch, wrist_forms, form):
    """Random sub-boxes of APB x workspace at several sizes, 300 points each at 40 digits: every value
    lies in the form's enclosure (refined for every constraint, not only undecided ones)."""
    module = wrist_forms[form]
    a = wrist_arch
    params = a.design + a.pose
    lo0 = np.array([p.lo for p in params])
    hi0 = np.array([p.hi for p in params])
    f = sp.lambdify(a.design_symbols + a.pose_symbols, [c.g for c in a.constraints], "mpmath", cse=True)
    rng = np.random.default_rng(len(form))
    for rel in (0.25, 1 / 16, 1 / 256):
        w = (hi0 - lo0) * rel
        lo = lo0 + rng.uniform(size=12) * (hi0 - lo0 - w)
        hi = lo + w
        ev = module.evaluate(lo[:6], hi[:6], lo[6:], hi[6:], refine_all=True)
        pts = lo + rng.uniform(size=(300, 12)) * w
        with mpmath.workdps(40):
            for p in pts:
                for j, v in enumerate(f(*[mpmath.mpf(float(t)) for t in p])):
                    if isinstance(v, mpmath.mpc):
                        continue
                    assert mpmath.mpf(ev.lo[0, j]) <= v <= mpmath.mpf(ev.hi[0, j]), (form, rel, j)


def test_best_is_never_wider_than_natural_or_centered(wrist_forms):
    rng = np.random.default_rng(9)
    meta = wrist_forms["natural"].meta
    lo0 = np.array([p["lo"] for p in meta["design"] + meta["pose"]])
    hi0 = np.array([p["hi"] for p in meta["design"] + meta["pose"]])
    w = (hi0 - lo0) * 10.0 ** rng.uniform(-3, -0.5, size=(200, 12))
    lo = lo0 + rng.uniform(size=(200, 12)) * (hi0 - lo0 - w)
    hi = lo + w
    widths = {}
    for form in ("natural", "centered", "natural+best"):
        ev = wrist_forms[form].evaluate(lo[:, :6], hi[:, :6], lo[:, 6:], hi[:, 6:], refine_all=True)
        widths[form] = ev.hi - ev.lo
    ok = np.isfinite(widths["natural"])
    assert np.all(widths["natural+best"][ok] <= widths["natural"][ok])
    assert np.all(widths["natural+best"][ok] <= widths["centered"][ok])
    assert np.mean(widths["natural+best"][ok] < widths["natural"][ok]) > 0.5   # and usually tighter


def _excess(module, centre, sizes, exact):
    out = []
    for h in sizes:
        ev = module.evaluate(np.array([centre - h]), np.array([centre + h]), np.array([0.3]), np.array([0.3 + h]),
                             refine_all=True)
        out.append((ev.hi[0, 0] - ev.lo[0, 0]) - exact(h))
    return np.array(out)


def test_centered_excess_width_shrinks_quadratically(compile_strict):
    """g = x (1 - x) y + sin(x y): halving the box halves the natural form's excess width (linear) and
    quarters the centred form's (quadratic)."""
    g = x * (1 - x) * y + sp.sin(x * y)
    arch = Architecture(name="smooth", design={x: (-2, 2)}, epsilon={x: 0.1}, pose={y: (0, 1)},
                        constraints={"g": g})
    nat = compile_strict(arch)
    cen = compile_architecture(arch, form="centered")
    c = 0.7

    f = sp.lambdify((x, y), g, "numpy")

    def exact(h):  # the range of g over [c - h, c + h] x [0.3, 0.3 + h], by dense evaluation
        v = f(np.linspace(c - h, c + h, 801)[:, None], np.linspace(0.3, 0.3 + h, 201)[None, :])
        return v.max() - v.min()

    sizes = [0.08, 0.04, 0.02, 0.01]
    en, ec = _excess(nat, c, sizes, exact), _excess(cen, c, sizes, exact)
    nat_rate = en[:-1] / en[1:]
    cen_rate = ec[:-1] / ec[1:]
    assert np.all((1.8 < nat_rate) & (nat_rate < 2.3))   # measured 2.15, 2.07, 2.03
    assert np.all(cen_rate > 3.6)                        # measured 4.13, 4.07, 4.03
    assert ec[-1] < en[-1] / 10


def test_monotonicity_gives_the_exact_range(compile_strict):
    """x^2 - 2x on [2, 3] is increasing: its range is exactly [0, 3]; natural evaluation gives [-2, 5]."""
    arch = Architecture(name="mono", design={x: (2, 3)}, epsilon={x: 0.1}, pose={}, constraints={"g": x**2 - 2 * x})
    nat = compile_strict(arch)
    mono = compile_architecture(arch, form="monotone")
    e_nat = nat.evaluate(np.array([2.0]), np.array([3.0]), np.empty(0), np.empty(0))
    e_mono = mono.evaluate(np.array([2.0]), np.array([3.0]), np.empty(0), np.empty(0), refine_all=True)
    assert (e_nat.lo[0, 0], e_nat.hi[0, 0]) == (-2.0, 5.0)
    assert e_mono.lo[0, 0] <= 0 and e_mono.lo[0, 0] > -1e-12
    assert e_mono.hi[0, 0] >= 3 and e_mono.hi[0, 0] < 3 + 1e-12


def test_a_form_keeps_the_constraints_domain():
    """log(x) + log(y) is undefined when x < 0; its equivalent form log(x y) is not: the module of the
    form still reports the constraint undefined (violated) there, never satisfied."""
    arch = Architecture(name="domain", design={x: (-1, 2), y: (-1, 2)}, epsilon={x: 0.1, y: 0.1}, pose={},
                        constraints={"g": sp.log(x) + sp.log(y) - 1},
                        forms={"g": {"product": sp.log(x * y) - 1}})
    for form in ("product", "product+best"):   # the second through the guarded form too
        module = compile_architecture(arch, form=form)
        assert "log" in module.meta["constraints"][0]["g"]
        ev = module.evaluate(np.array([-1.0, -1.0]), np.array([-0.5, -0.5]), np.empty(0), np.empty(0))
        assert ev.status[0, 0] == -1 and math.isnan(ev.lo[0, 0]), form
        for refine_all in (False, True):
            ev = module.evaluate(np.array([0.5, -1.0]), np.array([1.0, 1.0]), np.empty(0), np.empty(0),
                                 refine_all=refine_all)
            assert ev.status[0, 0] != 1, form


def test_derivative_forms_leave_what_has_no_derivative_alone():
    """|x| + y - 1 over x in [-1, 1], y = 0 ranges over [-1, 0]. |x| has no derivative at 0: a mean-value
    form that took its gradient for 0 would report [-1, -1], and a box where g reaches 0 as satisfied
    with a margin it does not have."""
    arch = Architecture(name="kink", design={x: (-2, 2)}, epsilon={x: 0.1}, pose={y: (0, 1)},
                        constraints={"g": sp.Abs(x) + y - 1, "h": sp.Max(x, 2 * x) - y})
    for form in ("centered", "monotone", "natural+best"):
        ev = compile_architecture(arch, form=form).evaluate(
            np.array([-1.0]), np.array([1.0]), np.array([0.0]), np.array([0.0]), refine_all=True)
        assert ev.lo[0, 0] <= -1 and ev.hi[0, 0] >= 0, form
        assert ev.lo[0, 1] <= -1 and ev.hi[0, 1] >= 2, form   # max(x, 2x) over [-1, 1] is [-1, 2]


@pytest.mark.parametrize("form", ["centered", "monotone", "natural+best"])
def test_a_pose_that_is_a_point_is_held_as_it_is(compile_strict, form):
    """Where the pose is a point but for its rounding (a check point), the forms take the values over
    the whole pose box and leave out the pose derivatives (templates/runtime/refine.c, rf_held). The pose
    box here is 2^-42 wide, held by that rule, and g decreases in y: the enclosures still hold g at every
    corner, at 40 digits, and monotonicity still gives g's range. (Taking the pose at its centre, or fixing it at an end by the left-out
    derivative, loses the corners: checked once.)"""
    g = x * (3 - y) + sp.sin(x)
    arch = Architecture(name="held", design={x: (0.5, 2)}, epsilon={x: 0.01}, pose={y: (1, 2)},
                        constraints={"g": g, "partial": sp.sqrt(x - 1) * (3 - y) - 1})
    module = compile_strict(arch, form=form)
    q0 = 1.5
    q1 = q0 + 2.0**-42
    lo = np.array([0.5, 0.9, 1.25, 0.5])
    hi = np.array([2.0, 1.1, 1.5, 0.75])
    ev = module.evaluate(lo[:, None], hi[:, None], np.full((4, 1), q0), np.full((4, 1), q1), refine_all=True)
    exact = [sp.lambdify((x, y), e, "mpmath") for e in (g, sp.sqrt(x - 1) * (3 - y) - 1)]
    with mpmath.workdps(40):
        for i in range(4):
            for xv in (lo[i], hi[i]):
                for yv in (q0, q1):
                    for j, f in enumerate(exact):
                        v = f(mpmath.mpf(xv), mpmath.mpf(yv))
                        if isinstance(v, mpmath.mpc):
                            continue
                        assert mpmath.mpf(ev.lo[i, j]) <= v <= mpmath.mpf(ev.hi[i, j]), (form, i, j, xv, yv)
    if form != "centered":  # g increases in x: on its faces, its range to rounding
        assert np.all(ev.hi[:, 0] - ev.lo[:, 0] < 1.001 * (np.sin(hi) - np.sin(lo) + (3 - q0) * (hi - lo)))


def _guard_toy():
    """b = x^2 - 2x + 3/2 = (x - 1)^2 + 1/2 > 0 everywhere, but its natural enclosure over [3/4, 5/4] is
    [-7/16, 25/16]: sqrt(b) looks defined on part of the box only."""
    b = x**2 - 2 * x + sp.Rational(3, 2)
    return Architecture(name="guard_toy", design={x: (-1, 3)}, epsilon={x: 0.01}, pose={},
                        constraints={"up": sp.sqrt(b) - 1, "down": 1 - sp.sqrt(b), "partial": sp.sqrt(x - 1) - 1})


def test_the_guarded_form_decides_a_constraint_that_only_looks_partly_defined():
    """Over x in [3/4, 5/4], b ranges over [1/2, 9/16]: sqrt(b) - 1 < 0 (satisfied) and 1 - sqrt(b) > 0
    (violated). Natural evaluation, and the derivative forms of g itself (undefined where b may be < 0),
    leave both undecided; refining b first (the guarded form) decides both. sqrt(x - 1) is undefined on
    part of the box in truth: it stays undecided, and undefined where x < 1 everywhere."""
    arch = _guard_toy()
    lo, hi, none = np.array([0.75]), np.array([1.25]), np.empty(0)
    natural = compile_architecture(arch).evaluate(lo, hi, none, none)
    assert list(natural.status[0]) == [0, 0, 0]
    best = compile_architecture(arch, form="natural+best")
    ev = best.evaluate(lo, hi, none, none)
    assert list(ev.status[0]) == [1, -1, 0]
    b_lo, b_hi = math.sqrt(0.5), math.sqrt(9 / 16)
    assert ev.lo[0, 0] <= b_lo - 1 and ev.hi[0, 0] >= b_hi - 1
    assert ev.lo[0, 1] <= 1 - b_hi and ev.hi[0, 1] >= 1 - b_lo
    ev = best.evaluate(np.array([0.2]), np.array([0.6]), none, none)
    assert ev.status[0, 2] == -1 and math.isnan(ev.lo[0, 2])


@pytest.mark.parametrize("form, share", [("natural+best", 0.25), ("rationalized+best", 0.52)])
def test_guarded_forms_are_sound_where_the_wrist_is_partly_defined(wrist_arch, wrist_forms, form, share):
    """Design boxes of 1 to 4 epsilon at the check points, kept where natural evaluation leaves a
    constraint undecided (mostly where a leg's reach, under a square root, may be < 0): 60 points each
    (8 corners among them) at 40 digits. A constraint reported satisfied is defined and <= 0 at every
    point; one reported violated is undefined or > 0 at every point; the enclosure holds every defined
    value. And the form decides `share` of the pairs natural evaluation leaves undecided (measured:
    natural+best 0.276, rationalized+best 0.556; 0.229 and 0.495 without the guarded forms)."""
    a = wrist_arch
    rng = np.random.default_rng(11)
    lo0 = np.array([p.lo for p in a.design])
    hi0 = np.array([p.hi for p in a.design])
    eps = np.array([float(p.epsilon) for p in a.design])
    w = eps * rng.choice([1.0, 2.0, 4.0], size=(400, 1))
    lo = lo0 + rng.uniform(size=(400, 6)) * (hi0 - lo0 - w)
    hi = lo + w
    qlo = np.array([cp.lo for cp in a.checkpoints])
    qhi = np.array([cp.hi for cp in a.checkpoints])
    k = rng.integers(0, len(a.checkpoints), size=400)
    natural = wrist_forms["natural"].evaluate(lo, hi, qlo[k], qhi[k])
    hard = natural.status == 0
    cand = np.flatnonzero(hard.any(axis=1))
    ev = wrist_forms[form].evaluate(lo, hi, qlo[k], qhi[k])
    f = sp.lambdify(a.design_symbols + a.pose_symbols, [c.g for c in a.constraints], "mpmath", cse=True)
    checked = 0
    for i in cand[:40]:
        corners = lo[i] + (hi[i] - lo[i]) * ((rng.integers(0, 64, size=8)[:, None] >> np.arange(6)) & 1)
        pts = np.vstack([corners, lo[i] + rng.uniform(size=(52, 6)) * (hi[i] - lo[i])])
        with mpmath.workdps(40):
            pose = [mpmath.mpf(str(sp.N(e, 45))) for e in a.checkpoints[k[i]].exact]
            for p in pts:
                values = f(*[mpmath.mpf(float(t)) for t in p], *pose)
                for j, v in enumerate(values):
                    defined = not isinstance(v, mpmath.mpc)
                    st = ev.status[i, j]
                    if st == 1:
                        assert defined and v <= 0, (form, i, j)
                    elif st == -1:
                        assert not defined or v > 0, (form, i, j)
                    if defined:
                        assert mpmath.mpf(ev.lo[i, j]) <= v <= mpmath.mpf(ev.hi[i, j]), (form, i, j)
                        checked += 1
    assert checked > 1000
    assert np.sum((ev.status != 0) & hard) > share * np.sum(hard)


def test_forms_command_prints_the_table_and_plots(tmp_path):
    (tmp_path / "paper.py").write_text(
        "import sympy as sp\nfrom generator import Architecture\nx = sp.Symbol('x')\n"
        "architecture = Architecture(name='paper', design={x: (-1, 1)}, epsilon={x: 0.01}, pose={},\n"
        "    constraints={'f': x**2 + x}, forms={'f': {'square': (x + sp.Rational(1, 2))**2 - sp.Rational(1, 4)}})\n")
    out = subprocess.run([sys.executable, "-m", "ivdesign", "forms", "paper.py", "--boxes", "6", "--plot", "plots",
                          "-q"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "constraint f: overestimation ratio" in out.stdout
    lines = [ln for ln in out.stdout.splitlines() if ln.strip().startswith(("square", "natural"))]
    assert lines[0].split()[0] == "square", "the tightest form comes first"
    png = tmp_path / "plots" / "forms-f.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000


def test_solve_with_a_form_records_it(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ivdesign", "solve", "active_wrist", "--poses", "points",
                          "--eps-scale", "2", "--form", "rationalized", "-q", "--out", "r.npz"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    with np.load(tmp_path / "r.npz") as r:
        meta = __import__("json").loads(str(r["meta"]))
    assert meta["form"] == "rationalized" and meta["complete"]


RATIONALIZED_FILES = ("active_wrist", "gough_stewart", "planar_3rpr", "examples/planar_2r.py",
                      *(f"benchmarks/mechanisms/{n}.py" for n in ("delta3", "fivebar", "planar_3rrr", "rpr3_box")))


def test_the_rationalized_rewrite_is_an_identity_on_every_mechanism():
    """`rationalized` is offered without an equivalence check at run time (forms.BY_CONSTRUCTION): here
    every rationalized rewrite of every constraint of the bundled, example and suite mechanisms passes
    the full check, symbolically, and the wrist's leg limits (the rewrite's reason to be) are among them."""
    from pathlib import Path

    from generator.model.loader import load_architecture
    from generator.symbolic.forms import _rewrite, equivalence, over_budget

    root = Path(__file__).resolve().parent.parent
    rewritten = []
    for file in RATIONALIZED_FILES:
        arch = load_architecture(root / file if "/" in file else file)
        ranges = {p.symbol: (p.lo, p.hi) for p in arch.design + arch.pose}
        for c in arch.constraints:
            symbols = [s for s in arch.design_symbols + arch.pose_symbols if c.g.has(s)]
            form = None if over_budget(c.g, "rationalized") else _rewrite(c.g, "rationalized", symbols)
            if form is not None:
                assert equivalence(c.g, form, symbols, ranges) == "symbolic", (file, c.name)
                rewritten.append((arch.name, c.name))
    assert {("active_wrist", f"rho{i}_{b}") for i in range(6) for b in ("min", "max")} <= set(rewritten)


def test_floating_point_numbers_are_taken_exactly_by_the_normal_form_and_every_rewrite():
    """A Float in a file is a binary number; the constraint is the function with that exact number. The
    normal form g = lhs - rhs and every generated rewrite are that function at 60 digits (with Floats
    kept, sympy adds coefficients in floating point: 0.3 x - 0.1 x would become 0.2 x, a rewrite of
    sqrt(x + 2y + 3) - sqrt(1e-20 x + 2y + 2) would drop the 1e-20 x of its numerator)."""
    from fractions import Fraction

    from generator.model.loader import load_architecture  # noqa: F401  (the file's path: Architecture here)

    written = {"scaled": (0.3 * x <= 0.1 * x + 1),
               "roots": sp.sqrt(x + 2 * y + 3) - sp.sqrt(sp.Float(1e-20) * x + 2 * y + 2) - 0.5}
    arch = Architecture(name="floats", design={x: (1, 2)}, epsilon={x: 0.1}, pose={y: (0, 1)}, constraints=written)
    exact = {  # the written numbers as the exact rationals of their doubles, by hand
        "scaled": lambda a, b: (a * mpmath.mpf(Fraction(0.3).numerator) / Fraction(0.3).denominator
                                - a * mpmath.mpf(Fraction(0.1).numerator) / Fraction(0.1).denominator - 1),
        "roots": lambda a, b: (mpmath.sqrt(a + 2 * b + 3) - mpmath.sqrt(mpmath.mpf(Fraction(1e-20).numerator)
                                                                          / Fraction(1e-20).denominator * a + 2 * b + 2)
                               - mpmath.mpf(1) / 2)}
    rng = np.random.default_rng(11)
    rewritten = set()
    for c in arch.constraints:
        for form in candidate_forms(arch, c):
            f = sp.lambdify([x, y], form.g, "mpmath")
            rewritten.add((c.name, form.name))
            with mpmath.workdps(60):
                for _ in range(20):
                    a, b = mpmath.mpf(1 + rng.uniform()), mpmath.mpf(rng.uniform())
                    want = exact[c.name](a, b)
                    assert abs(f(a, b) - want) <= mpmath.mpf(10) ** -50 * (1 + abs(want)), (c.name, form.name)
    assert ("roots", "rationalized") in rewritten and ("scaled", "natural") in rewritten
