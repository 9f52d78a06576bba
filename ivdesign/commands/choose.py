"""`ivdesign sample`, `verify` and `select`: choosing designs from the valid boxes of a results file."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from generator import __version__
from generator.form_option import DEFAULT_FORM

from ..designs import read_designs, write_csv
from ..errors import UsageError
from .common import (add_file_arguments, cflags, add_results_arguments, check_writable, refuse_other_kind,
                     results_architecture, shown)
from .outputs import check_new, refuse_existing, results_record, samples_mismatch

HOW = ["centres", "random", "grid"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "sample", help="draw designs from the valid boxes of a results file (CSV)",
        description="Designs from the feasible (valid) boxes of a results file of `ivdesign solve`: box centres, "
                    "random points (seeded) or a grid in each box. With --tolerance, only designs whose whole "
                    "tolerance box lies inside the union of the valid boxes (robust to manufacturing errors). "
                    "Writes a CSV: a '#' line with what was done, a header of parameter names, one design per row.")
    add_results_arguments(p, arch=False)
    p.add_argument("--how", choices=HOW, default="centres",
                   help="box centres (default), --per-box random points, or a --grid of points per parameter")
    p.add_argument("--per-box", type=int, default=10, metavar="N", help="random designs per box (default 10)")
    p.add_argument("--grid", type=int, default=3, metavar="K", help="grid points per parameter and box (default 3)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", metavar="default|NAME=V,...", default=None,
                   help="keep only designs whose tolerance box is valid: 'default' is epsilon/2 for every "
                        "parameter, NAME=V,... sets some (the others epsilon/2)")
    p.add_argument("--category", choices=["feasible", "neglected", "infeasible"], default="feasible",
                   help="which boxes to sample (default: feasible)")
    p.add_argument("--out", metavar="FILE", default=None, help="CSV file (default RESULTS-samples.csv); it records "
                   "the sha256 of RESULTS, which verify and select check")
    p.add_argument("--force", action="store_true", help="replace the CSV file if it exists")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary")
    p.set_defaults(func=run_sample)

    p = subparsers.add_parser(
        "verify", help="check chosen designs over the whole workspace box",
        description="Each design (a design box of zero width) is solved on the whole workspace box, the pose box "
                    "bisected down to varpi, then, while the design is undecided, its undecided pose boxes bisected "
                    "further with varpi halved, until it is certified (every constraint holds at every pose), "
                    "violated (with a pose box at every pose of which a constraint fails), or undecided: its --budget "
                    "spent, or nothing finer can decide it (round-off). Each verdict gives the varpi it was decided "
                    "at. Exit status 0 when all are certified, 1 otherwise. Verifies designs found on check points or "
                    "segments (section 8).")
    add_file_arguments(p)
    p.add_argument("--design", metavar="NAME=V,...", default=None,
                   help="one design: a value for every design parameter (angles in rad or with deg)")
    p.add_argument("--designs", metavar="CSV", default=None,
                   help="designs in a CSV, e.g. from ivdesign sample (a warning says when the results file it was "
                        "sampled from has changed or gone since)")
    p.add_argument("--limit", type=int, default=None, metavar="N", help="only the first N designs of --designs")
    p.add_argument("--varpi", type=float, default=None, metavar="F",
                   help="the starting pose threshold, a fraction of each pose range (default 1/8); halved while "
                        "a design stays undecided")
    p.add_argument("--budget", type=int, default=None, metavar="N",
                   help="the most pose-box evaluations per design, every refinement included (default 1,000,000); "
                        "a design still undecided then is reported undecided")
    p.add_argument("--require", metavar="LIST", default=None, help="the requirements to check (see solve)")
    p.add_argument("--form", default=DEFAULT_FORM, metavar="FORM", help="enclosure form (see solve)")
    p.set_defaults(func=run_verify)

    p = subparsers.add_parser(
        "which", help="which box of a results file holds a design, and what it proves",
        description="The boxes of a results file of `ivdesign solve` that hold a design (closed boxes: a design on "
                    "a shared face is in each): feasible (every design of the box meets the requirements at every "
                    "pose of the run's pose set), infeasible (with the pose box where every design of it fails, "
                    "and what this design fails there: constraints, or the accuracy requirement with its error "
                    "coordinate and sensor errors), neglected or pending; and whether the design's tolerance box "
                    "(epsilon / 2 each way) lies "
                    "inside the feasible boxes. Exit status 0 when a feasible box holds it, 1 otherwise.")
    add_results_arguments(p, arch=True)
    p.add_argument("--design", metavar="NAME=V,...", required=True, help="the design: a value for every design "
                   "parameter (angles in radians, or with a unit: 15deg)")
    p.set_defaults(func=run_which)

    p = subparsers.add_parser(
        "select", help="rank sampled valid designs on the file's relaxable criteria",
        description="Designs sampled from the valid boxes (or --samples CSV) evaluated on the architecture's "
                    "criteria (and the built-in conditioning of J^-1 for files with actuators): the sorted list of "
                    "each criterion, the designs in the top --fraction of every list, the smallest fraction for "
                    "which such a design exists, and the Pareto-optimal set (section 7 of the paper). Each design "
                    "is ranked by its certified worst case: every criterion bounded over the design's tolerance box "
                    "(--tolerance, default epsilon / 2 each way) and the check points by interval code compiled "
                    "for it (the upper bound of a criterion to minimise, the lower bound of one to maximise; the "
                    "value at the design is shown beside it); --point-values ranks by the values at the designs "
                    "alone. Finds the architecture from the results file (checked by its hash), or --arch FILE.")
    add_results_arguments(p, arch=True)
    p.add_argument("--point-values", action="store_true",
                   help="rank by the criteria's values at the designs (double precision, not certified; no module "
                        "to build)")
    p.add_argument("--cache-dir", metavar="DIR", default=None,
                   help="cache of compiled modules (default: $IVDESIGN_CACHE_DIR or ~/.cache/ivdesign)")
    p.add_argument("--cflags", metavar="FLAGS", default=None, help="extra C compiler flags (see solve)")
    p.add_argument("--samples", metavar="CSV", default=None,
                   help="designs from ivdesign sample (default: sample now); refused when sampled from another "
                        "results file than RESULTS as it is now (by sha256), unless --force")
    p.add_argument("--how", choices=HOW, default="centres", help="sampling (see sample)")
    p.add_argument("--per-box", type=int, default=1, metavar="N", help="random designs per box (default 1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", metavar="default|NAME=V,...", default=None,
                   help="see sample; also the half-widths of the box each design's criteria are certified over "
                        "(default: epsilon / 2)")
    p.add_argument("--fraction", type=float, default=0.1, metavar="F",
                   help="the top fraction of each sorted list (default 0.1)")
    p.add_argument("--show", type=int, default=5, metavar="N", help="rows shown per table (default 5)")
    p.add_argument("--out", metavar="FILE", default=None, help="CSV of every design (default RESULTS-select.csv)")
    p.add_argument("--force", action="store_true",
                   help="replace the CSV file if it exists; rank --samples made from another results file")
    p.set_defaults(func=run_select)


def run_which(args: argparse.Namespace) -> int:
    from ..api import open_results

    refuse_other_kind(args.results, "results")
    location = open_results(args.results).which(args.design, arch=args.arch)
    print("\n".join(location.lines()))
    return 0 if any(c == "feasible" for c, *_ in location.boxes) else 1


def run_sample(args: argparse.Namespace) -> int:
    from kernel.sample import sample

    results = Path(args.results)
    refuse_other_kind(results, "results")
    out = Path(args.out) if args.out else results.with_name(results.stem + "-samples.csv")
    if results.is_file():  # (else sample() says so; the default folder of `out` is then missing too)
        check_new(out, "samples", args.force)
    designs, box, info = sample(results, how=args.how, per_box=args.per_box, grid=args.grid, seed=args.seed,
                                tolerance=args.tolerance, category=args.category)
    info.update(results_record(results), ivdesign=__version__)
    write_csv(out, info, info["design_names"] + ["box"], ([*row, int(b)] for row, b in zip(designs, box)),
              command="sample")
    if not args.quiet:
        kept = f"{info['kept']:,} of {info['drawn']:,} designs"
        why = " (whole tolerance box inside the valid boxes)" if info["tolerance"] else ""
        print(f"ivdesign sample: {kept}{why} from the {args.category} boxes of {shown(results)}")
        from ..units import columns_text

        written = columns_text(info["design_names"], info.get("units") or {})  # (angles in radians, or the units)
        print(f"  samples  {shown(out)}  (one design per row; {written}; loads with "
              "numpy.loadtxt(..., delimiter=',', skiprows=2))")
    return 0


def run_verify(args: argparse.Namespace) -> int:
    from ..api import run_verify as verify

    verification = verify(args)  # (the API's verify: the same module, designs and verdicts)
    print("\n".join(verification.lines()))
    return 0 if verification.certified else 1


def run_select(args: argparse.Namespace) -> int:
    from kernel.paving import read_npz
    from kernel.sample import sample

    from ..api import rank

    results = Path(args.results)
    refuse_other_kind(results, "results")
    if args.samples:
        refuse_other_kind(args.samples, "designs", "--samples")
    _, meta = read_npz(results, "results file")
    out = Path(args.out) if args.out else results.with_name(results.stem + "-select.csv")
    check_writable(out, "table")
    arch = results_architecture(results, meta, args.arch)
    refuse_existing(out, "table", args.force)  # (after the inputs: a results file that cannot be used says so first)
    names = arch.design_names
    if args.samples:
        designs = read_designs(args.samples, names)
        mismatch = samples_mismatch(Path(args.samples), results)
        if mismatch and not args.force:
            raise UsageError(f"{mismatch}: sample {shown(results)} again, or give --force to rank these designs anyway")
        if mismatch:
            print(f"ivdesign select: warning: {mismatch}; ranking its designs anyway (--force)", file=sys.stderr)
    else:
        designs, _, _ = sample(results, how=args.how, per_box=args.per_box, seed=args.seed, tolerance=args.tolerance)
    bounds = None
    if not args.point_values:
        from kernel.sample import parse_tolerance

        from ..api import certified_criteria

        half = parse_tolerance(args.tolerance or "default", names, meta["epsilon"])
        bounds = certified_criteria(arch, designs, half, cache_dir=args.cache_dir, cflags=cflags(args))
    selection = rank(arch, designs, args.fraction, label=str(results), source=results.name,
                     certified=bounds)  # (the API's select)
    print(selection.text(args.show))
    selection.save(out, record=results_record(results), samples=args.samples,
                   seed=None if args.samples else args.seed, overwrite=True)
    print(f"  table  {shown(out)}")
    return 0
