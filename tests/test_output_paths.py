"""Output paths are checked before any work: a results file, checkpoint, samples, table or report that
cannot be written is a one-line error naming the path before anything is loaded, compiled or solved
(rather than a traceback after the work); a missing folder that can be created is created."""
from __future__ import annotations


import pytest
from test_cli import assert_clean_error, ivdesign
from test_select import solved_toy
from test_solve_cli import NO_POINTS


def test_solve_checks_the_results_and_checkpoint_paths_first(tmp_path):
    (tmp_path / "toy.py").write_text(NO_POINTS)
    (tmp_path / "blocker").write_text("a file where a folder should be")
    solve = ("solve", "toy.py", "-q", "--cache-dir", "cache")
    assert_clean_error(ivdesign(*solve, "--out", "blocker/r.npz", cwd=tmp_path),
                       "blocker/r.npz: cannot write the results file: blocker is a file, not a folder")
    assert_clean_error(ivdesign(*solve, "--out", "blocker/deeper/r.npz", cwd=tmp_path),
                       "blocker/deeper/r.npz: cannot write the results file: blocker is a file, not a folder")
    assert_clean_error(ivdesign(*solve, "--checkpoint", "blocker/c.npz", cwd=tmp_path),
                       "blocker/c.npz: cannot write the checkpoint: blocker is a file, not a folder")
    (tmp_path / "taken").mkdir()
    assert_clean_error(ivdesign(*solve, "--out", "taken", cwd=tmp_path),
                       "taken: is a folder; give a file name for the results file")
    (tmp_path / "results").write_text("")
    assert_clean_error(ivdesign(*solve, cwd=tmp_path),
                       "results: cannot write the results file: results is a file, not a folder")
    assert not (tmp_path / "cache").exists(), "refused before compiling anything"
    (tmp_path / "results").unlink()
    assert_clean_error(ivdesign(*solve, "--eps-scale", "-1", "--out", "new/deeper/r.npz", cwd=tmp_path), "--eps-scale")
    assert not (tmp_path / "new").exists(), "a failed command leaves no folder behind"
    ok = ivdesign(*solve, "--out", "new/deeper/r.npz", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "new" / "deeper" / "r.npz").is_file()
    assert sorted(p.name for p in (tmp_path / "new" / "deeper").iterdir()) == ["r.npz"], "no check file left"


def test_sample_select_and_report_check_their_output_first(tmp_path):
    run = solved_toy(tmp_path)
    (tmp_path / "blocker").write_text("a file where a folder should be")
    for command, what in (("sample", "samples"), ("select", "table"), ("report", "report")):
        assert_clean_error(run(command, "r.npz", "--out", "blocker/out"),
                           f"blocker/out: cannot write the {what}: blocker is a file, not a folder")
        ok = run(command, "r.npz", "--out", f"new/{command}/out")
        assert ok.returncode == 0, ok.stderr
        assert [p.name for p in (tmp_path / "new" / command).iterdir()] == ["out"]
    assert (tmp_path / "new" / "report" / "out").read_text().startswith("<!DOCTYPE html>")
