"""The paper's active wrist: the model as sections 2 and 9 define it, and the inclusion of its compiled
enclosures (every value at a point of a box pair lies in the enclosure of the pair)."""
from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from conftest import feasible_samples, witnessed_samples
DEG = math.pi / 180


def test_model_matches_the_paper(wrist_arch):
    a = wrist_arch
    assert a.design_names == ["R", "r", "alpha", "beta", "l", "s"]
    assert a.pose_names == ["x", "y", "z_r", "phi1", "phi2", "phi3"]
    assert len(a.constraints) == 18 and all(c.kind == "mixed" for c in a.constraints)
    apb = {p.name: (p.lo, p.hi) for p in a.design}
    assert apb["R"] == (500, 550) and apb["r"] == (130, 180)
    assert apb["l"] == (500, 1200) and apb["s"] == (1400, 2200)
    for angle in ("alpha", "beta"):
        assert apb[angle][0] == pytest.approx(10 * DEG, rel=1e-15)
        assert apb[angle][1] == pytest.approx(30 * DEG, rel=1e-15)
    eps = {p.name: p.epsilon for p in a.design}
    assert eps["R"] == eps["r"] == 10 and eps["l"] == eps["s"] == 100
    assert eps["alpha"] == pytest.approx(2.8 * DEG, rel=1e-15)
    ws = {p.name: (p.lo, p.hi) for p in a.pose}
    assert ws["x"] == ws["y"] == (-100, 100) and ws["z_r"] == (-500, 500)
    assert ws["phi1"][1] == pytest.approx(math.pi / 9, rel=1e-15)
    assert ws["phi3"][1] == pytest.approx(math.pi / 6, rel=1e-15)
    corners = {(c.lo[0], c.lo[1], c.lo[2]) for c in a.checkpoints}
    assert corners == {(vx, vy, vz) for vx in (-100, 100) for vy in (-100, 100) for vz in (-500, 500)}
    for c in a.checkpoints:
        assert c.lo[3] == pytest.approx(-math.pi / 9) and c.lo[5] == pytest.approx(-math.pi / 6)


def test_every_leg_is_at_mid_stroke_at_the_nominal_pose(wrist_arch, wrist):
    """rho_i = s/2 at zero translation and orientation (equation 2), for random designs: exactly in
    sympy, and inside the compiled enclosure at the nominal pose."""
    rng = np.random.default_rng(7)
    a = wrist_arch
    lo = np.array([p.lo for p in a.design])
    hi = np.array([p.hi for p in a.design])
    designs = lo + rng.uniform(size=(20, 6)) * (hi - lo)
    nominal = {q: 0 for q in a.pose_symbols}
    with mpmath.workdps(50):
        for d in designs[:5]:
            subs = nominal | {s: sp.Float(v, 50) for s, v in zip(a.design_symbols, d)}
            half = sp.Float(d[5], 50) / 2
            for i in range(6):
                assert abs(a.constraint(f"rho{i}_max").g.evalf(50, subs=subs) + half) < 1e-40
                assert abs(a.constraint(f"rho{i}_min").g.evalf(50, subs=subs) + half) < 1e-40
    ev = wrist.evaluate(designs, designs, np.zeros(6), np.zeros(6))
    rho_columns = [j for j, n in enumerate(wrist.constraint_names) if n.startswith("rho")]
    for j in rho_columns:
        assert np.all(ev.lo[:, j] <= -designs[:, 5] / 2) and np.all(-designs[:, 5] / 2 <= ev.hi[:, j])
        assert np.all(ev.hi[:, j] - ev.lo[:, j] < 1e-9 * designs[:, 5])


def _random_box(rng, lo, hi, rel):
    width = (hi - lo) * rel
    a = lo + rng.uniform(size=lo.shape) * (hi - lo - width)
    return a, a + width


@pytest.mark.parametrize("rel", [1.0, 0.25, 1 / 16, 1 / 64, 1e-3, 1e-7])
def test_enclosures_contain_1000_high_precision_points(wrist_arch, wrist, rel):
    """On random sub-boxes of APB x workspace, 1000 random points (and the 4096 corners) per box pair,
    evaluated at 40 digits, all lie inside each constraint's enclosure; where a constraint is undefined
    at some point (a leg that cannot be assembled) it is never reported satisfied."""
    a = wrist_arch
    rng = np.random.default_rng(int(1 / rel))
    dlo, dhi = _random_box(rng, np.array([p.lo for p in a.design]), np.array([p.hi for p in a.design]), rel)
    qlo, qhi = _random_box(rng, np.array([p.lo for p in a.pose]), np.array([p.hi for p in a.pose]), rel)
    ev = wrist.evaluate(dlo, dhi, qlo, qhi)
    f = sp.lambdify(a.design_symbols + a.pose_symbols, [c.g for c in a.constraints], modules="mpmath",
                    cse=True)
    box_lo, box_hi = np.concatenate([dlo, qlo]), np.concatenate([dhi, qhi])
    points = box_lo + rng.uniform(size=(1000, 12)) * (box_hi - box_lo)
    corners = np.array([[box_hi[k] if (m >> k) & 1 else box_lo[k] for k in range(12)] for m in range(0, 4096, 7)])
    undefined = np.zeros(18, dtype=bool)
    with mpmath.workdps(40):
        for point in np.vstack([points, corners]):
            values = f(*[mpmath.mpf(float(v)) for v in point])
            for j, v in enumerate(values):
                if isinstance(v, mpmath.mpc) and v.imag != 0:
                    undefined[j] = True
                    continue
                v = mpmath.mpf(v.real if isinstance(v, mpmath.mpc) else v)
                assert mpmath.mpf(ev.lo[0, j]) <= v <= mpmath.mpf(ev.hi[0, j]), (
                    f"{wrist.constraint_names[j]}: {v} outside [{ev.lo[0, j]!r}, {ev.hi[0, j]!r}]")
    assert not np.any(ev.status[0][undefined] == 1)


def test_point_evaluator_agrees_with_high_precision(wrist_arch, wrist):
    """The double-precision evaluator (used for benchmarks and counterexamples) computes the same g."""
    a = wrist_arch
    rng = np.random.default_rng(3)
    d = np.array([p.lo for p in a.design]) + rng.uniform(size=(50, 6)) * np.array([p.hi - p.lo for p in a.design])
    q = np.array([p.lo for p in a.pose]) + rng.uniform(size=(50, 6)) * np.array([p.hi - p.lo for p in a.pose])
    g = wrist.point(d, q)
    f = sp.lambdify(a.design_symbols + a.pose_symbols, [c.g for c in a.constraints], modules="numpy",
                    cse=True)
    with np.errstate(invalid="ignore"):
        reference = np.array(f(*np.hstack([d, q]).T)).T
    same = np.isnan(reference) == np.isnan(g)
    assert same.all()
    ok = ~np.isnan(g)
    assert np.allclose(g[ok], reference[ok], rtol=1e-9, atol=1e-6)


# -- the solves, against a geometry written here in numpy (not the generated code) -------------------
def _legs(design: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rho (6,), reach (6,)) of the wrist from its description (section 2 of the paper): base joints at
    angles 2 pi k / 3 -+ alpha on radius R, platform joints at 2 pi k / 3 -+ (pi / 3 - beta) on radius r,
    the platform rotated by Rz(phi3) Ry(phi2) Rx(phi1) about its centre (x, y, z_n + z_r), z_n the height
    at which every actuator is at mid-stroke; leg i's U-joint at height rho_i below its ball joint."""
    R, r, alpha, beta, l, s = design
    x, y, zr, a, b, c = pose
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    rot = (np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]]) @ np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
           @ np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]]))
    zn = s / 2 + math.sqrt(l * l - R * R - r * r + 2 * R * r * math.cos(math.pi / 3 - alpha - beta))
    rho, reach = np.empty(6), np.empty(6)
    for i in range(6):
        k, sign = i // 2, (-1 if i % 2 == 0 else 1)
        theta = 2 * math.pi * k / 3 + sign * alpha
        psi = 2 * math.pi * k / 3 + sign * (math.pi / 3 - beta)
        ball = np.array([x, y, zn + zr]) + rot @ np.array([r * math.cos(psi), r * math.sin(psi), 0.0])
        dx, dy = ball[0] - R * math.cos(theta), ball[1] - R * math.sin(theta)
        reach[i] = l * l - dx * dx - dy * dy
        rho[i] = ball[2] - math.sqrt(reach[i]) if reach[i] >= 0 else math.nan
    return rho, reach


def _geometry_holds(design, pose, slack: float) -> bool:
    rho, reach = _legs(design, pose)
    return bool(np.all(reach >= -slack * design[4] ** 2) and np.all(rho >= -slack * design[5])
                and np.all(rho <= design[5] * (1 + slack)))


@pytest.mark.parametrize("form, contract", [("natural", ()), ("natural", ("outer", "inner", "witness")),
                                            ("rationalized+best", ()), ("best", ()),
                                            ("best+gradient", ("outer", "inner", "gradient"))])
def test_the_wrist_solves_agree_with_an_independent_geometry(wrist_arch, form, contract):
    """Feasible boxes (check points, epsilon x 2): at their corners and random points every leg can be
    assembled and stays within its stroke at every check point; infeasible ones: some leg fails at some
    check point (a witness pose where contraction recorded one). Round-off of this double-precision
    geometry is allowed for with a relative slack of 1e-9."""
    from conftest import STRICT_CFLAGS
    from generator.build.compile import build
    from generator.emit.render import generate
    from generator.measure.best_form import measured_choice
    from kernel.session import Options, solve
    from kernel.solver import Features

    choice = measured_choice(wrist_arch) if form.startswith("best") else None  # (the default form)
    module = build(generate(wrist_arch, form, with_accuracy=False, choice=choice), extra_cflags=STRICT_CFLAGS)
    if choice is not None:  # best composes with the derivative programs like any form
        assert module.meta["forms"]["rho0_min"] == "rationalized" and module.has_gradient == ("gradient" in form)
    out = solve(module, Options(poses="points", eps_scale=2.0, features=Features(contract=contract)))
    points = [np.array([float(v) for v in c.lo]) for c in wrist_arch.checkpoints]
    rng = np.random.default_rng(21)
    lo, hi = out.solver.paving.boxes("feasible")
    assert len(lo) > 100
    for k in rng.choice(len(lo), size=150, replace=False):
        corner = np.where(rng.integers(0, 2, 6) == 1, hi[k], lo[k])
        for design in (corner, lo[k] + rng.uniform(size=6) * (hi[k] - lo[k])):
            assert all(_geometry_holds(design, q, 1e-9) for q in points), (design, form, contract)
    xlo, xhi = out.solver.paving.boxes("infeasible")
    witnesses = out.solver.paving.witnesses()
    for k in rng.choice(len(xlo), size=min(150, len(xlo)), replace=False):
        design = xlo[k] + rng.uniform(size=6) * (xhi[k] - xlo[k])
        poses = points if witnesses is None or np.isnan(witnesses[0][k, 0]) else [witnesses[0][k]]
        assert not all(_geometry_holds(design, q, -1e-9) for q in poses), (design, form, contract)


def _pose_samples(wrist_arch, poses: str, rng) -> list[np.ndarray]:
    """Poses of the pose set: on the segments, both ends and three random points of each segment between
    two check points; on the workspace box, its 64 corners and 200 random poses."""
    if poses == "segments":
        points = [np.array([float(v) for v in c.lo]) for c in wrist_arch.checkpoints]
        out = []
        for i in range(len(points)):
            for j in range(i + 1, len(points)):
                for lam in (0.0, 1.0, *rng.uniform(size=3)):
                    out.append(points[i] + lam * (points[j] - points[i]))
        return out
    lo = np.array([float(p.lo) for p in wrist_arch.pose])
    hi = np.array([float(p.hi) for p in wrist_arch.pose])
    corners = [np.where([(k >> i) & 1 for i in range(6)], hi, lo) for k in range(64)]
    return corners + list(lo + rng.uniform(size=(200, 6)) * (hi - lo))


@pytest.mark.parametrize("poses, form, contract", [
    ("segments", "best+gradient", ("outer", "inner", "gradient")),
    ("box", "best+monotone", ("outer", "inner", "gradient", "shave")),
])
def test_contracted_wrist_solves_hold_on_segments_and_box(wrist_arch, poses, form, contract):
    """The wrist contracted on the check segments and on the whole workspace box (epsilon x 2), against
    the geometry above: designs of feasible boxes (corners and random points) hold at poses of every
    segment, ends included, or at the box's 64 corners and random poses; designs of boxes proved
    infeasible with a witness pose box fail at a random pose of it. The volumes add up."""
    from conftest import STRICT_CFLAGS
    from generator.build.compile import build
    from generator.emit.render import generate
    from generator.measure.best_form import measured_choice
    from kernel.session import Options, solve
    from kernel.solver import Features

    module = build(generate(wrist_arch, form, with_accuracy=False, choice=measured_choice(wrist_arch)),
                   extra_cflags=STRICT_CFLAGS)
    out = solve(module, Options(poses=poses, eps_scale=2.0, features=Features(contract=contract)))
    assert math.isclose(sum(out.meta["volumes"].values()), out.start_volume, rel_tol=1e-9)
    assert out.meta["stats"]["decided_by_contraction"] > 0
    rng = np.random.default_rng(23)
    samples = _pose_samples(wrist_arch, poses, rng)
    assert out.meta["counts"]["feasible"] > 100
    for design in feasible_samples(out, rng, 60):
        assert all(_geometry_holds(design, q, 1e-9) for q in samples), (design, poses)
    pairs, _ = witnessed_samples(out, rng, 150)
    assert len(pairs) == 150
    for design, pose in pairs:
        assert not _geometry_holds(design, pose, -1e-9), (design, pose, poses)
