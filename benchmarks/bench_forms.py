"""Forms on the active wrist: the overestimation table of every form for the three kinds of constraint
(lower and upper stroke of a leg, its assembly), and the solve at the paper's epsilon on the check
points and the check segments with natural, rationalized, best (the default: the form measured tightest
per constraint), monotone, centered, natural+best and rationalized+best
(design boxes tested, feasible, neglected and infeasible share of the APB, seconds, one core).

    python benchmarks/bench_forms.py [--skip-table] [--skip-segments]
"""
from __future__ import annotations

import argparse

from generator import load_architecture
from generator.build.compile import build
from generator.emit.render import generate
from generator.form_option import split_form
from generator.measure.best_form import measured_choice
from generator.measure.tightness import measure, render_table
from kernel.session import Options, solve

FORMS = ("natural", "rationalized", "best", "monotone", "centered", "natural+best", "rationalized+best")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-table", action="store_true")
    ap.add_argument("--skip-segments", action="store_true", help="the derivative forms take minutes there")
    args = ap.parse_args()
    arch = load_architecture("active_wrist")
    if not args.skip_table:
        table = measure(arch, ["rho0_min", "rho0_max", "leg0_assembly"], boxes=20, seed=1)
        print("overestimation of each form, 20 random boxes per relative size (seed 1):")
        print(render_table(table))
    for poses in ("points",) + (() if args.skip_segments else ("segments",)):
        print(f"active wrist, paper's epsilon, {poses}:")
        for form in FORMS:
            choice = measured_choice(arch) if split_form(form)[0] == "best" else None
            module = build(generate(arch, form, choice=choice))
            o = solve(module, Options(poses=poses))
            v, t, st = o.meta["volumes"], o.meta["apb_volume"], o.meta["stats"]
            print(f"  {form:18s} {st['boxes_tested']:>9,} boxes  feasible {v['feasible'] / t:6.1%}  "
                  f"neglected {v['neglected'] / t:6.1%}  infeasible {v['infeasible'] / t:6.1%}  {o.seconds:7.2f} s",
                  flush=True)


if __name__ == "__main__":
    main()
