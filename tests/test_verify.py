"""`ivdesign verify`: a design chosen outside the feasible boxes is violated, at a pose that really
violates a constraint (point evaluation); designs inside feasible boxes are certified over the whole
workspace; a design undecided at the starting varpi is refined until decided, against the mechanism in
numpy; a design on the border to round-off is undecided; the budget stops and says what to try; the
command line's exit status and errors."""
from __future__ import annotations

import math
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from generator import Architecture, load_architecture
from kernel.errors import SolveError
from kernel.session import Options, solve
from kernel.verify import FINEST_VARPI, verify

a, b, q = sp.symbols("a b q")


@pytest.fixture(scope="module")
def disc(compile_strict):
    return compile_strict(Architecture(
        name="quarter_disc_verify", design={a: (0, 1), b: (0, 1)}, epsilon={a: sp.Rational(1, 32), b: sp.Rational(1, 32)},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1}))


def test_verdicts_on_the_quarter_disc(disc):
    """a^2 + b^2 + q <= 1 for q in [0, 1/5]. Near the border, a design violated only for q within ~2e-9 of 1/5
    (far below the starting varpi 1/8) is refined until proved violated, at a pose box every pose of which
    violates the constraint in exact arithmetic; a design on the border to round-off stays undecided, however
    fine the pose boxes."""
    near = math.sqrt(0.8) + 1e-9
    v = verify(disc, np.array([[0.3, 0.4], [0.9, 0.3], [near, 0.0], [math.sqrt(0.8), 0.0]]))
    assert [x.status for x in v] == ["certified", "violated", "violated", "undecided"]
    assert v[0].varpi == v[1].varpi == 1 / 8 and v[2].varpi < 1e-8, "refined only where undecided"
    for x in v[1:3]:  # g increases with q: the lowest pose of the box is its least violated
        assert Fraction(x.design[0]) ** 2 + Fraction(x.design[1]) ** 2 + Fraction(x.pose_lo[0]) > 1
        assert np.all(x.pose_lo <= x.pose) and np.all(x.pose <= x.pose_hi)
    assert v[1].fails == "constraint inside" and v[0].fails == ""
    assert v[3].why == "finest" and v[3].varpi == FINEST_VARPI


def test_small_violations_far_below_the_starting_varpi_are_found_wherever_they_are(compile_strict):
    """Over the unit square, "dent" h - (u - c1)^2 - (w - c2)^2 <= 0 with h = 1e-4 is violated only in the disc
    of radius 0.01 about (c1, c2), which no pose box of width 1/8 lies in; "bowl" u (1 - u) + w (1 - w) + h <=
    0.501 holds everywhere (at most 0.5 + h, at the centre) but its enclosure stays undecided on many pose
    boxes about the centre until they are narrow. So each level leaves many pose boxes undecided, the disc in one
    or a few of them: refined, the design is proved violated, at a pose box inside the disc, at each of nine
    places of the square (every undecided pose box of every level is refined, not some); with h = -1e-4 it is
    certified, once the pose boxes about the centre are narrow enough."""
    c1, c2, h, u, w = sp.symbols("c1 c2 h u w")
    arch = Architecture(name="verify_dent", design={c1: (0, 1), c2: (0, 1), h: (-0.01, 0.01)},
                        epsilon={c1: 0.01, c2: 0.01, h: 0.001}, pose={u: (0, 1), w: (0, 1)},
                        constraints={"dent": h - (u - c1) ** 2 - (w - c2) ** 2 <= 0,
                                     "bowl": u * (1 - u) + w * (1 - w) + h <= sp.Rational(501, 1000)})
    m = compile_strict(arch)
    spots = [(x, y) for x in (0.13, 0.52, 0.87) for y in (0.21, 0.48, 0.91)]
    bad = verify(m, np.array([[x, y, 1e-4] for x, y in spots]))
    good = verify(m, np.array([[x, y, -1e-4] for x, y in spots]))
    assert [x.status for x in bad] == ["violated"] * 9
    assert all(x.varpi <= 1 / 64 for x in bad), [x.varpi for x in bad]
    rng = np.random.default_rng(4)
    for x in bad:  # every pose of the box lies in the disc (its corners, and random poses)
        corners = np.array([[x.pose_lo[0], x.pose_lo[1]], [x.pose_lo[0], x.pose_hi[1]],
                            [x.pose_hi[0], x.pose_lo[1]], [x.pose_hi[0], x.pose_hi[1]]])
        poses = np.vstack([corners, x.pose_lo + rng.uniform(size=(100, 2)) * (x.pose_hi - x.pose_lo)])
        assert np.all(x.design[2] - (poses[:, 0] - x.design[0]) ** 2 - (poses[:, 1] - x.design[1]) ** 2 > 0)
    assert [x.status for x in good] == ["certified"] * 9 and all(x.varpi <= 1 / 256 for x in good)


def test_the_undecided_pose_boxes_kept_for_refinement_survive_a_compaction_of_the_piece_table(compile_strict):
    """The solver keeps a neglected design box's undecided pairs for verify's next level (Solver.undecided);
    when the piece table is compacted meanwhile, they still refer to the same pose boxes."""
    from kernel.poses import PoseSet
    from kernel.solver import Features, Problem, Solver

    c1, c2, h, u, w = sp.symbols("c1 c2 h u w")
    m = compile_strict(Architecture(name="verify_compact", design={c1: (0, 1), c2: (0, 1), h: (-0.01, 0.01)},
                                    epsilon={c1: 0.01, c2: 0.01, h: 0.001}, pose={u: (0, 1), w: (0, 1)},
                                    constraints={"bowl": u * (1 - u) + w * (1 - w) + h <= sp.Rational(501, 1000)}))
    solver = Solver(m, Problem.from_module(m), PoseSet("box", m.meta, 1 / 256),
                    features=Features(counterexamples=False))
    solver.undecided = []
    x = np.array([[0.5], [0.5], [-1e-4]])
    solver.start(x, x)
    assert solver.run() and len(solver.undecided) == 1
    work = solver.undecided[0][0]
    before = solver.table.qlo[:, work.piece].copy(), solver.table.qhi[:, work.piece].copy()
    size = solver.table.size
    solver._compact()
    assert solver.table.size < size, "compacted"
    assert work.piece.max() < solver.table.size, "the pieces are still in the table"
    assert np.array_equal(solver.table.qlo[:, work.piece], before[0])
    assert np.array_equal(solver.table.qhi[:, work.piece], before[1])


def test_a_design_undecided_on_the_design_alone_is_not_refined(compile_strict):
    """A design-only constraint undecided at the design itself (a^2 <= 2 at the double nearest sqrt 2), or a
    constraint at a check point: no pose box decides it, so verify stops at once (though "reach" is undecided
    on the whole pose box) and says so, with a hint that no option helps."""
    from ivdesign.api import Verification

    arch = Architecture(name="verify_design_alone", design={a: (1, 2), b: (1, 2)}, epsilon={a: 0.1, b: 0.1},
                        pose={q: (0, 1)}, constraints={"root": a * a <= 2, "reach": b * q - b * q * q <= 0.4})
    (v,) = verify(compile_strict(arch), np.array([[math.sqrt(2), 1.5]]))
    assert (v.status, v.why, v.varpi) == ("undecided", "point", 1 / 8)
    # the same at a check point: b (3 q - 1) <= 0 holds for q in [0, 1/3], but not provably at its end 1/3
    point = Architecture(name="verify_check_point", design={a: (1, 2), b: (1, 2)}, epsilon={a: 0.1, b: 0.1},
                         pose={q: (0, sp.Rational(1, 3))}, constraints={"end": b * (3 * q - 1) <= 0},
                         checkpoints=[{q: sp.Rational(1, 3)}])
    (p,) = verify(compile_strict(point), np.array([[1.5, 1.5]]))
    assert (p.status, p.why) == ("undecided", "point")
    text = "\n".join(Verification("verify_design_alone", ["a", "b"], ["q"], [v, p]).lines())
    assert "2 undecided however fine the pose boxes" in text and "no --varpi or --budget decides it" in text


# -- the user's case of issue 27: the 3-RPR's designs from a check-point run, most undecided at 1/8 ------
@pytest.fixture(scope="module")
def rpr(compile_strict):
    return compile_strict(load_architecture("planar_3rpr"))


@pytest.fixture(scope="module")
def rpr_designs(rpr):
    """30 designs drawn (seeded) from the feasible boxes of the 3-RPR's check-point run."""
    paving = solve(rpr, Options(poses="points")).solver.paving
    flo, fhi = paving.boxes("feasible")
    rng = np.random.default_rng(5)
    pick = rng.integers(0, len(flo), 30)
    return flo[pick] + rng.uniform(size=(30, 4)) * (fhi[pick] - flo[pick])


def _rpr_worst(design, poses):
    """The 3-RPR's largest g over its leg constraints at each pose (n, 3), written here from the geometry of
    architectures/planar_3rpr.py (base joints at 2 pi i / 3 on radius R, platform joints rotated by phi on
    radius r, L <= rho_i <= L + s), not from the generated code."""
    R, r, L, s = design
    x, y, phi = poses.T
    worst = np.full(len(poses), -np.inf)
    for i in range(3):
        t = 2 * np.pi * i / 3
        rho = np.hypot(x + r * np.cos(t + phi) - R * np.cos(t), y + r * np.sin(t + phi) - R * np.sin(t))
        worst = np.maximum(worst, np.maximum(L - rho, rho - L - s))
    return worst


def _rpr_poses(rng, n):
    """n random poses of the 3-RPR's workspace (its centre in the disc of radius 40) and its 4 check points."""
    poses = np.column_stack([rng.uniform(-40, 40, n), rng.uniform(-40, 40, n), rng.uniform(-np.pi / 6, np.pi / 6, n)])
    points = np.array([[28, 28, np.pi / 6], [-28, 28, -np.pi / 6], [-28, -28, np.pi / 6], [28, -28, -np.pi / 6]])
    return np.vstack([poses[np.hypot(poses[:, 0], poses[:, 1]) <= 40], points])


def test_refinement_decides_the_designs_of_a_points_run_soundly(rpr, rpr_designs):
    """Most designs are undecided at the starting varpi 1/8; refined, every one is decided within the budget
    (at the varpi each verdict gives), and each verdict agrees with the geometry in numpy: no design that
    violates at a sampled pose is certified (some of them needed the refinement to be decided), and at
    sampled poses of a violated design's pose box it violates."""
    v = verify(rpr, rpr_designs, budget=300_000)
    status = np.array([x.status for x in v])
    varpi = np.array([x.varpi for x in v])
    assert np.sum(varpi < 1 / 8) >= 20, "most need a finer varpi than the starting one"
    assert np.sum(status == "undecided") <= 1 and np.sum(status == "certified") >= 8
    rng = np.random.default_rng(11)
    poses = _rpr_poses(rng, 150_000)
    known = np.array([_rpr_worst(x, poses).max() > 0 for x in rpr_designs])  # violated at a sampled pose
    assert not np.any(known & (status == "certified")), "a design violated at a sampled pose was certified"
    assert np.sum(known & (varpi < 1 / 8)) >= 8, "designs known violated that only refinement decided"
    for x in v:
        if x.status == "violated":
            inside = x.pose_lo + rng.uniform(size=(200, 3)) * (x.pose_hi - x.pose_lo)
            assert np.all(_rpr_worst(x.design, np.vstack([inside, x.pose_lo, x.pose_hi])) > 0)


def test_the_budget_stops_refining_and_says_what_to_try(rpr, rpr_designs):
    """With a small budget, the designs it does not decide are undecided, each with the varpi it reached, and
    one line of the command's text says how many and which --budget to try; every evaluation stays within
    the budget. The same designs are all decided with the default budget."""
    from ivdesign.api import Verification

    small = verify(rpr, rpr_designs[:8], budget=1000)
    spent = [x for x in small if x.status == "undecided"]
    assert len(spent) >= 3 and all(x.why == "budget" and x.pairs <= 1000 for x in spent)
    lines = Verification("planar_3rpr", ["R", "r", "L", "s"], ["x", "y", "phi"], small, budget=1000).lines()
    assert sum("budget spent)" in line for line in lines) == len(spent)
    finest = min(x.varpi for x in spent)
    assert lines[-1] == (f"  {len(spent)} undecided with the budget spent (1,000 pose-box evaluations per design, "
                         f"down to varpi 1/{round(1 / finest)}): try --budget 10000")
    assert [x.status for x in verify(rpr, rpr_designs[:8])].count("undecided") == 0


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


def test_the_budget_and_varpi_options_of_the_command(capsys):
    """--budget: a design it does not decide is undecided, exit status 1, with the line saying which budget to
    try; a --varpi or --budget that makes no sense is one error line (exit status 2), before any build."""
    from ivdesign.cli import main

    design = "R=515,r=148,alpha=0.22,beta=0.26,l=990,s=2000"
    assert main(["verify", "active_wrist", "--design", design, "--budget", "5"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[1].endswith("(varpi 1/8, budget spent)") and out[2] == "  certified 0, violated 0, undecided 1"
    assert out[3] == ("  1 undecided with the budget spent (5 pose-box evaluations per design, down to varpi 1/8): "
                      "try --budget 50")
    for args, words in ((["--varpi", "0"], "--varpi is a fraction of each pose range in (0, 1], not 0.0"),
                        (["--varpi", "nan"], "--varpi is a fraction"), (["--budget", "0"], "--budget is a number")):
        assert main(["verify", "no_such_file.py", "--design", design, *args]) == 2
        err = capsys.readouterr().err
        assert err.startswith("ivdesign: error: " + words) and "Traceback" not in err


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
