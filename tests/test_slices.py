"""Slices of a paving through a design (Results.slice, ivdesign/slices.py, the report's figure): for a
design on no face, the rectangles of a complete paving tile the allowed rectangle of the pair (nothing
lost, nothing counted twice), they are the boxes a direct test of every box finds, and each point of the
plane lies in rectangles of the categories `which` gives for it; the report draws them with --design."""
from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from test_cli import assert_clean_error, ivdesign as command

import ivdesign
from ivdesign.errors import UsageError
from ivdesign.slices import area

# designs inside the allowed box on no face of the paving (bisection and contraction make faces at
# other values)
DESIGNS = [{"R": 251.37, "r": 63.21, "L": 141.7, "s": 97.3}, {"R": 283.9, "r": 91.13, "L": 77.71, "s": 63.29},
           {"R": 217.3, "r": 44.4, "L": 188.1, "s": 171.9}]


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    """planar_3rpr (four design parameters) solved on its check points, epsilon x 4: a complete paving."""
    folder = tmp_path_factory.mktemp("slices")
    res = ivdesign.solve("planar_3rpr", poses="points", eps_scale=4, quiet=True, out=folder / "p.npz")
    assert res.complete and all(res.counts[c] for c in ("feasible", "neglected", "infeasible"))
    return res


def _pairs(res):
    return list(itertools.combinations(res.design_names, 2))


@pytest.mark.parametrize("design", DESIGNS)
def test_the_slices_of_a_complete_paving_tile_the_allowed_rectangle(planar, design):
    alo, ahi = planar.allowed
    names = planar.design_names
    for a, b in _pairs(planar):
        i, j = names.index(a), names.index(b)
        cut = planar.slice(design, a, b)
        assert set(cut) == set(ivdesign.CATEGORIES)
        total = sum(area(cut[c]) for c in cut)
        assert total == pytest.approx((ahi[i] - alo[i]) * (ahi[j] - alo[j]), rel=1e-9), (a, b)
        for c, (lo, hi) in cut.items():
            assert lo.shape == hi.shape == (len(lo), 2) and np.all(lo <= hi)


def test_a_design_on_a_face_meets_the_boxes_on_both_sides(planar):
    """Closed boxes: with L on a face of the paving (a box's lower end, inside the allowed range), the plane
    of (R, r) meets the boxes below it and those above, so nothing is lost and the rectangles cover the
    allowed rectangle twice where the face runs."""
    names = planar.design_names
    alo, ahi = planar.allowed
    k = names.index("L")
    lo, _ = planar.boxes("infeasible")
    face = float(np.median(lo[lo[:, k] > alo[k], k]))
    design = dict(DESIGNS[0], L=face)
    cut = planar.slice(design, "R", "r")
    allowed = (ahi[0] - alo[0]) * (ahi[1] - alo[1])
    total = sum(area(cut[c]) for c in cut)
    assert total > allowed * (1 + 1e-6)
    below = planar.slice(dict(design, L=face - 1e-9), "R", "r")
    above = planar.slice(dict(design, L=face + 1e-9), "R", "r")
    for c in cut:
        assert len(cut[c][0]) >= max(len(below[c][0]), len(above[c][0]))


def test_the_slices_are_the_boxes_met_by_the_plane_and_agree_with_which(planar):
    """Against a direct test of each box (a loop), and at random points of the plane against `which`."""
    names = planar.design_names
    rng = np.random.default_rng(3)
    design = DESIGNS[0]
    x = np.array([design[n] for n in names])
    for a, b in _pairs(planar):
        i, j = names.index(a), names.index(b)
        cut = planar.slice(x, a, b)  # (a row of values)
        for c in ivdesign.CATEGORIES:
            lo, hi = planar.boxes(c)
            others = [k for k in range(len(names)) if k not in (i, j)]
            met = [(tuple(lo[n, [i, j]]), tuple(hi[n, [i, j]])) for n in range(len(lo))
                   if all(lo[n, k] <= x[k] <= hi[n, k] for k in others)]
            assert sorted(met) == sorted(zip(map(tuple, cut[c][0]), map(tuple, cut[c][1]))), (a, b, c)
        alo, ahi = planar.allowed
        for _ in range(5):
            p = x.copy()
            p[[i, j]] = alo[[i, j]] + rng.random(2) * (ahi[[i, j]] - alo[[i, j]])
            found = {c for c, *_ in planar.which(p, explain=False).boxes}
            holding = {c for c, (lo, hi) in cut.items()
                       if np.any(np.all((lo <= p[[i, j]]) & (p[[i, j]] <= hi), axis=1))}
            assert found == holding and found, (a, b, p)


def test_a_bad_slice_is_refused_naming_the_option(planar):
    with pytest.raises(UsageError, match="slice: b='z' is not a design parameter"):
        planar.slice(DESIGNS[0], "R", "z")
    with pytest.raises(UsageError, match="a and b are both 'R'"):
        planar.slice(DESIGNS[0], "R", "R")
    with pytest.raises(UsageError, match="missing or a range: s"):
        planar.slice("R=250,r=60,L=140", "R", "r")
    with pytest.raises(UsageError, match="L=400 is outside its allowed range"):
        planar.slice({"r": 60, "L": 400, "s": 90}, "R", "r")  # (R, the plane's own, may be left out)


def test_the_report_draws_the_slices_through_the_design_given(planar, tmp_path):
    given = "R=251.37,r=63.21,L=141.7,s=97.3"
    runs = {"plain": [], "design": ["--design", given], "pair": ["--design", given, "--pair", "R:r"]}
    titles = {}
    for name, extra in runs.items():
        done = command("report", str(planar.path), "--out", f"{name}.html", *extra, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        text = (tmp_path / f"{name}.html").read_text()
        titles[name] = re.findall(r'<img alt="([^"]+)"', text)
        if name != "plain":
            assert "fixed at its value in the design R=251.4 mm, r=63.21 mm, L=141.7 mm, s=97.3 mm" in text
    assert "Slices through the design" not in titles["plain"]
    assert titles["design"] == titles["plain"][:2] + ["Slices through the design"] + titles["plain"][2:]
    assert titles["pair"][-1] == "Slices through the design"
    assert_clean_error(command("report", str(planar.path), "--out", "bad.html", "--design", "R=250", cwd=tmp_path),
                       "--design: give one value for each parameter")
