"""The cache folder and its indexes (no sympy: cheap to import).

The cache holds compiled modules (`<name>-<digest>/`, named by the hash of their C, compiler and flags:
compile.py), compiled objects (`objects/`) and three indexes, which find a module without generating its
C (sympy work):
- `index/`: by the architecture file's bytes (with the form, the compiler and the flags): the module
  and the description it is used with. An unchanged file is found here without running it.
- `shapes/`: by what shapes the C (signature.shape_key, with the compiler and the flags): after an edit
  that changes only numbers (ranges, epsilon, check points, ...), the file runs (sympy) but nothing is
  generated or compiled. A module whose C depends on the ranges is indexed with them.
- `units/`: the generated units of J^-1 and its derivative programs by signature.jinv_key: they are the
  same whatever the form and the constraints.
Every record is checked before use (the module's key); one that does not fit is ignored. An
architecture file that imports helpers from other files is indexed by its own bytes only: after changing
a helper, run `ivdesign gen --regenerate` to refresh the index.
"""
from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import os
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

from .. import __version__
from ..emit import runtime
from ..errors import BuildError
from ..model.description import Description
from .module import CompiledModule, load_module
from .toolchain import check_flags, compiler_identity, find_compiler, user_cflags


def default_cache_dir() -> Path:
    env = os.environ.get("IVDESIGN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ivdesign"


def cache_folder(cache_dir=None) -> Path:
    return Path(cache_dir) if cache_dir is not None else default_cache_dir()


@contextmanager
def locked(path: Path):
    """An exclusive lock on `path` (flock: released by the system if the process dies)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def generator_sources() -> list[tuple[str, Path]]:
    """(name, path) of the Python sources and templates that write the C: every module of the generator's
    stages (its subfolders too), then the templates (the fixed C of templates/runtime/ is runtime.digest()'s);
    each named by its path from the folder above the package."""
    out = []
    for folder, files in ((Path(__file__).parents[1], "**/*"), (Path(str(resources.files("templates"))), "*")):
        found = [(path.relative_to(folder.parent).as_posix(), path) for path in folder.glob(files)
                 if path.suffix in (".py", ".j2") and path.is_file()]
        out += sorted(found)
    return out


@functools.lru_cache(maxsize=None)
def generator_digest() -> str:
    """sha256 over the code that writes the C: the generator's Python sources, the templates, the fixed C."""
    h = hashlib.sha256()
    for name, path in generator_sources():
        h.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(runtime.digest().encode())
    return h.hexdigest()


def _toolchain(extra_cflags) -> list:
    check_flags(user_cflags(), "IVDESIGN_CFLAGS")
    check_flags(extra_cflags, "extra compiler flags")
    cc = find_compiler()
    return [cc, compiler_identity(cc), user_cflags(), list(extra_cflags)]


def _key(*parts) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:32]


def _write(path: Path, record: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record, sort_keys=True) + "\n")
    os.replace(tmp, path)


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _module(cache: Path, record: dict | None, description: Description | None) -> CompiledModule | None:
    """The module a record names, with a description; None when it does not load or does not fit."""
    if record is None:
        return None
    try:
        module = load_module(cache / record["entry"], record["module"], record["key"])
        return module.with_description(description)
    except (KeyError, TypeError, BuildError):
        return None


def _entry(module: CompiledModule) -> dict:
    return {"entry": module.path.parent.name, "module": module.path.name.split(".")[0], "key": module.key}


# -- by source ----------------------------------------------------------------------------------------
def _index_path(cache: Path, source_sha256: str, extra_cflags, form: str) -> Path:
    return cache / "index" / f"{_key(__version__, generator_digest(), source_sha256, form, _toolchain(extra_cflags))}.json"


def write_index(cache: Path, module: CompiledModule, extra_cflags=(), form: str = "natural") -> None:
    """Index a module (with its description) by the architecture source it was made from."""
    d = module.description
    _write(_index_path(cache, d.source_sha256, extra_cflags, form),
           _entry(module) | {"form": form, "description": d.to_json()})


def find_cached(source_sha256: str, *, cache_dir: str | os.PathLike | None = None,
                extra_cflags=(), form: str = "natural") -> CompiledModule | None:
    """The compiled module of an architecture source, from the index, without running the file or
    generating anything; None when there is none (or it does not load)."""
    cache = cache_folder(cache_dir)
    record = _read(_index_path(cache, source_sha256, extra_cflags, form))
    if record is None:
        return None
    try:
        description = Description.from_json(record["description"])
    except (KeyError, BuildError):
        return None
    module = _module(cache, record, description)
    if module is None or description.source_sha256 != source_sha256 or module.meta.get("form", "natural") != form:
        return None
    return module.with_build_info(cache_hit=True, seconds=0.0)


# -- by shape -----------------------------------------------------------------------------------------
def _shape_path(cache: Path, shape_key: str, extra_cflags, ranges: str | None = None) -> Path:
    return cache / "shapes" / f"{_key(shape_key, ranges, _toolchain(extra_cflags))}.json"


def find_shape(cache: Path, shape_key: str, description: Description, ranges_key: str,
               extra_cflags=()) -> CompiledModule | None:
    """A module already built for this shape (signature.shape_key), with the given description; for a
    module whose C depends on the ranges, only one built with the same ranges."""
    record = _read(_shape_path(cache, shape_key, extra_cflags))
    if record is not None and record.get("range_dependent"):
        record = _read(_shape_path(cache, shape_key, extra_cflags, ranges_key))
    module = _module(cache, record, description)
    return None if module is None else module.with_build_info(cache_hit=True, seconds=0.0)


def write_shape(cache: Path, shape_key: str, module: CompiledModule, range_dependent: bool, ranges_key: str,
                extra_cflags=()) -> None:
    _write(_shape_path(cache, shape_key, extra_cflags), {"range_dependent": True} if range_dependent
           else _entry(module) | {"range_dependent": False})
    if range_dependent:
        _write(_shape_path(cache, shape_key, extra_cflags, ranges_key), _entry(module))


# -- J^-1's generated units ---------------------------------------------------------------------------------
def _units_path(cache: Path, jinv_key: str) -> Path:
    return cache / "units" / f"{jinv_key[:32]}.json"


def find_units(cache: Path, jinv_key: str) -> dict | None:
    """{"files": {name: text}, "meta": {...}} of J^-1's units, or None."""
    record = _read(_units_path(cache, jinv_key))
    return record if record and isinstance(record.get("files"), dict) and "meta" in record else None


def write_units(cache: Path, jinv_key: str, files: dict, meta: dict) -> None:
    _write(_units_path(cache, jinv_key), {"files": files, "meta": meta})
