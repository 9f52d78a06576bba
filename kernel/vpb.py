"""Valid parameter boxes (section 6 of the paper): the designs that meet every requirement at once.

Three ways, one result format:
- simultaneous: every requirement checked in one run (session.solve with all of them);
- sequential: the feasible boxes of one requirement are the initial list of the next;
- intersection: each requirement solved on its own, then the pavings intersected (`intersect`).

Pavings made by ivdesign from the same allowed box and epsilon are cuts of one binary tree (the rule of
bisection.py depends on the box alone). So two boxes of two such pavings are nested or disjoint, and
each box has a heap index found by replaying the cuts; the intersection of two pavings is then exact,
in a few vectorised passes. A contracted paving's boxes are parts of cells (they record their cell's
heap index): the boxes whose cells are nested are intersected.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .arrays import ranges
from .bisection import Bisector
from .contraction import check_pose_set
from .errors import SolveError
from .paving import CLASSIFIED, Paving

CATEGORIES = CLASSIFIED + ("pending",)


def heap_index(lo: np.ndarray, hi: np.ndarray, apb_lo: np.ndarray, apb_hi: np.ndarray,
               epsilon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(heap index, depth) of each box (rows) in the bisection tree of the allowed box
    (bisection.Bisector.heap_index); SolveError for a box not in the tree."""
    try:
        return Bisector(epsilon).heap_index(np.asarray(lo).T, np.asarray(hi).T, apb_lo, apb_hi)
    except ValueError as exc:
        raise SolveError(f"{exc} (another allowed box or epsilon?)") from None


def _cells_of(lo, hi, node, apb_lo, apb_hi, epsilon):
    """(key, depth) of each box's cell: its recorded node (contracted pavings), else the box itself."""
    if node is None:
        return heap_index(lo, hi, apb_lo, apb_hi, epsilon)
    key = np.asarray(node, dtype=np.uint64)
    depth = np.zeros(len(key), dtype=np.int64)
    k = key.copy()
    while np.any(k > 1):
        more = k > 1
        depth[more] += 1
        k[more] >>= np.uint64(1)
    return key, depth


def _pairs(key, depth, other_key, other_depth, strict: bool):
    """Each box i paired with every box of `other` whose cell is an ancestor of i's cell (or the same
    cell, unless strict): (i's, other's) indices, ordered by i. A contracted paving records parts of a
    cell and of its descendants, so a box may have several such cells in the other paving."""
    mine, theirs = [], []
    order = np.lexsort((other_key, other_depth))
    od, ok = other_depth[order], other_key[order]
    for level in np.unique(od):
        a, b = np.searchsorted(od, level, "left"), np.searchsorted(od, level, "right")
        keys = ok[a:b]                      # sorted; several boxes may share a cell
        cand = np.flatnonzero(depth > level if strict else depth >= level)
        if len(cand) == 0:
            continue
        anc = key[cand] >> (depth[cand] - level).astype(np.uint64)
        lo, hi = np.searchsorted(keys, anc, "left"), np.searchsorted(keys, anc, "right")
        which, at = ranges(lo, hi - lo)
        mine.append(cand[which])
        theirs.append(order[a + at])
    if not mine:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    mine, theirs = np.concatenate(mine), np.concatenate(theirs)
    by = np.argsort(mine, kind="stable")
    return mine[by], theirs[by]


def intersect(a: dict, b: dict, apb_lo, apb_hi, epsilon, wa=None, wb=None) -> tuple[dict, tuple | None]:
    """The intersection of two pavings {category: (lo, hi[, node])} of one allowed box (categories
    feasible, neglected, infeasible, pending): their common refinement, a box feasible where it is
    feasible in both, infeasible where it is infeasible in either, pending where it is pending in either
    (and not infeasible), neglected elsewhere. Boxes of contracted pavings are parts of cells (`node`):
    boxes whose cells are nested are intersected. wa, wb: the witnesses (Paving.witness_parts: the pose
    boxes and the accuracy parts, rows) of a's and b's infeasible boxes (NaN: none), or None. Returns the paving and its infeasible boxes' witnesses
    (each from the box it comes from; None when neither paving has any)."""
    def flat(p):
        parts = [(p[c][0], p[c][1], np.full(len(p[c][0]), i), p[c][2] if len(p[c]) > 2 else None)
                 for i, c in enumerate(CATEGORIES) if c in p]
        lo = np.concatenate([x[0] for x in parts]).reshape(-1, len(apb_lo))
        hi = np.concatenate([x[1] for x in parts]).reshape(-1, len(apb_lo))
        nodes = None
        if any(x[3] is not None for x in parts):
            nodes = np.concatenate([x[3] if x[3] is not None else
                                    heap_index(x[0], x[1], apb_lo, apb_hi, epsilon)[0] for x in parts])
        return lo, hi, np.concatenate([x[2] for x in parts]).astype(np.int64), nodes

    def witnesses(w, cat):
        """Each row's witness (its pose box, and its accuracy part where recorded: rows of flat(p); NaN but
        on the infeasible rows that have one)."""
        if w is None:
            return None
        rows = np.flatnonzero(cat == CATEGORIES.index("infeasible"))
        out = tuple(np.full((len(cat), x.shape[1]), np.nan) for x in w)
        for o, x in zip(out, w):
            o[rows] = x
        return out

    apb_lo, apb_hi, epsilon = (np.asarray(x, dtype=np.float64) for x in (apb_lo, apb_hi, epsilon))
    alo, ahi, acat, anode = flat(a)
    blo, bhi, bcat, bnode = flat(b)
    awit, bwit = witnesses(wa, acat), witnesses(wb, bcat)
    ak, ad = _cells_of(alo, ahi, anode, apb_lo, apb_hi, epsilon)
    bk, bd = _cells_of(blo, bhi, bnode, apb_lo, apb_hi, epsilon)
    a1, b1 = _pairs(ak, ad, bk, bd, strict=False)   # a's boxes in (or equal to) a cell of b
    b2, a2 = _pairs(bk, bd, ak, ad, strict=True)    # b's boxes strictly inside a cell of a
    ia, ib = np.concatenate([a1, a2]), np.concatenate([b1, b2])
    lo, hi = np.maximum(alo[ia], blo[ib]), np.minimum(ahi[ia], bhi[ib])
    keep = np.all(hi > lo, axis=1)
    lo, hi, ia, ib = lo[keep], hi[keep], ia[keep], ib[keep]
    node = np.where(ad[ia] >= bd[ib], ak[ia], bk[ib])
    ca, cb = acat[ia], bcat[ib]
    F, N, I, P = (CATEGORIES.index(c) for c in ("feasible", "neglected", "infeasible", "pending"))
    both = np.where((ca == I) | (cb == I), I,
                    np.where((ca == P) | (cb == P), P, np.where((ca == F) & (cb == F), F, N)))
    contracted = anode is not None or bnode is not None
    out = {c: (lo[both == i], hi[both == i]) + ((node[both == i],) if contracted else ())
           for i, c in enumerate(CATEGORIES)}
    witness = None
    if awit is not None or bwit is not None:  # an infeasible part keeps the pose that proves its source box
        x = both == I
        from_a = ca[x] == I
        parts = max(len(awit or ()), len(bwit or ()))
        widths = [max(w[i].shape[1] for w in (awit, bwit) if w is not None and len(w) > i) for i in range(parts)]

        def part(w, i, rows):  # (rows of part i of a paving's witnesses; NaN where it has none)
            return w[i][rows] if w is not None and len(w) > i else np.full((len(rows), widths[i]), np.nan)
        witness = tuple(np.where(from_a[:, None], part(awit, i, ia[x]), part(bwit, i, ib[x])) for i in range(parts))
    total = float(np.prod(apb_hi - apb_lo))
    got = math.fsum(float(np.sum(np.prod(out[c][1] - out[c][0], axis=1))) for c in CATEGORIES)
    if not abs(got - total) <= 1e-9 * total:  # (NaN fails too)
        raise SolveError(f"the two pavings do not cover the same allowed box (volumes {got:.6g} and {total:.6g})")
    return out, witness


def paving_of(outcome) -> dict:
    """{category: (lo, hi[, node])} rows of a session's outcome, pending work included (with each box's
    cell when the solve contracted). Its infeasible boxes' witnesses: outcome.solver.paving.witness_parts()."""
    p = outcome.solver.paving
    out = {}
    for c in CLASSIFIED:
        node = p.nodes(c)
        out[c] = p.boxes(c) + ((node,) if node is not None else ())
    stack = outcome.solver.stack
    n = outcome.solver.module.n_design
    out["pending"] = (np.concatenate([w.lo.T for w in stack]) if stack else np.empty((0, n)),
                      np.concatenate([w.hi.T for w in stack]) if stack else np.empty((0, n)))
    if outcome.solver.contractor is not None:
        out["pending"] += (np.concatenate([w.node for w in stack]) if stack else np.empty(0, np.uint64),)
    return out


WAYS = ("simultaneous", "sequential", "intersection")


def solve_valid(module, options, way: str = "simultaneous", *, progress=None):
    """The valid parameter boxes of the requirements in options.require, by one of the three WAYS.
    Returns a session Outcome whose meta records the way and, for the two multi-run ways, each run."""
    from . import requirements as rq
    from .session import account, solve

    if way not in WAYS:
        raise SolveError(f"--vpb: {way!r} (choose from {', '.join(WAYS)})")
    if way == "simultaneous":
        outcome = solve(module, options, progress=progress)
        outcome.meta["vpb"] = way
        return outcome
    if options.resume is not None or options.refine is not None:
        raise SolveError(f"--vpb {way} runs one solve per requirement: --resume and --refine work with the "
                         "simultaneous way only")
    reqs = rq.parse(options.require, module.meta, options.poses)
    check_pose_set(options.features.contract, options.poses, module.n_pose)  # (before the first run, not after)
    start_time = time.perf_counter()
    runs, outcomes = [], []
    start, carried = None, {}
    for r in reqs:
        opts = dataclasses.replace(options, require=r.name, poses="points" if r.poses == "points" else options.poses,
                                   checkpoint=None, start=start, carried=carried,
                                   varpi=options.varpi if r.poses != "points" else None)
        o = solve(module, opts, progress=progress)
        outcomes.append(o)
        runs.append({"requirement": r.label, "poses": opts.poses, "seconds": o.seconds,
                     "boxes_tested": o.meta["stats"]["boxes_tested"], "volumes": o.meta["volumes"],
                     "counts": o.meta["counts"], "reason": o.reason,
                     "contract_auto": o.meta.get("contract_auto")})
        if way == "sequential":
            start = o.solver.paving.boxes("feasible")
            carried = {k: v for k, v in o.solver.paving.arrays().items() if not k.startswith("feasible")}
            # (pending work of an interrupted run stays pending: it is not passed to the next run)
    last = outcomes[-1]
    solver = last.solver
    if way == "intersection":
        meta0 = last.meta
        pav, witness = paving_of(outcomes[0]), outcomes[0].solver.paving.witness_parts()
        for o in outcomes[1:]:
            pav, witness = intersect(pav, paving_of(o), meta0["apb_lo"], meta0["apb_hi"], meta0["epsilon"],
                                     witness, o.solver.paving.witness_parts())
        solver.paving = Paving(module.n_design)
        for c in CLASSIFIED:
            solver.paving.add_rows(c, *pav[c][:2], pav[c][2] if len(pav[c]) > 2 else None,
                                   witness if c == "infeasible" else None)
        pend = pav["pending"]
        solver.stack = [solver._fresh_work(np.ascontiguousarray(pend[0].T), np.ascontiguousarray(pend[1].T))] \
            if len(pend[0]) else []
    meta = dict(last.meta, vpb=way, runs=runs, requirements=[r.label for r in reqs], require=options.require)
    if any(run["contract_auto"] for run in runs):  # auto chose per run: each requirement's choice
        meta.pop("contract_auto", None)
        meta["contract_chosen"] = "per requirement: " + "; ".join(
            f"{run['requirement']} {'+'.join(run['contract_auto']['chosen'] or []) or 'none'}"
            if run["contract_auto"] and run["contract_auto"]["chosen"] is not None
            else f"{run['requirement']} every candidate (ended while learning)" for run in runs)
    if way == "sequential":  # boxes still pending in an earlier run: pending here, from scratch
        for o in outcomes[:-1]:
            for w in o.solver.stack:
                solver.stack.append(solver._fresh_work(w.lo, w.hi))
    seconds = time.perf_counter() - start_time
    meta["seconds"] = seconds
    complete = all(o.complete for o in outcomes)
    meta["complete"] = complete
    meta["reason"] = "complete" if complete else next(o.reason for o in outcomes if not o.complete)
    meta["stats"] = {k: sum(o.meta["stats"][k] for o in outcomes) for k in last.meta["stats"]}
    account(solver, last.start_volume, meta)
    return type(last)(solver, complete, meta["reason"], last.start_volume, seconds, meta)
