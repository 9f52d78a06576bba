"""The other bundled mechanisms: a Gough-Stewart platform and a planar 3-RPR, checked against
independent numpy geometry, and solved soundly."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import feasible_samples, witnessed_samples
from generator import load_architecture
from kernel.session import Options, solve


def _sample(lo, hi, n, rng):
    pick = rng.integers(0, len(lo), size=n)
    return lo[pick] + rng.uniform(size=(n, lo.shape[1])) * (hi[pick] - lo[pick])


def _rot(a, b, c):
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rz @ ry @ rx


def stewart_legs(design, pose) -> np.ndarray:
    """Leg lengths of the Gough-Stewart platform, from its geometry (not from the architecture file)."""
    R, r, alpha, beta, _, _ = design
    x, y, z, p1, p2, p3 = pose
    rot = _rot(p1, p2, p3)
    out = []
    for i in range(6):
        k, sign = i // 2, (-1 if i % 2 == 0 else 1)
        theta = 2 * math.pi * k / 3 + sign * alpha
        psi = 2 * math.pi * k / 3 + sign * (math.pi / 3 - beta)
        a = np.array([R * math.cos(theta), R * math.sin(theta), 0])
        b = np.array([r * math.cos(psi), r * math.sin(psi), 0])
        out.append(np.linalg.norm(np.array([x, y, z]) + rot @ b - a))
    return np.array(out)


def rpr_legs(design, pose) -> np.ndarray:
    R, r, _, _ = design
    x, y, phi = pose
    out = []
    for i in range(3):
        ang = 2 * math.pi * i / 3
        a = np.array([R * math.cos(ang), R * math.sin(ang)])
        b = np.array([r * math.cos(ang + phi), r * math.sin(ang + phi)])
        out.append(np.linalg.norm(np.array([x, y]) + b - a))
    return np.array(out)


@pytest.fixture(scope="module")
def stewart(compile_strict):
    return compile_strict(load_architecture("gough_stewart"))


@pytest.fixture(scope="module")
def rpr(compile_strict):
    return compile_strict(load_architecture("planar_3rpr"))


def _random(meta_params, n, rng):
    lo = np.array([p["lo"] for p in meta_params])
    hi = np.array([p["hi"] for p in meta_params])
    return lo + rng.uniform(size=(n, len(lo))) * (hi - lo)


def test_stewart_legs_match_the_geometry(stewart):
    """g of leg i: L - rho_i (min) and rho_i - (L + s) (max), with rho_i the distance between joints."""
    rng = np.random.default_rng(1)
    designs = _random(stewart.meta["design"], 50, rng)
    poses = _random(stewart.meta["pose"], 50, rng)
    g = stewart.point(designs, poses)
    for d, q, row in zip(designs, poses, g):
        legs = stewart_legs(d, q)
        assert np.allclose(d[4] - row[0:12:2], legs, rtol=1e-12)
        assert np.allclose(row[1:12:2] + d[4] + d[5], legs, rtol=1e-12)
        assert row[12] == d[5] - d[4]  # the actuator: s <= L
        ev = stewart.evaluate(d, d, q, q)
        assert np.all(ev.lo[0, 0:12:2] <= d[4] - legs + 1e-9) and np.all(d[4] - legs - 1e-9 <= ev.hi[0, 0:12:2])
    home = stewart_legs(designs[0], [0, 0, 500, 0, 0, 0])
    assert np.allclose(home, home[0]), "all legs are equal at the symmetric home pose"


def test_stewart_solve_is_sound(stewart):
    """Designs of feasible boxes keep every leg within [L, L + s] at every check point (geometry);
    designs of infeasible boxes violate that at some check point."""
    outcome = solve(stewart, Options(poses="points", eps_scale=2.0))
    v = outcome.meta["volumes"]
    assert math.isclose(sum(v.values()), outcome.start_volume, rel_tol=1e-9)
    paving = outcome.solver.paving
    flo, fhi = paving.boxes("feasible")
    ilo, ihi = paving.boxes("infeasible")
    assert len(flo) > 100 and len(ilo) > 100
    points = np.array([(np.array(c["lo"]) + np.array(c["hi"])) / 2 for c in stewart.meta["checkpoints"]])
    rng = np.random.default_rng(2)
    for d in _sample(flo, fhi, 100, rng):
        legs = np.array([stewart_legs(d, p) for p in points])
        assert legs.min() >= d[4] - 1e-9 and legs.max() <= d[4] + d[5] + 1e-9 and d[5] <= d[4]
    for d in _sample(ilo, ihi, 100, rng):
        legs = np.array([stewart_legs(d, p) for p in points])
        assert legs.min() < d[4] or legs.max() > d[4] + d[5] or d[5] > d[4]


def test_rpr_legs_and_home_pose(rpr):
    rng = np.random.default_rng(3)
    designs = _random(rpr.meta["design"], 50, rng)
    poses = _random(rpr.meta["pose"], 50, rng)
    g = rpr.point(designs, poses)
    for d, q, row in zip(designs, poses, g):
        assert np.allclose(d[2] - row[0:6:2], rpr_legs(d, q), rtol=1e-12)
    d = designs[0]
    assert np.allclose(rpr_legs(d, [0, 0, 0]), d[0] - d[1])
    kinds = {c["name"]: c["kind"] for c in rpr.meta["constraints"]}
    assert kinds["disc"] == "pose" and kinds["actuator"] == "design" and kinds["leg0_min"] == "mixed"


def test_rpr_solve_over_the_disc_workspace_is_sound(rpr):
    """On the whole workspace (a disc of centres, cut from its box by a pose-only constraint): designs
    of feasible boxes keep every leg within [L, L + s] at 2000 random poses of the disc; the feasible
    volume is below the one certified at the check points alone (more poses, fewer designs)."""
    outcome = solve(rpr, Options(poses="box", eps_scale=1.5))
    assert math.isclose(sum(outcome.meta["volumes"].values()), outcome.start_volume, rel_tol=1e-9)
    at_points = solve(rpr, Options(poses="points", eps_scale=1.5))
    assert outcome.meta["volumes"]["feasible"] < at_points.meta["volumes"]["feasible"]
    flo, fhi = outcome.solver.paving.boxes("feasible")
    assert len(flo) > 50
    rng = np.random.default_rng(4)
    poses = _random(rpr.meta["pose"], 6000, rng)
    poses = poses[poses[:, 0] ** 2 + poses[:, 1] ** 2 <= 1600][:2000]
    for d in _sample(flo, fhi, 30, rng):
        legs = np.array([rpr_legs(d, p) for p in poses])
        assert legs.min() >= d[2] - 1e-9 and legs.max() <= d[2] + d[3] + 1e-9 and d[3] <= d[2]


def _disc_poses(rpr, rng, n=2000) -> np.ndarray:
    """Poses of the planar workspace: random ones in the disc of centres, and its extremes (the circle's
    points at every 15 degrees, the centre, each at the orientation limits and 0)."""
    poses = _random(rpr.meta["pose"], 3 * n, rng)
    poses = poses[poses[:, 0] ** 2 + poses[:, 1] ** 2 <= 1600][:n]
    phi = [p for p in rpr.meta["pose"] if p["name"] == "phi"][0]
    ang = np.radians(np.arange(0, 360, 15))
    rim = [(x, y, f) for x, y in [(0.0, 0.0), *zip(40 * np.cos(ang) * (1 - 1e-12), 40 * np.sin(ang) * (1 - 1e-12))]
           for f in (phi["lo"], 0.0, phi["hi"])]
    return np.vstack([poses, np.array(rim)])


@pytest.mark.parametrize("form, contract", [
    ("natural+monotone", ()),
    ("natural+monotone", ("outer", "inner", "gradient")),
    ("natural+centered", ("outer", "inner", "gradient", "shave")),
    ("natural+best", ("outer", "inner", "witness")),
])
def test_each_derivative_form_solves_the_rpr_workspace_soundly(compile_strict, form, contract):
    """The forms that change the evaluation (mean-value, monotonicity and both; the monotone pose rule
    on the box), with and without contraction, on the whole workspace: designs of feasible boxes
    (corners and random points) keep every leg within [L, L + s] at random poses of the disc and at its
    rim; designs of infeasible boxes with a witness pose box fail at a random pose of it, which lies in
    the disc (the others violate the design-only actuator constraint)."""
    from kernel.solver import Features

    rpr = compile_strict(load_architecture("planar_3rpr"), form=form)
    out = solve(rpr, Options(poses="box", eps_scale=1.5, features=Features(contract=contract)))
    assert math.isclose(sum(out.meta["volumes"].values()), out.start_volume, rel_tol=1e-9)
    rng = np.random.default_rng(8)
    poses = _disc_poses(rpr, rng)
    assert out.meta["counts"]["feasible"] > 20
    for d in feasible_samples(out, rng, 30):
        legs = np.array([rpr_legs(d, p) for p in poses])
        assert legs.min() >= d[2] - 1e-9 and legs.max() <= d[2] + d[3] + 1e-9 and d[3] <= d[2], (d, form)
    pairs, lost = witnessed_samples(out, rng, 100)
    assert len(pairs) > 20
    for d, p in pairs:
        assert p[0] ** 2 + p[1] ** 2 <= 1600 * (1 + 1e-12), f"witness pose {p} outside the workspace disc"
        legs = rpr_legs(d, p)
        assert legs.min() < d[2] or legs.max() > d[2] + d[3], (d, p, form)
    # the others violate the design-only actuator constraint (at every pose: no witness pose needed)
    xlo, xhi = out.solver.paving.boxes("infeasible")
    assert np.all(xlo[lost, 3] > xhi[lost, 2] - 1e-9), "an infeasible box without a witness satisfies s <= L"


def test_contracted_stewart_segments_are_sound(stewart):
    """The Gough-Stewart platform contracted on its check segments (epsilon x 2): designs of feasible
    boxes keep every leg within [L, L + s] at both ends and random points of every segment; designs
    of boxes proved infeasible fail at a random pose of their witness pose box."""
    from kernel.solver import Features

    out = solve(stewart, Options(poses="segments", eps_scale=2.0, features=Features(contract=("outer", "inner"))))
    assert math.isclose(sum(out.meta["volumes"].values()), out.start_volume, rel_tol=1e-9)
    points = np.array([(np.array(c["lo"]) + np.array(c["hi"])) / 2 for c in stewart.meta["checkpoints"]])
    rng = np.random.default_rng(9)
    poses = [points[i] + lam * (points[j] - points[i]) for i in range(len(points)) for j in range(i + 1, len(points))
             for lam in (0.0, 1.0, *rng.uniform(size=3))]
    assert out.meta["counts"]["feasible"] > 100
    for d in feasible_samples(out, rng, 60):
        legs = np.array([stewart_legs(d, p) for p in poses])
        assert legs.min() >= d[4] - 1e-9 and legs.max() <= d[4] + d[5] + 1e-9 and d[5] <= d[4], d
    pairs, _ = witnessed_samples(out, rng, 150)
    assert len(pairs) == 150
    for d, p in pairs:
        legs = stewart_legs(d, p)
        assert legs.min() < d[4] or legs.max() > d[4] + d[5] or d[5] > d[4], (d, p)
