"""Designs drawn from the valid boxes of a results file (section 7.1 of the paper): `ivdesign sample`.

Box centres, n random points per box (seeded), or a grid of k points per parameter in each box. With a
tolerance t (per parameter; by default epsilon / 2, the manufacturing tolerance of the paper), only
designs whose whole tolerance box [x - t, x + t] lies inside the union of the valid boxes are kept: a
design built within its tolerance is then still valid. The union test adds up the volumes of the
tolerance box's intersections with the valid boxes (disjoint boxes of one paving) and asks for the whole
volume, up to 1e-9 of it (round-off); a tolerance box that leaves the allowed box is rejected.

Needs numpy only: the boxes, parameter names and epsilon are in the results file.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import SolveError
from .paving import read_npz

HOW = ("centres", "random", "grid")
CHUNK = 64


def load_boxes(path, category: str = "feasible") -> tuple[np.ndarray, np.ndarray, dict]:
    arrays, meta = read_npz(path, "results file")
    if meta.get("kind") != "ivdesign results":
        raise SolveError(f"{path}: not an ivdesign results file")
    if f"{category}_lo" not in arrays:
        raise SolveError(f"{path}: has no {category} boxes")
    return arrays[f"{category}_lo"], arrays[f"{category}_hi"], meta


def draw(lo: np.ndarray, hi: np.ndarray, how: str = "centres", per_box: int = 1, grid: int = 3,
         seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(designs (n, d), index of the box each comes from)."""
    if how not in HOW:
        raise SolveError(f"--how: {how!r} (choose from {', '.join(HOW)})")
    m, d = lo.shape
    if how == "centres":
        return (lo + hi) / 2, np.arange(m)
    if how == "random":
        if per_box < 1:
            raise SolveError(f"--per-box must be >= 1, not {per_box}")
        rng = np.random.default_rng(seed)
        box = np.repeat(np.arange(m), per_box)
        return lo[box] + rng.uniform(size=(len(box), d)) * (hi[box] - lo[box]), box
    if grid < 1:
        raise SolveError(f"--grid must be >= 1, not {grid}")
    if grid ** d * m > 10_000_000:
        raise SolveError(f"--grid {grid} gives {grid ** d * m:,} designs: too many (use --how random)")
    steps = (np.arange(grid) + 0.5) / grid  # cell centres: inside the box, away from its faces
    frac = np.stack(np.meshgrid(*[steps] * d, indexing="ij"), axis=-1).reshape(-1, d)
    box = np.repeat(np.arange(m), len(frac))
    return lo[box] + np.tile(frac, (m, 1)) * (hi[box] - lo[box]), box


def _morton(x: np.ndarray, a: np.ndarray, b: np.ndarray, bits: int = 10) -> np.ndarray:
    """A Z-order code of each row (bits per coordinate, interleaved): close codes, close points."""
    q = np.clip(((x - a) / np.where(b > a, b - a, 1) * (2**bits - 1)).astype(np.int64), 0, 2**bits - 1)
    code = np.zeros(len(x), dtype=np.int64)
    d = x.shape[1]
    for bit in range(bits):
        for k in range(d):
            code |= ((q[:, k] >> bit) & 1) << (bit * d + k)
    return code


def tolerance_inside(designs: np.ndarray, tol: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether each design's tolerance box lies inside the union of the (disjoint) boxes lo, hi."""
    tlo, thi = designs - tol, designs + tol
    want = np.prod(thi - tlo, axis=1)
    covered = np.zeros(len(designs))
    order = np.argsort(_morton(designs, lo.min(axis=0), hi.max(axis=0)), kind="stable")  # chunks of nearby designs
    for a in range(0, len(designs), CHUNK):
        idx = order[a:a + CHUNK]
        cl, ch = tlo[idx], thi[idx]
        near = np.all((lo < ch.max(axis=0)) & (hi > cl.min(axis=0)), axis=1)  # boxes meeting the chunk's hull
        blo, bhi = lo[near], hi[near]
        for s in range(0, len(blo), 4096):  # bounded memory: CHUNK x 4096 x d
            w = np.minimum(ch[:, None, :], bhi[None, s:s + 4096]) - np.maximum(cl[:, None, :], blo[None, s:s + 4096])
            covered[idx] += np.prod(np.clip(w, 0, None), axis=2).sum(axis=1)
    return covered >= want * (1 - 1e-9)


def parse_tolerance(text: str | None, names: list[str], epsilon: list[float]) -> np.ndarray | None:
    """None (no tolerance), 'default' (epsilon / 2), or NAME=V,... (others at epsilon / 2)."""
    if text is None:
        return None
    tol = np.array(epsilon, dtype=float) / 2
    if text == "default":
        return tol
    for part in text.split(","):
        name, eq, value = part.partition("=")
        name = name.strip()
        if not eq or name not in names:
            raise SolveError(f"--tolerance: {part!r} is not NAME=VALUE with NAME one of {', '.join(names)}")
        try:
            v = float(value)
        except ValueError:
            raise SolveError(f"--tolerance {name}: {value!r} is not a number") from None
        if not (v >= 0 and math.isfinite(v)):
            raise SolveError(f"--tolerance {name}: must be >= 0, not {value}")
        tol[names.index(name)] = v
    return tol


def sample(path, *, how: str = "centres", per_box: int = 1, grid: int = 3, seed: int = 0,
           tolerance: str | None = None, category: str = "feasible") -> tuple[np.ndarray, np.ndarray, dict]:
    """(designs, box index, meta for the CSV) from a results file."""
    lo, hi, meta = load_boxes(path, category)
    names = list(meta["design_names"])
    if len(lo) == 0:
        raise SolveError(f"{path}: no {category} boxes to sample from")
    designs, box = draw(lo, hi, how, per_box, grid, seed)
    tol = parse_tolerance(tolerance, names, meta["epsilon"])
    drawn = len(designs)
    if tol is not None:
        keep = tolerance_inside(designs, tol, lo, hi)
        designs, box = designs[keep], box[keep]
    info = {"results": str(path), "architecture": meta.get("architecture"), "source_sha256": meta.get("source_sha256"),
            "category": category, "how": how, "per_box": per_box if how == "random" else None,
            "grid": grid if how == "grid" else None, "seed": seed if how == "random" else None,
            "tolerance": None if tol is None else dict(zip(names, tol.tolist())), "drawn": drawn,
            "kept": len(designs), "design_names": names}
    return designs, box, info
