"""The kernel: certified feasible boxes on cases whose exact feasible set is known by hand, soundness on
the active wrist, volume accounting, resume and refine."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from conftest import REPO
from generator import Architecture, compile_architecture
from kernel.paving import read_npz
from kernel.files import write_results
from kernel.session import Options, solve

a, b, q, x, y, r, th = sp.symbols("a b q x y r theta")


def volumes(outcome) -> dict:
    v = outcome.meta["volumes"]
    assert math.isclose(sum(v.values()), outcome.start_volume, rel_tol=1e-9), "nothing lost"
    return v


@pytest.fixture(scope="module")
def quarter_disc(compile_strict):
    """a^2 + b^2 + q <= 1 for every q in [0, 1/5]: exactly the quarter disc a^2 + b^2 <= 4/5."""
    return compile_strict(Architecture(
        name="quarter_disc", design={a: (0, 1), b: (0, 1)}, epsilon={a: 1, b: 1},
        pose={q: (0, sp.Rational(1, 5))}, constraints={"inside": a**2 + b**2 + q <= 1}))


def test_feasible_volume_converges_to_the_exact_one_from_below(quarter_disc):
    exact = math.pi * 0.8 / 4
    gaps = []
    for k in (3, 4, 5, 6, 7):
        v = volumes(solve(quarter_disc, Options(poses="box", eps_scale=2.0**-k)))
        assert v["feasible"] <= exact
        assert v["feasible"] + v["neglected"] >= exact, "every feasible design is feasible or neglected"
        gaps.append(exact - v["feasible"])
    # measured: 0.058, 0.029, 0.015, 0.0072, 0.0038 (halving with epsilon)
    assert gaps[0] < 0.06 and gaps[-1] < 0.004
    assert all(g2 < 0.6 * g1 for g1, g2 in zip(gaps, gaps[1:]))


def test_workspace_shape_certifies_only_for_poses_inside_it(compile_strict):
    """a (x + y) <= 1 for every (x, y) of the unit disc: a <= 1/sqrt(2). Over the whole square it would
    be a <= 1/2: a feasible length above 1/2 shows the shape is used, below 1/sqrt(2) that its border
    is handled soundly."""
    module = compile_strict(Architecture(
        name="disc_workspace", design={a: (0, 2)}, epsilon={a: 1}, pose={x: (-1, 1), y: (-1, 1)},
        constraints={"reach": a * (x + y) <= 1, "disc": x**2 + y**2 <= 1}))
    v = volumes(solve(module, Options(poses="box", eps_scale=2.0**-9, varpi=1 / 64)))
    assert 0.67 < v["feasible"] <= 1 / math.sqrt(2)   # measured 0.6807
    assert v["infeasible"] <= 2 - 1 / math.sqrt(2)


@pytest.fixture(scope="module")
def arc(compile_strict):
    """r (cos t + sin t) <= 1: at the check points t = 0 and t = pi/2 it reads r <= 1; on the segment
    between them (and on the whole box) r <= 1/sqrt(2)."""
    return compile_strict(Architecture(
        name="arc", design={r: (0, 2)}, epsilon={r: 1}, pose={th: (0, sp.pi / 2)},
        constraints={"reach": r * (sp.cos(th) + sp.sin(th)) <= 1}, checkpoints=[{th: 0}, {th: sp.pi / 2}]))


@pytest.mark.parametrize("poses, exact, reached", [("points", 1.0, 0.999), ("segments", 2**-0.5, 0.68),
                                                   ("box", 2**-0.5, 0.64)])
def test_pose_sets(arc, poses, exact, reached):
    v = volumes(solve(arc, Options(poses=poses, eps_scale=2.0**-10)))
    assert reached < v["feasible"] <= exact   # measured 0.9995, 0.6904, 0.6499
    assert v["infeasible"] <= 2 - exact


def _sample(lo, hi, n, rng):
    pick = rng.integers(0, len(lo), size=n)
    return lo[pick] + rng.uniform(size=(n, lo.shape[1])) * (hi[pick] - lo[pick])


def _segment_poses(module, steps: int) -> np.ndarray:
    pts = np.array([(np.array(c["lo"]) + np.array(c["hi"])) / 2 for c in module.meta["checkpoints"]])
    lam = np.linspace(0, 1, steps)
    return np.array([(1 - t) * pts[i] + t * pts[j] for i in range(len(pts)) for j in range(i + 1, len(pts))
                     for t in lam])


@pytest.fixture(scope="module")
def wrist_segments(wrist):
    return solve(wrist, Options(poses="segments", eps_scale=2.0))


def test_soundness_on_check_segments(wrist, wrist_segments):
    """Designs drawn inside feasible boxes satisfy every constraint at 60 poses of every check segment
    (rigorous point evaluation: never violated; and double-precision values <= 0)."""
    rng = np.random.default_rng(11)
    flo, fhi = wrist_segments.solver.paving.boxes("feasible")
    assert len(flo) > 100
    poses = _segment_poses(wrist, 60)
    for design in _sample(flo, fhi, 40, rng):
        ev = wrist.evaluate(design, design, poses, poses)
        assert not np.any(ev.pair == -1)
        assert np.nanmax(wrist.point(design, poses)) <= 1e-9


@pytest.mark.parametrize("poses", ["box", "segments"])
def test_the_paving_does_not_depend_on_the_batch_size(wrist, poses):
    """Every decision about a design box depends on that box alone, so batches of 512 pairs and of the
    default size give the same paving (a pair's inherited constraints mixed up with another's broke this)."""
    big = solve(wrist, Options(poses=poses, eps_scale=2.0))
    small = solve(wrist, Options(poses=poses, eps_scale=2.0, batch_pairs=512))
    assert small.meta["stats"]["rounds"] > 4 * big.meta["stats"]["rounds"]
    assert small.meta["counts"] == big.meta["counts"]
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(small.solver.paving, c), _rows(big.solver.paving, c))


def test_shared_halves_give_the_paving_of_halves_made_per_pair(wrist):
    """Sibling design boxes cut the same pose pieces: their halves are made once and shared, which must
    change nothing but the work (same paving, row for row; far fewer pieces made)."""
    from kernel.solver import Features

    shared = solve(wrist, Options(poses="box", eps_scale=1.41))
    alone = solve(wrist, Options(poses="box", eps_scale=1.41, features=Features(share_halves=False)))
    assert shared.meta["stats"]["pose_bisections"] == alone.meta["stats"]["pose_bisections"] > 10_000
    assert shared.meta["counts"] == alone.meta["counts"]
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(shared.solver.paving, c), _rows(alone.solver.paving, c))
    assert alone.meta["stats"]["halves_made"] == 2 * alone.meta["stats"]["pose_bisections"]
    assert shared.meta["stats"]["halves_made"] * 100 < alone.meta["stats"]["halves_made"]


def test_soundness_on_the_workspace_box(wrist):
    """Designs drawn inside feasible boxes of the whole-box run satisfy every constraint at random poses
    of the workspace (rigorous point evaluation)."""
    outcome = solve(wrist, Options(poses="box", eps_scale=1.41))
    flo, fhi = outcome.solver.paving.boxes("feasible")
    assert len(flo) > 1000  # measured 12,123
    rng = np.random.default_rng(13)
    q = wrist.meta["pose"]
    qlo, qhi = np.array([p["lo"] for p in q]), np.array([p["hi"] for p in q])
    poses = qlo + rng.uniform(size=(200, len(q))) * (qhi - qlo)
    for design in _sample(flo, fhi, 100, rng):
        assert not np.any(wrist.evaluate(design, design, poses, poses).pair == -1)


def test_soundness_on_check_points(wrist):
    """At the paper's epsilon on the check points: designs inside feasible boxes satisfy every
    constraint at every check point; designs inside infeasible boxes violate one at some check point."""
    outcome = solve(wrist, Options(poses="points"))
    volumes(outcome)
    paving = outcome.solver.paving
    rng = np.random.default_rng(12)
    lo = np.array([c["lo"] for c in wrist.meta["checkpoints"]])
    hi = np.array([c["hi"] for c in wrist.meta["checkpoints"]])
    flo, fhi = paving.boxes("feasible")
    ilo, ihi = paving.boxes("infeasible")
    assert len(flo) > 1000 and len(ilo) > 1000   # measured 32607 and 4693
    for design in _sample(flo, fhi, 200, rng):
        assert np.all(wrist.evaluate(design, design, lo, hi).pair == 1)
    for design in _sample(ilo, ihi, 200, rng):
        g = np.nan_to_num(wrist.point(design, (lo + hi) / 2), nan=np.inf)
        assert g.max() > 0


def test_results_file_loads_with_plain_numpy(wrist_segments, tmp_path):
    path = write_results(wrist_segments, tmp_path / "r.npz")
    with np.load(path, allow_pickle=False) as data:
        names = list(data["design_names"])
        flo, fhi = data["feasible_lo"], data["feasible_hi"]
        meta = __import__("json").loads(str(data["meta"]))
    assert names == ["R", "r", "alpha", "beta", "l", "s"] and flo.shape[1] == 6 and np.all(flo <= fhi)
    assert meta["architecture"] == "active_wrist" and meta["poses"]["kind"] == "segments"
    assert meta["stats"]["boxes_tested"] > 0 and meta["ivdesign"] and len(meta["source_sha256"]) == 64
    v = meta["volumes"]
    assert math.isclose(np.prod(fhi - flo, axis=1).sum(), v["feasible"], rel_tol=1e-12)
    assert math.isclose(sum(v.values()), meta["apb_volume"], rel_tol=1e-9)


def _rows(paving, category):
    lo, hi = paving.boxes(category)
    both = np.hstack([lo, hi])
    return both[np.lexsort(both.T[::-1])]


def test_resume_gives_the_uninterrupted_paving(wrist, tmp_path):
    whole = solve(wrist, Options(poses="segments", eps_scale=2.0))
    ckpt = tmp_path / "c.npz"
    first = solve(wrist, Options(poses="segments", eps_scale=2.0, max_boxes=3000, checkpoint=ckpt))
    assert not first.complete and first.reason == "box limit" and ckpt.exists()
    assert volumes(first)["pending"] > 0
    given = Options(resume=ckpt, checkpoint=ckpt)
    second = solve(wrist, given)
    assert second.complete and not ckpt.exists()
    assert given == Options(resume=ckpt, checkpoint=ckpt), "the caller's options are left as given"
    assert second.meta["poses"]["kind"] == "segments" and second.meta["eps_scale"] == 2.0
    assert second.meta["counts"] == whole.meta["counts"]
    assert second.meta["stats"]["boxes_tested"] == whole.meta["stats"]["boxes_tested"]
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(second.solver.paving, c), _rows(whole.solver.paving, c))
        assert math.isclose(second.meta["volumes"][c], whole.meta["volumes"][c], rel_tol=1e-12)


def test_refine_reprocesses_only_the_neglected_boxes(quarter_disc, tmp_path):
    coarse = solve(quarter_disc, Options(poses="box", eps_scale=2.0**-4))
    path = write_results(coarse, tmp_path / "coarse.npz")
    fine = solve(quarter_disc, Options(poses="box", eps_scale=0.25, refine=path))
    direct = solve(quarter_disc, Options(poses="box", eps_scale=2.0**-6))
    vc, vf, vd = volumes(coarse), volumes(fine), volumes(direct)
    assert vf["feasible"] > vc["feasible"] and vf["neglected"] < vc["neglected"]
    assert math.isclose(vf["feasible"], vd["feasible"], rel_tol=1e-12)   # same boxes, fewer tests
    assert fine.meta["stats"]["boxes_tested"] < direct.meta["stats"]["boxes_tested"]
    assert fine.meta["epsilon"] == pytest.approx([2.0**-6, 2.0**-6])
    _, meta = read_npz(path, "results")
    assert meta["volumes"]["neglected"] == fine.meta["refined_from"]["neglected_volume"]


def test_kernel_and_cached_solve_never_import_sympy(tmp_path, wrist):
    """The kernel sees compiled modules and numpy arrays only; `ivdesign solve` on a cached module
    starts without paying for sympy."""
    import subprocess
    import sys

    script = ("import sys; from ivdesign.cli import main; "
              "code = main(['solve', 'active_wrist', '--poses', 'points', '--eps-scale', '4', '-q', "
              "'--out', 'r.npz']); print(code, 'sympy' in sys.modules)")
    subprocess.run([sys.executable, "-m", "ivdesign", "gen", "active_wrist", "-q"], cwd=tmp_path, check=True)
    out = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["0", "False"]
    bare = subprocess.run([sys.executable, "-c", "import sys, kernel.session, kernel.solver, kernel.poses; "
                           "print('sympy' in sys.modules)"], capture_output=True, text=True, check=True)
    assert bare.stdout.strip() == "False"


def test_results_are_written_atomically(tmp_path, monkeypatch):
    """A write that fails half-way leaves the previous file as it was and no temporary file behind."""
    from kernel import paving

    path = tmp_path / "r.npz"
    paving.write_npz(path, {"x": np.arange(3)}, {"n": 1})
    before = path.read_bytes()

    def broken(handle, arrays, level):
        handle.write(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr(paving, "_savez", broken)
    with pytest.raises(OSError):
        paving.write_npz(path, {"x": np.arange(5)}, {"n": 2})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]


def test_two_processes_give_the_serial_paving(wrist):
    serial = solve(wrist, Options(poses="segments", eps_scale=2.0))
    both = solve(wrist, Options(poses="segments", eps_scale=2.0, jobs=2))
    assert both.meta["counts"] == serial.meta["counts"]
    assert both.meta["stats"]["boxes_tested"] == serial.meta["stats"]["boxes_tested"]
    for c in ("feasible", "neglected", "infeasible"):
        assert math.isclose(both.meta["volumes"][c], serial.meta["volumes"][c], rel_tol=1e-9)
        assert np.array_equal(_rows(both.solver.paving, c), _rows(serial.solver.paving, c))


def _dying_slice(setup, task, seconds):
    """The first slice of a run kills its worker process (module level: tasks are pickled by name)."""
    import os

    from kernel.parallel import _real_solve_slice

    flag = os.path.join(os.environ["IVDESIGN_CACHE_DIR"], "kill-once")
    if not os.path.exists(flag):
        open(flag, "w").close()
        os._exit(1)
    return _real_solve_slice(setup, task, seconds)


def test_a_worker_that_dies_loses_no_box(wrist, monkeypatch):
    """The first slice kills its worker process: its task goes back to the queue and a new pool takes
    over; the paving is the serial one."""
    import os

    from kernel import parallel

    serial = solve(wrist, Options(poses="points", eps_scale=2.0))
    flag = os.path.join(os.environ["IVDESIGN_CACHE_DIR"], "kill-once")
    if os.path.exists(flag):
        os.remove(flag)
    monkeypatch.setattr(parallel, "_real_solve_slice", parallel._solve_slice, raising=False)
    monkeypatch.setattr(parallel, "_solve_slice", _dying_slice)
    both = solve(wrist, Options(poses="points", eps_scale=2.0, jobs=2))
    assert os.path.exists(flag)
    assert both.meta["counts"] == serial.meta["counts"]
    assert math.isclose(both.meta["volumes"]["feasible"], serial.meta["volumes"]["feasible"], rel_tol=1e-9)


def test_a_pool_found_broken_when_submitting_loses_no_box(wrist, monkeypatch):
    """A worker may die between two waits: the pool is then found broken when the next task is submitted
    (the race of the test above, made certain here). That task and every one in flight go back to the
    queue, a new pool takes over, and the paving is the serial one, box for box."""
    from concurrent.futures.process import BrokenProcessPool

    from kernel import parallel

    serial = solve(wrist, Options(poses="points", eps_scale=2.0))
    calls = {"n": 0}
    submit = parallel.Processes.submit

    def breaks_once(self, task, seconds):
        calls["n"] += 1
        if calls["n"] == 3:  # (two tasks in flight, whose results are never taken)
            raise BrokenProcessPool("a child process terminated abruptly")
        return submit(self, task, seconds)

    monkeypatch.setattr(parallel.Processes, "submit", breaks_once)
    both = solve(wrist, Options(poses="points", eps_scale=2.0, jobs=2))
    assert calls["n"] > 3
    assert both.meta["counts"] == serial.meta["counts"]
    for c in ("feasible", "neglected", "infeasible"):
        assert np.array_equal(_rows(both.solver.paving, c), _rows(serial.solver.paving, c))
    assert math.isclose(sum(both.meta["volumes"].values()), both.start_volume, rel_tol=1e-9)


def _init_fails(setup):
    """A worker initializer that always fails (the module cannot be loaded there, say)."""
    raise RuntimeError("cannot load the module here")


def test_workers_that_cannot_start_end_the_run_with_a_clear_error(monkeypatch, tmp_path):
    """Every pool breaks at once (each worker's initializer fails): after MAX_BROKEN pools lost in a row,
    a SolveError says so, instead of starting pools for ever; the work left is the solver's stack."""
    from generator import load_architecture
    from kernel import parallel
    from kernel.errors import SolveError

    arch = load_architecture(str(REPO / "examples" / "planar_2r.py"))
    module = compile_architecture(arch, form="best")
    recovered = {"n": 0}
    recover = parallel.Processes.recover

    def counted(self):
        recovered["n"] += 1
        recover(self)

    monkeypatch.setattr(parallel, "_init_process", _init_fails)
    monkeypatch.setattr(parallel.Processes, "recover", counted)
    with pytest.raises(SolveError, match="pools of worker processes were lost in a row"):
        solve(module, Options(poses="box", eps_scale=0.25, jobs=2, time_limit=60))
    assert recovered["n"] == parallel.MAX_BROKEN - 1


def test_a_checkpoint_in_the_first_parallel_round_accounts_for_every_box(tmp_path):
    """A checkpoint due at once (--checkpoint-every tiny) is written in the first round of a parallel run,
    when the frontier has just been handed out as tasks: it accounts for them (it used to fail its volume
    check and end the run)."""
    from generator import load_architecture

    arch = load_architecture(str(REPO / "examples" / "planar_2r.py"))
    module = compile_architecture(arch, form="best")
    ckpt = tmp_path / "c.npz"
    whole = solve(module, Options(poses="box", eps_scale=0.25))
    both = solve(module, Options(poses="box", eps_scale=0.25, jobs=2, checkpoint=ckpt, checkpoint_every=1e-9))
    assert both.complete and both.meta["counts"] == whole.meta["counts"]
    assert math.isclose(sum(both.meta["volumes"].values()), both.start_volume, rel_tol=1e-9)


def test_parallel_run_stops_and_resumes_to_the_same_paving(wrist, tmp_path):
    whole = solve(wrist, Options(poses="segments", eps_scale=2.0))
    ckpt = tmp_path / "c.npz"
    first = solve(wrist, Options(poses="segments", eps_scale=2.0, jobs=2, max_boxes=2000, checkpoint=ckpt))
    assert not first.complete and ckpt.exists()
    assert math.isclose(sum(first.meta["volumes"].values()), first.start_volume, rel_tol=1e-9)
    second = solve(wrist, Options(resume=ckpt, checkpoint=ckpt, jobs=2))
    assert second.complete and second.meta["counts"] == whole.meta["counts"]
