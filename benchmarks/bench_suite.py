"""The suite of mechanisms for the defaults (issue 26, section 3): per mechanism of benchmarks/mechanisms/,
`ivdesign solve FILE --poses box` at epsilon x 1 with the default options and with each fixed
combination of contractors, one run at a time, each in a process of its own; a table of the feasible /
neglected / infeasible shares of the allowed box, the design boxes tested and the seconds solving (the
solver's own time, from the results file: module generation and compilation excluded), and beside it a
sampled estimate of the feasible share.

The sampled estimate: designs drawn uniformly in the allowed box (seeded), each checked with the
hand-written numpy reference of tests/test_suite_mechanisms.py at a grid over the workspace box (its
corners among them) and at random poses. It is an upper estimate of the true feasible share (a design is
counted feasible when it meets every constraint at the poses sampled; it may fail at one that was not),
up to its sampling noise (+- its standard error, printed).

    python benchmarks/bench_suite.py [--mechanisms planar_3rrr,delta3,...] [--combos default,none,...]
                                     [--samples 20000] [--time-limit S] [--json FILE]

A combination the command refuses is recorded with the command's message and the table says so.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

MECHANISMS = ("planar_3rrr", "delta3", "fivebar", "rpr3_box")
COMBOS = ("default", "none", "outer+inner", "outer+inner+witness", "outer+inner+witness+vertex",
          "outer+inner+counterexample", "outer+inner+gradient")


def solve_once(name: str, combo: str, folder: Path, time_limit: float | None) -> dict:
    """`ivdesign solve FILE --poses box [--contract COMBO]` in its own process; the figures of its results."""
    out = folder / f"{name}-{combo}.npz"
    cmd = [sys.executable, "-m", "ivdesign", "solve", str(HERE / "mechanisms" / f"{name}.py"), "--poses", "box",
           "--out", str(out), "--force", "-q"]
    if combo != "default":
        cmd += ["--contract", combo]
    if time_limit is not None:
        cmd += ["--time-limit", str(time_limit)]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    start = time.perf_counter()
    run = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    row = {"mechanism": name, "combo": combo, "command": " ".join(["ivdesign"] + cmd[3:]), "wall": round(wall, 2),
           "returncode": run.returncode}
    if run.returncode != 0 or not out.exists():
        lines = [ln for ln in (run.stderr + run.stdout).splitlines() if ln.strip()]
        row["refused"] = lines[-1] if lines else f"exit status {run.returncode}"
        return row
    with np.load(out) as r:
        meta = json.loads(str(r["meta"]))
    total = meta["apb_volume"]
    row.update({f"{c}_share": meta["volumes"][c] / total for c in ("feasible", "neglected", "infeasible", "pending")})
    row.update({"boxes_tested": meta["stats"]["boxes_tested"], "seconds": round(meta["stats"]["seconds"], 2),
                "complete": meta["complete"], "form": meta["form"], "contract": meta["contract"]})
    out.unlink()
    return row


def estimate(name: str, samples: int) -> dict:
    from test_suite_mechanisms import REFERENCES, sampled_share

    start = time.perf_counter()
    p = sampled_share(REFERENCES[name], n_designs=samples, seed=0, n_random=1000, grid=7)
    return {"share": p, "stderr": math.sqrt(p * (1 - p) / samples), "samples": samples,
            "poses": "7-point grid per pose parameter + 1000 random", "seconds": round(time.perf_counter() - start, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mechanisms", default=",".join(MECHANISMS))
    ap.add_argument("--combos", default=",".join(COMBOS), help="'default' (no --contract) or --contract values")
    ap.add_argument("--samples", type=int, default=20000, help="designs of the sampled estimate")
    ap.add_argument("--time-limit", type=float, default=None, help="--time-limit of each solve")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    names, combos = args.mechanisms.split(","), args.combos.split(",")
    rows, estimates = [], {}
    with tempfile.TemporaryDirectory(prefix="bench-suite-") as tmp:
        for name in names:
            for combo in combos:
                rows.append(solve_once(name, combo, Path(tmp), args.time_limit))
                print(f"  {name:<12} {combo:<28} done in {rows[-1]['wall']:.1f} s", file=sys.stderr, flush=True)
            estimates[name] = estimate(name, args.samples)

    print(f"ivdesign solve FILE --poses box, epsilon x 1, one process each, one at a time "
          f"({platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d')})")
    head = (f"{'mechanism':<12} {'--contract':<28} {'feasible':>9} {'neglected':>10} {'infeasible':>11} "
            f"{'boxes':>10} {'seconds':>8}  {'sampled feasible':>17}")
    print(head)
    print("-" * len(head))
    for r in rows:
        est = estimates[r["mechanism"]]
        sampled = f"<= {100 * est['share']:.1f}% +-{100 * est['stderr']:.1f}"
        label = "(default)" if r["combo"] == "default" else r["combo"]
        if "refused" in r:
            print(f"{r['mechanism']:<12} {label:<28} refused: {r['refused']}")
            continue
        note = "" if r["complete"] else f"  stopped, {100 * r['pending_share']:.1f}% pending"
        print(f"{r['mechanism']:<12} {label:<28} {100 * r['feasible_share']:>8.1f}% {100 * r['neglected_share']:>9.1f}% "
              f"{100 * r['infeasible_share']:>10.1f}% {r['boxes_tested']:>10,} {r['seconds']:>8.2f}  {sampled:>17}{note}")
    print(f"sampled feasible: {args.samples:,} uniform designs per mechanism, each checked with the numpy reference"
          f" at a 7-point grid per pose parameter and 1000 random poses of the workspace box; an upper estimate"
          f" (finitely many poses), +- one standard error")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "sampled": estimates}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
