"""ivdesign from Python: the steps of the command line as functions and objects, for notebooks and scripts.

    import ivdesign
    arch = ivdesign.load("planar_3rpr")                 # a bundled name or a path
    res = ivdesign.solve(arch, poses="points", eps_scale=2)
    res.shares                                          # {"feasible": 0.05, ...} of the allowed box
    lo, hi = res.boxes("feasible")                      # (n, n_design) arrays
    res.save("planar.npz")                              # the .npz that `ivdesign solve` writes
    res = ivdesign.open_results("planar.npz")
    res.sample(), res.select(), res.verify(design=...), res.report("planar.html")

Every option has the name of the command's flag, dashes turned into underscores (`--eps-scale 2` is
`eps_scale=2`), and the command's default. The command line is built on this module: `ivdesign solve`
runs `run_solve` (the same module, options and paving), and a mistake gives the command's message as an
IvdesignError (UsageError, ArchitectureError, SolveError, ...), never a traceback from deep inside.
The reference, with a worked example: docs/api.md.
"""
from __future__ import annotations

import argparse
import difflib
import math
import numbers
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from generator.errors import IvdesignError
from generator.form_option import DEFAULT_FORM

from .errors import UsageError

__all__ = ["load", "solve", "open_results", "verify", "rank", "Results", "Samples", "Selection", "Verification",
           "CATEGORIES"]

CATEGORIES = ("feasible", "neglected", "infeasible", "pending")
POSE_SETS = ("box", "points", "segments")
HOW = ("centres", "random", "grid")

# The options of `ivdesign solve` (flag --eps-scale: eps_scale) with the command's defaults, and
# cache_dir, cflags (the FILE options every command has).
SOLVE_OPTIONS = {
    "poses": None, "eps_scale": None, "form": None, "varpi": None, "out": None, "force": False, "jobs": None,
    "scheduler": None, "dask": None, "require": None, "vpb": "simultaneous", "accuracy_test": None,
    "delta_x": None, "delta_rho": None, "contract": None, "time_limit": None, "max_boxes": None,
    "checkpoint": None, "checkpoint_every": 60.0, "resume": None, "refine": None, "quiet": False,
    "cache_dir": None, "cflags": None,
}


# -- checking the options given from Python (the command line's argparse does this for the flags) ----
def _unknown(where: str, given: dict, known) -> None:
    """UsageError naming the first unknown option (and the closest known name)."""
    for name in given:
        close = [k for k in known if k.startswith(name) or name.startswith(k)] or difflib.get_close_matches(
            name, list(known), n=1)
        hint = f"; did you mean {close[0]}?" if close else ""
        raise UsageError(f"{where}: unknown option {name}={given[name]!r}{hint} (options: {', '.join(known)})")


def _choice(name: str, value, choices, allow_none: bool = True):
    if value is None and allow_none:
        return None
    if value not in choices:
        raise UsageError(f"{name}={value!r}: choose from {', '.join(choices)}")
    return value


def _real(name: str, value, allow_none: bool = True) -> float | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise UsageError(f"{name}={value!r}: must be a number")
    return float(value)


def _whole(name: str, value, allow_none: bool = True) -> int | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise UsageError(f"{name}={value!r}: must be a whole number")
    return int(value)


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise UsageError(f"{name}={value!r}: must be True or False")
    return bool(value)


def _path(name: str, value) -> str | None:
    if value is None:
        return None
    if not isinstance(value, (str, os.PathLike)) or not os.fspath(value):
        raise UsageError(f"{name}={value!r}: must be a file path")
    return os.fspath(value)


def _text(name: str, value, joiner: str | None = None) -> str | None:
    """A text option; a list or tuple of texts is joined by `joiner` when it has one."""
    if value is None:
        return None
    if joiner is not None and isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return joiner.join(value)
    if not isinstance(value, str):
        raise UsageError(f"{name}={value!r}: must be a text" + (" (or a list of texts)" if joiner else ""))
    return value


def _number_text(v) -> str:
    return repr(float(v))  # (round-trips exactly through float())


def _assignments(name: str, value) -> str | None:
    """NAME=V,... from a text or a {name: value} dict (values: numbers, or texts such as '15deg')."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, dict):
        parts = []
        for k, v in value.items():
            if isinstance(v, str):
                parts.append(f"{k}={v}")
            elif isinstance(v, numbers.Real) and not isinstance(v, bool):
                parts.append(f"{k}={_number_text(v)}")
            else:
                raise UsageError(f"{name}: {k}={v!r} is not a number")
        return ",".join(parts)
    raise UsageError(f"{name}={value!r}: give NAME=V,... or a dict {{name: value}}")


def _numbers_text(name: str, value) -> str | None:
    """V or V1,V2,... from a text, a number or a list of numbers."""
    if value is None or isinstance(value, str):
        return value
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
    if not values or any(isinstance(v, bool) or not isinstance(v, numbers.Real) for v in values):
        raise UsageError(f"{name}={value!r}: give a number or a list of numbers")
    return ",".join(_number_text(v) for v in values)


def _architecture_file(arch) -> str:
    """The file of `arch`: a loaded Architecture (unchanged since), a path or a bundled name."""
    from generator.model.files import resolve, source_digest

    if isinstance(arch, (str, os.PathLike)):  # (first: a path needs no sympy)
        resolve(arch)  # (ArchitectureError: not found, with the bundled names)
        return os.fspath(arch)
    from generator.model.architecture import Architecture

    if isinstance(arch, Architecture):
        if not arch.file:
            raise UsageError(f"architecture {arch.name!r} was not loaded from a file: write it in an architecture "
                             "file and give ivdesign.load(PATH) or the path")
        if arch.source_sha256 and source_digest(Path(arch.file)) != arch.source_sha256:
            raise UsageError(f"{arch.file}: changed since it was loaded; load it again (ivdesign.load)")
        return arch.file
    raise UsageError(f"{arch!r}: give an architecture (ivdesign.load), a path or a bundled name")


# -- loading ------------------------------------------------------------------------------------------
def load(file: str | os.PathLike):
    """The architecture of a file, or of a bundled name (`ivdesign list`): a generator.Architecture (its
    name, design and pose parameters, constraints, criteria), which `solve` and `verify` take. The file
    runs (it is Python: load only files you trust); a mistake in it is an ArchitectureError naming the
    file, the line and the item, as the command line gives it."""
    from generator import load_architecture

    return load_architecture(_path("file", file))


def open_results(path: str | os.PathLike) -> "Results":
    """The results file of a solve (`ivdesign solve` or Results.save), loaded with plain numpy (no
    pickle)."""
    from kernel.files import CHECKPOINT_KIND, RESULTS_KIND
    from kernel.paving import read_npz

    path = Path(_path("path", path))
    if path.suffix == ".py" and path.is_file():
        raise UsageError(f"{path}: is an architecture file, not a results file (ivdesign.load reads it; "
                         "ivdesign.solve makes results)")
    arrays, meta = read_npz(path, "results file")
    if meta.get("kind") == CHECKPOINT_KIND:
        raise UsageError(f"{path}: is the checkpoint of an interrupted solve, not a results file; continue it "
                         f"with ivdesign.solve(ARCH, resume={str(path)!r})")
    if meta.get("kind") != RESULTS_KIND:
        raise UsageError(f"{path}: not an ivdesign results file")
    return Results(arrays, meta, path)


# -- solve --------------------------------------------------------------------------------------------
@dataclass
class Solved:
    """A finished solve session (run_solve): the outcome, the module, where the results went."""

    outcome: object           # kernel.session.Outcome
    module: object
    name: str
    how: str                  # how the module was obtained (generator.pipeline.Obtained.how)
    written: Path | None      # the results file (None: none asked for)
    checkpoint: Path | None
    saved: dict | None        # the meta of the checkpoint resumed
    resume: Path | None
    start: float


def solve_paths(args: argparse.Namespace, problem: dict, saved: dict | None, previous: dict | None, source: Path,
                name: str | None, *, default_out: bool) -> tuple[Path | None, Path | None] | None:
    """The results file and checkpoint of a run, checked (outputs.check_solve_paths); None when they depend
    on an architecture name not known yet. A resume writes where its checkpoint says (unless --out) and
    replaces that checkpoint. Without --out, the command line writes the default results file
    (`default_out`); the API writes none, and no checkpoint unless one is given."""
    from .commands.outputs import check_solve_paths, checkpoint_beside, default_results_path
    from .commands.resume import recorded_results

    resume = Path(args.resume) if args.resume else None
    refine = None if resume or not args.refine else Path(args.refine)
    recorded = recorded_results(saved, resume) if saved else None
    if args.out or recorded:
        out = Path(args.out) if args.out else recorded
    elif not default_out:
        out = None
    elif name is None:
        return None
    else:
        out = default_results_path(name, problem, args.vpb, refine=refine, previous=previous)
    checkpoint = Path(args.checkpoint) if args.checkpoint else resume or (
        checkpoint_beside(out) if out is not None else None)
    check_solve_paths(out, checkpoint if args.vpb == "simultaneous" else None, force=args.force, source=source,
                      resumed=resume, chain=(saved or {}).get("run_id"), refine=refine)
    return out, checkpoint


def run_solve(args: argparse.Namespace, *, default_out: bool = True) -> Solved:
    """A solve with the options of `ivdesign solve` (an argparse Namespace of its flags): the checks of
    the paths before any work, the resumed or refined problem, the module (built when the cache lacks
    it), the session and the results file. `ivdesign solve` and `solve` both run this."""
    from generator.cores import usable_cpus
    from generator.form_option import default_form
    from generator.model.files import resolve
    from kernel.contraction import module_form, parse as parse_contract
    from kernel.files import write_results
    from kernel.progress import Progress
    from kernel.session import Options
    from kernel.solver import Features
    from kernel.vpb import solve_valid

    from .commands.common import (check_folder, check_writable, compiled_module, refuse_other_architecture,
                                  refuse_other_kind, warn_check_points, warn_wide_epsilon)
    from .commands.outputs import architecture_name
    from .commands.resume import DEFAULTS, given_problem, read_checkpoint, resumed_problem
    from .commands.solve import previous_results

    start = time.perf_counter()
    if args.dask and args.scheduler:
        raise UsageError("--dask local starts a cluster, --scheduler joins one: give one of them")
    refuse_other_kind(args.file, "architecture")
    problem = given_problem(args)
    refine = Path(args.refine) if args.refine else None
    resume = Path(args.resume) if args.resume else None
    # the results and checkpoint can be written: checked before the work, not after it
    if args.out:
        check_writable(Path(args.out), "results file")
    elif default_out and not resume and not refine:
        check_folder(Path("results"), "results file")
    if args.checkpoint and args.vpb == "simultaneous":
        check_writable(Path(args.checkpoint), "checkpoint")
    saved = previous = None
    if resume:
        saved = read_checkpoint(resume)
        problem = resumed_problem(problem, saved, resume, refine)
        refine = None  # the checkpoint carries the refinement it belongs to
    problem = {k: DEFAULTS[k] if v is None else v for k, v in problem.items()}
    if problem["form"] is None:
        problem["form"] = default_form(problem["poses"])
    contractors = parse_contract(problem["contract"])
    if refine:
        previous = previous_results(refine, args.eps_scale)
    source = resolve(args.file)

    def same_architecture(name):  # (None: not known yet)
        if saved is not None:
            refuse_other_architecture(resume, saved, name, source, "a checkpoint", "--resume")
        if previous is not None:
            refuse_other_architecture(refine, previous, name, source, "a results file", "--refine")

    same_architecture(architecture_name(args.file))
    # before compiling when the name is known (a resume, --out, or the file's name= literal), and again after
    solve_paths(args, problem, saved, previous, source,
                saved["architecture"] if saved else architecture_name(args.file), default_out=default_out)
    path, module, how = compiled_module(args, module_form(problem["form"], contractors))
    name = module.meta["name"]
    same_architecture(name)
    out, checkpoint = solve_paths(args, problem, saved, previous, source, name, default_out=default_out)
    warn_check_points(module, "solve")
    if saved is not None:  # (the run's epsilon: a checkpoint's own, a refinement's from the previous run's)
        warn_wide_epsilon(module, "solve", saved.get("epsilon"), scale=problem["eps_scale"])
    elif previous is not None:
        warn_wide_epsilon(module, "solve", [e * problem["eps_scale"] for e in previous["epsilon"]],
                          scale=previous["eps_scale"] * problem["eps_scale"])
    else:
        warn_wide_epsilon(module, "solve", scale=problem["eps_scale"])
    options = Options(poses=problem["poses"], eps_scale=problem["eps_scale"], varpi=problem["varpi"],
                      time_limit=args.time_limit,
                      jobs=args.jobs if args.jobs is not None else (
                          usable_cpus() if args.dask == "local" else 1),
                      scheduler="local" if args.dask == "local" else args.scheduler,
                      require=problem["require"], accuracy_test=problem["accuracy_test"],
                      delta_x=problem["delta_x"], delta_rho=problem["delta_rho"],
                      max_boxes=args.max_boxes, checkpoint=checkpoint, checkpoint_every=args.checkpoint_every,
                      resume=resume, refine=refine, out=out,
                      source={"file": str(Path(path).resolve()), "name": name},
                      features=Features(contract=contractors))
    with Progress(enabled=not args.quiet) as bar:
        outcome = solve_valid(module, options, args.vpb, progress=bar.update)
    written = write_results(outcome, out) if out is not None else None
    return Solved(outcome, module, name, how, written, checkpoint, saved, resume, start)


def solve(arch, *, poses: str | None = None, eps_scale: float | None = None, form: str | None = None,
          varpi: float | None = None, out=None, force: bool = False, jobs: int | None = None,
          scheduler: str | None = None, dask: str | None = None, require=None, vpb: str = "simultaneous",
          accuracy_test: str | None = None, delta_x=None, delta_rho=None, contract=None,
          time_limit: float | None = None, max_boxes: int | None = None, checkpoint=None,
          checkpoint_every: float = 60.0, resume=None, refine=None, quiet: bool = False, cache_dir=None,
          cflags=None, **unknown) -> "Results":
    """The feasible design boxes of `arch` (ivdesign.load, a path or a bundled name): `ivdesign solve`
    with its options under their flags' names (see `ivdesign solve --help`; None: the command's default).
    Differences: the results are returned, and written to a file only with out=PATH (then, as the command
    does, a checkpoint beside it); without out, checkpoints only with checkpoint=PATH. A resumed run
    writes where the interrupted run was writing, as the command does. require: a text 'a,b' or a list;
    contract: 'outer+inner' or a list; delta_x: 'NAME=V,...' or a dict; delta_rho: a number, a list or
    a text; cflags: a text or a list. quiet=False: progress on stderr (a status line on a terminal, a
    line every 30 s off one). The module is built when the cache lacks it."""
    _unknown("solve", unknown, SOLVE_OPTIONS)
    args = argparse.Namespace(
        file=_architecture_file(arch),
        poses=_choice("poses", poses, POSE_SETS), eps_scale=_real("eps_scale", eps_scale),
        form=_text("form", form), varpi=_real("varpi", varpi), out=_path("out", out), force=_flag("force", force),
        jobs=_whole("jobs", jobs), scheduler=_text("scheduler", scheduler), dask=_choice("dask", dask, ("local",)),
        require=_text("require", require, ","), vpb=_choice("vpb", vpb, ("simultaneous", "sequential", "intersection"),
                                                               allow_none=False),
        accuracy_test=_choice("accuracy_test", accuracy_test, ("certified", "paper")),
        delta_x=_assignments("delta_x", delta_x), delta_rho=_numbers_text("delta_rho", delta_rho),
        contract=_text("contract", contract, "+"), time_limit=_real("time_limit", time_limit),
        max_boxes=_whole("max_boxes", max_boxes), checkpoint=_path("checkpoint", checkpoint),
        checkpoint_every=_real("checkpoint_every", checkpoint_every, allow_none=False),
        resume=_path("resume", resume), refine=_path("refine", refine), quiet=_flag("quiet", quiet),
        cache_dir=_path("cache_dir", cache_dir), cflags=_text("cflags", cflags, " "))
    solved = run_solve(args, default_out=False)
    results = Results.of(solved)
    if not isinstance(arch, (str, os.PathLike)):
        results._arch = arch  # (a loaded Architecture, checked unchanged: select and report need not run it again)
    return results


def _results_arrays(outcome) -> dict[str, np.ndarray]:
    """The arrays of the results file of a session's outcome (kernel.files.write_results writes these)."""
    solver = outcome.solver
    arrays = {"design_names": np.array(outcome.meta["design_names"])}
    arrays.update(solver.paving.arrays())
    n = solver.module.n_design
    arrays["pending_lo"] = np.concatenate([w.lo.T for w in solver.stack]) if solver.stack else np.empty((0, n))
    arrays["pending_hi"] = np.concatenate([w.hi.T for w in solver.stack]) if solver.stack else np.empty((0, n))
    return arrays


# -- the results --------------------------------------------------------------------------------------
class Results:
    """The paving of a solve: what its results file holds (`arrays`, `meta`), and the commands that use
    it as methods. `path`: the file it was opened from or saved to (None: in memory only)."""

    def __init__(self, arrays: dict, meta: dict, path: Path | None = None, outcome=None):
        self.arrays = arrays
        self.meta = meta
        self.path = None if path is None else Path(path)
        self.outcome = outcome    # kernel.session.Outcome of a solve in this process (None when opened)
        self.checkpoint: Path | None = None  # a stopped solve's pending work (solve(..., resume=checkpoint))
        self._arch = None

    @classmethod
    def of(cls, solved: Solved) -> "Results":
        results = cls(_results_arrays(solved.outcome), solved.outcome.meta, solved.written, solved.outcome)
        if not solved.outcome.complete and solved.checkpoint is not None:
            results.checkpoint = solved.checkpoint
        return results

    # -- what it holds
    @property
    def architecture_name(self) -> str:
        return self.meta.get("architecture")

    @property
    def design_names(self) -> list[str]:
        return list(self.meta["design_names"])

    @property
    def complete(self) -> bool:
        """False when the solve stopped (time_limit, max_boxes, Ctrl-C): its pending boxes are undecided."""
        return bool(self.meta.get("complete"))

    @property
    def reason(self) -> str:
        return self.meta.get("reason", "complete")

    @property
    def volumes(self) -> dict[str, float]:
        return dict(self.meta["volumes"])

    @property
    def counts(self) -> dict[str, int]:
        """The number of boxes of each category."""
        return dict(self.meta["counts"])

    @property
    def shares(self) -> dict[str, float]:
        """{category: fraction of the allowed box's volume} for feasible, neglected, infeasible, pending."""
        total = self.meta["apb_volume"]
        return {c: self.meta["volumes"][c] / total for c in CATEGORIES}

    @property
    def allowed(self) -> tuple[np.ndarray, np.ndarray]:
        """The allowed design box (lo, hi), in the order of design_names."""
        return np.array(self.meta["apb_lo"]), np.array(self.meta["apb_hi"])

    @property
    def epsilon(self) -> np.ndarray:
        return np.array(self.meta["epsilon"])

    def boxes(self, category: str = "feasible") -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the boxes of a category, arrays of shape (n, n_design) in the order of design_names
        (radians for angles). category: feasible, neglected, infeasible or pending."""
        _choice("category", category, CATEGORIES, allow_none=False)
        n = len(self.design_names)
        return (self.arrays.get(f"{category}_lo", np.empty((0, n))),
                self.arrays.get(f"{category}_hi", np.empty((0, n))))

    def which(self, design, *, arch=None, explain: bool = True) -> "Location":
        """Which boxes of the paving hold a design ('NAME=V,...', a dict or a row of values): `ivdesign which`.
        A design on a face shared by boxes is in each of them (closed boxes). explain: for an infeasible box,
        also what this design fails at the box's witness pose (the constraints, or the accuracy requirement
        with its error coordinate and sensor errors, as `verify` says), from the architecture's module
        (`arch`: its file, if it moved; left out when the architecture cannot be found)."""
        names = self.design_names
        if isinstance(design, (str, dict)):
            from .commands.common import parse_point

            values = parse_point(_assignments("design", design),
                                 [{"name": n, "lo": a, "hi": b} for n, a, b in zip(names, *self.allowed)])
        else:  # a row of values
            values = design
        x = _designs_array("design", [np.ravel(np.asarray(values, dtype=float))], names)[0]
        found = []
        for c in CATEGORIES:
            lo, hi = self.boxes(c)
            for i in np.flatnonzero(np.all((lo <= x) & (x <= hi), axis=1)):
                w = self.witnesses() if c == "infeasible" else None
                acc = self.accuracy_witnesses() if c == "infeasible" else None
                found.append((c, int(i), lo[i], hi[i], None if w is None else
                              (w[0][i], w[1][i]) + (() if acc is None else ({k: v[i] for k, v in acc.items()},))))
        fails = {}
        witnessed = [(i, w) for c, i, _, _, w in found if c == "infeasible" and w is not None
                     and np.all(np.isfinite(w[0]))]
        if explain and witnessed:
            fails = self._what_fails(x, witnessed, arch)
        alo, ahi = self.allowed
        inside = bool(np.all((alo <= x) & (x <= ahi)))
        robust = None
        if inside and self.counts.get("feasible"):
            from kernel.sample import tolerance_inside

            others = [self.boxes(c) for c in CATEGORIES if c != "feasible"]
            robust = bool(tolerance_inside(x[None, :], self.epsilon / 2, *self.boxes("feasible"), progress=False,
                                           others=(np.vstack([o[0] for o in others]), np.vstack([o[1] for o in others])))[0])
        pose_names = []
        try:  # (the description records the pose parameters; files without one name none)
            import json

            pose_names = [q["name"] for q in json.loads(self.meta["description"])["pose"]]
        except (KeyError, TypeError, ValueError):
            pass
        from .units import of

        return Location(x, names, pose_names, found, inside, robust,
                        self.epsilon / 2, self.meta.get("requirements", []), self.meta["poses"]["kind"],
                        self._label(), fails, self._error_names(), (self.meta.get("accuracy_bounds") or [[]] * 2)[1],
                        of(self.meta))

    def slice(self, design, a: str, b: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The paving cut by the plane of the design parameters a and b through a design (every other
        parameter at the design's value): {category: (lo, hi)}, for feasible, neglected, infeasible and
        pending, arrays of shape (n, 2) (columns a, b) of the rectangles in which the plane cuts each box
        it meets. Exact: a box meets the plane when lo <= value <= hi on every other parameter (a design
        on a face shared by boxes meets each of them). design: 'NAME=V,...' or a dict (a and b may be
        left out), or a row of values; every other value must lie in its allowed range."""
        from .slices import slices

        names = self.design_names
        for option, name in (("a", a), ("b", b)):
            if name not in names:
                raise UsageError(f"slice: {option}={name!r} is not a design parameter (parameters: {', '.join(names)})")
        if a == b:
            raise UsageError(f"slice: a and b are both {a!r}: give two different design parameters")
        i, j = names.index(a), names.index(b)
        alo, ahi = self.allowed
        if isinstance(design, (str, dict)):
            from .commands.common import parse_box

            lo, hi = parse_box(_assignments("design", design),
                               [{"name": n, "lo": x, "hi": y} for n, x, y in zip(names, alo, ahi)], "design")
            missing = [n for k, (n, x, y) in enumerate(zip(names, lo, hi)) if x != y and k not in (i, j)]
            if missing:
                raise UsageError(f"design: give one value for each parameter but {a} and {b} (missing or a "
                                 f"range: {', '.join(missing)})")
            values = lo
        else:  # a row of values
            values = np.ravel(np.asarray(design, dtype=float))
        x = _designs_array("design", [values], names)[0]
        for k, (n, v, lo_k, hi_k) in enumerate(zip(names, x, alo, ahi)):
            if k not in (i, j) and not lo_k <= v <= hi_k:
                raise UsageError(f"design: {n}={v:.6g} is outside its allowed range [{lo_k:.6g}, {hi_k:.6g}]: "
                                 "the plane meets no box")
        return slices({c: self.boxes(c) for c in CATEGORIES}, x, [(i, j)])[(i, j)]

    def _what_fails(self, x: np.ndarray, witnessed: list, arch) -> dict:
        """{infeasible box row: what the design x fails at its witness pose box} (kernel.verify.what_fails),
        with the run's module and requirements; {} when the architecture or its module cannot be had."""
        from generator.pipeline import obtain_module
        from kernel.solver import Problem
        from kernel.verify import what_fails

        try:
            architecture = self.architecture(arch)
            m = self.meta
            module = obtain_module(architecture.file, m.get("form") or DEFAULT_FORM).module
            problem = Problem.from_module(module, m["eps_scale"], m.get("require"), m["poses"]["kind"],
                                          m.get("accuracy_test") or "certified", m.get("delta_x"), m.get("delta_rho"))
        except IvdesignError:
            return {}
        return {i: what_fails(module, problem, x, np.asarray(w[0], float), np.asarray(w[1], float))
                for i, w in witnessed}

    def witnesses(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(lo, hi): for each infeasible box (the rows of boxes("infeasible")), a pose box at every pose of
        which every design of the box violates a constraint; NaN rows where none is needed or known (a
        constraint on the design alone). None when the file records none."""
        if "infeasible_witness_lo" not in self.arrays:
            return None
        return self.arrays["infeasible_witness_lo"], self.arrays["infeasible_witness_hi"]

    def accuracy_witnesses(self) -> dict[str, np.ndarray] | None:
        """For each infeasible box, what the certified accuracy test proved at its witness pose box (solves
        with the accuracy requirement): {"error": (n,) int16, "error_lo": (n,), "signs": (n, n_actuators)
        int8}. error k >= 0: for every design of the box at every pose of the witness, the pose error in error
        coordinate k is at least error_lo, above Delta X_k, with the sensor errors of signs `signs` (times
        Delta rho); -1: no accuracy violation there (a constraint is); -2: proved part by part of the box;
        -3: J^-1 undefined there (docs/file-formats.md). None when the file records none."""
        if "infeasible_witness_error" not in self.arrays:
            return None
        return {k: self.arrays["infeasible_witness_" + k] for k in ("error", "error_lo", "signs")}

    def _error_names(self) -> list[str]:
        import json

        try:
            return [q["name"] for q in json.loads(self.meta["description"])["delta_x"]]
        except (KeyError, TypeError, ValueError):
            return []

    def __repr__(self) -> str:
        from .commands.outputs import solve_facts

        state = "complete" if self.complete else f"stopped: {self.reason}"
        shares = ", ".join(f"{c} {v:.1%}" for c, v in self.shares.items())
        where = f", {self.path}" if self.path else ""
        return f"<ivdesign Results of {solve_facts(self.meta)}: {shares} ({state}{where})>"

    # -- the file
    def save(self, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
        """Write the results file (the .npz that `ivdesign solve` writes; plain numpy.load, no pickle),
        atomically. An existing file is refused unless overwrite=True. Returns the path."""
        from kernel.paving import write_npz

        from .commands.common import check_writable
        from .commands.outputs import holds, shown

        path = Path(_path("path", path))
        _flag("overwrite", overwrite)
        check_writable(path, "results file")
        if path.exists() and not overwrite:
            raise UsageError(f"{shown(path)}: exists and {holds(path)}; give overwrite=True to replace it, or "
                             "another path")
        self.path = write_npz(path, self.arrays, self.meta)
        return self.path

    def _label(self) -> str:
        return str(self.path) if self.path else f"the results of {self.architecture_name}"

    def _record(self) -> dict:
        """What derived files record of the results file (its path and sha256); none when unsaved."""
        from .commands.outputs import results_record

        return results_record(self.path) if self.path and self.path.is_file() else {"results": None}

    def architecture(self, arch=None):
        """The architecture the results were made from: the file the results record (or `arch`, a path,
        if it moved), checked against the recorded source hash, as select and report do."""
        from .commands.common import results_architecture

        if arch is None and self._arch is not None:
            return self._arch
        found = results_architecture(self._label(), self.meta, None if arch is None else _architecture_file(arch))
        if arch is None:
            self._arch = found
        return found

    # -- the commands on it
    def sample(self, *, how: str = "centres", per_box: int = 10, grid: int = 3, seed: int = 0, tolerance=None,
               category: str = "feasible", out=None, force: bool = False, **unknown) -> "Samples":
        """Designs drawn from the boxes of a category: `ivdesign sample` (box centres, per_box random
        points, or a grid of points per parameter; tolerance 'default' or 'NAME=V,...' or a dict keeps the
        designs whose tolerance box is valid). out=PATH also writes its CSV (refused when it exists,
        unless force=True)."""
        from kernel.sample import draw, parse_tolerance, tolerance_inside

        _unknown("sample", unknown, ("how", "per_box", "grid", "seed", "tolerance", "category", "out", "force"))
        how = _choice("how", how, HOW, allow_none=False)
        per_box, grid, seed = _whole("per_box", per_box, False), _whole("grid", grid, False), _whole("seed", seed, False)
        tolerance = "default" if tolerance == "default" else _assignments("tolerance", tolerance)
        category = _choice("category", category, CATEGORIES[:3], allow_none=False)
        out = _path("out", out)
        if out is not None:
            from .commands.outputs import check_new

            check_new(Path(out), "samples", _flag("force", force))
        # as kernel.sample.sample does on the file
        lo, hi = self.boxes(category)
        names = self.design_names
        if len(lo) == 0:
            raise UsageError(f"{self._label()}: no {category} boxes to sample from")
        designs, box = draw(lo, hi, how, per_box, grid, seed)
        tol = parse_tolerance(tolerance, names, self.meta["epsilon"])
        drawn = len(designs)
        if tol is not None:
            keep = tolerance_inside(designs, tol, lo, hi)
            designs, box = designs[keep], box[keep]
        info = {"results": None if self.path is None else str(self.path), "architecture": self.meta.get("architecture"),
                "source_sha256": self.meta.get("source_sha256"), "category": category, "how": how,
                "per_box": per_box if how == "random" else None, "grid": grid if how == "grid" else None,
                "seed": seed if how == "random" else None,
                "tolerance": None if tol is None else dict(zip(names, tol.tolist())), "drawn": drawn,
                "kept": len(designs), "design_names": names}
        from .units import declared, of

        units = declared(names, of(self.meta))
        if units:  # (as kernel.sample.sample records them)
            info["units"] = units
        samples = Samples(designs, box, names, info)
        if out is not None:
            samples.save(out, results=self, overwrite=True)
        return samples

    def select(self, samples=None, *, how: str = "centres", per_box: int = 1, seed: int = 0, tolerance=None,
               fraction: float = 0.1, show: int = 5, out=None, force: bool = False, arch=None,
               certified: bool = True, cache_dir=None, cflags=None, **unknown) -> "Selection":
        """The designs ranked on the architecture's criteria: `ivdesign select` (section 7 of the paper).
        samples: a Samples, an (n, n_design) array, or a CSV of `ivdesign sample` (default: sampled now
        with how, per_box, seed, tolerance). out=PATH also writes its CSV table. show: the rows a table of
        Selection.text() shows. certified: rank by each criterion's certified worst case over the design's
        tolerance box (tolerance, default epsilon / 2) and the check points (certified_criteria; the
        modules built or taken from cache_dir), else by the values at the designs."""
        _unknown("select", unknown, ("samples", "how", "per_box", "seed", "tolerance", "fraction", "show", "out",
                                     "force", "arch", "certified", "cache_dir", "cflags"))
        certified = _flag("certified", certified)
        fraction = _real("fraction", fraction, False)
        show = _whole("show", show, False)
        force = _flag("force", force)
        out = _path("out", out)
        if out is not None:
            from .commands.common import check_writable

            check_writable(Path(out), "table")
        architecture = self.architecture(arch)
        if out is not None:
            from .commands.outputs import refuse_existing

            refuse_existing(Path(out), "table", force)
        names = architecture.design_names
        csv = None
        if samples is None:
            designs = self.sample(how=how, per_box=per_box, seed=seed, tolerance=tolerance).designs
        elif isinstance(samples, Samples):
            designs = samples.designs
        elif isinstance(samples, (str, os.PathLike)):
            from .commands.outputs import samples_mismatch
            from .designs import read_designs

            csv = os.fspath(samples)
            designs = read_designs(csv, names)
            mismatch = samples_mismatch(Path(csv), self.path) if self.path else None
            if mismatch and not force:
                raise UsageError(f"{mismatch}: sample {self.path} again, or give force=True to rank these designs "
                                 "anyway")
            if mismatch:
                print(f"ivdesign select: warning: {mismatch}; ranking its designs anyway (force=True)", file=sys.stderr)
        else:
            designs = _designs_array("samples", samples, names)
        bounds = None
        if certified:
            from kernel.sample import parse_tolerance

            half = parse_tolerance(tolerance or "default", names, self.meta["epsilon"])
            bounds = certified_criteria(architecture, designs, half, cache_dir=_path("cache_dir", cache_dir),
                                        cflags=_text("cflags", cflags, " "))
        selection = rank(architecture, designs, fraction, label=self._label(),
                         source=self.path.name if self.path else self._label(), certified=bounds)
        selection.show = show
        if out is not None:
            selection.save(out, record=self._record(), samples=csv, seed=None if samples is not None else seed,
                           overwrite=True)
        return selection

    def verify(self, design=None, designs=None, *, limit: int | None = None, varpi: float | None = None,
               require=None, form: str = DEFAULT_FORM, cache_dir=None, cflags=None, arch=None,
               budget: int | None = None, **unknown) -> "Verification":
        """`ivdesign verify` with the architecture of these results (or `arch`, if its file moved): see
        ivdesign.verify."""
        _unknown("verify", unknown, ("design", "designs", "limit", "varpi", "require", "form", "cache_dir",
                                     "cflags", "arch", "budget"))
        architecture = self.architecture(arch)
        return verify(architecture, design, designs, limit=limit, varpi=varpi, require=require, form=form,
                      cache_dir=cache_dir, cflags=cflags, budget=budget)

    def report(self, path=None, *, pair=None, grid: int = 40, design=None, force: bool = False, arch=None,
               **unknown) -> Path:
        """One self-contained HTML report: `ivdesign report` (default path: the results file's, with .html).
        pair: 'A:B,...' or a list of (A, B); design: the design to draw ('NAME=V,...' or a dict). An
        existing file is refused unless force=True. Returns the path."""
        from .commands.report import make_report

        _unknown("report", unknown, ("path", "pair", "grid", "design", "force", "arch"))
        path = _path("path", path)
        if path is None:
            if self.path is None:
                raise UsageError("report: give the HTML file's path (these results were not saved)")
            path = self.path.with_suffix(".html")
        if isinstance(pair, (list, tuple)):
            pair = ",".join(p if isinstance(p, str) else ":".join(p) for p in pair)
        make_report(Path(path), self.arrays, self.meta, pair=_text("pair", pair), grid=_whole("grid", grid, False),
                    design=_assignments("design", design), force=_flag("force", force),
                    architecture=lambda: self.architecture(arch),
                    source=lambda: self._record() if self.path else None, named=arch is not None)
        return Path(path)


def _designs_array(option: str, value, names: list[str]) -> np.ndarray:
    """An (n, len(names)) array of designs from an array, a list of rows, or a list of {name: value}."""
    if isinstance(value, dict):
        value = [value]
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, dict) for v in value):
        rows = []
        for v in value:
            missing = [n for n in names if n not in v]
            extra = [k for k in v if k not in names]
            if missing or extra:
                raise UsageError(f"{option}: " + (f"no value for {', '.join(missing)}" if missing else
                                                  f"{', '.join(extra)} is not a design parameter")
                                 + f" (parameters: {', '.join(names)})")
            rows.append([v[n] for n in names])
        value = rows
    try:
        out = np.atleast_2d(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError):
        raise UsageError(f"{option}: give an array of designs, one row of {len(names)} values each "
                         f"({', '.join(names)})") from None
    if out.ndim != 2 or out.shape[1] != len(names):
        raise UsageError(f"{option}: designs of {len(names)} values each ({', '.join(names)}), not shape "
                         f"{np.shape(value)}")
    if not np.all(np.isfinite(out)):
        raise UsageError(f"{option}: a design value is not a finite number")
    return out


# -- samples ------------------------------------------------------------------------------------------
@dataclass
class Samples:
    """Designs sampled from a results file: `designs` (n, n_design) in the order of `names`, the index of
    the box each comes from (`box`), and what was done (`info`, recorded in the CSV's first line)."""

    designs: np.ndarray
    box: np.ndarray
    names: list[str]
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.designs)

    def __array__(self, dtype=None, copy=None):
        return self.designs if dtype is None else self.designs.astype(dtype)

    def save(self, path, *, results: Results | None = None, overwrite: bool = False) -> Path:
        """The CSV of `ivdesign sample` (a '#' line with `info`, the header, one design per row)."""
        from generator import __version__

        from .commands.outputs import check_new
        from .designs import write_csv

        path = Path(_path("path", path))
        check_new(path, "samples", _flag("overwrite", overwrite))
        info = dict(self.info)
        if results is not None:
            info.update(results._record())
        info.update(ivdesign=__version__)
        return write_csv(path, info, self.names + ["box"], ([*row, int(b)] for row, b in zip(self.designs, self.box)),
                         command="sample")


# -- which --------------------------------------------------------------------------------------------
@dataclass
class Location:
    """Where a design is in a paving (`ivdesign which`): `boxes`, a list of (category, row, lo, hi, witness
    pose box or None) of the boxes holding it; `inside` (the allowed box); `robust`: whether its tolerance box
    (+- `tolerance`) lies inside the union of the feasible boxes (None without feasible boxes)."""

    design: np.ndarray
    names: list
    pose_names: list
    boxes: list
    inside: bool
    robust: bool | None
    tolerance: np.ndarray
    requirements: list
    poses: str
    source: str
    fails: dict = field(default_factory=dict)  # infeasible box row -> what the design fails at its witness
    error_names: list = field(default_factory=list)
    delta_x: list = field(default_factory=list)
    units: dict = field(default_factory=dict)  # {parameter: unit} the results record (shown, not converted)

    def accuracy_line(self, acc: dict) -> str | None:
        """What a results file records that the accuracy test proved at an infeasible box's witness."""
        k = int(acc["error"])
        if k >= 0:
            from .units import after

            name = self.error_names[k] if k < len(self.error_names) else f"coordinate {k}"
            units = self.units
            bound = f" > Delta X = {after(f'{self.delta_x[k]:.6g}', name, units)}" if k < len(self.delta_x) else ""
            signs = "".join("+" if v > 0 else "-" if v < 0 else "0" for v in acc["signs"])
            return (f"    the accuracy requirement fails there: the pose error in {name} is at least "
                    f"{after(format(acc['error_lo'], '.9g'), name, units)}{bound} (sensor errors {signs} Delta rho)")
        return {-2: "    the accuracy requirement fails there, proved part by part of the box",
                -3: "    the accuracy requirement fails there: J^-1 is undefined (a leg cannot be assembled)"}.get(k)

    def lines(self) -> list[str]:
        from .units import after

        units = self.units
        fmt = (lambda names, a, b: ", ".join(after(f"{n} [{x:.6g}, {y:.6g}]", n, units)
                                             for n, x, y in zip(names, a, b)))
        where = {"box": "every pose of the workspace box", "points": "every check point",
                 "segments": "every pose of the check segments"}.get(self.poses, "every pose of the run")
        out = ["ivdesign which: " + ", ".join(f"{n}={after(f'{v:.6g}', n, units)}"
                                              for n, v in zip(self.names, self.design)) + f" in {self.source}"]
        if not self.inside:
            out.append("  outside the allowed box: no box of the paving holds it")
        what = {"feasible": f"proved to meet {', '.join(self.requirements) or 'every requirement'} at {where}, "
                            "at every design of the box",
                "neglected": "undecided: narrower than epsilon (check the design itself with ivdesign verify)",
                "pending": "not decided yet: the run stopped before (continue it with --resume)"}
        for c, i, lo, hi, witness in self.boxes:
            out.append(f"  {c} box {i}: {fmt(self.names, lo, hi)}")
            if c == "infeasible":
                if witness is not None and np.all(np.isfinite(witness[0])):
                    pose = (", at every pose of " + fmt(self.pose_names, *witness[:2])) if self.pose_names else ""
                    out.append(f"    every design of the box fails a requirement{pose}")
                    line = self.accuracy_line(witness[2]) if len(witness) > 2 else None
                    if line:
                        out.append(line)
                    if self.fails.get(i):
                        out.append(f"    this design there fails: {self.fails[i]}")
                else:
                    out.append("    every design of the box fails a requirement (on the design alone, or at every pose)")
            else:
                out.append(f"    {what[c]}")
        if self.robust is not None:
            tol = ", ".join(f"{n} {after(f'{t:.4g}', n, units)}" for n, t in zip(self.names, self.tolerance))
            out.append(f"  its tolerance box (+- {tol}) {'lies' if self.robust else 'does not lie'} inside the "
                       "feasible boxes")
        return out

    def __str__(self) -> str:
        return "\n".join(self.lines())


# -- selection ----------------------------------------------------------------------------------------
@dataclass
class Selection:
    """Designs ranked on the criteria of an architecture (section 7 of the paper), as `ivdesign select`
    shows them: for criterion k, values[:, k] and ranks[:, k] (0: the best); `top` the designs in the top
    `fraction` of every sorted list, `smallest_fraction` the smallest fraction for which one exists
    (`best`: those designs), `pareto` the Pareto-optimal designs (all indices into `designs`)."""

    designs: np.ndarray
    names: list[str]
    criteria: list[str]
    directions: list[str]
    values: np.ndarray
    ranks: np.ndarray
    fraction: float
    top: np.ndarray
    smallest_fraction: float
    best: np.ndarray
    pareto: np.ndarray
    architecture: str = ""
    source: str = ""          # what the designs were chosen from (a results file's name)
    show: int = 5
    # certified ranking (kernel/criteria.py): `values` are then each criterion's certified worst case over
    # the design's tolerance box (+- `tolerance`) and the check points, `point_values` the values at the
    # design itself, `errors` the certified worst pose error per error coordinate (None: not certified)
    point_values: np.ndarray | None = None
    tolerance: np.ndarray | None = None
    errors: np.ndarray | None = None
    error_names: list = field(default_factory=list)
    units: dict = field(default_factory=dict)  # {parameter or criterion: unit} the architecture declares

    @property
    def certified(self) -> bool:
        return self.point_values is not None

    def row(self, i: int) -> str:
        designs = ", ".join(f"{n}={x:.5g}" for n, x in zip(self.names, self.designs[i]))
        if not self.certified:
            return designs + " | " + ", ".join(f"{c}={v:.5g}" for c, v in zip(self.criteria, self.values[i]))
        return designs + " | " + ", ".join(
            f"{c}{'<=' if d == 'min' else '>='}{v:.5g} ({p:.5g})"
            for c, d, v, p in zip(self.criteria, self.directions, self.values[i], self.point_values[i]))

    def lines(self, show: int | None = None) -> list[str]:
        """The text `ivdesign select` prints (without the table's path), `show` rows a table."""
        show = self.show if show is None else show
        from .units import after

        out = [f"ivdesign select: {len(self.designs):,} designs of {self.source}, criteria "
               + ", ".join(f"{c} ({d}" + (f", in {self.units[c]})" if self.units.get(c) else ")")
                           for c, d in zip(self.criteria, self.directions))]
        if self.certified:
            tol = ", ".join(f"{n} {after(f'{t:.4g}', n, self.units)}" for n, t in zip(self.names, self.tolerance))
            out.append(f"  ranked by the certified worst case of each criterion over the design's tolerance box "
                       f"(+- {tol}) and the check points (<= a bound for a criterion to minimise, >= for one to "
                       f"maximise), the value at the design in ()")
        else:
            out.append("  ranked by the values at the designs (point evaluations, not certified bounds)")
        for k, c in enumerate(self.criteria):
            out.append(f"  best by {c}:")
            out += [f"    {self.row(i)}" for i in np.argsort(self.ranks[:, k])[:show]]
        out.append(f"  in the top {self.fraction:.0%} of every list: {len(self.top):,} designs")
        out += [f"    {self.row(i)}" for i in self.top[:show]]
        out.append(f"  smallest fraction with a design in every list's top: {self.smallest_fraction:.2%} "
                   f"({len(self.best)} design(s))")
        out += [f"    {self.row(i)}" for i in self.best[:show]]
        out.append(f"  Pareto-optimal: {len(self.pareto):,} designs")
        out += [f"    {self.row(i)}" for i in self.pareto[:show]]
        return out

    def text(self, show: int | None = None) -> str:
        return "\n".join(self.lines(show))

    def __str__(self) -> str:
        return self.text()

    def __repr__(self) -> str:
        return (f"<ivdesign Selection of {len(self.designs):,} designs on {', '.join(self.criteria)}: "
                f"{len(self.pareto):,} Pareto-optimal>")

    def save(self, path, *, record: dict | None = None, samples: str | None = None, seed: int | None = 0,
             overwrite: bool = False) -> Path:
        """The CSV table of `ivdesign select`: every design, its criteria, ranks, in_top and pareto.
        `record`: what it records of the results file (outputs.results_record); `samples`: the CSV the
        designs came from; `seed`: the seed they were sampled with (None for a CSV)."""
        from generator import __version__

        from .commands.outputs import check_new, file_sha256
        from .designs import write_csv

        path = Path(_path("path", path))
        check_new(path, "table", _flag("overwrite", overwrite))
        info = {**(record or {"results": None}), "architecture": self.architecture,
                "criteria": dict(zip(self.criteria, self.directions)), "fraction": self.fraction,
                "smallest_fraction": self.smallest_fraction, "ivdesign": __version__, "samples": samples,
                "samples_sha256": file_sha256(Path(samples)) if samples else None, "seed": seed,
                "units": self.units or None}
        n = len(self.designs)
        in_top = np.zeros(n, dtype=bool)
        in_top[self.top] = True
        on_front = np.zeros(n, dtype=bool)
        on_front[self.pareto] = True
        if self.certified:
            info["certified"] = {"tolerance": dict(zip(self.names, self.tolerance.tolist())),
                                 "values": "each criterion's certified worst case over the tolerance box and the "
                                           "check points; <criterion>_point: its value at the design; "
                                           "error_<coordinate>: the certified worst pose error"}
        extra = ([f"{c}_point" for c in self.criteria] + [f"error_{e}" for e in self.error_names]
                 if self.certified else [])
        header = self.names + self.criteria + extra + [f"rank_{c}" for c in self.criteria] + ["in_top", "pareto"]

        def more(i):
            if not self.certified:
                return []
            return [*self.point_values[i], *(self.errors[i] if self.errors is not None else [])]
        rows = ([*self.designs[i], *self.values[i], *more(i), *self.ranks[i], in_top[i], on_front[i]]
                for i in range(n))
        return write_csv(path, info, header, rows, command="select")


def certified_criteria(arch, designs: np.ndarray, tolerance=None, *, cache_dir=None, cflags=None):
    """Each design's criteria as certified bounds (kernel/criteria.py) over its tolerance box (the design +-
    `tolerance`, one half-width per design parameter; None: epsilon / 2) and the check points: the file's
    criteria by their own generated interval code (generator.model.criteria.criteria_architecture), conditioning
    and pose_error from the architecture's module (built or taken from the cache as `solve` does)."""
    from generator import compile_architecture
    from generator.build.cache import cache_folder
    from generator.model.criteria import criteria_architecture
    from generator.pipeline import obtain_module
    from kernel.criteria import certify

    designs = _designs_array("designs", designs, arch.design_names)
    half = (np.array([p.epsilon for p in arch.design]) / 2 if tolerance is None
            else np.asarray(tolerance, dtype=np.float64).reshape(-1))
    if half.shape != (len(arch.design),) or not np.all(np.isfinite(half) & (half >= 0)):
        raise UsageError(f"tolerance: one half-width >= 0 per design parameter ({', '.join(arch.design_names)})")
    flags = tuple(cflags.split()) if isinstance(cflags, str) else tuple(cflags or ())
    aux = criteria_architecture(arch)
    crit_module = None if aux is None else compile_architecture(aux, cache_dir=cache_folder(cache_dir),
                                                                 extra_cflags=flags)
    built_in, module, bounds = (), None, None
    if arch.inverse_jacobian_matrix() is not None and arch.checkpoints:
        if arch.file is None:
            raise UsageError(f"{arch.name}: certified conditioning and pose error need the architecture's file")
        module = obtain_module(arch.file, DEFAULT_FORM, extra_cflags=flags, cache_dir=cache_dir).module
        built_in = ("conditioning",) + (("pose_error",) if arch.accuracy is not None else ())
        bounds = module.accuracy_bounds() if arch.accuracy is not None else None
    points = np.array([[(a + b) / 2 for a, b in zip(c.lo, c.hi)] for c in arch.checkpoints]).reshape(-1, len(arch.pose))
    criteria = [(c.name, c.direction, c.pose_dependent) for c in arch.criteria if c.expr.free_symbols]
    jinv = arch.inverse_jacobian_matrix()
    reads = None if jinv is None else np.array([p.symbol in jinv.free_symbols for p in arch.design])
    return certify(designs, half, points, criteria, criteria_module=crit_module, accuracy_module=module,
                   bounds=bounds, built_in=built_in, reads=reads)


def rank(arch, designs: np.ndarray, fraction: float = 0.1, *, label: str = "designs", source: str = "",
         certified=None) -> Selection:
    """The designs (rows) ranked on the criteria of `arch` (a loaded Architecture): what `ivdesign select`
    computes. `label` names the designs' origin in errors, `source` in the text. certified: the designs'
    certified_criteria(), to rank by their certified worst cases (the point values are kept beside them);
    None ranks by the point values."""
    from generator.model.criteria import evaluate
    from kernel import ranking

    designs = _designs_array("designs", designs, arch.design_names)
    if len(designs) == 0:
        raise UsageError(f"{label}: no designs to choose from")
    crit = evaluate(arch, designs)
    if not crit:
        raise UsageError(f"{arch.name}: declares no criteria (criteria={{name: (expression, 'min' or 'max')}} in "
                         "the architecture file)")
    cnames = list(crit)
    points = np.column_stack([crit[c][0] for c in cnames])
    dirs = [crit[c][1] for c in cnames]
    if certified is not None:
        if len(certified.half_width) != len(arch.design) or any(
                len(v) != len(designs) for v in certified.worst.values()):
            raise UsageError("certified: the certified criteria of other designs")
        # (a criterion without bounds -- a constant one, or conditioning without check points -- keeps its value)
        values = np.column_stack([certified.worst.get(c, crit[c][0]) for c in cnames])
    else:
        values = points
    if not 0 < fraction <= 1:
        raise UsageError(f"--fraction must be in (0, 1], not {fraction}")
    top = ranking.top_intersection(values, dirs, fraction)
    f_min, best = ranking.smallest_fraction(values, dirs)
    out = Selection(designs, list(arch.design_names), cnames, dirs, values, ranking.ranks(values, dirs), fraction,
                    np.asarray(top), f_min, np.asarray(best), np.asarray(ranking.pareto(values, dirs)), arch.name,
                    source, units=dict(arch.units))
    if certified is not None:
        out.point_values, out.tolerance = points, certified.half_width
        out.errors, out.error_names = certified.errors, list(certified.error_names) if certified.errors is not None \
            else []
    return out


# -- verify -------------------------------------------------------------------------------------------
@dataclass
class Verification:
    """The verdicts of `ivdesign verify`, one per design (kernel.verify.Verdict: status certified,
    violated (with a pose box where it fails, pose_lo/pose_hi) or undecided)."""

    architecture: str
    names: list[str]
    pose_names: list[str]
    verdicts: list
    error_names: list = field(default_factory=list)
    budget: int | None = None        # the pose-box evaluations allowed per design (None: the default)
    units: dict = field(default_factory=dict)  # {parameter: unit} the file declares (shown, not converted)

    @property
    def counts(self) -> dict[str, int]:
        return {s: sum(v.status == s for v in self.verdicts) for s in ("certified", "violated", "undecided")}

    @property
    def certified(self) -> bool:
        """Whether every design is certified (the command's exit status 0)."""
        return all(v.status == "certified" for v in self.verdicts)

    @property
    def statuses(self) -> list[str]:
        return [v.status for v in self.verdicts]

    def lines(self) -> list[str]:
        """The text `ivdesign verify` prints."""
        from .units import after

        units = self.units
        out = [f"ivdesign verify: {self.architecture}, {len(self.verdicts)} design(s) over the whole workspace box"]
        for v in self.verdicts:
            text = ", ".join(f"{n}={after(f'{x:.6g}', n, units)}" for n, x in zip(self.names, v.design))
            line = f"  {v.status:9s} {text}  (varpi {_fraction(v.varpi)}{_UNDECIDED.get(v.why, '')})"
            if v.status == "violated" and v.pose_lo is None:
                line += "\n            " + v.reason
            elif v.status == "violated":
                line += "\n            at every pose of " + ", ".join(
                    after(f"{n} [{a:.6g}, {b:.6g}]", n, units) for n, a, b in zip(self.pose_names, v.pose_lo, v.pose_hi))
                if v.fails:
                    line += "\n            fails: " + v.fails
            if v.worst_error_hi is not None:
                line += "\n            worst pose error over the workspace (certified bounds): " + ", ".join(
                    after(f"{n} {a:.4g} to {b:.4g}", n, units)
                    for n, a, b in zip(self.error_names, v.worst_error_lo, v.worst_error_hi))
            out.append(line)
        out.append("  " + ", ".join(f"{c} {n}" for c, n in self.counts.items()))
        hint = self.hint()
        if hint:
            out.append("  " + hint)
        return out

    def hint(self) -> str:
        """What to try for the designs left undecided ('' when none is): a larger budget for those that
        spent theirs; nothing for those that nothing finer decides."""
        from kernel.verify import DEFAULT_BUDGET

        spent = [v for v in self.verdicts if v.status == "undecided" and v.why == "budget"]
        stuck = [v for v in self.verdicts if v.status == "undecided" and v.why != "budget"]
        parts = []
        if spent:
            budget = self.budget or DEFAULT_BUDGET
            parts.append(f"{len(spent)} undecided with the budget spent ({budget:,} pose-box evaluations per design, "
                         f"down to varpi {_fraction(min(v.varpi for v in spent))}): try --budget {10 * budget}")
        if stuck:
            parts.append(f"{len(stuck)} undecided however fine the pose boxes (on a requirement's border to "
                         "round-off): no --varpi or --budget decides it")
        return "; ".join(parts)

    def __str__(self) -> str:
        return "\n".join(self.lines())

    def __repr__(self) -> str:
        return f"<ivdesign Verification of {len(self.verdicts)} design(s): " + ", ".join(
            f"{c} {n}" for c, n in self.counts.items()) + ">"


_UNDECIDED = {"budget": ", budget spent", "finest": ", the finest verify tries",
              "point": "; undecided at a check point or on the design alone"}


def _fraction(f: float) -> str:
    """A pose threshold: 1/N when it is one with N below a million (the default 1/8 halved), else %.3g."""
    n = 1 / f if f > 0 else math.inf
    return f"1/{round(n)}" if n < 1e6 and abs(n - round(n)) < 1e-9 * n else f"{f:.3g}"


def run_verify(args: argparse.Namespace) -> Verification:
    """`ivdesign verify` with the options of the command (an argparse Namespace: file, design 'NAME=V,...',
    designs a CSV path or an (n, n_design) array, limit, varpi, require, form, cache_dir, cflags)."""
    from kernel.verify import check_options, verify as verify_designs

    from .commands.common import compiled_module, parse_point, refuse_other_kind
    from .commands.outputs import stale_samples
    from .designs import read_designs

    def given(x) -> bool:
        return bool(x) if x is None or isinstance(x, str) else True

    if given(args.design) == given(args.designs):
        raise UsageError("give the designs to verify: --design NAME=V,... or --designs CSV")
    budget = getattr(args, "budget", None)
    check_options(args.varpi, budget)  # (before the module is built: a bad option says so at once)
    if isinstance(args.designs, (str, os.PathLike)):
        refuse_other_kind(args.designs, "designs", "--designs")
    _, module, _ = compiled_module(args)
    names = module.design_names
    if args.design:
        designs = np.array([parse_point(args.design, module.meta["design"])])
    else:
        if isinstance(args.designs, (str, os.PathLike)):
            designs = read_designs(args.designs, names)
            stale = stale_samples(Path(args.designs))
            if stale:  # (the designs are what verify needs: they are verified as they are)
                print(f"ivdesign verify: warning: {stale}; verifying its designs as they are", file=sys.stderr)
            if len(designs) == 0:
                raise UsageError(f"{args.designs}: no designs under its header")
        else:  # (from Python: an array, a Samples, rows or dicts)
            designs = _designs_array("designs", getattr(args.designs, "designs", args.designs), names)
            if len(designs) == 0:
                raise UsageError("designs: no designs to verify")
        if args.limit is not None:
            designs = designs[:args.limit]
    verdicts = verify_designs(module, designs, varpi=args.varpi, require=args.require, budget=budget)
    return Verification(module.meta["name"], names, module.pose_names, verdicts, list(module.error_names), budget,
                        dict(module.meta.get("units") or {}))


def verify(arch, design=None, designs=None, *, limit: int | None = None, varpi: float | None = None, require=None,
           form: str = DEFAULT_FORM, cache_dir=None, cflags=None, budget: int | None = None,
           **unknown) -> Verification:
    """`ivdesign verify`: each design (a design box of zero width) solved on the whole workspace box, the
    pose box bisected down to varpi (the starting width), then refined with varpi halved while the design is
    undecided, within `budget` pose-box evaluations per design: certified, violated or undecided. design:
    one design ('NAME=V,...', a dict with a value for every design parameter, or a row of values); designs:
    an (n, n_design) array, a Samples, a list of dicts, or a CSV (e.g. of `ivdesign sample`); limit: only
    the first N."""
    _unknown("verify", unknown, ("design", "designs", "limit", "varpi", "require", "form", "cache_dir", "cflags",
                                 "budget"))
    if (design is None) == (designs is None):
        raise UsageError("verify: give the designs to verify: design=NAME=V,... (or a dict) or designs=ARRAY "
                         "(or a CSV)")
    file = _architecture_file(arch)
    if design is not None and not isinstance(design, (str, dict)):  # a row of values
        if np.ndim(design) > 1 and len(design) != 1:
            raise UsageError("design: one design; give several with designs=")
        designs, design = [np.ravel(design)] if np.ndim(design) else design, None
    args = argparse.Namespace(file=file, design=_assignments("design", design),
                              designs=_path("designs", designs) if isinstance(designs, (str, os.PathLike)) else designs,
                              limit=_whole("limit", limit), varpi=_real("varpi", varpi), budget=_whole("budget", budget),
                              require=_text("require", require, ","), form=_text("form", form),
                              cache_dir=_path("cache_dir", cache_dir), cflags=_text("cflags", cflags, " "))
    return run_verify(args)
