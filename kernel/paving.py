"""Pavings: the design boxes a solve has classified, their volumes, and the .npz files that hold them.

Every file here loads with plain `numpy.load` (no pickle): box arrays of shape (n, n_design) in the
architecture's parameter order (radians for angles), parameter names, and `meta`, a JSON string.
Files are written atomically: a temporary file in the same folder, then one rename.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import SolveError

CLASSIFIED = ("feasible", "neglected", "infeasible")


def box_volumes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Volumes of boxes given as (n_params, n) bounds."""
    return np.prod(hi - lo, axis=0)


class Paving:
    """Classified design boxes, kept as blocks of arrays (never one Python object per box)."""

    def __init__(self, n_params: int):
        self.n_params = n_params
        self._blocks: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {c: [] for c in CLASSIFIED}
        self._volumes: dict[str, list[float]] = {c: [] for c in CLASSIFIED}
        self._counts = {c: 0 for c in CLASSIFIED}

    def add(self, category: str, lo: np.ndarray, hi: np.ndarray) -> None:
        """Record boxes given as (n_params, m) bounds."""
        if lo.shape[1] == 0:
            return
        self._blocks[category].append((np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)))
        self._volumes[category].append(float(np.sum(box_volumes(lo, hi))))
        self._counts[category] += lo.shape[1]

    def add_rows(self, category: str, lo: np.ndarray, hi: np.ndarray) -> None:
        """Record boxes given as (m, n_params) rows."""
        self.add(category, np.asarray(lo).T, np.asarray(hi).T)

    def boxes(self, category: str) -> tuple[np.ndarray, np.ndarray]:
        """All boxes of a category as (n, n_params) arrays."""
        blocks = self._blocks[category]
        if not blocks:
            return np.empty((0, self.n_params)), np.empty((0, self.n_params))
        return np.concatenate([b[0] for b in blocks]), np.concatenate([b[1] for b in blocks])

    def volume(self, category: str) -> float:
        return math.fsum(self._volumes[category])

    def count(self, category: str) -> int:
        return self._counts[category]


def write_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write arrays and a JSON `meta` to `path` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def read_npz(path: str | os.PathLike, what: str) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and meta of a file written by write_npz (no pickle); SolveError when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise SolveError(f"{path}: {what} not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise SolveError(f"{path}: not a readable {what} ({exc})") from None
    if "meta" not in arrays:
        raise SolveError(f"{path}: not an ivdesign {what} (no meta)")
    return arrays, json.loads(str(arrays.pop("meta")))
