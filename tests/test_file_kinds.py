"""A file of the wrong kind, or of another architecture, is refused in one line that names the file, what it
is and what was wanted, before anything is written (issue 27); an epsilon larger than its parameter's range
and an `eval` pose box outside the workspace are accepted with one warning line; the results files and
checkpoints are written with the user's umask, like the CSV and HTML files.

Calls the command line's `main` in-process on a tiny architecture (one module build for the whole file:
the natural form on the check points) and a second one that is loaded, never compiled."""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

from generator import load_architecture
from generator.errors import ArchitectureError
from ivdesign.cli import main
from kernel.paving import read_npz, write_npz

TOY = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, b, q = sp.symbols("a b q")
    architecture = Architecture(name="toy_kinds", design={a: (0, 1), b: (0, 1)}, epsilon={a: EPS, b: 0.125},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1, "shape": q <= 0.15},
        criteria={"big": (a + b, "max")}, checkpoints=[{q: 0}, {q: sp.Rational(1, 10)}])
    """)
OTHER = TOY.replace("toy_kinds", "other_kinds").replace("a**2 + b**2", "a + b")
FAST = ["--poses", "points", "--form", "natural", "-q"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A folder with toy.py, other.py, r.npz (toy's complete results), s.npz and s.checkpoint.npz (a run of
    toy stopped after one box) and r-samples.csv."""
    folder = tmp_path_factory.mktemp("kinds")
    (folder / "toy.py").write_text(TOY.replace("EPS", "0.125"))
    (folder / "other.py").write_text(OTHER.replace("EPS", "0.125"))
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        assert main(["solve", "toy.py", *FAST, "--out", "r.npz"]) == 0
        assert main(["solve", "toy.py", *FAST, "--out", "s.npz", "--max-boxes", "1"]) == 0
        assert main(["sample", "r.npz", "-q"]) == 0
    finally:
        os.chdir(cwd)
    return folder


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


def refused(folder, capsys, monkeypatch, args, *parts):
    """Run `args` in `folder`: exit status 2, one line on stderr with every part in it, no file written,
    changed or removed."""
    monkeypatch.chdir(folder)
    before = snapshot(folder)
    capsys.readouterr()
    status = main(args)
    err = capsys.readouterr().err
    assert status == 2, (args, err)
    assert err.count("\n") == 1 and err.startswith("ivdesign: error: "), (args, err)
    for part in parts:
        assert part in err, (args, part, err)
    assert snapshot(folder) == before, (args, "wrote something")
    return err


IS_RESULTS = "r.npz: is a results file of ivdesign solve (toy_kinds on the check points at epsilon x 1)"
NOT_ARCH = "not an architecture file (Python"
IS_ARCH = "toy.py: is an architecture file (Python, name='toy_kinds'), not a results file"


@pytest.mark.parametrize("command", [["gen"], ["eval"], ["forms"], ["solve"],
                                     ["verify", "--design", "a=0.1,b=0.1"]])
def test_a_results_file_given_as_the_architecture(files, capsys, monkeypatch, command):
    err = refused(files, capsys, monkeypatch, [command[0], "r.npz", *command[1:]], IS_RESULTS, NOT_ARCH,
                  "its architecture file: toy.py")
    assert "null bytes" not in err and "syntax error" not in err


def test_a_checkpoint_given_as_the_architecture(files, capsys, monkeypatch):
    refused(files, capsys, monkeypatch, ["solve", "s.checkpoint.npz"],
            "s.checkpoint.npz: is a checkpoint of an interrupted ivdesign solve (toy_kinds on the check points at epsilon x 1)",
            NOT_ARCH)


def test_the_loader_names_a_binary_file(tmp_path):
    """Without the command line's check (a Python caller of load_architecture): no 'null bytes'."""
    write_npz(tmp_path / "x.npz", {"a": np.zeros(2)}, {"kind": "ivdesign results"})
    with pytest.raises(ArchitectureError, match=r"x\.npz: is a zip archive .*not an architecture file \(Python\)"):
        load_architecture(tmp_path / "x.npz")
    (tmp_path / "x.bin").write_bytes(b"x = 1\0\1")
    with pytest.raises(ArchitectureError, match=r"x\.bin: is a binary file, not an architecture file"):
        load_architecture(tmp_path / "x.bin")


@pytest.mark.parametrize("command", [["sample"], ["select"], ["report"]])
def test_an_architecture_file_given_as_the_results(files, capsys, monkeypatch, command):
    err = refused(files, capsys, monkeypatch, [*command, "toy.py"], IS_ARCH, "(the .npz of ivdesign solve)",
                  "solve it first: ivdesign solve toy.py")
    assert "allow_pickle" not in err


def test_an_architecture_file_given_to_refine_or_resume(files, capsys, monkeypatch):
    refused(files, capsys, monkeypatch, ["solve", "toy.py", *FAST, "--refine", "toy.py", "--eps-scale", "0.5"],
            "--refine " + IS_ARCH)
    refused(files, capsys, monkeypatch, ["solve", "toy.py", *FAST, "--resume", "toy.py"],
            "--resume toy.py: is an architecture file (Python, name='toy_kinds'), not a checkpoint")


def test_a_checkpoint_or_a_table_given_as_the_results(files, capsys, monkeypatch):
    refused(files, capsys, monkeypatch, ["report", "s.checkpoint.npz"],
            "s.checkpoint.npz: is a checkpoint of an interrupted ivdesign solve (toy_kinds", "not a results file",
            "continue its run: ivdesign solve toy.py --resume s.checkpoint.npz")
    refused(files, capsys, monkeypatch, ["sample", "r-samples.csv", "--out", "x.csv"],
            "r-samples.csv: is a design table (CSV) of ivdesign sample of r.npz, not a results file")


def test_a_results_file_given_as_the_checkpoint(files, capsys, monkeypatch):
    refused(files, capsys, monkeypatch, ["solve", "toy.py", "--resume", "s.npz"],
            "--resume s.npz: is a results file of ivdesign solve (toy_kinds", "not a checkpoint",
            "its run's checkpoint: s.checkpoint.npz")
    refused(files, capsys, monkeypatch, ["solve", "toy.py", "--resume", "r.npz"],
            "--resume " + IS_RESULTS, "its run is complete: nothing to resume")


def test_a_results_file_given_as_the_designs(files, capsys, monkeypatch):
    for args in (["verify", "toy.py", "--designs", "r.npz"], ["select", "r.npz", "--samples", "r.npz"]):
        refused(files, capsys, monkeypatch, args, f"{args[-2]} " + IS_RESULTS, "not a design file (a CSV",
                "draw designs from it: ivdesign sample r.npz")


@pytest.mark.parametrize("command", ["select", "report"])
def test_the_results_of_another_architecture(files, capsys, monkeypatch, command):
    refused(files, capsys, monkeypatch, [command, "r.npz", "--arch", "other.py"],
            "r.npz: is a results file of the architecture toy_kinds, but --arch other.py is the architecture "
            "other_kinds; give the file of toy_kinds with --arch FILE (the run's was toy.py)")


def test_a_checkpoint_or_results_of_another_architecture_in_solve(files, capsys, monkeypatch):
    refused(files, capsys, monkeypatch, ["solve", "other.py", "--resume", "s.checkpoint.npz"],
            "--resume s.checkpoint.npz: is a checkpoint of the architecture toy_kinds (toy.py), not of other_kinds "
            "(other.py)")
    refused(files, capsys, monkeypatch, ["solve", "other.py", *FAST, "--refine", "r.npz", "--eps-scale", "0.5"],
            "--refine r.npz: is a results file of the architecture toy_kinds (toy.py), not of other_kinds "
            "(other.py)")


def test_an_epsilon_larger_than_its_range_is_warned_of(files, capsys, monkeypatch, tmp_path):
    (tmp_path / "wide.py").write_text(TOY.replace("EPS", "2.5"))
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["gen", "wide.py", "--form", "natural", "-q"]) == 0
    err = capsys.readouterr().err
    assert err == ("ivdesign gen: warning: epsilon larger than the parameter's allowed range: a 2.5 > 1 (range "
                   "[0, 1]); this parameter is never bisected and the neglected share grows (give an epsilon "
                   "below the range's width)\n"), err
    monkeypatch.chdir(files)
    assert main(["solve", "toy.py", *FAST, "--eps-scale", "10", "--out", str(tmp_path / "e.npz")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ivdesign solve: warning: epsilon (x 10 of the file's) larger "
                                                   "than the parameter's allowed range: a 1.25 > 1 (range [0, 1]), "
                                                   "b 1.25 > 1"), err
    assert (tmp_path / "e.npz").is_file(), "the run goes on"


def test_an_eval_pose_box_outside_the_workspace_is_warned_of(files, capsys, monkeypatch):
    monkeypatch.chdir(files)
    capsys.readouterr()
    assert main(["eval", "toy.py", "--form", "natural", "--pose", "q=0.1"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["eval", "toy.py", "--form", "natural", "--pose", "q=0.17:0.3"]) == 0
    out, err = capsys.readouterr()
    assert err == ("ivdesign eval: warning: the pose box lies outside the workspace (q [0.17, 0.3] beyond [0, 0.2]; "
                   "shape fails at every pose of the box): evaluated there all the same\n"), err
    assert "pair:" in out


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
