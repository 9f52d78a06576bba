"""`ivdesign forms`: the candidate forms of each constraint and how tightly each encloses it."""
from __future__ import annotations

import argparse
import sys

from ..errors import UsageError
from .common import add_file_arguments, cut_text, refuse_other_kind, shown


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "forms", help="compare rewritten forms of each constraint for tighter enclosures",
        description="For each constraint: its candidate forms (as written, rewrites such as expanded, factored, "
                    "Horner, trigonometric, rationalized square-root differences, the file's own forms, and the "
                    "derivative-based centered, monotone and natural+best), each checked equivalent, and how much "
                    "each overestimates on random boxes of relative sizes 1, 1/4, 1/16, 1/64: enclosure width over "
                    "an inner estimate of the true range (median and worst). solve's default form, best, already "
                    "takes the tightest rewrite of each constraint (--form best adds its choice to the table); "
                    "give another with solve --form.")
    add_file_arguments(p)
    p.add_argument("--constraint", action="append", metavar="NAME", help="only this constraint (repeatable)")
    p.add_argument("--form", action="append", metavar="FORM", help="only this form (repeatable)")
    p.add_argument("--boxes", type=int, default=20, metavar="N", help="random boxes per size (default 20)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--plot", metavar="DIR", default=None, help="write log-log plots (PNG) of the ratios into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from generator import load_architecture
    from generator.form_option import split_form
    from generator.measure.tightness import SIZES, form_names, measure, plot, render_table
    from generator.symbolic.forms import over_budget_rewrites

    refuse_other_kind(args.file, "architecture")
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
    constraints = [arch.constraint(n) for n in names] if names else arch.constraints
    cut = over_budget_rewrites(arch, constraints, [split_form(f)[0] for f in args.form or form_names(arch, constraints)])
    if cut:
        print(f"not tried (over the rewrite budget): {cut_text(cut)}")
    if args.plot:
        for path in plot(table, args.plot):
            print(f"  plot {shown(path)}")
    return 0
