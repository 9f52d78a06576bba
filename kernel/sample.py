"""Designs drawn from the valid boxes of a results file (section 7.1 of the paper): `ivdesign sample`.

Box centres, n random points per box (seeded), or a grid of k points per parameter in each box. With a
tolerance t (per parameter; by default epsilon / 2, the manufacturing tolerance of the paper), only
designs whose whole tolerance box [x - t, x + t] lies inside the union of the valid boxes are kept: a
design built within its tolerance is then still valid. The union test adds up the volumes of the
tolerance box's intersections with the valid boxes (disjoint boxes of one paving) and asks for the whole
volume, up to 1e-9 of it (round-off); a tolerance box that leaves the allowed box is rejected. The boxes
that meet a tolerance box are found by a bounding-box tree (BoxIndex), not by testing every box, and
most designs are rejected before any sum: more than 1e-6 of their tolerance box lies outside the
paving's hull or in one of its other boxes (neglected, infeasible, pending), found by locating a few
points of it. On large pavings this is what makes the test fast; its answers are those of testing
every box (tolerance_inside_brute, kept as the reference).

Needs numpy only: the boxes, parameter names and epsilon are in the results file.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from .errors import SolveError
from .paving import read_npz

HOW = ("centres", "random", "grid")


def load_boxes(path, category: str = "feasible") -> tuple[np.ndarray, np.ndarray, dict]:
    arrays, meta = read_npz(path, "results file", only=(f"{category}_lo", f"{category}_hi"))
    if meta.get("kind") != "ivdesign results":
        raise SolveError(f"{path}: not an ivdesign results file")
    if f"{category}_lo" not in arrays:
        raise SolveError(f"{path}: has no {category} boxes")
    return arrays[f"{category}_lo"], arrays[f"{category}_hi"], meta


def other_boxes(path, category: str) -> tuple[np.ndarray, np.ndarray]:
    """The boxes of the results file's other categories (pending too), as rows: disjoint from those of
    `category`."""
    keys = [f"{c}_{s}" for c in ("feasible", "neglected", "infeasible", "pending") if c != category for s in ("lo", "hi")]
    arrays, _ = read_npz(path, "results file", only=keys)
    names = sorted({k[:-3] for k in arrays if f"{k[:-3]}_lo" in arrays and f"{k[:-3]}_hi" in arrays})
    if not names:
        return np.empty((0, 0)), np.empty((0, 0))
    return (np.concatenate([arrays[f"{c}_lo"] for c in names]), np.concatenate([arrays[f"{c}_hi"] for c in names]))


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


def _morton(x: np.ndarray, a: np.ndarray, b: np.ndarray, bits: int | None = None) -> np.ndarray:
    """A Z-order code of each row (bits per coordinate, interleaved, at most 63 in all): close codes, close
    points."""
    d = x.shape[1]
    bits = max(1, min(10, 63 // max(d, 1))) if bits is None else bits
    q = np.clip(((x - a) / np.where(b > a, b - a, 1) * (2**bits - 1)).astype(np.int64), 0, 2**bits - 1)
    code = np.zeros(len(x), dtype=np.int64)
    for bit in range(bits):
        for k in range(d):
            code |= ((q[:, k] >> bit) & 1) << (bit * d + k)
    return code


class BoxIndex:
    """A bounding-box tree of boxes (rows lo, hi), built and searched with numpy: the boxes sorted along a
    Z-order curve of their centres, groups of FANOUT consecutive boxes bounded by a box, groups of FANOUT
    groups, and so on up to at most FANOUT at the top. `meeting` finds the boxes meeting query boxes by
    going down from the top, all the queries of a batch at once, keeping a group only when its bounding
    box meets the query: a few hundred tests per query instead of one per box."""

    FANOUT = 8

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        f = self.FANOUT
        self.order = np.argsort(_morton((lo + hi) / 2, lo.min(axis=0), hi.max(axis=0)), kind="stable") \
            if len(lo) else np.empty(0, np.int64)
        # levels[0]: the boxes in that order; levels[k + 1]: the bounding boxes of groups of f of levels[k];
        # each as (d, n) bounds (one coordinate contiguous), every level below the top padded to a
        # multiple of f with empty boxes (lo +inf, hi -inf: they meet nothing)
        glo, ghi = lo[self.order], hi[self.order]
        self.levels = []
        while True:
            pad = -len(glo) % f if len(glo) > f else 0
            if pad:
                glo = np.vstack([glo, np.full((pad, glo.shape[1]), np.inf)])
                ghi = np.vstack([ghi, np.full((pad, ghi.shape[1]), -np.inf)])
            self.levels.append((np.ascontiguousarray(glo.T), np.ascontiguousarray(ghi.T)))
            if len(glo) <= f:
                break
            starts = np.arange(0, len(glo), f)
            glo, ghi = np.minimum.reduceat(glo, starts, axis=0), np.maximum.reduceat(ghi, starts, axis=0)

    def meeting(self, qlo: np.ndarray, qhi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(query, position): every pair of a query box (rows qlo, qhi) and a box of the index with
        lo < qhi and hi > qlo in every coordinate (their intersection has an interior), sorted by query;
        a box is given by its position in the index's order (its bounds levels[0][0][:, position] and
        levels[0][1][:, position]; its row in lo, hi: order[position])."""
        f = self.FANOUT
        qlo_t, qhi_t = np.ascontiguousarray(qlo.T), np.ascontiguousarray(qhi.T)
        n_top = self.levels[-1][0].shape[1]
        q = np.repeat(np.arange(len(qlo), dtype=np.intp), n_top)
        node = np.tile(np.arange(n_top, dtype=np.intp), len(qlo))
        for k in range(len(self.levels) - 1, -1, -1):
            glo, ghi = self.levels[k]
            for j in range(len(glo)):  # one coordinate at a time, on the pairs still in
                keep = (glo[j].take(node) < qhi_t[j].take(q)) & (ghi[j].take(node) > qlo_t[j].take(q))
                q, node = q[keep], node[keep]
            if k == 0:
                break
            node = (node[:, None] * f + np.arange(f)).ravel()  # the f children of each (padded: all exist)
            q = np.repeat(q, f)
        return q, node


BATCH = 2048  # designs tested at once (bounded memory: a few hundred pairs per design at the widest level)
PROBES = 8     # points of each tolerance box located among the other boxes of the paving
MARGIN = 1e-6  # a tolerance box is rejected at once when more than this share of it lies in another box


def _volumes(index: BoxIndex, q: np.ndarray, at: np.ndarray, cl: np.ndarray, ch: np.ndarray) -> np.ndarray:
    """The volumes of the intersections of query boxes cl[:, q], ch[:, q] with the boxes at positions
    `at` of `index` (0 for a box that does not meet the query)."""
    blo, bhi = index.levels[0]
    vol = np.ones(len(q))
    for j in range(len(cl)):  # the sides, multiplied in the order of the coordinates
        vol *= np.clip(np.minimum(ch[j].take(q), bhi[j].take(at)) - np.maximum(cl[j].take(q), blo[j].take(at)), 0, None)
    return vol


def tolerance_inside(designs: np.ndarray, tol: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     progress: bool | None = None, others: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Whether each design's tolerance box lies inside the union of the (disjoint) boxes lo, hi: the
    volumes of its intersections with the boxes that meet it (found by a BoxIndex, in batches of nearby
    designs) add up to its own.

    Most designs are rejected without adding up their intersections: a tolerance box that has more than
    MARGIN of its volume outside the hull of the boxes, or in one of `others` (the other boxes of the
    same paving, rows disjoint from lo, hi; found by locating PROBES points of each tolerance box, the
    same fractions of every box, seeded), is covered by at most 1 - MARGIN of its volume, far below the
    1 - 1e-9 asked for: the answers are those of the whole sum. progress: a status line on stderr while
    it runs (default: when stderr is a terminal)."""
    tlo, thi = designs - tol, designs + tol
    want = np.prod(thi - tlo, axis=1)
    n, d = designs.shape
    covered = np.zeros(n)
    if n == 0 or len(lo) == 0:
        return covered >= want * (1 - 1e-9)
    index = BoxIndex(lo, hi)
    other = BoxIndex(*others) if others is not None and len(others[0]) else None
    hull_lo, hull_hi = lo.min(axis=0), hi.max(axis=0)
    if other is not None:
        hull_lo, hull_hi = np.minimum(hull_lo, others[0].min(axis=0)), np.maximum(hull_hi, others[1].max(axis=0))
    # the part of each tolerance box outside the hull of the boxes, which none of them covers
    inside_hull = np.prod(np.clip(np.minimum(thi, hull_hi) - np.maximum(tlo, hull_lo), 0, None), axis=1)
    beyond = want - inside_hull
    frac = np.random.default_rng(0).uniform(size=(PROBES, d))
    order = np.argsort(_morton(designs, lo.min(axis=0), hi.max(axis=0)), kind="stable")  # batches of nearby designs
    status = _Status(n, sys.stderr.isatty() if progress is None else progress)
    for a in range(0, n, BATCH):
        idx = order[a:a + BATCH]
        idx = idx[beyond[idx] <= MARGIN * want[idx]]  # (the others: rejected, covered stays 0)
        if other is not None:
            cl, ch = np.ascontiguousarray(tlo[idx].T), np.ascontiguousarray(thi[idx].T)
            points = (tlo[idx][:, None, :] + frac[None] * (thi[idx] - tlo[idx])[:, None, :]).reshape(-1, d)
            pq, at = other.meeting(points, points)  # the other boxes holding a probe in their interior
            owner = pq // PROBES
            outside = np.zeros(len(idx))
            if len(owner):
                starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
                outside[owner[starts]] = np.maximum.reduceat(_volumes(other, owner, at, cl, ch), starts)
            idx = idx[outside <= MARGIN * want[idx]]  # (the others: rejected, covered stays 0)
        cl, ch = np.ascontiguousarray(tlo[idx].T), np.ascontiguousarray(thi[idx].T)
        q, at = index.meeting(tlo[idx], thi[idx])
        covered[idx] = np.bincount(q, weights=_volumes(index, q, at, cl, ch), minlength=len(idx))
        status.show(min(n, a + BATCH))
    status.done()
    return covered >= want * (1 - 1e-9)


def tolerance_inside_brute(designs: np.ndarray, tol: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The same test by the previous version's method, kept as the reference of the tests and benchmarks:
    every chunk of 64 nearby designs against every box (slow: about n * m / 64 box tests)."""
    tlo, thi = designs - tol, designs + tol
    want = np.prod(thi - tlo, axis=1)
    covered = np.zeros(len(designs))
    order = np.argsort(_morton(designs, lo.min(axis=0), hi.max(axis=0), bits=10), kind="stable")
    for a in range(0, len(designs), 64):
        idx = order[a:a + 64]
        cl, ch = tlo[idx], thi[idx]
        near = np.all((lo < ch.max(axis=0)) & (hi > cl.min(axis=0)), axis=1)  # boxes meeting the chunk's hull
        blo, bhi = lo[near], hi[near]
        for s in range(0, len(blo), 4096):  # bounded memory: 64 x 4096 x d
            w = np.minimum(ch[:, None, :], bhi[None, s:s + 4096]) - np.maximum(cl[:, None, :], blo[None, s:s + 4096])
            covered[idx] += np.prod(np.clip(w, 0, None), axis=2).sum(axis=1)
    return covered >= want * (1 - 1e-9)


class _Status:
    """One line on stderr, rewritten every few seconds: how many designs were tested (only after the
    first EVERY seconds, and only when asked)."""

    EVERY = 2.0

    def __init__(self, total: int, on: bool):
        self.total, self.on = total, on
        self.start = self.last = time.monotonic()
        self.shown = False

    def show(self, done: int) -> None:
        now = time.monotonic()
        if not self.on or now - self.last < self.EVERY:
            return
        self.last, self.shown = now, True
        rate = done / max(now - self.start, 1e-9)
        left = (self.total - done) / rate if rate > 0 else 0.0
        print(f"\rivdesign sample: tolerance test {done:,} of {self.total:,} designs "
              f"({done / self.total:.0%}, about {left:.0f} s left) ", end="", file=sys.stderr, flush=True)

    def done(self) -> None:
        if self.shown:
            print("\r\033[K", end="", file=sys.stderr, flush=True)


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
        keep = tolerance_inside(designs, tol, lo, hi, others=other_boxes(path, category))
        designs, box = designs[keep], box[keep]
    info = {"results": str(path), "architecture": meta.get("architecture"), "source_sha256": meta.get("source_sha256"),
            "category": category, "how": how, "per_box": per_box if how == "random" else None,
            "grid": grid if how == "grid" else None, "seed": seed if how == "random" else None,
            "tolerance": None if tol is None else dict(zip(names, tol.tolist())), "drawn": drawn,
            "kept": len(designs), "design_names": names}
    units = meta.get("units") or {}
    if any(units.get(n) for n in names):  # (the units the file declares for the columns: recorded, not converted)
        info["units"] = {n: units[n] for n in names if units.get(n)}
    return designs, box, info
