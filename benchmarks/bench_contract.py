"""Contraction on a bundled mechanism (default the active wrist, at the paper's epsilon): per form and contractor combination, the design
boxes tested, the feasible / neglected / infeasible shares of the allowed box, the robust share (designs
whose tolerance box, epsilon / 2 each way, lies in the feasible boxes: sampled), the boxes contracted and
the solving seconds and the page faults of the solve (thousands: the allocator's work, kernel/allocator.py), in one process, one core; the first row (natural form, no contraction) is the
baseline of the same run, and each row's time is also given as its ratio to it.

    python benchmarks/bench_contract.py [--arch NAME] [--poses points|segments|box] [--forms natural,best,rationalized+best]
                                        [--contract none,outer+inner,outer+inner+gradient,...+shave]
                                        [--rounds 4:0.1,1:0,16:0] [--json FILE]

--rounds N:SHARE,...: the fixed-point rule of each item's contraction (kernel/contraction.py PASSES and
ENOUGH: at most N forward-backward rounds, repeated while one narrows a side by more than SHARE of its
width), one row per rule and per form and contraction; the neglected share is then printed to 0.001%.
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

ROBUST_SAMPLES = 2000


def measure(arch: str, poses: str, form: str, contract: str, rounds: tuple[int, float] | None = None) -> dict:
    from generator.pipeline import obtain_module
    from kernel import contraction
    from kernel.contraction import module_form, parse
    from kernel.sample import tolerance_inside
    from kernel.session import Options, solve
    from kernel.solver import Features

    contractors = parse(contract)
    module = obtain_module(arch, module_form(form, contractors)).module  # (as `ivdesign solve` does)
    saved = contraction.PASSES, contraction.ENOUGH
    if rounds is not None:
        contraction.PASSES, contraction.ENOUGH = rounds
    try:
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        out = solve(module, Options(poses=poses, features=Features(contract=contractors)))
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
    finally:
        contraction.PASSES, contraction.ENOUGH = saved
    v, st = out.meta["volumes"], out.meta["stats"]
    total = sum(v.values())
    # the robust share: designs whose whole tolerance box (epsilon / 2 each way) lies in the feasible boxes,
    # on ROBUST_SAMPLES designs drawn uniformly in the allowed box (seeded)
    lo0, hi0 = np.array(out.meta["apb_lo"]), np.array(out.meta["apb_hi"])
    designs = lo0 + np.random.default_rng(0).uniform(size=(ROBUST_SAMPLES, len(lo0))) * (hi0 - lo0)
    flo, fhi = out.solver.paving.boxes("feasible")
    tol = np.array([d["epsilon"] for d in module.meta["design"]]) / 2
    robust = float(np.mean(tolerance_inside(designs, tol, flo, fhi))) if len(flo) else 0.0
    return {"architecture": arch, "poses": poses, "form": module.meta["form"], "contract": contract,
            "rounds": list(rounds) if rounds is not None else [contraction.PASSES, contraction.ENOUGH],
            "boxes_tested": st["boxes_tested"],
            "contracted": st["contracted"], "seconds": round(st["seconds"], 2), "page_faults": faults,
            **{f"{c}_share": round(v[c] / total, 6) for c in ("feasible", "neglected", "infeasible")},
            "robust_share": round(robust, 4), "robust_samples": ROBUST_SAMPLES}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="active_wrist", help="a bundled architecture or a file")
    ap.add_argument("--poses", default="points", choices=["points", "segments", "box"])
    ap.add_argument("--forms", default="natural,best,rationalized+best")
    ap.add_argument("--contract", default="none,outer+inner,outer+inner+gradient,outer+inner+gradient+shave")
    ap.add_argument("--rounds", default=None, help="N:SHARE,... fixed-point rules (see the module doc)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rules = [None] if args.rounds is None else [(int(n), float(e)) for n, e in
                                                 (r.split(":") for r in args.rounds.split(","))]
    rows = [measure(args.arch, args.poses, f, c, rule) for f in args.forms.split(",") for c in args.contract.split(",")
            for rule in rules]
    base = rows[0]["seconds"]
    digits = 1 if args.rounds is None else 3
    print(f"{args.arch}, --poses {args.poses}, epsilon x 1, one core")
    print(f"{'form':<22} {'--contract':<28} {'rounds':>7} {'boxes':>9} {'feasible':>9} {'neglected':>10} "
          f"{'infeasible':>11} {'robust':>7} {'seconds':>8} {'ratio':>6} {'faults':>7}")
    for r in rows:
        rule = f"{r['rounds'][0]}:{r['rounds'][1]:g}"
        print(f"{r['form']:<22} {r['contract']:<28} {rule:>7} {r['boxes_tested']:>9,} {100 * r['feasible_share']:>8.1f}%"
              f" {100 * r['neglected_share']:>9.{digits}f}% {100 * r['infeasible_share']:>10.1f}%"
              f" {100 * r['robust_share']:>6.1f}% {r['seconds']:>8.2f} {r['seconds'] / base:>6.1f}"
              f" {r['page_faults'] / 1000:>6.0f}k")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
