"""A solve session: the solver driven to completion or to a stop, with checkpoints, resume, refinement,
and the results file.

Nothing is lost: at every checkpoint and at the end, feasible + neglected + infeasible + pending volume
equals the volume of the boxes the session started from (the allowed box, to 1e-9 relative). A stop
(time limit, box limit, Ctrl-C or SIGTERM) writes a checkpoint of the pending work; `resume` continues
it to the same paving as an uninterrupted run, because every decision about a design box depends only
on that box. Checkpoints and results are written atomically.

Every session belongs to a run chain: a fresh run and the resumes of its checkpoints share one `run_id`
(in every checkpoint and results file they write), so that a resume can tell its own partial results
from someone else's file. A checkpoint also records the results file it belongs to (`results_file`,
relative to the checkpoint's folder) and its own path (`checkpoint_file`): a resume writes there.
"""
from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from generator import __version__

from .errors import SolveError
from .files import CHECKPOINT_KIND, RESULTS_KIND, checkpoint_arrays, restore
from .paving import CLASSIFIED, read_npz, witness_rows, write_npz
from .poses import POSE_SETS, PoseSet
from .solver import Adaptive, Features, Problem, Solver, Stats

VOLUME_TOLERANCE = 1e-9


@dataclass
class Options:
    poses: str = "box"
    eps_scale: float = 1.0
    varpi: float | None = None
    time_limit: float | None = None
    max_boxes: int | None = None
    checkpoint: Path | None = None
    out: Path | None = None       # the results file the checkpoints belong to (recorded in them)
    checkpoint_every: float = 60.0
    resume: Path | None = None
    refine: Path | None = None
    source: dict = field(default_factory=dict)  # architecture file, name, sha256 (for meta)
    features: Features = field(default_factory=Features)  # switched off only to measure them
    batch_pairs: int | None = None
    jobs: int = 1
    scheduler: str | None = None  # a Dask scheduler's address, or "local" for a local Dask cluster
    require: str | None = None    # requirements (kernel/requirements.py); None: every constraint
    accuracy_test: str = "certified"
    delta_x: object = None        # overrides of the architecture's accuracy bounds
    delta_rho: object = None
    start: tuple | None = None    # (lo, hi) (n, n_design): start from these boxes instead of the APB
    carried: dict | None = None   # Paving.arrays() of boxes classified before `start` (they complete the APB)

    def check(self) -> None:
        if self.poses not in POSE_SETS:
            raise SolveError(f"--poses: unknown pose set {self.poses!r} (choose from {', '.join(POSE_SETS)})")
        if not (self.eps_scale > 0 and math.isfinite(self.eps_scale)):
            raise SolveError(f"--eps-scale must be a positive number, not {self.eps_scale}")
        if self.varpi is not None and not (0 < self.varpi <= 1):
            raise SolveError(f"--varpi is a fraction of each pose range in (0, 1], not {self.varpi}")
        if self.time_limit is not None and not self.time_limit > 0:
            raise SolveError(f"--time-limit must be > 0 seconds, not {self.time_limit}")
        if self.max_boxes is not None and self.max_boxes < 1:
            raise SolveError(f"--max-boxes must be >= 1, not {self.max_boxes}")
        if not (isinstance(self.jobs, int) and self.jobs >= 1):
            raise SolveError(f"--jobs must be a whole number >= 1, not {self.jobs}")
        if self.scheduler is not None and self.scheduler != "local" and "://" not in self.scheduler:
            raise SolveError(f"--scheduler wants an address such as tcp://HOST:PORT, not {self.scheduler!r}")
        if not self.checkpoint_every > 0:
            raise SolveError(f"--checkpoint-every must be > 0 seconds, not {self.checkpoint_every}")
        if self.resume is not None and self.refine is not None:
            raise SolveError("--resume and --refine cannot be combined (resume the refinement's checkpoint)")


@dataclass
class Outcome:
    solver: Solver
    complete: bool
    reason: str              # "complete", "time limit", "box limit", "interrupted"
    start_volume: float      # volume the session accounts for
    seconds: float           # solving, in every session of the run chain (this one and those it resumes)
    meta: dict
    seconds_before: float = 0.0  # solving in the sessions this one resumes (0 for a fresh run)


class _Signals:
    """Ctrl-C and SIGTERM set a flag: the solver stops after the current round."""

    def __init__(self):
        self.caught: str | None = None
        self._old = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread
                pass
        return self

    def _handle(self, signum, frame):
        self.caught = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _compiler(module) -> dict | None:
    """{cc, cflags} of the module's build (`--cflags` and $IVDESIGN_CFLAGS among them); None when the
    cache entry does not say."""
    info = module.build_info()
    if info is None:
        return None
    return {"cc": info.get("cc"), "cflags": info.get("cflags")}


def _problem_meta(module, options: Options, poses: PoseSet, problem: Problem) -> dict:
    meta = module.meta
    return {
        "architecture": meta["name"],
        "source_sha256": meta["source_sha256"],
        # the numbers and the module's shape (generator.model.description): which edits of the file leave the
        # problem as it is (select, report and --resume accept those)
        "description": None if module.description is None else module.description.to_json(),
        "source": options.source,
        "module_key": module.key,
        "compiler": _compiler(module),  # the C compiler and flags the module was built with
        "form": module.meta.get("form", "natural"),
        "forms": module.meta.get("forms"),  # --form best: each constraint's form (None: all in `form`)
        "contract": "+".join(options.features.contract) or "none",
        "design_names": [p["name"] for p in meta["design"]],
        "units": meta.get("units"),  # {parameter or criterion: unit} the file declares (None: none)
        "apb_lo": [p["lo"] for p in meta["design"]],
        "apb_hi": [p["hi"] for p in meta["design"]],
        "epsilon": problem.epsilon.tolist(),
        "eps_scale": options.eps_scale,
        "poses": poses.describe(),
        "constraints": [c["name"] for c in meta["constraints"]],
        "ivdesign": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "jobs": options.jobs,
        "engine": engine_name(options),
        "requirements": list(problem.requirements),
        "require": options.require,
        "accuracy_test": options.accuracy_test if problem.tests else None,
        "delta_x": options.delta_x,
        "delta_rho": options.delta_rho,
        "accuracy_bounds": None if problem.accuracy_bounds is None else [b.tolist() for b in problem.accuracy_bounds],
    }


def make_engine(options: Options):
    """Where the work runs: None (this process), local processes, or a Dask cluster."""
    if options.scheduler is not None:
        from .cluster import Dask

        return Dask(None if options.scheduler == "local" else options.scheduler, options.jobs)
    if options.jobs > 1:
        from .parallel import Processes

        return Processes(options.jobs)
    return None


def engine_name(options: Options) -> str:
    if options.scheduler == "local":
        return f"dask local cluster, {options.jobs} workers"
    if options.scheduler is not None:
        return f"dask {options.scheduler}"
    return f"{options.jobs} processes" if options.jobs > 1 else "serial"


def _same_numbers(found: dict, expected: dict) -> bool:
    """Whether a file made from an edited architecture file poses the same problem (generator.model.description:
    the same module shape and numbers; only criteria, drawings or comments changed)."""
    from generator.errors import BuildError
    from generator.model.description import Description

    try:
        return Description.from_json(found["description"]).same_problem(Description.from_json(expected["description"]))
    except (KeyError, TypeError, BuildError):
        return False


def _check_same_problem(found: dict, expected: dict, path: Path, what: str) -> None:
    for key, label in (("source_sha256", "architecture source"), ("constraints", "constraints"),
                       ("requirements", "set of requirements")):
        default = ["all constraints"] if key == "requirements" else None  # files from before requirements
        if key == "source_sha256" and found.get(key) != expected.get(key) and _same_numbers(found, expected):
            continue
        if found.get(key, default) != expected.get(key):
            raise SolveError(f"{path}: this {what} was made for another {label} "
                             f"(architecture {found.get('architecture')!r}); it cannot be used here")


def check_refinement(previous: dict, eps_scale: float, path: Path) -> None:
    """SolveError when refining the results `previous` (its meta, from `path`) with epsilon x `eps_scale`
    of its own cannot gain: its neglected boxes are already narrower than that epsilon."""
    if not eps_scale < 1:
        was = previous.get("eps_scale")
        at = f" (it was solved at epsilon x {was:g} of the file's)" if isinstance(was, (int, float)) else ""
        raise SolveError(f"{path}: --refine with --eps-scale {eps_scale:g} cannot gain anything: --eps-scale "
                         f"scales the previous run's epsilon{at}, whose neglected boxes are narrower than it "
                         "already; give --eps-scale K below 1 (0.5 halves it)")


def solve(module, options: Options, *, progress=None) -> Outcome:
    """Run a session (see the module doc). `progress(solver)` is called after every round."""
    options.check()
    if options.resume is not None:
        arrays, saved = read_npz(options.resume, "checkpoint")
        if saved.get("kind") != CHECKPOINT_KIND:
            raise SolveError(f"{options.resume}: not an ivdesign checkpoint")
        # A checkpoint carries its problem: pose set, epsilon scale, pose threshold (a copy of the caller's
        # options takes them: the caller's are left as given).
        kind = saved["poses"]["kind"]
        options = dataclasses.replace(
            options, poses=kind, eps_scale=saved["eps_scale"],
            varpi=saved["poses"]["varpi_fraction"] if kind != "points" else None, require=saved.get("require"),
            accuracy_test=saved.get("accuracy_test") or "certified", delta_x=saved.get("delta_x"),
            delta_rho=saved.get("delta_rho"))
    problem = Problem.from_module(module, options.eps_scale, options.require, options.poses, options.accuracy_test,
                                  options.delta_x, options.delta_rho)
    poses = PoseSet(options.poses, module.meta, options.varpi)
    solver = Solver(module, problem, poses, **({"batch_pairs": options.batch_pairs} if options.batch_pairs else {}),
                    features=options.features)
    meta = _problem_meta(module, options, poses, problem)
    apb_volume = float(np.prod(problem.design_hi - problem.design_lo))
    start_volume = apb_volume
    elapsed_before = 0.0
    meta["run_id"] = uuid.uuid4().hex
    if options.resume is not None:
        _check_same_problem(saved, meta, options.resume, "checkpoint")
        if saved.get("form", "natural") != meta["form"]:
            raise SolveError(f"{options.resume}: this checkpoint was made with --form {saved.get('form')}; "
                             f"resume it with the same form")
        restore(solver, arrays)
        solver.stats.__dict__.update(Stats(**saved["stats"]).__dict__)  # (the evaluator counts into it too)
        if solver.adaptive is not None and saved.get("contract_auto"):  # auto's counts and choice so far
            solver.adaptive = Adaptive(tuple(saved["contract_auto"]["candidates"]), saved["contract_auto"])
        elapsed_before = saved["seconds"]
        meta["refined_from"] = saved.get("refined_from")
        meta["run_id"] = saved.get("run_id") or meta["run_id"]  # (checkpoints of older versions have none)
    elif options.refine is not None:
        arrays, previous = read_npz(options.refine, "results file")
        if previous.get("kind") != RESULTS_KIND:
            raise SolveError(f"{options.refine}: not an ivdesign results file")
        _check_same_problem(previous, meta, options.refine, "results file")
        if previous["poses"]["kind"] != options.poses:
            raise SolveError(f"{options.refine}: was solved with --poses {previous['poses']['kind']}; "
                             f"refine it with the same pose set")
        check_refinement(previous, options.eps_scale, options.refine)
        # The neglected boxes again, with epsilon scaled from the previous run's.
        eps = np.array(previous["epsilon"]) * options.eps_scale
        problem.epsilon = eps
        meta["epsilon"] = eps.tolist()
        meta["eps_scale"] = previous["eps_scale"] * options.eps_scale
        meta["refined_from"] = {"file": str(options.refine), "epsilon": previous["epsilon"],
                                "eps_scale": previous["eps_scale"],
                                "neglected_volume": previous["volumes"]["neglected"]}
        for c in ("feasible", "infeasible"):
            solver.paving.add_rows(c, arrays[f"{c}_lo"], arrays[f"{c}_hi"], arrays.get(f"{c}_node"),
                                   witness_rows(arrays) if c == "infeasible" else None)
        solver.start(np.ascontiguousarray(arrays["neglected_lo"].T), np.ascontiguousarray(arrays["neglected_hi"].T))
    elif options.start is not None:
        solver.paving.add_arrays(options.carried or {})
        lo, hi = options.start
        if len(lo):
            solver.start(np.ascontiguousarray(np.asarray(lo).T), np.ascontiguousarray(np.asarray(hi).T))
    else:
        solver.start(problem.design_lo[:, None], problem.design_hi[:, None])
    checkpoint_path = options.checkpoint
    start = time.perf_counter()
    last_checkpoint = start
    reason = "complete"

    def checkpoint(outcome_reason: str) -> None:
        if checkpoint_path is None:
            return
        m = dict(meta, kind=CHECKPOINT_KIND, stats=solver.stats.as_dict(), reason=outcome_reason,
                 contract_auto=None if solver.adaptive is None else solver.adaptive.as_dict(),
                 seconds=elapsed_before + time.perf_counter() - start, checkpoint_file=str(checkpoint_path.resolve()),
                 results_file=None if options.out is None else os.path.relpath(
                     Path(options.out).resolve(), checkpoint_path.resolve().parent))
        account(solver, start_volume, m)
        write_npz(checkpoint_path, checkpoint_arrays(solver), m)

    with _Signals() as signals:
        def stop() -> bool:
            nonlocal reason, last_checkpoint
            if signals.caught:
                reason = "interrupted"
                return True
            now = time.perf_counter()
            if options.time_limit is not None and now - start >= options.time_limit:
                reason = "time limit"
                return True
            if options.max_boxes is not None and solver.stats.boxes_tested >= options.max_boxes:
                reason = "box limit"
                return True
            if now - last_checkpoint >= options.checkpoint_every:
                checkpoint("running")
                last_checkpoint = time.perf_counter()
            return False

        engine = make_engine(options)
        if engine is not None:
            from .parallel import run_parallel

            complete = run_parallel(solver, engine, stop=stop, on_round=progress)
        else:
            complete = solver.run(stop=stop, on_round=progress)
    seconds = elapsed_before + time.perf_counter() - start
    if not complete:
        checkpoint(reason)
    elif checkpoint_path is not None and checkpoint_path.exists():
        checkpoint_path.unlink()  # the work is done: the checkpoint would only mislead
    meta.update(kind=RESULTS_KIND, complete=complete, reason=reason, stats=solver.stats.as_dict(),
                seconds=seconds)
    if solver.adaptive is not None:  # what auto chose, and the counts it chose by
        meta.update(contract_auto=solver.adaptive.as_dict(), contract_chosen=solver.adaptive.describe())
    account(solver, start_volume, meta)
    return Outcome(solver, complete, reason, start_volume, seconds, meta, elapsed_before)


def account(solver: Solver, start_volume: float, meta: dict) -> None:
    """Record the volumes and counts, and check that nothing was lost."""
    p = solver.paving
    volumes = {c: p.volume(c) for c in CLASSIFIED}
    volumes["pending"] = solver.pending_volume()
    total = math.fsum(volumes.values())
    if abs(total - start_volume) > VOLUME_TOLERANCE * start_volume:
        raise AssertionError(f"volume accounting failed: {total!r} != {start_volume!r} (a bug in ivdesign)")
    meta["volumes"] = volumes
    meta["counts"] = {c: p.count(c) for c in CLASSIFIED} | {"pending": solver.pending_boxes()}
    meta["apb_volume"] = start_volume
