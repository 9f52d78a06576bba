"""The poses of a pose set (kernel/poses.py, kernel/workspace.py): the check points and the segments
between them are poses the user gives, whatever the workspace shape; their pose boxes enclose the exact
poses, a check point's own enclosure at a segment's end."""
from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy as sp

from generator import Architecture
from kernel.poses import Pieces, PoseSet
from kernel.session import Options, solve
from kernel.solver import Features

R = sp.Rational
a, b, x, y = sp.symbols("a b x y", real=True)
# twelve check points on the rim of the unit disc: six at 0, 60, ..., 300 degrees, six 15 degrees on
RIM = [{x: sp.cos(sp.rad(t)), y: sp.sin(sp.rad(t))} for t in (*range(0, 360, 60), *range(15, 360, 60))]


def _disc(shape: bool) -> Architecture:
    """A circle of radius b about (a, 0) must hold the poses: the unit disc (a workspace shape), or the
    box [-1, 1]^2 without it; the rim's twelve check points."""
    constraints = {"reach": (x - a)**2 + y**2 <= b**2}
    if shape:
        constraints["disc"] = x**2 + y**2 <= 1
    return Architecture(name="rim_disc" if shape else "rim_box", design={a: (-1, 1), b: (R(1, 2), R(5, 2))},
                        epsilon={a: R(1, 32), b: R(1, 32)}, pose={x: (-1, 1), y: (-1, 1)},
                        constraints=constraints, checkpoints=RIM)


@pytest.fixture(scope="module")
def rim(compile_strict):
    return {shape: compile_strict(_disc(shape)) for shape in (True, False)}


def _boxes(outcome):
    out = {}
    for c in ("feasible", "neglected", "infeasible"):
        lo, hi = outcome.solver.paving.boxes(c)
        both = np.hstack([lo, hi])
        out[c] = both[np.lexsort(both.T[::-1])]
    return out


@pytest.mark.parametrize("poses", ["points", "segments"])
@pytest.mark.parametrize("contract", [(), ("outer", "inner")], ids=["none", "outer+inner"])
def test_check_points_on_the_rim_of_the_shape_are_poses_of_the_set(rim, poses, contract):
    """Check points on the rim of a disc workspace (most of them at irrational coordinates, whose
    enclosures the disc neither holds nor excludes) prove what the same points prove without the shape:
    the same paving, box for box, and most of the allowed box infeasible (a circle that misses a rim
    point). Before, a check point not proved inside the shape witnessed nothing: 0% infeasible on the
    segments beyond what contraction happened to find."""
    runs = {shape: solve(rim[shape], Options(poses=poses, features=Features(contract=contract)))
            for shape in (True, False)}
    with_shape, without = _boxes(runs[True]), _boxes(runs[False])
    for c in with_shape:
        assert np.array_equal(with_shape[c], without[c]), c
    v = runs[True].meta["volumes"]
    total = sum(v.values())
    # the infeasible share by sampling: a circle that misses a rim point (on a chord, the farthest pose
    # from (a, 0) is an end); the paving proves nearly all of it
    rng = np.random.default_rng(13)
    design = np.c_[rng.uniform(-1, 1, 20000), rng.uniform(0.5, 2.5, 20000)]
    rim_xy = np.array([[float(p[x]), float(p[y])] for p in RIM])
    far = np.sqrt(((rim_xy[None] - np.c_[design[:, 0], 0 * design[:, 0]][:, None]) ** 2).sum(axis=2)).max(axis=1)
    share = np.mean(far > design[:, 1])
    assert 0.9 * share < v["infeasible"] / total <= share + 0.01


def test_a_segment_end_is_its_check_point_and_its_points_are_enclosed():
    """The pose box of a segment at lambda = 0 or 1 is the check point's own enclosure (not widened);
    at other lambdas it holds the exact pose (1 - lambda) M1 + lambda M2 at 50 digits, within 16 ulps of
    the check points' coordinates."""
    arch = _disc(True)
    meta = {"name": "rim", "pose": [{"name": p.name, "lo": p.lo, "hi": p.hi} for p in arch.pose],
            "checkpoints": [{"lo": list(c.lo), "hi": list(c.hi)} for c in arch.checkpoints]}
    poses = PoseSet("segments", meta)
    n = len(poses.segments)
    ends = poses.pose_boxes(Pieces(np.repeat([[0.0, 1.0]], n, axis=0).T.reshape(1, -1),
                                   np.repeat([[0.0, 1.0]], n, axis=0).T.reshape(1, -1),
                                   np.tile(np.arange(n), 2)))
    for j, (p, q) in enumerate(poses.segments):
        assert np.array_equal(ends[0][:, j], poses.points_lo[p]) and np.array_equal(ends[1][:, j], poses.points_hi[p])
        assert np.array_equal(ends[0][:, n + j], poses.points_lo[q]) and np.array_equal(ends[1][:, n + j], poses.points_hi[q])
    rng = np.random.default_rng(12)
    ids = rng.integers(0, n, 400)
    lam = np.r_[rng.uniform(size=300), rng.uniform(size=50) * 1e-12, 1 - rng.uniform(size=50) * 1e-12]
    lo, hi = poses.pose_boxes(Pieces(lam[None], lam[None], ids))
    exact = [[sp.N(v, 60) for v in c.exact] for c in arch.checkpoints]
    with mpmath.workdps(50):
        for k in range(len(lam)):
            m1, m2 = exact[poses.segments[ids[k], 0]], exact[poses.segments[ids[k], 1]]
            l = mpmath.mpf(float(lam[k]))
            for i in range(2):
                v = (1 - l) * mpmath.mpf(str(m1[i])) + l * mpmath.mpf(str(m2[i]))
                assert lo[i, k] <= v <= hi[i, k], (k, i)
                scale = max(abs(float(m1[i])), abs(float(m2[i])))  # (the terms' ulps: a sum may cancel)
                assert hi[i, k] - lo[i, k] <= 16 * np.spacing(scale), (k, i)


def test_gen_and_solve_say_when_the_shape_excludes_a_check_point(tmp_path):
    """A check point outside the workspace shape (a typing slip, often) is still required: gen and solve
    say so in one line each, naming it and the constraint; a point on the rim is not reported."""
    import os
    import subprocess
    import sys

    (tmp_path / "slip.py").write_text(
        "import sympy as sp\nfrom generator import Architecture\nx, y, a = sp.symbols('x y a')\n"
        "architecture = Architecture(name='slip', design={a: (0, 1)}, epsilon={a: sp.Rational(1, 4)},\n"
        "    pose={x: (-2, 2), y: (-2, 2)}, constraints={'reach': x + a <= 3, 'disc': x**2 + y**2 <= 1},\n"
        "    checkpoints={'A': {x: 1, y: 0}, 'far': {x: 2, y: 2}, 'rim': {x: sp.cos(1), y: sp.sin(1)}})\n")
    run = (lambda *args: subprocess.run([sys.executable, "-m", "ivdesign", *args], cwd=tmp_path, capture_output=True,
                                        text=True, env=dict(os.environ), timeout=300))
    for result in (run("gen", "slip.py", "-q"), run("solve", "slip.py", "--poses", "points", "-q")):
        assert result.returncode == 0, result.stderr
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and "warning: check point 'far' lies outside the workspace shape (disc" in lines[0], lines
