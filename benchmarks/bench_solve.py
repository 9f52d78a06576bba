"""The paper's example solved by ivdesign: active wrist, paper's epsilon, on the 28 check segments, on
the 8 check points and on the whole 6-D workspace box; and a pure-Python implementation of the paper's
loops over mpmath intervals (benchmarks/reference.py) beside ivdesign at a coarser epsilon.

Prints, for each run: design boxes tested, pair evaluations, feasible / neglected / infeasible volume
and share of the allowed box, seconds (one core). Figures, not a timed test: run `make bench`.

    python benchmarks/bench_solve.py [--skip-box] [--skip-reference]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from generator import compile_architecture, load_architecture  # noqa: E402
from kernel.session import Options, solve  # noqa: E402
from kernel.solver import Features  # noqa: E402


def show(label: str, meta: dict, seconds: float) -> None:
    v, total = meta["volumes"], meta["apb_volume"]
    st = meta["stats"]
    print(f"{label}: {st['boxes_tested']:,} design boxes tested, {st['pair_evaluations']:,} pair evaluations, "
          f"{seconds:.2f} s")
    print("    " + ", ".join(f"{c} {v[c]:.5g} ({v[c] / total:.1%})" for c in ("feasible", "neglected", "infeasible")))


def whole_command(poses: str) -> float:
    """Seconds for `ivdesign solve active_wrist --poses ...` as a user runs it (module cached)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ivdesign", "solve", "active_wrist", "--poses", poses, "-q",
                    "--out", "/tmp/ivdesign-bench.npz", "--force"], check=True)
    return time.perf_counter() - start


def best(module, options: Options, repeat: int = 2):
    runs = [solve(module, options) for _ in range(repeat)]
    return min(runs, key=lambda o: o.seconds)


def ablations(wrist) -> None:
    """Each speed-up beyond the paper, switched off on a problem where it matters (best of two runs)."""
    modules = {"active_wrist": wrist}
    for name in ("planar_3rpr", "gough_stewart"):
        modules[name] = compile_architecture(load_architecture(name))
    cases = [
        ("large batches (32768 pairs a C call) vs 256", "active_wrist", "segments",
         dict(batch_pairs=256), {}),
        ("halves inherit undecided pairs only", "active_wrist", "points", {}, dict(inherit=False)),
        ("halves inherit undecided pairs only", "active_wrist", "segments", {}, dict(inherit=False)),
        ("counterexample test at new box midpoints", "planar_3rpr", "segments", {}, dict(counterexamples=False)),
        ("scan on for violations after an undecided pair", "active_wrist", "points", {}, dict(scan_on=False)),
        ("a pose piece's halves made once for every box that cuts it", "active_wrist", "box", {},
         dict(share_halves=False)),
    ]
    print("speed-ups beyond the paper, each switched off (paper's epsilon; best of two runs; design-only")
    print("constraints once per design box: see bench_evaluator.py, the design part shared by a box's pairs):")
    for title, arch, poses, opts, off in cases:
        on = best(modules[arch], Options(poses=poses))
        without = best(modules[arch], Options(poses=poses, features=Features(**off), **opts))
        print(f"  {title} ({arch}, {poses}):")
        for label, o in (("on ", on), ("off", without)):
            st, v, t = o.meta["stats"], o.meta["volumes"], o.meta["apb_volume"]
            print(f"    {label}: {st['boxes_tested']:,} boxes, {st['pair_evaluations'] + st['extra_evaluations']:,} "
                  f"evaluations, feasible {v['feasible'] / t:.1%}, neglected {v['neglected'] / t:.1%}, "
                  f"infeasible {v['infeasible'] / t:.1%}, {o.seconds:.2f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-box", action="store_true", help="skip the whole-workspace run (about 30 s)")
    ap.add_argument("--skip-reference", action="store_true", help="skip the pure-Python run (minutes)")
    args = ap.parse_args()
    arch = load_architecture("active_wrist")
    module = compile_architecture(arch)
    print("active wrist, paper's epsilon (R, r 10; alpha, beta 2.8 deg; l, s 100), one core")
    for poses in ("segments", "points") + (() if args.skip_box else ("box",)):
        outcome = solve(module, Options(poses=poses))
        show(f"  {poses:8s}", outcome.meta, outcome.seconds)
    for poses in ("points", "segments"):
        print(f"  whole command `ivdesign solve active_wrist --poses {poses}`: {whole_command(poses):.2f} s")
    ablations(module)
    if args.skip_reference:
        return
    import reference

    scale, varpi = 3.0, 0.25
    print(f"pure-Python paper loops (mpmath.iv) vs ivdesign: check segments, epsilon x {scale:g}, varpi {varpi:g}")
    ours = solve(module, Options(poses="segments", eps_scale=scale, varpi=varpi))
    show("  ivdesign ", ours.meta, ours.seconds)
    ref = reference.solve(arch, eps_scale=scale, varpi=varpi)
    total = ours.meta["apb_volume"]
    print(f"  reference: {ref['boxes_tested']:,} design boxes tested, {ref['pair_evaluations']:,} pair "
          f"evaluations, {ref['seconds']:.2f} s")
    print("    " + ", ".join(f"{c} {ref['volumes'][c]:.5g} ({ref['volumes'][c] / total:.1%})"
                             for c in ("feasible", "neglected", "infeasible")))
    print(f"  time ratio reference / ivdesign: {ref['seconds'] / ours.seconds:,.0f}; feasible volume "
          f"ivdesign / reference: {ours.meta['volumes']['feasible'] / max(ref['volumes']['feasible'], 1e-300):.3f}")


if __name__ == "__main__":
    main()
