"""Contraction of the design boxes the evaluator leaves undecided (templates/runtime/contract.c).

A design box R that must be bisected is first narrowed with its pending pairs (pose piece, constraints
still undecided), in the compiled module:
- outer: R is narrowed, pair after pair, to the designs that may satisfy the pair's constraints at some
  pose of its piece; what a pair removes violates a constraint at every pose of its piece, and the piece
  lies inside the workspace: those designs are infeasible, the piece is their witness (kept in the
  results). With `witness`, each piece's centre (a pose of its own) is tried as well: one pose where
  every design of a part violates proves that part infeasible, and a point contracts much better than a
  box (IBEX's CtcForAll samples the pose box so). With `counterexample`, the pose is searched instead:
  where the box's centre design violates most (dReal's counterexample-guided forall contractor); with
  `vertex` (whole workspace box only), each of its 2^n corners;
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

CONTRACTORS = ("outer", "inner", "witness", "counterexample", "gradient", "shave", "vertex")
MAX_VERTEX_POSES = 8  # `vertex` takes the 2^n corners of each piece: pose sets of up to 8 parameters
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
    for name in ("witness", "counterexample", "vertex"):
        if name in names and "outer" not in names:
            raise SolveError(f"--contract: {name} poses are used by the outer contractor: add outer")
    if "gradient" in names and not ({"outer", "inner"} & set(names)):
        raise SolveError("--contract: the gradient step narrows what outer and inner contract: add one of them")
    if "shave" in names and "inner" not in names:
        raise SolveError("--contract: shave proves slabs feasible by the inner contraction: add inner")
    return tuple(n for n in CONTRACTORS if n in names)


def check_pose_set(contractors: tuple[str, ...], poses: str, n_pose: int) -> None:
    """SolveError for contractors the pose set cannot have: `vertex` takes the corners of pose boxes,
    poses of the whole workspace box (on the check points it has none to take), not of the segments."""
    if "vertex" in contractors and (poses == "segments" or n_pose > MAX_VERTEX_POSES):
        raise SolveError("--contract ...+vertex: the corners of pose boxes are poses of the whole workspace box "
                         "(--poses box; a segment piece's box has corners off the segment), for up to "
                         f"{MAX_VERTEX_POSES} pose parameters")


def module_form(form: str, contractors: tuple[str, ...]) -> str:
    """The form of the module to solve with: `form`, with the derivative programs the gradient step needs
    (FORM+gradient: generated, but the evaluation is not refined by them) when it has none."""
    from generator.formnames import split_form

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


class Contractor:
    def __init__(self, module, names: tuple[str, ...], words: int, epsilon: np.ndarray | None = None):
        self.module = module
        self.names = names
        self.words = words  # the constraints' mask words (a built-in test's word is not on the tape)
        # shave: the unknown remainders about to be neglected (every side narrower than epsilon)
        self.shave_below = None if "shave" not in names or epsilon is None else np.asarray(epsilon, np.float64)
        try:
            module.lib.ivd_contract_tape
        except AttributeError:
            raise SolveError("this compiled module has no contraction tape (made by an older ivdesign): "
                             "run ivdesign gen --regenerate") from None
        if "gradient" in names and not module.has_gradient:
            raise SolveError("--contract ...+gradient needs the derivative programs of a derivative form: solve "
                             "with --form NAME+centered (or +best, or +monotone), e.g. --form natural+centered")

    def counterexamples(self, lo, hi, owner, qlo, qhi, mask) -> np.ndarray:
        """For each item (box owner, pose box qlo, qhi, constraint mask), a pose of its box where the box's
        centre design violates one of the item's constraints the most, as dReal's forall contractor looks
        for one: from the box's centre, SEARCH_ROUNDS rounds of steps along each pose axis (half the
        box's half-width, halved each round), kept where the worst pending g grows (double precision,
        NaN counting as a violation). Returns the poses (n_pose, n). Any pose of the box would be sound:
        the contraction with it is interval arithmetic; the search only picks a better one."""
        nq, n = qlo.shape
        if n == 0:
            return np.empty((nq, 0))
        design = np.ascontiguousarray(((lo + hi) / 2)[:, owner].T)
        nc = self.module.n_constraints
        bits = np.arange(nc)
        pending = ((mask[bits // 64] >> (bits % 64).astype(np.uint64)[:, None]) & np.uint64(1)).astype(bool).T

        def worst(q):  # (n,) the largest pending g at the centre design (inf where one is undefined)
            g = self.module.point(design, q)
            return np.max(np.where(pending, np.where(np.isnan(g), np.inf, g), -np.inf), axis=1)

        best = np.ascontiguousarray(((qlo + qhi) / 2).T)
        value = worst(best)
        step = (qhi - qlo).T / 4
        for _ in range(SEARCH_ROUNDS):
            for k in range(nq):
                for sign in (-1.0, 1.0):
                    q = best.copy()
                    q[:, k] = np.clip(q[:, k] + sign * step[:, k], qlo[k], qhi[k])
                    v = worst(q)
                    better = v > value
                    best[better], value[better] = q[better], v[better]
            step = step / 2
        return np.ascontiguousarray(best.T)

    def contract(self, lo, hi, owner, qlo, qhi, mask, inside, tests, outer_off=None, inner_off=None,
                 design=None) -> Contracted:
        """Boxes lo, hi (n_design, m); their pending items, sorted by box: owner (n,), pose boxes qlo, qhi
        (n_pose, n), constraint masks (words, n), inside (n,) (the piece lies inside the workspace),
        tests (n,) (an undecided built-in test: no inner proof for the box). outer_off, inner_off (n,):
        items whose outer (inner) contraction another item of their box does already (the solver's
        `_dominated`): skipped. design (n,): items of design-only constraints, whose pose box only stands
        for the workspace (no witness poses of their own; what they remove violates at every pose, and
        keeps a NaN witness rather than a pose box that may reach outside the workspace's shape)."""
        if len(owner) == 0:  # nothing to contract with: nothing proved
            nd, nq = lo.shape[0], qlo.shape[0]
            none = (np.empty((nd, 0)), np.empty((nd, 0)), np.empty(0, np.int64))
            return Contracted(lo.copy(), hi.copy(), none, none + (np.empty((nq, 0)), np.empty((nq, 0))))
        outer = inside & ("outer" in self.names)
        no_inner = tests | ("inner" not in self.names)
        # witness poses, each an item of its own before its piece: inside each wide piece inside the
        # workspace, its centre (witness) or a searched counterexample (counterexample); a piece that
        # leaves its outer contraction to its check points keeps them (they are other poses)
        design = np.zeros(len(owner), bool) if design is None else np.asarray(design, bool)
        wide = np.flatnonzero(outer & ~design & np.any(qhi > qlo, axis=0))
        if outer_off is not None:
            outer = outer & ~outer_off
        extra, poses = [], []
        if "witness" in self.names:
            extra.append(wide)
            poses.append((qlo[:, wide] + qhi[:, wide]) / 2)
        if "counterexample" in self.names:
            extra.append(wide)
            poses.append(self.counterexamples(lo, hi, owner[wide], qlo[:, wide], qhi[:, wide], mask[:, wide]))
        if "vertex" in self.names:  # (the corners of a piece inside the workspace box are poses of it)
            nq = qlo.shape[0]
            corner = (np.arange(2 ** nq)[None, :] >> np.arange(nq)[:, None]) & 1  # (nq, 2^nq)
            at = np.repeat(wide, 2 ** nq)
            extra.append(at)
            poses.append(np.where(np.tile(corner, len(wide)) == 1, qhi[:, at], qlo[:, at]))
        skip = np.zeros(len(owner), bool) if inner_off is None else inner_off.copy()  # (no inner region)
        if extra:
            w = np.concatenate(extra)
            centre = np.hstack(poses)
            n0 = len(owner)
            order = np.argsort(np.concatenate([owner, owner[w]]) * 2 +
                               np.concatenate([np.ones(n0, np.int64), np.zeros(len(w), np.int64)]), kind="stable")
            owner = np.concatenate([owner, owner[w]])[order]
            qlo = np.concatenate([qlo, centre], axis=1)[:, order]
            qhi = np.concatenate([qhi, centre], axis=1)[:, order]
            mask = np.concatenate([mask, mask[:, w]], axis=1)[:, order]
            outer = np.concatenate([outer, np.ones(len(w), bool)])[order]
            design = np.concatenate([design, np.zeros(len(w), bool)])[order]
            # a witness pose holds no inner proof of its own (its piece does)
            no_inner = np.concatenate([no_inner, np.zeros(len(w), bool)])[order]
            skip = np.concatenate([skip, np.ones(len(w), bool)])[order]
        codes = np.where(no_inner, 1, np.where(skip, 2, 0)).astype(np.uint8)
        shave = self.shave_below is not None
        olo, ohi, ilo, ihi, *cuts = self.module.contract(lo, hi, owner, qlo, qhi, mask[:self.words], outer, codes,
                                                         PASSES, ENOUGH, gradient="gradient" in self.names,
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
        return Contracted(rlo, rhi, feasible, infeasible)
