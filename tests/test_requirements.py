"""Requirements and valid parameter boxes: `--require`, the accuracy requirement in the solver (against
its exact feasible set), the three ways to valid boxes (agree, and lie inside every requirement's
feasible boxes), the intersection of two pavings against brute force, and the errors."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from generator import Architecture
from kernel.errors import SolveError
from kernel.session import Options, solve
from kernel.solver import Features
from kernel.vpb import _pairs, heap_index, intersect, paving_of, solve_valid

a, b, q = sp.symbols("a b q")


@pytest.fixture(scope="module")
def one_dof(compile_strict):
    """rho = a q^2 with q in [1/2, 1]: J^-1 = 2 a q, so the pose error for |Delta rho| <= 1/10 is
    1 / (20 a q) <= 1/2 at every pose exactly when a >= 1/5: the accuracy-feasible set is [1/5, 1]."""
    return compile_strict(Architecture(
        name="one_dof_accuracy", design={a: (sp.Rational(1, 10), 1)}, epsilon={a: sp.Rational(1, 100)},
        pose={q: (sp.Rational(1, 2), 1)}, constraints={"reach": a * q <= 10}, actuators=[a * q**2],
        accuracy={"delta_x": {q: sp.Rational(1, 2)}, "delta_rho": sp.Rational(1, 10)}))


@pytest.fixture(scope="module")
def two_groups(compile_strict):
    """Two requirements: 'disc' a^2 + b^2 + q <= 1, 'wedge' b <= a + q, for q in [0, 1/5]."""
    return compile_strict(Architecture(
        name="two_groups", design={a: (0, 1), b: (0, 1)}, epsilon={a: sp.Rational(1, 20), b: sp.Rational(1, 20)},
        pose={q: (0, sp.Rational(1, 5))},
        constraints={"disc": a**2 + b**2 + q <= 1, "wedge": b <= a + q},
        requirements={"disc": ["disc"], "wedge": ["wedge"]}))


def _share(o, c):
    return o.meta["volumes"][c] / o.meta["apb_volume"]


@pytest.mark.parametrize("test", ["certified", "paper"])
def test_the_accuracy_requirement_converges_to_its_exact_set(one_dof, test):
    o = solve(one_dof, Options(poses="box", require="accuracy", accuracy_test=test))
    assert o.complete and o.meta["requirements"] == ["accuracy"] and o.meta["stats"]["test_evaluations"] > 0
    flo, fhi = o.solver.paving.boxes("feasible")
    ilo, ihi = o.solver.paving.boxes("infeasible")
    assert flo.min() >= 0.2 - 1e-12, "every feasible design meets the bound"
    assert ihi.max() <= 0.2 + 1e-12, "every infeasible design misses it at some pose"
    # measured (certified and paper alike, here J^-1 is 1 x 1): feasible 0.79, infeasible 0.099 of 0.9
    assert _share(o, "feasible") > 0.8 / 0.9 - 0.03 and _share(o, "infeasible") > 0.1 / 0.9 - 0.03


def test_accuracy_bounds_from_the_command_line_override_the_file(one_dof):
    """Delta x = 1 instead of 1/2 halves the threshold: feasible from a >= 1/10, the whole range."""
    o = solve(one_dof, Options(poses="box", require="accuracy", delta_x={"q": 1.0}))
    assert _share(o, "feasible") > 0.97
    assert o.meta["accuracy_bounds"][0][0] <= 1.0 <= o.meta["accuracy_bounds"][1][0]


@pytest.mark.parametrize("contract", [(), ("outer", "inner")])
def test_the_three_ways_give_the_same_valid_boxes(two_groups, contract):
    """With and without contraction (whose boxes are parts of cells); every infeasible box keeps the pose
    box that proves it, through the three ways."""
    features = Features(contract=contract)
    ways = {w: solve_valid(two_groups, Options(poses="box", require="disc,wedge", features=features), w)
            for w in ("simultaneous", "sequential", "intersection")}
    base = ways["simultaneous"]
    for w, o in ways.items():
        assert o.meta["vpb"] == w and o.complete
        assert math.isclose(sum(o.meta["volumes"].values()), o.start_volume, rel_tol=1e-9), "nothing lost"
        # the three differ at most by boxes neglected in one way and decided in another
        slack = max(o.meta["volumes"]["neglected"], base.meta["volumes"]["neglected"])
        assert abs(o.meta["volumes"]["feasible"] - base.meta["volumes"]["feasible"]) <= slack
    rng = np.random.default_rng(11)
    for w, o in ways.items():  # every design of a valid box meets both; an infeasible one fails at its witness
        flo, fhi = o.solver.paving.boxes("feasible")
        design = flo + rng.uniform(size=flo.shape) * (fhi - flo)
        for pose in (0.0, 0.2):
            assert np.all(design[:, 0] ** 2 + design[:, 1] ** 2 + pose <= 1), w
            assert np.all(design[:, 1] <= design[:, 0] + pose), w
        xlo, xhi = o.solver.paving.boxes("infeasible")
        wlo, whi = o.solver.paving.witnesses()
        have = ~np.isnan(wlo[:, 0])
        assert have.all(), f"{w}: an infeasible box without its witness pose"
        design = xlo + rng.uniform(size=xlo.shape) * (xhi - xlo)
        pose = (wlo + rng.uniform(size=wlo.shape) * (whi - wlo))[:, 0]
        fails = (design[:, 0] ** 2 + design[:, 1] ** 2 + pose > 1) | (design[:, 1] > design[:, 0] + pose)
        assert np.all(fails), f"{w}: a design feasible at its box's witness pose"
    # uncontracted, each valid box (a cell) lies inside a feasible cell of every requirement on its own
    # (contracted boxes are parts of cells shaped by the constraints contracted with, so only the
    # sampled check above applies to them)
    meta = base.meta
    for name in () if contract else ("disc", "wedge"):
        alone = solve(two_groups, Options(poses="box", require=name))
        flo, fhi = alone.solver.paving.boxes("feasible")
        for o in ways.values():
            vlo, vhi = o.solver.paving.boxes("feasible")
            vk, vd = heap_index(vlo, vhi, np.array(meta["apb_lo"]), np.array(meta["apb_hi"]), np.array(meta["epsilon"]))
            fk, fd = heap_index(flo, fhi, np.array(meta["apb_lo"]), np.array(meta["apb_hi"]), np.array(meta["epsilon"]))
            inside, _ = _pairs(vk, vd, fk, fd, strict=False)
            assert np.array_equal(np.unique(inside), np.arange(len(vk)))


def test_intersection_of_two_pavings_matches_brute_force(two_groups):
    """At random points, the category in the intersection is the combination of the two categories."""
    disc = solve(two_groups, Options(poses="box", require="disc", eps_scale=0.5))
    wedge = solve(two_groups, Options(poses="box", require="wedge", eps_scale=0.5))
    pa, pb = paving_of(disc), paving_of(wedge)
    m = disc.meta
    both, _ = intersect(pa, pb, m["apb_lo"], m["apb_hi"], m["epsilon"])
    rng = np.random.default_rng(5)
    pts = rng.uniform(size=(3000, 2))

    def category(p, x):
        out = np.full(len(x), "", dtype=object)
        for c, (lo, hi) in p.items():
            inside = np.all((x[:, None, :] >= lo[None]) & (x[:, None, :] < hi[None]), axis=2).any(axis=1)
            out[inside] = c
        return out

    ca, cb, cc = category(pa, pts), category(pb, pts), category(both, pts)
    assert np.all(cc != "")
    expect = np.where((ca == "infeasible") | (cb == "infeasible"), "infeasible",
                      np.where((ca == "feasible") & (cb == "feasible"), "feasible", "neglected"))
    assert np.array_equal(cc, expect)


def test_accuracy_at_the_check_points_only(compile_strict):
    """`accuracy@points` on the segments: the accuracy test runs on check-point pairs only."""
    arch = Architecture(
        name="seg_accuracy", design={a: (sp.Rational(1, 10), 1)}, epsilon={a: sp.Rational(1, 50)},
        pose={q: (sp.Rational(1, 2), 1)}, constraints={"reach": a * q <= 10}, actuators=[a * q**2],
        accuracy={"delta_x": {q: sp.Rational(1, 2)}, "delta_rho": sp.Rational(1, 10)},
        checkpoints=[{q: sp.Rational(1, 2)}, {q: 1}])
    m = compile_strict(arch)
    everywhere = solve(m, Options(poses="segments", require="reach,accuracy"))
    at_points = solve(m, Options(poses="segments", require="reach,accuracy@points"))
    assert at_points.meta["requirements"] == ["reach", "accuracy@points"]
    st = at_points.meta["stats"]
    assert 0 < st["test_evaluations"] <= 2 * st["boxes_tested"]
    assert everywhere.meta["stats"]["test_evaluations"] > st["test_evaluations"]
    # the extreme pose q = 1/2 is a check point: the same feasible set either way (a >= 1/5)
    assert at_points.solver.paving.boxes("feasible")[0].min() >= 0.2 - 1e-12


@pytest.mark.parametrize("require, words", [
    ("nothing", "has no requirement 'nothing'"),
    ("accuracy", "accuracy and singularity need actuators="),
    ("disc@segments", "its check points (@points)"),
    ("disc,disc", "given twice"),
    ("disc@points", "declares no check points"),
])
def test_bad_requirements_are_clear_errors(two_groups, require, words):
    with pytest.raises(SolveError, match=words.replace("(", r"\(").replace(")", r"\)")):
        solve(two_groups, Options(poses="box", require=require))


@pytest.mark.parametrize("requirements, words", [
    ({"accuracy": ["disc"]}, "built in"),
    ({"disc": ["nope"]}, "names no constraint 'nope'"),
    ({"my group": ["disc"]}, "identifier"),
    ({"disc": []}, "non-empty list"),
])
def test_bad_requirements_in_the_file(requirements, words):
    from generator.errors import ArchitectureError

    with pytest.raises(ArchitectureError, match=words):
        Architecture(name="bad", design={a: (0, 1)}, epsilon={a: 0.1}, pose={q: (0, 1)},
                     constraints={"disc": a + q <= 1}, requirements=requirements)


def test_a_run_with_the_accuracy_test_stops_and_resumes_to_the_same_paving(one_dof, tmp_path):
    whole = solve(one_dof, Options(poses="box", require="workspace,accuracy", eps_scale=0.05))
    assert whole.meta["stats"]["boxes_tested"] > 100
    ckpt = tmp_path / "c.npz"
    first = solve(one_dof, Options(poses="box", require="workspace,accuracy", eps_scale=0.05, max_boxes=50,
                                   checkpoint=ckpt))
    assert not first.complete and ckpt.exists()
    second = solve(one_dof, Options(resume=ckpt, checkpoint=ckpt))
    assert second.complete and second.meta["requirements"] == ["workspace", "accuracy"]
    assert second.meta["counts"] == whole.meta["counts"]
