"""Choosing a design: the Pareto set is non-dominated and complete, the top-fraction intersection and the
smallest fraction match brute force, criteria evaluate as written (worst over the check points when they
depend on the pose; the built-in conditioning of J^-1), and `ivdesign select` finds the architecture of
a results file or says clearly why it cannot."""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import sympy as sp

from generator import Architecture, load_architecture
from generator.errors import ArchitectureError
from generator.model.criteria import evaluate
from kernel import ranking

a, b, q = sp.symbols("a b q")


def _brute_pareto(cost):
    n = len(cost)
    return [i for i in range(n)
            if not any(np.all(cost[j] <= cost[i]) and np.any(cost[j] < cost[i]) for j in range(n))]


@pytest.mark.parametrize("seed", range(6))
def test_pareto_set_is_non_dominated_and_complete(seed):
    rng = np.random.default_rng(seed)
    n, c = 300, 3
    values = rng.integers(0, 12, size=(n, c)).astype(float)  # many ties
    dirs = ["min", "max", "min"]
    got = ranking.pareto(values, dirs, chunk=37)
    cost = values * np.array([1, -1, 1])
    assert got.tolist() == _brute_pareto(cost)


@pytest.mark.parametrize("seed", range(4))
def test_top_fraction_intersection_and_smallest_fraction_match_brute_force(seed):
    rng = np.random.default_rng(10 + seed)
    n = 200
    values = rng.normal(size=(n, 3))
    dirs = ["min", "min", "max"]
    lists = ranking.sorted_lists(values, dirs)
    for fraction in (0.05, 0.2, 0.5, 1.0):
        top = math.ceil(fraction * n)
        brute = set.intersection(*[set(lst[:top].tolist()) for lst in lists])
        assert set(ranking.top_intersection(values, dirs, fraction).tolist()) == brute
    f, found = ranking.smallest_fraction(values, dirs)
    k = next(k for k in range(1, n + 1) if set.intersection(*[set(lst[:k].tolist()) for lst in lists]))
    assert f == k / n
    assert set(found.tolist()) == set.intersection(*[set(lst[:k].tolist()) for lst in lists])


def test_criteria_evaluate_as_written():
    arch = Architecture(name="crit", design={a: (1, 2), b: (1, 2)}, epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)},
                        constraints={"c": a * q <= 5}, checkpoints=[{q: 0}, {q: sp.Rational(1, 2)}, {q: 1}],
                        criteria={"size": (a + 2 * b, "min"), "reach": (a * q - b, "max")})
    designs = np.array([[1.0, 1.5], [2.0, 1.0]])
    out = evaluate(arch, designs)
    assert np.allclose(out["size"][0], [4.0, 4.0]) and out["size"][1] == "min"
    # a q - b at its worst (smallest, to maximise) over q in {0, 1/2, 1}: -b
    assert np.allclose(out["reach"][0], [-1.5, -1.0])
    assert set(out) == {"size", "reach"}  # no actuators: no conditioning


WRIST_DESIGN = np.array([[520.0, 150.0, 0.3, 0.3, 900.0, 1800.0]])


def _wrist_jinv_at_checkpoints(arch):
    """J^-1 of WRIST_DESIGN at each check point, by sympy substitution (independent of the criteria code)."""
    jinv = arch.inverse_jacobian_matrix()
    subs = dict(zip(arch.design_symbols, WRIST_DESIGN[0]))
    for c in arch.checkpoints:
        pt = {s: (lo + hi) / 2 for s, lo, hi in zip(arch.pose_symbols, c.lo, c.hi)}
        yield np.array(jinv.subs({**subs, **pt}).evalf(), dtype=float)


def test_the_wrist_conditioning_is_the_worst_condition_number_of_j_inverse():
    arch = load_architecture("active_wrist")
    got = evaluate(arch, WRIST_DESIGN)["conditioning"][0][0]
    worst = max(np.linalg.cond(m) for m in _wrist_jinv_at_checkpoints(arch))
    assert math.isclose(got, worst, rel_tol=1e-9)


@pytest.mark.parametrize("criteria, words", [
    ({"cost": (a, "least")}, r"must be \(expression, 'min'\)"),
    ({"cost": (a * q, "min")}, "declares none"),
    ({"my cost": (a, "min")}, "identifier"),
])
def test_bad_criteria_are_clear_errors(criteria, words):
    with pytest.raises(ArchitectureError, match=words):
        Architecture(name="bad", design={a: (0, 1)}, epsilon={a: 0.1}, pose={q: (0, 1)},
                     constraints={"c": a + q <= 1}, criteria=criteria)


TOY = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, b, q = sp.symbols("a b q")
    architecture = Architecture(name="toy_select", design={a: (0, 1), b: (0, 1)}, epsilon={a: 0.125, b: 0.125},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1},
        criteria={"big": (a + b, "max"), "lean": (a - b, "min")},
        drawing={"points": {"O": (0, 0, 0), "P": (a, b, q)}, "segments": [("O", "P")]})
    """)


def solved_toy(folder):
    """The toy architecture solved in `folder` (r.npz), and a runner of ivdesign commands there."""
    (folder / "toy.py").write_text(TOY)

    def run(*args):
        return subprocess.run([sys.executable, "-m", "ivdesign", *args], capture_output=True, text=True, cwd=folder)

    assert run("solve", "toy.py", "-q", "--out", "r.npz").returncode == 0
    return run


def test_select_finds_the_architecture_of_a_results_file(tmp_path):
    run = solved_toy(tmp_path)
    ok = run("select", "r.npz", "--fraction", "0.5")
    assert ok.returncode == 0, ok.stderr
    assert "Pareto-optimal" in ok.stdout and (tmp_path / "r-select.csv").exists()
    table = np.loadtxt(tmp_path / "r-select.csv", delimiter=",", skiprows=2, ndmin=2)
    on_front = table[table[:, -1] == 1]
    cost = np.column_stack([-table[:, 2], table[:, 3]])  # big (max), lean (min)
    assert sorted(np.flatnonzero(table[:, -1] == 1).tolist()) == _brute_pareto(cost) and len(on_front)
    # the table is there: a second select stops before any work, unless --force
    before = (tmp_path / "r-select.csv").read_bytes()
    again = run("select", "r.npz", "--fraction", "0.2")
    assert again.returncode == 2 and "r-select.csv: exists and holds the ivdesign select of r.npz" in again.stderr
    assert "--force" in again.stderr and (tmp_path / "r-select.csv").read_bytes() == before
    # the file moved: a clear error, then --arch
    shutil.move(tmp_path / "toy.py", tmp_path / "elsewhere.py")
    moved = run("select", "r.npz", "--force")
    assert moved.returncode == 2 and "--arch FILE" in moved.stderr and "Traceback" not in moved.stderr
    assert run("select", "r.npz", "--arch", "elsewhere.py", "--force").returncode == 0
    # the file changed: a clear error
    (tmp_path / "elsewhere.py").write_text(TOY.replace("0.125", "0.25"))
    changed = run("select", "r.npz", "--arch", "elsewhere.py", "--force")
    assert changed.returncode == 2 and "changed since the run" in changed.stderr


def test_a_results_file_stays_usable_after_an_edit_that_poses_the_same_problem(tmp_path):
    """A comment added to the file: report (and select) still take its results, with --form best's choice
    of a form for each of several constraints (recorded by name, sorted, in the results' JSON)."""
    from conftest import REPO

    (tmp_path / "arm.py").write_text((REPO / "examples" / "planar_2r.py").read_text())

    def run(*args):
        return subprocess.run([sys.executable, "-m", "ivdesign", *args], capture_output=True, text=True, cwd=tmp_path)

    assert run("solve", "arm.py", "--poses", "points", "-q", "--out", "r.npz").returncode == 0
    with open(tmp_path / "arm.py", "a") as f:
        f.write("# a comment: the same problem\n")
    done = run("report", "r.npz")
    assert done.returncode == 0, done.stderr
    assert "changed since the run" not in done.stdout and "Criteria and Pareto front" in (tmp_path / "r.html").read_text()


def test_the_wrist_pose_error_criterion_is_the_worst_relative_pose_error():
    arch = load_architecture("active_wrist")
    got = evaluate(arch, WRIST_DESIGN)["pose_error"][0][0]
    dx = np.array([float(v) for v in arch.accuracy.delta_x])
    drho = np.array([float(v) for v in arch.accuracy.delta_rho])
    worst = max(float(np.max(np.abs(np.linalg.inv(m)) @ drho / dx)) for m in _wrist_jinv_at_checkpoints(arch))
    assert math.isclose(got, worst, rel_tol=1e-7)
