"""The `ivdesign` command line: the last stage of the pipeline.

    sympy file -> generator (gen) -> compiled module -> evaluation (eval) / kernel (solve, ...)

This module assembles the sub-commands of ivdesign/commands/ (one module per group, each with its
arguments next to its handler) and handles errors: a user's mistake (a bad architecture file, a bad
option, no compiler, a compiler error) prints one line `ivdesign: error: ...` and exits with status 2;
nothing is overwritten. A traceback means a bug of ours.
"""
from __future__ import annotations

import argparse
import sys

from generator import __version__
from generator.errors import IvdesignError

from .commands import GROUPS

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
  ivdesign solve active_wrist --poses segments   # feasible design boxes, results/active_wrist-segments.npz

environment:
  IVDESIGN_CACHE_DIR   where compiled modules are cached (default ~/.cache/ivdesign)
  IVDESIGN_CFLAGS      extra C compiler flags, e.g. -march=native
  CC                   the C compiler (default: cc or gcc on PATH)
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ivdesign", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"ivdesign {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in GROUPS:
        group.add_parser(sub)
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
    except OSError as exc:  # a file the system refused (disk full, permissions) after the checks
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"ivdesign: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ivdesign: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
