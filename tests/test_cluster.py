"""Beyond one process: a Dask cluster of two local workers on loopback gives the serial paving, a worker
killed in the middle of a run loses no box, and a worker that cannot see the cache builds the module
from the sources its task carries."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kernel import session
from kernel.errors import SolveError
from kernel.session import Options, solve

import distributed  # noqa: E402,F401  (the dask extra is part of the test dependencies: never skipped)

ROOT = Path(__file__).resolve().parents[1]


def _rows(outcome, category):
    """A category's boxes as sorted rows: bounds, then the cell (contracted runs) and the witness pose box
    (infeasible boxes, NaN where none) when the paving has them."""
    p = outcome.solver.paving
    lo, hi = p.boxes(category)
    parts = [lo, hi]
    if category == "infeasible" and p.witnesses() is not None:
        parts.extend(p.witnesses())
    r = np.hstack(parts)
    node = p.nodes(category)
    node = np.zeros(len(r), np.uint64) if node is None else node
    order = np.lexsort(list(r.T[::-1]) + [node])  # (by cell, then by bounds)
    return r[order], node[order]


def _same_paving(a, b):
    """The same boxes, box for box (with their cells and witnesses), and volumes that add up."""
    assert a.meta["counts"] == b.meta["counts"]
    for c in ("feasible", "neglected", "infeasible"):
        assert math.isclose(a.meta["volumes"][c], b.meta["volumes"][c], rel_tol=1e-9)
        (ra, na), (rb, nb) = _rows(a, c), _rows(b, c)
        assert np.array_equal(ra, rb, equal_nan=True) and np.array_equal(na, nb), c
    assert math.isclose(sum(a.meta["volumes"].values()), a.start_volume, rel_tol=1e-9)


@pytest.fixture(scope="module")
def serial(wrist):
    return solve(wrist, Options(poses="segments", eps_scale=2.0))


def test_a_local_dask_cluster_gives_the_serial_paving(wrist, serial):
    both = solve(wrist, Options(poses="segments", eps_scale=2.0, scheduler="local", jobs=2))
    assert both.complete and both.meta["engine"] == "dask local cluster, 2 workers"
    _same_paving(both, serial)


def test_a_contracted_dask_run_gives_the_serial_boxes(planar_module):
    """With --contract, a local Dask cluster gives the serial run's boxes, box for box (sorted rows), with
    their cells and witnesses."""
    from kernel.solver import Features

    f = Features(contract=("outer", "inner", "witness"))
    serial = solve(planar_module, Options(poses="points", features=f))
    both = solve(planar_module, Options(poses="points", features=f, scheduler="local", jobs=2))
    assert both.complete
    assert serial.solver.paving.witnesses() is not None and serial.solver.paving.nodes("feasible") is not None
    _same_paving(both, serial)


@pytest.fixture(scope="module")
def planar_module():
    from generator.pipeline import obtain_module

    return obtain_module("planar_3rpr").module


def test_a_dask_worker_killed_mid_run_loses_no_box(wrist, serial, monkeypatch):
    from kernel.cluster import Dask

    engine = Dask(None, 2)
    killed = []

    def kill_one_worker(solver):
        if not killed and solver.outside:  # tasks are in flight on both workers
            pids = engine.client.run(os.getpid)
            pid = sorted(pids.values())[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    monkeypatch.setattr(session, "make_engine", lambda options: engine)
    both = solve(wrist, Options(poses="segments", eps_scale=2.0, scheduler="local", jobs=2),
                 progress=kill_one_worker)
    assert killed, "a worker was killed"
    assert both.complete
    _same_paving(both, serial)


def test_tasks_cancelled_for_a_lost_input_are_run_again(wrist, serial, monkeypatch):
    """When the scheduler cancels tasks because an input they need is gone (the setup, if the worker
    holding it died), the setup is sent again and the tasks go back to the queue: no box is lost."""
    from kernel.cluster import Dask

    engine = Dask(None, 2)
    cancelled = []

    def lose_the_setup(solver):
        if not cancelled and solver.outside:
            engine.client.cancel([engine.setup_future], force=True)
            cancelled.append(True)

    monkeypatch.setattr(session, "make_engine", lambda options: engine)
    both = solve(wrist, Options(poses="segments", eps_scale=2.0, scheduler="local", jobs=2),
                 progress=lose_the_setup)
    assert cancelled
    assert both.complete
    _same_paving(both, serial)


def test_an_unreachable_scheduler_is_a_clear_error(wrist, monkeypatch, tmp_path):
    from kernel import cluster

    monkeypatch.setattr(cluster, "CONNECT_SECONDS", 1)
    with pytest.raises(SolveError, match="tcp://127.0.0.1:9: cannot reach the Dask scheduler"):
        solve(wrist, Options(poses="points", scheduler="tcp://127.0.0.1:9", checkpoint=tmp_path / "c.npz"))
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SolveError, match="tcp://HOST:PORT"):
        solve(wrist, Options(poses="points", scheduler="127.0.0.1:8786"))


def test_a_worker_without_the_cache_builds_the_module_from_its_recipe(wrist, tmp_path):
    """In a fresh process with its own empty cache and the original folder out of reach, the recipe
    gives the same module (same key, same enclosures)."""
    from generator.build.workers import recipe_of

    recipe = dataclasses.replace(recipe_of(wrist), folder=str(tmp_path / "not-there"))
    assert recipe.files and any(name == 'active_wrist_accuracy.c' for name, _ in recipe.files)
    (tmp_path / "recipe.json").write_text(json.dumps(dataclasses.asdict(recipe)))
    script = (
        "import json, sys, numpy as np\n"
        "from generator.build.workers import Recipe, obtain\n"
        "d = json.load(open(sys.argv[1]))\n"
        "d['files'] = tuple(map(tuple, d['files'])); d['cc'] = tuple(d['cc']); d['cflags'] = tuple(d['cflags'])\n"
        "m = obtain(Recipe(**d))\n"
        "lo = np.array([[m.meta['design'][i]['lo'] for i in range(m.n_design)]])\n"
        "hi = np.array([[m.meta['design'][i]['hi'] for i in range(m.n_design)]])\n"
        "q = np.array([[0.5 * (p['lo'] + p['hi']) for p in m.meta['pose']]])\n"
        "e = m.evaluate(lo, hi, q, q)\n"
        "print(json.dumps({'key': m.key, 'folder': str(m.path.parent), 'lo': e.lo.tolist(), 'hi': e.hi.tolist()}))\n")
    env = dict(os.environ, IVDESIGN_CACHE_DIR=str(tmp_path / "worker-cache"), PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", script, str(tmp_path / "recipe.json")], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["key"] == wrist.key
    assert got["folder"].startswith(str(tmp_path / "worker-cache"))
    d = wrist.meta["design"]
    lo = np.array([[p["lo"] for p in d]])
    hi = np.array([[p["hi"] for p in d]])
    q = np.array([[0.5 * (p["lo"] + p["hi"]) for p in wrist.meta["pose"]]])
    here = wrist.evaluate(lo, hi, q, q)
    assert np.array_equal(np.array(got["lo"]), here.lo, equal_nan=True)
    assert np.array_equal(np.array(got["hi"]), here.hi, equal_nan=True)
