/* bookkeeping.c: the solver's passes over (design box, pose piece) pairs between two evaluations. Plain C,
 * the same in every module (compiled once per toolchain with the interval flags, linked into every module).
 */
#include <math.h>

#include "ivd_api.h"

/* ---------------------------------------------------------------------------------------------------
 * The solver's bookkeeping between two evaluations (the same in every module: nothing here depends on
 * the architecture). kernel/solver.py calls these on a block of k (design box, pose piece) pairs sorted
 * by owner (the index of the pair's design box in the block, 0..m-1); each is one pass, or a few, over
 * the pairs, where numpy needed one pass per operation. The rules themselves are documented in
 * kernel/solver.py; these functions only carry them out. No floating-point rounding is involved except in
 * ivd_pose_worth_cutting, which computes exactly what numpy computes (one subtraction, one division,
 * one product, in round-to-nearest: the evaluations leave the rounding mode as they found it).
 *
 * Masks are NW2 rows of k words (NW2 = the module's NW, plus one word for the built-in tests when they
 * are in play: the caller says how many). Boolean arrays are numpy's: one byte, 0 or 1.
 * ------------------------------------------------------------------------------------------------- */

/* Per pair: the pose parameter its piece would be cut along (axis) and whether the piece is worth
 * cutting (worth). Piece table: NS rows of `stride` entries (tlo, thi). For parameter q of pair j:
 *   ratio = width / varpi[q]; score = ratio if ratio > 1 else -inf; -inf where not allowed (allowed:
 *   coarse next to the design box, width / range[q] > factor * design_rel[owner], and no monotone bit
 *   q or the piece on the workspace border; monotone NULL: no bits); plus 1e300 where preferred (ratio
 *   > 1 and an undecided constraint of the pair, bit of mask, is one of prefer[q * words ..] (its
 *   parameter q occurs more than once); no preference when prefer is NULL).
 *   axis = the first maximum of score; worth = width > varpi[axis] and allowed. (A preferred parameter
 *   already fine next to the design box gives way to one still coarse: when it did not, the pair was
 *   left to the design box's bisection, and a smaller varpi decided less.)
 * The arithmetic is numpy's (one subtraction, one division, one product or sum, round-to-nearest). */
IVD_EXPORT void ivd_pose_axes(size_t k, size_t ns, size_t stride, size_t words, const int64_t *owner,
                   const int64_t *piece, const double *tlo, const double *thi, const uint8_t *inside,
                   const double *varpi, const double *range, double factor, const double *design_rel,
                   const uint64_t *mask, const uint64_t *prefer, const uint64_t *monotone,
                   int64_t *axis, uint8_t *worth)
{
    for (size_t j = 0; j < k; j++) {
        const size_t p = (size_t)piece[j];
        size_t best = 0;
        double top = -INFINITY;
        for (size_t q = 0; q < ns; q++) {
            const double width = thi[q * stride + p] - tlo[q * stride + p], ratio = width / varpi[q];
            const int allowed = (!monotone || !((monotone[j] >> q) & 1u) || !inside[p])
                                && width / range[q] > factor * design_rel[owner[j]];
            double score = ratio > 1 && allowed ? ratio : -INFINITY;
            if (prefer && ratio > 1) {
                int preferred = 0;
                for (size_t w = 0; w < words; w++) preferred |= (mask[w * k + j] & prefer[q * words + w]) != 0;
                if (preferred) score = score + 1e300;
            }
            if (score > top) { top = score; best = q; }
        }
        const double width = thi[best * stride + p] - tlo[best * stride + p];
        const int allowed = !monotone || !((monotone[j] >> best) & 1u) || !inside[p];
        axis[j] = (int64_t)best;
        worth[j] = (uint8_t)((width > varpi[best]) & allowed & (width / range[best] > factor * design_rel[owner[j]]));
    }
}

/* After an evaluation: the fate of every pair and what it says of its design box.
 *   infeasible[o] (in/out)   set when a pair of box o is violated on a piece inside the workspace (with
 *                            scan_on = 0 only before the box's first undecided pair that cannot be cut)
 *   must_bisect[o] (in/out)  set when an undecided pair of box o cannot be cut in pose
 *   new_mask                 the constraints still undecided on the pair (all of its mask when it was
 *                            violated without making its box infeasible: on a piece on the workspace
 *                            border, or after the box's first blocking pair with scan_on = 0)
 *   action[j]                0 dropped (proved, or its box is infeasible), 1 kept as it is, 2 its piece is
 *                            cut, 3 cut, and a candidate for the counterexample test (inside the
 *                            workspace, box fresh)
 * counts (3): pairs kept, pairs cut, candidates. */
IVD_EXPORT void ivd_triage(size_t k, size_t words, const int64_t *owner, const int64_t *piece, const uint8_t *inside,
                const int8_t *cls, const uint8_t *splittable, const uint8_t *fresh, const uint64_t *mask,
                const uint64_t *und, int scan_on, uint8_t *infeasible, uint8_t *must_bisect,
                uint64_t *new_mask, int8_t *action, int64_t *counts)
{
    int64_t kept = 0, cut = 0, candidates = 0;
    size_t a = 0;
    while (a < k) {  /* one design box at a time: pairs a..b-1 */
        const int64_t o = owner[a];
        size_t b = a;
        int blocked = 0;
        while (b < k && owner[b] == o) {
            if (cls[b] == -1 && inside[piece[b]] && !blocked) infeasible[o] = 1;
            if (!scan_on && cls[b] == 0 && !splittable[b]) blocked = 1;
            b++;
        }
        for (size_t j = a; j < b; j++) {
            const int border = cls[j] == -1 && !inside[piece[j]];
            /* violated, yet the box is not infeasible: on the workspace border, or (scan_on = 0) after
             * the box's first pair that blocks it; that proves nothing, and the pair stays with all of
             * its constraints */
            const int unproved = cls[j] == -1 && !infeasible[o];
            const int undecided = (cls[j] == 0 || unproved) && !infeasible[o];
            for (size_t w = 0; w < words; w++)
                new_mask[w * k + j] = border || unproved ? mask[w * k + j] : und[w * k + j];
            action[j] = (int8_t)undecided;
            if (undecided && !splittable[j]) must_bisect[o] = 1;
        }
        for (size_t j = a; j < b; j++) {
            if (action[j] && splittable[j] && !must_bisect[o])
                action[j] = (int8_t)(inside[piece[j]] && fresh[o] ? 3 : 2);
            kept += action[j] == 1;
            cut += action[j] >= 2;
            candidates += action[j] == 3;
        }
        a = b;
    }
    counts[0] = kept;
    counts[1] = cut;
    counts[2] = candidates;
}

/* The next pairs of the block, in owner order: per box, its kept pairs, then the lower halves of its cut
 * pieces, then the upper halves (the order a stable sort by owner gives the kept pairs followed by all
 * lower and all upper halves). The cut pairs' halves are numbered 0..2c-1 in the order of the cut pairs
 * (lower ones first); half h survives when half_kept[h], and the survivors have the table indices
 * half_piece[0..] in that order. count[o] (m, zeroed here) receives each box's number of pairs.
 * Returns the number of pairs written. */
IVD_EXPORT size_t ivd_regroup(size_t k, size_t words, size_t m, const int64_t *owner, const int64_t *piece,
                   const uint64_t *new_mask, const int8_t *action, size_t cut, const uint8_t *half_kept,
                   const int64_t *half_piece, size_t total, int64_t *out_owner, int64_t *out_piece,
                   uint64_t *out_mask, int64_t *count)
{
    size_t at = 0, c = 0;           /* c: index of the next cut pair */
    size_t next_lower = 0;          /* the next surviving lower half's place in half_piece */
    size_t next_upper = 0;          /* the upper halves' survivors follow all the lower ones' */
    for (size_t h = 0; h < cut; h++) next_upper += half_kept[h];
    for (size_t o = 0; o < m; o++) count[o] = 0;
    size_t a = 0;
    while (a < k) {
        const int64_t o = owner[a];
        size_t b = a;
        while (b < k && owner[b] == o) b++;
        const size_t c0 = c, lower0 = next_lower, upper0 = next_upper, first = at;
        for (size_t j = a; j < b; j++)
            if (action[j] == 1) {
                out_owner[at] = o;
                out_piece[at] = piece[j];
                for (size_t w = 0; w < words; w++) out_mask[w * total + at] = new_mask[w * k + j];
                at++;
            }
        for (int side = 0; side < 2; side++) {
            size_t h = c0, s = side ? upper0 : lower0;
            for (size_t j = a; j < b; j++) {
                if (action[j] < 2) continue;
                const size_t half = side ? cut + h : h;
                if (half_kept[half]) {
                    out_owner[at] = o;
                    out_piece[at] = half_piece[s++];
                    for (size_t w = 0; w < words; w++) out_mask[w * total + at] = new_mask[w * k + j];
                    at++;
                }
                h++;
            }
            if (side) next_upper = s; else { next_lower = s; c = h; }
        }
        count[o] = (int64_t)(at - first);
        a = b;
    }
    return at;
}

/* The pairs of the boxes kept (new_index[o] >= 0, increasing with o), each box's run written `copies`
 * times, copy r owned by copies * new_index[o] + r: copies = 1 selects boxes, copies = 2 gives both halves
 * of bisected boxes their parent's pairs. Returns the number of pairs written (at most total). */
IVD_EXPORT size_t ivd_inherit(size_t k, size_t words, const int64_t *owner, const int64_t *piece, const uint64_t *mask,
                   const int64_t *new_index, int copies, size_t total, int64_t *out_owner, int64_t *out_piece,
                   uint64_t *out_mask)
{
    size_t at = 0, a = 0;
    while (a < k) {
        const int64_t o = owner[a];
        size_t b = a;
        while (b < k && owner[b] == o) b++;
        const int64_t c = new_index[o];
        if (c >= 0)
            for (int r = 0; r < copies; r++)
                for (size_t j = a; j < b && at < total; j++) {
                    out_owner[at] = copies * c + r;
                    out_piece[at] = piece[j];
                    for (size_t w = 0; w < words; w++) out_mask[w * total + at] = mask[w * k + j];
                    at++;
                }
        a = b;
    }
    return at;
}
