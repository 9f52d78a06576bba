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

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import cffi
from cffi.recompiler import make_c_source

from . import __version__
from .cache import default_cache_dir, locked, write_index
from .errors import BuildError, CompilerError, CompilerNotFoundError
from .module import CompiledModule, load_module
from .render import Generated, generate
from .toolchain import (INTERVAL_FLAGS, OPTIMIZE_FLAGS, WRAPPER_FLAGS, check_flags, compiler_identity,
                        find_compiler, user_cflags)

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
    """The compiled module for `generated`, from the cache or built now (and indexed by the
    architecture's source hash, for `cache.find_cached`)."""
    spec = build_spec(generated, extra_cflags)
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    start = time.perf_counter()
    module, hit = obtain_spec(spec, cache)
    if generated.source_sha256:
        write_index(cache, generated.source_sha256, extra_cflags, spec.entry_name, spec.module_name, spec.key,
                    generated.plan.selection)
    return module.with_build_info(cache_hit=hit, seconds=time.perf_counter() - start)


def obtain_spec(spec: BuildSpec, cache: Path) -> tuple[CompiledModule, bool]:
    """(module, cache hit) for a build spec."""
    entry = cache / spec.entry_name
    module = _try_load(entry, spec)
    if module is not None:
        return module, True
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot create the cache folder {cache}: {exc.strerror}") from None
    with locked(cache / f"{spec.entry_name}.lock"):
        module = _try_load(entry, spec)  # another process may have built it meanwhile
        if module is not None:
            return module, True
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
             "ivdesign": __version__, "cffi": cffi.__version__,
             # what another machine needs to build the same module (see Recipe)
             "name": spec.generated.name, "files": sorted(spec.generated.files), "cdef": spec.generated.cdef},
            indent=1) + "\n")
        os.replace(scratch, entry)
        return load_module(entry, spec.module_name, spec.key), False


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
                         extra_cflags: list[str] | tuple[str, ...] = (), form: str = "natural") -> CompiledModule:
    """Generate the C for an Architecture (its constraints in `form`) and return its compiled module."""
    return build(generate(arch, form), cache_dir=cache_dir, extra_cflags=extra_cflags)
