"""Building: generated C -> a compiled cffi module, cached on disk by the hash of everything that
affects the binary.

- Key: sha256 over the generated sources, the cffi declarations, the compiler and its version, the
  flags, the Python ABI, the cffi version and ivdesign's version. The module is named from the key
  (`_iv_<digest16>`), so two different modules never collide in one process.
- Cache: $IVDESIGN_CACHE_DIR, else $XDG_CACHE_HOME/ivdesign, else ~/.cache/ivdesign (or `cache_dir=`).
  One lock file per key (flock, released by the kernel if the process dies); the cache is checked again
  once the lock is held; the module is built in a scratch folder and moved into place with one rename;
  a cached module that fails to load is built again.
- cffi writes the wrapper C; we run the compiler ourselves so its errors come back whole: a
  `CompilerError` carries the command, the compiler's stderr and the path of the kept source.
"""
from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import json
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import cffi
from cffi.recompiler import make_c_source

from . import __version__
from .errors import BuildError, CompilerError, CompilerNotFoundError
from .module import CompiledModule, load_module
from .render import Generated, generate

# Never -ffast-math: interval bounds depend on the rounding mode set at run time. The safety flags come
# after the user's flags (the last one wins), and flags that would undo them are refused.
OPTIMIZE_FLAGS = ("-O2",)
INTERVAL_FLAGS = ("-fPIC", "-std=c99", "-frounding-math", "-fno-fast-math", "-ffp-contract=off",
                  "-fno-math-errno")
WRAPPER_FLAGS = ("-O2", "-fPIC")
UNSAFE_FLAGS = ("-ffast-math", "-Ofast", "-ffinite-math-only", "-fno-rounding-math", "-fassociative-math",
                "-freciprocal-math", "-fno-signed-zeros", "-funsafe-math-optimizations", "-fno-trapping-math",
                "-ffp-contract=fast", "-ffp-contract=on", "-mdaz-ftz", "-ffp-model=fast")


def check_flags(flags: list[str] | tuple[str, ...], origin: str) -> None:
    """Refuse compiler flags that would let the compiler break outward rounding."""
    for flag in flags:
        if flag in UNSAFE_FLAGS or flag.startswith("-ffast-math"):
            raise BuildError(f"{origin}: {flag} is refused: it lets the compiler ignore the rounding "
                             "direction or NaN checks, which would make interval bounds unsound")


def default_cache_dir() -> Path:
    env = os.environ.get("IVDESIGN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ivdesign"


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


@dataclass(frozen=True)
class BuildSpec:
    """Everything that determines the binary, and the key derived from it."""

    generated: Generated
    cc: tuple[str, ...]
    cflags: tuple[str, ...]
    key: str

    @property
    def digest(self) -> str:
        return self.key[:16]

    @property
    def module_name(self) -> str:
        return f"_iv_{self.digest}"

    @property
    def entry_name(self) -> str:
        return f"{self.generated.name}-{self.digest}"


def build_spec(generated: Generated, extra_cflags: list[str] | tuple[str, ...] = ()) -> BuildSpec:
    cc = find_compiler()
    check_flags(user_cflags(), "IVDESIGN_CFLAGS")
    check_flags(extra_cflags, "extra compiler flags")
    cflags = OPTIMIZE_FLAGS + tuple(user_cflags()) + tuple(extra_cflags) + INTERVAL_FLAGS
    h = hashlib.sha256()
    parts = {
        "ivdesign": __version__,
        "cffi": cffi.__version__,
        "soabi": sysconfig.get_config_var("SOABI") or "",
        "ext_suffix": sysconfig.get_config_var("EXT_SUFFIX") or "",
        "python_include": sysconfig.get_paths()["include"],
        "cc": cc,
        "cc_identity": compiler_identity(cc),
        "cflags": list(cflags),
        "wrapper_flags": list(WRAPPER_FLAGS),
        "cdef": generated.cdef,
        "files": sorted(generated.files.items()),
    }
    h.update(json.dumps(parts, sort_keys=True).encode())
    return BuildSpec(generated, tuple(cc), cflags, h.hexdigest())


@contextmanager
def _locked(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _run(cmd: list[str], cwd: Path, source: Path) -> None:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerNotFoundError(f"cannot run {cmd[0]!r}: {exc}") from None
    if proc.returncode != 0:
        raise CompilerError(cmd, proc.stderr + proc.stdout, str(source))


def _compile(spec: BuildSpec, folder: Path) -> None:
    """Write the sources into `folder` and compile them into the module there."""
    gen = spec.generated
    for name, text in gen.files.items():
        (folder / name).write_text(text)
    ffi = cffi.FFI()
    ffi.cdef(gen.cdef + "\nconst char *ivd_key(void);\n")
    preamble = '#include "ivd_api.h"\n' f'const char *ivd_key(void) {{ return "{spec.key}"; }}\n'
    wrapper = folder / f"{spec.module_name}.c"
    make_c_source(ffi, spec.module_name, preamble, str(wrapper), verbose=False)
    cc = list(spec.cc)
    module_c = folder / gen.module_file
    _run(cc + list(spec.cflags) + ["-c", module_c.name, "-o", "module.o"], folder, module_c)
    include = sysconfig.get_paths()["include"]
    _run(cc + list(WRAPPER_FLAGS) + [f"-I{include}", "-c", wrapper.name, "-o", "wrapper.o"], folder, wrapper)
    target = spec.module_name + (sysconfig.get_config_var("EXT_SUFFIX") or ".so")
    link = cc + ["-shared", "module.o", "wrapper.o", "-o", target, "-lm"]
    if sys.platform == "darwin":
        link[1:1] = ["-undefined", "dynamic_lookup"]
    _run(link, folder, module_c)
    for obj in ("module.o", "wrapper.o"):
        (folder / obj).unlink()


def _try_load(entry: Path, spec: BuildSpec) -> CompiledModule | None:
    if not entry.is_dir():
        return None
    try:
        return load_module(entry, spec.module_name, spec.key)
    except BuildError:
        return None


def build(generated: Generated, *, cache_dir: str | os.PathLike | None = None,
          extra_cflags: list[str] | tuple[str, ...] = ()) -> CompiledModule:
    """The compiled module for `generated`, from the cache or built now."""
    spec = build_spec(generated, extra_cflags)
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    entry = cache / spec.entry_name
    start = time.perf_counter()
    module = _try_load(entry, spec)
    if module is not None:
        return module.with_build_info(cache_hit=True, seconds=time.perf_counter() - start)
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot create the cache folder {cache}: {exc.strerror}") from None
    with _locked(cache / f"{spec.entry_name}.lock"):
        module = _try_load(entry, spec)  # another process may have built it meanwhile
        if module is not None:
            return module.with_build_info(cache_hit=True, seconds=time.perf_counter() - start)
        if entry.exists():  # present but does not load: corrupt, build again
            shutil.rmtree(entry)
        scratch = Path(tempfile.mkdtemp(prefix=f".build-{spec.entry_name}-", dir=cache))
        try:
            _compile(spec, scratch)
        except CompilerError as exc:
            kept = cache / f"failed-{spec.entry_name}"
            shutil.rmtree(kept, ignore_errors=True)
            os.replace(scratch, kept)
            source = kept / Path(exc.source).name
            raise CompilerError(exc.command, exc.stderr, str(source)) from None
        except BaseException:
            shutil.rmtree(scratch, ignore_errors=True)
            raise
        (scratch / "build.json").write_text(json.dumps(
            {"key": spec.key, "cc": list(spec.cc), "cflags": list(spec.cflags),
             "ivdesign": __version__, "cffi": cffi.__version__}, indent=1) + "\n")
        os.replace(scratch, entry)
        module = load_module(entry, spec.module_name, spec.key)
    return module.with_build_info(cache_hit=False, seconds=time.perf_counter() - start)


def write_sources(generated: Generated, folder: str | os.PathLike) -> list[Path]:
    """Write the generated C where a user can read it (each file replaced atomically)."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot create the build folder {folder}: {exc.strerror}") from None
    paths = []
    for name, text in generated.files.items():
        path = folder / name
        tmp = folder / f".{name}.tmp"
        tmp.write_text(text)
        os.replace(tmp, path)
        paths.append(path)
    return paths


def compile_architecture(arch, *, cache_dir: str | os.PathLike | None = None,
                         extra_cflags: list[str] | tuple[str, ...] = ()) -> CompiledModule:
    """Generate the C for an Architecture and return its compiled module (cached)."""
    return build(generate(arch), cache_dir=cache_dir, extra_cflags=extra_cflags)
