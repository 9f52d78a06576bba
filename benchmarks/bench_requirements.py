"""Valid boxes of the active wrist (issue 4, section 6 of the paper): the workspace on the check segments
plus accuracy at the check points, at the paper's epsilon, with the paper's test and the certified one,
by the three ways (simultaneous, sequential, intersection): seconds, design boxes tested, and the
feasible / neglected / infeasible share of the allowed box of each requirement's run and of the valid
boxes. Figures, not a timed test.

    python benchmarks/bench_requirements.py [--eps-scale 1]
"""
from __future__ import annotations

import argparse
import json

from generator import compile_architecture, load_architecture
from kernel.session import Options
from kernel.vpb import WAYS, solve_valid

REQUIRE = "workspace,accuracy@points"


def measure(eps_scale: float = 1.0) -> dict:
    module = compile_architecture(load_architecture("active_wrist"))
    out = {"require": REQUIRE, "poses": "segments", "eps_scale": eps_scale, "runs": {}}
    for test in ("paper", "certified"):
        for way in WAYS:
            o = solve_valid(module, Options(poses="segments", eps_scale=eps_scale, require=REQUIRE,
                                            accuracy_test=test), way)
            m = o.meta
            total = m["apb_volume"]
            share = {c: m["volumes"][c] / total for c in ("feasible", "neglected", "infeasible")}
            runs = [{"requirement": r["requirement"], "seconds": round(r["seconds"], 2),
                     "boxes_tested": r["boxes_tested"],
                     "shares": {c: r["volumes"][c] / total for c in ("feasible", "neglected", "infeasible")}}
                    for r in m.get("runs", [])]
            out["runs"][f"{test} / {way}"] = {"seconds": round(o.seconds, 2),
                                              "boxes_tested": m["stats"]["boxes_tested"], "shares": share,
                                              "requirement_runs": runs}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--eps-scale", type=float, default=1.0)
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    res = measure(args.eps_scale)
    if args.json:
        print(json.dumps(res))
        return
    print(f"active wrist, --require {REQUIRE} on the check segments, epsilon x {args.eps_scale:g}")
    for name, r in res["runs"].items():
        s = r["shares"]
        print(f"  {name:26s} {r['seconds']:7.2f} s  {r['boxes_tested']:>9,} boxes  valid {s['feasible']:6.1%}  "
              f"neglected {s['neglected']:6.1%}  infeasible {s['infeasible']:6.1%}")
        for run in r["requirement_runs"]:
            t = run["shares"]
            print(f"      {run['requirement']:22s} {run['seconds']:7.2f} s  {run['boxes_tested']:>9,} boxes  "
                  f"feasible {t['feasible']:6.1%}  neglected {t['neglected']:6.1%}  infeasible {t['infeasible']:6.1%}")


if __name__ == "__main__":
    main()
