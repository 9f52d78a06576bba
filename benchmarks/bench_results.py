"""Results files and `sample --tolerance`, before and after: for each results file given, its size, write
and load times stored as the previous version wrote it (numpy.savez) and deflated as now (results level
6, checkpoint level 1), with a check that every array comes back bit for bit; then, with --sample, the
tolerance test of `ivdesign sample RES --tolerance default` by the previous all-pairs method and by the
index (same kept designs checked). Times are the best of --repeat runs. Figures, not a timed test.

    .venv/bin/ivdesign solve active_wrist --poses segments --out /tmp/res/seg.npz
    python benchmarks/bench_results.py /tmp/res/seg.npz [--sample] [--how random --per-box 2] [--skip-old]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import numpy as np  # noqa: E402

from kernel import sample as sampling  # noqa: E402
from kernel.paving import CHECKPOINT_LEVEL, RESULTS_LEVEL, read_npz, write_npz  # noqa: E402


def best(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def files(path: Path, repeat: int, folder: Path) -> None:
    arrays, meta = read_npz(path, "results file")
    n = sum(len(arrays[f"{c}_lo"]) for c in ("feasible", "neglected", "infeasible") if f"{c}_lo" in arrays)
    print(f"{path}: {n:,} boxes, {sum(a.nbytes for a in arrays.values()) / 1e6:.1f} MB of arrays")
    base = None
    for label, level in (("before (numpy.savez)", 0), (f"results (level {RESULTS_LEVEL})", RESULTS_LEVEL),
                         (f"checkpoint (level {CHECKPOINT_LEVEL})", CHECKPOINT_LEVEL)):
        out = folder / f"{level}.npz"
        write, _ = best(lambda: write_npz(out, arrays, meta, level=level), repeat)
        load, (again, _) = best(lambda: read_npz(out, "results file"), repeat)
        plain, _ = best(lambda: dict(np.load(out, allow_pickle=False)), repeat)
        same = list(again) == list(arrays) and all(
            again[k].dtype == arrays[k].dtype and again[k].tobytes() == arrays[k].tobytes() for k in arrays)
        size = os.path.getsize(out)
        base = base or size
        print(f"  {label:22s} {size / 1e6:8.2f} MB ({base / size:4.1f}x smaller)  write {write:6.3f} s  "
              f"read_npz {load:6.3f} s  np.load {plain:6.3f} s  bit for bit: {same}")
        out.unlink()


def tolerance(path: Path, how: str, per_box: int, skip_old: bool) -> None:
    start = time.perf_counter()
    lo, hi, meta = sampling.load_boxes(path)
    loaded = time.perf_counter() - start
    designs, _ = sampling.draw(lo, hi, how, per_box, seed=0)
    tol = sampling.parse_tolerance("default", meta["design_names"], meta["epsilon"])
    print(f"  sample --how {how}{f' --per-box {per_box}' if how == 'random' else ''} --tolerance default: "
          f"{len(lo):,} feasible boxes (loaded in {loaded:.2f} s), {len(designs):,} designs")
    start = time.perf_counter()
    others = sampling.other_boxes(path, "feasible")
    new = sampling.tolerance_inside(designs, tol, lo, hi, progress=False, others=others)
    print(f"    as sample does it (index, quick rejections by the {len(others[0]):,} other boxes, their loading "
          f"included) {time.perf_counter() - start:8.2f} s, {int(new.sum()):,} kept", flush=True)
    start = time.perf_counter()
    alone = sampling.tolerance_inside(designs, tol, lo, hi, progress=False)
    print(f"    the index alone (no other boxes) {time.perf_counter() - start:8.2f} s, {int(alone.sum()):,} kept; "
          f"the same designs: {bool(np.array_equal(alone, new))}", flush=True)
    if skip_old:
        return
    start = time.perf_counter()
    old = sampling.tolerance_inside_brute(designs, tol, lo, hi)
    print(f"    all pairs (the previous version) {time.perf_counter() - start:8.2f} s, {int(old.sum()):,} kept; "
          f"the same designs: {bool(np.array_equal(old, new))}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", nargs="+", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sample", action="store_true", help="time the tolerance test too")
    parser.add_argument("--how", default="random", choices=sampling.HOW)
    parser.add_argument("--per-box", type=int, default=2)
    parser.add_argument("--skip-old", action="store_true", help="not the previous all-pairs test (slow)")
    parser.add_argument("--skip-files", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(dir=args.results[0].parent) as folder:
        for path in args.results:
            if not args.skip_files:
                files(path, args.repeat, Path(folder))
            else:
                print(path)
            if args.sample:
                tolerance(path, args.how, args.per_box, args.skip_old)


if __name__ == "__main__":
    main()
