"""Contraction of the design boxes the evaluator leaves undecided (templates/runtime/contract.c).

A design box R that must be bisected is first narrowed with its pending pairs (pose piece, constraints
still undecided), in the compiled module:
- outer: R is narrowed, pair after pair, to the designs that may satisfy the pair's constraints at some
  pose of its piece; what a pair removes violates a constraint at every pose of its piece, and the piece
  lies inside the workspace: those designs are infeasible, the piece is their witness (kept in the
  results). With `witness`, each piece's centre (a pose of its own) is tried as well: one pose where
  every design of a part violates proves that part infeasible, and a point contracts much better than a
  box;
- inner: over the outer box O, the hull H of the designs that may violate a pair's constraint (or leave
  its domain) at some pose of its piece; the designs of O outside H satisfy every pending pair at every
  pose: they are feasible (the pairs already proved satisfied hold on all of R).
With `gradient` (a module built with a derivative form, `--form NAME+centered|best`), both are also
done with each pair's mean-value enclosure g(m, Q) + sum_v D_v (p_v - m_v) (m the box's centre, D the
interval gradient over the pair), which HC4 lacks where a parameter occurs several times.
So R is R \\ O (infeasible) + O \\ H (feasible) + H (still unknown). The two differences are written as
disjoint boxes (at most two a parameter); H is what is bisected (or neglected once narrow).
Boxes are then no longer cells of the bisection tree: the solver keeps each box's cell as well (its
node in the tree, see bisection.py), which is where its pieces are recorded.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SolveError

CONTRACTORS = ("outer", "inner", "witness", "gradient")
PASSES = 4          # forward-backward rounds per pair at most,
ENOUGH = 0.1        # while a round narrows a side of the box by more than this share of its width


def parse(spec: str | None) -> tuple[str, ...]:
    """--contract: 'none' or contractors joined by '+' (in CONTRACTORS order)."""
    if spec is None or spec == "none":
        return ()
    names = spec.split("+")
    bad = [n for n in names if n not in CONTRACTORS]
    if bad or not names:
        raise SolveError(f"--contract: {spec!r} (give none, or some of {', '.join(CONTRACTORS)} joined by '+')")
    if "witness" in names and "outer" not in names:
        raise SolveError("--contract: witness poses are used by the outer contractor: add outer")
    if "gradient" in names and not ({"outer", "inner"} & set(names)):
        raise SolveError("--contract: the gradient step narrows what outer and inner contract: add one of them")
    return tuple(n for n in CONTRACTORS if n in names)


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
    def __init__(self, module, names: tuple[str, ...], words: int):
        self.module = module
        self.names = names
        self.words = words  # the constraints' mask words (a built-in test's word is not on the tape)
        try:
            module.lib.ivd_contract_tape
        except AttributeError:
            raise SolveError("this compiled module has no contraction tape (made by an older ivdesign): "
                             "run ivdesign gen --regenerate") from None
        if "gradient" in names and not module.has_gradient:
            raise SolveError("--contract ...+gradient needs the derivative programs of a derivative form: solve "
                             "with --form NAME+centered (or +best, or +monotone), e.g. --form natural+centered")

    def contract(self, lo, hi, owner, qlo, qhi, mask, inside, tests) -> Contracted:
        """Boxes lo, hi (n_design, m); their pending items, sorted by box: owner (n,), pose boxes qlo, qhi
        (n_pose, n), constraint masks (words, n), inside (n,) (the piece lies inside the workspace),
        tests (n,) (an undecided built-in test: no inner proof for the box)."""
        if len(owner) == 0:  # nothing to contract with: nothing proved
            nd, nq = lo.shape[0], qlo.shape[0]
            none = (np.empty((nd, 0)), np.empty((nd, 0)), np.empty(0, np.int64))
            return Contracted(lo.copy(), hi.copy(), none, none + (np.empty((nq, 0)), np.empty((nq, 0))))
        outer = inside & ("outer" in self.names)
        no_inner = tests | ("inner" not in self.names)
        if "witness" in self.names:  # the centre of each piece inside the workspace, before the piece
            wide = outer & np.any(qhi > qlo, axis=0)
            w = np.flatnonzero(wide)
            centre = (qlo[:, w] + qhi[:, w]) / 2
            order = np.argsort(np.concatenate([owner, owner[w]]) * 2 +
                               np.concatenate([np.ones(len(owner), np.int64), np.zeros(len(w), np.int64)]),
                               kind="stable")
            owner = np.concatenate([owner, owner[w]])[order]
            qlo = np.concatenate([qlo, centre], axis=1)[:, order]
            qhi = np.concatenate([qhi, centre], axis=1)[:, order]
            mask = np.concatenate([mask, mask[:, w]], axis=1)[:, order]
            outer = np.concatenate([outer, np.ones(len(w), bool)])[order]
            # a centre holds no inner proof of its own (its piece does)
            no_inner = np.concatenate([no_inner, np.zeros(len(w), bool)])[order]
            skip = np.concatenate([np.zeros(len(owner) - len(w), bool), np.ones(len(w), bool)])[order]
        else:
            skip = np.zeros(len(owner), bool)
        codes = np.where(skip, 2, no_inner.astype(np.uint8)).astype(np.uint8)
        olo, ohi, ilo, ihi = self.module.contract(lo, hi, owner, qlo, qhi, mask[:self.words], outer, codes,
                                                  PASSES, ENOUGH, gradient="gradient" in self.names)
        # the outer chain: what item i removes from the box its predecessor left
        first = np.r_[True, owner[1:] != owner[:-1]]
        plo = np.where(first, lo[:, owner], np.roll(olo, 1, axis=1))
        phi = np.where(first, hi[:, owner], np.roll(ohi, 1, axis=1))
        alive = ~np.any(plo > phi, axis=0)
        changed = alive & (np.any(olo != plo, axis=0) | np.any(ohi != phi, axis=0))
        c = np.flatnonzero(changed)
        xlo, xhi, src = difference(plo[:, c], phi[:, c], olo[:, c], ohi[:, c])
        items = c[src]
        infeasible = (xlo, xhi, owner[items], qlo[:, items], qhi[:, items])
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
        return Contracted(rlo, rhi, feasible, infeasible)
