"""Solving with contraction (kernel/contraction.py): the paving still accounts for the allowed box, what
it proves is true at 40 digits (feasible designs satisfy every constraint at every check point,
infeasible ones violate one at their recorded witness pose), it never disagrees with the uncontracted
solve, and interrupted, resumed and parallel runs give the same boxes."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from conftest import exact_g
from generator import Architecture, load_architecture
from generator.pipeline import obtain_module
from kernel.contraction import module_form, parse
from kernel.errors import SolveError
from kernel.session import Options, solve
from kernel.solver import Features

CONTRACT = ("outer", "inner", "witness")


@pytest.fixture(scope="module")
def modules():
    return {form: obtain_module("planar_3rpr", form).module for form in ("natural", "natural+gradient")}


# (module form, contractors): propagation alone, with the gradient step (its derivative programs), and
# with shaving too
RUNS = {"hc4": ("natural", CONTRACT), "hc4+gradient": ("natural+gradient", CONTRACT + ("gradient",)),
        "hc4+gradient+shave": ("natural+gradient", CONTRACT + ("gradient", "shave"))}


@pytest.fixture(scope="module", params=sorted(RUNS))
def planar(request, modules):
    """(architecture, module, contractors) of one RUNS entry."""
    form, contract = RUNS[request.param]
    return load_architecture("planar_3rpr"), modules[form], contract


def _run(module, contract=CONTRACT, **kw):
    return solve(module, Options(poses="points", features=Features(contract=contract), **kw))


def _rows(outcome, category):
    lo, hi = outcome.solver.paving.boxes(category)
    both = np.hstack([lo, hi])
    return both[np.lexsort(both.T[::-1])]


def _inside(points, lo, hi):
    """(n, boxes) whether each point lies in each box."""
    return np.all((lo[None] <= points[:, None]) & (points[:, None] <= hi[None]), axis=2)


def _fails_at_witness(module, strict, g) -> bool:
    """Whether the constraint values g at (design, witness pose) prove the design infeasible: the pose lies
    in the workspace (every pose-only constraint holds there) and another constraint fails (or is
    undefined) at it."""
    pose_only = np.array([c["kind"] == "pose" for c in module.meta["constraints"]])
    fails = np.isnan(g) | np.where(strict, g >= 0, g > 0)
    return bool(not np.any(fails & pose_only) and np.any(fails & ~pose_only))


def _verdicts(outcome, points):
    """(in a feasible box, in an infeasible box) for each point (designs, rows)."""
    return tuple(_inside(points, *outcome.solver.paving.boxes(c)).any(axis=1) for c in ("feasible", "infeasible"))


def test_contraction_accounts_for_the_whole_box_and_decides_more(planar):
    arch, module, contract = planar
    plain = _run(module, ())
    contracted = _run(module, contract)
    total = float(np.prod(np.array(contracted.meta["apb_hi"]) - contracted.meta["apb_lo"]))
    v = contracted.meta["volumes"]
    assert abs(sum(v[c] for c in ("feasible", "neglected", "infeasible", "pending")) - total) <= 1e-9 * total
    assert v["neglected"] < plain.meta["volumes"]["neglected"]
    assert contracted.meta["contract"] == "+".join(contract) and plain.meta["contract"] == "none"
    assert contracted.meta["stats"]["contracted"] > 0


def test_what_contraction_proves_holds_at_40_digits(planar):
    arch, module, contract = planar
    out = _run(module, contract)
    exact = exact_g(arch)
    at = (lambda design, pose: exact(np.concatenate([design, pose])))
    strict = np.array([c.strict for c in arch.constraints])
    points = [np.array([(lo + hi) / 2 for lo, hi in zip(c.lo, c.hi)]) for c in arch.checkpoints]
    rng = np.random.default_rng(3)
    lo, hi = out.solver.paving.boxes("feasible")
    for k in rng.choice(len(lo), size=min(40, len(lo)), replace=False):
        corner = np.where(rng.integers(0, 2, lo.shape[1]) == 1, hi[k], lo[k])
        for design in (corner, lo[k] + rng.uniform(size=lo.shape[1]) * (hi[k] - lo[k])):
            for pose in points:
                g = at(design, pose)
                assert np.all(np.where(strict, g < 0, g <= 0)), f"design {design} certified but fails at {pose}"
    xlo, xhi = out.solver.paving.boxes("infeasible")
    wlo, whi = out.solver.paving.witnesses()
    witnessed = np.flatnonzero(~np.isnan(wlo[:, 0]))
    assert len(witnessed) > 0, "no infeasible part was proved by contraction"
    for k in rng.choice(witnessed, size=min(60, len(witnessed)), replace=False):
        design = xlo[k] + rng.uniform(size=xlo.shape[1]) * (xhi[k] - xlo[k])
        pose = wlo[k] + rng.uniform(size=wlo.shape[1]) * (whi[k] - wlo[k])  # every pose of it is a witness
        g = at(design, pose)
        assert _fails_at_witness(module, strict, g), f"design {design}: not proved infeasible at its witness {pose}"


def test_contracted_and_plain_solves_never_disagree(planar):
    arch, module, contract = planar
    a, b = _run(module, contract), _run(module, ())
    rng = np.random.default_rng(8)
    lo0, hi0 = np.array(a.meta["apb_lo"]), np.array(a.meta["apb_hi"])
    points = lo0 + rng.uniform(size=(1000, len(lo0))) * (hi0 - lo0)
    (fa, ia), (fb, ib) = _verdicts(a, points), _verdicts(b, points)
    assert not np.any(fa & ib) and not np.any(ia & fb)
    assert fa.sum() >= fb.sum() and ia.sum() >= ib.sum()


def test_interrupted_resumed_and_parallel_runs_give_the_same_boxes(planar, tmp_path):
    arch, module, contract = planar
    whole = _run(module, contract)
    ck = tmp_path / "ck.npz"
    first = _run(module, contract, max_boxes=2000, checkpoint=ck)
    assert not first.complete
    resumed = _run(module, contract, resume=ck)
    parallel = _run(module, contract, jobs=2)
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(resumed, c), _rows(whole, c)), c
        assert np.array_equal(_rows(parallel, c), _rows(whole, c)), c


def test_contractor_names_are_checked():
    assert parse("none") == () and parse("inner+outer") == ("outer", "inner")
    assert parse("gradient+inner") == ("inner", "gradient")
    assert parse("counterexample+outer") == ("outer", "counterexample")
    assert parse("shave+inner+outer") == ("outer", "inner", "shave")
    assert parse("vertex+outer") == ("outer", "vertex")
    for bad in ("hc4", "outer+", "witness", "counterexample+inner", "gradient", "", "outer+shave", "inner+vertex"):
        with pytest.raises(SolveError, match="--contract"):
            parse(bad)


def test_the_gradient_step_brings_its_derivative_programs(modules):
    """--contract ...+gradient solves with the form's derivative programs (FORM+gradient, built for it when
    the form has none); they do not change the evaluation: the plain paving is the natural one, box for
    box. Without them the solver says what to do."""
    assert module_form("natural", ("outer", "inner", "gradient")) == "natural+gradient"
    assert module_form("rationalized", ("inner", "gradient")) == "rationalized+gradient"
    assert module_form("rationalized+best", ("inner", "gradient")) == "rationalized+best"
    assert module_form("natural", ("outer", "inner")) == "natural"
    plain, programs = _run(modules["natural"], ()), _run(modules["natural+gradient"], ())
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(plain, c), _rows(programs, c)), c
    with pytest.raises(SolveError, match="derivative"):
        _run(modules["natural"], ("outer", "gradient"))


def test_the_intersection_of_contracted_pavings_is_exact():
    """--vpb intersection on contracted pavings (boxes are parts of cells): the volumes add up, and no
    design is feasible in the intersection where a single-requirement solve calls it infeasible, or the
    reverse of the plain intersection."""
    from kernel.vpb import solve_valid

    module = obtain_module("active_wrist").module
    opts = dict(poses="points", eps_scale=4.0, require="strokes,assembly")
    a = solve_valid(module, Options(**opts, features=Features(contract=CONTRACT)), "intersection")
    b = solve_valid(module, Options(**opts), "intersection")
    v = a.meta["volumes"]
    total = float(np.prod(np.array(a.meta["apb_hi"]) - a.meta["apb_lo"]))
    assert abs(sum(v.values()) - total) <= 1e-9 * total
    assert v["neglected"] < b.meta["volumes"]["neglected"]
    rng = np.random.default_rng(2)
    lo0, hi0 = np.array(a.meta["apb_lo"]), np.array(a.meta["apb_hi"])
    points = lo0 + rng.uniform(size=(1500, 6)) * (hi0 - lo0)
    (fa, ia), (fb, ib) = _verdicts(a, points), _verdicts(b, points)
    assert not np.any(fa & ib) and not np.any(ia & fb) and fa.sum() >= fb.sum()
    simultaneous = solve_valid(module, Options(**opts, features=Features(contract=CONTRACT)), "simultaneous")
    fs = _inside(points, *simultaneous.solver.paving.boxes("feasible")).any(axis=1)
    assert not np.any(fa & _inside(points, *simultaneous.solver.paving.boxes("infeasible")).any(axis=1))
    assert not np.any(fs & ia)


def test_refining_a_contracted_paving_keeps_its_account(planar, tmp_path):
    """--refine of a contracted results file: its neglected parts (not cells) are solved again at a finer
    epsilon, the volumes still add up, and nothing proved before is contradicted."""
    from kernel.files import write_results

    arch, module, contract = planar
    coarse = _run(module, contract, eps_scale=2.0)
    path = write_results(coarse, tmp_path / "coarse.npz")
    fine = _run(module, contract, eps_scale=0.5, refine=path)
    total = float(np.prod(np.array(fine.meta["apb_hi"]) - fine.meta["apb_lo"]))
    v, vc = fine.meta["volumes"], coarse.meta["volumes"]
    assert abs(sum(v.values()) - total) <= 1e-9 * total
    assert v["neglected"] < vc["neglected"] and v["feasible"] >= vc["feasible"]
    rng = np.random.default_rng(4)
    lo0, hi0 = np.array(fine.meta["apb_lo"]), np.array(fine.meta["apb_hi"])
    points = lo0 + rng.uniform(size=(1000, len(lo0))) * (hi0 - lo0)
    f = _inside(points, *fine.solver.paving.boxes("feasible")).any(axis=1)
    i = _inside(points, *fine.solver.paving.boxes("infeasible")).any(axis=1)
    assert not np.any(f & _inside(points, *coarse.solver.paving.boxes("infeasible")).any(axis=1))
    assert not np.any(i & _inside(points, *coarse.solver.paving.boxes("feasible")).any(axis=1))
    assert fine.solver.paving.nodes("feasible") is not None


def test_the_counterexample_search_keeps_inside_and_never_finds_worse(modules):
    """The searched point of each piece lies in it (in the pose set's own parameters: poses on the box, a
    lambda on the segments), and the box's centre design violates there at least as much as at the
    piece's centre (where `witness` tries it)."""
    from kernel.contraction import Contractor
    from kernel.poses import PoseSet

    module = modules["natural"]
    rng = np.random.default_rng(4)
    meta = module.meta
    dlo0, dhi0 = (np.array([p[k] for p in meta["design"]]) for k in ("lo", "hi"))
    n = 400
    dw = (dhi0 - dlo0) / 16
    lo = (dlo0 + rng.uniform(size=(n, len(dlo0))) * (dhi0 - dlo0 - dw)).T
    hi = lo + dw[:, None]
    mask = np.full((1, n), np.uint64((1 << module.n_constraints) - 1))
    for kind in ("box", "segments"):
        poses = PoseSet(kind, meta)
        lo0, width = (poses.q_lo, poses.q_hi - poses.q_lo) if kind == "box" else (np.zeros(1), np.ones(1))
        w = width * rng.uniform(0.05, 0.5, size=(n, len(width)))
        plo = (lo0 + rng.uniform(size=(n, len(width))) * (width - w)).T
        phi = plo + w.T
        ids = rng.integers(0, max(1, len(poses.segments)), n) if kind == "segments" else np.zeros(n, np.int64)
        contractor = Contractor(module, ("outer", "counterexample"), 1, poses=poses, members=lambda *a, **k: None)
        found = contractor.counterexamples(lo, hi, np.arange(n), plo, phi, ids, mask)
        assert np.all((plo <= found) & (found <= phi)), kind
        centre_design = ((lo + hi) / 2).T
        worst = (lambda p: np.nanmax(module.point(centre_design, poses.at(p, ids)), axis=1))
        at_found, at_centre = worst(found), worst((plo + phi) / 2)
        assert np.all(at_found >= at_centre) and np.mean(at_found > at_centre) > 0.5, kind


def _a_pose_of_the_set(kind, arch, wlo, whi):
    """A pose of the pose set `kind` of the planar 3-RPR inside the witness pose box [wlo, whi] (to
    rounding), or None: on the segments a point of a segment (the part of it inside the box, widened by
    rounding), at the check points a check point, on the box the box's centre if the workspace disc
    holds at its corners (40 digits; a witness that is a point is its own corner)."""
    points = np.array([[float(v) for v in c.exact] for c in arch.checkpoints])
    tol = 1e-12 * (1 + np.abs(points).max())
    if kind == "points":
        at = [p for p in points if np.all((wlo - tol <= p) & (p <= whi + tol))]
        return at[0] if at else None
    if kind == "box":
        exact = exact_g(arch)
        pose_only = np.array([c.kind == "pose" for c in arch.constraints])
        corners = np.unique([np.where(np.array(bits) == 1, whi, wlo) for bits in np.ndindex(*(2,) * len(wlo))], axis=0)
        for q in [*corners, (wlo + whi) / 2][-9:]:  # (a point witness is its own corner and centre)
            if np.any(exact(np.r_[np.zeros(len(arch.design)) + 100, q])[pose_only] > 0):
                return None
        return (wlo + whi) / 2
    from itertools import combinations
    for a, b in combinations(range(len(points)), 2):
        m1, d = points[a], points[b] - points[a]
        # lambda in [0, 1] with wlo <= m1 + lambda d <= whi (to rounding), coordinate by coordinate
        lam_lo, lam_hi = 0.0, 1.0
        for k in range(len(d)):
            if abs(d[k]) <= tol:
                if not wlo[k] - tol <= m1[k] <= whi[k] + tol:
                    lam_lo, lam_hi = 1.0, 0.0
                continue
            t = sorted(((wlo[k] - tol - m1[k]) / d[k], (whi[k] + tol - m1[k]) / d[k]))
            lam_lo, lam_hi = max(lam_lo, t[0]), min(lam_hi, t[1])
        if lam_lo <= lam_hi:
            lam = (lam_lo + lam_hi) / 2
            return m1 + lam * d
    return None


# (the check points have no witness poses of their own: each piece is a point; on the box the centre
# goes through the same rule, Workspace.members, as the searched point and the corners)
WITNESS_RUNS = [("points", ("outer", "inner")),
                ("segments", ("outer", "inner")), ("segments", ("outer", "inner", "witness")),
                ("segments", ("outer", "inner", "counterexample")), ("segments", ("outer", "inner", "vertex")),
                ("segments", ("outer", "inner", "gradient", "shave")),
                ("box", ("outer", "inner", "counterexample")), ("box", ("outer", "inner", "vertex"))]


@pytest.fixture(scope="module")
def plain_solves(modules):
    """The uncontracted solves of the planar 3-RPR on each pose set, at the epsilon of the witness test."""
    cache = {}

    def plain(kind, eps):
        if kind not in cache:
            cache[kind] = solve(modules["natural"], Options(poses=kind, eps_scale=eps))
        return cache[kind]
    return plain


@pytest.mark.parametrize("kind,contract", WITNESS_RUNS, ids=[f"{k}-{'+'.join(c)}" for k, c in WITNESS_RUNS])
def test_every_witness_is_a_pose_of_the_pose_set(modules, plain_solves, kind, contract):
    """On each pose set, with each witness pose of the contractors (a piece's centre, a searched
    counterexample, its corners), the evaluator's violating pieces and the check points: every infeasible
    box's witness pose box holds a pose of the pose set (on a segment to rounding; on the box inside the
    workspace disc; a check point), a design drawn in the box violates a constraint there (40 digits), and
    no uncontracted solve certifies it. (The counterexample search once stepped off the segments: 12,738
    of 33,984 point witnesses lay on no segment.)"""
    arch = load_architecture("planar_3rpr")
    module = modules["natural+gradient" if "gradient" in contract else "natural"]
    eps = 2.0 if kind == "box" else 1.0
    out = solve(module, Options(poses=kind, eps_scale=eps, features=Features(contract=contract)))
    plain = plain_solves(kind, eps)
    xlo, xhi = out.solver.paving.boxes("infeasible")
    wlo, whi = out.solver.paving.witnesses()
    have = np.flatnonzero(~np.isnan(wlo[:, 0]))
    assert len(have) > 0.9 * len(xlo)  # (the others: the design-only `actuator` violated, at every pose)
    exact = exact_g(arch)
    strict = np.array([c.strict for c in arch.constraints])
    mixed = np.array([c.kind == "mixed" for c in arch.constraints])
    rng = np.random.default_rng(11)
    pick = rng.choice(have, size=min(150, len(have)), replace=False)
    # the tiny witness boxes of the contractors' poses first: the ones that went wrong
    points = have[np.all(whi[have] - wlo[have] <= 1e-9, axis=1)]
    pick = np.unique(np.r_[pick, rng.choice(points, size=min(150, len(points)), replace=False)])
    designs = []
    for k in pick:
        pose = _a_pose_of_the_set(kind, arch, wlo[k], whi[k])
        assert pose is not None, f"box {k}: its witness {wlo[k]}..{whi[k]} holds no pose of the {kind}"
        design = xlo[k] + rng.uniform(size=xlo.shape[1]) * (xhi[k] - xlo[k])
        g = exact(np.r_[design, pose])
        fails = np.isnan(g) | np.where(strict, g >= 0, g > 0)
        assert np.any(fails & mixed), f"design {design} satisfies every constraint at its witness {pose}"
        designs.append(design)
    feasible = _inside(np.array(designs), *plain.solver.paving.boxes("feasible")).any(axis=1)
    assert not feasible.any(), "the uncontracted solve certifies a design the contracted one calls infeasible"
    v = out.meta["volumes"]
    assert abs(sum(v.values()) - out.meta["apb_volume"]) <= 1e-9 * out.meta["apb_volume"]
    lo0, hi0 = np.array(out.meta["apb_lo"]), np.array(out.meta["apb_hi"])
    sample = lo0 + rng.uniform(size=(1000, len(lo0))) * (hi0 - lo0)
    (fa, ia), (fb, ib) = _verdicts(out, sample), _verdicts(plain, sample)
    assert not np.any(fa & ib) and not np.any(ia & fb)


def test_pieces_know_the_check_points_they_hold():
    """A check point piece is its check point; on the segments a piece holds the end points its lambda
    range reaches, on the box a piece holds the check points inside it (what the contraction's dominance
    rule reads)."""
    from kernel.poses import Pieces, PoseSet

    meta = obtain_module("planar_3rpr").module.meta
    poses = PoseSet("segments", meta)
    base = poses.initial()
    n_seg, n_points = len(poses.segments), poses.points_lo.shape[0]
    is_point, holder, held = poses.check_points(base)
    assert np.all(is_point[:n_seg] == -1) and sorted(is_point[n_seg:]) == list(range(n_points))
    assert sorted(zip(holder, held)) == sorted((s, p) for s in range(n_seg) for p in poses.segments[s])
    halves = poses.split(base.take(np.array([0])))
    _, holder, held = poses.check_points(halves)
    a, b = poses.segments[0]
    assert sorted(zip(holder, held)) == [(0, a), (1, b)]
    box = PoseSet("box", meta)
    whole = box.initial()
    is_point, holder, held = box.check_points(whole)
    assert is_point[0] == -1 and list(is_point[1:]) == list(range(n_points))
    assert sorted(zip(holder, held)) == [(0, p) for p in range(n_points)]
    upper = box.split(whole.take(np.array([0])), np.array([0])).take(np.array([1]))
    inside = [p for p in range(n_points) if box.points_lo[p, 0] >= upper.lo[0, 0]]
    _, holder, held = box.check_points(upper)
    assert 0 < len(inside) < n_points and sorted(held) == inside
    assert len(PoseSet("points", meta).check_points(PoseSet("points", meta).initial())[1]) == 0


R = sp.Rational


@pytest.fixture(scope="module")
def hole(compile_strict):
    """Two design parameters, one pose q in [1/2, 1] and the check points q = 1/2, 3/4, 1: `reach`
    a q + b^2 <= 3/4 on the segments, `room` b - a <= 1/2 (design-only) and `hole` (outside a disc of
    radius q / 8 about (1/4, 1/2), a hole in the middle of the feasible set) at the check points only."""
    a, b, q = sp.symbols("a b q")
    arch = Architecture(
        name="segment_hole", design={a: (0, 1), b: (0, 1)}, epsilon={a: R(1, 64), b: R(1, 64)},
        pose={q: (R(1, 2), 1)},
        constraints={"reach": a * q + b**2 <= R(3, 4), "room": b - a <= R(1, 2),
                     "hole": q**2 / 64 - (a - R(1, 4))**2 - (b - R(1, 2))**2 <= 0},
        checkpoints=[{q: R(1, 2)}, {q: R(3, 4)}, {q: 1}])
    return arch, compile_strict(arch)


@pytest.fixture(scope="module")
def hole_gradient(hole, compile_strict):
    """The `hole` module with its derivative programs (for --contract ...+gradient)."""
    return compile_strict(hole[0], form="natural+gradient")


def _hole_feasible_holds(arch, out, rng):
    """Every corner and a random design of each feasible box of a `hole` solve satisfies reach and room
    at the check points and a random pose, and hole at the check points (40 digits)."""
    exact = exact_g(arch)
    lo, hi = out.solver.paving.boxes("feasible")
    assert len(lo) > 0
    for k in range(len(lo)):
        for design in (lo[k], hi[k], np.array([lo[k, 0], hi[k, 1]]), np.array([hi[k, 0], lo[k, 1]]),
                       lo[k] + rng.uniform(size=2) * (hi[k] - lo[k])):
            for pose in (0.5, 0.75, 1.0, rng.uniform(0.5, 1.0)):
                g = exact(np.r_[design, pose])
                assert g[0] <= 0 and g[1] <= 0, f"design {design} certified but fails reach/room at q = {pose}"
                assert pose not in (0.5, 0.75, 1.0) or g[2] <= 0, f"design {design} certified inside the hole"


@pytest.mark.parametrize("poses", ["segments", "box"])
@pytest.mark.parametrize("contract", [("outer", "inner"), ("outer", "inner", "gradient"),
                                      ("outer", "inner", "gradient", "shave")], ids="+".join)
def test_contraction_on_segments_holds_at_40_digits(hole, hole_gradient, poses, contract):
    """Contraction on the check segments and the box, with each contractor combination, where a check
    point's inner proof is left to a piece that holds it only for the constraints that piece carries:
    what is proved feasible satisfies `reach` and `room` at the check points and random poses and
    `hole@points` at every check point (40 digits), what is proved infeasible violates at its witness,
    and the plain solve never disagrees."""
    arch, module = hole
    opts = dict(poses=poses, require="reach,room,hole@points")
    out = solve(hole_gradient if "gradient" in contract else module,
                Options(**opts, features=Features(contract=contract)))
    plain = solve(module, Options(**opts))
    v = out.meta["volumes"]
    assert abs(sum(v.values()) - 1.0) <= 1e-9
    assert out.meta["stats"]["contraction_skipped"] > 0
    assert v["neglected"] < plain.meta["volumes"]["neglected"] / 2
    exact = exact_g(arch)
    rng = np.random.default_rng(5)
    _hole_feasible_holds(arch, out, rng)
    xlo, xhi = out.solver.paving.boxes("infeasible")
    wlo, whi = out.solver.paving.witnesses()
    for k in np.flatnonzero(~np.isnan(wlo[:, 0])):
        design = xlo[k] + rng.uniform(size=2) * (xhi[k] - xlo[k])
        pose = wlo[k] + rng.uniform() * (whi[k] - wlo[k])
        assert np.any(exact(np.r_[design, pose]) > 0), f"design {design} feasible at its witness {pose}"
    points = rng.uniform(size=(3000, 2))
    (fa, ia), (fb, ib) = _verdicts(out, points), _verdicts(plain, points)
    assert not np.any(fa & ib) and not np.any(ia & fb)


def test_skipping_what_another_item_contracts_keeps_the_paving(modules):
    """The dominance rule on the planar 3-RPR's segments and box: a piece's outer contraction is left to
    the check points it holds, a check point's inner one to the pieces that hold it. The paving is as
    tight as with every item contracted on both sides (within 1% of the neglected volume), and the
    skips are many."""
    for poses, eps in (("segments", 1.0), ("box", 2.0)):
        run = (lambda dominance: solve(modules["natural"], Options(
            poses=poses, eps_scale=eps, features=Features(contract=("outer", "inner"), dominance=dominance))))
        on, off = run(True), run(False)
        v, w = on.meta["volumes"], off.meta["volumes"]
        assert v["neglected"] <= 1.01 * w["neglected"] and v["feasible"] >= (1 - 1e-3) * w["feasible"], poses
        assert off.meta["stats"]["contraction_skipped"] == 0
        assert on.meta["stats"]["contraction_skipped"] > on.meta["stats"]["contraction_items"] / 10, poses


@pytest.mark.parametrize("poses", ["segments", "box"])
def test_dominated_runs_resumed_and_parallel_give_the_same_boxes(hole, tmp_path, poses):
    """With the dominance rule on the segments and the box (it reads a box's items alone), an interrupted
    and resumed run and a run on 2 processes give the boxes of the whole run."""
    arch, module = hole
    opts = dict(poses=poses, require="reach,room,hole@points",
                features=Features(contract=("outer", "inner")))
    whole = solve(module, Options(**opts))
    ck = tmp_path / "ck.npz"
    first = solve(module, Options(**opts, max_boxes=100, checkpoint=ck))
    assert not first.complete
    resumed = solve(module, Options(**opts, resume=ck))
    parallel = solve(module, Options(**opts, jobs=2))
    assert whole.meta["stats"]["contraction_skipped"] > 0
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(resumed, c), _rows(whole, c)), c
        assert np.array_equal(_rows(parallel, c), _rows(whole, c)), c


@pytest.mark.parametrize("poses", ["segments", "box"])
def test_the_papers_scan_order_never_certifies_a_violation(hole, poses):
    """Features(scan_on=False), the paper's loop 2 for measurement: a box's pairs after its first one
    that blocks it (undecided, not to be cut) are not evaluated as proofs, so a pair violated there
    stays with its constraints; it was dropped before, and boxes inside the hole were certified."""
    arch, module = hole
    for contract in ((), ("outer", "inner")):
        out = solve(module, Options(poses=poses, require="reach,room,hole@points",
                                    features=Features(scan_on=False, contract=contract)))
        assert abs(sum(out.meta["volumes"].values()) - 1.0) <= 1e-9
        _hole_feasible_holds(arch, out, np.random.default_rng(7))


def test_contraction_on_a_box_without_check_points(compile_strict):
    """The whole workspace box of an architecture that declares no check points, contracted: nothing for
    the dominance rule to read, the solve as without it, and within 1% of the exact feasible area."""
    a, b, q = sp.symbols("a b q")
    arch = Architecture(name="no_checkpoints", design={a: (0, 1), b: (0, 1)}, epsilon={a: R(1, 32), b: R(1, 32)},
                        pose={q: (R(1, 2), 1)}, constraints={"reach": a * q + b**2 <= R(3, 4)})
    module = compile_strict(arch)
    runs = [solve(module, Options(poses="box", features=Features(contract=("outer", "inner"), dominance=d)))
            for d in (True, False)]
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(runs[0], c), _rows(runs[1], c)), c
    exact = 2 / 3 * 0.75**1.5  # the area of a <= 3/4 - b^2 (q = 1 is the worst pose)
    assert exact - 0.01 < runs[0].meta["volumes"]["feasible"] <= exact
