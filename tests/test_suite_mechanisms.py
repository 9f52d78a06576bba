"""The suite of mechanisms for the defaults (benchmarks/mechanisms/: a planar 3-RRR, a Delta robot, a
five-bar, a 3-RPR on its whole box), each solved on its whole workspace box and checked against an
independent reference written here: numpy geometry coded by hand (circle intersections, arctan2 of
cross and dot products), not the architecture files' expressions (which use atan2 + acos of the law of
cosines, or distances).

- the compiled point values of each file agree with the reference (the file is the mechanism it says);
- soundness, with the default contractors (auto chooses witness poses on each): every design sampled in a feasible
  box (corners and random points) meets every constraint at every sampled pose of the workspace box
  (its corners, a grid over it, random poses); every design sampled in an infeasible box violates a
  constraint at a random pose of its witness pose box (or, without one, at some sampled pose);
- the volumes of the four categories add up to the allowed box.

The references (`REFERENCES`) and the sampled feasible share (`sampled_share`) are also used by
benchmarks/bench_suite.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
MECHANISMS = ROOT / "benchmarks" / "mechanisms"
DEG = math.pi / 180
TOL = 1e-9        # a reference value above -TOL counts as violated, above +TOL as not satisfied


# -- hand-written geometry -------------------------------------------------------------------------
def _circles(c1, r1, c2, r2, left: bool):
    """The intersection of the circles (c1, r1) and (c2, r2) of the plane (arrays [..., 2], radii [...])
    on the left of c1 -> c2 (left=True) or on its right; NaN where they do not meet."""
    d = c2 - c1
    dist = np.hypot(d[..., 0], d[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        a = (r1**2 - r2**2 + dist**2) / (2 * dist)
        h2 = r1**2 - a**2
        h = np.sqrt(np.where(h2 >= 0, h2, np.nan))
        e = d / dist[..., None]
    n = np.stack([-e[..., 1], e[..., 0]], axis=-1)         # e turned by +90 degrees
    return c1 + a[..., None] * e + (1.0 if left else -1.0) * h[..., None] * n


def _angle(u, v):
    """The signed angle from the plane vector u to v, in (-pi, pi]."""
    return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1])


def _cos_between(u, v):
    return (u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]) / (np.hypot(u[..., 0], u[..., 1]) * np.hypot(v[..., 0], v[..., 1]))


def _columns(a, k):
    return [a[:, i][:, None] for i in range(k)]


def _rows(a, k):
    return [a[:, i][None, :] for i in range(k)]


def _pairs(*arrays):
    return np.stack(np.broadcast_arrays(*arrays), axis=-1)


def _done(values):
    """(n, m, k) g values, +inf where the mechanism cannot be assembled (NaN geometry)."""
    g = np.stack(values, axis=-1)
    return np.where(np.isnan(g), np.inf, g)


def ref_planar_3rrr(design, pose):
    """g (n, m, 12) of the 3-RRR at designs (n, 3: r, l1, l2) x poses (m, 3: x, y, phi): per leg, the
    actuated angle from the inward radial within [10, 110] degrees, the elbow angle within [20, 160]."""
    R = 200.0
    r, l1, l2 = _columns(design, 3)
    x, y, phi = _rows(pose, 3)
    out = []
    for i in range(3):
        a = math.pi / 2 + 2 * math.pi * i / 3
        A = _pairs(R * math.cos(a) + 0 * x, R * math.sin(a) + 0 * x)
        C = _pairs(x + r * np.cos(a + phi), y + r * np.sin(a + phi))
        B = _circles(A, l1 + 0 * x, C, l2 + 0 * x, left=True)       # the elbow, counter-clockwise of A -> C
        inward = np.broadcast_to(np.array([-math.cos(a), -math.sin(a)]), B.shape)
        theta = _angle(inward, B - A)
        theta = np.where(theta < -math.pi / 2, theta + 2 * math.pi, theta)   # (angles past 180 degrees)
        gamma = np.abs(_angle(A - B, C - B))
        out += [10 * DEG - theta, theta - 110 * DEG, 20 * DEG - gamma, gamma - 160 * DEG]
    return _done(out)


def ref_delta3(design, pose):
    """g (n, m, 6) of the Delta at designs (n, 4: R, r, la, lb) x poses (m, 3: x, y, z): each upper
    arm's angle below the horizontal within [-30, 80] degrees; the elbow found as the intersection, in
    the arm's vertical plane, of the upper arm's circle and the lower arm's sphere, the outer one."""
    R, r, la, lb = _columns(design, 4)
    x, y, z = _rows(pose, 3)
    out = []
    for i in range(3):
        f = 2 * math.pi * i / 3
        px = x * math.cos(f) + y * math.sin(f) + r             # the platform joint, in the arm's frame
        py = -x * math.sin(f) + y * math.cos(f)
        with np.errstate(invalid="ignore"):
            radius = np.sqrt(np.where(lb**2 >= py**2, lb**2 - py**2, np.nan))  # the sphere cut by the plane
        S, P = _pairs(R + 0 * x, 0 * R + 0 * x), _pairs(px + 0 * R, z + 0 * R)   # (horizontal, vertical)
        E1 = _circles(S, la + 0 * x, P, radius, left=True)
        E2 = _circles(S, la + 0 * x, P, radius, left=False)
        E = np.where((E1[..., 0] >= E2[..., 0])[..., None], E1, E2)
        theta = np.arctan2(-E[..., 1], E[..., 0] - R)
        out += [-30 * DEG - theta, theta - 80 * DEG]
    return _done(out)


def ref_fivebar(design, pose):
    """g (n, m, 8) of the five-bar at designs (n, 3: d, l1, l2) x poses (m, 2: x, y): per arm, the
    actuated angle (the right one mirrored) within [15, 180] degrees, and the cosine of the elbow angle
    within [cos 160, cos 20] degrees."""
    d, l1, l2 = _columns(design, 3)
    x, y = _rows(pose, 2)
    P = _pairs(x + 0 * d, y + 0 * d)
    out = []
    for side in (-1, 1):
        A = _pairs(side * d / 2 + 0 * x, 0 * d + 0 * x)
        B = _circles(A, l1 + 0 * x, P, l2 + 0 * x, left=side < 0)   # both elbows outwards
        theta = np.arctan2(B[..., 1] - A[..., 1], B[..., 0] - A[..., 0])
        if side < 0:
            theta = np.where(theta < 0, theta + 2 * math.pi, theta)
        else:
            theta = math.pi - theta
        cos_gamma = _cos_between(A - B, P - B)
        c20 = math.cos(20 * DEG)
        out += [15 * DEG - theta, theta - math.pi, cos_gamma - c20, -c20 - cos_gamma]
    return _done(out)


def ref_rpr3_box(design, pose):
    """g (n, m, 6) of the 3-RPR at designs (n, 3: R, r, rho_min) x poses (m, 3: x, y, phi): every leg
    within [rho_min, 1.8 rho_min]."""
    R, r, rho_min = _columns(design, 3)
    x, y, phi = _rows(pose, 3)
    out = []
    for i in range(3):
        a = math.pi / 2 + 2 * math.pi * i / 3
        rho = np.hypot(x + r * np.cos(a + phi) - R * math.cos(a), y + r * np.sin(a + phi) - R * math.sin(a))
        out += [rho_min - rho, rho - 1.8 * rho_min]
    return _done(out)


@dataclass(frozen=True)
class Mechanism:
    name: str
    reference: object           # g(designs (n, d), poses (m, q)) -> (n, m, k)
    eps_scale: float            # the tests' coarse epsilon
    design: tuple               # ((lo, hi), ...) the allowed box, as the file gives it
    pose: tuple                 # the workspace box

    @property
    def file(self) -> Path:
        return MECHANISMS / f"{self.name}.py"


REFERENCES = {m.name: m for m in (
    Mechanism("planar_3rrr", ref_planar_3rrr, 4, ((20, 100), (50, 250), (50, 250)),
              ((-20, 20), (-20, 20), (-10 * DEG, 10 * DEG))),
    Mechanism("delta3", ref_delta3, 2, ((100, 250), (30, 80), (150, 300), (300, 500)),
              ((-100, 100), (-100, 100), (-450, -300))),
    Mechanism("fivebar", ref_fivebar, 2, ((20, 120), (60, 160), (80, 220)), ((-60, 60), (80, 160))),
    Mechanism("rpr3_box", ref_rpr3_box, 2, ((180, 260), (20, 60), (80, 180)),
              ((-25, 25), (-25, 25), (-15 * DEG, 15 * DEG))),
)}


def workspace_poses(mech: Mechanism, rng, n_random: int = 1500, grid: int = 7) -> np.ndarray:
    """Poses of the workspace box: a grid of `grid` values per parameter (its corners and faces among
    them) and `n_random` uniform ones."""
    lo, hi = np.array(mech.pose, dtype=float).T
    axes = [np.linspace(a, b, grid) for a, b in zip(lo, hi)]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
    return np.vstack([mesh, lo + rng.uniform(size=(n_random, len(lo))) * (hi - lo)])


def worst(mech: Mechanism, designs: np.ndarray, poses: np.ndarray, chunk: int = 2_000_000) -> np.ndarray:
    """Per design, the largest g of every constraint over the poses (n,): > 0 somewhere means infeasible."""
    step = max(1, chunk // (len(poses) * 12))
    return np.concatenate([mech.reference(designs[k:k + step], poses).max(axis=(1, 2))
                           for k in range(0, len(designs), step)])


def sampled_share(mech: Mechanism, n_designs: int = 20000, seed: int = 0, n_random: int = 1000,
                  grid: int = 7) -> float:
    """The share of `n_designs` uniform designs of the allowed box that meet every constraint at every
    sampled pose (a grid and random poses): an upper estimate of the feasible share, since a design may
    fail at a pose that was not sampled."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(mech.design, dtype=float).T
    designs = lo + rng.uniform(size=(n_designs, len(lo))) * (hi - lo)
    return float(np.mean(worst(mech, designs, workspace_poses(mech, rng, n_random, grid)) <= 0))


# -- the tests ----------------------------------------------------------------------------------------
NAMES = list(REFERENCES)


@pytest.fixture(scope="module")
def solved():
    """solved(name, contract) -> Results of `ivdesign solve FILE --poses box --eps-scale K [--contract C]`,
    each solved once."""
    import ivdesign

    done = {}

    def get(name, contract=None):
        if (name, contract) not in done:
            mech = REFERENCES[name]
            done[name, contract] = ivdesign.solve(str(mech.file), poses="box", eps_scale=mech.eps_scale,
                                                  contract=contract, quiet=True)
        return done[name, contract]
    return get


@pytest.mark.parametrize("name", NAMES)
def test_the_file_is_the_reference_mechanism(name, solved):
    """At random designs and poses (assemblable or not) the compiled module's point values of every
    constraint are the reference's, in the same order and units (NaN in the module exactly where the
    reference cannot assemble the mechanism, except the five-bar's elbow cosines, defined everywhere)."""
    import ivdesign

    mech = REFERENCES[name]
    arch = ivdesign.load(str(mech.file))
    assert [(p.lo, p.hi) for p in arch.design] == [tuple(map(float, b)) for b in mech.design]
    assert np.allclose([(p.lo, p.hi) for p in arch.pose], np.array(mech.pose, dtype=float), rtol=1e-15)
    assert not arch.checkpoints or name == "rpr3_box"
    module = solved(name).outcome.solver.module
    rng = np.random.default_rng(11)
    dlo, dhi = np.array(mech.design, dtype=float).T
    plo, phi = np.array(mech.pose, dtype=float).T
    designs = dlo + rng.uniform(size=(3000, len(dlo))) * (dhi - dlo)
    poses = plo + rng.uniform(size=(3000, len(plo))) * (phi - plo)
    got = module.point(designs, poses)
    want = np.array([mech.reference(designs[k:k + 1], poses[k:k + 1])[0, 0] for k in range(len(designs))])
    assert got.shape == want.shape
    finite = np.isfinite(want)
    assert finite.mean() > 0.5
    assert np.allclose(got[finite], want[finite], rtol=1e-9, atol=1e-9)
    undefined = np.isnan(got)
    assert not np.any(finite & undefined)
    angles = [0, 1, 4, 5] if name == "fivebar" else slice(None)   # (the five-bar's elbow cosines are
    assert np.array_equal(undefined[:, angles], ~finite[:, angles])  # polynomials, defined everywhere)


@pytest.mark.parametrize("contract", [None], ids=["default"])  # (auto: witness poses of its choice)
@pytest.mark.parametrize("name", NAMES)
def test_solve_on_the_whole_box_is_sound(name, contract, solved):
    """Feasible boxes hold at every sampled pose for corners and random points; infeasible boxes fail
    at their witness pose; the four volumes add up to the allowed box."""
    mech = REFERENCES[name]
    res = solved(name, contract)
    assert res.complete
    shares, volumes = res.shares, res.volumes
    assert math.isclose(sum(shares.values()), 1.0, rel_tol=1e-9)
    assert math.isclose(sum(volumes.values()), res.meta["apb_volume"], rel_tol=1e-9)
    assert math.isclose(res.meta["apb_volume"], math.prod(b - a for a, b in mech.design), rel_tol=1e-12)
    rng = np.random.default_rng(5)
    poses = workspace_poses(mech, rng)

    # feasible: a random corner and a random point of (up to) 1500 boxes, and every corner of 5 of them
    flo, fhi = res.boxes("feasible")
    assert len(flo) >= 10, f"{name}: only {len(flo)} feasible boxes"
    picks = rng.choice(len(flo), size=min(1500, len(flo)), replace=False)
    designs = [np.where(rng.integers(0, 2, flo.shape[1]) == 1, fhi[k], flo[k]) for k in picks]
    designs += [flo[k] + rng.uniform(size=flo.shape[1]) * (fhi[k] - flo[k]) for k in picks]
    for k in picks[:5]:
        designs += [np.where(np.array(bits) == 1, fhi[k], flo[k])
                    for bits in np.ndindex(*(2,) * flo.shape[1])]
    designs = np.array(designs)
    w = worst(mech, designs, poses)
    assert np.all(w <= TOL), f"{name}: feasible design {designs[np.argmax(w)]} violates by {w.max():g}"

    # infeasible: a random design of (up to) 150 boxes at a random pose of its witness pose box
    ilo, ihi = res.boxes("infeasible")
    wlo, whi = res.witnesses()
    assert len(ilo) >= 10, f"{name}: only {len(ilo)} infeasible boxes"
    have = ~np.isnan(wlo[:, 0])
    picks = rng.choice(np.flatnonzero(have), size=min(150, int(have.sum())), replace=False)
    for k in picks:
        design = ilo[k] + rng.uniform(size=ilo.shape[1]) * (ihi[k] - ilo[k])
        pose = wlo[k] + rng.uniform(size=wlo.shape[1]) * (whi[k] - wlo[k])
        g = mech.reference(design[None], pose[None])[0, 0]
        assert g.max() > -TOL, f"{name}: infeasible box {k}: design {design} meets every constraint at its witness {pose}"
    # (none of these files has a constraint on the design alone: a box without a witness pose must
    # still fail somewhere in the workspace)
    lost = np.flatnonzero(~have)
    if len(lost):
        designs = ilo[lost] + rng.uniform(size=(len(lost), ilo.shape[1])) * (ihi[lost] - ilo[lost])
        assert np.all(worst(mech, designs, poses) > -TOL)


@pytest.mark.parametrize("name", NAMES)
def test_feasible_share_is_below_the_sampled_estimate(name, solved):
    """The certified feasible share cannot exceed the sampled one (beyond sampling noise), and the suite's
    ranges leave both sides of the boundary: the sampled share is between 10% and 70%."""
    mech = REFERENCES[name]
    estimate = sampled_share(mech, n_designs=3000, n_random=300, grid=5, seed=3)
    assert 0.10 <= estimate <= 0.70, estimate
    assert solved(name).shares["feasible"] <= estimate + 3 * math.sqrt(estimate * (1 - estimate) / 3000)
