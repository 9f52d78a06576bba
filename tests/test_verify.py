"""`ivdesign verify`: a design chosen outside the feasible boxes is violated, at a pose that really
violates a constraint (point evaluation); designs inside feasible boxes are certified over the whole
workspace; a design on the border is undecided; the command line's exit status and errors."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from generator import Architecture
from kernel.errors import SolveError
from kernel.session import Options, solve
from kernel.verify import verify

a, b, q = sp.symbols("a b q")


@pytest.fixture(scope="module")
def disc(compile_strict):
    return compile_strict(Architecture(
        name="quarter_disc_verify", design={a: (0, 1), b: (0, 1)}, epsilon={a: sp.Rational(1, 32), b: sp.Rational(1, 32)},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1}))


def test_verdicts_on_the_quarter_disc(disc):
    border = math.sqrt(0.8) + 1e-9  # violated only for q within ~2e-9 of 1/5: below varpi
    v = verify(disc, np.array([[0.3, 0.4], [0.9, 0.3], [border, 0.0]]))
    assert [x.status for x in v] == ["certified", "violated", "undecided"]
    pose = v[1].pose
    assert 0.9**2 + 0.3**2 + pose[0] > 1, "the reported pose violates the constraint"
    assert v[1].fails == "constraint inside" and v[0].fails == ""
    assert np.all(v[1].pose_lo <= pose) and np.all(pose <= v[1].pose_hi)


def test_a_violation_without_a_pose_box_says_why(compile_strict):
    """A design-only constraint fails at every pose, and the singularity test where J^-1 is singular
    somewhere: neither has a pose box at every pose of which the design fails, and the verdict says which."""
    arch = Architecture(name="verify_reasons", design={a: (0, 2), b: (0, 2)}, epsilon={a: 0.1, b: 0.1},
                        pose={q: (0, 2)}, constraints={"order": b <= a, "reach": a * q <= 10},
                        inverse_jacobian=[[a, q], [q, 1]], error_coordinates=["u", "v"],
                        accuracy={"delta_x": [1, 1], "delta_rho": 1})
    m = compile_strict(arch)
    by_design, singular = verify(m, np.array([[0.5, 1.5], [1.0, 0.5]]), require="order,reach,singularity")
    assert by_design.status == "violated" and by_design.pose_lo is None and "design alone" in by_design.reason
    # det J^-1 = a - q^2 vanishes at q = 1 for a = 1: singular inside the workspace, at no whole pose box
    assert singular.status == "violated" and singular.pose_lo is None and "singular" in singular.reason


def test_a_violated_accuracy_names_its_coordinate_bound_and_sensor_errors(compile_strict):
    """J^-1 = [[1, a], [a, b]]: J = [[b, -a], [-a, 1]] / (b - a^2), the worst pose errors (b + a) / (b - a^2)
    in u and (a + 1) / (b - a^2) in v (Delta rho = 1), against Delta X = 3 each. At a = 0.5, b = 1: 2 and 2
    (met); at a = 0.5, b = 0.5: 4 and 6, both over, from the sensor errors + - (u) and - + (v); at a = 0.9,
    b = 1: 10 and 10, with signs + - and - + again."""
    arch = Architecture(name="verify_accuracy", design={a: (sp.Rational(1, 2), 1), b: (sp.Rational(1, 2), 1)},
                        epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)}, constraints={"reach": a * q <= 10},
                        inverse_jacobian=[[1, a], [a, b]], error_coordinates=["u", "v"],
                        accuracy={"delta_x": [3, 3], "delta_rho": 1})
    m = compile_strict(arch)
    v = verify(m, np.array([[0.5, 1.0], [0.5, 0.5], [0.9, 1.0]]), require="reach,accuracy")
    assert [x.status for x in v] == ["certified", "violated", "violated"]
    for x, (eu, ev) in zip(v[1:], [(4, 6), (10, 10)]):
        parts = dict(p.split(" is at least ") for p in x.fails.split("; "))
        assert set(parts) == {"accuracy: the pose error in u", "accuracy: the pose error in v"}, x.fails
        lu, su = parts["accuracy: the pose error in u"].split(" > 3 (sensor errors ")
        lv, sv = parts["accuracy: the pose error in v"].split(" > 3 (sensor errors ")
        assert 3 < float(lu) <= eu and 3 < float(lv) <= ev
        assert (su, sv) == ("+- Delta rho)", "-+ Delta rho)")


def test_wrist_designs_outside_feasible_boxes_fail_at_a_real_pose(wrist):
    """Designs from infeasible boxes of the check-point run are violated; the pose returned violates a
    constraint by double-precision point evaluation; designs from feasible boxes of the whole-box run
    are certified."""
    rng = np.random.default_rng(21)
    points = solve(wrist, Options(poses="points", eps_scale=1.41)).solver.paving
    ilo, ihi = points.boxes("infeasible")
    pick = rng.integers(0, len(ilo), size=5)
    bad = ilo[pick] + rng.uniform(size=(5, 6)) * (ihi[pick] - ilo[pick])
    for v in verify(wrist, bad):
        assert v.status == "violated"
        g = np.nan_to_num(wrist.point(v.design, v.pose[None, :]), nan=np.inf)
        assert g.max() > 0
    box = solve(wrist, Options(poses="box", eps_scale=1.41)).solver.paving
    flo, fhi = box.boxes("feasible")
    pick = rng.integers(0, len(flo), size=3)
    good = flo[pick] + rng.uniform(size=(3, 6)) * (fhi[pick] - flo[pick])
    assert [v.status for v in verify(wrist, good)] == ["certified"] * 3


def test_verify_from_the_command_line(tmp_path):
    csv = tmp_path / "d.csv"
    csv.write_text("# two designs\nR,r,alpha,beta,l,s\n515,148,0.22,0.26,990,2000\n505,175,0.506,0.506,510,1410\n")
    run = lambda *args: subprocess.run([sys.executable, "-m", "ivdesign", "verify", "active_wrist", *args],  # noqa: E731
                                       capture_output=True, text=True, cwd=tmp_path)
    result = run("--designs", str(csv))
    assert result.returncode == 1, result.stderr  # one is violated
    assert "certified 1, violated 1, undecided 0" in result.stdout and "at every pose of" in result.stdout
    ok = run("--design", "R=515,r=148,alpha=0.22,beta=0.26,l=990,s=2000")
    assert ok.returncode == 0 and "certified 1" in ok.stdout
    for args, words in ((("--design", "R=515,r=148"), "give one value for each parameter"),
                        (("--design", "R=600,r=148,alpha=0.22,beta=0.26,l=990,s=2000"), "outside the allowed box"),
                        ((), "--design NAME=V")):
        bad = run(*args)
        assert bad.returncode == 2 and words in bad.stderr and "Traceback" not in bad.stderr


def test_a_design_outside_the_allowed_box_is_an_error(disc):
    with pytest.raises(SolveError, match="outside the allowed box in a"):
        verify(disc, np.array([[1.5, 0.2]]))


def test_the_worst_pose_error_over_the_workspace_bounds_every_sampled_pose(wrist, wrist_arch):
    """verify's certified worst pose error of a design over the whole workspace (kernel.verify.worst_pose_error):
    its upper bound is above the pose error at every sampled pose (numpy inverse of the point J^-1, an
    independent reference), its lower bound below the upper, and more boxes make both tighter."""
    from kernel.verify import worst_pose_error

    x = np.array([520.0, 150.0, 0.3, 0.3, 900.0, 1800.0])
    bounds = wrist.accuracy_bounds()
    lo1, hi1 = worst_pose_error(wrist, x, bounds, wrist.meta, budget=4_000)
    lo2, hi2 = worst_pose_error(wrist, x, bounds, wrist.meta, budget=40_000)
    rng = np.random.default_rng(8)
    wlo = np.array([p.lo for p in wrist_arch.pose])
    whi = np.array([p.hi for p in wrist_arch.pose])
    poses = wlo + (whi - wlo) * rng.random((3000, 6))
    corners = wlo + (whi - wlo) * ((np.arange(64)[:, None] >> np.arange(6)) & 1)
    poses = np.vstack([poses, corners])
    f = sp.lambdify(wrist_arch.design_symbols + wrist_arch.pose_symbols,
                    wrist_arch.inverse_jacobian_matrix().tolist(), "numpy")
    m = np.moveaxis(np.array([[np.broadcast_to(np.asarray(e, float), (len(poses),)) for e in row]
                              for row in f(*x, *poses.T)]), -1, 0)
    errors = np.abs(np.linalg.inv(m)) @ bounds[3]
    assert np.all(errors.max(axis=0) <= hi2) and np.all(hi2 <= hi1)
    assert np.all((0 < lo2) & (lo2 <= hi2)) and np.all(lo1 <= lo2)
    assert np.all(np.isfinite(hi2)) and np.all(hi2 < hi1), "finite, and tighter with more boxes"


def test_a_certified_design_has_its_worst_pose_error_over_the_workspace(compile_strict):
    """J^-1 = [[1, a], [a, b]] (see above): at a = 0.5, b = 1 the pose errors are 2 in u and 2 in v at every pose;
    verify gives them as certified bounds, printed."""
    from ivdesign.api import Verification

    arch = Architecture(name="verify_accuracy", design={a: (sp.Rational(1, 2), 1), b: (sp.Rational(1, 2), 1)},
                        epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)}, constraints={"reach": a * q <= 10},
                        inverse_jacobian=[[1, a], [a, b]], error_coordinates=["u", "v"],
                        accuracy={"delta_x": [3, 3], "delta_rho": 1})
    m = compile_strict(arch)
    (v,) = verify(m, np.array([[0.5, 1.0]]), require="reach,accuracy")
    assert v.status == "certified"
    assert np.all(v.worst_error_lo <= 2) and np.all(v.worst_error_hi >= 2)
    assert np.all(v.worst_error_hi - v.worst_error_lo < 1e-9)
    text = "\n".join(Verification("verify_accuracy", ["a", "b"], ["q"], [v], ["u", "v"]).lines())
    assert "worst pose error over the workspace (certified bounds): u 2 to 2, v 2 to 2" in text
