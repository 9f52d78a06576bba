"""All cores: the frontier of design boxes split across local processes.

Every decision about a design box depends only on that box (see solver.py), so any split of the pending
work gives the same paving. The parent runs a few rounds until the frontier is wide, then hands blocks
of design boxes (with the pose pieces they refer to: a task is self-contained) to worker processes.
A worker solves its block for a slice of time and returns the boxes it classified and what is left,
which goes back to the queue: the cores stay busy to the end and the parent can stop, checkpoint or
resume between slices. Tasks travel between our own processes only (multiprocessing pickles them).
"""
from __future__ import annotations

import dataclasses

import math
import multiprocessing
import os
import signal
import threading
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from generator.build.workers import Recipe, obtain, recipe_of

from .errors import SolveError
from .poses import Pieces, PoseSet
from .solver import Features, Problem, Solver, Stats, Work  # noqa: F401 (Problem: in Setup)
from .table import PieceTable

SLICE_SECONDS = 3.0     # a worker returns to the queue after this long
TAIL_SLICE_SECONDS = 0.5  # or this long when the queue runs short (what is left is split for idle workers)
TASKS_PER_JOB = 16      # the frontier is handed out in this many tasks per process
BOXES_PER_TASK = 16     # after the parent has widened it to this many design boxes per task


@dataclass
class Task:
    """A block of pending work with the pose pieces it refers to (renumbered from 0)."""

    work: Work
    piece_lo: np.ndarray
    piece_hi: np.ndarray
    piece_ids: np.ndarray
    piece_inside: np.ndarray

    @property
    def n_boxes(self) -> int:
        return self.work.n_boxes


def export(solver: Solver, work: Work) -> Task:
    used, local = np.unique(work.piece, return_inverse=True)
    t = solver.table
    w = dataclasses.replace(work, piece=local.astype(np.int64), counts=None)
    return Task(w, t.lo[:, used].copy(), t.hi[:, used].copy(), t.ids[used].copy(), t.inside[used].copy())


def adopt(solver: Solver, task: Task) -> Work:
    """The task's work, its pieces added to this solver's table."""
    index = solver.table.add(Pieces(task.piece_lo, task.piece_hi, task.piece_ids), task.piece_inside)
    w = task.work
    return dataclasses.replace(w, piece=index[w.piece], counts=None)


# -- the worker side ------------------------------------------------------------------------------
# One solving context per module key and process (a Dask worker serves several runs).
_contexts: dict = {}
_contexts_lock = threading.Lock()


@dataclass(frozen=True)
class Setup:
    """What a worker needs besides the task: how to obtain the module, and the problem (requirements,
    epsilon) and settings of the run."""

    recipe: Recipe
    kind: str
    varpi: float | None
    problem: Problem
    features: Features
    batch_pairs: int


def _context_for(setup: Setup) -> dict:
    key = (setup.recipe.key, setup.kind, setup.varpi)
    with _contexts_lock:
        ctx = _contexts.get(key)
        if ctx is None:
            module = obtain(setup.recipe)
            poses = PoseSet(setup.kind, module.meta, setup.varpi)
            ctx = dict(module=module, poses=poses, table=PieceTable(poses, module), lock=threading.Lock())
            _contexts[key] = ctx
        return ctx


_process_setup: list = []  # a pool process's Setup, given once by the initializer


def _init_process(setup: Setup) -> None:
    # a forked worker inherits the parent's graceful-stop handlers: the parent stops the run (between
    # slices), a worker ignores Ctrl-C (sent to the whole process group) and dies on SIGTERM, which is
    # how a broken pool ends its other workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _process_setup[:] = [setup]
    _context_for(setup)


def _solve_slice(setup: Setup, task: Task, seconds: float):
    ctx = _context_for(setup)
    # the context's piece table is reused slice after slice (no new memory to fault in), by one slice
    # at a time (a Dask worker may run several in threads: the others get tables of their own)
    shared = ctx["lock"].acquire(blocking=False)
    try:
        solver = Solver(ctx["module"], setup.problem, ctx["poses"], batch_pairs=setup.batch_pairs,
                        features=setup.features, table=ctx["table"] if shared else None)
        return _run_slice(solver, task, seconds)
    finally:
        if shared:
            ctx["lock"].release()


def _run_slice(solver: Solver, task: Task, seconds: float):
    solver.stack.append(adopt(solver, task))
    deadline = time.perf_counter() + seconds
    solver.run(stop=lambda: time.perf_counter() >= deadline)
    boxes = solver.paving.arrays()
    left = []
    if solver.stack:  # what is left, in two tasks so that an idle process can take half
        whole = Work.concat(list(solver.stack))
        half = max(1, whole.n_boxes // 2)
        for part in (np.arange(0, half), np.arange(half, whole.n_boxes)):
            if len(part):
                left.append(export(solver, whole.boxes(part)))
    return boxes, solver.stats, left


def slice_by_name(setup: Setup, task: Task, seconds: float):
    """The slice, looked up when it runs (a test may replace `_solve_slice` in the workers)."""
    return globals()["_solve_slice"](setup, task, seconds)


def _slice_in_process(task: Task, seconds: float):
    """A slice in a pool process, with the Setup its initializer received (not sent with every task:
    it carries the module's sources)."""
    return slice_by_name(_process_setup[0], task, seconds)


# -- where the slices run -------------------------------------------------------------------------
class Processes:
    """A pool of local processes. If one dies the pool is broken: every task in flight goes back."""

    description = "processes"

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.pool = None
        self.setup = None

    def start(self, setup: Setup) -> None:
        self.setup = setup
        self.pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=_context(), initializer=_init_process,
                                        initargs=(setup,))

    @property
    def slots(self) -> int:
        return 2 * self.jobs

    def submit(self, task: Task, seconds: float):
        return self.pool.submit(_slice_in_process, task, seconds)

    def wait(self, futures):
        done, _ = wait(futures, return_when=FIRST_COMPLETED)
        return done

    def lost(self, exc: BaseException) -> str | None:
        """None if `exc` is an error of ours; "task" if only that task is lost; "all" if every one in flight."""
        return "all" if isinstance(exc, BrokenProcessPool) else None

    def recover(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)
        self.start(self.setup)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)


def _context():
    # fork starts workers in milliseconds and they inherit the loaded module; elsewhere, spawn
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods and os.name == "posix" else "spawn")


# -- the parent side ------------------------------------------------------------------------------
def run_parallel(solver: Solver, engine, *, stop=None, on_round=None) -> bool:
    """Like Solver.run, with the slices run by `engine` (Processes, or cluster.Dask); the solver's stack,
    paving and stats are updated. A task whose worker died goes back to the queue."""
    start = time.perf_counter()
    # the parent makes auto's choice of contractors (solver.Adaptive) first, in the serial rounds: the workers
    # solve with it fixed, so the paving is the serial one
    while solver.stack and solver.adaptive is not None and solver.adaptive.learning:
        if stop is not None and stop():
            return False
        solver.step()
    if solver.adaptive is not None and solver.adaptive.learning:  # (done before it chose: nothing to hand out)
        solver.stats.seconds += time.perf_counter() - start
        return True
    setup = Setup(recipe_of(solver.module), solver.poses.kind,
                  solver.poses.varpi_fraction if solver.poses.kind != "points" else None,
                  solver.problem, solver.settled_features(), solver.batch_pairs)
    engine.start(setup)
    n_tasks = TASKS_PER_JOB * engine.slots
    while solver.stack and sum(w.n_boxes for w in solver.stack) < BOXES_PER_TASK * n_tasks:  # (a wide frontier)
        if stop is not None and stop():
            engine.close()
            return False
        solver.step()
    pending: deque[Task] = deque()
    whole = Work.concat(list(solver.stack)) if solver.stack else None
    solver.stack.clear()
    if whole is not None:
        size = max(1, math.ceil(whole.n_boxes / n_tasks))
        for a in range(0, whole.n_boxes, size):
            pending.append(export(solver, whole.boxes(np.arange(a, min(a + size, whole.n_boxes)))))
    solver.outside = list(pending)  # (a checkpoint written by the first stop() accounts for them)
    complete = True
    inflight: dict = {}
    broken = 0  # pools lost in a row with no result taken: a worker that cannot start breaks every pool
    try:
        while pending or inflight:
            stopping = stop is not None and stop()
            while pending and not stopping and len(inflight) < engine.slots:
                task = pending.popleft()
                short = len(pending) < engine.slots  # the end is near: keep every process busy to it
                try:
                    future = engine.submit(task, TAIL_SLICE_SECONDS if short else SLICE_SECONDS)
                except Exception as exc:  # noqa: BLE001 - a worker died since the last wait: the pool is broken
                    if engine.lost(exc) != "all":
                        raise
                    pending.appendleft(task)  # (with every task in flight: none of their results is taken)
                    pending.extendleft(inflight.values())
                    inflight.clear()
                    broken = _recovered(engine, broken + 1, exc)
                    continue
                inflight[future] = task
            if not inflight:
                break
            lost_all, lost_exc = False, None
            for future in engine.wait(list(inflight)):
                task = inflight.pop(future)
                try:
                    boxes, stats, left = future.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker is told from our own errors
                    how = engine.lost(exc)
                    if how is None:
                        raise
                    pending.appendleft(task)
                    if how == "all":
                        lost_all, lost_exc = True, exc
                    continue
                solver.paving.add_arrays(boxes)
                _add_stats(solver.stats, stats)
                pending.extendleft(reversed(left))  # what outlasted a slice is heavy: it goes first
                broken = 0
            if lost_all:
                pending.extendleft(inflight.values())
                inflight.clear()
                broken = _recovered(engine, broken + 1, lost_exc)
            solver.outside = list(pending) + list(inflight.values())
            if on_round is not None:
                on_round(solver)
            if stopping and not inflight:
                complete = not pending
                break
    except SolveError:  # (pools lost for ever: the work left goes back to the solver's stack)
        pending.extend(inflight.values())
        solver.outside = []
        solver.stack = [adopt(solver, t) for t in pending]
        raise
    finally:
        engine.close()
    solver.outside = []
    solver.stack = [adopt(solver, t) for t in pending]
    solver.stats.seconds += time.perf_counter() - start
    return complete and not solver.stack


MAX_BROKEN = 5  # pools lost in a row, no result taken in between, before the run gives up


def _recovered(engine, broken: int, exc: BaseException) -> int:
    """A new pool after one was lost (`broken` in a row): a SolveError once MAX_BROKEN pools were lost without
    a result between them (their workers die at once: the module cannot be loaded there, memory, a
    signal), instead of starting pools for ever. The work left stays in the solver's stack."""
    if broken >= MAX_BROKEN:
        raise SolveError(f"{broken} pools of worker processes were lost in a row without a result ({exc}): "
                         "solve without --jobs, or see why the workers die")
    engine.recover()
    return broken


def _add_stats(total: Stats, part: Stats) -> None:
    for name, value in part.as_dict().items():
        if name != "seconds":
            setattr(total, name, getattr(total, name) + value)
