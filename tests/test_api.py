"""The Python API (ivdesign/api.py): the examples of docs/api.md run as shown, the API gives the command
line's paving and files for the same options, and a user's mistake is an IvdesignError naming the option.

The docs' example is a small architecture of its own (two_link.py, written from the docs): one module to
build (it is solved on its check points and segments, both with the form best), shared by every test here
through the session's module cache, which the command line run as a subprocess uses too.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import ivdesign
from test_cli import ivdesign as command

DOCS = Path(__file__).resolve().parent.parent / "docs" / "api.md"
# the meta of two solves of one problem differs only in these: the run, the time, the versions' line
PER_RUN = {"run_id", "seconds", "source", "stats"}


def blocks(text: str) -> list[tuple[str, str]]:
    """(info string, code) of every fenced ```python block, in order."""
    return [(m.group(1).strip(), m.group(2)) for m in re.finditer(r"^```python([^\n]*)\n(.*?)^```\s*$", text,
                                                                    re.S | re.M)]


@pytest.fixture(scope="module")
def two_link(tmp_path_factory) -> Path:
    """The docs' architecture file, in a folder of its own."""
    folder = tmp_path_factory.mktemp("two_link")
    (info, code), = [(i, c) for i, c in blocks(DOCS.read_text()) if i == "file=two_link.py"]
    (folder / "two_link.py").write_text(code)
    return folder / "two_link.py"


def load_npz(path: Path) -> tuple[dict, dict]:
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads(str(arrays.pop("meta")))


def same_results(a: tuple[dict, dict], b: tuple[dict, dict]) -> None:
    """The same paving, box for box, and the same meta but for what is per run."""
    (aa, am), (ba, bm) = a, b
    assert sorted(aa) == sorted(ba)
    for k in aa:
        np.testing.assert_array_equal(aa[k], ba[k], err_msg=k)
    for k in set(am) | set(bm):
        if k not in PER_RUN:
            assert am.get(k) == bm.get(k), k
    counts = ("boxes_tested", "pair_evaluations", "rounds", "design_bisections", "pose_bisections")
    assert {k: am["stats"][k] for k in counts} == {k: bm["stats"][k] for k in counts}
    assert am["source"]["name"] == bm["source"]["name"]
    assert Path(am["source"]["file"]).resolve() == Path(bm["source"]["file"]).resolve()


def test_the_docs_examples_run_as_shown(tmp_path, monkeypatch, capsys):
    """Every ```python block of docs/api.md, in order, in one namespace, in a fresh folder (a block
    ```python file=NAME is a file the next blocks use: written, not run)."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    found = blocks(DOCS.read_text())
    assert len(found) >= 6
    for info, code in found:
        if info.startswith("file="):
            Path(info[len("file="):]).write_text(code)
            continue
        exec(compile(code, f"{DOCS.name} block", "exec"), namespace)
    out = capsys.readouterr().out
    assert "ivdesign select:" in out and "Pareto-optimal" in out and "certified" in out
    assert "poses='cube': choose from box, points, segments" in out
    assert (tmp_path / "two_link-points.npz").is_file() and (tmp_path / "two_link.html").is_file()
    res = namespace["res"]
    assert res.path == Path("two_link-points.npz") and res.shares["feasible"] > 0.2


def test_solve_gives_the_command_lines_paving(two_link, tmp_path):
    """The same options, the same paving box for box and the same file: ivdesign.solve then save, against
    `ivdesign solve` run as a subprocess (a second option set: the segments, no contraction)."""
    for flags, options in ((["--poses", "points", "--eps-scale", "2"], {"poses": "points", "eps_scale": 2}),
                           (["--poses", "segments", "--eps-scale", "4", "--contract", "none", "--varpi", "0.25"],
                            {"poses": "segments", "eps_scale": 4, "contract": "none", "varpi": 0.25})):
        cli = tmp_path / "cli.npz"
        run = command("solve", str(two_link), *flags, "--out", str(cli), "-q", "--force", cwd=tmp_path)
        assert run.returncode == 0, run.stderr
        res = ivdesign.solve(two_link, **options)
        assert res.path is None and not (tmp_path / "results").exists()  # (no file without out=)
        api = res.save(tmp_path / "api.npz", overwrite=True)
        same_results(load_npz(cli), load_npz(api))
        arrays, meta = load_npz(cli)
        for c in ivdesign.CATEGORIES:
            np.testing.assert_array_equal(res.boxes(c)[0], arrays[f"{c}_lo"])
            np.testing.assert_array_equal(res.boxes(c)[1], arrays[f"{c}_hi"])
            assert res.shares[c] == meta["volumes"][c] / meta["apb_volume"]
        assert res.counts == meta["counts"]
        np.testing.assert_array_equal(res.witnesses()[0], arrays["infeasible_witness_lo"])
    # out= writes the file the command writes, refusing an existing one without force=True
    with pytest.raises(ivdesign.UsageError, match="exists and holds the results of two_link.*--force"):
        ivdesign.solve(two_link, poses="segments", eps_scale=4, contract="none", varpi=0.25, out=cli)
    written = ivdesign.solve(two_link, poses="segments", eps_scale=4, contract="none", varpi=0.25, out=cli, force=True)
    assert written.path == cli and written.complete
    same_results(load_npz(cli), load_npz(api))


def test_save_refuses_to_overwrite_and_open_results_reads_it_back(two_link, tmp_path):
    res = ivdesign.solve(ivdesign.load(two_link), poses="points", eps_scale=4)
    path = res.save(tmp_path / "r.npz")
    before = path.read_bytes()
    with pytest.raises(ivdesign.UsageError, match=r"r\.npz: exists and holds the results of two_link.*overwrite=True"):
        res.save(path)
    assert path.read_bytes() == before
    (tmp_path / "mine.txt").write_text("a user's file")
    with pytest.raises(ivdesign.UsageError, match="exists and is not a file of ivdesign"):
        res.save(tmp_path / "mine.txt")
    res.save(path, overwrite=True)
    again = ivdesign.open_results(path)
    assert again.shares == res.shares and again.design_names == ["l1", "l2"] and again.complete
    for c in ivdesign.CATEGORIES:
        np.testing.assert_array_equal(again.boxes(c)[0], res.boxes(c)[0])


def test_a_stopped_solve_resumes_to_the_same_paving(two_link, tmp_path):
    whole = ivdesign.solve(two_link, poses="segments", eps_scale=2, quiet=True)
    stopped = ivdesign.solve(two_link, poses="segments", eps_scale=2, max_boxes=20, checkpoint=tmp_path / "c.npz")
    assert not stopped.complete and stopped.reason == "box limit" and stopped.shares["pending"] > 0
    assert stopped.checkpoint == tmp_path / "c.npz" and stopped.checkpoint.is_file()
    with pytest.raises(ivdesign.UsageError, match="checkpoint of an interrupted solve.*resume="):
        ivdesign.open_results(tmp_path / "c.npz")
    with pytest.raises(ivdesign.UsageError, match="--eps-scale 4 differs from the checkpoint.s --eps-scale 2"):
        ivdesign.solve(two_link, eps_scale=4, resume=tmp_path / "c.npz")
    resumed = ivdesign.solve(two_link, resume=tmp_path / "c.npz")
    assert resumed.complete and not (tmp_path / "c.npz").exists()
    for c in ivdesign.CATEGORIES:
        np.testing.assert_array_equal(np.sort(resumed.boxes(c)[0], axis=0), np.sort(whole.boxes(c)[0], axis=0))


def test_sample_select_verify_give_the_commands_results(two_link, tmp_path):
    res = ivdesign.solve(two_link, poses="points", eps_scale=2, out=tmp_path / "r.npz")
    # sample: the same designs as the command's CSV (and the same CSV with out=)
    run = command("sample", "r.npz", "--how", "random", "--per-box", "3", "--seed", "7", "--tolerance", "default",
                  "--out", "cli.csv", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    samples = res.sample(how="random", per_box=3, seed=7, tolerance="default", out=tmp_path / "api.csv")
    table = np.loadtxt(tmp_path / "cli.csv", delimiter=",", skiprows=2)
    np.testing.assert_array_equal(samples.designs, table[:, :2])
    np.testing.assert_array_equal(samples.box, table[:, 2])
    cli_head, *cli_rows = (tmp_path / "cli.csv").read_text().splitlines()
    api_head, *api_rows = (tmp_path / "api.csv").read_text().splitlines()
    assert api_rows == cli_rows
    cli_info, api_info = (json.loads(h.split(" ", 3)[3]) for h in (cli_head, api_head))
    assert {**cli_info, "results": None} == {**api_info, "results": None}  # (the path as given differs)
    with pytest.raises(ivdesign.UsageError, match="api.csv: exists"):
        res.sample(out=tmp_path / "api.csv")
    # select: the command's text and table
    run = command("select", "r.npz", "--out", "cli-select.csv", "--show", "3", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    opened = ivdesign.open_results(tmp_path / "r.npz")
    selection = opened.select(show=3, out=tmp_path / "api-select.csv")
    assert run.stdout == selection.text() + "\n  table  cli-select.csv\n"
    assert ((tmp_path / "cli-select.csv").read_text().splitlines()[1:]
            == (tmp_path / "api-select.csv").read_text().splitlines()[1:])
    # verify: the command's verdicts and text
    best = selection.designs[selection.pareto[0]]
    design = ",".join(f"l{k + 1}={float(v)!r}" for k, v in enumerate(best))
    run = command("verify", str(two_link), "--design", design, "--varpi", "0.05", cwd=tmp_path)
    checked = res.verify(design=dict(zip(res.design_names, best)), varpi=0.05)
    assert run.stdout == str(checked) + "\n" and run.returncode == (0 if checked.certified else 1)
    both = ivdesign.verify(two_link, designs=[best, [20.0, 20.0]], varpi=0.05)
    assert both.statuses == [checked.statuses[0], "violated"] and both.verdicts[1].pose_lo is not None
    # report
    assert res.report() == tmp_path / "r.html" and (tmp_path / "r.html").read_text().startswith("<!DOCTYPE html>")
    with pytest.raises(ivdesign.UsageError, match="r.html: exists"):
        res.report()


@pytest.mark.parametrize("options, words", [
    ({"eps": 2}, ["unknown option eps=2", "eps_scale"]),
    ({"epsscale": 2}, ["unknown option epsscale=2", "did you mean eps_scale?"]),
    ({"poses": "cube"}, ["poses='cube'", "box, points, segments"]),
    ({"eps_scale": "2"}, ["eps_scale='2'", "must be a number"]),
    ({"eps_scale": -1}, ["--eps-scale", "positive"]),
    ({"jobs": 1.5}, ["jobs=1.5", "whole number"]),
    ({"vpb": "both"}, ["vpb='both'", "simultaneous"]),
    ({"contract": "outer+foo"}, ["--contract", "'outer+foo'"]),
    ({"require": "nothing"}, ["nothing"]),
    ({"delta_x": {"x": "a"}}, ["--delta-x x", "'a' is not a number"]),
    ({"force": "yes"}, ["force='yes'", "True or False"]),
    ({"varpi": 2}, ["--varpi", "(0, 1]"]),
])
def test_a_bad_option_is_an_error_naming_it(two_link, tmp_path, options, words):
    with pytest.raises(ivdesign.IvdesignError) as caught:
        ivdesign.solve(two_link, **{"poses": "points", **options})
    for w in words:
        assert w in str(caught.value), str(caught.value)


def test_mistakes_are_ivdesign_errors(two_link, tmp_path):
    with pytest.raises(ivdesign.ArchitectureError, match="no bundled architecture has this name.*planar_3rpr"):
        ivdesign.load("planar_3rp")
    with pytest.raises(ivdesign.ArchitectureError, match="no bundled architecture"):
        ivdesign.solve("planar_3rp")
    with pytest.raises(ivdesign.UsageError, match="is an architecture file, not a results file"):
        ivdesign.open_results(two_link)
    with pytest.raises(ivdesign.IvdesignError, match="nothere.npz: results file not found"):
        ivdesign.open_results(tmp_path / "nothere.npz")
    res = ivdesign.solve(two_link, poses="points", eps_scale=4)
    with pytest.raises(ivdesign.UsageError, match="unknown option per_boxes=2; did you mean per_box?"):
        res.sample(per_boxes=2)
    with pytest.raises(ivdesign.UsageError, match="how='middle': choose from centres, random, grid"):
        res.sample(how="middle")
    with pytest.raises(ivdesign.UsageError, match="--design: 'l3' is not a parameter here"):
        res.verify(design={"l3": 1})
    with pytest.raises(ivdesign.UsageError, match="give the designs to verify"):
        res.verify()
    with pytest.raises(ivdesign.UsageError, match="--fraction must be in"):
        res.select(fraction=2)
    with pytest.raises(ivdesign.UsageError, match="--pair 'l1:l3'"):
        res.report(tmp_path / "x.html", pair="l1:l3")
    with pytest.raises(ivdesign.UsageError, match="give the HTML file's path"):
        res.report()
    edited = ivdesign.load(two_link)
    two_link.write_text(two_link.read_text() + "\n# edited\n")
    try:
        with pytest.raises(ivdesign.UsageError, match="changed since it was loaded"):
            ivdesign.solve(edited)
    finally:
        two_link.write_text(two_link.read_text().replace("\n# edited\n", ""))
