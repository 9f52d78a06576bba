"""`ivdesign which` (issue 27): the boxes of a results file that hold a design, with what each proves, checked
against the boxes themselves; the command's exit status and errors."""
from __future__ import annotations

import numpy as np

import ivdesign
from test_cli import assert_clean_error
from test_select import solved_toy


def test_which_names_the_boxes_that_hold_a_design_and_what_they_prove(tmp_path):
    run = solved_toy(tmp_path)  # a^2 + b^2 + q <= 1 for q in [0, 1/5], a, b in [0, 1]
    res = ivdesign.open_results(tmp_path / "r.npz")
    inside = res.which("a=0.2,b=0.3")
    assert [c for c, *_ in inside.boxes] == ["feasible"] and inside.robust is True
    c, i, lo, hi, _ = inside.boxes[0]
    flo, fhi = res.boxes("feasible")
    assert np.array_equal(flo[i], lo) and np.all((lo <= [0.2, 0.3]) & ([0.2, 0.3] <= hi))
    out = res.which({"a": 0.97, "b": 0.9})
    assert out.boxes and all(c == "infeasible" for c, *_ in out.boxes)
    for _, i, lo, hi, (wlo, whi) in out.boxes:  # every design of the box fails at every pose of its witness
        assert 0.97 ** 2 + 0.9 ** 2 + wlo[0] > 1 and np.all(wlo <= whi)
    text = "\n".join(out.lines())
    assert "every design of the box fails a requirement, at every pose of q [" in text
    # a design on the shared face of two boxes is in both
    a = flo[0, 0]
    on_face = res.which([a, (flo[0, 1] + fhi[0, 1]) / 2])
    assert len(on_face.boxes) >= 1 and all(b[2][0] <= a <= b[3][0] for b in on_face.boxes)
    ok = run("which", "r.npz", "--design", "a=0.2,b=0.3")
    assert ok.returncode == 0 and "feasible box" in ok.stdout and "lies inside the feasible boxes" in ok.stdout
    bad = run("which", "r.npz", "--design", "a=0.97,b=0.9")
    assert bad.returncode == 1 and "infeasible box" in bad.stdout
    out_of = run("which", "r.npz", "--design", "a=2,b=0.5")
    assert out_of.returncode == 1 and "outside the allowed box" in out_of.stdout
    assert_clean_error(run("which", "r.npz", "--design", "a=0.2"), "give one value for each parameter", "b")
    assert_clean_error(run("which", "toy.py", "--design", "a=0.2,b=0.3"), "not a results file")


ACCURACY = """\
import sympy as sp
from generator import Architecture
a, b, q = sp.symbols("a b q")
architecture = Architecture(name="which_accuracy", design={a: (sp.Rational(1, 2), 1), b: (sp.Rational(1, 2), 1)},
                            epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)}, constraints={"reach": a * q <= 10},
                            inverse_jacobian=[[1, a], [a, b]], error_coordinates=["u", "v"],
                            accuracy={"delta_x": [3, 3], "delta_rho": 1})
"""


def test_which_says_what_a_design_fails_at_the_witness_of_its_box(tmp_path):
    """J^-1 = [[1, a], [a, b]]: at a = b = 0.55 the worst pose errors are (b + a) / (b - a^2) = 4.2 in u and
    (a + 1) / (b - a^2) = 6.3 in v, both over Delta X = 3, from the sensor errors + - and - +."""
    (tmp_path / "acc.py").write_text(ACCURACY)
    res = ivdesign.solve(tmp_path / "acc.py", require="reach,accuracy", out=tmp_path / "acc.npz")
    loc = res.which("a=0.55,b=0.55")
    assert loc.boxes and all(c == "infeasible" for c, *_ in loc.boxes)
    text = "\n".join(loc.lines())
    assert "this design there fails: accuracy: the pose error in u is at least" in text, text
    assert "(sensor errors +- Delta rho)" in text and "(sensor errors -+ Delta rho)" in text
    u = float(text.split("the pose error in u is at least ")[1].split()[0])
    assert 3 < u <= (0.55 + 0.55) / (0.55 - 0.55 ** 2)
