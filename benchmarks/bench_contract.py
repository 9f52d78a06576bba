"""Contraction on a bundled mechanism (default the active wrist, at the paper's epsilon): per form and contractor combination, the design
boxes tested, the feasible / neglected / infeasible shares of the allowed box, the boxes contracted and
the solving seconds, in one process, one core; the first row (natural form, no contraction) is the
baseline of the same run, and each row's time is also given as its ratio to it.

    python benchmarks/bench_contract.py [--arch NAME] [--poses points|segments|box] [--forms natural,rationalized+best]
                                        [--contract none,outer+inner,outer+inner+witness] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def measure(arch: str, poses: str, form: str, contract: str) -> dict:
    from generator.pipeline import obtain_module
    from kernel.contraction import parse
    from kernel.session import Options, solve
    from kernel.solver import Features

    module = obtain_module(arch, form).module
    out = solve(module, Options(poses=poses, features=Features(contract=parse(contract))))
    v, st = out.meta["volumes"], out.meta["stats"]
    total = sum(v.values())
    return {"architecture": arch, "poses": poses, "form": form, "contract": contract, "boxes_tested": st["boxes_tested"],
            "contracted": st["contracted"], "seconds": round(st["seconds"], 2),
            **{f"{c}_share": round(v[c] / total, 4) for c in ("feasible", "neglected", "infeasible")}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="active_wrist", help="a bundled architecture or a file")
    ap.add_argument("--poses", default="points", choices=["points", "segments", "box"])
    ap.add_argument("--forms", default="natural,rationalized+best")
    ap.add_argument("--contract", default="none,outer+inner,outer+inner+witness")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = [measure(args.arch, args.poses, f, c) for f in args.forms.split(",") for c in args.contract.split(",")]
    base = rows[0]["seconds"]
    print(f"{args.arch}, --poses {args.poses}, epsilon x 1, one core")
    print(f"{'form':<20} {'--contract':<22} {'boxes':>9} {'feasible':>9} {'neglected':>10} {'infeasible':>11}"
          f" {'seconds':>8} {'ratio':>6}")
    for r in rows:
        print(f"{r['form']:<20} {r['contract']:<22} {r['boxes_tested']:>9,} {100 * r['feasible_share']:>8.1f}%"
              f" {100 * r['neglected_share']:>9.1f}% {100 * r['infeasible_share']:>10.1f}% {r['seconds']:>8.2f}"
              f" {r['seconds'] / base:>6.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
