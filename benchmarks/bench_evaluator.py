"""Evaluator throughput on the active wrist: interval enclosures vs double-precision point values.

Prints ns per (design box, pose box) pair for batches of random box pairs inside APB x workspace, for
the interval evaluator (enclosures + status of all 18 constraints) and for the point evaluator generated
from the same program, and their ratio. Figures, not a timed test: run `make bench`.

    python benchmarks/bench_evaluator.py [--pairs 100000] [--repeat 7] [--seed 1]
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from generator import compile_architecture, load_architecture


def random_pairs(module, n: int, rng: np.random.Generator):
    """n random sub-boxes of the APB and of the workspace, of relative widths from 1e-4 to 1/2."""
    def boxes(params):
        lo = np.array([p["lo"] for p in params])
        hi = np.array([p["hi"] for p in params])
        width = (hi - lo) * 10.0 ** rng.uniform(-4, np.log10(0.5), size=(n, len(params)))
        a = lo + rng.uniform(size=(n, len(params))) * (hi - lo - width)
        return a, a + width
    return (*boxes(module.meta["design"]), *boxes(module.meta["pose"]))


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def measure(pairs: int = 100_000, repeat: int = 7, seed: int = 1) -> dict:
    """The figures, in ns per pair (best of `repeat`)."""
    module = compile_architecture(load_architecture("active_wrist"))
    rng = np.random.default_rng(seed)
    n = pairs
    plo, phi, qlo, qhi = (np.ascontiguousarray(a.T) for a in random_pairs(module, n, rng))
    pmid, qmid = np.ascontiguousarray((plo + phi) / 2), np.ascontiguousarray((qlo + qhi) / 2)
    g = np.empty((module.n_constraints, n))

    interval_full = best_of(lambda: module.evaluate_soa(plo, phi, qlo, qhi, n=n), repeat)
    reuse = module.evaluate_soa(plo, phi, qlo, qhi, n=n)
    interval_reuse = best_of(lambda: module.evaluate_soa(plo, phi, qlo, qhi, n=n, out=reuse), repeat)
    interval_cls = best_of(lambda: module.evaluate_soa(plo, phi, qlo, qhi, n=n, enclosures=False,
                                                       status=False), repeat)
    point = best_of(lambda: module.point_soa(pmid, qmid, g, n=n), repeat)
    ev = module.evaluate_soa(plo, phi, qlo, qhi, n=n)
    share = {k: float(np.mean(ev.pair == v)) for k, v in (("violated", -1), ("undecided", 0), ("satisfied", 1))}

    # The design part (operations on design parameters alone) is computed once per run of consecutive
    # pairs sharing a design box, the pose part once per pose box when precomputed (the kernel's case).
    per = 8
    nd = n // per
    di = np.repeat(np.arange(nd, dtype=np.int64), per)
    qi = np.tile(np.arange(per, dtype=np.int64), nd)
    dlo, dhi = np.ascontiguousarray(plo[:, :nd]), np.ascontiguousarray(phi[:, :nd])
    q8lo, q8hi = np.ascontiguousarray(qlo[:, :per]), np.ascontiguousarray(qhi[:, :per])
    part = module.pose_part(q8lo, q8hi)
    shared = best_of(lambda: module.evaluate_soa(dlo, dhi, q8lo, q8hi, n=nd * per, design_index=di, pose_index=qi,
                                                 enclosures=False, status=False), repeat)
    both = best_of(lambda: module.evaluate_soa(dlo, dhi, q8lo, q8hi, n=nd * per, design_index=di, pose_index=qi,
                                               enclosures=False, status=False, pose_part=part), repeat)
    ns = lambda s: s / n * 1e9  # noqa: E731
    return {
        "constraints": module.n_constraints, "operations": module.meta["operations"], "pairs": n,
        "repeat": repeat, "seed": seed,
        "interval_classification_ns": ns(interval_cls), "interval_enclosures_reused_ns": ns(interval_reuse),
        "interval_enclosures_new_arrays_ns": ns(interval_full), "point_ns": ns(point),
        "interval_pairs_per_second": n / interval_cls, "ratio_interval_point": interval_cls / point,
        "ratio_enclosures_point": interval_reuse / point,
        "eight_poses_per_box_ns": ns(shared), "eight_poses_per_box_pose_part_ns": ns(both),
        "pair_shares": share,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    f = measure(args.pairs, args.repeat, args.seed)
    print(f"active wrist: {f['constraints']} constraints, {f['operations']} operations, "
          f"{f['pairs']} random box pairs, best of {f['repeat']}, seed {f['seed']}")
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"  interval, enclosures + status : {f['interval_enclosures_new_arrays_ns']:8.1f} ns/pair")
    print(f"  interval, enclosures, reused  : {f['interval_enclosures_reused_ns']:8.1f} ns/pair "
          "(output arrays reused, as the kernel does)")
    print(f"  interval, classification only : {f['interval_classification_ns']:8.1f} ns/pair  "
          f"({f['interval_pairs_per_second'] / 1e6:.2f} M pairs/s)")
    print(f"  point (double, same program)  : {f['point_ns']:8.1f} ns/pair")
    print(f"  ratio interval / point        : {f['ratio_interval_point']:8.2f} (classification only), "
          f"{f['ratio_enclosures_point']:.2f} (enclosures, reused arrays)")
    print("  pairs: " + ", ".join(f"{k} {v:.1%}" for k, v in f["pair_shares"].items()))
    print(f"  8 pose boxes per design box, classification: {f['eight_poses_per_box_ns']:.1f} ns/pair "
          f"(design part once per box), {f['eight_poses_per_box_pose_part_ns']:.1f} ns/pair (and pose part "
          "precomputed)")


if __name__ == "__main__":
    main()
