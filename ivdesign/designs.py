"""Design files: the CSV tables that `sample` and `select` write and that `verify` and `select` read
(and the atomic writer that `report` uses too).

A design file is one line `# ivdesign <command> {json}` saying what made it, a header of column names,
then one design per row (in the units the architecture file declares, which `sample` records; angles in
radians where it declares none), so that it loads with plain numpy:
`numpy.loadtxt(path, delimiter=",", skiprows=2)`. Files are written atomically (a temporary file in the
same folder, then one rename): a failed command leaves an earlier file as it was. Readers find the
columns by the header, so any CSV with those names works (a hand-written one too).
"""
from __future__ import annotations

import itertools
import json
import math
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from .errors import UsageError


def _cell(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return str(int(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return repr(float(value))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomically(path: str | os.PathLike, chunks: Iterable[str]) -> Path:
    """Write the text `chunks` to `path` through a temporary file in the same folder and one rename:
    readers never see a partial file, and a failure leaves the old one. An OSError is a UsageError
    naming the file."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would make it (mkstemp makes it private)
        with os.fdopen(fd, "w") as f:
            for chunk in chunks:
                f.write(chunk)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise UsageError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def write_csv(path: str | os.PathLike, info: dict, header: list[str], rows: Iterable[Sequence], *,
              command: str) -> Path:
    """Write `# ivdesign COMMAND {info}`, the header and the rows to `path`, atomically."""
    head = [f"# ivdesign {command} {json.dumps(info)}\n", ",".join(header) + "\n"]
    return write_atomically(path, itertools.chain(head, (",".join(_cell(v) for v in row) + "\n" for row in rows)))


def read_designs(path: str | os.PathLike, names: list[str]) -> np.ndarray:
    """The columns `names` of a design file as an (n, len(names)) array, in that order. `#` lines and
    blank lines are skipped; the first other line is the header. Errors name the file (and the line)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: design file not found" if not path.exists() else f"{path}: is not a file")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    lines = [(k, ln) for k, ln in enumerate(text.splitlines(), 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise UsageError(f"{path}: no header line (the column names {', '.join(names)})")
    header = [h.strip() for h in lines[0][1].split(",")]
    missing = [n for n in names if n not in header]
    if missing:
        raise UsageError(f"{path}: no column {', '.join(missing)} in its header (columns: {', '.join(header)})")
    cols = [header.index(n) for n in names]
    out = np.empty((len(lines) - 1, len(names)))
    for i, (k, line) in enumerate(lines[1:]):
        cells = line.split(",")
        if len(cells) != len(header):
            raise UsageError(f"{path}: line {k} has {len(cells)} values under a header of {len(header)} columns")
        for j, c in enumerate(cols):
            try:
                value = float(cells[c])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise UsageError(f"{path}: line {k}: {cells[c].strip()!r} in column {names[j]} is not a finite number")
            out[i, j] = value
    return out
