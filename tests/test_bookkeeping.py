"""The round's bookkeeping in C (templates/bookkeeping.c.j2) against the numpy formulation of the same
rules (what kernel/solver.py computed before it moved to C), on random blocks of pairs: every output
must be equal, element for element. The solver's paving follows from these outputs alone, so equal
outputs mean the same paving (the kernel tests check pavings themselves)."""
from __future__ import annotations

import numpy as np
import pytest

from kernel.bookkeeping import Bookkeeping


def _block(rng, m, words):
    """A random block: m boxes (some without pairs), pairs sorted by owner, a piece table."""
    counts = rng.integers(0, 6, m)
    counts[rng.random(m) < 0.2] = 0
    owner = np.repeat(np.arange(m), counts).astype(np.int64)
    k = len(owner)
    n_pieces = max(1, 2 * k)
    piece = rng.integers(0, n_pieces, k).astype(np.int64)
    inside = rng.random(n_pieces) < 0.8
    cls = rng.choice(np.array([-1, 0, 1], dtype=np.int8), k, p=[0.15, 0.6, 0.25])
    mask = rng.integers(0, 2**63, (words, k), dtype=np.uint64)
    und = mask & rng.integers(0, 2**63, (words, k), dtype=np.uint64)
    return owner, piece, inside, cls, mask, und


def _triage_numpy(owner, piece, inside_t, cls, splittable, fresh, mask, und, scan_on, infeasible, must_bisect):
    k, m = len(owner), len(fresh)
    inside = inside_t[piece]
    violated = (cls == -1) & inside
    if not scan_on:
        blocking = (cls == 0) & ~splittable
        first = np.full(m, k)
        np.minimum.at(first, owner[blocking], np.flatnonzero(blocking))
        violated &= np.arange(k) < first[owner]
    infeasible[owner[violated]] = True
    border = (cls == -1) & ~inside
    unproved = (cls == -1) & ~infeasible[owner]  # (border, or after the box's first blocking pair)
    undecided = ((cls == 0) | unproved) & ~infeasible[owner]
    new_mask = np.where((border | unproved)[None, :], mask, und)
    must_bisect[owner[undecided & ~splittable]] = True
    to_split = undecided & splittable & ~must_bisect[owner]
    action = np.where(to_split, np.where(inside & fresh[owner], 3, 2), np.where(undecided, 1, 0)).astype(np.int8)
    return new_mask, action


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("scan_on", [True, False])
def test_triage_and_regroup_equal_the_numpy_rules(wrist, seed, scan_on):
    rng = np.random.default_rng(seed)
    words = 1 + seed % 2
    m = int(rng.integers(1, 60))
    owner, piece, inside, cls, mask, und = _block(rng, m, words)
    k = len(owner)
    splittable = rng.random(k) < 0.5
    fresh = rng.random(m) < 0.5
    inf0, mb0 = rng.random(m) < 0.1, rng.random(m) < 0.1
    book = Bookkeeping(wrist)

    inf_c, mb_c = inf0.copy(), mb0.copy()
    new_mask, action, (n_kept, n_cut, n_cand) = book.triage(owner, piece, inside, cls, splittable, fresh, mask,
                                                            und, scan_on, inf_c, mb_c)
    inf_n, mb_n = inf0.copy(), mb0.copy()
    ref_mask, ref_action = _triage_numpy(owner, piece, inside, cls, splittable, fresh, mask, und, scan_on,
                                         inf_n, mb_n)
    assert np.array_equal(inf_c, inf_n) and np.array_equal(mb_c, mb_n)
    assert np.array_equal(action, ref_action)
    assert np.array_equal(new_mask, ref_mask)
    assert (n_kept, n_cut, n_cand) == (int((action == 1).sum()), int((action >= 2).sum()), int((action == 3).sum()))

    # regroup: kept pairs, then both halves of each cut pair (some halves dropped, as outside the workspace)
    split_idx = np.flatnonzero(action >= 2)
    half_kept = rng.random(2 * len(split_idx)) < 0.8
    half_piece = 1000 + np.arange(int(half_kept.sum()), dtype=np.int64)
    o, p, mk, count = book.regroup(owner, piece, new_mask, action, m, n_kept, n_cut, half_kept, half_piece)
    keep_idx = np.flatnonzero(action == 1)
    kept = np.flatnonzero(half_kept)
    ref_o = np.concatenate([owner[keep_idx], np.tile(owner[split_idx], 2)[kept]])
    ref_p = np.concatenate([piece[keep_idx], half_piece])
    ref_mk = np.concatenate([new_mask[:, keep_idx], np.tile(new_mask[:, split_idx], 2)[:, kept]], axis=1)
    order = np.argsort(ref_o, kind="stable")
    assert np.array_equal(o, ref_o[order]) and np.array_equal(p, ref_p[order])
    assert np.array_equal(mk, ref_mk[:, order])
    assert np.array_equal(count, np.bincount(ref_o, minlength=m))


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("copies", [1, 2])
def test_inherit_gives_each_kept_box_its_pairs(wrist, seed, copies):
    rng = np.random.default_rng(100 + seed)
    m = int(rng.integers(1, 50))
    owner, piece, _, _, mask, _ = _block(rng, m, 2)
    keep = np.flatnonzero(rng.random(m) < 0.5)
    new_index = np.full(m, -1, dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    counts = np.bincount(owner, minlength=m)[keep]
    o, p, mk = Bookkeeping(wrist).inherit(owner, piece, mask, new_index, copies, copies * int(counts.sum()))
    ref_o, ref_sel = [], []
    for c, box in enumerate(keep):
        pairs = np.flatnonzero(owner == box)
        for r in range(copies):
            ref_o += [copies * c + r] * len(pairs)
            ref_sel += list(pairs)
    ref_sel = np.array(ref_sel, dtype=np.int64)
    assert np.array_equal(o, np.array(ref_o, dtype=np.int64))
    assert np.array_equal(p, piece[ref_sel]) and np.array_equal(mk, mask[:, ref_sel])


def _pose_axes_numpy(owner, piece, tlo, thi, inside, varpi, range_, factor, design, mask, prefer, monotone):
    lo, hi = tlo[:, piece], thi[:, piece]
    ns, k = lo.shape
    ratio = (hi - lo) / varpi[:, None]
    # an axis is a candidate while its piece is wider than varpi and coarse next to the design box
    allowed = (hi - lo) / range_[:, None] > factor * design[owner][None, :]
    if monotone is not None:
        bits = (monotone[None, :] >> np.arange(ns, dtype=np.uint64)[:, None]) & np.uint64(1)
        allowed &= (bits == 0) | ~inside[piece][None, :]
    score = np.where((ratio > 1) & allowed, ratio, -np.inf)
    if prefer is not None:
        pref = np.zeros((ns, k), dtype=bool)
        for q in range(ns):
            pref[q] = ((mask[:prefer.shape[1]] & prefer[q][:, None]) != 0).any(axis=0)
        score = score + np.where(pref & (ratio > 1), 1e300, 0.0)
    axis = np.argmax(score, axis=0)
    width = hi[axis, np.arange(k)] - lo[axis, np.arange(k)]
    return axis, (width > varpi[axis]) & allowed[axis, np.arange(k)]


@pytest.mark.parametrize("seed", range(8))
def test_pose_axes_equal_the_numpy_rule(wrist, seed):
    rng = np.random.default_rng(200 + seed)
    m = int(rng.integers(1, 40))
    owner, piece, inside, _, mask, _ = _block(rng, m, 1)
    ns = [1, 3, 6, 6][seed % 4]
    n_pieces = len(inside)
    stride = n_pieces + 7  # the table's capacity exceeds its size
    tlo = rng.random((ns, stride))
    thi = tlo + rng.random((ns, stride)) * rng.choice([0.01, 1.0], (ns, stride))
    thi[:, ::5] = tlo[:, ::5]  # degenerate pieces (check points)
    varpi = rng.random(ns) * 0.1 + 0.01
    range_ = rng.random(ns) + 0.5
    design = rng.random(m) * 0.2
    prefer = rng.integers(0, 2**63, (ns, 1), dtype=np.uint64) if seed % 2 else None
    prefer = None if prefer is None else prefer & rng.integers(0, 2**63, (ns, 1), dtype=np.uint64)
    monotone = rng.integers(0, 2**ns, len(owner), dtype=np.uint64) if seed % 3 else None
    axis, worth = Bookkeeping(wrist).pose_axes(owner, piece, tlo, thi, inside, varpi, range_, 1.0, design, mask,
                                               prefer, monotone)
    ref_axis, ref_worth = _pose_axes_numpy(owner, piece, tlo, thi, inside, varpi, range_, 1.0, design, mask,
                                           prefer, monotone)
    assert np.array_equal(axis, ref_axis)
    assert np.array_equal(worth, ref_worth)


def test_a_pose_axis_too_fine_for_its_design_box_gives_way_to_a_coarse_one(wrist):
    """A pair's preferred pose parameter (one occurring several times in its undecided constraints) whose
    piece is already finer than the design box is not cut; another parameter still coarse is, rather than
    none (which left the pair to bisecting the design box, and made a smaller varpi decide less)."""
    tlo, thi = np.zeros((2, 1)), np.array([[0.02], [0.5]])  # parameter 0 fine, parameter 1 coarse
    prefer = np.array([[1], [0]], dtype=np.uint64)           # parameter 0 preferred for constraint 0
    axis, worth = Bookkeeping(wrist).pose_axes(np.zeros(1, np.int64), np.zeros(1, np.int64), tlo, thi,
                                               np.ones(1, bool), np.full(2, 0.01), np.ones(2), 1.0,
                                               np.array([0.1]), np.ones((1, 1), np.uint64), prefer, None)
    assert axis[0] == 1 and worth[0]
