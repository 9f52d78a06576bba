"""Nothing lost, nothing overwritten silently, as a user meets it on the command line: a resume writes
where the interrupted run was writing; an existing results file, checkpoint, samples, table or report
stops the command before any work unless --force (or a new name); default results names carry the
options that change the paving; --refine scales the previous run's epsilon and never writes over it;
derived files record the sha256 of their results file, and the commands reading them check it."""
from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import pytest
from test_cli import assert_clean_error, ivdesign
from test_select import solved_toy
from test_solve_cli import NO_POINTS, load, same_paving

PLANAR = ("solve", "planar_3rpr", "--poses", "points", "--eps-scale", "4")  # 983 boxes, a few hundredths of a second


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def first_line_info(path: Path, command: str) -> dict:
    first = path.read_text().splitlines()[0]
    assert first.startswith(f"# ivdesign {command} {{"), first
    return json.loads(first[len(f"# ivdesign {command} "):])


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    """An uninterrupted run of PLANAR: the paving every interrupted and resumed one ends with."""
    folder = tmp_path_factory.mktemp("whole")
    result = ivdesign(*PLANAR, "-q", "--out", "whole.npz", cwd=folder)
    assert result.returncode == 0, result.stderr
    return folder / "whole.npz"


def stop(folder: Path, out: str) -> None:
    """PLANAR stopped after 100 boxes, writing `out` and its checkpoint."""
    result = ivdesign(*PLANAR, "-q", "--out", out, "--max-boxes", "100", cwd=folder)
    assert result.returncode == 0 and "stopped (box limit)" in result.stderr, result.stderr


def test_resume_without_out_writes_where_the_interrupted_run_was_writing(tmp_path, whole):
    stop(tmp_path, "runs/int2.npz")
    checkpoint = tmp_path / "runs" / "int2.checkpoint.npz"
    _, saved = load(checkpoint)
    assert saved["results_file"] == "int2.npz" and saved["checkpoint_file"] == str(checkpoint.resolve())
    resumed = ivdesign("solve", "planar_3rpr", "--resume", "runs/int2.checkpoint.npz", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "results              runs/int2.npz" in resumed.stdout
    assert not (tmp_path / "results").exists(), "nothing written at the default path"
    assert not checkpoint.exists() and same_paving(tmp_path / "runs" / "int2.npz", whole)
    # the seconds: the solving of every session since the first, then this session's, then this command's
    line = re.search(r"seconds +([\d.]+) solving since the interrupted run began; this resumed run ([\d.]+) "
                     r"solving, ([\d.]+) in all", resumed.stdout)
    assert line, resumed.stdout
    _, meta = load(tmp_path / "runs" / "int2.npz")
    assert float(line[1]) == pytest.approx(meta["seconds"], abs=0.006) and float(line[2]) <= float(line[1])
    assert meta["run_id"] == saved["run_id"]
    # recorded relative to the checkpoint: resumed from another folder, or after moving the folder, the same
    stop(tmp_path, "runs/b.npz")
    inside = ivdesign("solve", "planar_3rpr", "--resume", "b.checkpoint.npz", "-q", cwd=tmp_path / "runs")
    assert inside.returncode == 0 and same_paving(tmp_path / "runs" / "b.npz", whole), inside.stderr
    stop(tmp_path, "runs/c.npz")
    shutil.move(tmp_path / "runs", tmp_path / "moved")
    moved = ivdesign("solve", "planar_3rpr", "--resume", "moved/c.checkpoint.npz", "-q", cwd=tmp_path)
    assert moved.returncode == 0 and same_paving(tmp_path / "moved" / "c.npz", whole), moved.stderr
    assert not (tmp_path / "runs").exists()


def test_resume_with_another_out_writes_there_and_says_so(tmp_path, whole):
    stop(tmp_path, "int.npz")
    before = (tmp_path / "int.npz").read_bytes()
    resumed = ivdesign("solve", "planar_3rpr", "--resume", "int.checkpoint.npz", "--out", "other.npz", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "results              other.npz\n" in resumed.stdout
    assert "(the interrupted run was writing int.npz: left as it was)" in resumed.stdout
    assert (tmp_path / "int.npz").read_bytes() == before and same_paving(tmp_path / "other.npz", whole)
    assert not (tmp_path / "int.checkpoint.npz").exists(), "the resumed checkpoint is its own: replaced, then removed"


def test_resume_stops_at_a_results_file_another_run_wrote_there(tmp_path, whole):
    stop(tmp_path, "int2.npz")
    _, saved = load(tmp_path / "int2.checkpoint.npz")
    shutil.copyfile(whole, tmp_path / "int2.npz")  # another run's results where this one was writing
    files = [tmp_path / "int2.npz", tmp_path / "int2.checkpoint.npz"]
    before = [f.read_bytes() for f in files]
    refused = ivdesign("solve", "planar_3rpr", "--resume", "int2.checkpoint.npz", cwd=tmp_path)
    assert_clean_error(refused, "int2.npz: exists and was not written by the run int2.checkpoint.npz continues (it "
                                "holds the results of planar_3rpr (", "on the check points at epsilon x 4 (complete)); "
                                "give --out NEW for this run's results, or --force to replace it")
    assert refused.stderr.count("\n") == 1 and [f.read_bytes() for f in files] == before
    forced = ivdesign("solve", "planar_3rpr", "--resume", "int2.checkpoint.npz", "-q", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert same_paving(tmp_path / "int2.npz", whole) and load(tmp_path / "int2.npz")[1]["run_id"] == saved["run_id"]


def test_a_checkpoint_of_an_older_version_resumes_to_the_default_path(tmp_path, whole):
    """A checkpoint without a run chain or results path (before this version): --resume writes the default
    path, and a results file already where it would write stops it (whose it is cannot be told)."""
    import numpy as np

    stop(tmp_path, "int.npz")
    checkpoint = tmp_path / "int.checkpoint.npz"
    arrays, meta = load(checkpoint)
    for key in ("run_id", "results_file", "checkpoint_file"):
        del meta[key]
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(checkpoint, **arrays)
    refused = ivdesign("solve", "planar_3rpr", "--resume", "int.checkpoint.npz", "--out", "int.npz", cwd=tmp_path)
    assert_clean_error(refused, "int.npz: exists and holds the results of planar_3rpr (", "(stopped, ",
                       "and int.checkpoint.npz (of an older ivdesign) does not say whether its run wrote it; give "
                       "--out NEW for this run's results, or --force to replace it")
    resumed = ivdesign("solve", "planar_3rpr", "--resume", "int.checkpoint.npz", "-q", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert same_paving(tmp_path / "results" / "planar_3rpr-points-eps4.npz", whole)


def test_an_existing_results_file_stops_solve_before_compiling(tmp_path):
    (tmp_path / "toy.py").write_text(NO_POINTS)
    first = ivdesign("solve", "toy.py", "-q", "--cache-dir", "cache", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    results = tmp_path / "results" / "nopoints-box.npz"
    before = results.read_bytes()
    again = ivdesign("solve", "toy.py", "--cache-dir", "elsewhere", cwd=tmp_path)
    assert_clean_error(again, "results/nopoints-box.npz: exists and holds the results of nopoints (toy.py) on the "
                              "whole workspace box at epsilon x 1 (complete); give --out NEW for this run's results, "
                              "or --force to replace it")
    assert again.stderr.count("\n") == 1 and results.read_bytes() == before
    assert not (tmp_path / "elsewhere").exists(), "refused before compiling"
    (tmp_path / "notes.npz").write_text("a file of the user's")
    assert_clean_error(ivdesign("solve", "toy.py", "--out", "notes.npz", "--cache-dir", "elsewhere", cwd=tmp_path),
                       "notes.npz: exists and is not a file of ivdesign; give --out NEW for this run's results, or "
                       "--force to replace it")
    assert (tmp_path / "notes.npz").read_text() == "a file of the user's" and not (tmp_path / "elsewhere").exists()
    forced = ivdesign("solve", "toy.py", "-q", "--cache-dir", "cache", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert load(results)[1]["run_id"] != json.loads(_meta_text(before))["run_id"], "replaced by the new run"


def _meta_text(npz_bytes: bytes) -> str:
    import io

    import numpy as np

    with np.load(io.BytesIO(npz_bytes), allow_pickle=False) as data:
        return str(data["meta"])


def test_two_files_with_the_same_name_meet_at_the_default_path(tmp_path):
    (tmp_path / "a.py").write_text(NO_POINTS)
    (tmp_path / "b.py").write_text(NO_POINTS.replace("(1, 2)", "(1, 3)"))
    assert ivdesign("solve", "a.py", "-q", cwd=tmp_path).returncode == 0
    refused = ivdesign("solve", "b.py", "-q", cwd=tmp_path)
    assert_clean_error(refused, "results/nopoints-box.npz: exists and holds the results of another architecture file "
                                "with the same name='nopoints' (a.py; this run's is b.py) on the whole workspace box",
                       "--out NEW")
    assert ivdesign("solve", "b.py", "-q", "--out", "b.npz", cwd=tmp_path).returncode == 0


def test_the_checkpoint_of_an_interrupted_run_stops_a_fresh_one(tmp_path, whole):
    stop(tmp_path, "int.npz")
    files = [tmp_path / "int.npz", tmp_path / "int.checkpoint.npz"]
    before = [f.read_bytes() for f in files]
    again = ivdesign(*PLANAR, "-q", "--out", "int.npz", cwd=tmp_path)
    assert_clean_error(again, "int.checkpoint.npz: holds the pending work of an interrupted run of planar_3rpr (",
                       "on the check points at epsilon x 4 (", "% of the allowed box pending); continue it with "
                       "--resume int.checkpoint.npz, or give --force to start again (replacing it)")
    named = ivdesign(*PLANAR, "-q", "--out", "new.npz", "--checkpoint", "int.checkpoint.npz", cwd=tmp_path)
    assert_clean_error(named, "int.checkpoint.npz: holds the pending work of an interrupted run")
    assert [f.read_bytes() for f in files] == before and not (tmp_path / "new.npz").exists()
    forced = ivdesign(*PLANAR, "-q", "--out", "int.npz", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert same_paving(tmp_path / "int.npz", whole) and not (tmp_path / "int.checkpoint.npz").exists()


def test_default_names_carry_the_options_that_change_the_paving():
    from generator.form_option import default_form

    from ivdesign.commands.outputs import default_results_path
    from ivdesign.commands.resume import DEFAULTS

    def name(vpb="simultaneous", **given):
        problem = dict(DEFAULTS, **given)
        problem["form"] = problem["form"] or default_form(problem["poses"])
        return str(default_results_path("w", problem, vpb))

    expected = {
        name(): "results/w-box.npz",
        name(poses="segments"): "results/w-segments.npz",
        name(eps_scale=2.0): "results/w-box-eps2.npz",
        name(eps_scale=0.5, form="natural", contract="none"): "results/w-box-eps0.5-form-natural-contract-none.npz",
        name(poses="segments", form="best+monotone"): "results/w-segments-form-best+monotone.npz",
        name(form="best"): "results/w-box-form-best.npz",  # (on the box the default is best+monotone)
        name(varpi=1 / 16): "results/w-box-varpi0.0625.npz",
        name(contract="outer+inner+gradient"): "results/w-box-contract-outer+inner+gradient.npz",
        name(require="workspace, accuracy@points"): "results/w-box-require-workspace+accuracy@points.npz",
        name("sequential", require="workspace,accuracy"): "results/w-box-require-workspace+accuracy-vpb-sequential.npz",
        name(require="accuracy", accuracy_test="paper"): "results/w-box-require-accuracy-accuracy-paper.npz",
        name(delta_x={"x": 0.5, "phi1": 0.002}): "results/w-box-delta-x-x=0.5+phi1=0.002.npz",
        name(delta_rho=[0.1, 0.2]): "results/w-box-delta-rho-0.1+0.2.npz",
    }
    for got, want in expected.items():
        assert got == want
    assert len(expected) == 13, "every set of options its own file"
    # options at their defaults, written out, change nothing: the same file
    assert name(eps_scale=1, varpi=1 / 8, form="best+monotone", contract="auto+inner+outer", accuracy_test="certified") \
        == "results/w-box.npz"
    assert name(poses="points", varpi=0.25) == "results/w-points.npz"  # (no pose threshold on check points)
    # a refinement: beside the file it refines, with the file's epsilon scale it solves at
    problem = dict(DEFAULTS, eps_scale=0.5, form="natural", contract="none")
    assert str(default_results_path("w", problem, refine=Path("runs/w-box-eps2.npz"), previous={"eps_scale": 2.0})) \
        == "runs/w-box-eps2-refine-eps1-form-natural-contract-none.npz"


def test_runs_with_other_options_write_other_files(tmp_path):
    """The issue's case: epsilon x 1 and x 2 (and another contraction) side by side, none replacing another."""
    (tmp_path / "toy.py").write_text(NO_POINTS)
    for extra in ((), ("--eps-scale", "2"), ("--eps-scale", "2", "--contract", "none")):
        result = ivdesign("solve", "toy.py", *extra, cwd=tmp_path)
        assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert names == ["nopoints-box-eps2-contract-none.npz", "nopoints-box-eps2.npz", "nopoints-box.npz"]
    assert [load(tmp_path / "results" / n)[1]["eps_scale"] for n in names] == [2.0, 2.0, 1.0]


def test_refine_scales_the_previous_runs_epsilon_and_never_writes_over_it(tmp_path):
    assert ivdesign(*PLANAR, "-q", "--out", "p.npz", cwd=tmp_path).returncode == 0
    previous = tmp_path / "p.npz"
    before = sha256(previous)
    refine = ("solve", "planar_3rpr", "--poses", "points", "--refine", "p.npz")
    assert_clean_error(ivdesign(*refine, cwd=tmp_path),
                       "p.npz: --refine needs --eps-scale K below 1, which scales the previous run's epsilon (x 4 of "
                       "the file's): 0.5 halves it")
    for k in ("1", "2"):
        assert_clean_error(ivdesign(*refine, "--eps-scale", k, cwd=tmp_path),
                           f"p.npz: --refine with --eps-scale {k} cannot gain anything: --eps-scale scales the previous "
                           "run's epsilon (it was solved at epsilon x 4 of the file's)", "give --eps-scale K below 1")
    assert_clean_error(ivdesign(*refine, "--eps-scale", "0.5", "--out", "p.npz", cwd=tmp_path),
                       "p.npz: is the file --refine reads (the results of planar_3rpr", "give --out NEW for the refinement")
    done = ivdesign(*refine, "--eps-scale", "0.5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert ("ivdesign solve: planar_3rpr on 4 check points, epsilon x 2 of the file's (refining the neglected boxes of "
            "p.npz: x 0.5 of its epsilon x 4), form best") in done.stdout
    assert "results              p-refine-eps2.npz" in done.stdout
    _, meta = load(tmp_path / "p-refine-eps2.npz")
    assert meta["eps_scale"] == 2.0 and meta["refined_from"]["eps_scale"] == 4.0 and meta["complete"]
    assert sha256(previous) == before
    assert_clean_error(ivdesign(*refine, "--eps-scale", "0.5", cwd=tmp_path),
                       "p-refine-eps2.npz: exists and holds the results of planar_3rpr (")
    helped = " ".join(ivdesign("solve", "--help", cwd=tmp_path).stdout.split())
    assert "K scales the previous run's epsilon, not the file's: 0.5 after a run at epsilon x 2 solves at x 1" in helped


def test_derived_files_record_the_results_hash_and_readers_check_it(tmp_path):
    run = solved_toy(tmp_path)
    results, samples = tmp_path / "r.npz", tmp_path / "r-samples.csv"
    digest = sha256(results)
    assert run("sample", "r.npz", "-q").returncode == 0
    info = first_line_info(samples, "sample")
    assert info["results_sha256"] == digest and info["results_path"] == str(results.resolve())
    # a second sample stops before any work; --force replaces the file
    before = samples.read_bytes()
    assert_clean_error(run("sample", "r.npz", "--how", "random"),
                       "r-samples.csv: exists and holds the ivdesign sample of r.npz; give --force to replace it, or "
                       "--out NEW for the samples")
    assert samples.read_bytes() == before
    assert run("sample", "r.npz", "--how", "random", "-q", "--force").returncode == 0
    assert samples.read_bytes() != before
    # select's table and report's HTML record it too, and are not replaced either
    assert run("select", "r.npz", "--samples", "r-samples.csv").returncode == 0
    table = first_line_info(tmp_path / "r-select.csv", "select")
    assert table["results_sha256"] == digest and table["samples_sha256"] == sha256(samples)
    assert run("report", "r.npz", "--grid", "4").returncode == 0
    page = (tmp_path / "r.html").read_text()
    assert f'<meta name="ivdesign-results" content="r.npz" data-sha256="{digest}">' in page
    assert f"r.npz (sha256 {digest})" in page
    assert_clean_error(run("report", "r.npz", "--grid", "4"),
                       "r.html: exists and holds the ivdesign report of r.npz; give --force to replace it")
    # the results file solved again: the samples no longer come from it as it is
    assert run("solve", "toy.py", "-q", "--out", "r.npz", "--force").returncode == 0
    assert sha256(results) != digest
    refused = run("select", "r.npz", "--samples", "r-samples.csv", "--out", "again.csv")
    assert_clean_error(refused, "r-samples.csv was sampled from r.npz before it changed (its sha256 is not the one "
                                "recorded): sample r.npz again, or give --force to rank these designs anyway")
    assert not (tmp_path / "again.csv").exists()
    forced = run("select", "r.npz", "--samples", "r-samples.csv", "--out", "again.csv", "--force")
    assert forced.returncode == 0 and "warning: r-samples.csv was sampled from r.npz before it changed" in forced.stderr
    # verify needs the designs only: a warning naming both files, and the designs verified
    verified = run("verify", "toy.py", "--designs", "r-samples.csv", "--limit", "2")
    assert verified.returncode == 0 and "certified 2" in verified.stdout, verified.stdout + verified.stderr
    assert verified.stderr == ("ivdesign verify: warning: r-samples.csv was sampled from r.npz, which has changed "
                               "since (its sha256 is not the one r-samples.csv records); verifying its designs as "
                               "they are\n")
    # samples of another results file
    assert run("sample", "r.npz", "-q", "--out", "fresh.csv").returncode == 0
    shutil.copyfile(results, tmp_path / "copy.npz")
    assert run("select", "copy.npz", "--samples", "fresh.csv").returncode == 0, "the same bytes: the same results"
    assert run("solve", "toy.py", "-q", "--out", "other.npz", "--eps-scale", "0.5").returncode == 0
    assert_clean_error(run("select", "other.npz", "--samples", "fresh.csv"),
                       "fresh.csv was sampled from r.npz, not from other.npz (their sha256 differ)")
    results.unlink()
    gone = run("verify", "toy.py", "--designs", "fresh.csv", "--limit", "1")
    assert "warning: fresh.csv was sampled from r.npz, which is no longer there" in gone.stderr
