"""The C toolchain: which compiler, with which flags (no sympy, no cffi: cheap to import).

The interval flags are not negotiable: never -ffast-math, and the rounding-mode flags come after the
user's own (the last flag wins); flags that would undo them are refused.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess

from .errors import BuildError, CompilerNotFoundError

OPTIMIZE_FLAGS = ("-O2",)
# Generated code that is long and run less often (J^-1 and its derivative programs, which also call the
# primitives rather than inline them: templates/runtime/ivcold.h): compiled at -O1, about twice as fast
# to compile, with 6% more instructions executed in the accuracy tests on the wrist.
COLD_FLAGS = ("-O1",)
INTERVAL_FLAGS = ("-fPIC", "-std=c99", "-frounding-math", "-fno-fast-math", "-ffp-contract=off",
                  "-fno-math-errno")
UNSAFE_FLAGS = ("-ffast-math", "-Ofast", "-ffinite-math-only", "-fno-rounding-math", "-fassociative-math",
                "-freciprocal-math", "-fno-signed-zeros", "-funsafe-math-optimizations", "-fno-trapping-math",
                "-ffp-contract=fast", "-ffp-contract=on", "-mdaz-ftz", "-ffp-model=fast")


def check_flags(flags: list[str] | tuple[str, ...], origin: str) -> None:
    """Refuse compiler flags that would let the compiler break outward rounding."""
    for flag in flags:
        if flag in UNSAFE_FLAGS or flag.startswith("-ffast-math"):
            raise BuildError(f"{origin}: {flag} is refused: it lets the compiler ignore the rounding "
                             "direction or NaN checks, which would make interval bounds unsound")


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
