"""Where a constraint may be undefined, nothing is proved feasible: the guard path of contract.c's inner
contraction (ct_regions: a constraint undefined somewhere in the pose box, its guard's argument outside the
function's domain there, keeps those designs in the inner hull), and whole solves with the inner
contraction on top of it.

Toy constraints undefined on part of the pose box (1 / q, sqrt(q), log(q) with q across 0), or on a part
that moves with the design (log(q + a), a leg's reach under a square root, asin(q + a), b / (a - q)); the
values are computed from the sympy expressions with mpmath at 400 digits (undefined outside the real
domains; 40 digits would not tell a design 2^-1074 beyond a face from the face), at the corners of the
pose box, random poses, and the poses where the guard's argument reaches the edge of its domain (and just
beyond it). Seeded: every draw replays.
"""
from __future__ import annotations

import zlib

import mpmath
import numpy as np
import pytest
import sympy as sp

from generator import Architecture
from kernel.session import Options, solve
from kernel.solver import Features

a, b, q = sp.symbols("a b q", real=True)
R = sp.Rational

# name: (constraint, design ranges (a, b), pose range, the poses where the guard's argument is at its
# domain's edge for a design (a, b))
TOYS = {
    "inv_q": (a / q + b <= 10, ((-2, 2), (-1, 1)), (R(-1, 2), R(1, 2)), lambda d: [0.0]),
    "sqrt_q": (a * sp.sqrt(q) + b <= 2, ((-2, 2), (-1, 1)), (R(-1, 2), R(1, 2)), lambda d: [0.0]),
    "log_q": (a * sp.log(q) + b <= 1, ((-2, 2), (-1, 1)), (R(-1, 2), R(1, 2)), lambda d: [0.0]),
    "log_shift": (sp.log(q + a) - b <= 0, ((0, 1), (-1, 2)), (R(-1, 2), R(1, 2)), lambda d: [-d[0]]),
    "reach": (b - sp.sqrt(1 - (q - a) ** 2) <= 0, ((-1, 2), (-1, 1)), (R(-1, 2), R(1, 2)),
              lambda d: [d[0] - 1, d[0] + 1]),
    "asin": (sp.asin(q + a) + b <= 1, ((-1, 1), (-1, 1)), (R(-1, 2), R(1, 2)), lambda d: [-1 - d[0], 1 - d[0]]),
    "div_shift": (b / (a - q) <= 3, ((-1, 1), (-1, 1)), (R(-1, 2), R(1, 2)), lambda d: [d[0]]),
}


def _real(f, ok):
    def g(x):
        if not ok(x):
            raise ValueError("outside the domain")
        return f(x)
    return g


REAL = {"log": _real(mpmath.log, lambda x: x > 0), "sqrt": _real(mpmath.sqrt, lambda x: x >= 0),
        "asin": _real(mpmath.asin, lambda x: abs(x) <= 1)}


def exact_g(arch):
    """values(point) -> the constraint's g at (a, b, q), an mpf at 400 digits, or None where undefined."""
    f = sp.lambdify([a, b, q], arch.constraints[0].g, modules=[REAL, "mpmath"])

    def values(point):
        with mpmath.workdps(400):
            try:
                return [f(*(mpmath.mpf(float(x)) for x in point))]
            except (ValueError, ZeroDivisionError):
                return [None]
    return values


def _toy(name: str) -> Architecture:
    g, (ra, rb), rq, _ = TOYS[name]
    return Architecture(name=f"guard_{name}", design={a: ra, b: rb}, epsilon={a: R(1, 32), b: R(1, 32)},
                        pose={q: rq}, constraints={"c": g}, checkpoints=[{q: rq[0]}, {q: 0}, {q: rq[1]}])


def _poses(name: str, design, qlo: float, qhi: float, rng, count: int = 6) -> np.ndarray:
    """The corners of [qlo, qhi], random poses, and the domain edges for the design and the poses
    2^-30 beside them, those inside [qlo, qhi]."""
    edges = [e + s for e in TOYS[name][3](design) for s in (0.0, -2.0**-30, 2.0**-30)]
    ps = [qlo, qhi, *(qlo + rng.uniform(size=count) * (qhi - qlo)), *edges]
    return np.unique([p for p in ps if qlo <= p <= qhi])


def _designs(lo, hi, rng, count: int) -> np.ndarray:
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
    return np.vstack([corners, lo + rng.uniform(size=(count, 2)) * (hi - lo)])


def _holds(exact, design, poses, strict: bool = False) -> tuple[bool, bool]:
    """(defined and g <= 0 (g < 0 when strict) at every pose, undefined at some pose)."""
    gs = [exact(np.r_[design, p])[0] for p in poses]
    return all(g is not None and (g < 0 if strict else g <= 0) for g in gs), any(g is None for g in gs)


@pytest.fixture(scope="module")
def modules(compile_strict):
    return {(name, form): compile_strict(_toy(name), form=form) for name in TOYS
            for form in ("natural", "natural+gradient")}


@pytest.mark.parametrize("name", sorted(TOYS))
def test_the_inner_contraction_proves_nothing_where_a_constraint_is_undefined(name, modules):
    """Random design boxes and pose boxes across, at and beside the domain's edge, contracted with and
    without the outer contraction first and the gradient step: every design the inner contraction proves
    feasible (in the box, outside the inner hull) is defined and satisfies the constraint at every
    sampled pose of the pose box, the domain edges among them."""
    arch = _toy(name)
    exact = exact_g(arch)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    lo0 = np.array([float(p.lo) for p in arch.design])
    hi0 = np.array([float(p.hi) for p in arch.design])
    q0, q1 = float(arch.pose[0].lo), float(arch.pose[0].hi)
    proved = undefined = 0
    for _ in range(30):
        w = (hi0 - lo0) * rng.choice([0.5, 0.2, 0.05])
        lo = lo0 + rng.uniform(size=2) * (hi0 - lo0 - w)
        hi = lo + w
        edge = float(np.clip(rng.choice(TOYS[name][3]((lo + hi) / 2)), q0, q1))
        kind = rng.choice(["across", "from", "to", "at", "any"])
        qw = rng.choice([0.05, 0.3]) * (q1 - q0)
        qlo, qhi = {"across": (edge - qw / 2, edge + qw / 2), "from": (edge, edge + qw), "to": (edge - qw, edge),
                    "at": (edge, edge), "any": (q0 + rng.uniform() * (q1 - q0 - qw),) * 2}[kind]
        if kind == "any":
            qhi = qlo + qw
        qlo, qhi = max(qlo, q0), min(qhi, q1)
        for outer, gradient in ((False, False), (True, False), (True, True)):
            module = modules[(name, "natural+gradient" if gradient else "natural")]
            olo, ohi, ilo, ihi = module.contract(
                lo[:, None], hi[:, None], np.zeros(1, np.int64), np.array([[qlo]]), np.array([[qhi]]),
                np.ones((1, 1), np.uint64), np.array([outer]), np.zeros(1, np.uint8), gradient=gradient)
            if np.any(olo[:, 0] > ohi[:, 0]):
                continue  # (proved empty: the outer side, not this test's subject)
            for d in _designs(lo, hi, rng, 8):
                if np.all((ilo[:, 0] <= d) & (d <= ihi[:, 0])):
                    continue  # in the inner hull: nothing proved
                if not np.all((olo[:, 0] <= d) & (d <= ohi[:, 0])):
                    continue  # removed by the outer contraction
                ok, nan = _holds(exact, d, _poses(name, d, qlo, qhi, rng))
                assert ok, (f"{name}: design {d} proved feasible over q in [{qlo}, {qhi}] (outer={outer}, "
                            f"gradient={gradient}), but " + ("undefined at a pose" if nan else "violated at a pose"))
                proved += 1
            undefined += any(_holds(exact, d, _poses(name, d, qlo, qhi, rng))[1] for d in _designs(lo, hi, rng, 4))
    assert proved > 20 and undefined > 5, (proved, undefined)  # (the test sees both: 36 and 47 at least)


SOLVE_TOYS = ["reach", "asin"]  # (undefined on an open set: see test_solves_certify_no_design_on_a_closed_edge)
CONTRACTS = [("inner",), ("outer", "inner"), ("outer", "inner", "gradient"), ("outer", "inner", "gradient", "shave")]


def _check_feasible_boxes(name, arch, out, poses: str, rng) -> int:
    """Every corner and a random design of every feasible box: defined and satisfied at every pose of the
    pose set (the check points, or a grid of the pose range and the domain edges)."""
    exact = exact_g(arch)
    lo, hi = out.solver.paving.boxes("feasible")
    q0, q1 = float(arch.pose[0].lo), float(arch.pose[0].hi)
    for k in range(len(lo)):
        for d in _designs(lo[k], hi[k], rng, 1):
            ps = np.array([q0, 0.0, q1]) if poses == "points" else np.union1d(
                np.linspace(q0, q1, 9), _poses(name, d, q0, q1, rng, 0))
            ok, nan = _holds(exact, d, ps)
            assert ok, f"{name} {poses}: feasible box {lo[k]} .. {hi[k]}, design {d}: " + \
                ("undefined at a pose" if nan else "violated")
    return len(lo)


@pytest.mark.parametrize("contract", CONTRACTS, ids="+".join)
@pytest.mark.parametrize("name", SOLVE_TOYS)
def test_solves_with_the_inner_contraction_certify_no_undefined_design(name, contract, modules):
    """Whole solves on the check points, the check segments and the pose box, with each contractor
    combination that has the inner contraction: no design of a feasible box is undefined (or violated) at
    a pose of the pose set, and the solve does prove designs feasible."""
    arch = _toy(name)
    module = modules[(name, "natural+gradient" if "gradient" in contract else "natural")]
    rng = np.random.default_rng(zlib.crc32(f"{name} {contract}".encode()))
    for poses in ("points", "segments", "box"):
        out = solve(module, Options(poses=poses, features=Features(contract=contract)))
        assert _check_feasible_boxes(name, arch, out, poses, rng) > 10


# Toys whose boundary is met exactly in binary64 (the sums and products are exact): a logarithm whose
# argument reaches 0 at a design, a quotient whose divisor does, and a linear constraint.
FACE_TOYS = {
    "log_shift": (TOYS["log_shift"][0], TOYS["log_shift"][1], TOYS["log_shift"][2]),
    "div_shift": (TOYS["div_shift"][0], TOYS["div_shift"][1], TOYS["div_shift"][2]),
    "linear": (a + b * q <= 1, ((0, 2), (0, 1)), (0, 1)),
    # strict: g = 0 on a face the inner hull shares with a feasible box fails it
    "linear_strict": (a + b * q < 1, ((0, 2), (0, 1)), (0, 1)),
}
FACE_CONTRACTS = [(), ("outer",), ("inner",), ("outer", "inner"), ("outer", "inner", "gradient", "shave")]


def _face_toy(name: str) -> Architecture:
    g, (ra, rb), rq = FACE_TOYS[name]
    return Architecture(name=f"face_{name}", design={a: ra, b: rb}, epsilon={a: R(1, 16), b: R(1, 16)},
                        pose={q: rq}, constraints={"c": g}, checkpoints=[{q: rq[0]}, {q: rq[1]}])


def _corners(lo, hi) -> list[np.ndarray]:
    return [np.array([lo[0], lo[1]]), np.array([lo[0], hi[1]]), np.array([hi[0], lo[1]]), np.array([hi[0], hi[1]])]


def _face_solve(name, contract, poses, compile_strict):
    arch = _face_toy(name)
    module = compile_strict(arch, form="natural+gradient" if "gradient" in contract else "natural")
    return arch, solve(module, Options(poses=poses, features=Features(contract=contract)))


@pytest.mark.parametrize("contract", FACE_CONTRACTS, ids=lambda c: "+".join(c) or "none")
@pytest.mark.parametrize("name", sorted(FACE_TOYS))
def test_feasible_boxes_hold_on_the_faces_they_share(name, contract, compile_strict):
    """The kernel records the part of the outer box outside the inner hull as closed boxes (proved
    feasible, kernel/contraction.py difference) that share a face with the hull. Where the edge of a
    function's domain is met exactly (log(q + a) at a = 1/2 and q = -1/2, b / (a - q) at a = q), the face
    itself may be undefined: every corner of every feasible box is defined and satisfied at every pose
    of the pose set (the check points, or a grid of the pose box)."""
    for poses in ("points", "box"):
        arch, out = _face_solve(name, contract, poses, compile_strict)
        exact = exact_g(arch)
        q0, q1 = float(arch.pose[0].lo), float(arch.pose[0].hi)
        grid = np.array([q0, q1]) if poses == "points" else np.linspace(q0, q1, 9)
        lo, hi = out.solver.paving.boxes("feasible")
        strict = arch.constraints[0].strict
        for k in range(len(lo)):
            for d in _corners(lo[k], hi[k]):
                ok, nan = _holds(exact, d, grid, strict)
                assert ok, f"{name} {poses}: feasible box {lo[k]} .. {hi[k]}, corner {d}: " + \
                    ("undefined at a pose" if nan else "violated")


@pytest.mark.parametrize("contract", [("outer",), ("outer", "inner", "gradient", "shave")], ids="+".join)
def test_infeasible_boxes_violate_inside(contract, compile_strict):
    """What the outer contraction proves on the outer side: every design strictly outside the outer box
    violates at the witness. The kernel records that part as closed boxes sharing the outer box's face,
    so a design on such a face may hold (a + b q <= 1 on the check points q = 0 and 1 gives infeasible
    boxes such as [1/2, 1] x [1/2, 1] whose corner (1/2, 1/2) has g = 0 at q = 1: docs/method.md, "Boxes
    are closed"); the corners of each infeasible box moved inside by 2^-30 of its widths violate at its witness
    (400 digits)."""
    for name in ("linear", "linear_strict"):
        arch, out = _face_solve(name, contract, "points", compile_strict)
        exact = exact_g(arch)
        xlo, xhi = out.solver.paving.boxes("infeasible")
        wlo, whi = out.solver.paving.witnesses()
        have = np.flatnonzero(~np.isnan(wlo[:, 0]))
        assert len(have) > 10
        for k in have:
            inward = (xhi[k] - xlo[k]) * 2.0**-30
            for d in _corners(xlo[k] + inward, xhi[k] - inward):
                gs = [exact(np.r_[d, s])[0] for s in (wlo[k, 0], whi[k, 0])]
                assert all(g is None or g >= 0 if arch.constraints[0].strict else g is None or g > 0 for g in gs), \
                    f"{name}: infeasible box {xlo[k]} .. {xhi[k]}, design {d}: {gs}"
