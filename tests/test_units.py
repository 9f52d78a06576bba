"""Units in architecture files (`units=`): declared per design or pose parameter and criterion, checked
like every other field, shown where a user reads values (eval, solve's volumes, select, which, sample's
columns, the report's axes and captions), and metadata only: adding them to a file compiles nothing and leaves its results
files, and a checkpoint of a run stopped before, usable."""
from __future__ import annotations

import json
import re

import pytest
import sympy as sp
from test_cli import assert_clean_error, ivdesign

from conftest import REPO
from generator import Architecture
from generator.errors import ArchitectureError

R, r, alpha = sp.symbols("R r alpha", positive=True)
x = sp.Symbol("x", real=True)
UNITS_LINE = '    units={"l1": "m", "l2": "m", "x": "m", "y": "m", "total_length": "m", "dexterity": "m^2"},\n'


def toy(**extra):
    return Architecture(name="toy_units", design={R: (1, 2), r: (0, 1), alpha: (0, 1)},
                        epsilon={R: 0.1, r: 0.1, alpha: 0.1}, pose={x: (-1, 1)},
                        constraints={"reach": x**2 + r <= R}, checkpoints=[{x: 0}],
                        criteria={"size": (R + r, "min")}, **extra)


def without_units() -> str:
    """examples/planar_2r.py as it was before it declared its units."""
    text = (REPO / "examples" / "planar_2r.py").read_text()
    assert UNITS_LINE in text
    return text.replace(UNITS_LINE, "")


def test_units_load_by_symbol_or_name_in_the_order_of_the_parameters():
    arch = toy(units={"size": "mm", alpha: "rad", "R": "mm", x: " mm "})
    assert arch.units == {"R": "mm", "alpha": "rad", "x": "mm", "size": "mm"}
    assert toy().units == {}
    from generator.model.description import describe

    assert describe(arch).units == arch.units and describe(toy()).units is None


@pytest.mark.parametrize("units, words", [
    ({"alpah": "rad"}, "units of 'alpah': is neither a design or pose parameter nor a criterion; did you mean 'alpha'?"),
    ({"reach": "mm"}, "units of 'reach': is neither"),  # a constraint, not a criterion
    ({"R": ""}, "units of 'R': must be a non-empty one-line text"),
    ({"R": 5}, "units of 'R': must be a non-empty one-line text such as 'mm' or 'rad', not 5"),
    ({R: "mm", "R": "mm"}, "units of 'R': is given twice"),
    ({3: "mm"}, "units: keys must be parameters (symbols or names), criterion names or error coordinate labels, not 3"),
    (["mm"], "units: must be a dict"),
])
def test_bad_units_are_refused_naming_the_item(units, words):
    with pytest.raises(ArchitectureError) as exc:
        toy(units=units)
    assert words in str(exc.value)


def test_a_misspelt_unit_key_is_one_line_naming_the_file_and_its_line(tmp_path):
    (tmp_path / "bad.py").write_text(without_units().replace(
        '"max")},\n)', '"max")},\n    units={"l1": "m", "l3": "m"},\n)'))
    assert_clean_error(ivdesign("gen", "bad.py", cwd=tmp_path),
                       "bad.py:", "units of 'l3': is neither a design or pose parameter nor a criterion")


def test_adding_units_compiles_nothing_and_keeps_the_results_and_checkpoints(tmp_path):
    """The units do not shape the C (generator/build/signature.py): the module is found again by its shape; an
    unchanged file then finds it by its bytes, units and all; a results file and a checkpoint of the file
    without units are still accepted by report and --resume."""
    import ivdesign as api
    from generator.pipeline import obtain_module
    from ivdesign.commands.common import results_architecture

    cache = tmp_path / "cache"
    path = tmp_path / "arm.py"
    path.write_text(without_units())
    first = obtain_module(path, "best", cache_dir=cache)
    assert first.way == "built" and "units" not in first.module.meta
    results = api.solve(path, poses="points", quiet=True, cache_dir=cache, out=tmp_path / "before.npz")
    stopped = api.solve(path, poses="segments", quiet=True, cache_dir=cache, max_boxes=20,
                        checkpoint=tmp_path / "stopped.checkpoint.npz")
    assert not stopped.complete and results.meta["units"] is None
    path.write_text((REPO / "examples" / "planar_2r.py").read_text())  # the same file, units added
    again = obtain_module(path, "best", cache_dir=cache)
    assert again.way == "shape" and again.module.key == first.module.key
    assert again.module.meta["units"]["l1"] == "m"
    unchanged = obtain_module(path, "best", cache_dir=cache)
    assert unchanged.way == "index" and unchanged.module.meta["units"]["dexterity"] == "m^2"
    # the results of the file without units: its architecture is accepted (report, select), with its units
    opened = api.open_results(tmp_path / "before.npz")
    assert results_architecture(opened.path, opened.meta, None).units["l2"] == "m"
    resumed = api.solve(path, resume=stopped.checkpoint, quiet=True, cache_dir=cache)
    assert resumed.complete and resumed.meta["units"]["x"] == "m"


def test_the_commands_show_the_units(tmp_path):
    (tmp_path / "arm.py").write_text((REPO / "examples" / "planar_2r.py").read_text())
    ev = ivdesign("eval", "arm.py", "--design", "l1=0.3:0.4", cwd=tmp_path)
    assert ev.returncode == 0, ev.stderr
    assert "  design box: l1 [0.3, 0.4] m, l2 [0.1, 0.8] m\n" in ev.stdout
    assert "  pose box:   x [0.3, 0.6] m, y [-0.2, 0.2] m\n" in ev.stdout
    solved = ivdesign("solve", "arm.py", "--poses", "points", "--out", "r.npz", cwd=tmp_path)
    assert solved.returncode == 0, solved.stderr
    assert re.search(r"  feasible +[\d,]+ boxes, volume [\d.e+-]+ m\^2 \(", solved.stdout), solved.stdout
    chosen = ivdesign("select", "r.npz", cwd=tmp_path)
    assert chosen.returncode == 0, chosen.stderr
    assert "criteria total_length (min, in m), dexterity (max, in m^2)" in chosen.stdout
    assert "tolerance box (+- l1 0.005 m, l2 0.005 m)" in chosen.stdout


def test_which_sample_and_verify_show_the_units(tmp_path):
    """On the wrist (mm, rad): `which` writes the design, its boxes, the witness pose box and the tolerance
    with their units, `sample` says the CSV's columns are in them and records them, `verify` writes the
    design with them; a file without units shows bare values and angles in radians, as before."""
    solved = ivdesign("solve", "active_wrist", "--poses", "points", "--eps-scale", "2", "-q", "--out", "w.npz",
                      cwd=tmp_path)
    assert solved.returncode == 0, solved.stderr
    good = ivdesign("which", "w.npz", "--design", "R=525,r=155,alpha=15deg,beta=15deg,l=1025,s=2000", cwd=tmp_path)
    assert good.returncode == 0, good.stdout + good.stderr
    lines = good.stdout.splitlines()
    assert lines[0] == ("ivdesign which: R=525 mm, r=155 mm, alpha=0.261799 rad, beta=0.261799 rad, l=1025 mm, "
                        "s=2000 mm in w.npz")
    interval = r"\[[-\d.e+]+, [-\d.e+]+\]"
    assert re.fullmatch(rf"  feasible box \d+: R {interval} mm, r {interval} mm, alpha {interval} rad, "
                        rf"beta {interval} rad, l {interval} mm, s {interval} mm", lines[1]), lines[1]
    assert ("  its tolerance box (+- R 10 mm, r 10 mm, alpha 0.04887 rad, beta 0.04887 rad, l 100 mm, s 100 mm) "
            "lies inside the feasible boxes") in lines
    short = ivdesign("which", "w.npz", "--design", "R=525,r=155,alpha=15deg,beta=20deg,l=502,s=1600", cwd=tmp_path)
    assert short.returncode == 1 and "infeasible box" in short.stdout, short.stdout + short.stderr
    assert re.search(rf"every design of the box fails a requirement, at every pose of x {interval} mm, y {interval} "
                     rf"mm, z_r {interval} mm, phi1 {interval} rad, phi2 {interval} rad, phi3 {interval} rad\n",
                     short.stdout), short.stdout
    drawn = ivdesign("sample", "w.npz", "--tolerance", "default", cwd=tmp_path)
    assert drawn.returncode == 0, drawn.stderr
    assert ("  samples  w-samples.csv  (one design per row; R, r, l, s in mm and alpha, beta in rad; loads with "
            "numpy.loadtxt(..., delimiter=',', skiprows=2))") in drawn.stdout.splitlines()
    first = (tmp_path / "w-samples.csv").read_text().splitlines()[0]
    assert json.loads(first[len("# ivdesign sample "):])["units"] == {
        "R": "mm", "r": "mm", "alpha": "rad", "beta": "rad", "l": "mm", "s": "mm"}
    checked = ivdesign("verify", "active_wrist", "--design", "R=525,r=155,alpha=15deg,beta=15deg,l=1025,s=2000",
                       cwd=tmp_path)
    assert ("  certified R=525 mm, r=155 mm, alpha=0.261799 rad, beta=0.261799 rad, l=1025 mm, s=2000 mm  "
            "(varpi 1/8)") in checked.stdout.splitlines(), checked.stdout + checked.stderr
    # the same commands on a file that declares no units
    (tmp_path / "bare.py").write_text(without_units())
    assert ivdesign("solve", "bare.py", "--poses", "points", "-q", "--out", "b.npz", cwd=tmp_path).returncode == 0
    bare = ivdesign("which", "b.npz", "--design", "l1=0.4,l2=0.35", cwd=tmp_path)
    assert bare.stdout.startswith("ivdesign which: l1=0.4, l2=0.35 in b.npz\n"), bare.stdout + bare.stderr
    assert re.search(rf"box \d+: l1 {interval}, l2 {interval}\n", bare.stdout) and " m," not in bare.stdout
    assert "(+- l1 0.005, l2 0.005)" in bare.stdout
    plain = ivdesign("sample", "b.npz", cwd=tmp_path)
    assert "(one design per row; angles in radians; loads with" in plain.stdout, plain.stdout + plain.stderr
    assert "units" not in json.loads((tmp_path / "b-samples.csv").read_text().splitlines()[0][len("# ivdesign sample "):])
    bare_check = ivdesign("verify", "bare.py", "--design", "l1=0.4,l2=0.35", cwd=tmp_path)
    assert re.search(r"^  \w+ +l1=0.4, l2=0.35  \(varpi", bare_check.stdout, re.M), bare_check.stdout + bare_check.stderr


def test_the_report_labels_its_axes_and_volumes_with_the_units(tmp_path):
    import ivdesign as api

    (tmp_path / "arm.py").write_text((REPO / "examples" / "planar_2r.py").read_text())
    (tmp_path / "bare.py").write_text(without_units())
    html = {}
    for name in ("arm", "bare"):
        res = api.solve(tmp_path / f"{name}.py", poses="points", quiet=True, out=tmp_path / f"{name}.npz")
        html[name] = res.report(tmp_path / f"{name}.html", design="l1=0.45,l2=0.4").read_text()
    declared = "Axes: the design parameters in the units the architecture file declares (l1, l2 in m)."
    undeclared = "the file declares no units, so none is shown or converted"
    assert declared in html["arm"] and undeclared not in html["arm"]
    assert undeclared in html["bare"] and declared not in html["bare"]
    assert "<th>volume (m^2)</th>" in html["arm"] and "<th>volume</th>" in html["bare"]
    assert "design l1=0.45 m, l2=0.4 m (the cross)" in html["arm"]
    assert "<td>l1 0.01 m, l2 0.01 m</td>" in html["arm"]
    # without its architecture file (moved), the report takes the units the results record
    (tmp_path / "arm.py").rename(tmp_path / "moved.py")
    alone = api.open_results(tmp_path / "arm.npz").report(tmp_path / "alone.html").read_text()
    assert declared in alone and "<th>volume (m^2)</th>" in alone and "No criteria figure" in alone


def test_axis_labels_carry_the_units():
    """The labels the report's panels are drawn with (report._share_panel, _slice_panel)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ivdesign import report

    units = {"R": "mm", "alpha": "rad"}
    labels = [report.unit_text.label(n, units) for n in ("R", "alpha", "l")]
    assert labels == ["R (mm)", "alpha (rad)", "l"]
    fig, (left, right) = plt.subplots(1, 2)
    report._share_panel(left, np.zeros((2, 2)), 0, 1, labels, np.zeros(3), np.ones(3), "Greens")
    report._slice_panel(right, {}, 0, 1, labels, units, ["R", "alpha", "l"], np.zeros(3), np.ones(3), np.full(3, 0.5))
    for ax in (left, right):
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("R (mm)", "alpha (rad)")
    plt.close(fig)


@pytest.mark.parametrize("names, units, text", [
    (["R", "r", "alpha", "beta", "l", "s"], {"R": "mm", "r": "mm", "alpha": "rad", "beta": "rad", "l": "mm",
                                              "s": "mm"}, "mm^4 rad^2"),
    (["v", "w"], {"v": "m/s", "w": "m/s"}, "(m/s)^2"),
    (["a", "b"], {"a": "kg", "b": "m"}, "kg m"),
    (["a", "b"], {"a": "kg"}, None),
])
def test_a_volume_is_in_the_product_of_the_design_units(names, units, text):
    from ivdesign.units import product

    assert product(names, units) == text


def test_an_explicit_inverse_jacobians_labels_take_units_and_may_not_name_another_parameter():
    """The error coordinates of an explicit J^-1 may be names of their own (theta_x): `units=` may give
    theirs, which verify shows; a label that is a design parameter's or a criterion's name is refused (its
    unit would be that parameter's)."""
    import sympy as sp

    from generator import Architecture

    a, b = sp.symbols("a b", positive=True)
    q = sp.Symbol("q", real=True)
    common = dict(name="labels", design={a: (1, 2), b: (1, 2)}, epsilon={a: 0.1, b: 0.1}, pose={q: (0, 1)},
                  constraints={"c": a * q <= 3}, actuators=[a * q, b * q],
                  inverse_jacobian=[[a, 0], [0, b]], accuracy={"delta_x": [1, 1], "delta_rho": 0.1})
    arch = Architecture(error_coordinates=["u", "w"], units={"a": "mm", "u": "mm", "w": "rad"}, **common)
    assert arch.units == {"a": "mm", "u": "mm", "w": "rad"}
    with pytest.raises(ArchitectureError, match="'a' is a design parameter: name the coordinate otherwise"):
        Architecture(error_coordinates=["u", "a"], **common)
    with pytest.raises(ArchitectureError, match="'u' is also the name of a criterion"):
        Architecture(error_coordinates=["u", "w"], criteria={"u": (a + b, "min")}, **common)
    with pytest.raises(ArchitectureError, match="nor a criterion or error coordinate"):
        Architecture(error_coordinates=["u", "w"], units={"v": "mm"}, **common)


def test_verify_gives_the_explicit_wrists_angular_errors_in_rad(tmp_path):
    from conftest import REPO

    (tmp_path / "explicit.py").write_text((REPO / "architectures" / "active_wrist.py").read_text()
                                          + "\narchitecture = explicit_architecture()\n")
    out = ivdesign("verify", "explicit.py", "--design", "R=525,r=155,alpha=15deg,beta=15deg,l=1025,s=2000",
                   "--require", "accuracy", cwd=tmp_path)
    assert out.returncode in (0, 1), out.stdout + out.stderr
    worst = next(line for line in out.stdout.splitlines() if "worst pose error" in line)
    assert re.search(r"theta_x [-\d.e+]+ to [-\d.e+]+ rad", worst) and re.search(r"x [-\d.e+]+ to [-\d.e+]+ mm", worst), worst
