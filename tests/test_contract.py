"""Contraction (templates/runtime/contract.c) removes no design it should keep.

On random design and pose boxes of small architectures that use every kind of operation, and of the
bundled mechanisms near their boundaries: every design the outer contraction removes violates a
constraint (or is undefined) at every sampled pose of the piece, and every design it keeps outside the
inner hull satisfies every constraint at every sampled pose, corners included; the values are computed
with mpmath at 40 digits from the architecture's sympy expressions, not with the code under test.
"""
from __future__ import annotations

import zlib

import numpy as np
import pytest
import sympy as sp

from conftest import exact_g
from generator import Architecture, load_architecture
from generator.program.schedule import contract_tape
from generator.symbolic.forms import selection

a, b = sp.symbols("a b", real=True)
q = sp.Symbol("q", real=True)

TOYS = {
    "arith": {"c1": a * b + q - 1, "c2": a**2 - b * q <= 2, "c3": (a - b) ** 3 + q / (1 + b**2) <= 0.5},
    "roots": {"c1": sp.sqrt(a + 2) - b * q - 1, "c2": sp.log(b + 3) + a * q <= 1, "c3": (a + 3) ** sp.Rational(1, 3) - 2 * b},
    "trig": {"c1": sp.sin(a + q) - b, "c2": sp.cos(a * b) + q <= 0.5, "c3": sp.atan(a - q) + sp.tan(b / 3) <= 0.2},
    "domains": {"c1": sp.sqrt(1 - a**2 - q**2) - b, "c2": sp.asin(b / 2) + a <= q, "c3": 1 / (a + b) - 3 * q},
    "minmax": {"c1": sp.Max(a, b) - q - 0.5, "c2": sp.Min(a * q, b) + sp.Abs(a - b) <= 1},
    "angles": {"c1": sp.atan2(b, a) - 2 * q, "c2": sp.atan2(a - q, b + sp.Rational(1, 2)) <= 1,
               "c3": sp.cos(sp.atan2(b * q, a)) * a + b <= 0.3},
}


def _toy(name: str) -> Architecture:
    return Architecture(name=f"toy_{name}", design={a: (-2, 2), b: (-1.5, 1.5)}, epsilon={a: 0.1, b: 0.1},
                        pose={q: (-1, 1)}, constraints=TOYS[name])


def _points(lo, hi, rng, count: int) -> np.ndarray:
    """Corners and random points of a box."""
    d = len(lo)
    corners = np.array([[lo[k] if (c >> k) & 1 else hi[k] for k in range(d)] for c in range(2 ** d)])
    return np.unique(np.vstack([corners, lo + rng.uniform(size=(count, d)) * (hi - lo)]), axis=0)


def _check(arch, module, lo, hi, qlo, qhi, rng, samples=40, gradient=False, shave=False, tape=None, poses=12):
    """One box and one pose box: contract with every constraint in the mask (and with their mean-value
    enclosures: `gradient`; shaving the inner remainder, whatever its size: `shave`; on `tape`, a
    ContractTape of arch, rather than the module's own), then check by sampling."""
    nd, nc = len(arch.design), len(arch.constraints)
    mask = np.array([[sum(1 << k for k in range(nc))]], dtype=np.uint64)
    olo, ohi, ilo, ihi, *cuts = module.contract(
        lo[:, None], hi[:, None], np.zeros(1, np.int64), qlo[:, None], qhi[:, None], mask, np.ones(1, bool),
        np.zeros(1, bool), gradient=gradient, shave_below=np.full(nd, np.inf) if shave else None, cuts=shave,
        tape=tape)
    O = (olo[:, 0], ohi[:, 0])
    H = (ilo[:, 0], ihi[:, 0])
    slabs = []  # the slabs shaved off H as infeasible, in the order of the cuts
    if shave:
        rest = [H[0].copy(), H[1].copy()]
        for c, (item, at) in enumerate(zip(cuts[0][:, 0], cuts[1][:, 0])):
            if item < 0:
                continue
            k, side = divmod(c, 2)
            slab = [rest[0].copy(), rest[1].copy()]
            slab[1 - side][k] = at
            rest[side][k] = at
            slabs.append(slab)
    exact = exact_g(arch)
    poses = _points(qlo, qhi, rng, poses)
    strict = np.array([c.strict for c in arch.constraints])
    removed = kept_feasible = 0
    for p in _points(lo, hi, rng, samples):
        inside_o = np.all(O[0] <= p) and np.all(p <= O[1])
        inside_h = np.all(H[0] <= p) and np.all(p <= H[1])
        gs = np.array([exact(np.concatenate([p, pose])) for pose in poses])       # (poses, constraints)
        holds = np.where(strict, gs < 0, gs <= 0) & ~np.isnan(gs)
        in_slab = any(np.all(sl[0] <= p) and np.all(p <= sl[1]) for sl in slabs)
        if not inside_o or in_slab:   # removed as infeasible: at every pose some constraint fails
            removed += 1
            assert np.all(~np.all(holds, axis=1)), f"design {p} removed but feasible at a pose"
        elif not inside_h:  # kept outside the inner hull: proved feasible at every pose
            kept_feasible += 1
            assert np.all(holds), f"design {p} proved feasible but a constraint fails: {gs}"
    return removed, kept_feasible


MODES = {"hc4": {}, "hc4+gradient": {"gradient": True}, "hc4+shave": {"shave": True}}


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize("name", sorted(TOYS))
def test_contraction_removes_no_design_it_should_keep(name, mode, compile_strict):
    arch = _toy(name)
    kw = MODES[mode]
    module = compile_strict(arch, form="natural+gradient") if kw.get("gradient") else compile_strict(arch)
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # (not hash(): salted anew in every process)
    lo0 = np.array([p.lo for p in arch.design])
    hi0 = np.array([p.hi for p in arch.design])
    totals = np.zeros(2, dtype=int)
    for _ in range(25):
        w = (hi0 - lo0) * rng.choice([1.0, 0.4, 0.1])
        lo = lo0 + rng.uniform(size=2) * (hi0 - lo0 - w)
        ql = rng.uniform(-1, 1)
        qw = rng.choice([0.0, 0.0, 0.05, 0.5]) * (1 - ql)
        totals += _check(arch, module, lo, lo + w, np.array([ql]), np.array([ql + qw]), rng, **kw)
    assert totals.sum() > 0, "the contraction decided nothing: the test would not see an unsound operator"


UNARY = (lambda x: -x, sp.sqrt, sp.exp, sp.log, sp.sin, sp.cos, sp.tan, sp.asin, sp.acos, sp.atan, sp.Abs,
         lambda x: x**2, lambda x: x**3, lambda x: 1 / x, lambda x: x ** sp.Rational(1, 3), lambda x: x**-2)
BINARY = (lambda x, y: x + y, lambda x, y: x - y, lambda x, y: x * y, lambda x, y: x / y, sp.Min, sp.Max,
          sp.atan2)  # (x**y with y variable is refused by the lowering)


def _random_expr(rng, depth: int):
    """A random expression of a, b and q from every primitive of the runtime (seeded: reproducible)."""
    if depth == 0 or rng.random() < 0.2:
        return [a, b, q, a, b, q, sp.Rational(int(rng.integers(-3, 4)), int(rng.integers(1, 4)))][rng.integers(7)]
    try:
        if rng.random() < 0.45:
            e = UNARY[rng.integers(len(UNARY))](_random_expr(rng, depth - 1))
        else:
            e = BINARY[rng.integers(len(BINARY))](_random_expr(rng, depth - 1), _random_expr(rng, depth - 1))
    except (ValueError, TypeError, ZeroDivisionError):  # (sympy refuses, e.g. Min of a complex constant)
        return q
    return e if not e.is_number or e.is_extended_real else q  # (a complex or undefined constant: a leaf instead)


def test_contraction_of_random_constraints_removes_no_design_it_should_keep(compile_strict):
    """Random constraints (random expression trees of depth 3 over every primitive, one to three a
    problem, 60 problems) whose boundaries pass through the boxes: each g_k <= g_k(p0, q0) at a random
    design p0 and pose q0 (rounded), contracted through its tape (HC4, and shaving) on design boxes
    around p0 and pose boxes around q0, checked at 40 digits as above. The tape runs in the fixed C of
    any module."""
    from generator.errors import ArchitectureError

    module = compile_strict(_toy("arith"))  # (its runtime runs any tape of two design and one pose parameter)
    rng = np.random.default_rng(2026)
    lo0, hi0 = np.array([-2.0, -1.5]), np.array([2.0, 1.5])
    totals, problems = np.zeros(2, dtype=int), 0
    while problems < 60:
        gs = [_random_expr(rng, 3) for _ in range(int(rng.integers(1, 4)))]
        if any(not (g.free_symbols & {a, b, q}) or g.has(sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I) for g in gs):
            continue
        p0, q0 = lo0 + rng.uniform(size=2) * (hi0 - lo0), rng.uniform(-1, 1)
        try:
            values = exact_g(Architecture(name="toy_at", design={a: (-2, 2), b: (-1.5, 1.5)},
                                          epsilon={a: 0.1, b: 0.1}, pose={q: (-1, 1)},
                                          constraints={f"c{k}": g <= 0 for k, g in enumerate(gs)}))(np.r_[p0, q0])
            if not np.all(np.isfinite(values)) or np.any(np.abs(values) > 1e6):
                continue  # (undefined there: no boundary through p0)
            arch = Architecture(name="toy_random", design={a: (-2, 2), b: (-1.5, 1.5)}, epsilon={a: 0.1, b: 0.1},
                                pose={q: (-1, 1)},
                                constraints={f"c{k}": g <= sp.Rational(round(v * 64), 64)
                                             for k, (g, v) in enumerate(zip(gs, values))})
            tape = contract_tape(arch, selection(arch, "natural"))
        except ArchitectureError:
            continue  # (a constraint the file format refuses: not this test's subject)
        problems += 1
        for shave in (False, True):
            w = (hi0 - lo0) * rng.choice([0.2, 0.05])
            lo = np.clip(p0 - rng.uniform(size=2) * w, lo0, hi0 - w)
            qw = rng.choice([0.0, 0.05, 0.3])
            ql = float(np.clip(q0 - rng.uniform() * qw, -1, 1 - qw))
            totals += _check(arch, module, lo, lo + w, np.array([ql]), np.array([ql + qw]), rng, samples=12,
                             shave=shave, tape=tape, poses=6)
    assert totals.min() > 100, f"removed / proved feasible: {totals}: too few to see an unsound operator"


def test_shaving_proves_more_designs_feasible_and_infeasible(compile_strict):
    """On the toys' boxes, shaving the remainder proves designs feasible that the inner contraction of the
    whole remainder leaves unknown, and infeasible that the outer contraction leaves (the sampled check
    above holds them to it)."""
    gained = removed = 0
    for name in sorted(TOYS):
        arch = _toy(name)
        module = compile_strict(arch)
        lo0 = np.array([p.lo for p in arch.design])
        hi0 = np.array([p.hi for p in arch.design])
        counts = []
        for shave in (False, True):
            rng = np.random.default_rng(7)
            total = np.zeros(2, dtype=int)
            for _ in range(25):
                w = (hi0 - lo0) * rng.choice([1.0, 0.4, 0.1])
                lo = lo0 + rng.uniform(size=2) * (hi0 - lo0 - w)
                ql = rng.uniform(-1, 1)
                total += np.array(_check(arch, module, lo, lo + w, np.array([ql]), np.array([ql]), rng, shave=shave))
            counts.append(total)
        assert np.all(counts[1] >= counts[0]), name
        removed += counts[1][0] - counts[0][0]
        gained += counts[1][1] - counts[0][1]
    assert gained > 20 and removed > 100, (gained, removed)  # measured: 36 and 213 sampled designs


def test_a_simple_boundary_is_contracted_exactly(compile_strict):
    """a + b <= 1 with b = 0 fixed by a narrow range: the box a in [0, 2] splits at a = 1."""
    arch = Architecture(name="toy_split", design={a: (0, 2), b: (0, 1)}, epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)},
                        constraints={"c": a + b * q <= 1})
    module = compile_strict(arch)
    olo, ohi, ilo, ihi = module.contract(np.array([[0.0], [0.0]]), np.array([[2.0], [0.0]]),
                                         np.zeros(1, np.int64), np.array([[0.0]]), np.array([[1.0]]),
                                         np.ones((1, 1), np.uint64), np.ones(1, bool), np.zeros(1, bool))
    assert olo[0, 0] == 0.0 and 1.0 <= ohi[0, 0] < 1.0 + 1e-12   # a > 1 violates at every pose
    assert ilo[0, 0] <= 1.0 and ilo[0, 0] > 1.0 - 1e-12          # a < 1 holds at every pose
    assert ihi[0, 0] == ohi[0, 0]


@pytest.mark.parametrize("name,gradient", [("active_wrist", False), ("planar_3rpr", False), ("gough_stewart", False),
                                           ("active_wrist", True), ("planar_3rpr", True)])
def test_contraction_of_the_bundled_mechanisms_near_their_boundary(name, gradient, compile_strict):
    arch = load_architecture(name)
    module = compile_strict(arch, form="natural+gradient") if gradient else compile_strict(arch)
    rng = np.random.default_rng(11)
    lo0 = np.array([p.lo for p in arch.design])
    hi0 = np.array([p.hi for p in arch.design])
    eps = np.array([p.epsilon for p in arch.design])
    nd = len(lo0)
    checkpoints = [np.array([(lo + hi) / 2 for lo, hi in zip(c.lo, c.hi)]) for c in arch.checkpoints]
    totals, tried = np.zeros(2, dtype=int), 0
    for _ in range(3000):
        if tried == 6:
            break
        w = eps * rng.choice([1.0, 2.0, 4.0])
        lo = lo0 + rng.uniform(size=nd) * (hi0 - lo0 - w)
        pose = checkpoints[rng.integers(len(checkpoints))]
        ev = module.evaluate(lo, lo + w, pose, pose)
        if ev.pair[0] != 0:
            continue  # decided already: contraction is for the undecided boxes
        tried += 1
        totals += _check(arch, module, lo, lo + w, pose, pose, rng, samples=20, gradient=gradient)
    assert tried == 6, f"only {tried} undecided boxes found"
    assert totals.sum() > 0


def test_the_module_carries_its_own_tape(compile_strict):
    """The tape generated into the module (<name>_contract.c) is the one Python makes from the sympy file:
    the same contraction, bit for bit, on random boxes of the planar 3-RPR."""
    arch = load_architecture("planar_3rpr")
    module = compile_strict(arch)
    rng = np.random.default_rng(5)
    lo0 = np.array([p.lo for p in arch.design])
    hi0 = np.array([p.hi for p in arch.design])
    m, n = 40, 80
    lo = lo0[:, None] + rng.uniform(size=(len(lo0), m)) * (hi0 - lo0)[:, None] * 0.9
    hi = lo + (hi0 - lo0)[:, None] * 0.05
    owner = np.sort(rng.integers(0, m, n))
    cp = np.array([[(l + h) / 2 for l, h in zip(c.lo, c.hi)] for c in arch.checkpoints])
    q = cp[rng.integers(0, len(cp), n)].T
    mask = np.full((1, n), (1 << len(arch.constraints)) - 1, dtype=np.uint64)
    args = (lo, hi, owner, q, q, mask, np.ones(n, bool), np.zeros(n, bool))
    own = module.contract(*args)
    made = module.contract(*args, tape=contract_tape(arch, selection(arch, "natural")))
    for x, y in zip(own, made):
        assert np.array_equal(x, y)
    assert np.any(np.isfinite(own[0]) & (own[1] - own[0] < hi[:, owner] - lo[:, owner])), "nothing contracted"


def test_atan2_is_generated_and_encloses_the_exact_angle(compile_strict):
    """atan2 in a constraint: compiled, and its enclosures contain the 40-digit values, on boxes across
    the branch cut (a < 0, b around 0), around the origin and elsewhere."""
    arch = _toy("angles")
    module = compile_strict(arch)
    exact = exact_g(arch)
    rng = np.random.default_rng(9)
    cases = [((-1.5, -0.2), (-0.3, 0.3)), ((-0.5, 0.5), (-0.5, 0.5)), ((0.2, 1.8), (-1.4, 1.4)), ((-2, 2), (-1.5, 1.5))]
    for (alo, ahi), (blo, bhi) in cases:
        for _ in range(5):
            wa, wb = rng.uniform(0.01, 1) * (ahi - alo), rng.uniform(0.01, 1) * (bhi - blo)
            la, lb = rng.uniform(alo, ahi - wa), rng.uniform(blo, bhi - wb)
            lq = rng.uniform(-1, 0.9)
            lo, hi = np.array([la, lb, lq]), np.array([la + wa, lb + wb, lq + 0.1])
            ev = module.evaluate(lo[:2], hi[:2], lo[2:], hi[2:], refine_all=True)
            for p in _points(lo, hi, rng, 30):
                g = exact(p)
                ok = np.isnan(g) | ((ev.lo[0] <= g) & (g <= ev.hi[0])) | np.isnan(ev.lo[0])
                assert np.all(ok), (p, g, ev.lo[0], ev.hi[0])


def test_the_gradient_step_decides_what_hc4_leaves_on_the_wrist(compile_strict):
    """Near the wrist's boundary, at epsilon, the mean-value enclosures decide designs that forward-backward
    propagation alone leaves unknown (its parameters occur many times in each leg), and never undo what it
    decides."""
    arch = load_architecture("active_wrist")
    module = compile_strict(arch, form="natural+gradient")
    rng = np.random.default_rng(4)
    lo0 = np.array([p.lo for p in arch.design])
    hi0 = np.array([p.hi for p in arch.design])
    eps = np.array([p.epsilon for p in arch.design])
    cp = np.array([[(lo + hi) / 2 for lo, hi in zip(c.lo, c.hi)] for c in arch.checkpoints])
    m = 400
    lo = (lo0[:, None] + rng.uniform(size=(len(lo0), m)) * (hi0 - lo0 - eps)[:, None])
    hi = lo + eps[:, None]
    q = cp[rng.integers(0, len(cp), m)].T
    ev = module.evaluate(lo.T, hi.T, q.T, q.T)
    keep = np.flatnonzero(ev.pair == 0)  # undecided pairs
    assert len(keep) > 20
    args = (lo[:, keep], hi[:, keep], np.arange(len(keep)), q[:, keep], q[:, keep],
            np.full((1, len(keep)), (1 << len(arch.constraints)) - 1, dtype=np.uint64),
            np.ones(len(keep), bool), np.zeros(len(keep), np.uint8))
    plain, with_gradient = module.contract(*args), module.contract(*args, gradient=True)

    def unknown(ilo, ihi):  # the volume share left unknown (the inner hull), per box
        return np.prod(np.clip(ihi - ilo, 0, None), axis=0) / np.prod(hi[:, keep] - lo[:, keep], axis=0)

    def outer(olo, ohi):
        return np.prod(np.clip(ohi - olo, 0, None), axis=0) / np.prod(hi[:, keep] - lo[:, keep], axis=0)

    # the outer box: the gradient step narrows what propagation left
    assert np.all(with_gradient[0] >= plain[0]) and np.all(with_gradient[1] <= plain[1])
    # measured with this seed: 3% less kept by the outer box, 26% less left unknown
    assert np.sum(outer(*with_gradient[:2])) < 0.99 * np.sum(outer(*plain[:2]))
    assert np.sum(unknown(*with_gradient[2:])) < 0.85 * np.sum(unknown(*plain[2:]))


@pytest.mark.parametrize("name", sorted(TOYS) + ["active_wrist"])
def test_skipping_the_operators_that_cannot_narrow_changes_nothing(name, module_cache):
    """The backward pass skips an everywhere-defined operation whose result no user narrowed (contract.c
    ct_unchanged): on random boxes, with the gradient step and shaving, the contraction is bit for bit the
    one of a build that runs every backward operator (-DCT_FULL_BACKWARD), and it does contract."""
    from conftest import STRICT_CFLAGS
    from generator import compile_architecture

    arch = _toy(name) if name in TOYS else load_architecture(name)
    fast, full = (compile_architecture(arch, cache_dir=module_cache, extra_cflags=STRICT_CFLAGS + flags,
                                       form="natural+gradient") for flags in ((), ("-DCT_FULL_BACKWARD",)))
    rng = np.random.default_rng(3)
    lo0 = np.array([p.lo for p in arch.design])
    hi0 = np.array([p.hi for p in arch.design])
    nd, m = len(lo0), 300
    width = (hi0 - lo0)[:, None] * rng.choice([0.5, 0.1, 0.02], size=m)
    lo = lo0[:, None] + rng.uniform(size=(nd, m)) * (hi0[:, None] - lo0[:, None] - width)
    pose_lo = np.array([p.lo for p in arch.pose])
    pose_hi = np.array([p.hi for p in arch.pose])
    qlo = pose_lo[:, None] + rng.uniform(size=(len(pose_lo), m)) * (pose_hi - pose_lo)[:, None] * 0.9
    qhi = qlo + (pose_hi - pose_lo)[:, None] * rng.choice([0.0, 0.01, 0.1], size=m)
    mask = np.full((1, m), (1 << len(arch.constraints)) - 1, dtype=np.uint64)
    args = (lo, lo + width, np.arange(m), qlo, qhi, mask, np.ones(m, bool), np.zeros(m, np.uint8))
    for kw in ({}, {"gradient": True}, {"gradient": True, "shave_below": np.full(nd, np.inf), "cuts": True}):
        ours, theirs = fast.contract(*args, **kw), full.contract(*args, **kw)
        for x, y in zip(ours, theirs):
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), kw
    olo, ohi = ours[0], ours[1]
    assert np.any(~np.isfinite(olo[0]) | np.any(ohi - olo < width, axis=0)), "nothing contracted"


def test_a_monotone_constraint_is_cut_at_its_root(module_cache):
    """a^2 + a + b q <= 2, b in [0, 1/2], at the pose q = 1: g grows with a, and a occurs twice, which
    forward-backward propagation and the mean-value form both leave loose. The monotonicity step (contract.c
    cg_mono) cuts a at g's root on the faces: the designs with a > 1 violate whatever b (outer), those with
    a < (sqrt(7) - 1) / 2 satisfy whatever b (inner). A build without it (-DCG_MONO_ROUNDS=0) stays loose."""
    from conftest import STRICT_CFLAGS
    from generator import compile_architecture

    arch = Architecture(name="toy_monotone", design={a: (0, 2), b: (0, 0.5)}, epsilon={a: 0.1, b: 0.1},
                        pose={q: (0, 1)}, constraints={"c": a**2 + a + b * q <= 2})
    args = (np.array([[0.0], [0.0]]), np.array([[2.0], [0.5]]), np.zeros(1, np.int64), np.array([[1.0]]),
            np.array([[1.0]]), np.ones((1, 1), np.uint64), np.ones(1, bool), np.zeros(1, np.uint8))
    cut, loose = (compile_architecture(arch, cache_dir=module_cache, extra_cflags=STRICT_CFLAGS + flags,
                                       form="natural+gradient").contract(*args, gradient=True)
                  for flags in ((), ("-DCG_MONO_ROUNDS=0",)))
    inner_root = (np.sqrt(7.0) - 1) / 2
    olo, ohi, ilo, ihi = (x[:, 0] for x in cut)
    assert 1.0 <= ohi[0] < 1.001 and olo[0] == 0.0      # a > 1 violates at the pose (measured 1.00042)
    assert 0.82 < ilo[0] <= inner_root                  # a below the root holds (measured 0.82250, root 0.82288)
    assert loose[1][0, 0] > 1.4 and loose[2][0, 0] < 0.79  # (measured 1.41421 and 0.78361)



# Constraints monotone in a design parameter over their boxes, the parameter occurring more than once
# (which propagation and the mean-value form leave loose): increasing and decreasing ones, in a and in b.
MONOTONE = {
    "quadratic": (a**2 + a + b * q <= 2, ((0, 2), (0, 0.5))),
    "cubic": (a**3 + a * b + q - 1 <= 0, ((0, 2), (0, 1))),
    "root": (sp.sqrt(a + 1) * a + b * q <= 2, ((0, 3), (0, 1))),
    "trig": (a + sp.sin(a) / 2 + b * q <= 1.5, ((0, 3), (0, 1))),
    "decreasing": (2 - a**2 - a * b + q <= 0, ((0, 2), (0, 1))),
    "in_b": (b**3 + 2 * b - a * q <= 1, ((0, 1), (0, 2))),
}


def _beyond(lo, hi, base_lo, base_hi, rng) -> list[np.ndarray]:
    """Designs of the box `base` outside the box [lo, hi] inside it (nd intervals each; [lo, hi] may be
    empty: then random designs of base), next to each face of [lo, hi] that base passes: the double
    beyond the face, and points at fractions 2^-40 to 1/2 of the way to base's face (the other coordinates
    random in base)."""
    nd = len(base_lo)
    if np.any(lo > hi):
        return [base_lo + rng.uniform(size=nd) * (base_hi - base_lo) for _ in range(20)]
    fractions = (2.0**-40, 1e-9, 1e-6, 1e-3, 0.05, 0.5)
    out = []
    for k in range(nd):
        for face, far in ((hi[k], base_hi[k]), (lo[k], base_lo[k])):
            if face == far:
                continue
            for x in [np.nextafter(face, far)] + [face + t * (far - face) for t in fractions]:
                for _ in range(2):
                    p = base_lo + rng.uniform(size=nd) * (base_hi - base_lo)
                    p[k] = x
                    out.append(p)
    return out


@pytest.mark.parametrize("name", sorted(MONOTONE))
def test_the_monotone_cut_removes_and_proves_only_what_it_should(name, module_cache):
    """The monotonicity step (contract.c cg_mono), sampled: random design boxes and pose boxes of
    constraints monotone in a design parameter, contracted with the gradient step, by a build with the
    step and one without it (-DCG_MONO_ROUNDS=0). The designs the step removes (in the box the build
    without it keeps, outside the one the step leaves; the double beyond each cut face and points at
    fractions of the way from it) violate the constraint at every sampled pose of the pose box, and the
    designs it proves feasible (in the inner hull without it, outside the one with it) satisfy it at
    every sampled pose, at 40 digits. The step cuts on both sides in many boxes (counted), so that a cut
    moved past the root fails."""
    from conftest import STRICT_CFLAGS
    from generator import compile_architecture

    g, (ra, rb) = MONOTONE[name]
    arch = Architecture(name=f"mono_{name}", design={a: ra, b: rb}, epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)},
                        constraints={"c": g})
    cut, plain = (compile_architecture(arch, cache_dir=module_cache, extra_cflags=STRICT_CFLAGS + flags,
                                       form="natural+gradient") for flags in ((), ("-DCG_MONO_ROUNDS=0",)))
    exact = exact_g(arch)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    lo0 = np.array([float(p.lo) for p in arch.design])
    hi0 = np.array([float(p.hi) for p in arch.design])
    m = 40
    width = (hi0 - lo0)[:, None] * rng.choice([1.0, 0.5, 0.2, 0.05], size=m)
    lo = lo0[:, None] + rng.uniform(size=(2, m)) * (hi0[:, None] - lo0[:, None] - width)
    qlo = rng.uniform(size=(1, m)) * 0.9
    qhi = qlo + rng.choice([0.0, 0.0, 0.01, 0.1], size=(1, m))
    args = (lo, lo + width, np.arange(m), qlo, qhi, np.ones((1, m), np.uint64), np.ones(m, bool),
            np.zeros(m, np.uint8))
    with_step, without = cut.contract(*args, gradient=True), plain.contract(*args, gradient=True)
    counts = [0, 0]  # boxes where the step removed designs, proved designs feasible
    checked = [0, 0]
    for i in range(m):
        poses = np.unique(np.r_[qlo[0, i], qhi[0, i], qlo[0, i] + rng.uniform(size=3) * (qhi[0, i] - qlo[0, i])])
        O, H = ((with_step[k][:, i], with_step[k + 1][:, i]) for k in (0, 2))  # the outer box, the inner hull
        for side in (0, 1):  # the step's outer box against the one without it, then its inner hull
            step = (with_step[2 * side][:, i], with_step[2 * side + 1][:, i])
            base = (without[2 * side][:, i], without[2 * side + 1][:, i])
            if np.any(base[0] > base[1]) or (np.array_equal(step[0], base[0]) and np.array_equal(step[1], base[1])):
                continue
            counts[side] += 1
            for p in _beyond(*step, *base, rng):
                removed = not np.all((O[0] <= p) & (p <= O[1]))
                if not removed and np.all((H[0] <= p) & (p <= H[1])):
                    continue  # undecided
                gs = np.array([exact(np.r_[p, s])[0] for s in poses])
                checked[removed] += 1
                if removed:
                    assert np.all(gs > 0), f"{name}: design {p} removed by the monotone step, satisfied at a pose: {gs}"
                else:
                    assert np.all(gs <= 0), f"{name}: design {p} proved feasible by the monotone step, violated: {gs}"
    assert min(counts) >= 10 and min(checked) >= 50, (counts, checked)  # (measured: 17 boxes, 84 designs at least)
