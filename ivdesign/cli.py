"""The `ivdesign` command line: the last stage of the pipeline.

    sympy file -> generator (gen) -> compiled module -> evaluation (eval) / kernel

A user's mistake (a bad architecture file, a bad option, no compiler, a compiler error) prints one
clear message and exits with status 2; nothing is overwritten. A traceback means a bug of ours.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from generator import __version__
from generator.errors import IvdesignError

DESCRIPTION = """\
ivdesign certifies the designs of parallel robots with interval analysis (Hao & Merlet 2005).

An architecture file describes a mechanism with sympy: design parameters with their allowed ranges,
pose parameters with the workspace, and constraints g(P, Q) <= 0. `ivdesign gen` turns it into
specialised C code that computes guaranteed enclosures of every constraint over boxes of designs and
poses, and compiles it. FILE is a path to an architecture file or the name of a bundled one (see
`ivdesign list`). Architecture files are Python and run when loaded: use only files you trust.
"""

EPILOG = """\
examples:
  ivdesign list
  ivdesign gen active_wrist                      # writes build/active_wrist/active_wrist.c
  ivdesign gen my_robot.py --build-dir out/
  ivdesign eval active_wrist --design 'R=520:530,l=800:810' --pose 'x=-10:10,phi1=-1deg:1deg'

environment:
  IVDESIGN_CACHE_DIR   where compiled modules are cached (default ~/.cache/ivdesign)
  IVDESIGN_CFLAGS      extra C compiler flags, e.g. -march=native
  CC                   the C compiler (default: cc or gcc on PATH)
"""


class UsageError(IvdesignError):
    """A bad command-line value."""


# -- helpers ---------------------------------------------------------------------------------------
def _number(text: str, item: str) -> float:
    text = text.strip()
    scale = 1.0
    if text.endswith("deg"):
        text, scale = text[:-3], math.pi / 180
    try:
        value = float(text) * scale
    except ValueError:
        raise UsageError(f"{item}: {text!r} is not a number (write 12.5, 1e3 or 15deg)") from None
    if not math.isfinite(value):
        raise UsageError(f"{item}: {text!r} is not finite")
    return value


def parse_box(spec: str | None, params: list[dict], option: str) -> tuple[list[float], list[float]]:
    """NAME=LO:HI (or NAME=VALUE) items separated by commas; unnamed parameters take their full range."""
    lo = [p["lo"] for p in params]
    hi = [p["hi"] for p in params]
    if not spec:
        return lo, hi
    names = [p["name"] for p in params]
    for item in spec.split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise UsageError(f"{option}: {item!r} should read NAME=LO:HI or NAME=VALUE")
        name, value = (s.strip() for s in item.split("=", 1))
        if name not in names:
            raise UsageError(f"{option}: {name!r} is not a parameter here (parameters: {', '.join(names)})")
        k = names.index(name)
        if ":" in value:
            a, b = value.split(":", 1)
            lo[k], hi[k] = _number(a, f"{option} {name}"), _number(b, f"{option} {name}")
        else:
            lo[k] = hi[k] = _number(value, f"{option} {name}")
        if lo[k] > hi[k]:
            raise UsageError(f"{option} {name}: reversed range {lo[k]:g} > {hi[k]:g}")
    return lo, hi


def _say(quiet: bool, text: str = "") -> None:
    if not quiet:
        print(text)


def _shown(path: Path) -> str:
    """A path relative to the current folder when it lies below it, else absolute."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if rel.startswith("..") else rel


# -- commands -----------------------------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    from generator.loader import bundled_architectures

    for name, path in bundled_architectures().items():
        print(f"{name:20s} {path}")
    return 0


def _compile(args: argparse.Namespace):
    """Load, validate, generate and compile: everything that can fail, before anything is written."""
    from generator import generate, load_architecture
    from generator.build import build

    arch = load_architecture(args.file)
    generated = generate(arch)
    cflags = args.cflags.split() if getattr(args, "cflags", None) else []
    module = build(generated, cache_dir=args.cache_dir, extra_cflags=cflags)
    return arch, generated, module


def cmd_gen(args: argparse.Namespace) -> int:
    from generator.build import write_sources

    start = time.perf_counter()
    arch, generated, module = _compile(args)
    folder = Path(args.build_dir) if args.build_dir else Path("build") / arch.name
    paths = write_sources(generated, folder)
    kinds = {}
    for c in arch.constraints:
        kinds[c.kind] = kinds.get(c.kind, 0) + 1
    q = args.quiet
    _say(q, f"ivdesign gen: {arch.name} ({_shown(Path(arch.file))})")
    _say(q, f"  parameters     {len(arch.design)} design ({', '.join(arch.design_names)}), "
            f"{len(arch.pose)} pose ({', '.join(arch.pose_names) or 'none'})")
    _say(q, f"  constraints    {len(arch.constraints)} ("
            + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) + ")")
    _say(q, f"  operations     {generated.plan.n_ops} after common-subexpression elimination")
    _say(q, f"  generated C    {_shown(paths[0])}  (with {', '.join(p.name for p in paths[1:])})")
    _say(q, f"  module         {module.path}")
    _say(q, f"  generation     {generated.seconds:.2f} s")
    if module.cache_hit:
        _say(q, f"  compilation    cache hit: module reused ({module.build_seconds:.2f} s)")
    else:
        _say(q, f"  compilation    {module.build_seconds:.2f} s")
    _say(q, f"  total          {time.perf_counter() - start:.2f} s")
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    import numpy as np

    from generator.module import SATISFIED, UNDECIDED, VIOLATED

    arch, _, module = _compile(args)
    dlo, dhi = parse_box(args.design, module.meta["design"], "--design")
    qlo, qhi = parse_box(args.pose, module.meta["pose"], "--pose")
    ev = module.evaluate(np.array(dlo), np.array(dhi), np.array(qlo), np.array(qhi))
    words = {VIOLATED: "violated", UNDECIDED: "undecided", SATISFIED: "satisfied"}
    print(f"ivdesign eval: {arch.name}, one (design box, pose box) pair "
          f"(module {'cached' if module.cache_hit else 'built'})")
    print("  design box: " + ", ".join(f"{n} [{a:.6g}, {b:.6g}]" for n, a, b in zip(module.design_names, dlo, dhi)))
    if module.pose_names:
        print("  pose box:   " + ", ".join(f"{n} [{a:.6g}, {b:.6g}]" for n, a, b in zip(module.pose_names, qlo, qhi)))
    width = max(len(n) for n in module.constraint_names)
    print(f"  {'constraint':{width}s}  {'g lower':>14s}  {'g upper':>14s}  status (g <= 0)")
    for j, name in enumerate(module.constraint_names):
        lo, hi, status = ev.lo[0, j], ev.hi[0, j], int(ev.status[0, j])
        note = ""
        if status == VIOLATED and np.isnan(lo):
            note = " (undefined on the whole box: cannot be assembled)"
        elif status == UNDECIDED and hi <= 0:
            note = " (undefined on part of the box)"
        print(f"  {name:{width}s}  {lo:14.6g}  {hi:14.6g}  {words[status]}{note}")
    print(f"  pair: {words[int(ev.pair[0])]}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ivdesign", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"ivdesign {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("list", help="list the bundled architectures")
    p.set_defaults(func=cmd_list)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("file", metavar="FILE", help="architecture file, or the name of a bundled one")
        p.add_argument("--cache-dir", metavar="DIR", default=None,
                       help="cache of compiled modules (default: $IVDESIGN_CACHE_DIR or ~/.cache/ivdesign)")
        p.add_argument("--cflags", metavar="FLAGS", default=None,
                       help="extra C compiler flags, e.g. '-march=native' (also $IVDESIGN_CFLAGS)")

    p = sub.add_parser("gen", help="generate and compile the C interval code of an architecture",
                       description="Validate FILE, generate its C interval code, compile it (or reuse the "
                                   "cached module) and write the C where you can read it.")
    common(p)
    p.add_argument("--build-dir", metavar="DIR", default=None,
                   help="where to write the generated C (default: build/<name>/ under the current folder)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_gen)

    p = sub.add_parser("eval", help="enclose every constraint over one design box and one pose box",
                       description="Evaluate the guaranteed enclosure [lower, upper] of every constraint g "
                                   "(g <= 0 means satisfied) over one design box and one pose box.")
    common(p)
    p.add_argument("--design", metavar="BOX", default=None,
                   help="NAME=LO:HI or NAME=VALUE items separated by commas (angles in radians, or with "
                        "a 'deg' suffix); parameters left out take their whole allowed range")
    p.add_argument("--pose", metavar="BOX", default=None,
                   help="the pose box, written the same way; left-out parameters span the workspace")
    p.set_defaults(func=cmd_eval)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except IvdesignError as exc:
        print(f"ivdesign: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ivdesign: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
