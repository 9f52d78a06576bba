"""`ivdesign report`: one self-contained HTML file about a results file (the figures: ivdesign/report.py)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import UsageError
from .common import check_writable, parse_box, results_architecture, shown


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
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
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from kernel.paving import read_npz

    from ..report import figures, parse_pairs, write_report

    results = Path(args.results)
    arrays, meta = read_npz(results, "results file")
    if meta.get("kind") != "ivdesign results":
        raise UsageError(f"{results}: not an ivdesign results file")
    out = Path(args.out) if args.out else results.with_suffix(".html")
    check_writable(out, "report")
    try:
        pairs = parse_pairs(args.pair, list(meta["design_names"]))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    notes = []
    arch = None
    try:
        arch = results_architecture(results, meta, args.arch)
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
    write_report(out, arrays, meta, figs, notes)
    print(f"ivdesign report: {len(figs)} figures in {shown(out)}")
    for n in notes:
        print(f"  {n}")
    return 0
