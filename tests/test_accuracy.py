"""Accuracy and singularity (issue 4, sections 1-3): the inverse Jacobian generated in C, the paper's
test and the certified test, regularity; checked against numpy and mpmath at points of the pairs."""
from __future__ import annotations

import textwrap

import mpmath
import numpy as np
import pytest
import sympy as sp

from conftest import exact_g
import architectures.active_wrist as aw
from generator import Architecture, generate, load_architecture
from generator.errors import ArchitectureError, IvdesignError

DX = np.array([1, 1, 1, 1 / 250, 1 / 250, 1 / 250])   # the wrist's defaults
DRHO = 0.1


def _apb(arch):
    return np.array([p.lo for p in arch.design]), np.array([p.hi for p in arch.design])


def _ws(arch):
    return np.array([p.lo for p in arch.pose]), np.array([p.hi for p in arch.pose])


def _worst_error(jinv: np.ndarray, drho: float) -> np.ndarray:
    """The true worst pose error per coordinate at points: sum_i |J_ki| Delta rho, J = inv(J^-1)."""
    return np.abs(np.linalg.inv(jinv)).sum(axis=-1) * drho


@pytest.fixture(scope="module")
def exact_jinv(wrist_arch):
    """J^-1 of the wrist at a point, in mpmath (50 digits)."""
    symbols = wrist_arch.design_symbols + wrist_arch.pose_symbols
    f = sp.lambdify(symbols, wrist_arch.inverse_jacobian_matrix(), modules="mpmath")

    def at(design, pose):
        with mpmath.workdps(50):
            return mpmath.matrix(f(*[mpmath.mpf(float(v)) for v in list(design) + list(pose)]))
    return at


@pytest.fixture(scope="module")
def point_jinv(wrist_arch):
    symbols = wrist_arch.design_symbols + wrist_arch.pose_symbols
    matrix = wrist_arch.inverse_jacobian_matrix()
    fs = [[sp.lambdify(symbols, matrix[i, k], modules="numpy") for k in range(6)] for i in range(6)]

    def at(design, pose):  # (n, 6), (n, 6) -> (n, 6, 6)
        cols = [design[:, j] for j in range(design.shape[1])] + [pose[:, j] for j in range(pose.shape[1])]
        out = np.empty((design.shape[0], 6, 6))
        for i in range(6):
            for k in range(6):
                out[:, i, k] = fs[i][k](*cols)
        return out
    return at


def _assemblable(module, design, pose):
    """Points where every leg can be assembled with margin (the J^-1 of equation 8 is defined)."""
    g = module.point(design, pose)
    minus_reach = g[:, [3 * i + 2 for i in range(6)]]   # leg assembly constraints: -reach <= 0
    return np.all(minus_reach < -1e3, axis=1)


def _random_pairs(module, arch, n, rng, design_scale, pose_scale):
    """Small random pairs around points where the mechanism can be assembled."""
    lo, hi = _apb(arch)
    qlo, qhi = _ws(arch)
    keep_d, keep_q = [], []
    while sum(len(k) for k in keep_d) < n:
        d = lo + (hi - lo) * rng.random((4 * n, 6))
        q = qlo + (qhi - qlo) * rng.random((4 * n, 6))
        ok = _assemblable(module, d, q)
        keep_d.append(d[ok])
        keep_q.append(q[ok])
    d, q = np.concatenate(keep_d)[:n], np.concatenate(keep_q)[:n]
    dw = (hi - lo) * design_scale * rng.random((n, 6))
    qw = (qhi - qlo) * pose_scale * rng.random((n, 6))
    return np.minimum(d, hi - dw), np.minimum(d, hi - dw) + dw, np.minimum(q, qhi - qw), np.minimum(q, qhi - qw) + qw


def _inside(rng, lo, hi, k):
    """k points of each box (rows), corners among them."""
    t = rng.random((k,) + lo.shape)
    t[0], t[1] = 0.0, 1.0
    return lo + (hi - lo) * t


# -- the module and its metadata ------------------------------------------------------------------
def test_meta_lists_actuators_error_coordinates_and_defaults(wrist):
    acc = wrist.meta["accuracy"]
    assert wrist.has_accuracy and wrist.n_actuators == 6
    assert acc["error_coordinates"] == ["x", "y", "z_r", "phi1", "phi2", "phi3"]
    assert acc["inverse_jacobian"] == "derived" and len(acc["actuators"]) == 6
    dx_lo, dx_hi, dr_lo, dr_hi = wrist.accuracy_defaults()
    assert np.all(dx_lo <= DX) and np.all(DX <= dx_hi) and np.all(dr_lo <= DRHO) and np.all(DRHO <= dr_hi)


def test_modules_without_actuators_have_no_accuracy_code():
    gen = generate(load_architecture("planar_3rpr"))
    assert not any("accuracy" in name or "jinv" in name for name in gen.files)
    assert not any("ivd_accuracy" in text for text in gen.files.values())
    assert gen.accuracy is False


def test_call_time_overrides_and_their_errors(wrist):
    lo, hi, qlo, qhi = np.array([540, 150, .3, .3, 800, 1800.]), np.array([541, 151, .301, .301, 801, 1801.]), \
        np.zeros(6), np.zeros(6)
    base = wrist.accuracy(lo, hi, qlo, qhi)
    loose = wrist.accuracy(lo, hi, qlo, qhi, delta_rho=1e-6)
    tight = wrist.accuracy(lo, hi, qlo, qhi, delta_x={"x": 1e-9})
    assert loose.certified[0] == 1 and tight.certified[0] == -1
    assert np.allclose(loose.error_hi * 0.1 / 1e-6, base.error_hi, rtol=1e-6)
    for bad in ({"delta_x": [1, 1, 1]}, {"delta_x": {"w": 1}}, {"delta_rho": -1.0}, {"delta_x": [1] * 5 + [0]},
                {"delta_rho": float("nan")}):
        with pytest.raises(IvdesignError):
            wrist.accuracy(lo, hi, qlo, qhi, **bad)


# -- soundness against points ---------------------------------------------------------------------
def test_enclosures_contain_the_exact_matrices_mpmath(wrist, wrist_arch, exact_jinv):
    rng = np.random.default_rng(4)
    dlo, dhi, qlo, qhi = _random_pairs(wrist, wrist_arch, 12, rng, 1e-3, 1e-3)
    res = wrist.accuracy(dlo, dhi, qlo, qhi, matrices=True)
    proved = 0
    for j in range(len(dlo)):
        for d, q in zip(_inside(rng, dlo[j], dhi[j], 4), _inside(rng, qlo[j], qhi[j], 4)):
            with mpmath.workdps(50):
                proved += _contains_exact(res, j, exact_jinv(d, q))
    assert proved >= 20


def _contains_exact(res, j, a) -> int:
    """Assert that pair j's enclosures contain the exact J^-1 `a` (mpmath) and, where regularity is proved,
    the exact J and worst pose error (delta rho 1/10); 1 if they were checked, 0 if not proved regular."""
    for i in range(6):
        for k in range(6):
            assert res.a_lo[j, i, k] <= a[i, k] <= res.a_hi[j, i, k]
    if res.regular[j] != 1:
        return 0
    inv = a ** -1
    for k in range(6):
        e = mpmath.fsum(abs(inv[k, i]) for i in range(6)) / 10
        assert res.error_lo[j, k] <= e <= res.error_hi[j, k]
        for i in range(6):
            assert res.j_lo[j, k, i] <= inv[k, i] <= res.j_hi[j, k, i]
    return 1


def test_certified_bound_contains_the_true_pose_error(wrist, wrist_arch, point_jinv):
    rng = np.random.default_rng(5)
    dlo, dhi, qlo, qhi = _random_pairs(wrist, wrist_arch, 3000, rng, 0.01, 0.01)
    res = wrist.accuracy(dlo, dhi, qlo, qhi)
    assert np.mean(res.regular == 1) > 0.3
    assert {-1, 1} <= set(res.certified.tolist()), "the test decides both ways on small pairs"
    for k in range(4):
        t = rng.random(dlo.shape)
        t[:, :] = 0 if k == 0 else (1 if k == 1 else t)
        d, q = dlo + (dhi - dlo) * t, qlo + (qhi - qlo) * rng.random(qlo.shape)
        err = _worst_error(point_jinv(d, q), DRHO)
        reg = res.regular == 1
        slack = 1e-9 * np.abs(err)
        assert np.all(err[reg] >= res.error_lo[reg] - slack[reg]) and np.all(err[reg] <= res.error_hi[reg] + slack[reg])
        sat, vio = res.certified == 1, res.certified == -1
        assert np.all(err[sat] <= DX * (1 + 1e-9)), "certified-satisfied pairs never exceed DeltaX"
        assert np.all(np.any(err[vio] > DX * (1 - 1e-9), axis=1)), "certified-violated pairs always do"
        # the paper's -1 is sound too (U_i < Delta rho implies a violation), its 1 is not a proof
        assert np.all(np.any(err[res.paper == -1] > DX * (1 - 1e-9), axis=1))


def test_wrist_defaults_bind_inside_the_allowed_box(wrist, wrist_arch):
    """At the check points, some designs of the APB that reach every check point meet the default
    requirement, some do not (point samples: numpy inverse of the point J^-1)."""
    rng = np.random.default_rng(6)
    lo, hi = _apb(wrist_arch)
    d = lo + (hi - lo) * rng.random((400, 6))
    meets = np.ones(len(d), bool)
    reach = np.ones(len(d), bool)
    for c in wrist_arch.checkpoints:
        q = np.array(c.lo)
        reach &= np.all(wrist.point(d, q) <= 0, axis=1)
        res = wrist.accuracy(d, d, q, q, matrices=True)
        a = 0.5 * (res.a_lo + res.a_hi)
        fine = np.all(np.isfinite(a), axis=(1, 2))
        err = np.full((len(d), 6), np.inf)
        err[fine] = _worst_error(a[fine], DRHO)
        meets &= np.all(err <= DX, axis=1)
    share = meets[reach].mean()
    assert reach.sum() > 100 and 0.1 < share < 0.9, share


# -- the two tests differ; regularity ---------------------------------------------------------------
a_, q_ = sp.symbols("a q", real=True)


def _planar(name, pose, jinv, dx=1, drho=1, design=None):
    return Architecture(name=name, design=design or {a_: (sp.Rational(2, 5), sp.Rational(1, 2))},
                        epsilon={a_: sp.Rational(1, 100)}, pose=pose, constraints={"c": a_ * q_ - 10 <= 0},
                        inverse_jacobian=jinv, error_coordinates=["u", "v"],
                        accuracy={"delta_x": [dx, dx], "delta_rho": drho})


def test_paper_test_says_satisfied_where_the_certified_test_proves_violation(compile_strict):
    """J^-1 = [[1, a], [a, 1]], a in [0.4, 0.5], DeltaX = Delta rho = 1: U_i = 1 + a >= 1, so the paper's
    F_a returns 1, but J = [[1, -a], [-a, 1]] / (1 - a^2) gives the pose error 1 / (1 - a) > 1.6 > DeltaX:
    the requirement fails for every design (the paper's test is necessary, not sufficient)."""
    m = compile_strict(_planar("crafted_2dof", {q_: (0, 1)}, [[1, a_], [a_, 1]]))
    res = m.accuracy([0.4], [0.5], [0.0], [1.0], matrices=True)
    assert res.paper[0] == 1 and res.certified[0] == -1 and res.regular[0] == 1
    assert 1 / (1 - 0.4) >= res.error_lo[0, 0] and res.error_hi[0, 0] >= 1 / (1 - 0.5)
    # with a looser DeltaX the certified test proves it
    assert m.accuracy([0.4], [0.5], [0.0], [1.0], delta_x=[2.5, 2.5]).certified[0] == 1


def test_singular_configurations_are_never_certified_regular(compile_strict, wrist, wrist_arch):
    """J^-1 = [[a, q], [q, 1]]: det = a - q^2 vanishes at q = sqrt(a)."""
    m = compile_strict(_planar("singular_2dof", {q_: (0, 2)}, [[a_, q_], [q_, 1]],
                               design={a_: (sp.Rational(9, 10), sp.Rational(11, 10))}))
    lo, hi = [0.9], [1.1]
    at_point = m.accuracy([1.0], [1.0], [1.0], [1.0])       # exactly singular
    around = m.accuracy(lo, hi, [0.5], [1.5])                # every design is singular somewhere
    regular = m.accuracy(lo, hi, [0.0], [0.5])
    assert at_point.regular[0] == 0 and at_point.certified[0] == 0
    # ... and violates the bound everywhere (the worst error is at least 1.85 > DeltaX = 1 on the whole pair,
    # singular or not): proved by a pose error the sensors allow, without J
    assert around.regular[0] == -1 and around.certified[0] == -1
    assert regular.regular[0] == 1
    # not every design of [0.9, 1.1] x q in [0.9, 1.0] is singular (a = 1.1 is not): never -1
    assert m.accuracy(lo, hi, [0.9], [1.0]).regular[0] == 0
    # the wrist with a leg close to horizontal (the square root of equation 8 reaches 0): never regular
    d = np.array([550.0, 130.0, 0.18, 0.18, 500.0, 1800.0])
    xs = np.linspace(-100, 100, 201)
    q = np.zeros((len(xs), 6))
    q[:, 0] = xs
    g = wrist.point(np.tile(d, (len(xs), 1)), q)[:, 2]   # leg 0: -reach <= 0
    cross = np.nonzero(np.diff(np.sign(g)))[0]
    assert len(cross), "a pose where leg 0 is horizontal"
    box_lo, box_hi = q[cross[0]].copy(), q[cross[0] + 1].copy()
    res = wrist.accuracy(d, d, box_lo, box_hi)
    assert res.regular[0] != 1 and res.certified[0] != 1 and res.paper[0] != 1


def test_the_witness_poses_of_the_built_in_tests(compile_strict):
    """An accuracy violation holds at every point of its pair: the boxes it proves infeasible keep their
    piece as witness, and the pose error exceeds its bound at every design of the box and pose of the
    piece (sampled, from J = (J^-1)^-1 in numpy). A singularity violation is a singular pose somewhere in
    the piece: those boxes keep no witness pose box (NaN)."""
    from kernel.session import Options, solve

    crafted = compile_strict(_planar("crafted_2dof", {q_: (0, 1)}, [[1, a_], [a_, 1]]))
    out = solve(crafted, Options(poses="box", require="accuracy"))
    xlo, xhi = out.solver.paving.boxes("infeasible")
    wlo, whi = out.solver.paving.witnesses()
    assert len(xlo) > 0 and not np.isnan(wlo).any()
    rng = np.random.default_rng(12)
    for k in range(len(xlo)):
        a = xlo[k, 0] + rng.uniform(size=20) * (xhi[k, 0] - xlo[k, 0])
        J = np.linalg.inv(np.array([[np.ones_like(a), a], [a, np.ones_like(a)]]).transpose(2, 0, 1))
        error = np.abs(J).sum(axis=2)  # |J| Delta rho with Delta rho = 1, against Delta X = 1
        assert np.all(error.max(axis=1) > 1), "an accuracy witness where the bound holds"
    singular = compile_strict(_planar("singular_2dof", {q_: (0, 2)}, [[a_, q_], [q_, 1]],
                                      design={a_: (sp.Rational(9, 10), sp.Rational(11, 10))}))
    out = solve(singular, Options(poses="box", require="singularity"))
    assert out.meta["volumes"]["infeasible"] > 0
    wlo, _ = out.solver.paving.witnesses()
    assert np.isnan(wlo).all(), "a singularity violation kept a pose box as if it held at every pose of it"


# -- explicit J^-1 of equation (12) vs the derived one -------------------------------------------------
def test_explicit_and_derived_inverse_jacobians_agree(wrist_arch, compile_strict):
    """d rho / d (x, y, z_r) equals the translation columns of equation (12), and d rho / d phi equals its
    rotation columns times W(phi) (omega = W phi'), W found from the rotation matrix itself."""
    explicit = aw.explicit_architecture()
    symbols = wrist_arch.design_symbols + wrist_arch.pose_symbols
    f_der = sp.lambdify(symbols, wrist_arch.inverse_jacobian_matrix(), modules="mpmath")
    f_exp = sp.lambdify(symbols, explicit.inverse_jacobian_matrix(), modules="mpmath")
    phis = (aw.phi1, aw.phi2, aw.phi3)
    f_rot = sp.lambdify(phis, aw.rot, modules="mpmath")
    f_drot = [sp.lambdify(phis, sp.diff(aw.rot, p), modules="mpmath") for p in phis]
    lo, hi = _apb(wrist_arch)
    qlo, qhi = _ws(wrist_arch)
    rng = np.random.default_rng(7)
    checked = 0
    with mpmath.workdps(40):
        while checked < 10:
            d, q = lo + (hi - lo) * rng.random(6), qlo + (qhi - qlo) * rng.random(6)
            args = [mpmath.mpf(float(v)) for v in list(d) + list(q)]
            try:
                der, exp_ = mpmath.matrix(f_der(*args)), mpmath.matrix(f_exp(*args))
            except (ValueError, TypeError):
                continue
            if any(mpmath.im(v) != 0 for v in der):  # a leg that cannot be assembled
                continue
            ph = args[-3:]
            rt = mpmath.matrix(f_rot(*ph)).T
            w = mpmath.matrix(3, 3)
            for j in range(3):
                s = mpmath.matrix(f_drot[j](*ph)) * rt   # skew(omega_j)
                w[0, j], w[1, j], w[2, j] = s[2, 1], s[0, 2], s[1, 0]
            for i in range(6):
                for k in range(3):
                    assert abs(der[i, k] - exp_[i, k]) < mpmath.mpf(10) ** -30
                for j in range(3):
                    rot = mpmath.fsum(exp_[i, 3 + m] * w[m, j] for m in range(3))
                    assert abs(der[i, 3 + j] - rot) < mpmath.mpf(10) ** -30 * (1 + abs(rot))
            checked += 1
    # the explicit form compiles too, and its enclosures contain its exact values
    m = compile_strict(explicit)
    assert m.meta["accuracy"]["inverse_jacobian"] == "explicit"
    d, q = np.array([525.0, 155.0, 0.35, 0.35, 900.0, 1800.0]), np.array([10, -20, 30, 0.1, -0.1, 0.2])
    res = m.accuracy(d, d + 1e-3, q, q + 1e-4, matrices=True)
    with mpmath.workdps(40):
        exact = mpmath.matrix(f_exp(*[mpmath.mpf(float(v)) for v in list(d) + list(q)]))
    assert all(res.a_lo[0, i, k] <= exact[i, k] <= res.a_hi[0, i, k] for i in range(6) for k in range(6))
    assert res.regular[0] == 1


# -- validation of the architecture keywords -------------------------------------------------------------
HEADER = """\
import sympy as sp
from generator import Architecture
a, b = sp.symbols("a b")
q, p = sp.symbols("q p")
"""


def _error(tmp_path, extra: str) -> str:
    body = ("architecture = Architecture(name='toy', design={a: (0, 1), b: (1, 2)}, epsilon={a: 0.1, b: 0.1},\n"
            "    pose={q: (-1, 1), p: (0, 1)}, constraints={'c': a*q <= b},\n" + extra + ")\n")
    path = tmp_path / "toy.py"
    path.write_text(HEADER + textwrap.dedent(body))
    with pytest.raises(ArchitectureError) as info:
        load_architecture(str(path))
    message = str(info.value)
    assert "\n" not in message and "toy.py" in message
    return message


@pytest.mark.parametrize("extra, words", [
    ("inverse_jacobian=[[a, q], [b, q], [1, 1]]", "inverse_jacobian: is 3 x 2: it must be square"),
    ("inverse_jacobian=[[a, q], [b]]", "inverse_jacobian: row 1 has 1 entries"),
    ("inverse_jacobian=[[a, q], [b, sp.Symbol('w')]]", "inverse_jacobian entry (1, 1): uses symbol 'w'"),
    ("actuators=[a*q, b*p, q]", "actuators: 3 actuators and 2 error coordinates"),
    ("actuators=[a*q, sp.Symbol('w')*p]", "actuator 1: uses symbol 'w'"),
    ("actuators=[a*q, sp.floor(p)]", "actuator 1: function 'floor' is not supported"),
    ("actuators=[a*q, b*p], error_coordinates=[q, a]", "error_coordinates: 'a' is not a pose parameter"),
    ("actuators=[a*q], error_coordinates=[q, q]", "error_coordinates: 'q' is given twice"),
    ("error_coordinates=[q]", "error_coordinates: given without actuators"),
    ("accuracy={'delta_x': [1, 1], 'delta_rho': 1}", "accuracy: given without actuators"),
    ("actuators=[a*q, b*p], accuracy={'delta_x': {q: 1, p: -1}, 'delta_rho': 1}",
     "accuracy delta_x of 'p': must be > 0"),
    ("actuators=[a*q, b*p], accuracy={'delta_x': {q: 1}, 'delta_rho': 1}", "accuracy delta_x: gives no bound for p"),
    ("actuators=[a*q, b*p], accuracy={'delta_x': [1, 1], 'delta_rho': 0}", "accuracy delta_rho: must be > 0"),
    ("actuators=[a*q, b*p], accuracy={'delta_x': [1, 1], 'delta_rh': 1}", "accuracy: unknown key 'delta_rh'"),
    ("actuators=[a*q, b*p], accuracy={'delta_x': [1, 1], 'delta_rho': 'x'}", "accuracy delta_rho: 'x' is not a number"),
    ("actuators=[a*q, b*p], inverse_jacobian=[[1, 0, 0], [0, 1, 0], [0, 0, 1]], error_coordinates=['u', 'v', 'w']",
     "inverse_jacobian: has 3 rows but 2 actuators"),
    ("actuators=[a*b, b]", "actuators: depend on no error coordinate"),
])
def test_bad_accuracy_keywords(tmp_path, extra, words):
    assert words in _error(tmp_path, extra)


def test_good_accuracy_keywords():
    arch = Architecture(name="toy", design={a_: (0, 1)}, epsilon={a_: 0.1}, pose={q_: (-1, 1)},
                        constraints={"c": a_ * q_ <= 1}, actuators=[a_ * q_ ** 2],
                        accuracy={"delta_x": {q_: sp.Rational(1, 3)}, "delta_rho": 1})
    assert arch.error_coordinates == ["q"] and arch.inverse_jacobian_matrix() == sp.Matrix([[2 * a_ * q_]])
    lo, hi = arch.accuracy.delta_x_bounds[0]
    assert lo <= 1 / 3 <= hi and lo < hi


# -- the centred forms at the paper's epsilon (mean-value J^-1, Krawczyk enclosure of J) ----------------
EPS = np.array([10, 10, np.radians(2.8), np.radians(2.8), 100, 100])   # the wrist's epsilon


def _eps_pairs(wrist_arch, n, rng, scale=1.0, pose_width=None):
    """n epsilon-sized design boxes (times scale) inside the APB, each with a check point (or, with
    pose_width, a pose box of those widths around it)."""
    lo, hi = _apb(wrist_arch)
    eps = EPS * scale
    dlo = lo + (hi - lo - eps) * rng.random((n, 6))
    pts = np.array([c.lo for c in wrist_arch.checkpoints])[rng.integers(0, 8, n)]
    if pose_width is None:
        return dlo, dlo + eps, pts, pts.copy()
    qlo, qhi = _ws(wrist_arch)
    q0 = np.clip(pts - pose_width / 2, qlo, qhi - pose_width)
    return dlo, dlo + eps, q0, q0 + pose_width


def test_centred_enclosures_contain_the_exact_matrices_mpmath(wrist, wrist_arch, exact_jinv):
    """Epsilon-sized design boxes (where the centred forms are used), at check points and on small pose
    boxes: the enclosures of J^-1 and of J contain the exact matrices (50 digits) at points of the pair."""
    rng = np.random.default_rng(41)
    proved = 0
    for pose_width in (None, np.array([4, 4, 10, 0.01, 0.01, 0.01])):
        dlo, dhi, qlo, qhi = _eps_pairs(wrist_arch, 40, rng, 0.5, pose_width)
        res = wrist.accuracy(dlo, dhi, qlo, qhi, matrices=True)
        keep = np.nonzero(np.all(np.isfinite(res.a_lo), axis=(1, 2)))[0][:12]
        for j in keep:
            for d, q in zip(_inside(rng, dlo[j], dhi[j], 3), _inside(rng, qlo[j], qhi[j], 3)):
                with mpmath.workdps(50):
                    a = exact_jinv(d, q)
                    if any(mpmath.im(v) != 0 for v in a):
                        continue   # a leg that cannot be assembled at this point (allowed inside the pair)
                    proved += _contains_exact(res, j, a)
    assert proved >= 20


@pytest.mark.parametrize("scale, pose_width", [(1.0, None), (0.5, None), (0.5, np.array([2, 2, 5, 5e-3, 5e-3, 5e-3]))])
def test_centred_certified_test_is_sound_and_decides(wrist, wrist_arch, point_jinv, scale, pose_width):
    """At the paper's epsilon the certified test proves regularity for a good share of the pairs where
    J^-1 is defined (3.9% before the centred forms), and its answers hold at sampled points."""
    rng = np.random.default_rng(42)
    dlo, dhi, qlo, qhi = _eps_pairs(wrist_arch, 1500, rng, scale, pose_width)
    res = wrist.accuracy(dlo, dhi, qlo, qhi)
    defined = res.paper == 1   # implies J^-1 defined and continuous on the whole pair (the wrist passes it there)
    reg = res.regular == 1
    assert defined.sum() > 1000 and reg[defined].mean() > (0.4 if scale == 1.0 else 0.6), reg[defined].mean()
    if scale < 1.0:
        assert {-1, 1} <= set(res.certified.tolist())
    sat, vio = res.certified == 1, res.certified == -1
    for k in range(6):
        t = rng.random(dlo.shape)
        if k < 2:
            t[:] = k
        d, q = dlo + (dhi - dlo) * t, qlo + (qhi - qlo) * rng.random(qlo.shape)
        ok = _assemblable(wrist, d, q)
        err = _worst_error(point_jinv(d[ok], q[ok]), DRHO)
        r, s_, v = reg[ok], sat[ok], vio[ok]
        elo, ehi = res.error_lo[ok], res.error_hi[ok]
        slack = 1e-9 * np.abs(err)
        assert np.all(err[r] >= elo[r] - slack[r]) and np.all(err[r] <= ehi[r] + slack[r])
        assert np.all(err[s_] <= DX * (1 + 1e-9)), "certified-satisfied pairs never exceed DeltaX"
        assert np.all(np.any(err[v] > DX * (1 - 1e-9), axis=1)), "certified-violated pairs always do"


# -- cutting undecided design boxes inside the test; results reused across the stroke s --------------------
def test_cut_boxes_decide_at_the_papers_epsilon_and_hold_at_points(wrist, wrist_arch, point_jinv):
    """Epsilon-sized design boxes at the check points: the certified test (cutting the boxes it leaves
    undecided) proves a good share satisfied (0.6% without the cuts) and some violated, and its verdicts
    hold at sampled designs, corners among them (numpy inverse of the point J^-1)."""
    rng = np.random.default_rng(43)
    dlo, dhi, qlo, qhi = _eps_pairs(wrist_arch, 600, rng)
    res = wrist.accuracy(dlo, dhi, qlo, qhi)
    sat, vio, reg = res.certified == 1, res.certified == -1, res.regular == 1
    assert sat.mean() > 0.10 and vio.mean() > 0.01, (sat.mean(), vio.mean())
    assert np.all(reg[sat]), "a satisfied pair is proved regular"
    for k in range(24):
        t = rng.random(dlo.shape)
        if k < 2:
            t[:] = k
        d = dlo + (dhi - dlo) * t
        ok = _assemblable(wrist, d, qlo)
        err = _worst_error(point_jinv(d[ok], qlo[ok]), DRHO)
        s_, v, r = sat[ok], vio[ok], reg[ok]
        slack = 1e-9 * np.abs(err)
        assert np.all(err[s_] <= DX * (1 + 1e-9)), "certified-satisfied pairs never exceed DeltaX"
        assert np.all(np.any(err[v] > DX * (1 - 1e-9), axis=1)), "certified-violated pairs always do"
        assert np.all(err[r] >= res.error_lo[ok][r] - slack[r]) and np.all(err[r] <= res.error_hi[ok][r] + slack[r])


def test_results_do_not_depend_on_parameters_jinv_does_not_read(wrist, wrist_arch):
    """J^-1 of the wrist does not read the stroke s: the batch reuses the statuses of a pair for pairs that
    differ only in s (when no enclosure is asked for). Same statuses with and without that reuse, and
    whatever the s interval."""
    assert wrist_arch.design_names[5] == "s"
    rng = np.random.default_rng(44)
    lo, hi = _apb(wrist_arch)
    dlo = lo + (hi - lo - EPS) * rng.random((150, 6))
    dhi = dlo + EPS
    # each box three times: its own s, the whole s range, a point s; poses: the check points by index
    dlo3, dhi3 = np.tile(dlo, (3, 1)), np.tile(dhi, (3, 1))
    dlo3[150:300, 5], dhi3[150:300, 5] = lo[5], hi[5]
    dlo3[300:, 5] = dhi3[300:, 5] = 1500.0
    pts = np.array([c.lo for c in wrist_arch.checkpoints])
    qi = np.tile(rng.integers(0, len(pts), 150), 3).astype(np.int64)
    full = wrist.accuracy(dlo3, dhi3, pts[qi], pts[qi])        # enclosures asked for: no reuse
    plo, phi = np.ascontiguousarray(dlo3.T), np.ascontiguousarray(dhi3.T)
    qs = np.ascontiguousarray(pts.T)
    fast = wrist.accuracy_soa(plo, phi, qs, qs.copy(), n=450, bounds=wrist.accuracy_bounds(),
                              design_index=np.arange(450, dtype=np.int64), pose_index=qi, enclosures=False)
    for a, b in ((full.certified, fast.certified), (full.regular, fast.regular), (full.paper, fast.paper)):
        assert np.array_equal(a, b)
        assert np.array_equal(a[:150], a[150:300]) and np.array_equal(a[:150], a[300:])
    assert set(full.certified.tolist()) >= {-1, 0, 1}


# -- violations proved without J, near singularities -----------------------------------------------------
@pytest.mark.parametrize("pose_width", [None, np.array([2, 2, 5, 5e-3, 5e-3, 5e-3])])
def test_violations_proved_without_regularity_hold_at_40_digits(wrist, wrist_arch, exact_jinv, point_jinv,
                                                                pose_width):
    """Near a singularity the certified test cannot enclose J, but a pose error the sensors allow (every
    |J^-1 y|_i <= Delta rho over the pair) with y_k > DeltaX_k proves the requirement violated
    (accuracy.c, acc_witness_directions). Epsilon-sized pairs at check points (and on small pose boxes):
    some are proved violated without J^-1 being proved regular, and at sampled points of each, corners
    among them, the worst pose error exceeds DeltaX in some coordinate: numpy at every sample, mpmath (40
    digits) at two points of each pair, or J^-1 is singular there."""
    rng = np.random.default_rng(47)
    dlo, dhi, qlo, qhi = _eps_pairs(wrist_arch, 3000, rng, 1.0, pose_width)
    res = wrist.accuracy(dlo, dhi, qlo, qhi, matrices=True)
    defined = np.all(np.isfinite(res.a_lo), axis=(1, 2))
    new = np.flatnonzero((res.certified == -1) & (res.regular != 1) & defined)
    assert len(new) >= 15, len(new)
    dlo, dhi, qlo, qhi = dlo[new], dhi[new], qlo[new], qhi[new]
    for k in range(16):
        t = rng.random(dlo.shape)
        if k < 2:
            t[:] = k
        d, q = dlo + (dhi - dlo) * t, qlo + (qhi - qlo) * rng.random(qlo.shape)
        err = _worst_error(point_jinv(d, q), DRHO)
        assert np.all(np.any(err > DX * (1 + 1e-6), axis=1)), "a violation proved without J holds at points"
    dxs = [mpmath.mpf(1)] * 3 + [mpmath.mpf(1) / 250] * 3
    for j in range(len(new)):
        for d, q in zip(_inside(rng, dlo[j], dhi[j], 2), _inside(rng, qlo[j], qhi[j], 2)):
            with mpmath.workdps(40):
                a = exact_jinv(d, q)
                if mpmath.det(a) == 0:
                    continue
                jm = a ** -1
                errs = [sum(abs(jm[r, i]) for i in range(6)) * mpmath.mpf(DRHO) for r in range(6)]
                assert any(e > x for e, x in zip(errs, dxs)), (j, d, q)


# -- the valid boxes of the solver: contracted and not, against numpy -------------------------------------
def _category_of(paving, designs: np.ndarray) -> np.ndarray:
    """Per design (rows), the category of a box holding it ('' where none does)."""
    out = np.full(len(designs), "", dtype=object)
    for c in ("feasible", "infeasible", "neglected"):
        lo, hi = paving.boxes(c)
        for i, d in enumerate(designs):
            if out[i] == "" and len(lo) and np.any(np.all((lo <= d) & (d <= hi), axis=1)):
                out[i] = c
    return out


def test_valid_boxes_hold_and_contracted_runs_agree(wrist, wrist_arch, point_jinv):
    """The wrist on its check points at epsilon x 2.5, workspace and accuracy: with the default contraction
    and without any, no sampled design is valid in one run and infeasible in the other; and every sampled
    design of a valid box meets the error bound at every check point (numpy inverse of the point J^-1,
    legs assembled: an independent reference), every one of an infeasible box fails some requirement."""
    from kernel.contraction import parse
    from kernel.session import Options, solve
    from kernel.solver import Features

    runs = {c: solve(wrist, Options(poses="points", eps_scale=2.5, require="workspace,accuracy",
                                    features=Features(contract=parse(c)))).solver.paving
            for c in ("none", "outer+inner")}
    rng = np.random.default_rng(53)
    lo, hi = _apb(wrist_arch)
    designs = lo + (hi - lo) * rng.random((6000, 6))
    cats = {c: _category_of(p, designs) for c, p in runs.items()}
    a, b = cats["none"], cats["outer+inner"]
    assert not np.any((a == "feasible") & (b == "infeasible")) and not np.any((a == "infeasible") & (b == "feasible"))
    points = np.array([c.lo for c in wrist_arch.checkpoints])
    g = exact_g(wrist_arch)
    for c in ("feasible", "infeasible"):
        sel = designs[(a == c) | (b == c)][:15]
        assert len(sel) == 15, (c, len(sel))
        meets = np.ones(len(sel), dtype=bool)
        for q in points:
            values = np.array([[float(v) for v in g(np.concatenate([d, q]))] for d in sel])  # 40 digits
            holds = np.all(values <= 0, axis=1)  # (NaN: undefined, a violation)
            err = np.full((len(sel), 6), np.inf)
            err[holds] = _worst_error(point_jinv(sel[holds], np.tile(q, (holds.sum(), 1))), DRHO)
            meets &= holds & np.all(err <= DX, axis=1)
        if c == "feasible":
            assert np.all(meets), "every design of a valid box meets both requirements at every check point"
        else:
            assert not np.any(meets), "every design of an infeasible box fails one at some check point"


# -- what the results keep of a box proved infeasible by the accuracy requirement --------------------------
def test_accuracy_witnesses_hold_at_sampled_designs(wrist_arch, point_jinv, tmp_path):
    """A solve with the accuracy requirement keeps, per infeasible box, what the certified test proved at its
    witness pose: the error coordinate k, a lower bound of the pose error in it (above Delta X_k) and the
    sensor-error vertex. At sampled designs of each such box (two corners among them), at the witness check
    point, the pose error in k (numpy inverse of the point J^-1: an independent reference) is at least the
    bound, and the signs are those of row k of J at the box's centre. Boxes proved part by part fail the
    bound in some coordinate. The record survives the results file and `which` says it."""
    from ivdesign import api

    dx = 0.3  # (tight bounds: violations at a coarse epsilon, a fast solve)
    res = api.solve(wrist_arch.file, poses="points", eps_scale=2.5, require="workspace,accuracy",
                    delta_x={n: dx for n in ("x", "y", "z_r", "phi1", "phi2", "phi3")})
    acc = res.accuracy_witnesses()
    assert acc is not None
    lo, hi = res.boxes("infeasible")
    wlo, whi = res.witnesses()
    codes = acc["error"]
    assert np.sum(codes >= 0) >= 30 and np.sum(codes == -2) >= 30, np.unique(codes, return_counts=True)
    rng = np.random.default_rng(61)
    for code in (0, 1, -2):
        rows = np.flatnonzero(codes == code)[:40] if code < 0 else np.flatnonzero(codes >= 0)[:60]
        np.testing.assert_allclose(wlo[rows], whi[rows], rtol=1e-12, atol=1e-12)  # (check points witness them)
        q = (wlo[rows] + whi[rows]) / 2
        for j in range(8):
            t = rng.random((len(rows), 6))
            if j < 2:
                t[:] = j
            d = lo[rows] + (hi[rows] - lo[rows]) * t
            err = _worst_error(point_jinv(d, q), DRHO)
            if code < 0:
                assert np.all(np.any(err > dx, axis=1)), "proved part by part: each design fails somewhere"
                continue
            k = codes[rows]
            got = err[np.arange(len(rows)), k]
            assert np.all(acc["error_lo"][rows] > dx), "the bound is above Delta X"
            assert np.all(got >= acc["error_lo"][rows] * (1 - 1e-12)), "the pose error is at least the bound"
        if code >= 0:
            centre = point_jinv((lo[rows] + hi[rows]) / 2, q)
            row = np.sign(np.linalg.inv(centre)[np.arange(len(rows)), codes[rows]])
            s = acc["signs"][rows]
            assert np.all((s == 0) | (s == row)), "the sensor errors' signs are those of row k of J"
            assert np.mean(s != 0) > 0.9
    path = res.save(tmp_path / "acc.npz")
    again = api.open_results(path)
    for key, v in acc.items():
        np.testing.assert_array_equal(again.accuracy_witnesses()[key], v)
    i = int(np.flatnonzero(codes >= 0)[0])
    text = str(again.which((lo[i] + hi[i]) / 2, explain=False))
    assert "the accuracy requirement fails there: the pose error in" in text and "Delta rho" in text, text
