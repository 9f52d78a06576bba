"""Pose sets: the poses at which a design must satisfy its constraints, cut into pieces the solver bisects.

A piece is a box in the pose set's own parameter space (one row per parameter, one column per piece)
with an integer id:

  box       the workspace box itself, bisected in all pose dimensions (parameters = pose parameters)
  points    the architecture's check points (no parameter: a piece is a point, id = its index)
  segments  the check segments of section 8: pose = M1 + lambda (M2 - M1) for every pair of check
            points, lambda in [0, 1] (one parameter; id = the segment's index)

`pose_boxes` maps pieces to pose boxes that contain every pose of the piece, rounding outward (a check
point's own enclosure at a segment's end). The check points and the points of the segments between them
are poses the user gives: poses of the pose set by definition, inside the workspace shape or not (the
shape, the pose-only constraints, bounds the whole box); `given` says which pieces are such poses. A
witness pose of a contractor is a point of a piece's own parameters (a lambda of a segment, a pose of
the box), mapped to poses by the same `pose_boxes`: on a segment it is a pose of the segment.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .arrays import argmax_rows

from .errors import SolveError

POSE_SETS = ("box", "points", "segments")
# Default pose thresholds varpi, as fractions of each parameter's range.
DEFAULT_VARPI = {"box": 1 / 8, "segments": 1 / 32}


@dataclass
class Pieces:
    """Pose pieces: parameter boxes lo, hi of shape (n_params, n) and ids (n,)."""

    lo: np.ndarray
    hi: np.ndarray
    ids: np.ndarray

    def __len__(self) -> int:
        return self.ids.shape[0]

    def take(self, index) -> "Pieces":
        return Pieces(self.lo[:, index], self.hi[:, index], self.ids[index])

    @staticmethod
    def concat(parts: list["Pieces"], n_params: int) -> "Pieces":
        if not parts:
            return Pieces(np.empty((n_params, 0)), np.empty((n_params, 0)), np.empty(0, dtype=np.int64))
        return Pieces(np.concatenate([p.lo for p in parts], axis=1), np.concatenate([p.hi for p in parts], axis=1),
                      np.concatenate([p.ids for p in parts]))


class PoseSet:
    """A pose set over a compiled module's workspace (`meta` from the module)."""

    def __init__(self, kind: str, meta: dict, varpi: float | None = None):
        if kind not in POSE_SETS:
            raise SolveError(f"unknown pose set {kind!r} (choose from {', '.join(POSE_SETS)})")
        self.kind = kind
        self.q_lo = np.array([p["lo"] for p in meta["pose"]], dtype=np.float64)
        self.q_hi = np.array([p["hi"] for p in meta["pose"]], dtype=np.float64)
        self.n_pose = len(self.q_lo)
        points = meta.get("checkpoints", [])
        self.points_lo = np.array([c["lo"] for c in points], dtype=np.float64).reshape(len(points), self.n_pose)
        self.points_hi = np.array([c["hi"] for c in points], dtype=np.float64).reshape(len(points), self.n_pose)
        if kind == "points" and not points:
            raise SolveError(f"architecture '{meta['name']}' declares no check points: "
                             "use --poses box, or add checkpoints=[...] to the architecture file")
        if kind == "segments" and len(points) < 2:
            raise SolveError(f"architecture '{meta['name']}' declares {len(points)} check point(s): "
                             "check segments need at least two (or use --poses box)")
        self.segments = np.array(list(combinations(range(len(points)), 2)), dtype=np.int64).reshape(-1, 2)
        if kind == "box":
            self.n_params = self.n_pose
            self.range = self.q_hi - self.q_lo
        elif kind == "segments":
            self.n_params = 1
            self.range = np.ones(1)
        else:
            self.n_params = 0
            self.range = np.empty(0)
        fraction = DEFAULT_VARPI.get(kind, 0.0) if varpi is None else varpi
        if not fraction > 0 and kind != "points":
            raise SolveError(f"--varpi must be > 0, not {varpi}")
        self.set_varpi(fraction)

    def set_varpi(self, fraction: float) -> None:
        """The pose threshold, a fraction of each parameter's range (verify lowers it to refine)."""
        self.varpi_fraction = fraction
        self.varpi = self.range * fraction

    def describe_text(self) -> str:
        if self.kind == "box":
            return "the whole workspace box"
        if self.kind == "points":
            return f"{self.points_lo.shape[0]} check points"
        return f"{self.segments.shape[0]} check segments (and their {self.points_lo.shape[0]} end points)"

    def describe(self) -> dict:
        return {"kind": self.kind, "varpi_fraction": self.varpi_fraction, "varpi": self.varpi.tolist(),
                "pieces": len(self.initial())}

    def initial(self) -> Pieces:
        """The pieces that cover the whole pose set."""
        if self.kind == "box":
            # The box, and the check points as pieces of their own (degenerate boxes): a violation at
            # a check point rejects a design box without refining the box around it.
            n_points = self.points_lo.shape[0]
            lo = np.concatenate([self.q_lo[:, None], self.points_lo.T], axis=1)
            hi = np.concatenate([self.q_hi[:, None], self.points_hi.T], axis=1)
            return Pieces(lo, hi, np.zeros(1 + n_points, dtype=np.int64))
        if self.kind == "points":
            n = self.points_lo.shape[0]
            return Pieces(np.empty((0, n)), np.empty((0, n)), np.arange(n, dtype=np.int64))
        # The segments, and their end points (the check points) as pieces of their own: a violation at
        # a check point rejects a design box long before the piece of a segment around it is narrow.
        n = self.segments.shape[0]
        n_points = self.points_lo.shape[0]
        first = np.array([np.flatnonzero((self.segments == i).any(axis=1))[0] for i in range(n_points)])
        at = np.array([0.0 if self.segments[s, 0] == i else 1.0 for i, s in enumerate(first)])
        lo = np.concatenate([np.zeros(n), at])[None, :]
        hi = np.concatenate([np.ones(n), at])[None, :]
        return Pieces(lo, hi, np.concatenate([np.arange(n), first]).astype(np.int64))

    def initial_points(self) -> np.ndarray:
        """Which of initial()'s pieces are check points (where @points requirements apply)."""
        n_points = self.points_lo.shape[0]
        if self.kind == "points":
            return np.ones(n_points, dtype=bool)
        others = 1 if self.kind == "box" else self.segments.shape[0]
        return np.concatenate([np.zeros(others, dtype=bool), np.ones(n_points, dtype=bool)])

    def pose_boxes(self, pieces: Pieces) -> tuple[np.ndarray, np.ndarray]:
        """Pose boxes (n_pose, n), C-contiguous, containing every pose of each piece."""
        if self.kind == "box":
            return np.ascontiguousarray(pieces.lo), np.ascontiguousarray(pieces.hi)
        if self.kind == "points":
            return (np.ascontiguousarray(self.points_lo[pieces.ids].T),
                    np.ascontiguousarray(self.points_hi[pieces.ids].T))
        # (1 - l) M1 + l M2 is linear in l, with 1 - l and l >= 0: its hull over [l0, l1] and over the
        # enclosures of M1 and M2 is reached at l0 or l1, at the lower (upper) ends of M1 and M2.
        a = self.segments[pieces.ids, 0]
        b = self.segments[pieces.ids, 1]
        lo = np.empty((self.n_pose, len(pieces)))
        hi = np.empty_like(lo)
        for k in range(self.n_pose):  # a loop over pose coordinates, not pieces
            ends = [_on_segment(l, self.points_lo[a, k], self.points_hi[a, k], self.points_lo[b, k],
                                self.points_hi[b, k]) for l in (pieces.lo[0], pieces.hi[0])]
            lo[k] = np.minimum(ends[0][0], ends[1][0])
            hi[k] = np.maximum(ends[0][1], ends[1][1])
        return lo, hi

    def given(self, pieces: Pieces) -> np.ndarray:
        """(n,) which pieces are poses the user gives, poses of the pose set whatever the workspace shape:
        every piece of the check points and segments; on the box, the check points (a piece that is a
        check point's enclosure)."""
        if self.kind != "box":
            return np.ones(len(pieces), dtype=bool)
        return self.check_points(pieces)[0] >= 0

    def at(self, params: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Poses (n, n_pose), in double precision, at points of the pose set's own parameters (n_params,
        n) of the pieces `ids`: for a search that only picks a point (its pose box is `pose_boxes`')."""
        if self.kind == "box":
            return np.ascontiguousarray(params.T)
        mid = (self.points_lo + self.points_hi) / 2
        if self.kind == "points":
            return np.ascontiguousarray(mid[ids])
        l = params[0][:, None]
        return np.ascontiguousarray((1 - l) * mid[self.segments[ids, 0]] + l * mid[self.segments[ids, 1]])

    def centres(self, pieces: Pieces) -> np.ndarray:
        """One pose per piece (n_pose, n), inside it up to round-off: for counterexample tests."""
        if self.kind == "points":
            return np.ascontiguousarray((self.points_lo[pieces.ids].T + self.points_hi[pieces.ids].T) / 2)
        if self.kind == "box":
            return np.ascontiguousarray((pieces.lo + pieces.hi) / 2)
        l = (pieces.lo[0] + pieces.hi[0]) / 2
        a = (self.points_lo[self.segments[pieces.ids, 0]] + self.points_hi[self.segments[pieces.ids, 0]]) / 2
        b = (self.points_lo[self.segments[pieces.ids, 1]] + self.points_hi[self.segments[pieces.ids, 1]]) / 2
        return np.ascontiguousarray(((1 - l)[:, None] * a + l[:, None] * b).T)

    def check_points(self, pieces: Pieces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(is, holder, held): is (n,) the check point each piece is (-1: it is not one); and the pairs
        (holder[i], held[i]) of a piece that is not a check point and a check point that is one of its
        poses: on the segments the end points its lambda range reaches, on the box the check points whose
        enclosure lies in it, sorted by holder. None on the check points (every piece is one)."""
        n = len(pieces)
        point = np.full(n, -1, np.int64)
        none = (point, np.empty(0, np.int64), np.empty(0, np.int64))
        if self.kind == "points" or n == 0 or self.points_lo.shape[0] == 0:
            return none
        if self.kind == "segments":
            ends = self.segments[pieces.ids]
            l0, l1 = pieces.lo[0], pieces.hi[0]
            degenerate = l0 == l1
            point[degenerate] = np.where(l0[degenerate] == 0.0, ends[degenerate, 0], ends[degenerate, 1])
            holds = np.stack([~degenerate & (l0 == 0.0), ~degenerate & (l1 == 1.0)], axis=1)
            holder, end = np.nonzero(holds)
            return point, holder, ends[holder, end]
        plo, phi = self.points_lo.T[:, None, :], self.points_hi.T[:, None, :]  # (n_pose, 1, n_points)
        lo, hi = pieces.lo[:, :, None], pieces.hi[:, :, None]
        same = np.all((lo == plo) & (hi == phi), axis=0)  # (n, n_points)
        is_one = same.any(axis=1)
        point[is_one] = np.argmax(same[is_one], axis=1)
        holds = np.all((lo <= plo) & (phi <= hi), axis=0) & ~is_one[:, None]
        holder, held = np.nonzero(holds)
        return point, holder, held

    def splittable(self, pieces: Pieces) -> np.ndarray:
        """True where a piece is still wider than varpi in some parameter."""
        if self.n_params == 0:
            return np.zeros(len(pieces), dtype=bool)
        return np.any(pieces.hi - pieces.lo > self.varpi[:, None], axis=0)

    def axes(self, pieces: Pieces, prefer: np.ndarray | None = None,
             allowed: np.ndarray | None = None) -> np.ndarray:
        """The parameter each piece would be cut along: the widest relative to varpi among those still
        wider than varpi (and `allowed`, (n_params, n)), taking first those marked in `prefer`."""
        ratio = (pieces.hi - pieces.lo) / self.varpi[:, None]
        score = np.where(ratio > 1, ratio, -np.inf)
        if allowed is not None:
            score = np.where(allowed, score, -np.inf)
        if prefer is not None:
            score = score + np.where(prefer & (ratio > 1), 1e300, 0.0)
        if score.shape[0] == 1:
            return np.zeros(score.shape[1], dtype=np.int64)
        return argmax_rows(score)

    def split(self, pieces: Pieces, axis: np.ndarray | None = None) -> Pieces:
        """Both halves of every piece, cut at the middle of parameter `axis` (default: the widest
        relative to varpi): halves 0..n-1 are the lower ones, n..2n-1 the upper ones."""
        n = len(pieces)
        if n == 0 or self.n_params == 0:
            return Pieces(np.empty((self.n_params, 0)), np.empty((self.n_params, 0)), np.empty(0, dtype=np.int64))
        if axis is None:
            axis = self.axes(pieces)
        cols = np.arange(n)
        mid = (pieces.lo[axis, cols] + pieces.hi[axis, cols]) / 2
        lower_hi = pieces.hi.copy()
        lower_hi[axis, cols] = mid
        upper_lo = pieces.lo.copy()
        upper_lo[axis, cols] = mid
        return Pieces(np.concatenate([pieces.lo, upper_lo], axis=1), np.concatenate([lower_hi, pieces.hi], axis=1),
                      np.concatenate([pieces.ids, pieces.ids]))


def _on_segment(l: np.ndarray, alo, ahi, blo, bhi) -> tuple[np.ndarray, np.ndarray]:
    """An enclosure of (1 - l) a + l b over a in [alo, ahi], b in [blo, bhi], for doubles l in [0, 1]: the
    ends' own enclosures at l = 0 and l = 1 (exact), else every operation rounded to nearest and then
    stepped one ulp outward (the exact result lies between the neighbours of the nearest double)."""
    dn = (lambda v: np.nextafter(v, -np.inf))
    up = (lambda v: np.nextafter(v, np.inf))
    u = 1 - l
    exact = l >= 0.5  # (Sterbenz: 1 - l is exact there)
    u_lo, u_hi = np.where(exact, u, np.maximum(dn(u), 0.0)), np.where(exact, u, np.minimum(up(u), 1.0))
    lo = dn(dn(np.where(alo >= 0, u_lo, u_hi) * alo) + dn(l * blo))
    hi = up(up(np.where(ahi >= 0, u_hi, u_lo) * ahi) + up(l * bhi))
    lo = np.where(l == 0, alo, np.where(l == 1, blo, lo))
    hi = np.where(l == 0, ahi, np.where(l == 1, bhi, hi))
    return lo, hi
