"""The cache of compiled modules, and its index by architecture source (no sympy: cheap to import).

A module's cache entry is named by the hash of its generated C, compiler and flags (see build.py).
Generating the C needs sympy; to find an architecture's module without that cost, `build` also writes
an index entry keyed by the hash of the architecture file's bytes, the templates, the compiler and the
flags. `find_cached` reads it: the module found is checked (its key and its recorded source hash)
before use. An architecture file that imports helpers from other files is indexed by its own bytes
only: after changing a helper, run `ivdesign gen` (which always regenerates) to refresh the index.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import sysconfig
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

from . import __version__
from .errors import BuildError
from .module import CompiledModule, load_module
from .toolchain import check_flags, compiler_identity, find_compiler, user_cflags


def default_cache_dir() -> Path:
    env = os.environ.get("IVDESIGN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ivdesign"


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


def _templates_digest() -> str:
    h = hashlib.sha256()
    folder = resources.files("templates")
    for sub in (folder, folder / "runtime"):
        for f in sorted(sub.iterdir(), key=lambda f: f.name):
            if f.name.endswith((".j2", ".h", ".c")):
                h.update(f.name.encode())
                h.update(f.read_bytes())
    return h.hexdigest()


def index_key(source_sha256: str, extra_cflags=(), form: str = "natural") -> str:
    """The index key of an architecture source in a form, with this toolchain and these flags."""
    import cffi

    cc = find_compiler()
    parts = [__version__, source_sha256, form, _templates_digest(), cc, compiler_identity(cc),
             user_cflags(), list(extra_cflags), sysconfig.get_config_var("SOABI") or "", cffi.__version__]
    return hashlib.sha256(json.dumps(parts).encode()).hexdigest()


def write_index(cache: Path, source_sha256: str, extra_cflags, entry: str, module_name: str, key: str,
                form: str = "natural") -> None:
    folder = cache / "index"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{index_key(source_sha256, extra_cflags, form)[:32]}.json"
    tmp = folder / f".{path.name}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps({"entry": entry, "module": module_name, "key": key,
                               "source_sha256": source_sha256}) + "\n")
    os.replace(tmp, path)


def find_cached(source_sha256: str, *, cache_dir: str | os.PathLike | None = None,
                extra_cflags=(), form: str = "natural") -> CompiledModule | None:
    """The compiled module of an architecture source, from the index, without generating anything;
    None when there is none (or it does not load)."""
    check_flags(user_cflags(), "IVDESIGN_CFLAGS")
    check_flags(extra_cflags, "extra compiler flags")
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cache / "index" / f"{index_key(source_sha256, extra_cflags, form)[:32]}.json"
    try:
        record = json.loads(path.read_text())
        module = load_module(cache / record["entry"], record["module"], record["key"])
    except (OSError, ValueError, KeyError, BuildError):
        return None
    if module.meta.get("source_sha256") != source_sha256 or module.meta.get("form", "natural") != form:
        return None
    return module.with_build_info(cache_hit=True, seconds=0.0)
