"""Where the good designs are (ivdesign/shares.py, `ivdesign report`): the feasible, neglected,
infeasible and pending shares of every cell of every pair's plane equal a brute-force computation (an
explicit loop over the boxes), add up to 1 in every cell of a paving, and reach the HTML report."""
from __future__ import annotations

import itertools
import json
import re
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from generator import Architecture
from ivdesign.shares import CATEGORIES, all_pairs, shares
from kernel.paving import write_npz
from kernel.files import write_results
from kernel.session import Options, solve

a, b, c, q = sp.symbols("a b c q")


def random_paving(rng, lo, hi, n_cuts: int) -> dict:
    """Disjoint boxes covering [lo, hi], cut at random fractions (not a midpoint tree: many distinct
    intervals), each given a random category."""
    boxes = [(np.array(lo, float), np.array(hi, float))]
    for _ in range(n_cuts):
        k = int(rng.integers(len(boxes)))
        blo, bhi = boxes.pop(k)
        axis = int(rng.integers(len(blo)))
        cut = blo[axis] + rng.uniform(0.2, 0.8) * (bhi[axis] - blo[axis])
        left_hi, right_lo = bhi.copy(), blo.copy()
        left_hi[axis], right_lo[axis] = cut, cut
        boxes += [(blo, left_hi), (right_lo, bhi)]
    kinds = rng.integers(len(CATEGORIES), size=len(boxes))
    return {cat: (np.array([x[0] for x, kd in zip(boxes, kinds) if kd == i]).reshape(-1, len(lo)),
                  np.array([x[1] for x, kd in zip(boxes, kinds) if kd == i]).reshape(-1, len(lo)))
            for i, cat in enumerate(CATEGORIES)}


def brute_force(boxes, apb_lo, apb_hi, i, j, grid):
    """{category: (G, G) shares} by an explicit loop over boxes and cells, in plain floats."""
    d = len(apb_lo)
    ea = [apb_lo[i] + (apb_hi[i] - apb_lo[i]) * g / grid for g in range(grid + 1)]
    eb = [apb_lo[j] + (apb_hi[j] - apb_lo[j]) * g / grid for g in range(grid + 1)]
    out = {}
    for cat, (lo, hi) in boxes.items():
        v = np.zeros((grid, grid))
        for blo, bhi in zip(lo.tolist(), hi.tolist()):
            for ga, gb in itertools.product(range(grid), repeat=2):
                slab_lo = [ea[ga] if k == i else eb[gb] if k == j else apb_lo[k] for k in range(d)]
                slab_hi = [ea[ga + 1] if k == i else eb[gb + 1] if k == j else apb_hi[k] for k in range(d)]
                inside = 1.0
                for k in range(d):
                    inside *= max(0.0, min(bhi[k], slab_hi[k]) - max(blo[k], slab_lo[k]))
                v[ga, gb] += inside
        slab = (ea[1] - ea[0]) * (eb[1] - eb[0])
        for k in range(d):
            if k not in (i, j):
                slab *= apb_hi[k] - apb_lo[k]
        out[cat] = v / slab
    return out


@pytest.mark.parametrize("seed", range(3))
def test_shares_equal_an_explicit_box_loop_and_add_up_to_one(seed):
    rng = np.random.default_rng(seed)
    apb_lo, apb_hi = [0.0, -2.0, 10.0], [1.0, 3.0, 10.5]
    boxes = random_paving(rng, apb_lo, apb_hi, 60)
    got = shares(boxes, apb_lo, apb_hi, all_pairs(3), grid=5)
    assert sorted(got) == [(0, 1), (0, 2), (1, 2)]
    for (i, j), sh in got.items():
        want = brute_force(boxes, apb_lo, apb_hi, i, j, 5)
        for cat in CATEGORIES:
            assert np.allclose(sh[cat], want[cat], rtol=1e-12, atol=1e-14), (i, j, cat)
            assert sh[cat].min() >= 0 and sh[cat].max() <= 1 + 1e-12
        assert np.allclose(sum(sh.values()), 1.0, rtol=0, atol=1e-12), "every cell is covered by the paving"
    # the mean share over the cells is the category's share of the allowed box
    total = np.prod(np.subtract(apb_hi, apb_lo))
    for cat, (lo, hi) in boxes.items():
        assert np.isclose(got[(0, 2)][cat].mean(), np.prod(hi - lo, axis=1).sum() / total, rtol=1e-12)


@pytest.fixture(scope="module")
def solved(compile_strict, tmp_path_factory):
    """A planar 3-RPR paving at 2 x its epsilon, stopped early (pending boxes too), as a results file."""
    from generator import load_architecture

    module = compile_strict(load_architecture("planar_3rpr"))
    outcome = solve(module, Options(poses="points", eps_scale=2, max_boxes=3000))
    path = tmp_path_factory.mktemp("shares") / "planar.npz"
    write_results(outcome, path)
    return path


def test_shares_of_a_solved_paving_match_brute_force(solved):
    with np.load(solved) as r:
        boxes = {cat: (r[f"{cat}_lo"], r[f"{cat}_hi"]) for cat in CATEGORIES}
        meta = json.loads(str(r["meta"]))
    apb_lo, apb_hi = np.array(meta["apb_lo"]), np.array(meta["apb_hi"])
    assert len(boxes["pending"][0]) and len(boxes["feasible"][0]) and len(boxes["infeasible"][0])
    got = shares(boxes, apb_lo, apb_hi, all_pairs(4), grid=6)
    # brute force vectorised over the boxes, one cell at a time (no overlap matrices, no product)
    for (i, j), sh in got.items():
        edges_a, edges_b = np.linspace(apb_lo[i], apb_hi[i], 7), np.linspace(apb_lo[j], apb_hi[j], 7)
        for ga, gb in itertools.product(range(6), repeat=2):
            slo, shi = apb_lo.copy(), apb_hi.copy()
            slo[i], shi[i], slo[j], shi[j] = edges_a[ga], edges_a[ga + 1], edges_b[gb], edges_b[gb + 1]
            slab = np.prod(shi - slo)
            for cat, (lo, hi) in boxes.items():
                inside = np.prod(np.clip(np.minimum(hi, shi) - np.maximum(lo, slo), 0, None), axis=1).sum()
                assert np.isclose(sh[cat][ga, gb], inside / slab, rtol=1e-10, atol=1e-13)
        assert np.allclose(sum(sh.values()), 1.0, rtol=0, atol=1e-9)
        assert sh["feasible"].max() > 0 == sh["feasible"].min(), "cells with feasible designs and cells without"


def test_the_report_draws_the_shares_of_a_synthetic_paving(tmp_path):
    """A results file written with kernel.paving.write_npz (no architecture file): the report draws the
    share matrix for 3 parameters and the --pair panels, with their captions."""
    rng = np.random.default_rng(7)
    lo, hi = [0.0, 0.0, 0.0], [2.0, 1.0, 1.0]
    boxes = random_paving(rng, lo, hi, 40)
    arrays = {f"{cat}_{end}": boxes[cat][k] for cat in CATEGORIES for k, end in enumerate(("lo", "hi"))}
    arrays["design_names"] = np.array(["a", "b", "c"])
    vol = {cat: float(np.prod(boxes[cat][1] - boxes[cat][0], axis=1).sum()) for cat in CATEGORIES}
    meta = {"kind": "ivdesign results", "architecture": "synthetic", "design_names": ["a", "b", "c"],
            "apb_lo": lo, "apb_hi": hi, "apb_volume": 2.0, "epsilon": [0.1, 0.1, 0.1], "eps_scale": 1.0,
            "poses": {"kind": "box"}, "volumes": vol, "counts": {cat: len(boxes[cat][0]) for cat in CATEGORIES},
            "stats": {"boxes_tested": 81}, "requirements": ["all constraints"]}
    write_npz(tmp_path / "syn.npz", arrays, meta)
    result = subprocess.run([sys.executable, "-m", "ivdesign", "report", "syn.npz", "--pair", "c:a", "--grid", "8"],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "syn.html").read_text()
    assert re.findall(r'<img alt="([^"]+)"', text) == ["Shares of the allowed box",
                                                       "Where the feasible designs are: every pair",
                                                       "Shares over c, a"]
    captions = re.findall(r"<figcaption>([^<]+)</figcaption>", text)
    assert "8 x 8 cells" in captions[1] and "projection" in captions[1] and "radians" in captions[1]
    assert "feasible, neglected" in captions[2] and "add up to 100%" in captions[2]
    bad = subprocess.run([sys.executable, "-m", "ivdesign", "report", "syn.npz", "--grid", "1"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("ivdesign: error: --grid must be")
