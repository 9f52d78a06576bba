"""The piece table: every pose piece in play, stored once, with its pose box, centre and workspace state.

A piece is cut the same way for every design box that needs it cut (the same axis gives the same
halves), so the table remembers each piece's halves per axis: the pairs of sibling design boxes, which
inherit the same pieces, share the halves instead of computing them again.

Pairs refer to pieces by index, so a round hands the compiled module the whole table and one index per
pair: pose boxes are computed once per piece (when it is created), never per pair and round. The table
grows as pieces are bisected and is compacted when most of it is no longer referenced.
"""
from __future__ import annotations

import numpy as np

from .poses import Pieces, PoseSet


NOT_CUT = -1
OUTSIDE = -2


class PieceTable:
    def __init__(self, poses: PoseSet, module, capacity: int = 1024):
        self.poses = poses
        self.module = module
        self.size = 0
        self._alloc(capacity)

    def _alloc(self, capacity: int) -> None:
        old = getattr(self, "lo", None)
        ns, nq = self.poses.n_params, self.poses.n_pose
        arrays = {
            "lo": np.empty((ns, capacity)), "hi": np.empty((ns, capacity)),
            "ids": np.empty(capacity, dtype=np.int64),
            "qlo": np.empty((nq, capacity)), "qhi": np.empty((nq, capacity)),
            "centre": np.empty((nq, capacity)), "inside": np.empty(capacity, dtype=bool),
            # the compiled module's operations on pose parameters alone, once per piece
            "qt": np.empty((capacity, self.module.pose_part_size, 2)),
            "qf": np.empty((capacity, self.module.pose_flags_size), dtype=np.uintc),
            # the halves a piece was already cut into, per axis (lower, upper): table indices, or NOT_CUT,
            # or OUTSIDE for a half wholly outside the workspace (not stored)
            "halves": np.full((capacity, ns, 2), NOT_CUT, dtype=np.int64),
        }
        if old is not None:
            for name, arr in arrays.items():
                if name in ("qt", "qf", "halves"):
                    arr[:self.size] = getattr(self, name)[:self.size]
                else:
                    arr[..., :self.size] = getattr(self, name)[..., :self.size]
        for name, arr in arrays.items():
            setattr(self, name, arr)
        self.capacity = capacity

    def reset(self) -> "PieceTable":
        """Empty, keeping the memory (a worker process solves many slices with one table)."""
        self.size = 0
        self.halves[...] = NOT_CUT
        return self

    def pieces(self, index: np.ndarray) -> Pieces:
        return Pieces(np.take(self.lo, index, axis=1), np.take(self.hi, index, axis=1), self.ids.take(index))

    def add(self, pieces: Pieces, inside: np.ndarray, qlo: np.ndarray | None = None,
            qhi: np.ndarray | None = None) -> np.ndarray:
        """Store pieces (with their workspace state, and their pose boxes when known) and return their
        indices."""
        n = len(pieces)
        if self.size + n > self.capacity:
            self._alloc(max(2 * self.capacity, self.size + n))
        sl = slice(self.size, self.size + n)
        self.lo[:, sl], self.hi[:, sl], self.ids[sl] = pieces.lo, pieces.hi, pieces.ids
        if n:
            if qlo is None:
                qlo, qhi = self.poses.pose_boxes(pieces)
            qlo, qhi = np.ascontiguousarray(qlo), np.ascontiguousarray(qhi)  # (pose_part reads C layout)
            self.qlo[:, sl], self.qhi[:, sl] = qlo, qhi
            self.centre[:, sl] = self.poses.centres(pieces)
            self.module.pose_part(qlo, qhi, n, out=(self.qt[sl], self.qf[sl]))
        self.inside[sl] = inside
        self.size += n
        return np.arange(sl.start, sl.stop, dtype=np.int64)

    def compact(self, live: np.ndarray) -> np.ndarray:
        """Keep only the pieces `live` (sorted unique indices); returns old index -> new index."""
        remap = np.full(self.size, -1, dtype=np.int64)
        remap[live] = np.arange(len(live))
        for name in ("lo", "hi", "ids", "qlo", "qhi", "centre", "inside"):
            arr = getattr(self, name)
            arr[..., :len(live)] = np.take(arr, live, axis=-1)
        for name in ("qt", "qf"):
            arr = getattr(self, name)
            arr[:len(live)] = np.take(arr, live, axis=0)
        # the cuts of the pieces kept, where both their halves are kept too (else: to be made again)
        halves = np.take(self.halves, live, axis=0)
        stored = halves >= 0
        halves[stored] = remap[halves[stored]]
        halves[(halves == NOT_CUT).any(axis=2)] = NOT_CUT  # (remap gives NOT_CUT for a half not kept)
        self.halves[:len(live)] = halves
        self.halves[len(live):self.size] = NOT_CUT
        self.size = len(live)
        return remap

    def state(self) -> dict[str, np.ndarray]:
        n = self.size
        return {"piece_lo": self.lo[:, :n], "piece_hi": self.hi[:, :n], "piece_ids": self.ids[:n],
                "piece_inside": self.inside[:n]}

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.reset()
        pieces = Pieces(arrays["piece_lo"], arrays["piece_hi"], arrays["piece_ids"])
        self.add(pieces, arrays["piece_inside"])
