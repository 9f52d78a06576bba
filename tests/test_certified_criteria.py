"""Certified criteria (issue 25, sections 3-4): each design's criteria bounded over its tolerance box and the
check points (kernel/criteria.py) hold the values of every design sampled in that box, computed by an
independent reference (numpy on the sympy expressions, numpy inverses of J^-1); `ivdesign select` ranks by
them and says so, and keeps the point values beside them."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import sympy as sp

from generator import load_architecture
from generator.model.criteria import evaluate
from ivdesign.api import certified_criteria
from test_select import solved_toy


def _in_boxes(designs, half, rng, k):
    """k points per design in its box d +- half: the 2^n corners first (as many as fit), then uniform."""
    n = designs.shape[1]
    corners = ((np.arange(2 ** n)[:, None] >> np.arange(n)) & 1) * 2.0 - 1.0
    out = []
    for d in designs:
        u = np.vstack([corners[:k // 2], rng.uniform(-1, 1, (k - min(k // 2, len(corners)), n))])
        out.append(d + u * half)
    return np.array(out)  # (designs, k, n)


def test_the_wrist_certified_criteria_hold_every_sampled_design_of_the_tolerance_box():
    arch = load_architecture("active_wrist")
    rng = np.random.default_rng(25)
    lo, hi = np.array([p.lo for p in arch.design]), np.array([p.hi for p in arch.design])
    half = np.array([p.epsilon for p in arch.design]) / 8
    designs = lo + half + (hi - lo - 2 * half) * rng.random((200, 6))
    cert = certified_criteria(arch, designs, half)
    finite = np.isfinite(cert.worst["pose_error"]) & np.isfinite(cert.worst["conditioning"])
    assert finite.sum() >= 40, "bounds proved for enough designs to check them"
    chosen = designs[finite][:24]
    boxes = _in_boxes(chosen, half, rng, 48)
    samples = boxes.reshape(-1, 6)
    values = evaluate(arch, samples)
    dx = np.array([float(v) for v in arch.accuracy.delta_x])
    drho = np.array([float(v) for v in arch.accuracy.delta_rho])
    symbols = arch.design_symbols + arch.pose_symbols
    jinv = sp.lambdify(symbols, arch.inverse_jacobian_matrix().tolist(), "numpy")
    errors = np.zeros((len(samples), 6))
    for c in arch.checkpoints:
        q = [(a + b) / 2 for a, b in zip(c.lo, c.hi)]
        m = np.moveaxis(np.array([[np.broadcast_to(np.asarray(e, float), (len(samples),)) for e in row]
                                  for row in jinv(*samples.T, *q)]), -1, 0)
        errors = np.maximum(errors, np.abs(np.linalg.inv(m)) @ drho)
    per_design = (lambda v: v.reshape(len(chosen), -1))
    for name, (v, direction) in values.items():
        worst = cert.worst[name][finite][:24]
        got = per_design(v)
        assert direction == "min" and np.all(got <= worst[:, None]), f"{name}: a sampled value above its bound"
    bound = cert.errors[finite][:24]
    assert np.all(errors.reshape(len(chosen), -1, 6) <= bound[:, None, :]), "a sampled pose error above its bound"
    rel = np.max(errors / dx, axis=1).reshape(len(chosen), -1).max(axis=1)
    assert np.all(rel <= cert.worst["pose_error"][finite][:24])
    # not vacuous: the bounds are within a few times the largest sampled values
    assert np.median(cert.worst["pose_error"][finite][:24] / rel) < 3


TOY = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, b, q = sp.symbols("a b q")
    architecture = Architecture(name="toy_criteria", design={a: (1, 2), b: (1, 2)}, epsilon={a: 0.1, b: 0.1},
        pose={q: (0, 1)}, constraints={"inside": a * q - b <= 0},
        checkpoints=[{q: sp.Rational(1, 10)}, {q: sp.Rational(4, 5)}],
        criteria={"reach": (a + b * sp.cos(q), "max"), "mass": (a**2 + sp.sin(b) * sp.sqrt(a), "min")})
    """)


def test_maximised_and_pose_dependent_criteria_are_bounded_at_their_worst_check_point(tmp_path):
    from generator.model.loader import load_architecture as load_file

    (tmp_path / "toy.py").write_text(TOY)
    arch = load_file(tmp_path / "toy.py")
    rng = np.random.default_rng(7)
    designs = 1.1 + 0.8 * rng.random((30, 2))
    half = np.array([0.05, 0.05])
    cert = certified_criteria(arch, designs, half)
    boxes = _in_boxes(designs, half, rng, 40)
    values = evaluate(arch, boxes.reshape(-1, 2))
    reach = values["reach"][0].reshape(30, -1)   # the smallest over the check points, at each sample
    mass = values["mass"][0].reshape(30, -1)
    assert np.all(reach >= cert.worst["reach"][:, None]) and np.all(mass <= cert.worst["mass"][:, None])
    assert np.all(np.isfinite(cert.worst["reach"])) and np.all(np.isfinite(cert.worst["mass"]))
    # the worst check point of reach is the one with the smaller cos q: the bound is below its values there
    at_worst = designs[:, 0] + designs[:, 1] * np.cos(0.8)
    assert np.all(cert.worst["reach"] <= at_worst) and np.all(cert.worst["reach"] > at_worst - 0.25)


def test_select_ranks_by_certified_worst_cases_and_keeps_the_point_values(tmp_path):
    run = solved_toy(tmp_path)
    out = run("select", "r.npz", "--fraction", "0.5")
    assert out.returncode == 0, out.stderr
    assert "ranked by the certified worst case" in out.stdout and "big>=" in out.stdout
    header = (tmp_path / "r-select.csv").read_text().splitlines()[1].split(",")
    assert header[:6] == ["a", "b", "big", "lean", "big_point", "lean_point"]
    table = np.loadtxt(tmp_path / "r-select.csv", delimiter=",", skiprows=2, ndmin=2)
    # a lower bound of a + b (maximised), an upper bound of a - b (minimised), over each tolerance box
    assert np.all(table[:, 2] <= table[:, 4]) and np.all(table[:, 3] >= table[:, 5])
    assert np.allclose(table[:, 4] - table[:, 2], 0.125, atol=1e-9)  # exact sums: half-widths 0.0625 each
    point = run("select", "r.npz", "--point-values", "--out", "p.csv")
    assert point.returncode == 0 and "point evaluations, not certified" in point.stdout
    assert (tmp_path / "p.csv").read_text().splitlines()[1].split(",")[:4] == ["a", "b", "big", "lean"]
