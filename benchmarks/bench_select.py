"""`ivdesign select` with certified criteria (issue 25, section 3) beside the point values of the same run: the
time of each, how many designs get finite bounds, and how far the bounds are from the values at the designs
(median ratio). Figures, not a timed test. Goal: the wrist's valid boxes ranked with certified criteria in
<= 30 s.

    .venv/bin/ivdesign solve active_wrist --poses points --require workspace,accuracy --out /tmp/res/valid.npz
    python benchmarks/bench_select.py /tmp/res/valid.npz [--tolerance default|NAME=V,...]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import numpy as np  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--tolerance", default=None)
    args = ap.parse_args()
    from ivdesign import open_results

    res = open_results(args.results)
    with tempfile.TemporaryDirectory() as folder:
        times = {}
        for label, certified in (("point values", False), ("certified", True)):
            start = time.perf_counter()
            sel = res.select(certified=certified, tolerance=args.tolerance, out=Path(folder) / f"{label}.csv")
            times[label] = time.perf_counter() - start
            print(f"{label:13s} {len(sel.designs):,} designs ranked on {len(sel.criteria)} criteria in "
                  f"{times[label]:.2f} s")
        print(f"ratio certified / point values: {times['certified'] / times['point values']:.2f}")
        for k, name in enumerate(sel.criteria):
            bound, point = sel.values[:, k], sel.point_values[:, k]
            ok = np.isfinite(bound) & np.isfinite(point) & (point != 0)
            print(f"  {name:13s} bounds proved for {ok.mean():.1%} of the designs; median bound / value "
                  f"{np.median(np.abs(bound[ok] / point[ok])) if ok.any() else float('nan'):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
