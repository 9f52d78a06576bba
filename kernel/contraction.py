"""Contraction of the design boxes the evaluator leaves undecided (templates/runtime/contract.c).

A design box R that must be bisected is first narrowed with its pending pairs (pose piece, constraints
still undecided), in the compiled module:
- outer: R is narrowed, pair after pair, to the designs that may satisfy the pair's constraints at some
  pose of its piece; what a pair removes violates a constraint at every pose of its piece, and the piece
  holds a pose of the pose set: those designs are infeasible, the piece is their witness (kept in the
  results). With `witness`, each piece's centre (a pose of its own) is tried as well: one pose where
  every design of a part violates proves that part infeasible, and a point contracts much better than a
  box (IBEX's CtcForAll samples the pose box so). With `counterexample`, the pose is searched instead:
  where the box's centre design violates most (dReal's counterexample-guided forall contractor); with
  `vertex`, each of the piece's 2^n corners (a segment piece's two ends). Each is a point of the pose
  set's own parameters (a segment's lambda), its pose enclosed by the pose set, and used only where it
  is a pose of the set (kernel/workspace.py: on a segment, or inside the workspace shape);
- inner: over the outer box O, the hull H of the designs that may violate a pair's constraint (or leave
  its domain) at some pose of its piece; the designs of O outside H satisfy every pending pair at every
  pose: they are feasible (the pairs already proved satisfied hold on all of R). With `shave`, an H
  about to be neglected (every side narrower than epsilon) is cut by the slabs of it (a quarter of its
  width at each side of each parameter) that the inner contraction over the slab proves feasible, then
  by those that one item's outer contraction proves infeasible (its piece is their witness): the 3B
  filtering of ALIAS.
With `gradient` (a module with derivative programs: `--form FORM+gradient`, built for it), both are also
done with each pair's mean-value enclosure g(m, Q) + sum_v D_v (p_v - m_v) (m the box's centre, D the
interval gradient over the pair), which HC4 lacks where a parameter occurs several times, and with
the monotonicity those gradients show: where g keeps one sign of slope in a design parameter, its root
there (found on the faces) bounds that parameter.
An item whose contraction on one side another item of its box already does is skipped on that side
(the solver's `_dominated`): a piece holding a check point that is an item leaves its outer contraction
to the point, a check point held by a piece that carries its constraints leaves its inner one to it.
So R is R \\ O (infeasible) + O \\ H (feasible) + H (still unknown). The two differences are written as
disjoint boxes (at most two a parameter); H is what is bisected (or neglected once narrow).
Boxes are then no longer cells of the bisection tree: the solver keeps each box's cell as well (its
node in the tree, see bisection.py), which is where its pieces are recorded.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SolveError
from .poses import Pieces, PoseSet

CONTRACTORS = ("outer", "inner", "witness", "counterexample", "gradient", "shave", "vertex", "auto")
WITNESS_KINDS = ("witness", "counterexample", "vertex")
# auto: the witness kinds not given are tried on the first LEARN_BOXES boxes contracted, and kept where what
# they remove pays for their items: at least KEEP_SHARE of the volume of those boxes, and KEEP_PER_ITEM of it
# for each of their items per item of the pose pieces (vertex poses are 2^n items a piece). The gradient step
# (where the module has derivative programs) is kept where it decides (removes or proves feasible) at least
# KEEP_GRADIENT of that volume beyond what the same contraction without it decides. Tuned on the
# suite of mechanisms (benchmarks/bench_suite.py): the default within 1.25x of the best fixed combination's
# neglected share on each, in at most 1.5x its time; on the wrist's box vertex (64 poses) is never kept.
LEARN_BOXES = 512
KEEP_SHARE = 0.005
KEEP_PER_ITEM = 0.001
KEEP_GRADIENT = 0.005
MAX_VERTEX_POSES = 8  # `vertex` takes the 2^n corners of each piece: pieces of up to 8 parameters
PASSES = 4          # forward-backward rounds per pair at most,
ENOUGH = 0.1        # while a round narrows a side of the box by more than this share of its width
SEARCH_ROUNDS = 3   # rounds of the counterexample search in each pose piece


def parse(spec: str | None) -> tuple[str, ...]:
    """--contract: 'none' or contractors joined by '+' (in CONTRACTORS order)."""
    if spec is None or spec == "none":
        return ()
    names = spec.split("+")
    bad = [n for n in names if n not in CONTRACTORS]
    if bad or not names:
        raise SolveError(f"--contract: {spec!r} (give none, or some of {', '.join(CONTRACTORS)} joined by '+')")
    for name in WITNESS_KINDS + ("auto",):
        if name in names and "outer" not in names:
            raise SolveError(f"--contract: {name} poses are used by the outer contractor: add outer")
    if "gradient" in names and not ({"outer", "inner"} & set(names)):
        raise SolveError("--contract: the gradient step narrows what outer and inner contract: add one of them")
    if "shave" in names and "inner" not in names:
        raise SolveError("--contract: shave proves slabs feasible by the inner contraction: add inner")
    return tuple(n for n in CONTRACTORS if n in names)


def check_pose_set(contractors: tuple[str, ...], poses: str, n_pose: int) -> None:
    """SolveError for contractors the pose set cannot have: `vertex` takes the 2^n corners of each piece
    of the pose set's own n parameters (a segment piece's two ends; the corners of a piece of the
    whole box), for up to MAX_VERTEX_POSES of them."""
    n_params = {"box": n_pose, "segments": 1}.get(poses, 0)
    if "vertex" in contractors and n_params > MAX_VERTEX_POSES:
        raise SolveError(f"--contract ...+vertex: the 2^{n_params} corners of each pose piece are too many "
                         f"(up to {MAX_VERTEX_POSES} pose parameters)")


def module_form(form: str, contractors: tuple[str, ...]) -> str:
    """The form of the module to solve with: `form`, with the derivative programs the gradient step needs
    (FORM+gradient: generated, but the evaluation is not refined by them) when it has none."""
    from generator.form_option import split_form

    if "gradient" not in contractors or split_form(form)[1]:
        return form
    return f"{form}+gradient"


def difference(alo: np.ndarray, ahi: np.ndarray, blo: np.ndarray, bhi: np.ndarray):
    """A \\ B for boxes B inside A (columns; B may be empty: lo > hi somewhere), as disjoint boxes:
    (lo, hi, source column) with at most two boxes a parameter per column."""
    nd, n = alo.shape
    empty = np.any(blo > bhi, axis=0)
    out_lo, out_hi, src = [], [], []
    whole = np.flatnonzero(empty)
    if len(whole):
        out_lo.append(alo[:, whole])
        out_hi.append(ahi[:, whole])
        src.append(whole)
    idx = np.flatnonzero(~empty)
    rlo, rhi = alo[:, idx].copy(), ahi[:, idx].copy()
    b_lo, b_hi = np.maximum(blo[:, idx], rlo), np.minimum(bhi[:, idx], rhi)
    for k in range(nd):
        low = b_lo[k] > rlo[k]
        if low.any():
            c = np.flatnonzero(low)
            lo, hi = rlo[:, c].copy(), rhi[:, c].copy()
            hi[k] = b_lo[k, c]
            out_lo.append(lo), out_hi.append(hi), src.append(idx[c])
            rlo[k, c] = b_lo[k, c]
        high = b_hi[k] < rhi[k]
        if high.any():
            c = np.flatnonzero(high)
            lo, hi = rlo[:, c].copy(), rhi[:, c].copy()
            lo[k] = b_hi[k, c]
            out_lo.append(lo), out_hi.append(hi), src.append(idx[c])
            rhi[k, c] = b_hi[k, c]
    if not src:
        return np.empty((nd, 0)), np.empty((nd, 0)), np.empty(0, np.int64)
    return np.concatenate(out_lo, axis=1), np.concatenate(out_hi, axis=1), np.concatenate(src).astype(np.int64)


@dataclass
class Contracted:
    """What contraction made of m boxes: the unknown remainders (lo > hi: none left), and the pieces
    proved feasible and infeasible (columns), the latter with their witness pose boxes."""

    lo: np.ndarray
    hi: np.ndarray
    feasible: tuple          # (lo, hi, box) of each piece
    infeasible: tuple        # (lo, hi, box, witness qlo, witness qhi)
    removed: np.ndarray      # per item kind (0 the pieces, then the witness kinds): the volume it removed
    items: np.ndarray        # and its items


class Contractor:
    def __init__(self, module, names: tuple[str, ...], words: int, epsilon: np.ndarray | None = None,
                 poses: PoseSet | None = None, members=None):
        self.module = module
        self.names = names
        # auto: the witness kinds the solver may add (kernel/solver.py Adaptive); vertex only where the
        # pose set's pieces have at most MAX_VERTEX_POSES parameters
        n_params = 0 if poses is None else {"box": poses.n_params, "segments": 1}.get(poses.kind, 0)
        self.candidates = tuple(n for n in WITNESS_KINDS if "auto" in names and n not in names and
                                (n != "vertex" or n_params <= MAX_VERTEX_POSES)) if n_params else ()
        # and the gradient step, where the module has the derivative programs (a derivative form: the
        # default on the whole workspace box)
        if "auto" in names and "gradient" not in names and {"outer", "inner"} & set(names) and module.has_gradient:
            self.candidates += ("gradient",)
        self.words = words  # the constraints' mask words (a built-in test's word is not on the tape)
        # shave: the unknown remainders about to be neglected (every side narrower than epsilon)
        self.shave_below = None if "shave" not in names or epsilon is None else np.asarray(epsilon, np.float64)
        # witness poses: points of the pieces' own parameters (poses.py), admitted by `members` (pieces,
        # within) -> workspace.Members, the rule every proof goes through (kernel/workspace.py)
        self.poses = poses
        self.members = members
        self.witness_kinds = tuple(n for n in WITNESS_KINDS if n in names)
        if (self.witness_kinds or self.candidates) and (poses is None or members is None):
            raise ValueError("witness poses need the pose set and its membership rule")
        try:
            module.lib.ivd_contract_tape
        except AttributeError:
            raise SolveError("this compiled module has no contraction tape (made by an older ivdesign): "
                             "run ivdesign gen --regenerate") from None
        if "gradient" in names and not module.has_gradient:
            raise SolveError("--contract ...+gradient needs the derivative programs of a derivative form: solve "
                             "with --form NAME+centered (or +best, or +monotone), e.g. --form natural+centered")

    def counterexamples(self, lo, hi, owner, plo, phi, ids, mask) -> np.ndarray:
        """For each item (box owner, piece of parameters plo, phi (n_params, n) of the pose set's pieces
        ids, constraint mask), a point of its piece where the box's centre design violates one of the
        item's constraints the most, as dReal's forall contractor looks for one: from the piece's centre,
        SEARCH_ROUNDS rounds of steps along each parameter of the pose set (along a segment, its lambda;
        half the piece's half-width, halved each round), kept where the worst pending g grows (double
        precision, NaN counting as a violation). Returns the points (n_params, n): the search only picks
        them; their poses are the pose set's own (PoseSet.pose_boxes), contracted with in intervals."""
        ns, n = plo.shape
        if n == 0:
            return np.empty((ns, 0))
        design = np.ascontiguousarray(((lo + hi) / 2)[:, owner].T)
        nc = self.module.n_constraints
        bits = np.arange(nc)
        pending = ((mask[bits // 64] >> (bits % 64).astype(np.uint64)[:, None]) & np.uint64(1)).astype(bool).T

        def worst(p):  # (n,) the largest pending g at the centre design (inf where one is undefined)
            g = self.module.point(design, self.poses.at(p, ids))
            return np.max(np.where(pending, np.where(np.isnan(g), np.inf, g), -np.inf), axis=1)

        best = (plo + phi) / 2
        value = worst(best)
        step = (phi - plo) / 4
        for _ in range(SEARCH_ROUNDS):
            for k in range(ns):
                for sign in (-1.0, 1.0):
                    p = best.copy()
                    p[k] = np.clip(p[k] + sign * step[k], plo[k], phi[k])
                    v = worst(p)
                    better = v > value
                    best[:, better], value[better] = p[:, better], v[better]
            step = step / 2
        return best

    def witnesses(self, lo, hi, owner, plo, phi, ids, mask, inside, kinds=None) -> tuple:
        """The witness poses of items (owner, pieces plo, phi, ids of the pose set, masks, inside: the
        piece proved inside the workspace), of the `kinds` (default: the witness kinds of --contract): its
        centre (witness), a searched point (counterexample), its 2^n_params corners (vertex; a segment
        piece's two ends), each a point of the piece's parameters mapped to its pose box by the pose set,
        and kept only where `members` proves it a pose of the pose set. Returns (item index, pose lo, pose
        hi, kind: the index in `kinds`) of the witnesses kept."""
        kinds = self.witness_kinds if kinds is None else kinds
        items, points, kind = [], [], []
        for k, name in enumerate(kinds):
            if name == "witness":
                items.append(np.arange(len(owner)))
                points.append((plo + phi) / 2)
            elif name == "counterexample":
                items.append(np.arange(len(owner)))
                points.append(self.counterexamples(lo, hi, owner, plo, phi, ids, mask))
            else:  # vertex
                ns = plo.shape[0]
                corner = (np.arange(2 ** ns)[None, :] >> np.arange(ns)[:, None]) & 1  # (ns, 2^ns)
                at = np.repeat(np.arange(len(owner)), 2 ** ns)
                items.append(at)
                points.append(np.where(np.tile(corner, len(owner)) == 1, phi[:, at], plo[:, at]))
            kind.append(np.full(len(items[-1]), k, dtype=np.int64))
        item = np.concatenate(items)
        p = np.hstack(points)
        m = self.members(Pieces(p, p, ids[item]), within=inside[item])
        keep = np.flatnonzero(m.inside)
        return item[keep], m.qlo[:, keep], m.qhi[:, keep], np.concatenate(kind)[keep]

    def contract(self, lo, hi, owner, qlo, qhi, mask, inside, tests, outer_off=None, inner_off=None,
                 design=None, params=None, kinds=None, pieces_first: bool = False,
                 gradient: bool | None = None) -> Contracted:
        """Boxes lo, hi (n_design, m); their pending items, sorted by box: owner (n,), pose boxes qlo, qhi
        (n_pose, n), constraint masks (words, n), inside (n,) (the piece lies inside the workspace),
        tests (n,) (an undecided built-in test: no inner proof for the box). outer_off, inner_off (n,):
        items whose outer (inner) contraction another item of their box does already (the solver's
        `_dominated`): skipped. design (n,): items of design-only constraints, whose pose box only stands
        for the workspace (no witness poses of their own; what they remove violates at every pose, and
        keeps a NaN witness rather than a pose box that may reach outside the workspace's shape).
        params: (plo, phi, ids), each item's piece of the pose set (for its witness poses). kinds: the
        witness kinds (default those of --contract); pieces_first: each box's witness poses after its
        pieces, so that what they remove is what the pieces did not (auto's measure). gradient: with the
        gradient step or not (default: as --contract says). Contracted.removed and .items: per kind (0: the
        pieces, then `kinds`), the volume its items removed and their number."""
        kinds = self.witness_kinds if kinds is None else tuple(kinds)
        if len(owner) == 0:  # nothing to contract with: nothing proved
            nd, nq = lo.shape[0], qlo.shape[0]
            none = (np.empty((nd, 0)), np.empty((nd, 0)), np.empty(0, np.int64))
            return Contracted(lo.copy(), hi.copy(), none, none + (np.empty((nq, 0)), np.empty((nq, 0))),
                              np.zeros(1 + len(kinds)), np.zeros(1 + len(kinds), np.int64))
        outer = inside & ("outer" in self.names)
        no_inner = tests | ("inner" not in self.names)
        # witness poses, each an item of its own before its piece: the poses of each wide piece that the
        # pose set admits (a piece on the workspace's border may have some); a piece that leaves its
        # outer contraction to its check points keeps them (they are other poses)
        design = np.zeros(len(owner), bool) if design is None else np.asarray(design, bool)
        skip = np.zeros(len(owner), bool) if inner_off is None else inner_off.copy()  # (no inner region)
        kind_of = np.zeros(len(owner), np.int64)  # (0: a piece; k + 1: a witness pose of kinds[k])
        w = np.empty(0, np.int64)
        if kinds:
            plo, phi, ids = params
            wide = np.flatnonzero(~design & np.any(phi > plo, axis=0))
            at, wlo, whi, wkind = self.witnesses(lo, hi, owner[wide], plo[:, wide], phi[:, wide], ids[wide],
                                                 mask[:, wide], inside[wide], kinds)
            w = wide[at]
        if outer_off is not None:
            outer = outer & ~outer_off
        if len(w):
            n0 = len(owner)
            first, then = (0, 1) if pieces_first else (1, 0)
            order = np.argsort(np.concatenate([owner, owner[w]]) * 2 +
                               np.concatenate([np.full(n0, first, np.int64), np.full(len(w), then, np.int64)]),
                               kind="stable")
            kind_of = np.concatenate([kind_of, wkind + 1])[order]
            owner = np.concatenate([owner, owner[w]])[order]
            qlo = np.concatenate([qlo, wlo], axis=1)[:, order]
            qhi = np.concatenate([qhi, whi], axis=1)[:, order]
            mask = np.concatenate([mask, mask[:, w]], axis=1)[:, order]
            outer = np.concatenate([outer, np.ones(len(w), bool)])[order]
            design = np.concatenate([design, np.zeros(len(w), bool)])[order]
            # a witness pose holds no inner proof of its own (its piece does)
            no_inner = np.concatenate([no_inner, np.zeros(len(w), bool)])[order]
            skip = np.concatenate([skip, np.ones(len(w), bool)])[order]
        codes = np.where(no_inner, 1, np.where(skip, 2, 0)).astype(np.uint8)
        shave = self.shave_below is not None
        olo, ohi, ilo, ihi, *cuts = self.module.contract(lo, hi, owner, qlo, qhi, mask[:self.words], outer, codes,
                                                         PASSES, ENOUGH,
                                                         gradient=("gradient" in self.names) if gradient is None
                                                         else gradient,
                                                         shave_below=self.shave_below, cuts=shave)
        # the outer chain: what item i removes from the box its predecessor left
        first = np.r_[True, owner[1:] != owner[:-1]]
        plo = np.where(first, lo[:, owner], np.roll(olo, 1, axis=1))
        phi = np.where(first, hi[:, owner], np.roll(ohi, 1, axis=1))
        alive = ~np.any(plo > phi, axis=0)
        changed = alive & (np.any(olo != plo, axis=0) | np.any(ohi != phi, axis=0))
        c = np.flatnonzero(changed)
        xlo, xhi, src = difference(plo[:, c], phi[:, c], olo[:, c], ohi[:, c])
        items = c[src]
        wlo, whi = (np.where(design, np.nan, x) for x in (qlo, qhi))  # (each item's witness pose box)
        infeasible = [(xlo, xhi, owner[items], wlo[:, items], whi[:, items])]
        # the last item of each box holds its outer box O
        last = np.flatnonzero(np.r_[owner[1:] != owner[:-1], True])
        Olo, Ohi = lo.copy(), hi.copy()
        Olo[:, owner[last]], Ohi[:, owner[last]] = olo[:, last], ohi[:, last]
        o_alive = ~np.any(Olo > Ohi, axis=0)
        a = np.flatnonzero(o_alive)
        flo, fhi, fsrc = difference(Olo[:, a], Ohi[:, a], ilo[:, a], ihi[:, a])
        feasible = (flo, fhi, a[fsrc])
        rlo = np.where(o_alive, ilo, np.inf)
        rhi = np.where(o_alive, ihi, -np.inf)
        if shave:  # the slabs shaved off the remainders as infeasible, in the order they were cut
            cut_item, cut_at = cuts
            for cut in range(cut_item.shape[0]):
                k, side = divmod(cut, 2)
                b = np.flatnonzero(cut_item[cut] >= 0)
                if len(b) == 0:
                    continue
                slo, shi = rlo[:, b].copy(), rhi[:, b].copy()
                (shi if side == 0 else slo)[k] = cut_at[cut, b]
                (rlo if side == 0 else rhi)[k, b] = cut_at[cut, b]
                item = cut_item[cut, b]
                infeasible.append((slo, shi, b, wlo[:, item], whi[:, item]))
        infeasible = tuple(np.concatenate(parts, axis=-1) for parts in zip(*infeasible))
        removed = np.bincount(kind_of[items], weights=np.prod(np.maximum(xhi - xlo, 0.0), axis=0),
                              minlength=1 + len(kinds))
        return Contracted(rlo, rhi, feasible, infeasible, removed, np.bincount(kind_of, minlength=1 + len(kinds)))
