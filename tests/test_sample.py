"""`ivdesign sample`: designs drawn from valid boxes lie in them, and with a tolerance their whole
tolerance box lies in the union of the valid boxes (checked by brute force); the CSV loads with numpy."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from generator import Architecture
from kernel.errors import SolveError
from kernel.sample import draw, sample, tolerance_inside
from kernel.files import write_results
from kernel.session import Options, solve

a, b, q = sp.symbols("a b q")


@pytest.fixture(scope="module")
def results(compile_strict, tmp_path_factory):
    """The quarter disc a^2 + b^2 + q <= 1 for q in [0, 1/5], paved at epsilon 1/32."""
    m = compile_strict(Architecture(
        name="quarter_disc_sample", design={a: (0, 1), b: (0, 1)}, epsilon={a: sp.Rational(1, 32), b: sp.Rational(1, 32)},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1}))
    path = tmp_path_factory.mktemp("sample") / "disc.npz"
    write_results(solve(m, Options(poses="box")), path)
    return path


def _in_union(points, lo, hi):
    return np.any(np.all((points[:, None, :] >= lo[None]) & (points[:, None, :] <= hi[None]), axis=2), axis=1)


@pytest.mark.parametrize("how", ["centres", "random", "grid"])
def test_samples_lie_in_their_boxes(results, how):
    with np.load(results) as r:
        lo, hi = r["feasible_lo"], r["feasible_hi"]
    designs, box, info = sample(results, how=how, per_box=3, grid=2, seed=4)
    assert len(designs) == len(lo) * {"centres": 1, "random": 3, "grid": 4}[how]
    assert np.all(designs >= lo[box]) and np.all(designs <= hi[box])
    assert info["kept"] == info["drawn"] == len(designs)
    again, _, _ = sample(results, how=how, per_box=3, grid=2, seed=4)
    assert np.array_equal(designs, again), "seeded: the same designs again"


def test_tolerance_boxes_lie_in_the_union_of_valid_boxes(results):
    with np.load(results) as r:
        lo, hi = r["feasible_lo"], r["feasible_hi"]
    designs, box, info = sample(results, how="random", per_box=4, seed=1, tolerance="default")
    tol = np.array(list(info["tolerance"].values()))
    assert np.allclose(tol, 1 / 64)
    assert 0 < info["kept"] < info["drawn"]  # measured: about half are kept
    rng = np.random.default_rng(2)
    for x in designs[:: max(1, len(designs) // 60)]:
        pts = x - tol + rng.uniform(size=(300, 2)) * 2 * tol
        pts = np.vstack([pts, x - tol, x + tol, [x[0] - tol[0], x[1] + tol[1]], [x[0] + tol[0], x[1] - tol[1]]])
        assert np.all(_in_union(pts, lo, hi)), "every point of a kept tolerance box is in a valid box"
    drawn, _ = draw(lo, hi, "random", 4, seed=1)
    # both ways, on designs kept and rejected: the union test agrees with a dense grid of the tolerance box
    agree = []
    for x in drawn[:: max(1, len(drawn) // 40)]:
        grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 41)] * 2, indexing="ij"), -1).reshape(-1, 2)
        dense = np.all(_in_union(x + grid * tol, lo, hi))
        assert tolerance_inside(x[None], tol, lo, hi)[0] == dense
        agree.append(dense)
    assert any(agree) and not all(agree), "both kinds were checked"


def test_the_csv_loads_with_numpy_and_says_what_was_done(results, tmp_path):
    out = tmp_path / "s.csv"
    proc = subprocess.run([sys.executable, "-m", "ivdesign", "sample", str(results), "--how", "random", "--per-box", "2",
                           "--tolerance", "a=0.01", "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    first = out.read_text().splitlines()[0]
    info = json.loads(first[len("# ivdesign sample "):])
    assert info["tolerance"]["a"] == 0.01 and info["tolerance"]["b"] == 1 / 64 and info["seed"] == 0
    data = np.loadtxt(out, delimiter=",", skiprows=2, ndmin=2)
    assert data.shape == (info["kept"], 3)


def test_sample_errors_are_clear(results, tmp_path):
    with pytest.raises(SolveError, match="not found"):
        sample(tmp_path / "missing.npz")
    with pytest.raises(SolveError, match="NAME=VALUE with NAME one of a, b"):
        sample(results, tolerance="c=1")
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.arange(3))
    with pytest.raises(SolveError, match="no meta"):
        sample(bad)
    proc = subprocess.run([sys.executable, "-m", "ivdesign", "sample", str(tmp_path / "missing.npz")],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr and "missing.npz" in proc.stderr
