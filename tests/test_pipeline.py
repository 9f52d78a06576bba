"""The designer's loop: an unchanged file is found without sympy; an edit of numbers (ranges, epsilon,
workspace, check points, accuracy bounds) or of criteria and drawings compiles nothing, and the new
values are the ones used; an edit of a constraint compiles again, J^-1 aside."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest
from test_cli import ivdesign

from generator.build import signature
from generator.build.cache import find_units
from generator.pipeline import obtain_module

BASE = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, b = sp.symbols("a b", positive=True)
    q = sp.Symbol("q", real=True)
    architecture = Architecture(
        name="edits", design={a: (1, 2), b: (sp.Rational(1, 2), 1)}, epsilon={a: 0.1, b: 0.1},
        pose={q: (-1, 1)}, constraints={"c": a * q**2 + b * q <= 3},
        checkpoints=[{q: -1}, {q: 1}], actuators=[a * q + b * q**2],
        accuracy={"delta_x": {q: 0.1}, "delta_rho": 0.05},
        criteria={"size": (a + b, "min")},
        drawing={"points": {"A": (a, 0, 0), "B": (0, b, q)}, "segments": [("A", "B")]})
    """)

# (what is edited, the text replaced, its replacement, a check that the new value is the one used)
EDITS = [
    ("allowed range", "a: (1, 2)", "a: (1.25, 2)", lambda m, arch: m.meta["design"][0]["lo"] == 1.25),
    ("epsilon", "epsilon={a: 0.1", "epsilon={a: 0.05", lambda m, arch: abs(m.meta["design"][0]["epsilon"] - 0.05) < 1e-15),
    ("workspace range", "pose={q: (-1, 1)}", "pose={q: (-1, 1.5)}", lambda m, arch: m.meta["pose"][0]["hi"] == 1.5),
    ("check point", "[{q: -1}, {q: 1}]", "[{q: -0.5}, {q: 1}]",
     lambda m, arch: m.meta["checkpoints"][0]["lo"] == [-0.5]),
    ("accuracy bound", '"delta_rho": 0.05', '"delta_rho": 0.0625', lambda m, arch: m.accuracy_defaults()[2][0] == 0.0625),
    ("criterion", '"size": (a + b, "min")', '"size": (a * b, "max")',
     lambda m, arch: str(arch.criteria[0].expr) == "a*b" and arch.criteria[0].direction == "max"),
    ("drawing", '"A": (a, 0, 0)', '"A": (2 * a, 0, 0)', lambda m, arch: str(arch.drawing["points"]["A"][0]) == "2*a"),
]


@pytest.fixture(scope="module", autouse=True)
def own_cache(tmp_path_factory):
    """This file's tests see their first builds as builds: a cache of their own (the session's is shared by
    the pytest-xdist workers, and another worker may have built the same file in it)."""
    import os

    old = os.environ["IVDESIGN_CACHE_DIR"]
    os.environ["IVDESIGN_CACHE_DIR"] = str(tmp_path_factory.mktemp("pipeline-cache"))
    yield
    os.environ["IVDESIGN_CACHE_DIR"] = old


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    folder = tmp_path_factory.mktemp("loop")
    path = folder / "edits.py"
    path.write_text(BASE)
    got = obtain_module(path)
    assert got.way == "built"
    return folder, path, got


@pytest.mark.parametrize("what, old, new, used", EDITS, ids=[e[0] for e in EDITS])
def test_editing_numbers_criteria_or_drawings_compiles_nothing(base, what, old, new, used):
    folder, path, first = base
    edited = folder / f"edited-{what.replace(' ', '-')}.py"
    assert old in BASE
    edited.write_text(BASE.replace(old, new))
    got = obtain_module(edited)
    assert got.way == "shape", f"editing the {what} should reuse the module ({got.how})"
    assert got.module.key == first.module.key and got.generated is None
    assert used(got.module, got.arch), f"the new {what} is used"
    again = obtain_module(edited)
    assert again.way == "index" and again.module.meta == got.module.meta


def test_editing_a_constraint_compiles_again_but_not_j_inverse(base):
    folder, path, first = base
    edited = folder / "constraint.py"
    edited.write_text(BASE.replace("a * q**2 + b * q <= 3", "a * q**2 + b * q <= 2"))
    got = obtain_module(edited)
    assert got.way == "built" and got.module.key != first.module.key
    assert find_units(first.module.path.parent.parent, signature.jinv_key(got.arch)) is not None
    jinv = {n: t for n, t in got.generated.files.items() if "_accuracy" in n or "_jinv_" in n}
    assert jinv and all(first.module.path.parent.joinpath(n).read_text() == t for n, t in jinv.items())


def test_an_unchanged_file_is_found_without_sympy(tmp_path):
    (tmp_path / "edits.py").write_text(BASE)
    assert ivdesign("gen", "edits.py", "-q", cwd=tmp_path).returncode == 0
    script = ("import sys\nfrom ivdesign.cli import main\n"
              "code = main(sys.argv[1:])\nprint('sympy imported' if 'sympy' in sys.modules else 'no sympy', code)\n")
    for command in (["gen", "edits.py", "-q"], ["solve", "edits.py", "--poses", "points", "-q", "--out", "r.npz"]):
        run = subprocess.run([sys.executable, "-c", script, *command], cwd=tmp_path, capture_output=True, text=True,
                             timeout=300)
        assert run.stdout.split() == ["no", "sympy", "0"], (command, run.stdout, run.stderr)


def test_select_and_resume_accept_an_edit_that_leaves_the_problem(tmp_path):
    (tmp_path / "edits.py").write_text(BASE)
    solved = ivdesign("solve", "edits.py", "--poses", "points", "-q", "--out", "r.npz", cwd=tmp_path)
    assert solved.returncode == 0, solved.stderr
    (tmp_path / "edits.py").write_text(BASE.replace('"size": (a + b, "min")', '"mass": (a * b, "max")'))
    chosen = ivdesign("select", "r.npz", cwd=tmp_path)
    assert chosen.returncode == 0, chosen.stderr
    assert "mass (max)" in chosen.stdout, "the edited criterion is the one ranked"
    (tmp_path / "edits.py").write_text(BASE.replace("a: (1, 2)", "a: (1.25, 2)"))
    refused = ivdesign("select", "r.npz", cwd=tmp_path)
    assert refused.returncode == 2 and "changed since the run" in refused.stderr


def test_a_module_built_from_python_leaves_the_cache_as_solve_would(tmp_path):
    """compile_architecture (the Python API) indexes the module by the file's bytes as obtain_module does,
    with its shape: a copy of the file solved by the command line then finds it, and its results stay
    usable by report after an edit that changes nothing of the problem (they used to be refused as
    'changed since the run': the index recorded no shape)."""
    from conftest import REPO
    from generator import compile_architecture, load_architecture

    compile_architecture(load_architecture(str(REPO / "examples" / "planar_2r.py")), form="best")
    (tmp_path / "arm.py").write_text((REPO / "examples" / "planar_2r.py").read_text())
    assert ivdesign("solve", "arm.py", "--poses", "points", "-q", "--out", "r.npz", cwd=tmp_path).returncode == 0
    with open(tmp_path / "arm.py", "a") as f:
        f.write("# a comment: the same problem\n")
    done = ivdesign("report", "r.npz", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "changed since the run" not in done.stdout + done.stderr, done.stdout
