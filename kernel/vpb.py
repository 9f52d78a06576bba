"""Valid parameter boxes (section 6 of the paper): the designs that meet every requirement at once.

Three ways, one result format:
- simultaneous: every requirement checked in one run (session.solve with all of them);
- sequential: the feasible boxes of one requirement are the initial list of the next;
- intersection: each requirement solved on its own, then the pavings intersected (`intersect`).

Pavings made by ivdesign from the same allowed box and epsilon are cuts of one binary tree (the rule of
bisection.py depends on the box alone). So two boxes of two such pavings are nested or disjoint, and
each box has a heap index found by replaying the cuts; the intersection of two pavings is then exact,
in a few vectorised passes.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .bisection import Bisector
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


def _ancestor_in(key, depth, other_key, other_depth):
    """For each box (key, depth): the index into `other` of its ancestor-or-self there, or -1."""
    found = np.full(len(key), -1, dtype=np.int64)
    order = np.lexsort((other_key, other_depth))
    ok, od = other_key[order], other_depth[order]
    for level in np.unique(od):
        a, b = np.searchsorted(od, level, "left"), np.searchsorted(od, level, "right")
        keys = ok[a:b]
        cand = np.flatnonzero((depth >= level) & (found < 0))
        if len(cand) == 0:
            continue
        anc = key[cand] >> (depth[cand] - level).astype(np.uint64)
        pos = np.searchsorted(keys, anc)
        hit = (pos < len(keys)) & (keys[np.minimum(pos, len(keys) - 1)] == anc)
        found[cand[hit]] = order[a + pos[hit]]
    return found


def intersect(a: dict, b: dict, apb_lo, apb_hi, epsilon) -> dict:
    """The intersection of two pavings {category: (lo, hi)} of one allowed box (categories feasible,
    neglected, infeasible, pending): their common refinement, a box feasible where it is feasible in
    both, infeasible where it is infeasible in either, pending where it is pending in either (and not
    infeasible), neglected elsewhere."""
    def flat(p):
        parts = [(p[c][0], p[c][1], np.full(len(p[c][0]), i)) for i, c in enumerate(CATEGORIES) if c in p]
        lo = np.concatenate([x[0] for x in parts]).reshape(-1, len(apb_lo))
        hi = np.concatenate([x[1] for x in parts]).reshape(-1, len(apb_lo))
        return lo, hi, np.concatenate([x[2] for x in parts]).astype(np.int64)

    alo, ahi, acat = flat(a)
    blo, bhi, bcat = flat(b)
    apb_lo, apb_hi, epsilon = (np.asarray(x, dtype=np.float64) for x in (apb_lo, apb_hi, epsilon))
    ak, ad = heap_index(alo, ahi, apb_lo, apb_hi, epsilon)
    bk, bd = heap_index(blo, bhi, apb_lo, apb_hi, epsilon)
    in_b = _ancestor_in(ak, ad, bk, bd)      # a box of a inside (or equal to) a box of b
    in_a = _ancestor_in(bk, bd, ak, ad)      # a box of b inside a box of a
    strict = (in_a >= 0) & (ad[np.maximum(in_a, 0)] < bd)
    lo = np.concatenate([alo[in_b >= 0], blo[strict]])
    hi = np.concatenate([ahi[in_b >= 0], bhi[strict]])
    ca = np.concatenate([acat[in_b >= 0], acat[in_a[strict]]])
    cb = np.concatenate([bcat[in_b[in_b >= 0]], bcat[strict]])
    F, N, I, P = (CATEGORIES.index(c) for c in ("feasible", "neglected", "infeasible", "pending"))
    both = np.where((ca == I) | (cb == I), I,
                    np.where((ca == P) | (cb == P), P, np.where((ca == F) & (cb == F), F, N)))
    out = {c: (lo[both == i], hi[both == i]) for i, c in enumerate(CATEGORIES)}
    total = float(np.prod(apb_hi - apb_lo))
    got = math.fsum(float(np.sum(np.prod(h - l, axis=1))) for l, h in out.values())
    if abs(got - total) > 1e-9 * total:
        raise SolveError(f"the two pavings do not cover the same allowed box (volumes {got:.6g} and {total:.6g})")
    return out


def paving_of(outcome) -> dict:
    """{category: (lo, hi)} rows of a session's outcome, pending work included."""
    p = outcome.solver.paving
    out = {c: p.boxes(c) for c in CLASSIFIED}
    pend = [(w.lo.T, w.hi.T) for w in outcome.solver.stack]
    n = outcome.solver.module.n_design
    out["pending"] = (np.concatenate([x[0] for x in pend]) if pend else np.empty((0, n)),
                      np.concatenate([x[1] for x in pend]) if pend else np.empty((0, n)))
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
    if way == "intersection" and options.features.contract:
        raise SolveError("--vpb intersection intersects pavings cell by cell, and contracted boxes are parts of "
                         "cells: use --contract none with it, or --vpb sequential or simultaneous")
    reqs = rq.parse(options.require, module.meta, options.poses)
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
                     "counts": o.meta["counts"], "reason": o.reason})
        if way == "sequential":
            pav = paving_of(o)
            start = pav["feasible"]
            carried = {c: pav[c] for c in ("neglected", "infeasible")}
            # (pending work of an interrupted run stays pending: it is not passed to the next run)
    last = outcomes[-1]
    solver = last.solver
    if way == "intersection":
        meta0 = last.meta
        pav = paving_of(outcomes[0])
        for o in outcomes[1:]:
            pav = intersect(pav, paving_of(o), meta0["apb_lo"], meta0["apb_hi"], meta0["epsilon"])
        solver.paving = Paving(module.n_design)
        for c in CLASSIFIED:
            solver.paving.add_rows(c, *pav[c])
        pend = pav["pending"]
        solver.stack = [solver._fresh_work(np.ascontiguousarray(pend[0].T), np.ascontiguousarray(pend[1].T))] \
            if len(pend[0]) else []
    meta = dict(last.meta, vpb=way, runs=runs, requirements=[r.label for r in reqs], require=options.require)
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
