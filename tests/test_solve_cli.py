"""`ivdesign solve` as a user runs it: summary, results file, bad options, interrupts and resume."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from test_cli import assert_clean_error, ivdesign
from conftest import REPO

NO_POINTS = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, q = sp.symbols("a q")
    architecture = Architecture(name="nopoints", design={a: (1, 2)}, epsilon={a: 0.1}, pose={q: (-1, 1)},
                                constraints={"c": a * q <= 1})
    """)


def load(path: Path):
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}, json.loads(str(data["meta"]))


def test_solve_prints_the_summary_and_writes_results(tmp_path):
    result = ivdesign("solve", "active_wrist", "--poses", "points", "--eps-scale", "2", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    for words in ("design boxes tested", "feasible", "neglected", "infeasible", "seconds",
                  "results/active_wrist-points-eps2.npz"):  # (the default name carries --eps-scale)
        assert words in out
    arrays, meta = load(tmp_path / "results" / "active_wrist-points-eps2.npz")
    assert meta["complete"] and meta["eps_scale"] == 2.0
    assert arrays["feasible_lo"].shape[1] == 6 and len(arrays["pending_lo"]) == 0
    assert result.stderr == "", "no progress bar when stderr is not a terminal"
    # contraction by default: it decides more of the allowed box than bisection alone (--contract none)
    assert meta["contract"] == "outer+inner+auto" and "form best, contract outer+inner+auto" in out
    again = ivdesign("solve", "active_wrist", "--poses", "points", "--eps-scale", "2", "-q", "--contract", "none",
                     "--out", "x.npz", cwd=tmp_path)
    assert again.returncode == 0 and again.stdout == "" and (tmp_path / "x.npz").is_file()
    plain, plain_meta = load(tmp_path / "x.npz")
    assert plain_meta["contract"] == "none" and "feasible_node" not in plain
    assert meta["volumes"]["neglected"] < 0.8 * plain_meta["volumes"]["neglected"]
    assert meta["volumes"]["feasible"] > plain_meta["volumes"]["feasible"]
    # the results say how the module was compiled: a run with --cflags is told apart
    assert meta["compiler"]["cc"] and "-O2" in meta["compiler"]["cflags"]
    flagged = ivdesign("solve", "planar_3rpr", "--poses", "points", "-q", "--cflags=-DCG_MONO_ROUNDS=0",
                       "--out", "f.npz", cwd=tmp_path)
    assert flagged.returncode == 0, flagged.stderr
    assert "-DCG_MONO_ROUNDS=0" in load(tmp_path / "f.npz")[1]["compiler"]["cflags"]
    assert "-DCG_MONO_ROUNDS=0" not in meta["compiler"]["cflags"]


def test_bad_solve_options(tmp_path):
    (tmp_path / "nopoints.py").write_text(NO_POINTS)
    assert_clean_error(ivdesign("solve", "nopoints.py", "--poses", "segments", cwd=tmp_path),
                       "declares 0 check point", "--poses box")
    assert_clean_error(ivdesign("solve", "nopoints.py", "--poses", "points", cwd=tmp_path), "no check points")
    assert_clean_error(ivdesign("solve", "nopoints.py", "--eps-scale", "-1", cwd=tmp_path), "--eps-scale")
    assert_clean_error(ivdesign("solve", "nopoints.py", "--varpi", "0", cwd=tmp_path), "--varpi")
    assert_clean_error(ivdesign("solve", "nopoints.py", "--resume", "nothere.npz", cwd=tmp_path),
                       "nothere.npz", "not found")
    assert_clean_error(ivdesign("solve", "planar_3rpr", "--poses", "segments", "--contract", "outer+shave",
                                cwd=tmp_path), "--contract", "add inner")
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").iterdir())
    unknown = ivdesign("solve", "nopoints.py", "--poses", "cube", cwd=tmp_path)
    assert unknown.returncode == 2 and "invalid choice: 'cube'" in unknown.stderr


def test_stop_then_resume_from_the_command_line(tmp_path):
    args = ("solve", "active_wrist", "--poses", "segments", "--eps-scale", "2", "-q")
    whole = ivdesign(*args, "--out", "whole.npz", cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    stopped = ivdesign(*args, "--out", "part.npz", "--max-boxes", "2000", cwd=tmp_path)
    assert stopped.returncode == 0 and "--resume part.checkpoint.npz" in stopped.stderr
    _, partial = load(tmp_path / "part.npz")
    assert not partial["complete"] and partial["volumes"]["pending"] > 0
    resumed = ivdesign("solve", "active_wrist", "-q", "--out", "part.npz", "--resume", "part.checkpoint.npz",
                       cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    _, a = load(tmp_path / "whole.npz")
    _, b = load(tmp_path / "part.npz")
    assert a["counts"] == b["counts"] and same_paving(tmp_path / "whole.npz", tmp_path / "part.npz")
    # (the volumes are sums taken in another order: equal to the last bits)
    assert all(b["volumes"][c] == pytest.approx(v, rel=1e-12, abs=1e-9) for c, v in a["volumes"].items())
    assert a["stats"]["boxes_tested"] == b["stats"]["boxes_tested"]
    assert not (tmp_path / "part.checkpoint.npz").exists()


def test_sigterm_writes_a_checkpoint_and_exits_cleanly(tmp_path):
    """The run is signalled once its first periodic checkpoint exists (after 1 s of a run of several)."""
    cmd = [sys.executable, "-m", "ivdesign", "solve", "active_wrist", "--poses", "segments", "-q",
           "--out", "run.npz", "--checkpoint-every", "1"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    checkpoint = tmp_path / "run.checkpoint.npz"
    deadline = time.time() + 120
    while not checkpoint.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert "Traceback" not in err
    assert proc.returncode == 130 and "stopped (interrupted)" in err
    assert (tmp_path / "run.checkpoint.npz").is_file()
    resumed = ivdesign("solve", "active_wrist", "-q", "--out", "run.npz", "--resume", "run.checkpoint.npz",
                       cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    _, meta = load(tmp_path / "run.npz")
    assert meta["complete"]
    assert abs(sum(meta["volumes"].values()) - meta["apb_volume"]) <= 1e-9 * meta["apb_volume"]


def same_paving(a: Path, b: Path) -> bool:
    """The same boxes in every category (the order of the rows may differ), each with the same cell of
    the bisection tree and, if infeasible, the same witness pose box, where the files record them."""
    x, _ = load(a)
    y, _ = load(b)
    for c in ("feasible", "neglected", "infeasible", "pending"):
        extra = [f"{c}_node"] + (["infeasible_witness_lo", "infeasible_witness_hi"] if c == "infeasible" else [])
        if any((k in x) != (k in y) for k in extra):
            return False
        (p, p_extra), (q, q_extra) = (_sorted_rows(d, c, extra) for d in (x, y))
        if p.shape != q.shape or not np.array_equal(p, q):
            return False
        if not all(np.array_equal(u, v, equal_nan=u.dtype.kind == "f") for u, v in zip(p_extra, q_extra)):
            return False
    return True


def _sorted_rows(d: dict, c: str, extra: list[str]) -> tuple[np.ndarray, list[np.ndarray]]:
    """A category's boxes as [lo, hi] rows sorted by their bounds, and its per-box arrays in that order."""
    bounds = np.hstack([d[f"{c}_lo"], d[f"{c}_hi"]])
    order = np.lexsort(bounds.T)
    return bounds[order], [d[k][order] for k in extra if k in d]


def test_repeating_an_interrupted_command_with_resume_added(tmp_path):
    """The README's way: the same command again, with --resume FILE added, until it completes; options
    repeated as they were (--eps-scale 1.0 for 1) are accepted; the paving is an uninterrupted run's."""
    whole = ivdesign("solve", "active_wrist", "--poses", "points", "-q", "--out", "whole.npz", cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    command = ("solve", "active_wrist", "--poses", "points", "--time-limit", "0.3", "-q")
    checkpoint = tmp_path / "results" / "active_wrist-points.checkpoint.npz"
    first = ivdesign(*command, "--eps-scale", "1", cwd=tmp_path)
    assert first.returncode == 0 and "stopped (time limit)" in first.stderr, first.stderr
    assert "--resume results/active_wrist-points.checkpoint.npz" in first.stderr and checkpoint.is_file()
    for _ in range(40):
        again = ivdesign(*command, "--eps-scale", "1.0", "--form", "best", "--accuracy-test", "certified",
                         "--resume", "results/active_wrist-points.checkpoint.npz", cwd=tmp_path)
        assert again.returncode == 0, again.stderr
        if not checkpoint.exists():
            break
        assert "stopped (time limit)" in again.stderr
    assert again.stderr == "" and not checkpoint.exists()
    _, meta = load(tmp_path / "results" / "active_wrist-points.npz")
    assert meta["complete"] and meta["poses"]["kind"] == "points" and meta["eps_scale"] == 1.0
    assert same_paving(tmp_path / "results" / "active_wrist-points.npz", tmp_path / "whole.npz")


@pytest.mark.parametrize("changed, words", [
    (("--poses", "segments"), "--poses segments differs from the checkpoint's --poses points"),
    (("--eps-scale", "3"), "--eps-scale 3 differs from the checkpoint's --eps-scale 2"),
    (("--form", "natural"), "--form natural differs from the checkpoint's --form best"),
    (("--require", "strokes"), "--require strokes differs from the checkpoint's --require (not given: every constraint)"),
    (("--delta-x", "x=0.5"), "--delta-x x=0.5 differs from the checkpoint's --delta-x (not given: the file's bounds)"),
    (("--delta-rho", "0.2"), "--delta-rho 0.2 differs from the checkpoint's --delta-rho (not given"),
    (("--refine", "whole.npz"), "--refine whole.npz: the checkpoint was not made by a --refine run"),
])
def test_resume_refuses_a_changed_option_naming_both_values(stopped_run, changed, words):
    folder, checkpoint = stopped_run
    before = (checkpoint.read_bytes(), (folder / "part.npz").read_bytes())
    result = ivdesign("solve", "active_wrist", "--poses", "points", *changed, "-q", "--out", "part.npz",
                      "--resume", checkpoint.name, cwd=folder)
    assert_clean_error(result, words)
    assert (checkpoint.read_bytes(), (folder / "part.npz").read_bytes()) == before, "nothing overwritten"


@pytest.fixture(scope="module")
def stopped_run(tmp_path_factory):
    """A run on the check points at epsilon x 2 stopped after 500 boxes: part.npz and its checkpoint."""
    folder = tmp_path_factory.mktemp("stopped")
    result = ivdesign("solve", "active_wrist", "--poses", "points", "--eps-scale", "2", "-q", "--out", "part.npz",
                      "--max-boxes", "500", cwd=folder)
    assert result.returncode == 0 and "stopped (box limit)" in result.stderr, result.stderr
    return folder, folder / "part.checkpoint.npz"


def test_resuming_a_refinement_with_its_command_repeated(tmp_path):
    """`--refine PREVIOUS --eps-scale K` interrupted, then repeated with --resume: the refinement's paving."""
    coarse = ("solve", "planar_3rpr", "--poses", "points", "-q")
    assert ivdesign(*coarse, "--eps-scale", "4", "--out", "p.npz", cwd=tmp_path).returncode == 0
    refine = (*coarse, "--refine", "p.npz", "--eps-scale", "0.3")
    assert ivdesign(*refine, "--out", "whole.npz", cwd=tmp_path).returncode == 0
    stopped = ivdesign(*refine, "--out", "q.npz", "--max-boxes", "300", cwd=tmp_path)
    assert "stopped (box limit)" in stopped.stderr, stopped.stderr
    assert_clean_error(ivdesign(*refine[:-1], "0.25", "--out", "q.npz", "--resume", "q.checkpoint.npz", cwd=tmp_path),
                       "--eps-scale 0.25 differs from the checkpoint's --eps-scale 0.3")
    resumed = ivdesign(*refine, "--out", "q.npz", "--resume", "q.checkpoint.npz", cwd=tmp_path)
    assert resumed.returncode == 0 and resumed.stderr == "", resumed.stderr
    _, meta = load(tmp_path / "q.npz")
    assert meta["complete"] and meta["eps_scale"] == 4 * 0.3 and meta["refined_from"]["file"] == "p.npz"
    assert same_paving(tmp_path / "q.npz", tmp_path / "whole.npz")


def test_solve_contract_writes_cells_and_witnesses_and_checks_its_value(tmp_path):
    bad = ivdesign("solve", "planar_3rpr", "--poses", "points", "--contract", "hc4", cwd=tmp_path)
    assert_clean_error(bad, "--contract", "hc4")
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").iterdir())
    ok = ivdesign("solve", "planar_3rpr", "--poses", "points", "--contract", "outer+inner", "-q", "--out", "c.npz",
                  cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    arrays, meta = load(tmp_path / "c.npz")
    assert meta["contract"] == "outer+inner"
    for c in ("feasible", "neglected", "infeasible"):
        assert arrays[f"{c}_node"].shape == (len(arrays[f"{c}_lo"]),) and arrays[f"{c}_node"].min() >= 1
    assert arrays["infeasible_witness_lo"].shape == (len(arrays["infeasible_lo"]), 3)
    cut = ivdesign("solve", "planar_3rpr", "--poses", "points", "--contract", "outer+inner", "-q", "--out", "d.npz",
                   "--max-boxes", "300", cwd=tmp_path)
    assert cut.returncode == 0 and (tmp_path / "d.checkpoint.npz").is_file(), cut.stderr
    other = ivdesign("solve", "planar_3rpr", "--contract", "none", "--resume", "d.checkpoint.npz", cwd=tmp_path)
    assert_clean_error(other, "--contract none differs from the checkpoint's --contract outer+inner")
    same = ivdesign("solve", "planar_3rpr", "--resume", "d.checkpoint.npz", "-q", "--out", "d.npz", cwd=tmp_path)
    assert same.returncode == 0, same.stderr
    # the resumed contracted run is the uninterrupted one, box for box (its cells and witnesses too)
    assert same_paving(tmp_path / "c.npz", tmp_path / "d.npz")
    grad = ivdesign("solve", "planar_3rpr", "--poses", "points", "--contract", "outer+inner+gradient", "-q", "--out",
                    "g.npz", cwd=tmp_path)
    assert grad.returncode == 0, grad.stderr
    garrays, gmeta = load(tmp_path / "g.npz")
    # the default form (best) with the gradient step's derivative programs (the evaluation not refined)
    assert gmeta["contract"] == "outer+inner+gradient" and gmeta["form"] == "best+gradient"
    assert gmeta["forms"] == {c: "natural" for c in gmeta["constraints"]}  # (no rewrite is tighter here)
    volume = (lambda a, c: float(np.prod(a[f"{c}_hi"] - a[f"{c}_lo"], axis=1).sum()))
    whole = float(np.prod(np.array(gmeta["apb_hi"]) - gmeta["apb_lo"]))
    assert abs(sum(volume(garrays, c) for c in ("feasible", "neglected", "infeasible")) - whole) <= 1e-9 * whole


def test_an_architecture_without_pose_parameters_solves(tmp_path):
    """Design-only requirements (no pose parameter, pose={}): the quarter disc a^2 + b^2 <= 1 of the unit
    square, its area pi / 4 between the feasible volume and the feasible plus neglected one."""
    (tmp_path / "nopose.py").write_text(textwrap.dedent("""\
        import sympy as sp
        from generator import Architecture
        a, b = sp.symbols("a b")
        architecture = Architecture(name="nopose", design={a: (0, 1), b: (0, 1)}, epsilon={a: 0.05, b: 0.05},
                                    pose={}, constraints={"disc": a**2 + b**2 <= 1})
        """))
    for contract in ("outer+inner", "none"):
        result = ivdesign("solve", "nopose.py", "--contract", contract, "--out", f"r-{contract}.npz", "-q", cwd=tmp_path)
        assert result.returncode == 0, result.stderr
        _, meta = load(tmp_path / f"r-{contract}.npz")
        v = meta["volumes"]
        assert v["feasible"] <= np.pi / 4 <= v["feasible"] + v["neglected"], (contract, v)


ROUGH = textwrap.dedent('''
    """A 2R arm whose elbow must clear a wall: |y| in one constraint (its derivative cannot be enclosed)."""
    import sympy as sp
    from generator import Architecture

    l1, l2 = sp.symbols("l1 l2", positive=True)
    x, y = sp.symbols("x y", real=True)
    architecture = Architecture(
        name="rough_arm",
        design={l1: (0.1, 0.8), l2: (0.1, 0.8)},
        epsilon={l1: 0.02, l2: 0.02},
        pose={x: (0.3, 0.6), y: (-0.2, 0.2)},
        constraints={"reach": x**2 + y**2 <= (l1 + l2)**2,
                     "wall": sp.Abs(y) * l2 <= 0.12},
    )
''')


def test_solve_names_the_constraints_the_gradient_step_cannot_take(tmp_path):
    """--contract ...+gradient on a module where a constraint has no enclosed derivative (|y|): the summary
    says which, and that HC4 alone contracts them; without the gradient step, or without such a
    constraint, nothing is said."""
    (tmp_path / "arm.py").write_text(ROUGH)
    line = ("  gradient step        not on wall: their derivatives cannot be enclosed (|x|, min, max, or atan2 "
            "across its cut), HC4 alone contracts them")
    with_step = ivdesign("solve", "arm.py", "--poses", "box", "--form", "natural+centered",
                         "--contract", "outer+inner+gradient", "--out", "a.npz", cwd=tmp_path)
    assert with_step.returncode == 0, with_step.stderr
    assert line in with_step.stdout.splitlines(), with_step.stdout
    without = ivdesign("solve", "arm.py", "--poses", "box", "--form", "natural+centered",
                       "--contract", "outer+inner", "--out", "b.npz", cwd=tmp_path)
    assert without.returncode == 0 and "gradient step" not in without.stdout, without.stdout + without.stderr
    smooth = ivdesign("solve", "examples/planar_2r.py", "--poses", "box", "--form", "natural+centered",
                      "--contract", "outer+inner+gradient", "--out", str(tmp_path / "c.npz"), cwd=REPO)
    assert smooth.returncode == 0 and "gradient step" not in smooth.stdout, smooth.stdout + smooth.stderr
