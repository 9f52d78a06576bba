"""atan2 off its branch cut (issue 26 section 1b): where the interval evaluation of its arguments over the
allowed box and the workspace proves x > 0, y > 0 or y < 0, its derivative is taken from the arctangent form
equal to it there (generator.symbolic.analysis.smooth_atan2), so the derivative-based forms and contraction
steps apply; the form equals atan2 on the box (40 digits), is not used where the box crosses the cut, and
the solve that uses it stays sound (an independent numpy reference) while it decides more."""
from __future__ import annotations

import textwrap

import mpmath
import numpy as np
import pytest
import sympy as sp

import ivdesign
from generator.symbolic.analysis import smooth_atan2

u, v, w = sp.symbols("u v w", real=True)


@pytest.mark.parametrize("ranges", [
    {u: (0.5, 2.0), v: (-1.0, 1.0), w: (0.0, 1.0)},    # x = u + w > 0
    {u: (-2.0, 2.0), v: (0.25, 1.0), w: (0.0, 1.0)},   # y = v > 0
    {u: (-2.0, 2.0), v: (-1.0, -0.25), w: (0.0, 1.0)},  # y = v < 0
], ids=["x>0", "y>0", "y<0"])
def test_the_arctangent_form_equals_atan2_where_the_cut_is_proved_away(ranges):
    expr = sp.atan2(v, u + w) + w
    form = smooth_atan2(expr, ranges)
    assert not form.has(sp.atan2), "rewritten"
    rng = np.random.default_rng(3)
    f, g = (sp.lambdify([u, v, w], e, "mpmath") for e in (expr, form))
    with mpmath.workdps(40):
        for _ in range(200):
            point = [mpmath.mpf(lo + (hi - lo) * rng.random()) for lo, hi in ranges.values()]
            assert abs(f(*point) - g(*point)) < mpmath.mpf(10) ** -35


def test_atan2_across_its_cut_is_left_as_it_is():
    expr = sp.atan2(v, u)
    assert smooth_atan2(expr, {u: (-1.0, 1.0), v: (-0.5, 0.5)}) == expr      # crosses x <= 0, y = 0
    assert smooth_atan2(expr, {u: (-1.0, 1.0), v: (0.0, 0.5)}) == expr       # y >= 0 only: touches the cut
    assert smooth_atan2(expr, {u: (-1.0, 1.0)}) == expr                      # v has no range: no proof


ARM = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture

    l1, l2 = sp.symbols("l1 l2", positive=True)
    x, y = sp.symbols("x y", real=True)
    d2 = x**2 + y**2
    shoulder = sp.atan2(y, x) + sp.acos((d2 + l1**2 - l2**2) / (2 * l1 * sp.sqrt(d2)))
    architecture = Architecture(
        name="arm_atan2_limit", design={l1: (0.2, 0.8), l2: (0.2, 0.8)}, epsilon={l1: 0.01, l2: 0.01},
        pose={x: (0.3, 0.6), y: (-0.2, 0.2)},
        constraints={"outer_reach": d2 <= (l1 + l2)**2, "inner_reach": (l1 - l2)**2 <= d2,
                     "shoulder_limit": shoulder <= sp.rad(75)})
    """)


def _violates_at(designs, poses):
    """Per design (l1, l2), whether it violates a constraint at its own pose (x, y) (rows of poses): the
    numpy reference of _violates at one pose each."""
    l1, l2, x, y = designs[:, 0], designs[:, 1], poses[:, 0], poses[:, 1]
    d2 = x ** 2 + y ** 2
    d = np.sqrt(d2)
    with np.errstate(invalid="ignore"):
        shoulder = np.arctan2(y, x) + np.arccos((d2 + l1 ** 2 - l2 ** 2) / (2 * l1 * d))
    ok = (d <= l1 + l2) & (np.abs(l1 - l2) <= d) & (shoulder <= np.radians(75))
    return ~ok


def _violates(designs, rng):
    """For each design (l1, l2), whether some sampled pose of the rectangle violates a constraint (numpy,
    written here: the shoulder angle of the elbow-up solution)."""
    xs = np.r_[0.3, 0.3, 0.6, 0.6, 0.3 + 0.3 * rng.random(300)]
    ys = np.r_[-0.2, 0.2, -0.2, 0.2, -0.2 + 0.4 * rng.random(300)]
    l1, l2 = designs[:, :1], designs[:, 1:]
    d2 = xs ** 2 + ys ** 2
    d = np.sqrt(d2)
    with np.errstate(invalid="ignore"):
        shoulder = np.arctan2(ys, xs) + np.arccos((d2 + l1 ** 2 - l2 ** 2) / (2 * l1 * d))
    ok = (d <= l1 + l2) & (np.abs(l1 - l2) <= d) & (shoulder <= np.radians(75))
    return ~np.all(ok, axis=1)


def test_the_arm_with_an_atan2_limit_is_sound_and_decides_more_with_its_derivatives(tmp_path):
    path = tmp_path / "arm.py"
    path.write_text(ARM)
    plain = ivdesign.solve(path, form="natural", contract="outer+inner")
    derived = ivdesign.solve(path, form="natural+centered", contract="outer+inner")  # (the same with atan2 left
    # without derivatives: the shoulder limit is the constraint that decides)
    assert derived.shares["feasible"] > plain.shares["feasible"] + 0.005, (plain.shares, derived.shares)
    assert derived.shares["neglected"] < plain.shares["neglected"], (plain.shares, derived.shares)
    rng = np.random.default_rng(11)
    res = ivdesign.solve(path)
    wlo, whi = res.witnesses()
    for category in ("feasible", "infeasible"):
        lo, hi = res.arrays[f"{category}_lo"], res.arrays[f"{category}_hi"]
        pick = rng.choice(len(lo), min(len(lo), 150), replace=False)
        corners = [np.where([a, b], hi[pick], lo[pick]) for a in (0, 1) for b in (0, 1)]
        inner = lo[pick] + (hi[pick] - lo[pick]) * rng.random((len(pick), 2))
        for designs in corners + [inner]:
            if category == "feasible":
                assert not _violates(designs, rng).any(), "a design of a feasible box violates at a sampled pose"
                continue
            # an infeasible box fails at every pose of its witness pose box (which may be small: a random
            # pose of the rectangle may miss it)
            assert np.all(np.isfinite(wlo[pick])), "every infeasible box has a pose witness here"
            for u in (0.0, 1.0, *rng.random(6)):
                q = wlo[pick] + (whi[pick] - wlo[pick]) * np.array([u, 1 - u])
                assert np.all(_violates_at(designs, q)), "a design of an infeasible box meets its witness pose"
