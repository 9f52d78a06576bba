"""Files of ivdesign: the results files and checkpoints are written with the user's umask, like the CSV
and HTML files (issue 27).

Calls the command line's `main` in-process on a tiny architecture (one module build for the whole file:
the natural form on the check points)."""
from __future__ import annotations

import os
import textwrap

import pytest

from ivdesign.cli import main
from kernel.paving import read_npz

TOY = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, b, q = sp.symbols("a b q")
    architecture = Architecture(name="toy_kinds", design={a: (0, 1), b: (0, 1)}, epsilon={a: EPS, b: 0.125},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1, "shape": q <= 0.15},
        criteria={"big": (a + b, "max")}, checkpoints=[{q: 0}, {q: sp.Rational(1, 10)}])
    """)
FAST = ["--poses", "points", "--form", "natural", "-q"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A folder with toy.py, r.npz (toy's complete results), s.npz and s.checkpoint.npz (a run of
    toy stopped after one box) and r-samples.csv."""
    folder = tmp_path_factory.mktemp("kinds")
    (folder / "toy.py").write_text(TOY.replace("EPS", "0.125"))
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        assert main(["solve", "toy.py", *FAST, "--out", "r.npz"]) == 0
        assert main(["solve", "toy.py", *FAST, "--out", "s.npz", "--max-boxes", "1"]) == 0
        assert main(["sample", "r.npz", "-q"]) == 0
    finally:
        os.chdir(cwd)
    return folder


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_results_and_checkpoints_follow_the_umask(files, capsys, monkeypatch, tmp_path, umask):
    monkeypatch.chdir(files)
    old = os.umask(umask)
    try:
        assert main(["solve", "toy.py", *FAST, "--out", str(tmp_path / "u.npz"), "--max-boxes", "1"]) == 0
        assert main(["sample", "r.npz", "-q", "--out", str(tmp_path / "u-samples.csv")]) == 0
    finally:
        os.umask(old)
    for name in ("u.npz", "u.checkpoint.npz", "u-samples.csv"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o666 & ~umask, name
    assert read_npz(tmp_path / "u.npz", "results file")[1]["kind"] == "ivdesign results"
    assert not list(tmp_path.glob(".*.tmp")), "no temporary file left"
