"""The `ivdesign` command line: the last stage of the pipeline.

    sympy file -> generator (gen) -> compiled module -> evaluation (eval) / kernel

A user's mistake (a bad architecture file, a bad option, no compiler, a compiler error) prints one
clear message and exits with status 2; nothing is overwritten. A traceback means a bug of ours.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from generator import __version__
from generator.errors import IvdesignError

DESCRIPTION = """\
ivdesign certifies the designs of parallel robots with interval analysis (Hao & Merlet 2005).

An architecture file describes a mechanism with sympy: design parameters with their allowed ranges,
pose parameters with the workspace, and constraints g(P, Q) <= 0. `ivdesign gen` turns it into
specialised C code that computes guaranteed enclosures of every constraint over boxes of designs and
poses, and compiles it. FILE is a path to an architecture file or the name of a bundled one (see
`ivdesign list`). Architecture files are Python and run when loaded: use only files you trust.
"""

EPILOG = """\
examples:
  ivdesign list
  ivdesign gen active_wrist                      # writes build/active_wrist/active_wrist.c
  ivdesign gen my_robot.py --build-dir out/
  ivdesign eval active_wrist --design 'R=520:530,l=800:810' --pose 'x=-10:10,phi1=-1deg:1deg'
  ivdesign solve active_wrist --poses segments   # feasible design boxes, results/active_wrist-segments.npz

environment:
  IVDESIGN_CACHE_DIR   where compiled modules are cached (default ~/.cache/ivdesign)
  IVDESIGN_CFLAGS      extra C compiler flags, e.g. -march=native
  CC                   the C compiler (default: cc or gcc on PATH)
"""


class UsageError(IvdesignError):
    """A bad command-line value."""


# -- helpers ---------------------------------------------------------------------------------------
def _number(text: str, item: str) -> float:
    text = text.strip()
    scale = 1.0
    if text.endswith("deg"):
        text, scale = text[:-3], math.pi / 180
    try:
        value = float(text) * scale
    except ValueError:
        raise UsageError(f"{item}: {text!r} is not a number (write 12.5, 1e3 or 15deg)") from None
    if not math.isfinite(value):
        raise UsageError(f"{item}: {text!r} is not finite")
    return value


def parse_box(spec: str | None, params: list[dict], option: str) -> tuple[list[float], list[float]]:
    """NAME=LO:HI (or NAME=VALUE) items separated by commas; unnamed parameters take their full range."""
    lo = [p["lo"] for p in params]
    hi = [p["hi"] for p in params]
    if not spec:
        return lo, hi
    names = [p["name"] for p in params]
    for item in spec.split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise UsageError(f"{option}: {item!r} should read NAME=LO:HI or NAME=VALUE")
        name, value = (s.strip() for s in item.split("=", 1))
        if name not in names:
            raise UsageError(f"{option}: {name!r} is not a parameter here (parameters: {', '.join(names)})")
        k = names.index(name)
        if ":" in value:
            a, b = value.split(":", 1)
            lo[k], hi[k] = _number(a, f"{option} {name}"), _number(b, f"{option} {name}")
        else:
            lo[k] = hi[k] = _number(value, f"{option} {name}")
        if lo[k] > hi[k]:
            raise UsageError(f"{option} {name}: reversed range {lo[k]:g} > {hi[k]:g}")
    return lo, hi


def _say(quiet: bool, text: str = "") -> None:
    if not quiet:
        print(text)


def _shown(path: Path) -> str:
    """A path relative to the current folder when it lies below it, else absolute."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if rel.startswith("..") else rel


# -- commands -----------------------------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    from generator.loader import bundled_architectures

    for name, path in bundled_architectures().items():
        print(f"{name:20s} {path}")
    return 0


def _obtain(args: argparse.Namespace, regenerate: bool = False):
    """The compiled module of FILE in --form, by the one way every command obtains it (generator.pipeline):
    everything that can fail happens before anything is written."""
    from generator.pipeline import obtain_module

    cflags = args.cflags.split() if getattr(args, "cflags", None) else []
    return obtain_module(args.file, getattr(args, "form", None) or "natural", extra_cflags=cflags,
                         cache_dir=args.cache_dir, regenerate=regenerate)


def cmd_gen(args: argparse.Namespace) -> int:
    from generator import pipeline
    from generator.build import module_sources, write_sources

    start = time.perf_counter()
    got = _obtain(args, regenerate=args.regenerate)
    module = got.module
    meta = module.meta
    files = got.generated.files if got.generated is not None else module_sources(module)
    folder = Path(args.build_dir) if args.build_dir else Path("build") / meta["name"]
    paths = write_sources(files, folder)
    kinds = {}
    for c in meta["constraints"]:
        kinds[c["kind"]] = kinds.get(c["kind"], 0) + 1
    q = args.quiet
    _say(q, f"ivdesign gen: {meta['name']} ({_shown(got.file)}), form {meta['form']}")
    _say(q, f"  parameters     {module.n_design} design ({', '.join(module.design_names)}), "
            f"{module.n_pose} pose ({', '.join(module.pose_names) or 'none'})")
    _say(q, f"  constraints    {module.n_constraints} ("
            + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) + ")")
    _say(q, f"  operations     {meta['operations']} after common-subexpression elimination"
            + (f" (and {meta['accuracy']['operations']} for J^-1)" if module.has_accuracy else ""))
    _say(q, f"  generated C    {_shown(paths[0])}  (and {len(files) - 1} more unit(s), with the fixed C)")
    _say(q, f"  module         {module.path}")
    _say(q, f"  cache          {pipeline.WAYS[got.way]}")
    for stage, label in (("load", "loading"), ("generate", "generation"), ("compile", "compilation")):
        if stage in got.seconds:
            _say(q, f"  {label:14s} {got.seconds[stage]:.2f} s")
    _say(q, f"  total          {time.perf_counter() - start:.2f} s")
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    import numpy as np

    from generator.module import SATISFIED, UNDECIDED, VIOLATED

    got = _obtain(args)
    module = got.module
    dlo, dhi = parse_box(args.design, module.meta["design"], "--design")
    qlo, qhi = parse_box(args.pose, module.meta["pose"], "--pose")
    ev = module.evaluate(np.array(dlo), np.array(dhi), np.array(qlo), np.array(qhi))
    words = {VIOLATED: "violated", UNDECIDED: "undecided", SATISFIED: "satisfied"}
    print(f"ivdesign eval: {module.meta['name']}, one (design box, pose box) pair, form {module.meta['form']} "
          f"(module {'cached' if module.cache_hit else 'built'})")
    print("  design box: " + ", ".join(f"{n} [{a:.6g}, {b:.6g}]" for n, a, b in zip(module.design_names, dlo, dhi)))
    if module.pose_names:
        print("  pose box:   " + ", ".join(f"{n} [{a:.6g}, {b:.6g}]" for n, a, b in zip(module.pose_names, qlo, qhi)))
    width = max(len(n) for n in module.constraint_names)
    print(f"  {'constraint':{width}s}  {'g lower':>14s}  {'g upper':>14s}  status (g <= 0)")
    for j, name in enumerate(module.constraint_names):
        lo, hi, status = ev.lo[0, j], ev.hi[0, j], int(ev.status[0, j])
        note = ""
        if status == VIOLATED and np.isnan(lo):
            note = " (undefined on the whole box: cannot be assembled)"
        elif status == UNDECIDED and hi <= 0:
            note = " (undefined on part of the box)"
        print(f"  {name:{width}s}  {lo:14.6g}  {hi:14.6g}  {words[status]}{note}")
    print(f"  pair: {words[int(ev.pair[0])]}")
    return 0


def _solve_module(args: argparse.Namespace):
    got = _obtain(args)
    return got.file, got.module, got.how


def _parse_delta_x(text):
    if text is None:
        return None
    out = {}
    for part in text.split(","):
        name, eq, value = part.partition("=")
        if not eq:
            raise UsageError(f"--delta-x wants NAME=VALUE,..., not {part!r}")
        out[name.strip()] = _positive(value, f"--delta-x {name.strip()}")
    return out


def _parse_delta_rho(text):
    if text is None:
        return None
    values = [_positive(v, "--delta-rho") for v in text.split(",")]
    return values[0] if len(values) == 1 else values


def _positive(text: str, what: str) -> float:
    v = _number(text, what)
    if not v > 0:
        raise UsageError(f"{what}: must be a positive number, not {text}")
    return v


def cmd_solve(args: argparse.Namespace) -> int:
    from kernel.poses import PoseSet
    from kernel.progress import Progress
    from kernel.session import Options, write_results
    from kernel.vpb import solve_valid

    start = time.perf_counter()
    path, module, how = _solve_module(args)
    name = module.meta["name"]
    if args.dask and args.scheduler:
        raise UsageError("--dask local starts a cluster, --scheduler joins one: give one of them")
    if args.resume and args.poses is not None:
        raise UsageError("--poses cannot be changed on --resume: the checkpoint carries its pose set")
    poses = args.poses or "box"
    out = Path(args.out) if args.out else Path("results") / f"{name}-{poses}.npz"
    checkpoint = Path(args.checkpoint) if args.checkpoint else out.with_name(
        out.name[:-4] + ".checkpoint.npz" if out.name.endswith(".npz") else out.name + ".checkpoint.npz")
    options = Options(poses=poses, eps_scale=args.eps_scale, varpi=args.varpi, time_limit=args.time_limit,
                      jobs=args.jobs if args.jobs is not None else (
                          (os.cpu_count() or 2) if args.dask == "local" else 1),
                      scheduler="local" if args.dask == "local" else args.scheduler,
                      require=args.require, accuracy_test=args.accuracy_test,
                      delta_x=_parse_delta_x(args.delta_x), delta_rho=_parse_delta_rho(args.delta_rho),
                      max_boxes=args.max_boxes, checkpoint=checkpoint, checkpoint_every=args.checkpoint_every,
                      resume=Path(args.resume) if args.resume else None,
                      refine=Path(args.refine) if args.refine else None,
                      source={"file": str(Path(path).resolve()), "name": name})
    if args.resume:
        out = Path(args.out) if args.out else out  # same default name
    with Progress(enabled=not args.quiet) as bar:
        outcome = solve_valid(module, options, args.vpb, progress=bar.update)
    written = write_results(outcome, out)
    m = outcome.meta
    if not args.quiet:
        total = m["apb_volume"]
        pose_text = PoseSet(m["poses"]["kind"], module.meta, None).describe_text()
        print(f"ivdesign solve: {name} on {pose_text}, epsilon x {m['eps_scale']:g}, form {module.meta['form']}")
        print(f"  module               {how}")
        if m["engine"] != "serial":
            print(f"  ran on               {m['engine']}")
        print(f"  requirements         {', '.join(m['requirements'])}"
              + (f" (valid boxes, {m['vpb']} way)" if len(m["requirements"]) > 1 else "")
              + (f"; accuracy test: {m['accuracy_test']}" if m.get("accuracy_test") else ""))
        for run in m.get("runs", []):
            v = run["volumes"]
            print(f"    {run['requirement']:18s} on {run['poses']}: {run['boxes_tested']:,} boxes tested, feasible "
                  f"{v['feasible'] / total:.1%}, neglected {v['neglected'] / total:.1%}, infeasible "
                  f"{v['infeasible'] / total:.1%} ({run['seconds']:.2f} s)")
        st = m["stats"]
        print(f"  design boxes tested  {st['boxes_tested']:,} ({st['pair_evaluations']:,} box-pair evaluations)")
        for c in ("feasible", "neglected", "infeasible", "pending"):
            v = m["volumes"][c]
            print(f"  {c:20s} {m['counts'][c]:,} boxes, volume {v:.6g} ({v / total:.1%} of the allowed box)")
        print(f"  seconds              {outcome.seconds:.2f} solving, {time.perf_counter() - start:.2f} in all")
        print(f"  results              {_shown(written)}")
    if not outcome.complete:
        print(f"ivdesign solve: stopped ({outcome.reason}); the pending work is in {_shown(checkpoint)}: "
              f"continue with --resume {_shown(checkpoint)}", file=sys.stderr)
        return 130 if outcome.reason == "interrupted" else 0
    return 0


def cmd_forms(args: argparse.Namespace) -> int:
    from generator import load_architecture
    from generator.tightness import SIZES, measure, plot, render_table

    arch = load_architecture(args.file)
    names = args.constraint or None
    for n in names or []:
        if n not in arch.constraint_names:
            raise UsageError(f"--constraint: {n!r} is not a constraint of {arch.name} "
                             f"({', '.join(arch.constraint_names)})")
    say = (lambda text: None) if args.quiet else (lambda text: print(f"  ... {text}", file=sys.stderr))
    table = measure(arch, names, args.form or None, boxes=args.boxes, seed=args.seed, cache_dir=args.cache_dir,
                    say=say)
    print(f"ivdesign forms: {arch.name}, {args.boxes} random boxes per size (seed {args.seed}), sizes "
          + ", ".join(f"{s:g}" for s in SIZES) + " of each range")
    print(render_table(table))
    if args.plot:
        for path in plot(table, args.plot):
            print(f"  plot {_shown(path)}")
    return 0


def cmd_sample(args: argparse.Namespace) -> int:
    import json

    from kernel.sample import sample

    results = Path(args.results)
    designs, box, info = sample(results, how=args.how, per_box=args.per_box, grid=args.grid, seed=args.seed,
                                tolerance=args.tolerance, category=args.category)
    out = Path(args.out) if args.out else results.with_name(results.stem + "-samples.csv")
    info["ivdesign"] = __version__
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "w") as f:
            f.write("# ivdesign sample " + json.dumps(info) + "\n")
            f.write(",".join(info["design_names"] + ["box"]) + "\n")
            for row, b in zip(designs, box):
                f.write(",".join(repr(float(v)) for v in row) + f",{int(b)}\n")
        os.replace(tmp, out)
    except OSError as exc:
        raise UsageError(f"{out}: cannot write the samples ({exc.strerror})") from None
    if not args.quiet:
        kept = f"{info['kept']:,} of {info['drawn']:,} designs"
        why = " (whole tolerance box inside the valid boxes)" if info["tolerance"] else ""
        print(f"ivdesign sample: {kept}{why} from the {args.category} boxes of {_shown(results)}")
        print(f"  samples  {_shown(out)}  (one design per row; angles in radians; loads with "
              "numpy.loadtxt(..., delimiter=',', skiprows=2))")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    import numpy as np

    from kernel.verify import verify

    if bool(args.design) == bool(args.designs):
        raise UsageError("give the designs to verify: --design NAME=V,... or --designs CSV")
    _, module, _ = _solve_module(args)
    names = module.design_names
    if args.design:
        lo, hi = parse_box(args.design, module.meta["design"], "--design")
        missing = [n for n, a, b in zip(names, lo, hi) if a != b]
        if missing:
            raise UsageError(f"--design: give one value for each parameter (missing or a range: {', '.join(missing)})")
        designs = np.array([lo])
    else:
        path = Path(args.designs)
        try:
            lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
        except OSError as exc:
            raise UsageError(f"{path}: cannot read the designs ({exc.strerror})") from None
        header = [h.strip() for h in lines[0].split(",")] if lines else []
        if any(n not in header for n in names):
            raise UsageError(f"{path}: the header must name the parameters {', '.join(names)}")
        cols = [header.index(n) for n in names]
        try:
            designs = np.array([[float(ln.split(",")[c]) for c in cols] for ln in lines[1:]]).reshape(-1, len(names))
        except (ValueError, IndexError):
            raise UsageError(f"{path}: a row is not a list of numbers under the header") from None
        if args.limit is not None:
            designs = designs[:args.limit]
    verdicts = verify(module, designs, varpi=args.varpi, require=args.require)
    pose_names = module.pose_names
    print(f"ivdesign verify: {module.meta['name']}, {len(verdicts)} design(s) over the whole workspace box")
    for v in verdicts:
        text = ", ".join(f"{n}={x:.6g}" for n, x in zip(names, v.design))
        line = f"  {v.status:9s} {text}"
        if v.status == "violated":
            line += "\n            at every pose of " + ", ".join(
                f"{n} [{a:.6g}, {b:.6g}]" for n, a, b in zip(pose_names, v.pose_lo, v.pose_hi))
        print(line)
    counts = {s: sum(v.status == s for v in verdicts) for s in ("certified", "violated", "undecided")}
    print("  " + ", ".join(f"{c} {n}" for c, n in counts.items()))
    return 0 if counts["violated"] == 0 and counts["undecided"] == 0 else 1


def _results_architecture(results: Path, meta: dict, arch_option: str | None):
    """The architecture a results file was made from: the file its meta records (or --arch), checked
    against the recorded source hash."""
    from generator import load_architecture
    from generator.locate import resolve, source_digest

    recorded = (meta.get("source") or {}).get("file")
    where = arch_option or recorded
    if not where:
        raise UsageError(f"{results}: records no architecture file; give it with --arch FILE")
    try:
        path = resolve(where)
    except IvdesignError:
        raise UsageError(f"{results}: its architecture file {where} is not there (moved?); give it with --arch FILE") from None
    if source_digest(path) != meta.get("source_sha256"):
        raise UsageError(f"{results}: the architecture file {path} changed since the run (its hash differs); "
                         "solve again, or give the original with --arch FILE")
    return load_architecture(str(path))


def cmd_select(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from generator.criteria import evaluate
    from kernel import ranking
    from kernel.paving import read_npz
    from kernel.sample import sample

    results = Path(args.results)
    _, meta = read_npz(results, "results file")
    arch = _results_architecture(results, meta, args.arch)
    names = arch.design_names
    if args.samples:
        data = np.loadtxt(args.samples, delimiter=",", skiprows=2, ndmin=2)
        designs = data[:, :len(names)]
    else:
        designs, _, _ = sample(results, how=args.how, per_box=args.per_box, seed=args.seed, tolerance=args.tolerance)
    if len(designs) == 0:
        raise UsageError(f"{results}: no designs to choose from")
    crit = evaluate(arch, designs)
    if not crit:
        raise UsageError(f"{arch.name}: declares no criteria (criteria={{name: (expression, 'min' or 'max')}} in "
                         "the architecture file)")
    cnames = list(crit)
    values = np.column_stack([crit[c][0] for c in cnames])
    dirs = [crit[c][1] for c in cnames]
    if not 0 < args.fraction <= 1:
        raise UsageError(f"--fraction must be in (0, 1], not {args.fraction}")
    top = ranking.top_intersection(values, dirs, args.fraction)
    f_min, best = ranking.smallest_fraction(values, dirs)
    front = ranking.pareto(values, dirs)
    rk = ranking.ranks(values, dirs)

    def row(i):
        return ", ".join(f"{n}={x:.5g}" for n, x in zip(names, designs[i])) + " | " + ", ".join(
            f"{c}={v:.5g}" for c, v in zip(cnames, values[i]))

    print(f"ivdesign select: {len(designs):,} designs of {results.name}, criteria "
          + ", ".join(f"{c} ({d})" for c, d in zip(cnames, dirs)))
    for k, c in enumerate(cnames):
        order = np.argsort(rk[:, k])[:args.show]
        print(f"  best by {c}:")
        for i in order:
            print(f"    {row(i)}")
    print(f"  in the top {args.fraction:.0%} of every list: {len(top):,} designs")
    for i in top[:args.show]:
        print(f"    {row(i)}")
    print(f"  smallest fraction with a design in every list's top: {f_min:.2%} ({len(best)} design(s))")
    for i in best[:args.show]:
        print(f"    {row(i)}")
    print(f"  Pareto-optimal: {len(front):,} designs")
    for i in front[:args.show]:
        print(f"    {row(i)}")
    out = Path(args.out) if args.out else results.with_name(results.stem + "-select.csv")
    info = {"results": str(results), "architecture": arch.name, "criteria": dict(zip(cnames, dirs)),
            "fraction": args.fraction, "smallest_fraction": f_min, "ivdesign": __version__,
            "samples": args.samples, "seed": None if args.samples else args.seed}
    in_top = np.zeros(len(designs), dtype=bool)
    in_top[top] = True
    on_front = np.zeros(len(designs), dtype=bool)
    on_front[front] = True
    with open(out, "w") as f:
        f.write("# ivdesign select " + json.dumps(info) + "\n")
        f.write(",".join(names + cnames + [f"rank_{c}" for c in cnames] + ["in_top", "pareto"]) + "\n")
        for i in range(len(designs)):
            f.write(",".join([repr(float(x)) for x in designs[i]] + [repr(float(v)) for v in values[i]]
                             + [str(int(r)) for r in rk[i]] + [str(int(in_top[i])), str(int(on_front[i]))]) + "\n")
    print(f"  table  {_shown(out)}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from kernel.paving import read_npz

    from .report import figures, parse_pairs, write_report

    results = Path(args.results)
    arrays, meta = read_npz(results, "results file")
    if meta.get("kind") != "ivdesign results":
        raise UsageError(f"{results}: not an ivdesign results file")
    try:
        pairs = parse_pairs(args.pair, list(meta["design_names"]))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    notes = []
    arch = None
    try:
        arch = _results_architecture(results, meta, args.arch)
    except UsageError as exc:
        notes.append(f"No criteria figure: {exc}")
    if arch is not None and not arch.criteria:
        notes.append("No criteria figure: the architecture declares no criteria.")
    design = None
    if args.design:
        if arch is None:
            raise UsageError("--design needs the architecture file (see --arch)")
        lo, hi = parse_box(args.design, [{"name": p.name, "lo": p.lo, "hi": p.hi} for p in arch.design], "--design")
        design = lo
    if arch is not None and arch.drawing is None:
        notes.append("No drawing of a design: the architecture declares no drawing= (named points and segments).")
    figs = figures(arrays, meta, pairs=pairs, max_boxes=args.max_boxes, arch=arch, design=design)
    out = Path(args.out) if args.out else results.with_suffix(".html")
    write_report(out, arrays, meta, figs, notes)
    print(f"ivdesign report: {len(figs)} figures in {_shown(out)}")
    for n in notes:
        print(f"  {n}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ivdesign", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"ivdesign {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("list", help="list the bundled architectures")
    p.set_defaults(func=cmd_list)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("file", metavar="FILE", help="architecture file, or the name of a bundled one")
        p.add_argument("--cache-dir", metavar="DIR", default=None,
                       help="cache of compiled modules (default: $IVDESIGN_CACHE_DIR or ~/.cache/ivdesign)")
        p.add_argument("--cflags", metavar="FLAGS", default=None,
                       help="extra C compiler flags, e.g. '-march=native' (also $IVDESIGN_CFLAGS)")

    p = sub.add_parser("gen", help="generate and compile the C interval code of an architecture",
                       description="Validate FILE, generate its C interval code, compile it (or reuse the "
                                   "cached module) and write the C where you can read it.")
    common(p)
    p.add_argument("--build-dir", metavar="DIR", default=None,
                   help="where to write the generated C (default: build/<name>/ under the current folder)")
    p.add_argument("--form", default="natural", metavar="FORM", help="how the constraints are enclosed (see solve)")
    p.add_argument("--regenerate", action="store_true",
                   help="generate the C again even when the cache has the module (after changing a file the "
                        "architecture file imports: the cache knows only the file's own bytes)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_gen)

    p = sub.add_parser("eval", help="enclose every constraint over one design box and one pose box",
                       description="Evaluate the guaranteed enclosure [lower, upper] of every constraint g "
                                   "(g <= 0 means satisfied) over one design box and one pose box.")
    common(p)
    p.add_argument("--design", metavar="BOX", default=None,
                   help="NAME=LO:HI or NAME=VALUE items separated by commas (angles in radians, or with "
                        "a 'deg' suffix); parameters left out take their whole allowed range")
    p.add_argument("--pose", metavar="BOX", default=None,
                   help="the pose box, written the same way; left-out parameters span the workspace")
    p.add_argument("--form", default="natural", metavar="FORM", help="how the constraints are enclosed (see solve)")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser(
        "solve", help="find the feasible design boxes (every design satisfies every constraint at every pose)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Bisect the allowed design box into boxes proved feasible (every design in them "
                    "satisfies every constraint at every pose of the pose set), boxes proved infeasible, "
                    "and neglected boxes (narrower than epsilon, undecided), as in section 4.2 of Hao & "
                    "Merlet (2005). Builds the compiled module when the cache lacks it.",
        epilog="pose sets:\n"
               "  box       the whole workspace box (the requirement itself; the slowest)\n"
               "  points    the architecture's check points\n"
               "  segments  the check segments joining every pair of check points (section 8)\n\n"
               "results: an .npz file (numpy.load, no pickle): feasible_lo, feasible_hi, neglected_lo, ...,\n"
               "design_names, and meta (JSON: architecture, epsilon, pose set, volumes, statistics).")
    common(p)
    p.add_argument("--poses", choices=["box", "points", "segments"], default=None,
                   help="the pose set (default: box)")
    p.add_argument("--eps-scale", type=float, default=1.0, metavar="K",
                   help="multiply every epsilon of the architecture by K (default 1)")
    p.add_argument("--form", default="natural", metavar="FORM",
                   help="how the constraints are enclosed: natural (as written, the default), centered "
                        "(mean-value form), monotone (monotonicity), best (all of them intersected), a "
                        "rewrite such as rationalized (see `ivdesign forms`), or REWRITE+best")
    p.add_argument("--varpi", type=float, default=None, metavar="F",
                   help="pose threshold as a fraction of each pose range (default 1/8 for box, 1/32 for "
                        "segments)")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="results file (default results/<name>-<poses>.npz)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help=f"processes to use (default 1; this machine has {os.cpu_count()} cores); the paving "
                        "is the same whatever N; with --dask local, the number of workers (default: "
                        "the number of cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (default: none, no "
                        "network); its workers need ivdesign installed")
    p.add_argument("--dask", choices=["local"], default=None,
                   help="'local': start a Dask cluster of local worker processes for this run")
    p.add_argument("--require", metavar="LIST", default=None,
                   help="the requirements to meet, comma-separated: constraint groups of the architecture "
                        "file (e.g. workspace) and, for files with actuators=, accuracy and singularity; "
                        "NAME@points checks one at the check points only (default: every constraint)")
    p.add_argument("--vpb", choices=["simultaneous", "sequential", "intersection"], default="simultaneous",
                   help="how several requirements are combined into valid boxes (section 6 of the paper): "
                        "all in one run (default), each run on the feasible boxes of the previous one, or "
                        "each on its own and the results intersected")
    p.add_argument("--accuracy-test", choices=["certified", "paper"], default="certified",
                   help="certified (default): proves the pose error bound through an enclosure of J; "
                        "paper: the paper's F_a (a necessary condition only)")
    p.add_argument("--delta-x", metavar="NAME=V,...", default=None,
                   help="pose error bounds per error coordinate (mm, rad), overriding the file's")
    p.add_argument("--delta-rho", metavar="V", default=None,
                   help="actuator sensor error bound (one number, or V1,V2,... per actuator)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="stop after S seconds, saving the pending work")
    p.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="stop after testing N design boxes, saving the pending work")
    p.add_argument("--checkpoint", metavar="FILE", default=None,
                   help="checkpoint file (default: the results path with .checkpoint.npz)")
    p.add_argument("--checkpoint-every", type=float, default=60.0, metavar="S",
                   help="write a checkpoint every S seconds (default 60)")
    p.add_argument("--resume", metavar="FILE", default=None, help="continue from a checkpoint")
    p.add_argument("--refine", metavar="PREVIOUS", default=None,
                   help="solve again only the neglected boxes of a previous results file, with epsilon "
                        "multiplied by --eps-scale")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser(
        "forms", help="compare rewritten forms of each constraint for tighter enclosures",
        description="For each constraint: its candidate forms (as written, rewrites such as expanded, factored, "
                    "Horner, trigonometric, rationalized square-root differences, the file's own forms, and the "
                    "derivative-based centered, monotone and best), each checked equivalent, and how much each "
                    "overestimates on random boxes of relative sizes 1, 1/4, 1/16, 1/64: enclosure width over an "
                    "inner estimate of the true range (median and worst). Use the tightest with solve --form.")
    common(p)
    p.add_argument("--constraint", action="append", metavar="NAME", help="only this constraint (repeatable)")
    p.add_argument("--form", action="append", metavar="FORM", help="only this form (repeatable)")
    p.add_argument("--boxes", type=int, default=20, metavar="N", help="random boxes per size (default 20)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--plot", metavar="DIR", default=None, help="write log-log plots (PNG) of the ratios into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_forms)

    p = sub.add_parser(
        "sample", help="draw designs from the valid boxes of a results file (CSV)",
        description="Designs from the feasible (valid) boxes of a results file of `ivdesign solve`: box centres, "
                    "random points (seeded) or a grid in each box. With --tolerance, only designs whose whole "
                    "tolerance box lies inside the union of the valid boxes (robust to manufacturing errors). "
                    "Writes a CSV: a '#' line with what was done, a header of parameter names, one design per row.")
    p.add_argument("results", metavar="RESULTS", help="a results file (.npz) of ivdesign solve")
    p.add_argument("--how", choices=["centres", "random", "grid"], default="centres",
                   help="box centres (default), --per-box random points, or a --grid of points per parameter")
    p.add_argument("--per-box", type=int, default=10, metavar="N", help="random designs per box (default 10)")
    p.add_argument("--grid", type=int, default=3, metavar="K", help="grid points per parameter and box (default 3)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", metavar="default|NAME=V,...", default=None,
                   help="keep only designs whose tolerance box is valid: 'default' is epsilon/2 for every "
                        "parameter, NAME=V,... sets some (the others epsilon/2)")
    p.add_argument("--category", choices=["feasible", "neglected", "infeasible"], default="feasible",
                   help="which boxes to sample (default: feasible)")
    p.add_argument("--out", metavar="FILE", default=None, help="CSV file (default RESULTS-samples.csv)")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary")
    p.set_defaults(func=cmd_sample)

    p = sub.add_parser(
        "verify", help="check chosen designs over the whole workspace box",
        description="Each design (a design box of zero width) is solved on the whole workspace box, the pose box "
                    "bisected down to varpi: certified (every constraint holds at every pose), violated (with a pose "
                    "box at every pose of which a constraint fails), or undecided. Exit status 0 when all are "
                    "certified, 1 otherwise. Verifies designs found on check points or segments (section 8).")
    common(p)
    p.add_argument("--design", metavar="NAME=V,...", default=None,
                   help="one design: a value for every design parameter (angles in rad or with deg)")
    p.add_argument("--designs", metavar="CSV", default=None, help="designs in a CSV, e.g. from ivdesign sample")
    p.add_argument("--limit", type=int, default=None, metavar="N", help="only the first N designs of --designs")
    p.add_argument("--varpi", type=float, default=None, metavar="F",
                   help="pose threshold as a fraction of each pose range (default 1/8)")
    p.add_argument("--require", metavar="LIST", default=None, help="the requirements to check (see solve)")
    p.add_argument("--form", default="natural", metavar="FORM", help="enclosure form (see solve)")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser(
        "select", help="rank sampled valid designs on the file's relaxable criteria",
        description="Designs sampled from the valid boxes (or --samples CSV) evaluated on the architecture's "
                    "criteria (and the built-in conditioning of J^-1 for files with actuators): the sorted list of "
                    "each criterion, the designs in the top --fraction of every list, the smallest fraction for "
                    "which such a design exists, and the Pareto-optimal set (section 7 of the paper). Finds the "
                    "architecture from the results file (checked by its hash), or --arch FILE.")
    p.add_argument("results", metavar="RESULTS", help="a results file (.npz) of ivdesign solve")
    p.add_argument("--arch", metavar="FILE", default=None, help="the architecture file, if it moved")
    p.add_argument("--samples", metavar="CSV", default=None, help="designs from ivdesign sample (default: sample now)")
    p.add_argument("--how", choices=["centres", "random", "grid"], default="centres", help="sampling (see sample)")
    p.add_argument("--per-box", type=int, default=1, metavar="N", help="random designs per box (default 1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", metavar="default|NAME=V,...", default=None, help="see sample")
    p.add_argument("--fraction", type=float, default=0.1, metavar="F",
                   help="the top fraction of each sorted list (default 0.1)")
    p.add_argument("--show", type=int, default=5, metavar="N", help="rows shown per table (default 5)")
    p.add_argument("--out", metavar="FILE", default=None, help="CSV of every design (default RESULTS-select.csv)")
    p.set_defaults(func=cmd_select)

    p = sub.add_parser(
        "report", help="write one self-contained HTML report of a results file, with figures",
        description="The run's facts and volumes, the shares of the allowed box, projections of the paving onto "
                    "every pair of design parameters (feasible green, neglected amber, infeasible red), larger "
                    "projections for --pair, and the criteria of the valid designs with the Pareto front.")
    p.add_argument("results", metavar="RESULTS", help="a results file (.npz) of ivdesign solve")
    p.add_argument("--arch", metavar="FILE", default=None, help="the architecture file, if it moved")
    p.add_argument("--pair", metavar="A:B,...", default=None, help="larger projections, e.g. R:l,alpha:beta")
    p.add_argument("--max-boxes", type=int, default=20000, metavar="N",
                   help="draw at most the N largest boxes of each category (default 20000)")
    p.add_argument("--design", metavar="NAME=V,...", default=None,
                   help="the design to draw (default: a Pareto-optimal one, else the largest feasible box's centre)")
    p.add_argument("--out", metavar="FILE", default=None, help="HTML file (default RESULTS.html)")
    p.set_defaults(func=cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except IvdesignError as exc:
        print(f"ivdesign: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ivdesign: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
