"""Pavings: the design boxes a solve has classified, their volumes, and the .npz files that hold them.

Every file here loads with plain `numpy.load` (no pickle): box arrays of shape (n, n_design) in the
architecture's parameter order (radians for angles), parameter names, and `meta`, a JSON string.
Files are written atomically: a temporary file in the same folder, then one rename.
"""
from __future__ import annotations

import json
import math
import os
import secrets
from pathlib import Path

import numpy as np

from .errors import SolveError

CLASSIFIED = ("feasible", "neglected", "infeasible")


def box_volumes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Volumes of boxes given as (n_params, n) bounds."""
    return np.prod(hi - lo, axis=0)


class Paving:
    """Classified design boxes, kept as blocks of arrays (never one Python object per box). With
    contraction each box also has the heap index of the cell of the bisection tree it lies in (`node`,
    kernel/bisection.py). An infeasible box keeps the pose box that proves it (`witness`: every design
    of the box violates a constraint at every pose of it; NaN for none: a design-only constraint
    violated, at every pose; only the singularity test failed; files of older versions)."""

    def __init__(self, n_params: int):
        self.n_params = n_params
        self._blocks: dict[str, list[tuple]] = {c: [] for c in CLASSIFIED}
        self._volumes: dict[str, list[float]] = {c: [] for c in CLASSIFIED}
        self._counts = {c: 0 for c in CLASSIFIED}

    def add(self, category: str, lo: np.ndarray, hi: np.ndarray, node: np.ndarray | None = None,
            witness: tuple | None = None) -> None:
        """Record boxes given as (n_params, m) bounds (witness: pose bounds (n_pose, m))."""
        if lo.shape[1] == 0:
            return
        self._blocks[category].append((np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T),
                                       None if node is None else np.asarray(node, dtype=np.uint64),
                                       None if witness is None else tuple(np.ascontiguousarray(x.T) for x in witness)))
        self._volumes[category].append(float(np.sum(box_volumes(lo, hi))))
        self._counts[category] += lo.shape[1]

    def add_rows(self, category: str, lo: np.ndarray, hi: np.ndarray, node=None, witness=None) -> None:
        """Record boxes given as (m, n_params) rows."""
        self.add(category, np.asarray(lo).T, np.asarray(hi).T, node,
                 None if witness is None else tuple(np.asarray(x).T for x in witness))

    def boxes(self, category: str) -> tuple[np.ndarray, np.ndarray]:
        """All boxes of a category as (n, n_params) arrays."""
        blocks = self._blocks[category]
        if not blocks:
            return np.empty((0, self.n_params)), np.empty((0, self.n_params))
        return np.concatenate([b[0] for b in blocks]), np.concatenate([b[1] for b in blocks])

    def nodes(self, category: str) -> np.ndarray | None:
        """The cells' heap indices of a category's boxes (0: the box is its own cell), or None when no box
        has one."""
        blocks = self._blocks[category]
        if not any(b[2] is not None for b in blocks):
            return None
        return np.concatenate([b[2] if b[2] is not None else np.zeros(len(b[0]), np.uint64) for b in blocks])

    def witnesses(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The witness pose boxes of the infeasible boxes, (n, n_pose) rows (NaN: none recorded), or None."""
        blocks = self._blocks["infeasible"]
        have = [b[3] for b in blocks if b[3] is not None]
        if not have:
            return None
        nq = have[0][0].shape[1]
        parts = [b[3] if b[3] is not None else (np.full((len(b[0]), nq), np.nan),) * 2 for b in blocks]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def arrays(self) -> dict[str, np.ndarray]:
        """The boxes as the results file holds them: <category>_lo, _hi (and _node,
        infeasible_witness_lo, _hi when recorded)."""
        out = {}
        for c in CLASSIFIED:
            out[f"{c}_lo"], out[f"{c}_hi"] = self.boxes(c)
            node = self.nodes(c)
            if node is not None:
                out[f"{c}_node"] = node
        w = self.witnesses()
        if w is not None:
            out["infeasible_witness_lo"], out["infeasible_witness_hi"] = w
        return out

    def add_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Record the boxes of `arrays()` of another paving (the categories it has)."""
        for c in CLASSIFIED:
            if f"{c}_lo" not in arrays:
                continue
            witness = None
            if c == "infeasible" and "infeasible_witness_lo" in arrays:
                witness = (arrays["infeasible_witness_lo"], arrays["infeasible_witness_hi"])
            self.add_rows(c, arrays[f"{c}_lo"], arrays[f"{c}_hi"], arrays.get(f"{c}_node"), witness)

    def volume(self, category: str) -> float:
        return math.fsum(self._volumes[category])

    def count(self, category: str) -> int:
        return self._counts[category]


def _new_temporary(path: Path) -> tuple[int, str]:
    """(descriptor, name) of a new file beside `path`, created with mode 0666 less the umask."""
    for _ in range(100):
        tmp = str(path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp"))
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary file name for {path.name}")


def write_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write arrays and a JSON `meta` to `path` atomically, with the mode of any file the user creates
    (0666 less the umask: the temporary file is opened with it, not mkstemp's private 0600)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _new_temporary(path)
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


def read_meta(path: str | os.PathLike) -> dict | None:
    """The meta of a file written by write_npz, reading nothing else (an .npz loads lazily); None when
    `path` is not such a file (missing, not an .npz, no meta, meta not JSON)."""
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    if not isinstance(data, np.lib.npyio.NpzFile):  # a plain .npy array
        return None
    try:
        with data:
            meta = json.loads(str(data["meta"])) if "meta" in data.files else None
    except (OSError, ValueError, EOFError):
        return None
    return meta if isinstance(meta, dict) else None
