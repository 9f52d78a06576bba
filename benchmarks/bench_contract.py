"""Contraction on a bundled mechanism (default the active wrist, at the paper's epsilon): per form and contractor combination, the design
boxes tested, the feasible / neglected / infeasible shares of the allowed box, the robust share (designs
whose tolerance box, epsilon / 2 each way, lies in the feasible boxes: sampled), the boxes contracted and
the solving seconds and the page faults of the solve (thousands: the allocator's work, kernel/allocator.py), in one process, one core; the first row (natural form, no contraction) is the
baseline of the same run, and each row's time is also given as its ratio to it.

    python benchmarks/bench_contract.py [--arch NAME] [--poses points|segments|box] [--forms natural,best,rationalized+best]
                                        [--contract none,outer+inner,outer+inner+gradient,...+shave] [--json FILE]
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


def measure(arch: str, poses: str, form: str, contract: str) -> dict:
    from generator.pipeline import obtain_module
    from kernel.contraction import module_form, parse
    from kernel.sample import tolerance_inside
    from kernel.session import Options, solve
    from kernel.solver import Features

    contractors = parse(contract)
    module = obtain_module(arch, module_form(form, contractors)).module  # (as `ivdesign solve` does)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    out = solve(module, Options(poses=poses, features=Features(contract=contractors)))
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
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
            "boxes_tested": st["boxes_tested"],
            "contracted": st["contracted"], "seconds": round(st["seconds"], 2), "page_faults": faults,
            **{f"{c}_share": round(v[c] / total, 4) for c in ("feasible", "neglected", "infeasible")},
            "robust_share": round(robust, 4), "robust_samples": ROBUST_SAMPLES}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="active_wrist", help="a bundled architecture or a file")
    ap.add_argument("--poses", default="points", choices=["points", "segments", "box"])
    ap.add_argument("--forms", default="natural,best,rationalized+best")
    ap.add_argument("--contract", default="none,outer+inner,outer+inner+gradient,outer+inner+gradient+shave")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = [measure(args.arch, args.poses, f, c) for f in args.forms.split(",") for c in args.contract.split(",")]
    base = rows[0]["seconds"]
    print(f"{args.arch}, --poses {args.poses}, epsilon x 1, one core")
    print(f"{'form':<22} {'--contract':<28} {'boxes':>9} {'feasible':>9} {'neglected':>10} {'infeasible':>11}"
          f" {'robust':>7} {'seconds':>8} {'ratio':>6} {'faults':>7}")
    for r in rows:
        print(f"{r['form']:<22} {r['contract']:<28} {r['boxes_tested']:>9,} {100 * r['feasible_share']:>8.1f}%"
              f" {100 * r['neglected_share']:>9.1f}% {100 * r['infeasible_share']:>10.1f}%"
              f" {100 * r['robust_share']:>6.1f}% {r['seconds']:>8.2f} {r['seconds'] / base:>6.1f}"
              f" {r['page_faults'] / 1000:>6.0f}k")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
