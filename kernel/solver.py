"""The solver: the two loops of section 4.2, run on whole frontiers of (design box, pose piece) pairs.

Loop 1 runs over design boxes and loop 2 over pose pieces, with the paper's -1 / 0 / 1 logic, but each
round evaluates every pending pair of a block of design boxes in one call of the compiled module:

- a pair proved satisfied is dropped (what is proved for a box holds for its halves);
- a pair proved violated, on a piece inside the pose set, makes its design box infeasible, even when
  other pairs of the box are undecided (the paper stops at the first undecided pose box; scanning on
  proves several times more volume infeasible);
- an undecided pair is bisected in pose while its piece is wider than varpi (and not finer than its
  design box, relative to their ranges); once a narrow piece stays undecided, the design box is bisected
  along its widest parameter relative to epsilon, unless every width is below epsilon, when it is
  neglected; both halves inherit only the pairs still undecided, with the constraints still undecided
  on each;
- a box whose pairs are all proved is feasible.

Beyond the paper:
- constraints on design parameters alone are evaluated once per design box: one extra pair, next to
  the box's other pairs, so that the module computes the box's design part once for all of them;
- constraints on pose parameters alone (a workspace shape) bound the whole workspace box: they are
  evaluated once per piece of the box; a piece wholly outside is dropped, one on the border is certified
  only when the whole piece is satisfied (a violation there proves nothing, the violating poses may lie
  outside). The check points and the segments between them are poses the user gives, poses of every
  pose set whatever the shape (kernel/workspace.py, the one rule for what a violation proves);
- pose parameters occurring more than once in an undecided constraint are bisected first: bisecting one
  that occurs once cannot tighten the natural enclosure, only isolate a violation; the choice is among
  the parameters still wider than varpi and not finer than the design box (a preferred one already
  fine gives way to another);
- a counterexample test (the midpoint of a new design box at a few poses of its pieces) bisects the box
  before its pose pieces are refined;
- with --contract, a box to bisect is first contracted (contraction.py): the parts proved feasible or
  infeasible are recorded, and the remainder is bisected as a region of its cell of the bisection tree.
Every decision about a design box depends only on that box, so the paving does not depend on how boxes
are batched: an interrupted and resumed run gives the same result.

The rules are written here; the passes over the pairs that carry them out (the fate of each pair, the
pairs of the next round in owner order, the halves' inherited pairs, the pose axis of each piece) run in
the compiled module (kernel/bookkeeping.py), so that a round costs little beyond its evaluation.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from generator.form_option import split_form

from .errors import SolveError
from .allocator import raise_thresholds
from .arrays import ranges
from .evaluator import Evaluator
from .bisection import Bisector
from .bookkeeping import Bookkeeping
from .contraction import Contractor, check_pose_set
from .paving import Paving, box_volumes
from .poses import Pieces, PoseSet
from .table import NOT_CUT, OUTSIDE, PieceTable
from .workspace import Workspace

BATCH_PAIRS = 32768       # pairs evaluated per round (one C call); a round never splits a design box
COUNTEREXAMPLE_POSES = 8  # poses tried at the midpoint of each new design box
POSE_TO_DESIGN = 1.0      # pose pieces are refined down to this fraction of their design box (relative)


def _decided(out) -> float:
    """The volume a contraction (contraction.Contracted) decided: removed or proved feasible."""
    return float(np.sum(box_volumes(out.feasible[0], out.feasible[1])) + np.sum(box_volumes(out.infeasible[0],
                                                                                     out.infeasible[1])))


@dataclass
class Verdicts:
    """What the module says of a round's pairs (Solver._evaluate): per pair its class (-1 violated, 0
    undecided, 1 satisfied), undecided constraint bits, monotone pose bits (or None) and whether a violation
    holds at every point of it; per new box (`fresh`, indices) the class and undecided bits of its design-only
    constraints (None without any); per box whether it is infeasible and whether only bisecting it can
    decide it (filled in by the evaluation and the triage)."""
    infeasible: np.ndarray
    must_bisect: np.ndarray
    fresh: np.ndarray
    cls: np.ndarray | None = None
    und: np.ndarray | None = None
    monotone: np.ndarray | None = None
    everywhere: np.ndarray | None = None
    design_cls: np.ndarray | None = None
    design_und: np.ndarray | None = None


@dataclass
class Fate:
    """The fate of a round's design boxes (Solver._decide_boxes): their bounds after contraction and one
    mask (m,) per fate."""
    lo: np.ndarray
    hi: np.ndarray
    feasible: np.ndarray
    neglected: np.ndarray
    infeasible: np.ndarray
    bisect: np.ndarray
    remaining: np.ndarray


@dataclass
class Work:
    """A block of pending work: design boxes (n_design, m) and their pairs, sorted by owner."""

    lo: np.ndarray
    hi: np.ndarray
    fresh: np.ndarray        # (m,) design-only constraints and counterexample test still to do
    owner: np.ndarray        # (k,) index of each pair's design box in this block
    piece: np.ndarray        # (k,) index of each pair's pose piece in the piece table
    mask: np.ndarray         # (words, k) uint64: constraints still undecided on the pair
    counts: np.ndarray | None = None  # (n_design,) pairs per box, when known
    # with contraction, boxes are regions of the cells of the bisection tree: each box's cell and heap
    # index (bisection.py); None without contraction (every box is its own cell)
    clo: np.ndarray | None = None
    chi: np.ndarray | None = None
    node: np.ndarray | None = None

    @property
    def n_boxes(self) -> int:
        return self.lo.shape[1]

    @property
    def n_pairs(self) -> int:
        return self.owner.shape[0]

    def volume(self) -> float:
        return float(np.sum(box_volumes(self.lo, self.hi)))

    def pair_counts(self) -> np.ndarray:
        """(n_boxes,) the number of pairs of each box."""
        return self.counts if self.counts is not None else np.bincount(self.owner, minlength=self.n_boxes)

    @staticmethod
    def concat(blocks: list["Work"]) -> "Work":
        if len(blocks) == 1:
            return blocks[0]
        offsets = np.cumsum([0] + [b.n_boxes for b in blocks[:-1]])
        return Work(
            lo=np.concatenate([b.lo for b in blocks], axis=1),
            hi=np.concatenate([b.hi for b in blocks], axis=1),
            fresh=np.concatenate([b.fresh for b in blocks]),
            owner=np.concatenate([b.owner + o for b, o in zip(blocks, offsets)]),
            piece=np.concatenate([b.piece for b in blocks]),
            mask=np.concatenate([b.mask for b in blocks], axis=1),
            counts=None if any(b.counts is None for b in blocks) else np.concatenate([b.counts for b in blocks]),
            **_cells_concat(blocks),
        )

    def split(self, max_pairs: int) -> list["Work"]:
        """Blocks of at most about max_pairs pairs (whole design boxes), in order."""
        if self.n_pairs <= max_pairs or self.n_boxes <= 1:
            return [self]
        ends = np.cumsum(self.pair_counts())
        cuts, start = [], 0
        while start < self.n_boxes:
            base = ends[start - 1] if start else 0
            stop = max(int(np.searchsorted(ends, base + max_pairs, side="right")), start + 1)
            cuts.append((start, stop))
            start = stop
        starts = np.concatenate([[0], ends])
        return [self.box_range(a, b, int(starts[a]), int(starts[b])) for a, b in cuts]

    def box_range(self, a: int, b: int, pa: int, pb: int) -> "Work":
        """Boxes a..b-1, whose pairs are pa..pb-1 (pairs are grouped by owner): views where they can be."""
        return Work(np.ascontiguousarray(self.lo[:, a:b]), np.ascontiguousarray(self.hi[:, a:b]), self.fresh[a:b],
                    self.owner[pa:pb] - a, self.piece[pa:pb], np.ascontiguousarray(self.mask[:, pa:pb]),
                    None if self.counts is None else self.counts[a:b], **self._cells(np.arange(a, b)))

    def _cells(self, keep: np.ndarray) -> dict:
        if self.node is None:
            return {}
        return dict(clo=np.take(self.clo, keep, axis=1), chi=np.take(self.chi, keep, axis=1), node=self.node[keep])

    def boxes(self, keep: np.ndarray, book: "Bookkeeping | None" = None) -> "Work":
        """The sub-block of design boxes `keep` (sorted indices), with their pairs (gathered in the
        compiled module when `book` is given)."""
        new_index = np.full(self.n_boxes, -1, dtype=np.int64)
        new_index[keep] = np.arange(len(keep))
        lo, hi, fresh = np.take(self.lo, keep, axis=1), np.take(self.hi, keep, axis=1), self.fresh[keep]
        if book is not None:
            counts = self.pair_counts().take(keep)
            owner, piece, mask = book.inherit(self.owner, self.piece, self.mask, new_index, 1, int(counts.sum()))
            return Work(lo, hi, fresh, owner, piece, mask, counts, **self._cells(keep))
        owner = new_index[self.owner]
        sel = np.flatnonzero(owner >= 0)
        # np.take along the last axis: many times faster than fancy or boolean indexing there
        return Work(lo, hi, fresh, owner.take(sel), self.piece.take(sel), np.take(self.mask, sel, axis=1),
                    **self._cells(keep))


def _cells_concat(blocks: list[Work]) -> dict:
    if blocks[0].node is None:
        return {}
    return dict(clo=np.concatenate([b.clo for b in blocks], axis=1), chi=np.concatenate([b.chi for b in blocks], axis=1),
                node=np.concatenate([b.node for b in blocks]))


@dataclass(frozen=True)
class Features:
    """The speed-ups beyond the paper, each of which can be switched off to measure it (benchmarks)."""

    inherit: bool = True          # halves inherit only the undecided pairs and constraints
    counterexamples: bool = True  # midpoint test of each new design box
    scan_on: bool = True          # a violation on any pair rejects the box, even after an undecided one
    share_halves: bool = True     # a piece's halves are made once, for every design box that cuts it
    contract: tuple = ()          # contractors (kernel/contraction.py) run on the boxes to bisect
    dominance: bool = True        # a box's contraction skips what another of its items does already


class Adaptive:
    """`--contract ...+auto`: which witness kinds (contraction.WITNESS_KINDS not given), and whether the
    gradient step (where the module has derivative programs), the solve uses, chosen by what they prove on
    this problem. The first LEARN_BOXES boxes contracted (the first rounds, taken
    breadth first so that they spread over the allowed box) are contracted with every candidate, each box's
    witness poses after its pieces, counting the volume each kind removes beyond what the pieces removed and
    its items; then a kind is kept where it removed at least KEEP_SHARE of those boxes' volume and at least
    KEEP_PER_ITEM of it per item of its own per piece item (kernel/contraction.py). Those boxes are also
    contracted without the gradient step, and it is kept where it decided at least KEEP_GRADIENT of their
    volume beyond that. The counts are made in
    the rounds' fixed order, never from the clock: the choice is the same on a rerun, with --jobs or Dask
    (the parent makes it before handing work out) and after --resume (the checkpoint carries it). Sound
    whatever it chooses: each witness kind only adds proofs of its own."""

    def __init__(self, candidates: tuple[str, ...], state: dict | None = None):
        self.candidates = tuple(candidates)
        self.boxes = 0
        self.volume = 0.0
        self.removed = np.zeros(1 + len(self.candidates))
        self.items = np.zeros(1 + len(self.candidates), dtype=np.int64)
        self.chosen: tuple[str, ...] | None = None
        if state:
            self.boxes, self.volume = int(state["boxes"]), float(state["volume"])
            self.removed = np.array(state["removed"], dtype=float)
            self.items = np.array(state["items"], dtype=np.int64)
            self.chosen = None if state["chosen"] is None else tuple(state["chosen"])

    @property
    def learning(self) -> bool:
        return self.chosen is None

    @property
    def kinds(self) -> tuple[str, ...]:
        return self.candidates if self.chosen is None else self.chosen

    def count(self, volume: float, boxes: int, removed: np.ndarray, items: np.ndarray) -> None:
        from .contraction import KEEP_GRADIENT, KEEP_PER_ITEM, KEEP_SHARE, LEARN_BOXES

        self.boxes += boxes
        self.volume += volume
        self.removed += removed
        self.items += items
        if self.boxes >= LEARN_BOXES:
            base = max(int(self.items[0]), 1)
            share = self.removed[1:] / self.volume if self.volume > 0 else np.zeros(len(self.candidates))
            need = np.maximum(KEEP_SHARE, KEEP_PER_ITEM * self.items[1:] / base)
            need[[k == "gradient" for k in self.candidates]] = KEEP_GRADIENT
            self.chosen = tuple(k for k, s, n in zip(self.candidates, share, need) if s >= n)

    def as_dict(self) -> dict:
        return {"candidates": list(self.candidates), "chosen": None if self.chosen is None else list(self.chosen),
                "boxes": self.boxes, "volume": self.volume, "removed": self.removed.tolist(),
                "items": self.items.tolist()}

    def describe(self) -> str:
        """What auto chose and why, in a line: 'chose vertex: on the first 529 boxes contracted, witness
        removed 0.0% of their volume (0.89 items per piece item), ...'."""
        base = max(int(self.items[0]), 1)
        parts = ", ".join(f"{k} {r / self.volume if self.volume else 0:.1%} ({n / base:.2g})"
                          for k, r, n in zip(self.candidates, self.removed[1:], self.items[1:]) if k != "gradient")
        told = f"the volume removed beyond the pose pieces' (items per piece item): {parts}"
        if "gradient" in self.candidates:
            r = self.removed[1 + self.candidates.index("gradient")]
            told += f"; gradient decided {r / self.volume if self.volume else 0:.1%} beyond the rest"
        if self.chosen is None:
            return (f"used every candidate: the solve ended within its learning ({self.boxes:,} boxes "
                    f"contracted); {told}")
        return f"chose {'+'.join(self.chosen) or 'none of them'} on the first {self.boxes:,} boxes contracted; {told}"


@dataclass
class Stats:
    boxes_tested: int = 0        # design boxes evaluated (each once, when created)
    pair_evaluations: int = 0    # (design box, pose piece) pairs evaluated
    extra_evaluations: int = 0   # design-only, workspace-shape and counterexample evaluations
    rounds: int = 0
    design_bisections: int = 0
    pose_bisections: int = 0     # pose pieces cut (for a pair)
    halves_made: int = 0         # pose pieces made by cutting (shared by the pairs that cut a piece alike)
    counterexamples: int = 0     # design boxes bisected early by the counterexample test
    test_evaluations: int = 0    # pairs evaluated by the built-in accuracy or singularity test
    contracted: int = 0          # design boxes contracted
    contraction_items: int = 0   # (box, pose piece or witness pose) items they were contracted with
    contraction_skipped: int = 0  # sides of items skipped, another item of the box doing them (dominance)
    decided_by_contraction: float = 0.0  # volume contraction proved feasible or infeasible
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Problem:
    """What the solver needs from a compiled module's metadata, and the requirements chosen."""

    design_lo: np.ndarray
    design_hi: np.ndarray
    epsilon: np.ndarray
    words: int                   # the constraints' mask words (what the compiled module reads)
    design_bits: np.ndarray      # (mask_words,) uint64 masks: required design-only constraints,
    pose_bits: np.ndarray        # (words,) every pose-only constraint (the workspace shape),
    mixed_bits: np.ndarray       # (mask_words,) required constraints and tests on every pose piece,
    point_bits: np.ndarray       # (mask_words,) and on the check-point pieces (adds the @points ones)
    multi_pose: np.ndarray       # (n_constraints, n_pose) the pose parameter occurs more than once in g
    tests: tuple = ()            # built-in tests in play ("accuracy", "singularity"): one more mask word
    accuracy_test: str = "certified"
    accuracy_bounds: tuple | None = None   # (dx_lo, dx_hi, drho_lo, drho_hi)
    requirements: tuple = ()     # labels, for meta

    @property
    def mask_words(self) -> int:
        return self.words + (1 if self.tests else 0)

    @property
    def bisector(self) -> Bisector:
        return Bisector(self.epsilon)

    @staticmethod
    def from_module(module, eps_scale: float = 1.0, require: str | None = None, run_poses: str = "box",
                    accuracy_test: str = "certified", delta_x=None, delta_rho=None) -> "Problem":
        from . import requirements as rq

        meta = module.meta
        if not (eps_scale > 0 and math.isfinite(eps_scale)):
            raise SolveError(f"--eps-scale must be a positive number, not {eps_scale}")
        if accuracy_test not in rq.ACCURACY_TESTS:
            raise SolveError(f"--accuracy-test: {accuracy_test!r} (choose from {', '.join(rq.ACCURACY_TESTS)})")
        words = module.words
        reqs = rq.parse(require, meta, run_poses)
        mk = rq.masks(reqs, meta, words)
        extra = 1 if mk.tests else 0
        pose_bits = np.zeros(words, dtype=np.uint64)
        for j, c in enumerate(meta["constraints"]):
            if c["kind"] == "pose":
                pose_bits[j // 64] |= np.uint64(1) << np.uint64(j % 64)
        pose_names = [p["name"] for p in meta["pose"]]
        multi = np.array([[c.get("occurrences", {}).get(q, 2) > 1 for q in pose_names]
                          for c in meta["constraints"]], dtype=bool).reshape(len(meta["constraints"]), len(pose_names))
        bounds = None
        if mk.tests:
            try:
                bounds = module.accuracy_bounds(delta_x, delta_rho)
            except Exception as exc:  # the module's own message names the bad value
                raise SolveError(f"accuracy bounds: {exc}") from None
        return Problem(
            design_lo=np.array([p["lo"] for p in meta["design"]]),
            design_hi=np.array([p["hi"] for p in meta["design"]]),
            epsilon=np.array([p["epsilon"] for p in meta["design"]]) * eps_scale,
            words=words, design_bits=mk.design[:words + extra], pose_bits=pose_bits,
            mixed_bits=mk.pair_any[:words + extra], point_bits=mk.pair_point[:words + extra],
            multi_pose=multi, tests=mk.tests, accuracy_test=accuracy_test, accuracy_bounds=bounds,
            requirements=tuple(rq.describe(reqs)))


class Solver:
    """Classifies design boxes into feasible, neglected and infeasible ones (see the module doc)."""

    def __init__(self, module, problem: Problem, poses: PoseSet, batch_pairs: int = BATCH_PAIRS,
                 features: Features = Features(), table: PieceTable | None = None):
        raise_thresholds()  # (every round frees and allocates megabytes: allocator.py)
        self.module = module
        self.problem = problem
        self.poses = poses
        self.features = features
        self.batch_pairs = batch_pairs
        self.table = PieceTable(poses, module) if table is None else table.reset()  # (a worker reuses its table)
        self.book = Bookkeeping(module)
        self.stats = Stats()
        self.evaluator = Evaluator(module, problem, self.stats)
        self.workspace = Workspace(poses, self.evaluator, problem, self.stats)
        # per pose parameter, the constraints in which it occurs more than once (box pose sets: these
        # parameters are cut first), as mask words
        self.prefer_bits = None
        if poses.kind == "box":
            multi = problem.multi_pose
            self.prefer_bits = np.zeros((poses.n_params, problem.words), dtype=np.uint64)
            for c, q in zip(*np.nonzero(multi)):
                self.prefer_bits[q, c // 64] |= np.uint64(1) << np.uint64(c % 64)
        self.paving = Paving(module.n_design)
        self.stack: list[Work] = []
        self.outside: list = []  # pending work held elsewhere (parallel.Task: queued or on a worker)
        self.workspace_lo = np.ascontiguousarray(poses.q_lo[:, None])
        self.workspace_hi = np.ascontiguousarray(poses.q_hi[:, None])
        self.has_design = bool(problem.design_bits.any())
        # with derivative-based forms the module says in which pose parameters a pair is monotone
        form = module.meta.get("form", "natural")
        self.use_monotone = poses.kind == "box" and split_form(form)[1] in ("monotone", "best")
        # the pose piece the design-only constraints are evaluated with (any pose would do)
        self.workspace_piece = int(self.table.add(Pieces(*self._workspace_params(), np.zeros(1, np.int64)),
                                                  np.ones(1, dtype=bool))[0]) if self.has_design else -1
        self.apb_width = problem.design_hi - problem.design_lo
        self._compacted_size = 4096
        self.witnesses: list | None = None  # set to [] to record, per infeasible box, a violating pose box
        # (design lo, design hi, pose lo, pose hi; the pose None for a design-only violation)
        # set to [] to keep, per round that neglects boxes, (their pending work: a Work with every pair still
        # undecided, which boxes of it have a design-only constraint undecided): verify refines them further
        self.undecided: list | None = None
        check_pose_set(features.contract, poses.kind, module.n_pose)
        self.contractor = Contractor(module, features.contract, problem.words, problem.epsilon, poses,
                                     self.workspace.members) if features.contract else None
        self.adaptive = Adaptive(self.contractor.candidates) if self.contractor and self.contractor.candidates \
            else None

    def use_gradient(self) -> bool:
        """Whether contraction takes the gradient step now: --contract's, or auto's (while it learns, with
        every candidate)."""
        if self.contractor is None:
            return False
        return "gradient" in self.contractor.names or (self.adaptive is not None and "gradient" in self.adaptive.kinds)

    def witness_kinds(self) -> tuple[str, ...]:
        """The witness kinds contraction uses now: those of --contract, and auto's (all its candidates
        while it learns), in the order of contraction.WITNESS_KINDS."""
        from .contraction import WITNESS_KINDS

        if self.contractor is None:
            return ()
        extra = self.adaptive.kinds if self.adaptive is not None else ()
        return tuple(k for k in WITNESS_KINDS if k in self.contractor.witness_kinds or k in extra)

    def settled_features(self) -> Features:
        """The features with auto's choice made fixed (what worker processes solve with, once it is made)."""
        if self.adaptive is None:
            return self.features
        from dataclasses import replace

        from .contraction import CONTRACTORS

        if self.adaptive.learning:
            raise RuntimeError("auto has not chosen yet")
        names = (set(self.features.contract) - {"auto"}) | set(self.adaptive.chosen)
        return replace(self.features, contract=tuple(n for n in CONTRACTORS if n in names))

    # -- the pending work -----------------------------------------------------------------------
    def start(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Pending work: design boxes (n_design, m), each with every piece of the pose set."""
        self.stack.append(self._fresh_work(np.ascontiguousarray(lo, dtype=np.float64),
                                           np.ascontiguousarray(hi, dtype=np.float64)))

    def _fresh_work(self, lo: np.ndarray, hi: np.ndarray) -> Work:
        """Design boxes with every piece of the pose set and every constraint undecided."""
        if not hasattr(self, "_base"):
            self._base, self._base_kept = self._add_pieces(self.poses.initial(), self.poses.initial_points())
        m, k = lo.shape[1], len(self._base)
        if not hasattr(self, "_base_mask"):  # requirements restricted to the check points (@points)
            points = self.poses.initial_points()[np.asarray(self._base_kept)]
            self._base_mask = np.where(points[None, :], self.problem.point_bits[:, None],
                                       self.problem.mixed_bits[:, None])
        mask = np.tile(self._base_mask, m)
        cells = {}
        if self.contractor is not None:
            clo, chi, node = self.problem.bisector.enclosing(lo, hi, self.problem.design_lo, self.problem.design_hi)
            cells = dict(clo=clo, chi=chi, node=node)
        return Work(lo, hi, np.ones(m, dtype=bool), np.repeat(np.arange(m, dtype=np.int64), k),
                    np.tile(self._base, m), mask, **cells)

    def pending_volume(self) -> float:
        return math.fsum([w.volume() for w in self.stack] + [t.work.volume() for t in self.outside])

    def pending_boxes(self) -> int:
        return sum(w.n_boxes for w in self.stack) + sum(t.work.n_boxes for t in self.outside)

    def done(self) -> bool:
        return not self.stack

    # -- pose pieces ------------------------------------------------------------------------------
    def _add_pieces(self, pieces: Pieces, given: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Store new pieces not wholly outside the workspace shape, each with whether it is inside (its
        violations are proofs: kernel/workspace.py); `given`: which are poses the user gives (default: none,
        as for the halves of a cut). Returns (their table indices, which of `pieces` were kept)."""
        n = len(pieces)
        given = np.zeros(n, dtype=bool) if given is None else given
        members = self.workspace.members(pieces, given=given | (self.poses.kind != "box"))
        keep = members.kept
        return self.table.add(pieces.take(keep), members.inside[keep], members.qlo[:, keep], members.qhi[:, keep]), keep

    def _cut_pieces(self, piece: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both halves of each piece cut along its axis, as _add_pieces returns them for
        poses.split(...) (lower halves first): halves already made for another pair are reused."""
        t = self.table
        n = len(piece)
        if n == 0:
            return np.empty(0, np.int64), np.empty(0, bool)
        if not self.features.share_halves:
            self.stats.halves_made += 2 * n
            return self._add_pieces(self.poses.split(t.pieces(piece), axis))
        todo = t.halves[piece, axis, 0] == NOT_CUT
        if todo.any():
            key = np.unique(piece[todo] * self.poses.n_params + axis[todo])
            p, a = key // self.poses.n_params, key % self.poses.n_params
            self.stats.halves_made += 2 * len(key)
            new, kept = self._add_pieces(self.poses.split(t.pieces(p), a))
            made = np.full(2 * len(key), OUTSIDE, dtype=np.int64)
            made[kept] = new
            t.halves[p, a, 0], t.halves[p, a, 1] = made[:len(key)], made[len(key):]
        lower, upper = t.halves[piece, axis, 0], t.halves[piece, axis, 1]
        both = np.concatenate([lower, upper])
        kept = both >= 0
        return both[kept], kept

    def _workspace_params(self) -> tuple[np.ndarray, np.ndarray]:
        """Pose-set parameters of some piece (its pose box is what design-only evaluations read)."""
        base = self.poses.initial()
        return base.lo[:, :1].copy(), base.hi[:, :1].copy()

    def _compact(self) -> None:
        """Drop the pieces no pending pair refers to, when they are most of the table."""
        if self.table.size < 4096:
            return
        used = np.zeros(self.table.size, dtype=bool)
        held = [w for w, _ in self.undecided or ()]  # (the neglected boxes' work refers to pieces too)
        for w in self.stack + held:
            used[w.piece] = True
        if self.has_design:
            used[self.workspace_piece] = True
        live = np.flatnonzero(used)
        if len(live) * 2 > self.table.size:
            return
        remap = self.table.compact(live)
        for w in self.stack + held:
            w.piece = remap[w.piece]
        if self.has_design:
            self.workspace_piece = int(remap[self.workspace_piece])

    # -- one round ----------------------------------------------------------------------------------
    def step(self) -> None:
        """Take a block of pending work from the stack, evaluate it in one batch, push what is left."""
        blocks, pairs = [], 0
        at = 0 if self.adaptive is not None and self.adaptive.learning else -1  # (learning: breadth first)
        while self.stack and (not blocks or pairs + self.stack[at].n_pairs <= self.batch_pairs):
            blocks.append(self.stack.pop(at))
            pairs += blocks[-1].n_pairs
        work = Work.concat(blocks)
        self.stats.rounds += 1
        for block in reversed(self._round(work)):
            self.stack.extend(reversed(block.split(self.batch_pairs)))
        if self.table.size > 2 * self._compacted_size:
            self._compact()
            self._compacted_size = max(self.table.size, 4096)

    def _round(self, w: Work) -> list[Work]:
        """One round on a block of work: every pair evaluated (_evaluate), the fate of each pair
        (_triage), the pose pieces cut (_cut_poses), the fate of each design box (_decide_boxes, with
        contraction), the boxes decided recorded (_record), and the work left (_next_work)."""
        v = self._evaluate(w)
        axis, splittable = self._pose_axes(w, v.monotone)
        violating, violating_pair = self._violating_pieces(w, v.cls, v.everywhere & self.table.inside.take(w.piece),
                                                           splittable)
        if self.witnesses is not None:  # (design lo, design hi, pose lo, pose hi) of a violation per box
            t = self.table
            for o in np.flatnonzero(violating >= 0):
                p = violating[o]
                self.witnesses.append((w.lo[:, o].copy(), w.hi[:, o].copy(), t.qlo[:, p].copy(), t.qhi[:, p].copy()))
        new_mask, action, n_kept, n_cut = self._triage(w, v, splittable)
        owner, piece, mask, count = self._cut_poses(w, new_mask, action, axis, n_kept, n_cut)
        fate = self._decide_boxes(w, v, new_mask, count)
        self._record(w, fate, violating, violating_pair)
        rest = Work(fate.lo, fate.hi, np.zeros(w.n_boxes, dtype=bool), owner, piece, mask, count, w.clo, w.chi,
                    w.node)
        return self._next_work(rest, v, fate)

    def _evaluate(self, w: Work) -> "Verdicts":
        """Every pair of the block in one call over the piece table; each new design box also gets one pair
        for its design-only constraints, placed before its other pairs so that the module's design part
        (computed once per run of pairs sharing a design box) serves both."""
        m, k = w.n_boxes, w.n_pairs
        t = self.table
        v = Verdicts(infeasible=np.zeros(m, dtype=bool), must_bisect=np.zeros(m, dtype=bool),
                     fresh=np.flatnonzero(w.fresh))
        fresh = v.fresh
        self.stats.boxes_tested += len(fresh)
        if self.has_design and len(fresh):
            owner = np.concatenate([fresh, w.owner])
            order = np.argsort(2 * owner + np.concatenate([np.zeros(len(fresh), np.int64), np.ones(k, np.int64)]),
                               kind="stable")
            piece = np.concatenate([np.full(len(fresh), self.workspace_piece), w.piece])[order]
            mask = np.take(np.concatenate([np.repeat(self.problem.design_bits[:, None], len(fresh), axis=1),
                                           w.mask], axis=1), order, axis=1)
            c, u, mo, ev = self.evaluator.classify(w.lo, w.hi, t.qlo, t.qhi, len(owner), owner[order], piece, mask,
                                                   (t.qt, t.qf), monotone=self.use_monotone, everywhere=True)
            back = np.empty_like(order)
            back[order] = np.arange(len(order))
            v.design_cls = c[back[:len(fresh)]]
            v.design_und = np.take(u, back[:len(fresh)], axis=1)
            v.cls, v.und = c[back[len(fresh):]], np.take(u, back[len(fresh):], axis=1)
            v.everywhere = ev[back[len(fresh):]]
            v.monotone = None if mo is None else mo[back[len(fresh):]]
            v.infeasible[fresh[v.design_cls == -1]] = True   # whatever the pose: no design of the box is valid
            if self.witnesses is not None:  # (no pose box: a design-only constraint fails at every pose)
                self.witnesses.extend((w.lo[:, o].copy(), w.hi[:, o].copy(), None, None)
                                      for o in fresh[v.design_cls == -1])
            v.must_bisect[fresh[v.design_cls == 0]] = True   # only bisecting the design box can decide it
            self.stats.extra_evaluations += len(fresh)
        else:
            v.cls, v.und, v.monotone, v.everywhere = self.evaluator.classify(
                w.lo, w.hi, t.qlo, t.qhi, k, w.owner, w.piece, w.mask, (t.qt, t.qf), monotone=self.use_monotone,
                everywhere=True)
        self.stats.pair_evaluations += k
        return v

    def _triage(self, w: Work, v: "Verdicts", splittable: np.ndarray):
        """The fate of each pair (the rules of the module doc, carried out in the compiled module): per pair
        its undecided constraints (new_mask) and its action; per box infeasible and must_bisect (in v). With
        counterexamples, a box proved not wholly feasible is bisected instead of cut in pose.
        Returns (new_mask, action, n_kept, n_cut)."""
        new_mask, action, (n_kept, n_cut, n_candidates) = self.book.triage(
            w.owner, w.piece, self.table.inside, v.cls, splittable, w.fresh, w.mask, v.und, self.features.scan_on,
            v.infeasible, v.must_bisect)
        if n_cut and n_candidates and self.features.counterexamples:
            hit = self._counterexamples(w, np.flatnonzero(action == 3), new_mask)
            if len(hit):
                v.must_bisect[hit] = True
                demoted = (action >= 2) & v.must_bisect.take(w.owner)
                action[demoted] = 1
                n_kept, n_cut = n_kept + int(demoted.sum()), n_cut - int(demoted.sum())
        return new_mask, action, n_kept, n_cut

    def _cut_poses(self, w: Work, new_mask, action, axis, n_kept: int, n_cut: int):
        """Pose bisection: both halves of each piece to cut, with the constraints still undecided on it.
        Returns the pairs left, grouped by box: (owner, piece, mask, count per box)."""
        split_idx = np.flatnonzero(action >= 2) if n_cut else np.empty(0, np.int64)
        self.stats.pose_bisections += len(split_idx)
        new, keep_halves = self._cut_pieces(w.piece[split_idx], axis[split_idx])
        return self.book.regroup(w.owner, w.piece, new_mask, action, w.n_boxes, n_kept, n_cut, keep_halves, new)

    def _decide_boxes(self, w: Work, v: "Verdicts", new_mask, count) -> "Fate":
        """The fate of each design box: feasible (no pair left), infeasible, to bisect (contracted first:
        the parts contraction proves are recorded there, the remainder is bisected, or neglected once
        narrower than epsilon), or kept with its pairs still to cut in pose."""
        feasible = ~v.infeasible & ~v.must_bisect & (count == 0)
        bisect = ~v.infeasible & v.must_bisect
        lo, hi = w.lo, w.hi
        if self.contractor is not None and bisect.any():  # (every box to bisect is contracted first)
            lo, hi, decided = self._contract(w, np.flatnonzero(bisect), new_mask, v.fresh, v.design_cls,
                                             v.design_und)
            bisect &= ~decided
        narrow = self.problem.bisector.narrow(lo, hi)
        neglected = bisect & narrow
        bisect &= ~narrow
        remaining = ~v.infeasible & ~v.must_bisect & (count > 0)
        return Fate(lo, hi, feasible, neglected, v.infeasible, bisect, remaining)

    def _record(self, w: Work, fate: "Fate", violating: np.ndarray, violating_pair: np.ndarray) -> None:
        """The boxes decided this round into the paving (an infeasible box with its witness)."""
        for category, sel in (("feasible", fate.feasible), ("neglected", fate.neglected),
                              ("infeasible", fate.infeasible)):
            if sel.any():
                idx = np.flatnonzero(sel)
                self.paving.add(category, np.take(fate.lo, idx, axis=1), np.take(fate.hi, idx, axis=1),
                                None if w.node is None else w.node[idx],
                                self._witness_boxes(violating[idx], w, idx, violating_pair[idx])
                                if category == "infeasible" else None)

    def _next_work(self, rest: Work, v: "Verdicts", fate: "Fate") -> list[Work]:
        """The work left: the boxes kept with their pairs, and the halves of the boxes bisected (and, for
        verify, the neglected boxes' undecided pairs, in self.undecided)."""
        if self.undecided is not None and fate.neglected.any():  # (their pairs still undecided, to refine later)
            idx = np.flatnonzero(fate.neglected)
            by_design = np.zeros(rest.n_boxes, dtype=bool)  # (a design-only constraint undecided: no pose cut decides it)
            if v.design_cls is not None:
                by_design[v.fresh[v.design_cls == 0]] = True
            self.undecided.append((rest.boxes(idx, self.book), by_design[idx]))
        out = []
        if fate.remaining.any():
            out.append(rest.boxes(np.flatnonzero(fate.remaining), self.book))
        if fate.bisect.any():
            out.append(self._bisect(rest, np.flatnonzero(fate.bisect)))
        return out

    def _contract(self, w: Work, boxes: np.ndarray, new_mask: np.ndarray, fresh: np.ndarray, design_cls,
                  design_und) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contraction of the boxes `boxes` of w (kernel/contraction.py) with their pairs still undecided
        (and their design-only constraints, for a new box where they are undecided): the pieces proved
        feasible and infeasible are recorded; returns the boxes' bounds with the unknown remainders in
        place of those boxes, and which boxes contraction decided entirely."""
        t = self.table
        local = np.full(w.n_boxes, -1, dtype=np.int64)
        local[boxes] = np.arange(len(boxes))
        pairs = np.flatnonzero((local.take(w.owner) >= 0) & np.any(new_mask != 0, axis=0))
        owner, piece = local.take(w.owner[pairs]), w.piece[pairs]
        mask = np.take(new_mask, pairs, axis=1)
        design_item = np.zeros(len(pairs), dtype=np.int64)  # 1: a new box's design-only item
        if design_cls is not None:  # a new box's design-only constraints, undecided: an item of its own
            d = np.flatnonzero((design_cls == 0) & (local[fresh] >= 0))
            owner = np.concatenate([local[fresh[d]], owner])
            piece = np.concatenate([np.full(len(d), self.workspace_piece), piece])
            mask = np.concatenate([np.take(design_und, d, axis=1), mask], axis=1)
            design_item = np.concatenate([np.ones(len(d), np.int64), design_item])
        order = np.argsort(2 * owner + 1 - design_item, kind="stable")  # a box's design item first
        owner, piece, mask = owner[order], piece[order], np.ascontiguousarray(np.take(mask, order, axis=1))
        words = self.problem.words
        tests = np.any(mask[words:] != 0, axis=0)
        inside = t.inside.take(piece) | (design_item[order] == 1)  # (design-only: any pose witnesses)
        has_items = np.zeros(len(boxes), dtype=bool)
        has_items[owner] = True
        blo, bhi = np.take(w.lo, boxes, axis=1), np.take(w.hi, boxes, axis=1)
        outer_off, inner_off = self._dominated(owner, piece, mask, inside, design_item[order] == 1)
        auto = self.adaptive
        kinds = self.witness_kinds()
        learning = auto is not None and auto.learning

        def contract(gradient):
            return self.contractor.contract(blo, bhi, owner, t.qlo[:, piece], t.qhi[:, piece], mask, inside, tests,
                                            outer_off, inner_off, design_item[order] == 1,
                                            params=(t.lo[:, piece], t.hi[:, piece], t.ids[piece]), kinds=kinds,
                                            pieces_first=learning, gradient=gradient)
        out = contract(self.use_gradient())
        if learning:  # the pieces and the given kinds, then each candidate
            cand = [1 + kinds.index(k) for k in auto.candidates if k != "gradient"]
            rest = [i for i in range(1 + len(kinds)) if i not in cand]
            removed = [out.removed[rest].sum(), *out.removed[cand]]
            items = [out.items[rest].sum(), *out.items[cand]]
            if "gradient" in auto.candidates:  # what the same contraction decides without it
                without = contract(False)
                removed.append(max(_decided(out) - _decided(without), 0.0))
                items.append(0)
            auto.count(float(np.sum(box_volumes(blo[:, has_items], bhi[:, has_items]))), int(has_items.sum()),
                       np.array(removed, dtype=float), np.array(items, dtype=np.int64))
        self.stats.contracted += int(has_items.sum())
        self.stats.contraction_items += len(owner)
        node = w.node[boxes]
        flo, fhi, fbox = out.feasible
        self.paving.add("feasible", flo, fhi, node[fbox])
        xlo, xhi, xbox, qlo, qhi = out.infeasible
        self.paving.add("infeasible", xlo, xhi, node[xbox], (qlo, qhi))
        self.stats.decided_by_contraction += float(np.sum(box_volumes(flo, fhi)) + np.sum(box_volumes(xlo, xhi)))
        lo, hi = w.lo.copy(), w.hi.copy()
        rlo = np.where(has_items, out.lo, blo)
        rhi = np.where(has_items, out.hi, bhi)
        lo[:, boxes], hi[:, boxes] = rlo, rhi
        decided = np.zeros(w.n_boxes, dtype=bool)
        decided[boxes] = np.any(rlo > rhi, axis=0)
        return lo, hi, decided

    def _dominated(self, owner: np.ndarray, piece: np.ndarray, mask: np.ndarray, inside: np.ndarray,
                   design: np.ndarray):
        """(outer_off, inner_off) of contraction items (owner, piece, mask; `design`: a box's item of its
        design-only constraints, whose piece only stands for the workspace): the items whose contraction on
        one side another item of the same box already does, at least as tightly.
        - outer: a piece that holds a check point that is an item of its box (inside the workspace): a
          design that violates a constraint at every pose of the piece violates it at the point, where
          the constraint is pending (the point's item removes it, from a tighter enclosure) or proved
          satisfied for the whole box (no such design).
        - inner: a check point inside a piece of its box whose pending constraints include the point's:
          the piece's inner proof covers every pose of the piece, the point among them.
        Skipping either never removes or proves what the other would not; it depends on the box's items
        alone, so a resumed or parallel run skips the same."""
        n = len(owner)
        outer_off, inner_off = np.zeros(n, bool), np.zeros(n, bool)
        if not self.features.dominance:
            return outer_off, inner_off
        # what each piece of the table the items use is and holds (many items share a piece)
        pieces, inv = np.unique(piece, return_inverse=True)
        is_piece, by, held_by = self.poses.check_points(self.table.pieces(pieces))
        is_point = is_piece[inv]
        is_point[design] = -1
        first, count = np.searchsorted(by, np.arange(len(pieces))), np.bincount(by, minlength=len(pieces))
        holder, pair = ranges(first[inv], count[inv])  # (each item's pairs: `by` is sorted)
        held = held_by[pair]
        keep = ~design[holder]
        holder, held = holder[keep], held[keep]
        points = np.flatnonzero(is_point >= 0)
        if len(points) == 0 or len(holder) == 0:
            return outer_off, inner_off
        n_points = self.poses.points_lo.shape[0]
        key = owner[points] * n_points + is_point[points]
        order = np.argsort(key, kind="stable")
        key, points = key[order], points[order]
        k = owner[holder] * n_points + held
        at = np.minimum(np.searchsorted(key, k), len(key) - 1)
        found = key[at] == k
        wide, point = holder[found], points[at[found]]
        outer_off[wide[inside[point]]] = True
        covered = np.all((mask[:, point] & ~mask[:, wide]) == 0, axis=0)
        inner_off[point[covered]] = True
        self.stats.contraction_skipped += int(outer_off.sum() + inner_off.sum())
        return outer_off, inner_off

    def _violating_pieces(self, w: Work, cls: np.ndarray, witness: np.ndarray, splittable: np.ndarray) -> np.ndarray:
        """(m,) for each box a pair proves infeasible this round, the table piece of its first violating
        pair that is a witness (`witness`: violated at every point of the pair, the piece inside the
        workspace: every pose of its pose box is one; not where only the singularity test failed, J^-1
        singular somewhere in the piece); -1 for the others (in the order the triage reads the pairs). And
        (m,) that pair's index (-1 for none)."""
        violated = (cls == -1) & witness
        if not self.features.scan_on:  # (the paper's loop 2 stops at the first narrow undecided pair)
            blocking = (cls == 0) & ~splittable
            first = np.full(w.n_boxes, w.n_pairs)
            np.minimum.at(first, w.owner[blocking], np.flatnonzero(blocking))
            violated &= np.arange(w.n_pairs) < first.take(w.owner)
        out = np.full(w.n_boxes, -1, dtype=np.int64)
        pair = np.full(w.n_boxes, -1, dtype=np.int64)
        at = np.flatnonzero(violated)
        owners, first = np.unique(w.owner[at], return_index=True)
        out[owners] = w.piece[at[first]]
        pair[owners] = at[first]
        return out, pair

    def _witness_boxes(self, pieces: np.ndarray, w: Work, boxes: np.ndarray, pairs: np.ndarray) -> tuple:
        """The witnesses of infeasible boxes `boxes` of w: their violating pieces' pose boxes (n_pose, m); NaN
        for none (a design-only constraint violated: at every pose; only the singularity test failed). With
        the certified accuracy requirement, also what it proves at that pose box, (2 + n_actuators, m)
        (kernel/paving.py: NaN where the pair did not test accuracy), evaluated again on those pairs
        alone."""
        t = self.table
        p = np.maximum(pieces, 0)
        out = (np.where(pieces >= 0, t.qlo[:, p], np.nan), np.where(pieces >= 0, t.qhi[:, p], np.nan))
        if "accuracy" not in self.problem.tests or self.problem.accuracy_test != "certified":
            return out
        acc = np.full((2 + self.module.n_actuators, len(boxes)), np.nan)
        tested = np.flatnonzero(pairs >= 0)
        words = self.problem.words
        tested = tested[(w.mask[words, pairs[tested]] & np.uint64(1)) != 0]  # (bit 0: accuracy)
        if len(tested):
            acc[:, tested] = self.evaluator.accuracy_witness(w.lo, w.hi, t.qlo, t.qhi, boxes[tested],
                                                             pieces[tested])
        return out + (acc,)

    def _pose_axes(self, w: Work, monotone: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For every pair, the pose parameter its piece would be cut along, and whether it is worth
        cutting. Parameters occurring more than once in an undecided constraint come first: one that
        occurs once cannot tighten the enclosure by bisection (the natural enclosure is already the
        union over its values), it can only isolate a violation. A piece is cut while wider than
        varpi, and while coarse next to its design box (relative to their ranges, wider than
        POSE_TO_DESIGN times the box's widest side): refining further pays little, since the design
        box's own width dominates the overestimation; such pairs wait for the box to be bisected. A pose
        parameter in which every undecided constraint is monotone over the pair (`monotone` bits, from
        derivative-based forms) is not bisected at all: the extremes lie on its faces."""
        k = w.n_pairs
        if self.poses.n_params == 0 or k == 0:
            return np.zeros(k, dtype=np.int64), np.zeros(k, dtype=bool)
        t = self.table
        design = np.max((w.hi - w.lo) / self.apb_width[:, None], axis=0)
        return self.book.pose_axes(w.owner, w.piece, t.lo, t.hi, t.inside, self.poses.varpi, self.poses.range,
                                   POSE_TO_DESIGN, design, w.mask, self.prefer_bits, monotone)

    def _counterexamples(self, w: Work, candidates: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Before pose pieces of a new design box are bisected: its midpoint at the centres of up to
        COUNTEREXAMPLE_POSES of them (inside the workspace; `candidates`, sorted pair indices). A
        violation proves the box is not wholly feasible: the boxes returned are bisected now instead of
        having their pose pieces explored further."""
        sel = candidates
        first = np.searchsorted(w.owner[sel], w.owner[sel], side="left")
        sel = sel[np.arange(len(sel)) - first < COUNTEREXAMPLE_POSES]
        mid = np.ascontiguousarray((w.lo + w.hi) / 2)
        centre = self.table.centre
        cls, _ = self.evaluator.classify(mid, mid, centre, centre, len(sel), w.owner[sel], w.piece[sel],
                                         np.take(mask, sel, axis=1))
        self.stats.extra_evaluations += len(sel)
        hit = np.unique(w.owner[sel[cls == -1]])
        self.stats.counterexamples += len(hit)
        return hit

    def _bisect(self, w: Work, keep: np.ndarray) -> Work:
        """Both halves of the boxes `keep` of w, cut at the middle of the widest parameter relative to
        epsilon; each half inherits its parent's pairs (gathered once, straight from w)."""
        m = len(keep)
        self.stats.design_bisections += m
        cols = np.arange(m)
        cells, halves = {}, None
        b = self.problem.bisector
        if w.node is None:
            lo, hi, _ = b.halves(np.take(w.lo, keep, axis=1), np.take(w.hi, keep, axis=1))
        else:  # regions of cells: the cell is cut (where the cut splits the region), the region with it
            rlo, rhi = np.take(w.lo, keep, axis=1), np.take(w.hi, keep, axis=1)
            clo, chi, node = b.descend(np.take(w.clo, keep, axis=1), np.take(w.chi, keep, axis=1), w.node[keep],
                                       rlo, rhi)
            clo, chi, lo, hi, halves = b.split_region(clo, chi, rlo, rhi)
            node = np.repeat(node * np.uint64(2), 2) + np.tile(np.array([0, 1], dtype=np.uint64), m)
            cells = dict(clo=clo, chi=chi, node=node)
        if not self.features.inherit:  # as in the paper: each half starts again from the whole pose set
            return self._fresh_work(lo, hi) if halves is None else self._fresh_work(lo[:, halves], hi[:, halves])
        new_index = np.full(w.n_boxes, -1, dtype=np.int64)
        new_index[keep] = cols
        kept = w.pair_counts().take(keep)
        owner, piece, mask = self.book.inherit(w.owner, w.piece, w.mask, new_index, 2, 2 * int(kept.sum()))
        out = Work(lo, hi, np.ones(2 * m, dtype=bool), owner, piece, mask, np.repeat(kept, 2), **cells)
        return out if halves is None or halves.all() else out.boxes(np.flatnonzero(halves), self.book)

    # -- driving ------------------------------------------------------------------------------------
    def run(self, *, stop=None, on_round=None) -> bool:
        """Rounds until the work is done (True) or `stop()` says so (False)."""
        start = time.perf_counter()
        try:
            while self.stack:
                if stop is not None and stop():
                    return False
                self.step()
                if on_round is not None:
                    on_round(self)
            return True
        finally:
            self.stats.seconds += time.perf_counter() - start
