"""Design files (ivdesign/designs.py): what `sample` and `select` write loads with numpy.loadtxt as the
README says and reads back by column name; writes are atomic; every bad file is a one-line error naming
it; and `verify --designs`, `select --samples` read through it from the command line."""
from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
from test_cli import assert_clean_error
from test_select import solved_toy

from ivdesign.designs import read_designs, write_csv
from ivdesign.errors import UsageError


def test_written_files_load_with_numpy_and_read_back_by_name(tmp_path):
    path = tmp_path / "sub" / "d.csv"  # a missing folder is created
    rows = [[0.1, 1e-300, 3, True], [-2.5, 1 / 3, 0, False]]
    write_csv(path, {"seed": 4}, ["a", "b", "box", "flag"], rows, command="sample")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# ivdesign sample ") and json.loads(lines[0][len("# ivdesign sample "):]) == {"seed": 4}
    assert lines[1] == "a,b,box,flag" and lines[2] == "0.1,1e-300,3,1"
    data = np.loadtxt(path, delimiter=",", skiprows=2)
    assert data.tolist() == [[0.1, 1e-300, 3, 1], [-2.5, 1 / 3, 0, 0]]  # repr: every double round-trips
    assert read_designs(path, ["flag", "a"]).tolist() == [[1, 0.1], [0, -2.5]]
    assert [p.name for p in path.parent.iterdir()] == ["d.csv"], "no temporary file left"
    umask = os.umask(0o022)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, "readable as a file written with open()"


def test_a_failed_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "d.csv"
    write_csv(path, {}, ["a"], [[1.0]], command="sample")
    before = path.read_bytes()

    def rows():
        yield [2.0]
        raise RuntimeError("the command failed half way")

    with pytest.raises(RuntimeError):
        write_csv(path, {}, ["a"], rows(), command="sample")
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["d.csv"]
    (tmp_path / "blocker").write_text("a file, not a folder")
    with pytest.raises(UsageError, match=r"blocker/d.csv: cannot be written"):
        write_csv(tmp_path / "blocker" / "d.csv", {}, ["a"], [[1.0]], command="sample")


@pytest.mark.parametrize("text, words", [
    (None, "d.csv: design file not found"),
    ("# only a comment\n\n", "d.csv: no header line"),
    ("a,c\n1,2\n", "d.csv: no column b in its header (columns: a, c)"),
    ("# made by hand\na,b\n1,2\n1,x\n", "d.csv: line 4: 'x' in column b is not a finite number"),
    ("a,b\n1,2\n1,nan\n", "d.csv: line 3: 'nan' in column b is not a finite number"),
    ("a,b\n1,2,3\n", "d.csv: line 2 has 3 values under a header of 2 columns"),
])
def test_bad_design_files_are_one_line_errors_naming_the_file(tmp_path, text, words):
    path = tmp_path / "d.csv"
    if text is not None:
        path.write_text(text)
    with pytest.raises(UsageError) as err:
        read_designs(path, ["a", "b"])
    assert words in str(err.value) and "\n" not in str(err.value)


def test_verify_and_select_read_design_files_by_column_name(tmp_path):
    run = solved_toy(tmp_path)
    assert run("sample", "r.npz", "-q").returncode == 0
    samples = tmp_path / "r-samples.csv"
    data = np.loadtxt(samples, delimiter=",", skiprows=2, ndmin=2)
    # the same designs with the columns swapped and without the '#' line: the same ranking
    swapped = tmp_path / "swapped.csv"
    swapped.write_text("box,b,a\n" + "".join(f"{int(k)},{float(b)!r},{float(a)!r}\n" for a, b, k in data))
    for csv, out in ((samples, "one.csv"), (swapped, "two.csv")):
        result = run("select", "r.npz", "--samples", str(csv), "--out", out)
        assert result.returncode == 0, result.stderr
    one = np.loadtxt(tmp_path / "one.csv", delimiter=",", skiprows=2)
    two = np.loadtxt(tmp_path / "two.csv", delimiter=",", skiprows=2)
    assert np.array_equal(one, two) and np.array_equal(one[:, :2], data[:, :2])
    assert (tmp_path / "two.csv").read_text().splitlines()[0].startswith("# ivdesign select {")
    (tmp_path / "bad.csv").write_text("a,c\n0.1,0.2\n")
    assert_clean_error(run("select", "r.npz", "--samples", "bad.csv"), "bad.csv: no column b in its header")
    assert_clean_error(run("verify", "toy.py", "--designs", "bad.csv"), "bad.csv: no column b in its header")
    (tmp_path / "bad.csv").write_text("a,b\n0.1,0.2\n0.1,\n")
    assert_clean_error(run("verify", "toy.py", "--designs", "bad.csv"), "bad.csv: line 3: '' in column b")
    verified = run("verify", "toy.py", "--designs", str(swapped), "--limit", "2")
    assert verified.returncode == 0 and "certified 2, violated 0" in verified.stdout, verified.stdout + verified.stderr
