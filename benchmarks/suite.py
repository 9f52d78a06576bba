"""The benchmark suite (`make bench`): every figure of benchmarks/ in one JSON file and one Markdown table.

Each measurement runs in a fresh process of its own (`suite.py --one NAME ...`) so that its peak memory
(the process's maximum resident set, and that of its worker processes) is its own. Sections:

- evaluator: interval pairs per second and ns per pair vs the double-precision point evaluation;
- paper: the active wrist at the paper's epsilon on the check points, the check segments and the whole
  workspace box (seconds, design boxes tested, volumes, peak memory);
- reference: the pure-Python loops over mpmath intervals (reference.py) beside ivdesign at a coarse
  epsilon (the time ratio and the feasible volumes);
- growth: design boxes, seconds and memory against 1/epsilon (check points and check segments), with
  the fitted exponent of boxes ~ (1/epsilon)^a;
- jobs: the whole-box run on 1 and 2 processes and on a local Dask cluster of 2 workers (speed-up, and
  the same volumes);
- profile: the share of the wall time spent inside the compiled module (its evaluations, and the round's
  bookkeeping) and elsewhere (Python and numpy), on the check points, the check segments and the box;
- forms: the solve per enclosure form on the check points (bench_forms.py has the overestimation table);
- requirements: the workspace on the segments plus accuracy at the check points, both accuracy tests,
  the three ways to valid boxes (bench_requirements.py).

    python benchmarks/suite.py [--out results/bench] [--quick]

--quick runs everything at coarser settings (a few minutes), for checking the suite itself.
Figures are measured, never copied: a section that fails is recorded with its error.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(HERE), str(ROOT)]

PAPER_POSES = ("points", "segments", "box")


# -- one measurement, in its own process ------------------------------------------------------------
def _peak_mb() -> dict:
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"peak_rss_mb": round(own, 1), "workers_peak_rss_mb": round(kids, 1)}


def _wrist(form: str = "natural"):
    from generator import load_architecture
    from generator.build.compile import build
    from generator.emit.render import generate

    return build(generate(load_architecture("active_wrist"), form))


def _solve_figures(o) -> dict:
    m = o.meta
    total = m["apb_volume"]
    counts = m["counts"]
    return {
        "seconds": round(o.seconds, 3), "boxes_tested": m["stats"]["boxes_tested"],
        "pair_evaluations": m["stats"]["pair_evaluations"],
        "classified_boxes": counts["feasible"] + counts["neglected"] + counts["infeasible"],
        "counts": counts, "volumes": m["volumes"],
        "shares": {c: m["volumes"][c] / total for c in ("feasible", "neglected", "infeasible")},
        "engine": m["engine"], "eps_scale": m["eps_scale"], "poses": m["poses"]["kind"],
    }


def one_solve(poses: str, eps_scale: float, jobs: int = 1, dask: bool = False, form: str = "natural") -> dict:
    from kernel.session import Options, solve

    module = _wrist(form)
    o = solve(module, Options(poses=poses, eps_scale=eps_scale, jobs=jobs, scheduler="local" if dask else None))
    return _solve_figures(o) | {"form": form}


def one_evaluator(pairs: int, repeat: int) -> dict:
    import bench_evaluator

    return bench_evaluator.measure(pairs, repeat, seed=1)


def one_reference(eps_scale: float, varpi: float) -> dict:
    import reference
    from generator import load_architecture
    from kernel.session import Options, solve

    module = _wrist()
    ours = solve(module, Options(poses="segments", eps_scale=eps_scale, varpi=varpi))
    ref = reference.solve(load_architecture("active_wrist"), eps_scale=eps_scale, varpi=varpi)
    total = ours.meta["apb_volume"]
    return {"eps_scale": eps_scale, "varpi": varpi, "ivdesign": _solve_figures(ours),
            "reference": {"seconds": round(ref["seconds"], 2), "boxes_tested": ref["boxes_tested"],
                          "pair_evaluations": ref["pair_evaluations"],
                          "shares": {c: ref["volumes"][c] / total for c in ref["volumes"]}},
            "time_ratio": ref["seconds"] / ours.seconds}


def one_requirements(eps_scale: float) -> dict:
    import bench_requirements

    return bench_requirements.measure(eps_scale)


BOOKKEEPING = ("ivd_pose_axes", "ivd_triage", "ivd_regroup", "ivd_inherit")


def one_profile(poses: str) -> dict:
    """Wall time of a solve, and the time spent inside calls into the compiled module (its `ivd_`
    entry points, timed around each call: a few thousand calls per run, so the timer costs little),
    split into the evaluations and the round's bookkeeping (templates/bookkeeping.c.j2)."""
    from kernel.session import Options, solve

    module = _wrist()
    spent = {"evaluation": 0.0, "bookkeeping": 0.0}

    class Timed:
        def __init__(self, lib):
            self._lib = lib

        def __getattr__(self, name):
            f = getattr(self._lib, name)
            if not name.startswith("ivd_"):
                return f
            part = "bookkeeping" if name in BOOKKEEPING else "evaluation"

            def timed(*args):
                t = time.perf_counter()
                try:
                    return f(*args)
                finally:
                    spent[part] += time.perf_counter() - t
            return timed

    module.lib = Timed(module.lib)
    runs = []
    for _ in range(3):
        spent.update(evaluation=0.0, bookkeeping=0.0)
        t = time.perf_counter()
        solve(module, Options(poses=poses))
        wall = time.perf_counter() - t
        runs.append((wall, spent["evaluation"], spent["bookkeeping"]))
    wall, ev, book = min(runs)
    return {"poses": poses, "wall_seconds": round(wall, 3), "module_seconds": round(ev + book, 3),
            "evaluation_seconds": round(ev, 3), "bookkeeping_seconds": round(book, 3),
            "python_share": 1 - (ev + book) / wall}


def run_one(argv: list[str]) -> None:
    kind, *rest = argv
    kw = json.loads(rest[0]) if rest else {}
    fn = {"solve": one_solve, "evaluator": one_evaluator, "reference": one_reference,
          "profile": one_profile, "requirements": one_requirements}[kind]
    result = fn(**kw)
    print(json.dumps(result | _peak_mb()))


# -- the suite ---------------------------------------------------------------------------------------
def measure(kind: str, **kw) -> dict:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, str(Path(__file__)), "--one", kind, json.dumps(kw)],
                          capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
        print(f"  {kind} {kw}: FAILED: {' / '.join(tail)}", flush=True)
        return {"error": "\n".join(tail), "args": kw}
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["process_seconds"] = round(wall, 2)
    print(f"  {kind} {kw}: {wall:.1f} s", flush=True)
    return result


def fit_exponent(scales, values) -> float | None:
    """a in values ~ (1/scale)^a, least squares on the logarithms."""
    pts = [(math.log(1 / s), math.log(v)) for s, v in zip(scales, values) if v and v > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)


def environment() -> dict:
    import cffi
    import numpy
    import sympy

    import generator
    from generator.cores import usable_cpus

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    except OSError:
        commit = ""
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        import distributed
        dask_version = distributed.__version__
    except ImportError:
        dask_version = None
    return {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "commit": commit, "ivdesign": generator.__version__, "python": platform.python_version(),
            "numpy": numpy.__version__, "sympy": sympy.__version__, "cffi": cffi.__version__,
            "distributed": dask_version, "cpu": cpu, "cores": os.cpu_count(),
            "usable_cpus": usable_cpus(), "platform": platform.platform()}


def suite(quick: bool) -> dict:
    out: dict = {"environment": environment(), "quick": quick}
    print("evaluator", flush=True)
    out["evaluator"] = measure("evaluator", pairs=20_000 if quick else 100_000, repeat=3 if quick else 7)

    print("paper's example (active wrist, one core)", flush=True)
    paper_scale = 2.0 if quick else 1.0
    out["paper"] = {p: measure("solve", poses=p, eps_scale=paper_scale) for p in PAPER_POSES}

    print("growth against 1/epsilon", flush=True)
    growth = {"points": [4, 2, 1.41, 1, 0.71] if quick else [2, 1.41, 1, 0.71, 0.5],
              "segments": [8, 4, 2.83, 2] if quick else [4, 2, 1.41, 1]}
    out["growth"] = {}
    for poses, scales in growth.items():
        runs = [measure("solve", poses=poses, eps_scale=s) for s in scales]
        ok = [(s, r) for s, r in zip(scales, runs) if "error" not in r]
        out["growth"][poses] = {
            "scales": scales, "runs": runs,
            "boxes_exponent": fit_exponent([s for s, _ in ok], [r["boxes_tested"] for _, r in ok]),
            "seconds_exponent": fit_exponent([s for s, _ in ok if s <= 2], [r["seconds"] for s, r in ok if s <= 2]),
        }

    print("jobs scaling (whole workspace box)", flush=True)
    base = out["paper"]["box"]
    jobs = {"1 process": base,
            "2 processes": measure("solve", poses="box", eps_scale=paper_scale, jobs=2),
            "dask local, 2 workers": measure("solve", poses="box", eps_scale=paper_scale, jobs=2, dask=True)}
    for r in jobs.values():
        if "error" not in r and "error" not in base:
            r["speedup"] = base["seconds"] / r["seconds"]
            r["same_volumes"] = all(math.isclose(r["volumes"][c], base["volumes"][c], rel_tol=1e-9)
                                    for c in ("feasible", "neglected", "infeasible"))
    out["jobs"] = jobs

    print("profile", flush=True)
    out["profile"] = {p: measure("profile", poses=p) for p in PAPER_POSES}

    print("forms (check points)", flush=True)
    out["forms"] = {f: measure("solve", poses="points", eps_scale=paper_scale, form=f)
                    for f in ("natural", "rationalized", "best", "natural+best", "rationalized+best")}

    print("requirements and valid boxes", flush=True)
    out["requirements"] = measure("requirements", eps_scale=paper_scale)

    print("pure-Python reference", flush=True)
    out["reference"] = measure("reference", eps_scale=6.0 if quick else 3.0, varpi=0.25)
    return out


# -- the Markdown table --------------------------------------------------------------------------------
def _pct(x) -> str:
    return f"{100 * x:.1f}%"


def _solve_row(label: str, r: dict) -> str:
    if "error" in r:
        return f"| {label} | failed: {r['error'].splitlines()[-1]} | | | | | | |"
    s = r["shares"]
    return (f"| {label} | {r['seconds']:.2f} | {r['boxes_tested']:,} | {r['classified_boxes']:,} | "
            f"{_pct(s['feasible'])} | {_pct(s['neglected'])} | {_pct(s['infeasible'])} | {r['peak_rss_mb']:.0f} |")


SOLVE_HEAD = ("| run | seconds | design boxes tested | boxes classified | feasible | neglected | infeasible | "
              "peak memory (MB) |\n|---|---|---|---|---|---|---|---|")


def markdown(res: dict) -> str:
    env = res["environment"]
    lines = [f"# ivdesign benchmark suite{' (quick settings)' if res['quick'] else ''}", "",
             f"{env['date']}, commit {env['commit'][:12]}, ivdesign {env['ivdesign']}, Python {env['python']}, "
             f"numpy {env['numpy']}, {env['cpu']} ({env['cores']} cores, {env.get('usable_cpus', '?')} usable). "
             "Active wrist (Hao & Merlet 2005).", ""]
    ev = res["evaluator"]
    lines += ["## Evaluator", ""]
    if "error" in ev:
        lines += [f"failed: {ev['error']}", ""]
    else:
        lines += ["| evaluation | ns per pair | pairs per second |", "|---|---|---|",
                  f"| interval classification, {ev['constraints']} constraints | {ev['interval_classification_ns']:.0f} "
                  f"| {ev['interval_pairs_per_second'] / 1e6:.2f} M |",
                  f"| interval, with enclosures (arrays reused) | {ev['interval_enclosures_reused_ns']:.0f} | |",
                  f"| interval, 8 pose boxes per design box | {ev['eight_poses_per_box_ns']:.0f} | |",
                  f"| interval, 8 pose boxes per design box, pose part precomputed | "
                  f"{ev['eight_poses_per_box_pose_part_ns']:.0f} | |",
                  f"| double-precision point, same program | {ev['point_ns']:.0f} | |", "",
                  f"Ratio interval / point: {ev['ratio_interval_point']:.2f} ({ev['pairs']:,} random box pairs, "
                  f"best of {ev['repeat']}).", ""]
    lines += ["## The paper's example, one core", "", SOLVE_HEAD]
    lines += [_solve_row(f"{p}, epsilon x {res['paper'][p].get('eps_scale', '?')}", res["paper"][p]) for p in PAPER_POSES]
    lines += ["", "## Growth against 1/epsilon", ""]
    for poses, g in res["growth"].items():
        a, b = g["boxes_exponent"], g["seconds_exponent"]
        fit = f"{poses}: design boxes ~ (1/epsilon)^{a:.2f}" if a is not None else f"{poses}:"
        if b is not None:
            fit += f", seconds ~ (1/epsilon)^{b:.2f} (fitted on the runs with epsilon x <= 2)"
        lines += [fit, "", SOLVE_HEAD]
        lines += [_solve_row(f"{poses}, epsilon x {s:g}", r) for s, r in zip(g["scales"], g["runs"])]
        lines += [""]
    lines += ["## Jobs (whole workspace box)", "", "| engine | seconds | speed-up | same volumes | peak memory, "
              "parent / largest worker (MB) |", "|---|---|---|---|---|"]
    for name, r in res["jobs"].items():
        if "error" in r:
            lines.append(f"| {name} | failed: {r['error'].splitlines()[-1]} | | | |")
        else:
            lines.append(f"| {name} | {r['seconds']:.2f} | {r.get('speedup', 1.0):.2f} | {r.get('same_volumes', True)} "
                         f"| {r['peak_rss_mb']:.0f} / {r['workers_peak_rss_mb']:.0f} |")
    lines += ["", "## Where the time goes (one core, paper's epsilon)", "",
              "| run | wall (s) | compiled module: evaluations (s) | compiled module: bookkeeping (s) | elsewhere "
              "(Python and numpy) |", "|---|---|---|---|---|"]
    for p, r in res["profile"].items():
        if "error" not in r:
            lines.append(f"| {p} | {r['wall_seconds']:.2f} | {r.get('evaluation_seconds', r['module_seconds']):.2f} "
                         f"| {r.get('bookkeeping_seconds', 0.0):.2f} | {_pct(r['python_share'])} |")
    lines += ["", "## Forms (check points)", "", SOLVE_HEAD]
    lines += [_solve_row(f, r) for f, r in res["forms"].items()]
    req = res.get("requirements", {})
    lines += ["", f"## Valid boxes: --require {req.get('require', '?')} on the check segments", ""]
    if "error" in req or not req:
        lines += [f"failed: {req.get('error', 'not run')}"]
    else:
        lines += ["| accuracy test / way | seconds | design boxes tested | valid | neglected | infeasible |",
                  "|---|---|---|---|---|---|"]
        for name, r in req["runs"].items():
            sh = r["shares"]
            lines.append(f"| {name} | {r['seconds']:.2f} | {r['boxes_tested']:,} | {_pct(sh['feasible'])} | "
                         f"{_pct(sh['neglected'])} | {_pct(sh['infeasible'])} |")
            for run in r["requirement_runs"]:
                t = run["shares"]
                lines.append(f"| &nbsp;&nbsp;{run['requirement']} alone or in turn | {run['seconds']:.2f} | "
                             f"{run['boxes_tested']:,} | {_pct(t['feasible'])} | {_pct(t['neglected'])} | "
                             f"{_pct(t['infeasible'])} |")
    ref = res["reference"]
    lines += ["", "## Pure-Python reference (mpmath intervals, the paper's loops), check segments", ""]
    if "error" in ref:
        lines += [f"failed: {ref['error']}"]
    else:
        lines += ["| implementation | seconds | design boxes tested | feasible | neglected | infeasible |",
                  "|---|---|---|---|---|---|"]
        for name in ("ivdesign", "reference"):
            r = ref[name]
            lines.append(f"| {name} | {r['seconds']:.2f} | {r['boxes_tested']:,} | {_pct(r['shares']['feasible'])} | "
                         f"{_pct(r['shares']['neglected'])} | {_pct(r['shares']['infeasible'])} |")
        lines += ["", f"epsilon x {ref['eps_scale']:g}, varpi {ref['varpi']:g}: time ratio {ref['time_ratio']:,.0f}."]
    return "\n".join(lines) + "\n"


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        run_one(sys.argv[2:])
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/bench", help="folder for suite.json and suite.md")
    ap.add_argument("--quick", action="store_true", help="coarser settings (a few minutes)")
    args = ap.parse_args()
    res = suite(args.quick)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "suite.json").write_text(json.dumps(res, indent=1) + "\n")
    (out / "suite.md").write_text(markdown(res))
    print(f"written: {out / 'suite.json'}, {out / 'suite.md'}")


if __name__ == "__main__":
    main()
