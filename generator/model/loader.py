"""Loading an architecture file: a path, or the name of a bundled architecture.

An architecture file is Python and runs when loaded (like any Python module): load only files you trust.
Every problem is an `ArchitectureError` naming the file (and the line when there is one).
"""
from __future__ import annotations

import hashlib
import os
import sys
import traceback
from pathlib import Path

from ..errors import ArchitectureError
from .architecture import Architecture
from .files import bundled_architectures, resolve  # noqa: F401  (re-exported)


def _line_in(tb, filename: str) -> int | None:
    """The last line of `filename` in a traceback."""
    line = None
    for frame in traceback.extract_tb(tb):
        if os.path.abspath(frame.filename) == filename:
            line = frame.lineno
    return line


def _refuse_binary(data: bytes, shown: str) -> None:
    """An ArchitectureError naming the kind of a binary file given as an architecture file (a results
    file, a checkpoint: .npz archives), rather than Python's complaint about its bytes."""
    if data.startswith(b"PK\x03\x04"):
        raise ArchitectureError("is a zip archive (such as a results file or checkpoint of ivdesign solve, an .npz), "
                                "not an architecture file (Python)", file=shown)
    if b"\0" in data:
        raise ArchitectureError("is a binary file, not an architecture file (Python)", file=shown)


def load_architecture(path_or_name: str | os.PathLike) -> Architecture:
    """Run an architecture file and return its validated `architecture` object."""
    path = resolve(path_or_name)
    shown = os.fspath(path_or_name) if Path(os.fspath(path_or_name)).is_file() else str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ArchitectureError(f"cannot be read ({exc.strerror})", file=shown) from None
    _refuse_binary(data, shown)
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
