"""The designer's loop on the active wrist, against a previous revision timed in the same run.

Each step is one `ivdesign` command in a process of its own, on a cache folder of its own (wall seconds):
  cold           `gen` with an empty cache (the fixed C is compiled too: once per toolchain)
  first build    `gen` with only the fixed C compiled (the first module of an architecture)
  unchanged gen  `gen` again (the file is unchanged)
  unchanged solve  `solve --poses points --max-boxes 1` (how long before solving starts, roughly)
  edited epsilon `gen` after changing one epsilon in the file
  edited constraint  `gen` after changing one constraint (J^-1's units are reused)
  rationalized+best  the first module with `--form rationalized+best`, after the natural one
  forms          the first `forms active_wrist` (after the natural module)
The baseline (default: the last commit before these changes, f83ba71) runs the same commands from a
checkout of its own; a command it lacks is left out, a step over --timeout seconds is reported as such.

    python benchmarks/bench_loop.py [--baseline REV] [--no-baseline] [--timeout S]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASELINE = "f83ba71"
WRIST = ROOT / "architectures" / "active_wrist.py"


def _run(code: Path, cache: Path, cwd: Path, args: list[str], timeout: float) -> float | str:
    env = dict(os.environ, IVDESIGN_CACHE_DIR=str(cache), PYTHONPATH=str(code))
    start = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-m", "ivdesign", *args], cwd=cwd, env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"> {timeout:.0f}"
    if proc.returncode not in (0, 130):
        return f"failed: {(proc.stderr or proc.stdout).strip().splitlines()[-1:]}"
    return round(time.perf_counter() - start, 2)


def _compile_fixed(code: Path, cache: Path) -> None:
    env = dict(os.environ, IVDESIGN_CACHE_DIR=str(cache), PYTHONPATH=str(code))
    subprocess.run([sys.executable, "-c", "from generator.build.compile import compile_fixed; compile_fixed()"],
                   env=env, check=True, capture_output=True)


def steps(code: Path, work: Path, timeout: float, has_fixed: bool) -> dict:
    """The loop's figures for the code at `code` (a checkout), in the scratch folder `work`."""
    out: dict = {}
    arch = work / "active_wrist.py"
    shutil.copyfile(WRIST, arch)
    cold = work / "cache-cold"
    out["cold"] = _run(code, cold, work, ["gen", str(arch), "-q"], timeout)
    cache = work / "cache"
    if has_fixed:
        _compile_fixed(code, cache)
    out["first build"] = _run(code, cache, work, ["gen", str(arch), "-q"], timeout)
    out["unchanged gen"] = _run(code, cache, work, ["gen", str(arch), "-q"], timeout)
    out["unchanged solve"] = _run(code, cache, work, ["solve", str(arch), "--poses", "points", "--max-boxes", "1",
                                                      "-q", "--out", str(work / "r.npz")], timeout)
    text = WRIST.read_text()
    edited = work / "edited_epsilon.py"
    edited.write_text(text.replace("epsilon={R: 10,", "epsilon={R: 9,"))
    assert edited.read_text() != text
    out["edited epsilon"] = _run(code, cache, work, ["gen", str(edited), "-q"], timeout)
    edited = work / "edited_constraint.py"
    edited.write_text(text.replace("rho[i] <= s ", "rho[i] <= s - 1 "))
    out["edited constraint"] = _run(code, cache, work, ["gen", str(edited), "-q"], timeout)
    out["rationalized+best"] = _run(code, cache, work, ["solve", str(arch), "--poses", "points", "--max-boxes", "1",
                                                        "--form", "rationalized+best", "-q",
                                                        "--out", str(work / "rb.npz")], timeout)
    out["forms"] = _run(code, cache, work, ["forms", str(arch), "-q"], timeout)
    return out


def measure(baseline: str | None = BASELINE, timeout: float = 1200.0) -> dict:
    res: dict = {"baseline": baseline, "timeout": timeout}
    with tempfile.TemporaryDirectory(prefix="ivd-loop-") as tmp:
        tmp = Path(tmp)
        (tmp / "now").mkdir()
        res["now"] = steps(ROOT, tmp / "now", timeout, True)
        if baseline:
            old = tmp / "baseline-code"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), baseline], check=True,
                           capture_output=True)
            try:
                (tmp / "then").mkdir()
                res["then"] = steps(old, tmp / "then", timeout, False)
            finally:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True)
    return res


def table(res: dict) -> str:
    then = res.get("then", {})
    lines = ["| step | now (s) | " + (f"{res['baseline']} (s) | ratio |" if then else ""),
             "|---|---|" + ("---|---|" if then else "")]
    for step, now in res["now"].items():
        row = f"| {step} | {now} |"
        if then:
            old = then.get(step, "")
            ratio = f"{old / now:.1f}" if isinstance(old, float) and isinstance(now, float) and now > 0 else ""
            row += f" {old} | {ratio} |"
        lines.append(row)
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default=BASELINE, help=f"the revision to compare with (default {BASELINE})")
    ap.add_argument("--no-baseline", action="store_true", help="time this code only")
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds before a step is given up (default 1200)")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    args = ap.parse_args()
    res = measure(None if args.no_baseline else args.baseline, args.timeout)
    print(table(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
