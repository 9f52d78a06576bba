"""Pavings: the design boxes a solve has classified, their volumes, and the .npz files that hold them.

Every file here loads with plain `numpy.load` (no pickle): box arrays of shape (n, n_design) in the
architecture's parameter order (radians for angles), parameter names, and `meta`, a JSON string.
The arrays are stored deflated (the zip compression of `numpy.savez_compressed`, which `numpy.load`
undoes by itself): every bound is kept bit for bit, in about a fifth to a tenth of the bytes. Files of
older versions (stored, not deflated) load the same way. Files are written atomically: a temporary file
in the same folder, then one rename.
"""
from __future__ import annotations

import json
import math
import os
import secrets
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .errors import SolveError

CLASSIFIED = ("feasible", "neglected", "infeasible")
# zlib levels: results files are written once and read often (6: zlib's default, as savez_compressed);
# checkpoints are written every minute of a long run and read at most once (1: about 3 times faster to
# write, a little bigger). 0 stores the arrays as numpy.savez does.
RESULTS_LEVEL = 6
CHECKPOINT_LEVEL = 1


def box_volumes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Volumes of boxes given as (n_params, n) bounds."""
    return np.prod(hi - lo, axis=0)


class Paving:
    """Classified design boxes, kept as blocks of arrays (never one Python object per box). With
    contraction each box also has the heap index of the cell of the bisection tree it lies in (`node`,
    kernel/bisection.py). An infeasible box keeps the pose box that proves it (`witness`: every design
    of the box violates a constraint at every pose of it; NaN for none: a design-only constraint
    violated, at every pose; only the singularity test failed; files of older versions). With the
    accuracy requirement it also keeps, per infeasible box, what the accuracy test proved at that pose box
    (`accuracy_witness`: the error coordinate, a lower bound of the pose error in it, the signs of that
    row of J: the sensor errors that give it), when the accuracy requirement is violated there."""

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
        w = self.witness_parts()
        return None if w is None else w[:2]

    def accuracy_witnesses(self) -> np.ndarray | None:
        """The accuracy part of the infeasible boxes' witnesses, (n, 2 + n_actuators) rows (see
        accuracy_witness_arrays; NaN: none recorded), or None when no box has one."""
        w = self.witness_parts()
        return None if w is None or len(w) < 3 else w[2]

    def witness_parts(self) -> tuple[np.ndarray, ...] | None:
        """The infeasible boxes' witnesses whole: the pose boxes (lo, hi) and, where any box has one, the
        accuracy part; or None."""
        blocks = self._blocks["infeasible"]
        have = [b[3] for b in blocks if b[3] is not None]
        if not have:
            return None
        widths = [max(x[i].shape[1] for x in have if len(x) > i) for i in range(max(len(x) for x in have))]
        parts = [tuple(b[3][i] if b[3] is not None and len(b[3]) > i else np.full((len(b[0]), wd), np.nan)
                       for i, wd in enumerate(widths)) for b in blocks]
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(len(widths)))

    def arrays(self) -> dict[str, np.ndarray]:
        """The boxes as the results file holds them: <category>_lo, _hi (and _node,
        infeasible_witness_lo, _hi when recorded)."""
        out = {}
        for c in CLASSIFIED:
            out[f"{c}_lo"], out[f"{c}_hi"] = self.boxes(c)
            node = self.nodes(c)
            if node is not None:
                out[f"{c}_node"] = node
        w = self.witness_parts()
        if w is not None:
            out["infeasible_witness_lo"], out["infeasible_witness_hi"] = w[:2]
            if len(w) > 2:
                out.update(accuracy_witness_arrays(w[2]))
        return out

    def add_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Record the boxes of `arrays()` of another paving (the categories it has)."""
        for c in CLASSIFIED:
            if f"{c}_lo" not in arrays:
                continue
            self.add_rows(c, arrays[f"{c}_lo"], arrays[f"{c}_hi"], arrays.get(f"{c}_node"),
                          witness_rows(arrays) if c == "infeasible" else None)

    def volume(self, category: str) -> float:
        return math.fsum(self._volumes[category])

    def count(self, category: str) -> int:
        return self._counts[category]


# The accuracy part of a witness, as the rows of one float array (n, 2 + n_actuators): the code of what the
# certified accuracy test proved for every design of the box at every pose of the witness pose box, a lower
# bound of the pose error, and the sensor-error vertex that gives it. Codes:
# - k >= 0: the pose error in error coordinate k is at least the bound, above Delta X_k; the signs (+1, -1)
#   are those of row k of J where they are fixed over the pair (0 where J_ki may be 0), or, where J is not
#   enclosed (near a singularity, the violation proved by a pose error the sensors allow), those of row k
#   of an approximate J at the pair's centre, the direction of that pose error;
# - NO_ACCURACY: no accuracy violation there (a constraint is violated);
# - BY_PARTS: proved violated part by part of the design box (each part for a coordinate of its own);
# - UNDEFINED: J^-1 is undefined there (a leg cannot be assembled).
# In the file: infeasible_witness_error (int16 codes), _error_lo (float64, NaN but for k >= 0) and _signs
# (int8).
NO_ACCURACY, BY_PARTS, UNDEFINED = -1, -2, -3


def accuracy_witness_arrays(acc: np.ndarray) -> dict[str, np.ndarray]:
    """The results file's arrays of the accuracy part of the witnesses (rows as Paving.witnesses gives)."""
    code = acc[:, 0]
    return {"infeasible_witness_error": np.where(np.isnan(code), NO_ACCURACY, code).astype(np.int16),
            "infeasible_witness_error_lo": np.ascontiguousarray(acc[:, 1]),
            "infeasible_witness_signs": np.nan_to_num(acc[:, 2:]).astype(np.int8)}


def witness_rows(arrays: dict) -> tuple | None:
    """The witnesses of a results file's infeasible boxes as Paving.add_rows takes them, or None."""
    if "infeasible_witness_lo" not in arrays:
        return None
    w = (arrays["infeasible_witness_lo"], arrays["infeasible_witness_hi"])
    if "infeasible_witness_error" in arrays:
        code = arrays["infeasible_witness_error"].astype(np.float64)
        w += (np.column_stack([np.where(code == NO_ACCURACY, np.nan, code), arrays["infeasible_witness_error_lo"],
                               arrays["infeasible_witness_signs"].astype(np.float64)]),)
    return w


def _new_temporary(path: Path) -> tuple[int, str]:
    """(descriptor, name) of a new file beside `path`, created with mode 0666 less the umask."""
    for _ in range(100):
        tmp = str(path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp"))
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary file name for {path.name}")


def _savez(handle, arrays: dict[str, np.ndarray], level: int) -> None:
    """numpy.savez_compressed at a chosen zlib level (0: stored, as numpy.savez): one `KEY.npy` member per
    array, which numpy.load reads back (no pickle: an object array is refused)."""
    method = zipfile.ZIP_DEFLATED if level else zipfile.ZIP_STORED
    with zipfile.ZipFile(handle, "w", compression=method, compresslevel=level or None, allowZip64=True) as zf:
        for key, value in arrays.items():
            with zf.open(key + ".npy", "w", force_zip64=True) as member:  # (force_zip64: numpy's gh-10776)
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def write_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray], meta: dict, level: int | None = None) -> Path:
    """Write arrays and a JSON `meta` to `path` atomically, with the mode of any file the user creates
    (0666 less the umask: the temporary file is opened with it, not mkstemp's private 0600). The arrays
    are deflated at zlib `level` (default: CHECKPOINT_LEVEL for a checkpoint, RESULTS_LEVEL otherwise)."""
    path = Path(path)
    if level is None:
        level = CHECKPOINT_LEVEL if meta.get("kind") == "ivdesign checkpoint" else RESULTS_LEVEL
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _new_temporary(path)
    try:
        with os.fdopen(fd, "wb") as handle:
            _savez(handle, {"meta": np.array(json.dumps(meta, sort_keys=True)), **arrays}, level)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def _read_all(path: Path, only=None) -> dict[str, np.ndarray]:
    """The arrays of an .npz (no pickle; only: these keys and meta, those it has), the members inflated in
    two threads (zlib lets go of the GIL)."""
    data = np.load(path, allow_pickle=False)
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError("a single array, not an .npz file")
    with data:
        keys = [k for k in data.files if only is None or k == "meta" or k in only]
        with zipfile.ZipFile(path) as zf:
            big = sum(i.compress_type != zipfile.ZIP_STORED and i.file_size > 1 << 20 for i in zf.infolist())
    if big < 2:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in keys}

    def part(share: list[str]) -> dict[str, np.ndarray]:
        with np.load(path, allow_pickle=False) as data:  # (one open file per thread)
            return {k: data[k] for k in share}

    with ThreadPoolExecutor(2) as pool:
        halves = list(pool.map(part, [keys[0::2], keys[1::2]]))
    return {k: (halves[0] if i % 2 == 0 else halves[1])[k] for i, k in enumerate(keys)}


def read_npz(path: str | os.PathLike, what: str, only=None) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and meta of a file written by write_npz, of this version or an older one (no pickle);
    SolveError when it is not one. only: read just these keys (those the file has), the others are not
    even inflated."""
    path = Path(path)
    if not path.is_file():
        raise SolveError(f"{path}: {what} not found")
    try:
        arrays = _read_all(path, None if only is None else set(only))
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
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
