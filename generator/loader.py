"""Loading an architecture file: a path, or the name of a bundled architecture.

An architecture file is Python and runs when loaded (like any Python module): load only files you trust.
Every problem is an `ArchitectureError` naming the file (and the line when there is one).
"""
from __future__ import annotations

import hashlib
import os
import sys
import traceback
from importlib import resources
from pathlib import Path

from .architecture import Architecture
from .errors import ArchitectureError


def bundled_architectures() -> dict[str, Path]:
    """Name -> path of the architecture files shipped with ivdesign."""
    folder = resources.files("architectures")
    return {Path(str(f)).stem: Path(str(f)) for f in sorted(folder.iterdir(), key=lambda f: f.name)
            if f.name.endswith(".py") and not f.name.startswith("_")}


def resolve(path_or_name: str | os.PathLike) -> Path:
    """The file meant by a path or a bundled name (raises ArchitectureError when there is none)."""
    text = os.fspath(path_or_name)
    path = Path(text)
    if path.is_file():
        return path
    looks_like_path = text.endswith(".py") or os.sep in text or "/" in text
    bundled = bundled_architectures()
    if not looks_like_path and text in bundled:
        return bundled[text]
    if path.exists():
        raise ArchitectureError("is not a file", file=text)
    names = ", ".join(bundled) or "none"
    hint = "" if looks_like_path else f" and no bundled architecture has this name (bundled: {names})"
    raise ArchitectureError(f"file not found{hint}", file=text)


def _line_in(tb, filename: str) -> int | None:
    """The last line of `filename` in a traceback."""
    line = None
    for frame in traceback.extract_tb(tb):
        if os.path.abspath(frame.filename) == filename:
            line = frame.lineno
    return line


def load_architecture(path_or_name: str | os.PathLike) -> Architecture:
    """Run an architecture file and return its validated `architecture` object."""
    path = resolve(path_or_name)
    shown = os.fspath(path_or_name) if Path(os.fspath(path_or_name)).is_file() else str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ArchitectureError(f"cannot be read ({exc.strerror})", file=shown) from None
    filename = os.path.abspath(path)
    try:
        code = compile(data, filename, "exec")
    except SyntaxError as exc:
        text = (exc.text or "").strip()
        shown_text = f": {text}" if text else ""
        raise ArchitectureError(f"syntax error: {exc.msg}{shown_text}", file=shown,
                                line=exc.lineno) from None
    namespace = {"__name__": "__ivdesign_architecture__", "__file__": filename}
    folder = os.path.dirname(filename)
    sys.path.insert(0, folder)  # the file may import helpers that sit beside it
    try:
        exec(code, namespace)
    except ArchitectureError as exc:
        raise exc.located(shown, _line_in(exc.__traceback__, filename)) from None
    except Exception as exc:  # the user's code failed: say where, without our traceback
        line = _line_in(exc.__traceback__, filename)
        raise ArchitectureError(f"running the file failed: {type(exc).__name__}: {exc}", file=shown,
                                line=line) from None
    finally:
        try:
            sys.path.remove(folder)
        except ValueError:
            pass
    arch = namespace.get("architecture")
    if arch is None:
        raise ArchitectureError("defines no `architecture` object: end the file with "
                                "`architecture = Architecture(...)`", file=shown)
    if not isinstance(arch, Architecture):
        raise ArchitectureError(f"`architecture` is a {type(arch).__name__}, not an Architecture "
                                "(from generator import Architecture)", file=shown)
    arch.file = filename
    arch.source_sha256 = hashlib.sha256(data).hexdigest()
    return arch
