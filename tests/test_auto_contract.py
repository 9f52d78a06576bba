"""`--contract ...+auto` (the default, issue 26 section 1): the witness kinds chosen by what they prove on the
run at hand (kernel/solver.py Adaptive). On the planar 2R arm (whole workspace box, no check points) the
default neglects no more than the best fixed combination of today's contractors (within the issue's 1.25x or
1 point); on check points (3-RPR) it changes nothing; the choice and the paving are the same on a rerun,
with --jobs 2 and after --resume (stopped during the learning and after it)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import ivdesign
from test_cli import ivdesign as run
from test_solve_cli import same_paving

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "planar_2r.py"
FIXED = ("outer+inner", "outer+inner+witness", "outer+inner+counterexample", "outer+inner+witness+vertex")


def _neglected(res) -> float:
    return res.shares["neglected"]


def test_auto_neglects_no_more_than_the_best_fixed_combination_on_the_2r_arm():
    default = ivdesign.solve(EXAMPLE)
    fixed = {c: _neglected(ivdesign.solve(EXAMPLE, contract=c)) for c in FIXED}
    best = min(fixed.values())
    got = _neglected(default)
    assert default.meta["contract"] == "outer+inner+auto" and default.meta["contract_auto"] is not None
    assert got <= max(1.25 * best, best + 0.01), (got, fixed)
    assert got < fixed["outer+inner"] / 2, "auto proves more infeasible than the old default"
    # (the arm is small: its solve may end while auto learns, with every candidate)
    assert "chose " in default.meta["contract_chosen"] or "used every candidate" in default.meta["contract_chosen"]


def test_auto_changes_nothing_without_wide_pieces():
    a = ivdesign.solve("planar_3rpr", poses="points")
    b = ivdesign.solve("planar_3rpr", poses="points", contract="outer+inner")
    assert "contract_auto" not in a.meta
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(np.sort(a.arrays[f"{c}_lo"], axis=0), np.sort(b.arrays[f"{c}_lo"], axis=0))


def test_auto_gives_the_same_paving_with_jobs_and_after_resume(tmp_path):
    base = ("solve", str(EXAMPLE), "-q", "--eps-scale", "0.5")
    assert run(*base, "--out", "a.npz", cwd=tmp_path).returncode == 0
    assert run(*base, "--out", "b.npz", cwd=tmp_path).returncode == 0
    assert same_paving(tmp_path / "a.npz", tmp_path / "b.npz"), "a rerun"
    jobs = run(*base, "--jobs", "2", "--out", "j.npz", cwd=tmp_path)
    assert jobs.returncode == 0, jobs.stderr
    assert same_paving(tmp_path / "a.npz", tmp_path / "j.npz"), "--jobs 2"
    for limit in ("60", "1000"):  # stopped while auto learns (its first 512 boxes contracted), and after
        cut = run(*base, "--max-boxes", limit, "--out", f"c{limit}.npz", cwd=tmp_path)
        assert cut.returncode == 0 and (tmp_path / f"c{limit}.checkpoint.npz").is_file(), cut.stderr
        done = run("solve", str(EXAMPLE), "-q", "--resume", f"c{limit}.checkpoint.npz", "--out", f"c{limit}.npz",
                   cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert same_paving(tmp_path / "a.npz", tmp_path / f"c{limit}.npz"), f"resumed after {limit} boxes"
    a = ivdesign.open_results(tmp_path / "a.npz")
    assert a.meta["contract_auto"] == ivdesign.open_results(tmp_path / "c60.npz").meta["contract_auto"]


FIVEBAR = Path(__file__).resolve().parent.parent / "benchmarks" / "mechanisms" / "fivebar.py"


def test_auto_takes_the_gradient_step_where_it_pays(tmp_path):
    """On the five-bar's whole box (a derivative form, best+monotone, is the default there) auto also tries
    the gradient step on its learning boxes and keeps it: it neglects less than the same witness kinds
    without it, and the paving is the same with --jobs 2 and after a resume stopped while auto learns."""
    base = ("solve", str(FIVEBAR), "-q", "--eps-scale", "2")
    assert run(*base, "--out", "a.npz", cwd=tmp_path).returncode == 0
    a = ivdesign.open_results(tmp_path / "a.npz")
    chosen = a.meta["contract_auto"]["chosen"]
    assert "gradient" in a.meta["contract_auto"]["candidates"] and "gradient" in chosen, a.meta["contract_chosen"]
    assert "gradient decided" in a.meta["contract_chosen"]
    without = ivdesign.solve(FIVEBAR, eps_scale=2, contract="outer+inner+" + "+".join(k for k in chosen if k != "gradient"))
    assert _neglected(a) < _neglected(without), (_neglected(a), _neglected(without))
    jobs = run(*base, "--jobs", "2", "--out", "j.npz", cwd=tmp_path)
    assert jobs.returncode == 0, jobs.stderr
    assert same_paving(tmp_path / "a.npz", tmp_path / "j.npz"), "--jobs 2"
    cut = run(*base, "--max-boxes", "60", "--out", "c.npz", cwd=tmp_path)
    assert cut.returncode == 0 and (tmp_path / "c.checkpoint.npz").is_file(), cut.stderr
    done = run("solve", str(FIVEBAR), "-q", "--resume", "c.checkpoint.npz", "--out", "c.npz", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert same_paving(tmp_path / "a.npz", tmp_path / "c.npz"), "resumed while auto learns"
