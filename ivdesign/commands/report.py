"""`ivdesign report`: one self-contained HTML file about a results file (the figures: ivdesign/report.py)."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import UsageError
from .common import (add_results_arguments, check_writable, refuse_other_kind, results_architecture,
                     shown)
from .outputs import refuse_existing, results_record


class Steps:
    """What a report is doing, on stderr, one line per step: printed once the report has taken `after`
    seconds, or before a step on at least `heavy` boxes (the shares, the criteria of the box centres)."""

    after = 2.0
    heavy = 20_000

    def __init__(self, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.start = time.perf_counter()

    def __call__(self, what: str, boxes: int = 0) -> None:
        elapsed = time.perf_counter() - self.start
        if elapsed >= self.after or boxes >= self.heavy:
            print(f"ivdesign report: {what} ({elapsed:.1f} s so far)", file=self.stream, flush=True)


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "report", help="write one self-contained HTML report of a results file, with figures",
        description="The run's facts and volumes, the shares of the allowed box, where the good designs are: "
                    "for every pair (a, b) of design parameters, the share of the designs with those values of a "
                    "and b (the others anywhere in their ranges) that is feasible (a heat map) and infeasible "
                    "(contour lines), on a grid of cells over the allowed ranges, and the feasible, neglected and "
                    "infeasible shares in panels of their own for --pair; with --design, the slices of the paving "
                    "through it; the criteria of the valid designs with the Pareto front, and a drawing of a "
                    "design.")
    add_results_arguments(p, arch=True)
    p.add_argument("--pair", metavar="A:B,...", default=None,
                   help="a larger figure of each pair's feasible, neglected and infeasible shares, e.g. R:l,alpha:beta")
    p.add_argument("--grid", type=int, default=40, metavar="G",
                   help="cells per parameter of the share figures (default 40: 40 x 40 cells a pair)")
    p.add_argument("--design", metavar="NAME=V,...", default=None,
                   help="a design: the slices of the paving through it (for each pair, or each --pair: the boxes "
                        "cut by the plane of the two parameters, the others at the design's values), and the one "
                        "drawn (default drawing: a Pareto-optimal design, else the largest feasible box's centre)")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="HTML file (default RESULTS.html); it records the sha256 of RESULTS")
    p.add_argument("--force", action="store_true", help="replace the HTML file if it exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from kernel.paving import read_npz

    results = Path(args.results)
    refuse_other_kind(results, "results")
    arrays, meta = read_npz(results, "results file")
    if meta.get("kind") != "ivdesign results":
        raise UsageError(f"{results}: not an ivdesign results file")
    out = Path(args.out) if args.out else results.with_suffix(".html")
    figs, notes = make_report(out, arrays, meta, pair=args.pair, grid=args.grid, design=args.design,
                              force=args.force, architecture=lambda: results_architecture(results, meta, args.arch),
                              source=lambda: results_record(results), named=bool(args.arch), say=Steps())
    print(f"ivdesign report: {len(figs)} figures in {shown(out)}")
    for n in notes:
        print(f"  {n}")
    return 0


def make_report(out: Path, arrays: dict, meta: dict, *, pair: str | None, grid: int, design: str | None,
                force: bool, architecture, source, named: bool = False, say=None) -> tuple[list, list[str]]:
    """Write the report of a results file's `arrays` and `meta` to `out` (the options of `ivdesign report`;
    `architecture()`: the architecture of the results, a UsageError when it cannot be had; `source()`:
    what the report records of the results file, or None; `named`: the user named the architecture, which
    must then fit: refused, not a report without its figures; `say(what, boxes)`: told each step, as
    Steps prints them). Returns (figures, notes). The checks come before any work, a bad option before an
    existing file."""
    from .. import units as unit_text
    from ..report import figures, parse_pairs, write_report

    check_writable(out, "report")
    try:
        pairs = parse_pairs(pair, list(meta["design_names"]))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not 2 <= grid <= 500:
        raise UsageError(f"--grid must be a whole number from 2 to 500, not {grid}")
    chosen = None
    if design:  # (in the results' allowed box: the slices need no architecture file, the drawing does)
        from .common import parse_point

        chosen = parse_point(design, [{"name": n, "lo": a, "hi": b} for n, a, b in
                                        zip(meta["design_names"], meta["apb_lo"], meta["apb_hi"])])
    refuse_existing(out, "report", force)  # (after the options: a bad one says so first)
    notes = []
    arch = None
    try:
        if say is not None:
            say("loading the architecture file")
        arch = architecture()
    except UsageError as exc:
        if named:
            raise
        notes.append(f"No criteria figure: {exc}")
    if arch is not None and not arch.criteria:
        notes.append("No criteria figure: the architecture declares no criteria.")
    if arch is not None and arch.drawing is None:
        notes.append("No drawing of a design: the architecture declares no drawing= (named points and segments).")
    figs = figures(arrays, meta, pairs=pairs, grid=grid, arch=arch, design=chosen, say=say)
    if say is not None:
        say("writing the HTML file")
    write_report(out, arrays, meta, figs, notes, source=source(), units=unit_text.of(meta, arch))
    return figs, notes
