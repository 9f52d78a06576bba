"""The C toolchain: which compiler, with which flags (no sympy, no cffi: cheap to import).

The interval flags are not negotiable: never -ffast-math, and the rounding-mode flags come after the
user's own (the last flag wins). The user's flags ($IVDESIGN_CFLAGS, --cflags) are taken only from a
list of flags known to keep IEEE binary64 semantics: a flag that changes them makes interval bounds
unsound, often without a warning (-fsingle-precision-constant turns both bounds of pi into the float
0x1.921fb6p+1, above pi; -mfpmath=387 computes in extended precision and rounds twice), and there are
too many such flags, with new ones in each compiler release, to refuse them one by one.
"""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess

from ..errors import BuildError, CompilerNotFoundError

OPTIMIZE_FLAGS = ("-O2",)
# Generated code that is long and run less often (J^-1 and its derivative programs, which also call the
# primitives rather than inline them: templates/runtime/ivcold.h): compiled at -O1, about twice as fast
# to compile, with 6% more instructions executed in the accuracy tests on the wrist.
COLD_FLAGS = ("-O1",)
INTERVAL_FLAGS = ("-fPIC", "-std=c99", "-frounding-math", "-fno-fast-math", "-ffp-contract=off",
                  "-fno-math-errno")
# The macros the fixed C reads (templates/runtime: #ifndef NAME ... #define NAME default), to tune it.
MACROS = ("ACC_SPLIT_DELTA", "ACC_SPLIT_DEPTH", "CG_MONO_ROUNDS", "CT_FULL_BACKWARD", "FACE_ROUNDS",
          "GUARD_FACE_ROUNDS")
_NUMBER = r"[-+]?[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?"
# The flags a user may add, whole (re.fullmatch): optimisation levels, debugging information, warnings
# (not -Wl, -Wa, -Wp: options passed through to other tools), the target processor, code generation
# that leaves floating point alone (frame pointers, stack protection, unrolling, vectorisation: GCC and
# clang reorder floating-point operations only under the fast-math flags), and MACROS set to a number.
SAFE_FLAGS = (
    r"-O[0-3sgz]?",
    r"-g|-g[0-3]|-ggdb[0-3]?|-gdwarf(-[2-5])?",
    r"-w|-W(?![lap],)[A-Za-z0-9_=+,-]+|-pedantic(-errors)?",
    r"-m(arch|tune|cpu)=[A-Za-z0-9_.+-]+",
    r"-pipe",
    r"-f(no-)?(omit-frame-pointer|unroll-loops|tree-vectorize|stack-protector(-strong|-all)?|stack-clash-protection)",
    r"-fcf-protection(=(full|branch|return|none))?",
    rf"-D({'|'.join(MACROS)})(={_NUMBER})?",
)
_SAFE = re.compile("|".join(f"(?:{f})" for f in SAFE_FLAGS))
ALLOWED = ("-O0..-O3, -Os, -Og, -Oz; -g...; warnings -W..., -w; -march=, -mtune=, -mcpu=; -pipe; "
           "-f[no-]omit-frame-pointer, -f[no-]unroll-loops, -f[no-]tree-vectorize, stack and control-flow "
           f"protection; -DNAME=NUMBER for NAME in {', '.join(MACROS)}")


def check_flags(flags: list[str] | tuple[str, ...], origin: str) -> None:
    """Refuse any flag not known to keep IEEE binary64 semantics (SAFE_FLAGS): a BuildError in one line
    that names the flag, where it came from and what is accepted."""
    for flag in flags:
        if not _SAFE.fullmatch(flag):
            raise BuildError(f"{origin}: {flag} is refused: only compiler flags known to keep IEEE double "
                             f"precision (which the interval bounds rely on) are accepted: {ALLOWED}")


def find_compiler() -> list[str]:
    """The C compiler command: $CC if set, else cc or gcc on PATH."""
    env = os.environ.get("CC", "").strip()
    if env:
        cmd = shlex.split(env)
        if shutil.which(cmd[0]) is None:
            raise CompilerNotFoundError(f"the C compiler named by $CC ({cmd[0]!r}) was not found; "
                                        "install one (Debian: apt install gcc) or fix $CC")
        return cmd
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    raise CompilerNotFoundError("no C compiler found (looked for $CC, cc, gcc, clang on PATH); ivdesign "
                                "compiles the code it generates: install one (Debian: apt install gcc) "
                                "or set $CC")


_identity_cache: dict[tuple[str, ...], str] = {}


def compiler_identity(cc: list[str]) -> str:
    """The compiler's own version line (part of the cache key)."""
    key = tuple(cc)
    if key not in _identity_cache:
        try:
            out = subprocess.run(cc + ["--version"], capture_output=True, text=True, timeout=60)
            _identity_cache[key] = (out.stdout or out.stderr).splitlines()[0] if (out.stdout or out.stderr) else ""
        except OSError as exc:
            raise CompilerNotFoundError(f"the C compiler {cc[0]!r} cannot be run: {exc}") from None
    return _identity_cache[key]


def user_cflags() -> list[str]:
    """Extra flags from $IVDESIGN_CFLAGS (e.g. -march=native)."""
    return shlex.split(os.environ.get("IVDESIGN_CFLAGS", ""))
