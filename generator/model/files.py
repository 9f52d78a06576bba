"""Finding an architecture file: a path, or the name of a bundled architecture (no sympy)."""
from __future__ import annotations

import hashlib
import os
from importlib import resources
from pathlib import Path

from ..errors import ArchitectureError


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


def source_digest(path: Path) -> str:
    """sha256 of an architecture file's bytes (what results and caches record)."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise ArchitectureError(f"cannot be read ({exc.strerror})", file=str(path)) from None
