"""Building: generated C -> a module (a shared library), cached on disk by the hash of everything that
affects the binary.

A module is linked from object files, each compiled once and cached by its own key, several at a time:
- the fixed C (generator/emit/runtime.py: bookkeeping, derivative forms, accuracy tests), the same for every
  architecture: compiled once per toolchain and flags;
- the generated translation units of the architecture (render.py): the constraints in their form, J^-1
  and, one per parameter, its derivative programs. A unit that does not change (J^-1 when only a form or
  a constraint changes) is not compiled again.

- Key of a module: sha256 over the generated units, the fixed C, the compiler and its version, the flags
  and ivdesign's version. The module is named from it (`_iv_<digest16>`).
- Cache: $IVDESIGN_CACHE_DIR, else $XDG_CACHE_HOME/ivdesign, else ~/.cache/ivdesign (or `cache_dir=`).
  One lock file per module key (flock, released by the kernel if the process dies); the cache is
  checked again once the lock is held; the module is linked in a scratch folder and moved into place
  with one rename; a cached module that fails to load is built again. Objects are written to a
  temporary name and renamed, so concurrent builds may share them.
- We run the compiler ourselves so its errors come back whole: a `CompilerError` carries the command,
  the compiler's stderr and the path of the kept source.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..cores import usable_cpus
from ..emit import runtime
from ..errors import BuildError, CompilerError, CompilerNotFoundError
from .cache import default_cache_dir, locked, write_index
from .module import CompiledModule, TapeRunner, library_name, load_module, load_tape_runner
from .toolchain import COLD_FLAGS, INTERVAL_FLAGS, OPTIMIZE_FLAGS, check_flags, compiler_identity, find_compiler, user_cflags


@dataclass(frozen=True)
class BuildSpec:
    """Everything that determines the binary, and the key derived from it."""

    name: str                        # the architecture's name (names the cache entry)
    units: tuple[tuple[str, str], ...]   # generated translation units: (file name, C text)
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
        return f"{self.name}-{self.digest}"


def toolchain(extra_cflags=()) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(compiler command, flags) for a build: the interval flags come last (the last flag wins)."""
    cc = find_compiler()
    check_flags(user_cflags(), "IVDESIGN_CFLAGS")
    check_flags(extra_cflags, "extra compiler flags")
    return tuple(cc), OPTIMIZE_FLAGS + tuple(user_cflags()) + tuple(extra_cflags) + INTERVAL_FLAGS


def _compilation_key(cc: tuple[str, ...], cflags: tuple[str, ...]) -> dict:
    return {"ivdesign": __version__, "cc": list(cc), "cc_identity": compiler_identity(list(cc)),
            "cflags": list(cflags), "runtime": runtime.digest(), "platform": sys.platform}


def spec_of(name: str, units: dict[str, str], extra_cflags=(), *, cc=None, cflags=None, key=None) -> BuildSpec:
    """The build spec of a module from its generated units (the toolchain and flags of this process, unless
    given, as a Recipe gives them)."""
    if cc is None:
        cc, cflags = toolchain(extra_cflags)
    if key is None:
        parts = _compilation_key(cc, cflags) | {"units": sorted(units.items())}
        key = hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()
    return BuildSpec(name, tuple(sorted(units.items())), tuple(cc), tuple(cflags), key)


# -- compiling ------------------------------------------------------------------------------------------
def _run(cmd: list[str], cwd: Path, source: Path) -> None:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerNotFoundError(f"cannot run {cmd[0]!r}: {exc}") from None
    if proc.returncode != 0:
        raise CompilerError(cmd, proc.stderr + proc.stdout, str(source))


def _object_path(cache: Path, file_name: str, text: str, cc, cflags) -> Path:
    parts = _compilation_key(cc, cflags) | {"file": file_name, "text": text}
    key = hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()
    return cache / "objects" / key[:2] / f"{key[2:34]}.o"


def unit_flags(cflags: tuple[str, ...], text: str) -> tuple[str, ...]:
    """The flags of one translation unit: a unit that includes ivcold.h (long, run less often) is compiled
    with toolchain.COLD_FLAGS instead of OPTIMIZE_FLAGS (the user's flags still come after)."""
    if '#include "ivcold.h"' in text and cflags[:len(OPTIMIZE_FLAGS)] == OPTIMIZE_FLAGS:
        return COLD_FLAGS + cflags[len(OPTIMIZE_FLAGS):]
    return cflags


def _compile_object(cache: Path, scratch: Path, file_name: str, text: str, cc, cflags) -> Path:
    """The object file of one translation unit: from the cache, or compiled now (in `scratch`)."""
    cflags = unit_flags(tuple(cflags), text)
    obj = _object_path(cache, file_name, text, cc, cflags)
    if obj.is_file():
        return obj
    source = scratch / file_name
    source.write_text(text)
    out = scratch / (file_name[:-2] + ".o")
    _run(_compile_command(cc, cflags, source.name, out.name), scratch, source)
    _store_object(out, obj)
    return obj


def _compile_command(cc, cflags, source: str, out: str) -> list[str]:
    """The command compiling one unit `source` (a name in the current folder) into `out`, with the unit's
    flags (unit_flags): the build's and the background's (FixedInBackground) alike."""
    return [*cc, *cflags, "-fvisibility=hidden", f"-I{runtime.folder()}", "-c", source, "-o", out]


def _store_object(out: Path, obj: Path) -> None:
    """The object `out` into the object cache at `obj`, by a temporary name and one rename (so that
    concurrent builds may share objects)."""
    obj.parent.mkdir(parents=True, exist_ok=True)
    tmp = obj.with_name(f".{obj.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    shutil.copyfile(out, tmp)
    os.replace(tmp, obj)


def compile_units(cache: Path, scratch: Path, units: list[tuple[str, str]], cc, cflags, jobs: int | None = None) -> list[Path]:
    """Object files of the units (file name, text), compiled `jobs` at a time (default: one per usable CPU).
    A CompilerError names the first unit that failed, generated units before the fixed ones."""
    jobs = jobs or usable_cpus()
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_compile_object, cache, scratch, name, text, cc, cflags) for name, text in units]
        errors = [f.exception() for f in futures]
    for exc in errors:
        if exc is not None:
            raise exc
    return [f.result() for f in futures]


def fixed_units() -> list[tuple[str, str]]:
    """The fixed C's translation units (file name, text)."""
    return [(name, runtime.text(name)) for name in runtime.SOURCES]


def compile_fixed(cache_dir=None, extra_cflags=()) -> list[Path]:
    """The fixed C's objects for this toolchain and these flags, compiled now if the cache lacks them
    (the first build of any module does it anyway)."""
    cache = Path(os.path.abspath(cache_dir if cache_dir is not None else default_cache_dir()))
    cc, cflags = toolchain(extra_cflags)
    cache.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=".build-fixed-", dir=cache))
    try:
        return compile_units(cache, scratch, fixed_units(), cc, cflags)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


TAPE_SOURCES = ("prims.c", "tape.c")  # what the tape runner links: the primitives and tape.c
# A process group of its own (so that `close` stops a lane's shell and its compiler together), in this
# session: a new session would be a new scheduler autogroup on Linux, where `nice` counts for nothing.
_OWN_GROUP = {"process_group": 0} if sys.version_info >= (3, 11) else {"preexec_fn": os.setpgrp}


class FixedInBackground:
    """The fixed C's missing objects, compiled at the lowest priority (`nice -n 19`) while this process
    does the sympy work of generating a module: the compilers take the CPU time that the generator leaves
    idle (its serial stretches) and almost none from it, and the build that follows finds the objects in
    the object cache. Two lanes of compilers one after the other, the tape runner's units first (--form
    best measures with them). Nothing here is waited for long nor reported: beside other work at the
    usual priority (a solve on every core) the compilers get almost no CPU, so `wait` gives them a
    bounded time, stores the objects they finished and, at the end, stops the others; whatever is
    missing (a unit that failed, a missing compiler) the build compiles itself at the usual priority,
    and reports as usual. The first wait tells whether they get CPU time: once one ran out of time, the
    last one does not wait at all. `close` (also on an error) stops what still runs. Without `nice` and
    `sh` on the PATH, nothing starts."""

    LANES = (TAPE_SOURCES + ("bookkeeping.c", "refine.c"), ("contract.c", "accuracy.c"))
    # seconds given to the compilers: by the first wait (the tape runner's units, compiled while the forms
    # are found: done by then on an idle core), by the last one after a first wait they met (then they
    # get CPU time, and the generator's is over), and by a last one without a first
    FIRST, AFTER_MET, ALONE = 1.0, 30.0, 2.0

    def __init__(self, cache_dir=None, extra_cflags=()):
        self.lanes: list[subprocess.Popen] = []
        self.objects: list[tuple[str, Path, Path, int]] = []   # (unit, scratch object, cache object, lane)
        self.scratch: Path | None = None
        self.starved: bool | None = None  # did a wait run out of time? (None: none has waited yet)
        nice, sh = shutil.which("nice"), shutil.which("sh")
        if nice is None or sh is None:
            return
        try:
            cc, cflags = toolchain(extra_cflags)
            cache = Path(os.path.abspath(cache_dir if cache_dir is not None else default_cache_dir()))
            texts = dict(fixed_units())
            lanes = [list(lane) for lane in self.LANES]
            lanes[-1] += [name for name in texts if not any(name in lane for lane in self.LANES)]
            for lane in lanes:
                steps = []
                for name in lane:
                    flags = unit_flags(cflags, texts[name])
                    obj = _object_path(cache, name, texts[name], cc, flags)
                    if obj.is_file():
                        continue
                    if self.scratch is None:
                        cache.mkdir(parents=True, exist_ok=True)
                        self.scratch = Path(tempfile.mkdtemp(prefix=".build-background-", dir=cache))
                    (self.scratch / name).write_text(texts[name])
                    out = name[:-2] + ".o"
                    cmd = _compile_command(cc, flags, name, out + ".part")
                    steps.append(" ".join(map(shlex.quote, cmd)) + f" && mv {out}.part {out}")
                    self.objects.append((name, self.scratch / out, obj, len(self.lanes)))
                if steps:
                    self.lanes.append(subprocess.Popen(
                        [nice, "-n", "19", sh, "-c", "; ".join(steps)], cwd=self.scratch, stdin=subprocess.DEVNULL,
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **_OWN_GROUP))
        except (OSError, BuildError):  # (the build compiles what is missing, and says why it cannot)
            self.close()
        except BaseException:
            self.close()
            raise

    def wait(self, names: tuple[str, ...] | None = None, patience: float | None = None) -> None:
        """Give the compilers of the units `names` (default: all) up to `patience` seconds (default: as the
        class says), store each of those objects compiled by then in the cache;
        waiting for all, then stop the rest (the build compiles what is missing)."""
        if patience is None:
            patience = (self.FIRST if names is not None else
                        self.ALONE if self.starved is None else 0.0 if self.starved else self.AFTER_MET)
        wanted = [o for o in self.objects if names is None or o[0] in names]
        deadline = time.monotonic() + patience
        try:
            for _, out, obj, lane in wanted:
                while not out.is_file() and self.lanes[lane].poll() is None and time.monotonic() < deadline:
                    time.sleep(0.005)
                if out.is_file():
                    _store_object(out, obj)
                elif self.lanes[lane].poll() is None:
                    self.starved = True
        except OSError:
            pass
        if self.starved is None and wanted:
            self.starved = False
        self.objects = [o for o in self.objects if o not in wanted]
        if names is None:
            self.close()

    def close(self) -> None:
        """Stop the lanes still running, shells and compilers (SIGTERM, which lets a compiler remove its
        temporary files, then SIGKILL for what is left after half a second), and remove the scratch folder."""
        groups = [lane.pid for lane in self.lanes if lane.poll() is None]
        for group in groups:
            _signal_group(group, signal.SIGTERM)
        deadline = time.monotonic() + 0.5
        while groups and time.monotonic() < deadline:
            for lane in self.lanes:
                lane.poll()  # (reaps the shells)
            groups = [g for g in groups if _signal_group(g, 0)]
            time.sleep(0.005)
        for group in groups:
            _signal_group(group, signal.SIGKILL)
        for lane in self.lanes:
            lane.wait()
        self.lanes, self.objects = [], []
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
            self.scratch = None


def _signal_group(group: int, sig) -> bool:
    """os.killpg, False when the group has no process left."""
    try:
        os.killpg(group, sig)
    except ProcessLookupError:
        return False
    except OSError:
        pass
    return True


def _link(spec: BuildSpec, scratch: Path, objects: list[Path]) -> Path:
    key_c = scratch / "ivd_key.c"
    key_c.write_text('#include "ivd_api.h"\n' f'const char *ivd_key(void) {{ return "{spec.key}"; }}\n')
    cc = list(spec.cc)
    _run(cc + list(spec.cflags) + [f"-I{runtime.folder()}", "-c", key_c.name, "-o", "ivd_key.o"], scratch, key_c)
    target = scratch / library_name(spec.module_name)
    link = cc + ["-shared"] + [str(o) for o in objects] + ["ivd_key.o", "-o", target.name, "-lm"]
    if sys.platform == "darwin":
        link[1:1] = ["-undefined", "dynamic_lookup"]
    _run(link, scratch, scratch / spec.units[0][0] if spec.units else key_c)
    return target


def _try_load(entry: Path, spec: BuildSpec) -> CompiledModule | None:
    if not entry.is_dir():
        return None
    try:
        return load_module(entry, spec.module_name, spec.key)
    except BuildError:
        return None


def obtain_spec(spec: BuildSpec, cache: Path) -> tuple[CompiledModule, bool]:
    """(module, cache hit) for a build spec."""
    cache = Path(os.path.abspath(cache))  # the compiler runs in a scratch folder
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
            objects = compile_units(cache, scratch, list(spec.units) + fixed_units(), spec.cc, spec.cflags)
            _link(spec, scratch, objects)
        except CompilerError as exc:
            kept = cache / f"failed-{spec.entry_name}"
            shutil.rmtree(kept, ignore_errors=True)
            for name in runtime.HEADERS:
                shutil.copyfile(runtime.folder() / name, scratch / name)
            os.replace(scratch, kept)
            source = kept / Path(exc.source).name
            raise CompilerError(exc.command, exc.stderr, str(source)) from None
        except BaseException:
            shutil.rmtree(scratch, ignore_errors=True)
            raise
        for name, text in spec.units:  # the sources beside the module: what another machine needs (Recipe)
            (scratch / name).write_text(text)
        for path in scratch.iterdir():
            if path.suffix == ".o" or path.name == "ivd_key.c":
                path.unlink()
        (scratch / "build.json").write_text(json.dumps(
            {"key": spec.key, "cc": list(spec.cc), "cflags": list(spec.cflags), "ivdesign": __version__,
             "name": spec.name, "files": [name for name, _ in spec.units]}, indent=1) + "\n")
        os.replace(scratch, entry)
        return load_module(entry, spec.module_name, spec.key), False


def tape_runner(cache_dir: str | os.PathLike | None = None, extra_cflags=()) -> TapeRunner:
    """The fixed C's tape runner alone (module.TapeRunner): linked once per toolchain and flags from the
    cached objects of TAPE_SOURCES, so that forms can be measured before anything of the architecture is
    compiled (forms.selection's 'best')."""
    cc, cflags = toolchain(extra_cflags)
    units = [(name, runtime.text(name)) for name in TAPE_SOURCES]
    parts = _compilation_key(cc, cflags) | {"tape runner": sorted(units)}
    spec = BuildSpec("tapes", (), cc, cflags, hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest())
    cache = Path(os.path.abspath(cache_dir if cache_dir is not None else default_cache_dir()))
    entry = cache / spec.entry_name
    try:
        return load_tape_runner(entry, spec.module_name, spec.key)
    except BuildError:
        pass
    cache.mkdir(parents=True, exist_ok=True)
    with locked(cache / f"{spec.entry_name}.lock"):
        try:
            return load_tape_runner(entry, spec.module_name, spec.key)
        except BuildError:
            shutil.rmtree(entry, ignore_errors=True)
        scratch = Path(tempfile.mkdtemp(prefix=f".build-{spec.entry_name}-", dir=cache))
        try:
            _link(spec, scratch, compile_units(cache, scratch, units, cc, cflags))
            for path in scratch.iterdir():
                if path.suffix == ".o" or path.name == "ivd_key.c":
                    path.unlink()
            os.replace(scratch, entry)
        except BaseException:
            shutil.rmtree(scratch, ignore_errors=True)
            raise
        return load_tape_runner(entry, spec.module_name, spec.key)


def build(generated, *, cache_dir: str | os.PathLike | None = None,
          extra_cflags: list[str] | tuple[str, ...] = ()) -> CompiledModule:
    """The compiled module for `generated` (render.Generated), from the cache or built now (and indexed
    by the architecture's source hash, for `cache.find_cached`)."""
    spec = spec_of(generated.name, generated.files, extra_cflags)
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    start = time.perf_counter()
    module, hit = obtain_spec(spec, cache)
    description = generated.description
    if description is not None:
        module = module.with_description(description)
        if description.source_sha256 and description.shape_key is not None:  # (the file's own module, whole:
            # not a measuring module of `ivdesign forms`, without the accuracy code, nor one without its shape)
            write_index(cache, module, extra_cflags, generated.plan.selection)
    return module.with_build_info(cache_hit=hit, seconds=time.perf_counter() - start)


def module_sources(module: CompiledModule) -> dict[str, str]:
    """The generated units a module was built from (kept in its cache entry), main file first."""
    folder = module.path.parent
    info = module.build_info()
    if info is None:
        raise BuildError(f"the cache entry {folder} has no readable build.json: run `ivdesign gen --regenerate`")
    try:
        files = {name: (folder / name).read_text() for name in info["files"]}
    except (OSError, KeyError) as exc:
        raise BuildError(f"the cache entry {folder} has no sources ({exc}): run `ivdesign gen --regenerate`") from None
    main = f"{module.meta['name']}.c"
    return {main: files[main]} | files if main in files else files


def write_sources(files: dict[str, str], folder: str | os.PathLike) -> list[Path]:
    """Write generated units (the first is the main file) where a user can read them, with the fixed C
    they include (each file replaced atomically): enough to compile the module by hand."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot create the build folder {folder}: {exc.strerror}") from None
    paths = []
    every = dict(files) | {name: runtime.text(name) for name in runtime.HEADERS + runtime.SOURCES}
    for name, text in every.items():
        path = folder / name
        tmp = folder / f".{name}.tmp"
        try:
            tmp.write_text(text)
            os.replace(tmp, path)
        except OSError as exc:
            raise BuildError(f"cannot write {path}: {exc.strerror}") from None
        paths.append(path)
    return paths
