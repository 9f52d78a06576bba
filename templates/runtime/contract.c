/* contract.c: contraction of design boxes by forward-backward propagation (HC4Revise) on a constraint
 * tape, the same for every architecture.
 *
 * generator/program/tape.py writes the constraints' program as a tape whose operations carry their owners: the
 * constraints, and the domain guards (the argument of each square root, logarithm, division, ... that may
 * leave its domain). For one design box P and one pose box Q (a pose piece):
 *
 *  - outer: P is narrowed to (a box containing) the designs p for which some pose q of Q satisfies every
 *    constraint of the mask, g_k(p, q) <= 0 and defined. The designs removed violate a constraint at every
 *    pose of Q: they are infeasible, and Q (a pose box inside the workspace) is the witness.
 *  - inner: for each constraint k of the mask, N_k is (a box containing) the designs p for which some pose q
 *    of Q makes g_k(p, q) >= 0 or undefined: the defined part by propagation from g_k >= 0, the undefined
 *    part by one propagation per guard of k, from its argument outside the function's domain. The designs
 *    of P outside the hull of the N_k satisfy every constraint of the mask at every pose of Q.
 *  - shaving (ct_shave, ct_shave_outer): the unknown remainder of a box about to be neglected is cut by
 *    slabs of it proved feasible by the inner contraction over each slab, then by slabs that one item
 *    proves infeasible (that item's piece is their witness).
 *
 * With the module's derivative programs (a module built with a derivative form, refine.c), each item is
 * also contracted by its linear (mean-value) enclosure, which HC4 lacks where a parameter occurs several
 * times: g_k(p, q) is in L_k(p) = g_k(m, Q) + sum_v D_kv (p_v - m_v) for every q of Q, m the centre of
 * P and D_k the interval gradient over P x Q (in the design parameters). Outer: P is narrowed to where
 * L_k(p) <= 0 may hold; inner: N_k is met with where L_k(p) >= 0 may hold. Only where g_k and its
 * gradient are defined over all of P x Q.
 *
 * Propagation: a forward pass over the operations of the mask's constraints keeps every node's enclosure;
 * a backward pass over a root's operations in reverse order narrows each operation's arguments with the
 * backward operators of ivcontract.h (a shared node is narrowed by each of its users before its own
 * arguments are). Every narrowing intersects with an outward-rounded enclosure, so no point of a relation
 * is ever removed: soundness reduces to that of the forward arithmetic and of the backward operators
 * (tests/test_backward.py, tests/test_contract.py). NaN bounds mean no information: nothing is removed,
 * nothing is proved (a backward operator meeting one changes nothing, an inner region with one counts as
 * the whole box, and emptiness is only ever ivb_is_empty, false on NaN: never a comparison that a NaN
 * would pass).
 */
#include <stdlib.h>
#include <string.h>

#include "ivcontract.h"
#include "ivd_api.h"
#include "ivfixed.h"
#include "ivtape.h"

typedef ivd_ctape ct_tape;

static inline int ct_has(const uint64_t *a, const uint64_t *b, size_t words)
{
    for (size_t w = 0; w < words; w++)
        if (a[w] & b[w]) return 1;
    return 0;
}

/* A list of operations (indices into the tape, in order): those of some owners, found once. */
typedef struct {
    const int32_t *idx;
    size_t n;
} ct_list;

/* The operations of the owners `active` (words), into out (n_ops room). */
static ct_list ct_list_of(const ct_tape *t, const uint64_t *active, int32_t *out)
{
    size_t n = 0;
    for (size_t o = 0; o < t->n_ops; o++)
        if (ct_has(t->owners + o * t->words, active, t->words)) out[n++] = (int32_t)o;
    return (ct_list){ out, n };
}

/* Forward: every operation of L, from the inputs and constants in S. */
static void ct_forward(const ct_tape *t, ct_list L, iv *S, unsigned *F)
{
    for (size_t f = 0; f < t->n_flags; f++) F[f] = 0u;
    for (size_t i = 0; i < L.n; i++) tape_op(t->ops + (size_t)L.idx[i] * T_FIELDS, S, F);
}

/* Whether slot k still holds its forward value (no user narrowed it). */
static inline int ct_same(const iv *W, const iv *S, int k)
{
    return W[k].lo == S[k].lo && W[k].hi == S[k].hi;
}

/* Whether the backward operator of op may be skipped: a function defined everywhere (its backward
 * operator removes only the points whose image lies outside the result) whose result (results, for
 * sincos) still holds its forward value S, which contains the image of the arguments as they are
 * now (they only narrow): nothing would be removed. The functions with a domain (division, inverse,
 * roots, logarithms, ...) are always run: they also remove where they are undefined. (powi's power is
 * always 3 or more: generator/program/lowering.py writes x^-n as the inverse of x^n.) */
static inline int ct_unchanged(const int32_t *op, const iv *W, const iv *S)
{
    switch (op[0]) {
    case T_ADD: case T_SUB: case T_NEG: case T_MUL: case T_SQR: case T_POWI: case T_EXP: case T_SIN:
    case T_COS: case T_ATAN: case T_ABS: case T_MIN: case T_MAX:
        return ct_same(W, S, op[1]);
    case T_SINCOS:
        return ct_same(W, S, op[1]) && ct_same(W, S, op[3]);
    default:
        return 0;
    }
}

/* Backward over the operations of the owners `active`, in reverse order (the relations hold where every
 * function is defined). W holds the forward values S, each root already narrowed; 0 when the
 * relations were proved to have no solution in the box. An operation whose flag says it is undefined on
 * the whole box has no solution there. */
static int ct_backward(const ct_tape *t, ct_list L, iv *W, const iv *S, const unsigned *F)
{
    for (size_t i = L.n; i-- > 0;) {
        const int32_t *op = t->ops + (size_t)L.idx[i] * T_FIELDS;
        const int s = op[1], a = op[2], b = op[3];
        if (op[4] >= 0 && (F[op[4]] & IV_UNDEFINED)) return 0;
#ifndef CT_FULL_BACKWARD  /* (every operator run: tests/test_contract.py checks that nothing changes) */
        if (ct_unchanged(op, W, S)) continue;
#else
        (void)S;
#endif
        int ok = 1;
        switch (op[0]) {
        case T_ADD: ok = ivb_add(W[s], &W[a], &W[b]); break;
        case T_SUB: ok = ivb_sub(W[s], &W[a], &W[b]); break;
        case T_NEG: ok = ivb_neg(W[s], &W[a]); break;
        case T_MUL: ok = ivb_mul(W[s], &W[a], &W[b]); break;
        case T_DIV: ok = ivb_div(W[s], &W[a], &W[b]); break;
        case T_INV: ok = ivb_inv(W[s], &W[a]); break;
        case T_SQR: ok = ivb_sqr(W[s], &W[a]); break;
        case T_POWI: ok = ivb_powi(W[s], &W[a], b); break;
        case T_POWR: ok = ivb_powr(W[s], &W[a], W[b]); break;
        case T_SQRT: ok = ivb_sqrt(W[s], &W[a]); break;
        case T_EXP: ok = ivb_exp(W[s], &W[a]); break;
        case T_LOG: ok = ivb_log(W[s], &W[a]); break;
        case T_SIN: ok = ivb_sin(W[s], &W[a]); break;
        case T_COS: ok = ivb_cos(W[s], &W[a]); break;
        case T_SINCOS: ok = ivb_sincos(W[s], W[b], &W[a]); break;
        case T_TAN: ok = ivb_tan(W[s], &W[a]); break;
        case T_ASIN: ok = ivb_asin(W[s], &W[a]); break;
        case T_ACOS: ok = ivb_acos(W[s], &W[a]); break;
        case T_ATAN: ok = ivb_atan(W[s], &W[a]); break;
        case T_ABS: ok = ivb_abs(W[s], &W[a]); break;
        case T_MIN: ok = ivb_min(W[s], &W[a], &W[b]); break;
        case T_MAX: ok = ivb_max(W[s], &W[a], &W[b]); break;
        case T_ATAN2: ok = ivb_atan2(W[s], &W[a], &W[b]); break;
        default: break;
        }
        if (!ok) return 0;
    }
    return 1;
}

/* W := S on the slots the operations of L read or write (the other slots are not read): the inputs, the
 * constants and the operations' results (an owner's operations include every operation its results
 * are computed from, so every argument is one of those). */
static void ct_restore(const ct_tape *t, ct_list L, const iv *S, iv *W)
{
    for (size_t k = 0; k < t->n_in + t->nk; k++) W[k] = S[k];
    for (size_t i = 0; i < L.n; i++) {
        const int32_t *op = t->ops + (size_t)L.idx[i] * T_FIELDS;
        W[op[1]] = S[op[1]];
        if (op[0] == T_SINCOS) W[op[3]] = S[op[3]];
    }
}

/* The owners of mask (constraint bits) and of their guards, as owner words. */
static void ct_owners_of(const ct_tape *t, const uint64_t *mask, size_t cwords, uint64_t *active)
{
    for (size_t w = 0; w < t->words; w++) active[w] = 0;
    for (size_t j = 0; j < t->nc; j++) {
        if (!((mask[j / 64] >> (j % 64)) & 1u)) continue;
        active[j / 64] |= (uint64_t)1 << (j % 64);
        for (int32_t g = t->cguard_start[j]; g < t->cguard_start[j + 1]; g++) {
            const size_t owner = t->nc + (size_t)t->cguard_index[g];
            active[owner / 64] |= (uint64_t)1 << (owner % 64);
        }
    }
    (void)cwords;
}

/* Per owner (constraint or guard), its operations: lists into `store` (n_ops x owners room). */
static void ct_owner_lists(const ct_tape *t, int32_t *store, ct_list *lists)
{
    uint64_t one[IVD_MAX1(t->words)];
    for (size_t k = 0; k < t->nc + t->ng; k++) {
        for (size_t w = 0; w < t->words; w++) one[w] = 0;
        one[k / 64] = (uint64_t)1 << (k % 64);
        lists[k] = ct_list_of(t, one, store);
        store += lists[k].n;
    }
}

/* The largest shrinking of a side of the design box, relative to its width before (0: none). */
static double ct_shrink(const iv *before, const iv *after, size_t nd)
{
    double most = 0.0;
    for (size_t k = 0; k < nd; k++) {
        const double w = before[k].hi - before[k].lo;
        if (w > 0.0) {
            const double r = 1.0 - (after[k].hi - after[k].lo) / w;
            if (r > most) most = r;
        }
    }
    return most;
}

/* ---- the gradient step: linear enclosures from the module's derivative programs --------------------- */
typedef struct {
    const ivd_refine_spec *s;   /* NULL: no gradient step */
    iv *X, *GR, *V, *m;         /* scratch: the pair, the gradients (nc x (np + nq)), the values, P's centre */
    unsigned *GF, *VF;
    uint8_t *ok;                /* per constraint: its linear enclosure holds over P x Q */
    size_t gr_room, gf_room;    /* the intervals of GR, the flags of GF */
} cg_work;

static void cg_free(cg_work *g)
{
    free(g->X); free(g->GR); free(g->V); free(g->m); free(g->GF); free(g->VF); free(g->ok);
}

/* The interval gradients over P x Q of the constraints of mask, in g->GR and their flags in g->GF. */
static void cg_gradient(const ct_tape *t, cg_work *g, const uint64_t *mask, const iv *P, const iv *Q, size_t nd,
                        size_t nq)
{
    for (size_t j = 0; j < t->nc; j++) g->GF[j] = IV_MAYBE_UNDEFINED;
    for (size_t k = 0; k < nd; k++) g->X[k] = P[k];
    for (size_t k = 0; k < nq; k++) g->X[nd + k] = Q[k];
    g->s->gradient_design(g->X, mask, g->GR, g->GF); /* the design derivatives are all it uses */
}

/* With the gradients in g->GR (over a box containing P x Q): the values at P's centre, and which
 * constraints have a linear enclosure over P x Q. */
static void cg_value(const ct_tape *t, cg_work *g, const uint64_t *mask, const iv *P, const iv *Q, size_t nd,
                     size_t nq, const unsigned *F)
{
    for (size_t k = 0; k < nd; k++) { const double c = (P[k].lo + P[k].hi) * 0.5; g->m[k] = iv_make(c, c); }
    for (size_t j = 0; j < t->nc; j++) g->VF[j] = IV_MAYBE_UNDEFINED;
    for (size_t k = 0; k < nd; k++) g->X[k] = g->m[k];
    for (size_t k = 0; k < nq; k++) g->X[nd + k] = Q[k];
    g->s->value(g->X, mask, g->V, g->VF);
    for (size_t j = 0; j < t->nc; j++) {
        unsigned dom = g->GF[j] | g->VF[j];
        for (int32_t f = t->cflag_start[j]; f < t->cflag_start[j + 1]; f++) dom |= F[t->cflag_index[f]];
        g->ok[j] = ((mask[j / 64] >> (j % 64)) & 1u) && dom == 0u;
    }
}

/* The linear enclosures of the constraints of mask over P x Q (nd design, nq pose intervals); dom(j)
 * from the tape's forward pass over a box containing P x Q (F): a constraint whose flags are not all
 * clear, or whose gradient or centre value has a flag, gets none (ok[j] = 0). */
static void cg_eval(const ct_tape *t, cg_work *g, const uint64_t *mask, const iv *P, const iv *Q, size_t nd,
                    size_t nq, const unsigned *F)
{
    cg_gradient(t, g, mask, P, Q, nd, nq);
    cg_value(t, g, mask, P, Q, nd, nq, F);
}

/* B (nd intervals, inside the box the enclosure was made on) narrowed to where constraint j's linear
 * enclosure may meet T; 0 when it cannot anywhere in B. The sum C + y_1 + ... + y_nd (y_v = D_jv t_v,
 * t_v = p_v - m_v) is met with T, then each y_v with T - C - (the others), and t_v with its preimage. */
static int cg_narrow(const ct_tape *t, const cg_work *g, size_t j, iv *B, size_t nd, iv T)
{
    const size_t nv = (size_t)(g->s->np + g->s->nq);
    const iv *d = g->GR + j * nv;
    iv tv[IVD_MAX1(nd)], y[IVD_MAX1(nd)], pre[IVD_MAX1(nd) + 1], suf[IVD_MAX1(nd) + 1];
    (void)t;
    const iv C = g->V[j];
    if (ivb_isnan(C)) return 1;  /* no information */
    for (size_t v = 0; v < nd; v++)
        if (ivb_isnan(d[v])) return 1;
    pre[0] = iv_make(0.0, 0.0);
    for (size_t v = 0; v < nd; v++) {
        tv[v] = iv_sub(B[v], g->m[v]);
        y[v] = iv_mul(d[v], tv[v]);
        pre[v + 1] = iv_add(pre[v], y[v]);
    }
    suf[nd] = iv_make(0.0, 0.0);
    for (size_t v = nd; v-- > 0;) suf[v] = iv_add(suf[v + 1], y[v]);
    iv total = iv_add(C, pre[nd]);
    if (ivb_isnan(total)) return 1;
    if (!ivb_meet(&total, T)) return 0;
    const iv room = iv_sub(total, C);  /* what the y_v may add up to */
    for (size_t v = 0; v < nd; v++) {
        if (d[v].lo == 0.0 && d[v].hi == 0.0) continue;
        const iv z = ivb_inter(y[v], iv_sub(room, iv_add(pre[v], suf[v + 1])));
        if (ivb_is_empty(z)) return 0;
        const iv nt = ivb_divrel(z, d[v], tv[v]);
        if (ivb_isnan(nt)) continue;  /* (z NaN too): nothing known of p_v */
        if (ivb_is_empty(nt)) return 0;
        if (!ivb_meet(&B[v], iv_add(nt, g->m[v]))) return 0;
    }
    return 1;
}

/* The monotonicity step: where d g_j / d p_v keeps one sign over the pair, g_j's root in p_v bounds p_v.
 * CG_MONO_ROUNDS face evaluations per parameter and side at most (0: no monotonicity step). */
#ifndef CG_MONO_ROUNDS
#define CG_MONO_ROUNDS 4
#endif

/* An enclosure of g_j over the face of B where p_v = at, the other design parameters whose derivative
 * (g->GR, over a box containing B x Q) keeps one sign fixed at the end where g_j is least (side 0) or
 * greatest (side 1): that bound of it bounds g_j over the whole face. 0 when not defined on all of it. */
static int cg_face(const cg_work *g, size_t j, const iv *B, size_t nd, const iv *Q, size_t nq, size_t v, double at,
                   int side, iv *out)
{
    const ivd_refine_spec *s = g->s;
    const size_t nv = (size_t)(s->np + s->nq);
    const iv *d = g->GR + j * nv;
    iv X[IVD_MAX1(nv + (size_t)s->nk)], V[IVD_MAX1(s->nc > s->nk ? s->nc : s->nk)];
    unsigned VF[IVD_MAX1(s->nc > s->nk ? s->nc : s->nk)];
    uint64_t one[IVD_MAX1(s->words)];
    for (size_t w = 0; w < nd; w++) {
        X[w] = B[w];
        const int up = d[w].lo >= 0.0, down = d[w].hi <= 0.0;
        if (w == v || up == down) continue;
        const double end = (up == (side == 1)) ? B[w].hi : B[w].lo;
        X[w] = iv_make(end, end);
    }
    X[v] = iv_make(at, at);
    for (size_t k = 0; k < nq; k++) X[nd + k] = Q[k];
    for (size_t k = nv; k < nv + (size_t)s->nk; k++) X[k] = iv_make(0.0, 0.0);
    for (int w = 0; w < s->words; w++) one[w] = 0;
    one[j / 64] = (uint64_t)1 << (j % 64);
    VF[j] = IV_MAYBE_UNDEFINED;
    s->value(X, one, V, VF);
    if (VF[j] != 0u || ivb_isnan(V[j])) return 0;
    *out = V[j];
    return 1;
}

/* The least over t in [lo, hi] of max(D.lo t, D.hi t), the upper bound of D t. */
static inline double cg_least_upper(iv D, double lo, double hi)
{
    if (lo <= 0.0 && hi >= 0.0) return 0.0;
    const double t = lo > 0.0 ? lo : hi;  /* the end nearest 0: |D t| grows with |t| */
    return iv_fmax(D.lo * t, D.hi * t);
}

/* Whether the linear enclosure of h = sign g_j (at g->m, over a box containing B) shows a point of the face
 * p_v = at of B where h <= 0: there no enclosure of h over the face can have a least value > 0, and the
 * face need not be evaluated (a screen: either answer is sound). */
static int cg_face_hopeless(const cg_work *g, size_t j, const iv *B, size_t nd, size_t v, double at, int sign)
{
    const size_t nv = (size_t)(g->s->np + g->s->nq);
    const iv *d = g->GR + j * nv;
    double u = sign > 0 ? g->V[j].hi : -g->V[j].lo;
    for (size_t w = 0; w < nd; w++) {
        const iv dh = sign > 0 ? d[w] : iv_neg(d[w]);
        const double lo = (w == v ? at : B[w].lo) - g->m[w].lo, hi = (w == v ? at : B[w].hi) - g->m[w].lo;
        u += cg_least_upper(dh, lo, hi);
    }
    return u <= 0.0;
}

/* B narrowed by the monotonicity of constraint j (with a linear enclosure over a box containing B x Q):
 * sign +1, to where g_j <= 0 may hold (the outer side); sign -1, to where g_j >= 0 may (the inner side).
 * With h = sign g_j increasing in p_v (d h / d p_v in [0, c], c > 0), h is greatest on the face p_v =
 * B_v.hi; where h's least value L there is > 0, h >= L - c (B_v.hi - t) > 0 at every p_v = t above
 * B_v.hi - L / c: that part is removed (decreasing: the mirror image at B_v.lo), then the same from the new
 * face. 0 when B is left empty. H (not NULL, on the inner side): the hull of the regions found before, which
 * the region B joins: an end of B that H reaches already is not cut there (the hull would not change,
 * unless B were cut to nothing and dropped out of it: that is left to B's other ends). */
static int cg_mono(const cg_work *g, size_t j, iv *B, size_t nd, const iv *Q, size_t nq, int sign, const iv *H)
{
    const size_t nv = (size_t)(g->s->np + g->s->nq);
    const iv *d = g->GR + j * nv;
    for (size_t v = 0; v < nd; v++) {
        const iv dh = sign > 0 ? d[v] : iv_neg(d[v]);  /* d h / d p_v */
        const int up = dh.lo >= 0.0, down = dh.hi <= 0.0;
        if (up == down) continue;  /* no sign kept (or NaN), or h does not depend on p_v */
        const double c = up ? dh.hi : -dh.lo;  /* > 0 */
        if (H && (up ? H[v].hi >= B[v].hi : H[v].lo <= B[v].lo)) continue;  /* the hull reaches that end */
        for (int round = 0; round < CG_MONO_ROUNDS && B[v].hi > B[v].lo; round++) {
            const double at = up ? B[v].hi : B[v].lo;
            iv V;
            if (cg_face_hopeless(g, j, B, nd, v, at, sign)) break;
            if (!cg_face(g, j, B, nd, Q, nq, v, at, sign > 0 ? 0 : 1, &V)) break;
            const double L = sign > 0 ? V.lo : -V.hi;  /* h's least value on the face */
            if (!(L > 0.0)) break;
            const double q = -((-L) / c);  /* L / c rounded down (the rounding is upward) */
            if (!(q > 0.0)) break;
            /* at - q rounded up, or at + q rounded down: what is removed lies beyond the exact bound */
            const double r = up ? at - q : -((-at) - q);
            if (ivb_nan(r)) break;                         /* no information, not "nothing left" */
            if (up ? r < B[v].lo : r > B[v].hi) return 0;  /* all of B removed */
            if (up) B[v].hi = r; else B[v].lo = r;
        }
    }
    return 1;
}

/* Outer gradient step: P narrowed by each constraint of the item with a linear enclosure; 0 when empty. */
static int cg_outer(const ct_tape *t, const cg_work *g, iv *P, size_t nd, const iv *Q, size_t nq)
{
    for (size_t j = 0; j < t->nc; j++)
        if (g->ok[j] && (!cg_narrow(t, g, j, P, nd, iv_make(-INFINITY, 0.0)) || !cg_mono(g, j, P, nd, Q, nq, 1, NULL)))
            return 0;
    return 1;
}

/* Outer contraction of P (nd intervals, in/out) with the constraints of mask over P x Q (S: slots, W:
 * scratch). `passes` forward-backward rounds at most, while a round shrinks a side of P by more than
 * `enough` of its width. Returns 0 when P is proved to hold no solution. */
static int ct_outer(const ct_tape *t, const uint64_t *mask, ct_list L, iv *P, size_t nd, iv *S, iv *W, unsigned *F,
                    int passes, double enough)
{
    for (int pass = 0; pass < passes; pass++) {
        for (size_t k = 0; k < nd; k++) S[k] = P[k];
        ct_forward(t, L, S, F);
        ct_restore(t, L, S, W);
        for (size_t j = 0; j < t->nc; j++) {
            if (!((mask[j / 64] >> (j % 64)) & 1u)) continue;
            if (!ivb_meet(&W[t->root[j]], iv_make(-INFINITY, 0.0))) return 0;
        }
        /* (the guards' operations are among their constraints': L is the constraints' operations) */
        if (!ct_backward(t, L, W, S, F)) return 0;
        iv before[IVD_MAX1(nd)];
        for (size_t k = 0; k < nd; k++) {
            before[k] = P[k];
            if (!ivb_meet(&P[k], W[k])) return 0;
        }
        if (ct_shrink(before, P, nd) <= enough) break;
    }
    return 1;
}

/* The hull of the inner regions N_k of the constraints of mask over P x Q (see the file's comment), in
 * *H (nd intervals): H is empty (ivb_empty) when every constraint of mask holds at every point of P x Q. */
static void ct_regions(const ct_tape *t, const uint64_t *mask, const ct_list *own, const iv *P, size_t nd,
                       const iv *S, iv *W, const unsigned *F, const cg_work *g, iv *H);

static void ct_inner(const ct_tape *t, const uint64_t *mask, ct_list L, const ct_list *own, const iv *P, size_t nd,
                     iv *S, iv *W, unsigned *F, cg_work *g, iv *H)
{
    for (size_t k = 0; k < nd; k++) S[k] = P[k];
    ct_forward(t, L, S, F);
    if (g && g->s) cg_eval(t, g, mask, P, S + nd, nd, t->n_in - nd, F);
    ct_regions(t, mask, own, P, nd, S, W, F, g, H);
}

/* Whether H (nd intervals) contains P (not when a bound is NaN). */
static inline int ct_covers(const iv *H, const iv *P, size_t nd)
{
    for (size_t k = 0; k < nd; k++)
        if (!(H[k].lo <= P[k].lo && H[k].hi >= P[k].hi)) return 0;
    return 1;
}

/* Whether the function that guard g watches (the operation of the constraint's list L with the guard's flag)
 * is undefined on a closed set: log and the powers with an exponent that may be negative (at 0 and below),
 * 1 / 0, atan2 at the origin, the poles of tan; not sqrt, asin, acos and the positive powers (x < 0,
 * |x| > 1: open sets). S: the forward values (the exponent's enclosure). */
static int ct_closed_guard(const ct_tape *t, ct_list L, int32_t g, const iv *S)
{
    for (size_t i = 0; i < L.n; i++) {
        const int32_t *op = t->ops + (size_t)L.idx[i] * T_FIELDS;
        if (op[4] != t->guard_flag[g]) continue;
        switch (op[0]) {
        case T_SQRT: case T_ASIN: case T_ACOS: return 0;
        case T_POWR: return !(S[op[3]].lo > 0.0);
        default: return 1;
        }
    }
    return 1;  /* (not found: as if closed, which only widens) */
}

/* w widened by one ulp at each end, within the box p: a region where a constraint may be undefined on a
 * closed set, as the kernel needs it. The kernel records the part of the outer box outside the inner hull
 * as closed boxes (proved feasible) that share a face with the hull, and the argument of such a function
 * may reach the domain's edge exactly on that face (log(q + a) at a = -q, b / (a - q) at a = q, in exact
 * arithmetic): one ulp beyond, the face is defined. (Where the undefined set is open, or for the region
 * from g_j >= 0, whose violations g_j > 0 are an open set, the faces hold already.) */
static inline iv ct_beyond(iv w, iv p)
{
    if (ivb_isnan(w)) return w;
    return ivb_inter(iv_make(nextafter(w.lo, -INFINITY), nextafter(w.hi, INFINITY)), p);
}

/* H := the hull of H and R (nd intervals each, within the box B): a region R with a NaN bound says
 * nothing of where the constraints may fail, so H becomes B. */
static inline void ct_join(iv *H, const iv *R, const iv *B, size_t nd)
{
    for (size_t k = 0; k < nd; k++)
        if (ivb_isnan(R[k])) {
            for (size_t v = 0; v < nd; v++) H[v] = B[v];
            return;
        }
    for (size_t k = 0; k < nd; k++) H[k] = ivb_hull(H[k], R[k]);
}

/* ct_inner's hull from the forward values S and flags F over a box containing P, and the linear
 * enclosures of g (when given) over a box containing P; the regions are met with P. */
static void ct_regions(const ct_tape *t, const uint64_t *mask, const ct_list *own, const iv *P, size_t nd,
                       const iv *S, iv *W, const unsigned *F, const cg_work *g, iv *H)
{
    for (size_t k = 0; k < nd; k++) H[k] = ivb_empty();
    for (size_t j = 0; j < t->nc; j++) {
        if (!((mask[j / 64] >> (j % 64)) & 1u)) continue;
        unsigned dom = 0u;
        for (int32_t f = t->cflag_start[j]; f < t->cflag_start[j + 1]; f++) dom |= F[t->cflag_index[f]];
        if (dom & IV_UNDEFINED) { for (size_t k = 0; k < nd; k++) H[k] = P[k]; return; }
        /* the defined part: g_j >= 0 */
        ct_restore(t, own[j], S, W);
        if (ivb_meet(&W[t->root[j]], iv_make(0.0, INFINITY)) && ct_backward(t, own[j], W, S, F)) {
            iv R[IVD_MAX1(nd)];
            for (size_t k = 0; k < nd; k++) R[k] = ivb_inter(W[k], P[k]);
            if (!(g && g->s && g->ok[j] && (!cg_narrow(t, g, j, R, nd, iv_make(0.0, INFINITY)) ||
                                            !cg_mono(g, j, R, nd, S + nd, t->n_in - nd, -1, H)))) {
                /* a strict constraint fails where g_j = 0, which the face R shares with a feasible box
                 * may hold: one ulp beyond R, g_j < 0 (outside R, g_j < 0; continuity on the face) */
                if (t->strict[j])
                    for (size_t k = 0; k < nd; k++) R[k] = ct_beyond(R[k], P[k]);
                ct_join(H, R, P, nd);
            }
        }
        if (dom == 0u) {
            if (ct_covers(H, P, nd)) return;  /* the other constraints cannot narrow the hull */
            continue;
        }
        /* where it may be undefined: one guard's argument outside its function's domain */
        for (int32_t gi = t->cguard_start[j]; gi < t->cguard_start[j + 1]; gi++) {
            const int32_t g = t->cguard_index[gi];
            if (!F[t->guard_flag[g]]) continue;  /* defined on the whole box */
            const ct_list G = own[t->nc + (size_t)g];
            ct_restore(t, G, S, W);
            const iv outside = iv_make(t->guard_lo[g], t->guard_hi[g]);
            if (ivb_meet(&W[t->root[t->nc + g]], outside) && ct_backward(t, G, W, S, F)) {
                iv R[IVD_MAX1(nd)];
                const int closed = ct_closed_guard(t, own[j], g, S);
                for (size_t k = 0; k < nd; k++) R[k] = closed ? ct_beyond(W[k], P[k]) : ivb_inter(W[k], P[k]);
                ct_join(H, R, P, nd);
            }
        }
        if (ct_covers(H, P, nd)) return;  /* the other constraints cannot narrow the hull */
    }
}

/* The items of a batch (see contract_batch), and scratch for the one at hand. */
typedef struct {
    const uint64_t *mask;          /* cwords x n: each item's constraints */
    size_t n, cwords;
    const double *qlo, *qhi;       /* nq x n: each item's pose box */
    uint64_t *item_mask, *active;  /* scratch: the item's mask (cwords), its owners (tape words) */
    int32_t *item_ops;             /* the operations of the last CT_LISTS owner sets met (n_ops each), */
    uint64_t *keys;                /* those sets (tape words each), */
    size_t *lens;                  /* and their lists' lengths (SIZE_MAX: a free entry) */
} ct_items;

/* Owner sets remembered with their operations: boxes share their items' constraint sets. */
#define CT_LISTS 32

/* The operations of the owners it->active: a remembered list (entry by a hash of the set), else found
 * and remembered. Valid until the next call. */
static ct_list ct_list_cached(const ct_tape *t, const ct_items *it)
{
    uint64_t h = 0x9e3779b97f4a7c15u;
    for (size_t w = 0; w < t->words; w++) h = (h ^ it->active[w]) * 0xff51afd7ed558ccdu;
    const size_t e = (size_t)(h >> 59) % CT_LISTS;
    uint64_t *key = it->keys + e * t->words;
    int32_t *ops = it->item_ops + e * t->n_ops;
    int same = it->lens[e] != SIZE_MAX;
    for (size_t w = 0; same && w < t->words; w++) same = key[w] == it->active[w];
    if (same) return (ct_list){ ops, it->lens[e] };
    const ct_list L = ct_list_of(t, it->active, ops);
    for (size_t w = 0; w < t->words; w++) key[w] = it->active[w];
    it->lens[e] = L.n;
    return L;
}

/* Item i made current: its mask in it->item_mask, its pose box in the pose slots of S (after the nd
 * design slots); returns the operations of its owners. */
static ct_list ct_item(const ct_tape *t, const ct_items *it, size_t i, size_t nd, iv *S)
{
    for (size_t w = 0; w < it->cwords; w++) it->item_mask[w] = it->mask[w * it->n + i];
    ct_owners_of(t, it->item_mask, it->cwords, it->active);
    for (size_t k = 0; k < t->n_in - nd; k++) S[nd + k] = iv_make(it->qlo[k * it->n + i], it->qhi[k * it->n + i]);
    return ct_list_cached(t, it);
}

/* Whether every side of H (nd intervals, not empty) is narrower than below[k]. */
static int ct_narrow(const iv *H, const double *below, size_t nd)
{
    if (ivb_is_empty(H[0])) return 0;
    for (size_t k = 0; k < nd; k++)
        if (!(H[k].hi - H[k].lo < below[k])) return 0;
    return 1;
}

/* Shaving (the 3B filtering of ALIAS, on the inner side): H, the unknown remainder of a box, narrowed by
 * the slabs of it proved feasible. For each side of each parameter, the slab T of H that is SHAVE_SHARE
 * of its width there: the inner regions of the box's items a .. b - 1 over T, whose hull N leaves out of
 * T designs that satisfy every pending item at every pose (an item with no inner proof stops it); the
 * part of T beyond N on that side (all of T when N is empty) is feasible, and H is cut there. Over a
 * thin slab the forward enclosures are tighter than over H, so this proves what the inner contraction of
 * H cannot. Each item's region over the whole box, R_i (nd each, from i = a), was proved already: the
 * designs of T outside it satisfy the item, so its region over T is found over T meet R_i only (none
 * when they do not meet: most items, on a slab at one side). */
#define SHAVE_SHARE 0.25
static void ct_shave(const ct_tape *t, const ct_items *it, size_t a, size_t b, const uint8_t *no_inner,
                     const iv *regions, const ct_list *own, size_t nd, iv *S, iv *W, unsigned *F, cg_work *g,
                     iv *H)
{
    iv T[IVD_MAX1(nd)], N[IVD_MAX1(nd)], R[IVD_MAX1(nd)], U[IVD_MAX1(nd)];
    for (size_t k = 0; k < nd; k++)
        for (int side = 0; side < 2; side++) {
            const double w = H[k].hi - H[k].lo;
            if (!(w > 0.0)) continue;
            for (size_t v = 0; v < nd; v++) { T[v] = H[v]; N[v] = ivb_empty(); }
            if (side == 0) T[k].hi = H[k].lo + SHAVE_SHARE * w; else T[k].lo = H[k].hi - SHAVE_SHARE * w;
            for (size_t i = a; i < b; i++) {
                if (no_inner[i] == 2) continue;
                if (no_inner[i]) return;  /* an item without inner proofs: nothing is proved feasible */
                int meets = 1;
                for (size_t v = 0; v < nd; v++) {
                    U[v] = ivb_inter(T[v], regions[(i - a) * nd + v]);
                    meets &= !ivb_is_empty(U[v]);
                }
                if (!meets) continue;  /* the item holds on all of T */
                const ct_list L = ct_item(t, it, i, nd, S);
                ct_inner(t, it->item_mask, L, own, U, nd, S, W, F, g, R);
                ct_join(N, R, T, nd);
                if (N[k].lo <= T[k].lo && N[k].hi >= T[k].hi) break;  /* nothing of T left to prove */
            }
            if (ivb_is_empty(N[k])) {  /* all of T is feasible */
                if (side == 0) H[k].lo = T[k].hi; else H[k].hi = T[k].lo;
            } else if (side == 0) {
                if (N[k].lo > H[k].lo) H[k].lo = N[k].lo;
            } else if (N[k].hi < H[k].hi) {
                H[k].hi = N[k].hi;
            }
        }
}

/* Shaving on the outer side: H (the remainder after ct_shave) cut by slabs of it that one item proves
 * infeasible. For each side of each parameter in turn, the slab T of H that is SHAVE_SHARE of its width
 * there is contracted by each item of the box inside the workspace (outer[i]) on its own (one
 * forward-backward round, and the gradient step with the derivative programs, each item's gradients
 * taken once over H: on the wrist's check points the neglected share 10.9% -> 9.3%, where gradients
 * over each slab gave 9.2% in 1.2x the time, no gradient step 9.7%, PASSES rounds 9.2% in 1.15x); the item that
 * leaves least of T on that side is its witness, and the part of T it removes beyond what it leaves
 * (all of T when it proves T empty) is cut from H. cut_item[c], cut_at[c] (c = 2 k + side, nd x 2
 * of them) receive the item (-1: no cut) and H's new bound there; the cuts are made in the order of c, so
 * the slab cut at c is H as the cuts before c left it, between its old and new bound. */
static void ct_shave_outer(const ct_tape *t, const ct_items *it, size_t a, size_t b, const uint8_t *outer,
                           size_t nd, iv *S, iv *W, unsigned *F, int passes, double enough, cg_work *g,
                           iv *grads, unsigned *gflags, iv *H, int64_t *cut_item, double *cut_at)
{
    iv T[IVD_MAX1(nd)], C[IVD_MAX1(nd)];
    for (size_t c = 0; c < 2 * nd; c++) { cut_item[c] = -1; cut_at[c] = NAN; }
    /* the gradient step: each item's gradients over H, once (they enclose those over every slab of it);
     * K is g with item i's gradients */
    const int step = g && g->s && grads;
    cg_work K = step ? *g : (cg_work){ 0 };
    for (size_t i = a; step && i < b; i++) {
        if (!outer[i]) continue;
        ct_item(t, it, i, nd, S);
        K.GR = grads + (i - a) * g->gr_room;
        K.GF = gflags + (i - a) * g->gf_room;
        cg_gradient(t, &K, it->item_mask, H, S + nd, nd, t->n_in - nd);
    }
    for (size_t k = 0; k < nd; k++)
        for (int side = 0; side < 2; side++) {
            const double w = H[k].hi - H[k].lo;
            if (!(w > 0.0)) continue;
            for (size_t v = 0; v < nd; v++) T[v] = H[v];
            if (side == 0) T[k].hi = H[k].lo + SHAVE_SHARE * w; else T[k].lo = H[k].hi - SHAVE_SHARE * w;
            double best = side == 0 ? H[k].lo : H[k].hi;
            int64_t who = -1;
            for (size_t i = a; i < b; i++) {
                if (!outer[i]) continue;
                const ct_list L = ct_item(t, it, i, nd, S);
                for (size_t v = 0; v < nd; v++) C[v] = T[v];
                int alive = ct_outer(t, it->item_mask, L, C, nd, S, W, F, passes, enough);
                if (alive && step) {
                    K.GR = grads + (i - a) * g->gr_room;
                    K.GF = gflags + (i - a) * g->gf_room;
                    cg_value(t, &K, it->item_mask, C, S + nd, nd, t->n_in - nd, F);
                    alive = cg_outer(t, &K, C, nd, S + nd, t->n_in - nd);
                }
                const double at = side == 0 ? (alive ? C[k].lo : T[k].hi) : (alive ? C[k].hi : T[k].lo);
                if (side == 0 ? at > best : at < best) { best = at; who = (int64_t)i; }
                if (!alive) break;  /* all of the slab: no item can do more */
            }
            if (who < 0) continue;
            cut_item[2 * k + (size_t)side] = who;
            cut_at[2 * k + (size_t)side] = best;
            if (side == 0) H[k].lo = best; else H[k].hi = best;
        }
}

/* ---- the batch ------------------------------------------------------------------------------------------ */

/* A batch's inputs and outputs (see contract_batch) and its scratch. */
typedef struct {
    const ct_tape *t;
    size_t nd, nq, n, m, cwords;
    const int64_t *owner;
    const double *plo, *phi, *qlo, *qhi;
    const uint64_t *mask;
    const uint8_t *outer, *no_inner;
    int passes;
    double enough;
    const double *shave_below;
    double *olo, *ohi, *ilo, *ihi;
    int64_t *cut_item;
    double *cut_at;
    /* scratch */
    iv *S, *W;
    unsigned *F;
    int32_t *item_ops, *owner_ops;
    uint64_t *keys;
    size_t *lens;
    ct_list *own;
    size_t most;      /* the most items of a box: the room per box for what is kept per item */
    iv *regions;      /* shaving: each item's inner region (most x nd) */
    /* each item's forward values and flags from its outer contraction's last round (over a box containing
     * the box it left, so containing the final one), kept for its inner contraction (kept[i]: 1 S and F,
     * 2 the linear enclosures as well; 0 where not kept or out of room) */
    iv *kept_S;
    unsigned *kept_F;
    uint8_t *kept;
    cg_work G;        /* the gradient step, with derivative programs that match the tape */
    cg_work kept_g;   /* (GR, V, m, ok of each item) */
    iv *grads;        /* shaving's gradient step: each item's gradients (most x gr_room), */
    unsigned *gflags; /* and their flags (most x gf_room) */
} ct_batch;

/* The most items of one box among n items sorted by owner. */
static size_t ct_most_items(const int64_t *owner, size_t n)
{
    size_t most = 0;
    for (size_t i = 0, start = 0; i < n; i++) {
        if (i + 1 == n || owner[i + 1] != owner[i]) {
            if (i + 1 - start > most) most = i + 1 - start;
            start = i + 1;
        }
    }
    return most;
}

/* The scratch of a batch (b->G.s set only where the derivative programs gs match the tape: the same
 * parameters and constraints). 0 when the scratch every box needs could not be had. */
static int ct_batch_alloc(ct_batch *b, const ivd_refine_spec *gs)
{
    const ct_tape *t = b->t;
    const size_t nd = b->nd, nq = b->nq, owners = t->nc + t->ng;
    b->S = malloc(IVD_MAX1(t->n_slots) * sizeof *b->S);
    b->W = malloc(IVD_MAX1(t->n_slots) * sizeof *b->W);
    b->F = malloc(IVD_MAX1(t->n_flags) * sizeof *b->F);
    b->item_ops = malloc(CT_LISTS * IVD_MAX1(t->n_ops) * sizeof *b->item_ops);
    b->keys = malloc(CT_LISTS * IVD_MAX1(t->words) * sizeof *b->keys);
    b->lens = malloc(CT_LISTS * sizeof *b->lens);
    b->owner_ops = malloc(IVD_MAX1(t->n_ops * owners) * sizeof *b->owner_ops);
    b->own = malloc(IVD_MAX1(owners) * sizeof *b->own);
    b->most = ct_most_items(b->owner, b->n);
    const size_t most = b->most;
    b->regions = most && b->shave_below ? malloc(most * IVD_MAX1(nd) * sizeof *b->regions) : NULL;
    b->kept_S = malloc(IVD_MAX1(most) * IVD_MAX1(t->n_slots) * sizeof *b->kept_S);
    b->kept_F = malloc(IVD_MAX1(most) * IVD_MAX1(t->n_flags) * sizeof *b->kept_F);
    b->kept = calloc(IVD_MAX1(most), 1);
    const cg_work none = { NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0, 0 };
    b->G = none;
    b->kept_g = none;
    b->grads = NULL;
    b->gflags = NULL;
    cg_work *G = &b->G;
    if (gs && (size_t)gs->np == nd && (size_t)gs->nq == nq && (size_t)gs->nc == t->nc) {
        const size_t nv = (size_t)(gs->np + gs->nq + gs->nk), owners_g = IVD_MAX1(t->nc > (size_t)gs->nk ? t->nc : (size_t)gs->nk);
        G->X = malloc(IVD_MAX1(nv) * sizeof *G->X);
        G->GR = malloc(owners_g * IVD_MAX1(nv) * sizeof *G->GR);
        G->V = malloc(owners_g * sizeof *G->V);
        G->m = malloc(IVD_MAX1(nd) * sizeof *G->m);
        G->GF = malloc(owners_g * sizeof *G->GF);
        G->VF = malloc(owners_g * sizeof *G->VF);
        G->ok = malloc(IVD_MAX1(t->nc) * sizeof *G->ok);
        if (G->X && G->GR && G->V && G->m && G->GF && G->VF && G->ok) G->s = gs;  /* else: no gradient step */
        G->gr_room = owners_g * IVD_MAX1(nv);
        G->gf_room = owners_g;
        if (G->s) {  /* the linear enclosures each item's outer contraction made, kept for its inner one */
            b->kept_g.GR = malloc(most * G->gr_room * sizeof *b->kept_g.GR);
            b->kept_g.V = malloc(most * owners_g * sizeof *b->kept_g.V);
            b->kept_g.m = malloc(most * IVD_MAX1(nd) * sizeof *b->kept_g.m);
            b->kept_g.ok = malloc(most * IVD_MAX1(t->nc) * sizeof *b->kept_g.ok);
        }
        if (G->s && most && b->cut_item) {
            b->grads = malloc(most * G->gr_room * sizeof *b->grads);
            b->gflags = malloc(most * G->gf_room * sizeof *b->gflags);
            if (!b->grads || !b->gflags) { free(b->grads); free(b->gflags); b->grads = NULL; b->gflags = NULL; }
        }
    }
    return b->S && b->W && b->F && b->item_ops && b->keys && b->lens && b->owner_ops && b->own;
}

static void ct_batch_free(ct_batch *b)
{
    void *const scratch[] = { b->S, b->W, b->F, b->item_ops, b->keys, b->lens, b->owner_ops, b->own, b->regions,
                              b->grads, b->gflags, b->kept_S, b->kept_F, b->kept, b->kept_g.GR, b->kept_g.V,
                              b->kept_g.m, b->kept_g.ok };
    for (size_t k = 0; k < sizeof scratch / sizeof *scratch; k++) free(scratch[k]);
    cg_free(&b->G);
}

/* Out of memory: nothing contracted, nothing proved. */
static void ct_batch_nothing(const ct_batch *b)
{
    const size_t nd = b->nd, n = b->n, m = b->m;
    for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < nd; k++) {
            b->olo[k * n + i] = b->plo[k * m + (size_t)b->owner[i]];
            b->ohi[k * n + i] = b->phi[k * m + (size_t)b->owner[i]];
        }
    for (size_t o = 0; o < m; o++)
        for (size_t k = 0; k < nd; k++) { b->ilo[k * m + o] = b->plo[k * m + o]; b->ihi[k * m + o] = b->phi[k * m + o]; }
    if (b->cut_item)
        for (size_t c = 0; c < 2 * nd * m; c++) { b->cut_item[c] = -1; b->cut_at[c] = NAN; }
}

/* The outer contraction of box P with its items a .. e - 1 in turn (where outer[i]: a piece inside the
 * workspace), each item's result in olo, ohi; each item's forward values (and linear enclosures) kept for
 * its inner contraction. Returns 0 when P was proved empty. */
static int ct_box_outer(ct_batch *b, const ct_items *items, size_t a, size_t e, iv *P)
{
    const ct_tape *t = b->t;
    const size_t nd = b->nd, nq = b->nq, n = b->n;
    cg_work *G = &b->G;
    int alive = 1;
    const int keep = b->kept_S && b->kept_F && b->kept;
    const int keep_g = keep && G->s && b->kept_g.GR && b->kept_g.V && b->kept_g.m && b->kept_g.ok;
    for (size_t i = a; i < e; i++) {
        if (keep) b->kept[i - a] = 0;
        if (alive && b->outer[i]) {
            alive = ct_outer(t, items->item_mask, ct_item(t, items, i, nd, b->S), P, nd, b->S, b->W, b->F, b->passes,
                             b->enough);
            if (alive && keep) {
                memcpy(b->kept_S + (i - a) * t->n_slots, b->S, t->n_slots * sizeof *b->S);
                memcpy(b->kept_F + (i - a) * t->n_flags, b->F, t->n_flags * sizeof *b->F);
                b->kept[i - a] = 1;
            }
            if (alive && G->s) {  /* F: the flags over a box containing P x Q */
                cg_eval(t, G, items->item_mask, P, b->S + nd, nd, nq, b->F);
                alive = cg_outer(t, G, P, nd, b->S + nd, nq);
                if (alive && keep_g) {
                    const size_t j = i - a;
                    memcpy(b->kept_g.GR + j * G->gr_room, G->GR, G->gr_room * sizeof *G->GR);
                    memcpy(b->kept_g.V + j * G->gf_room, G->V, G->gf_room * sizeof *G->V);
                    memcpy(b->kept_g.m + j * nd, G->m, nd * sizeof *G->m);
                    memcpy(b->kept_g.ok + j * t->nc, G->ok, t->nc * sizeof *G->ok);
                    b->kept[j] = 2;
                }
            }
        }
        for (size_t k = 0; k < nd; k++) {
            b->olo[k * n + i] = alive ? P[k].lo : INFINITY;
            b->ohi[k * n + i] = alive ? P[k].hi : -INFINITY;
        }
    }
    return alive;
}

/* The hull H of the inner regions of box P's items a .. e - 1 over P (its outer box; no_inner[i] 1: the item
 * has an undecided test the tape does not hold, its region is the whole box; 2: an item for the outer
 * contraction only), from the values each item's outer contraction kept where it did. Each item's region
 * is kept in b->regions for shaving (the whole box where not found); returns b->regions. */
static iv *ct_box_inner(ct_batch *b, const ct_items *items, size_t a, size_t e, const iv *P, int alive, iv *H)
{
    const ct_tape *t = b->t;
    const size_t nd = b->nd;
    const cg_work *G = &b->G;
    const int keep = b->kept_S && b->kept_F && b->kept;
    iv Hi[IVD_MAX1(nd)];
    for (size_t k = 0; k < nd; k++) H[k] = ivb_empty();
    iv *R = b->regions;
    for (size_t i = a; R && i < e; i++)
        for (size_t k = 0; k < nd; k++) R[(i - a) * nd + k] = P[k];
    for (size_t i = a; alive && i < e; i++) {
        if (b->no_inner[i] == 2) continue;  /* an item for the outer contraction only */
        if (b->no_inner[i]) { for (size_t k = 0; k < nd; k++) H[k] = P[k]; break; }
        const ct_list L = ct_item(t, items, i, nd, b->S);
        if (keep && b->kept[i - a] == (G->s ? 2 : 1)) {  /* from the values its outer contraction made */
            const size_t j = i - a;
            cg_work K = *G;
            K.GR = b->kept_g.GR + j * G->gr_room; K.V = b->kept_g.V + j * G->gf_room;
            K.m = b->kept_g.m + j * nd; K.ok = b->kept_g.ok + j * t->nc;
            ct_regions(t, items->item_mask, b->own, P, nd, b->kept_S + j * t->n_slots, b->W,
                       b->kept_F + j * t->n_flags, G->s ? &K : NULL, Hi);
        } else {
            ct_inner(t, items->item_mask, L, b->own, P, nd, b->S, b->W, b->F, &b->G, Hi);
        }
        if (R)
            for (size_t k = 0; k < nd; k++) R[(i - a) * nd + k] = Hi[k];
        ct_join(H, Hi, P, nd);
        if (ct_covers(H, P, nd)) break;  /* the region is the whole box already */
    }
    return R;
}

/* Box o's results: its unknown remainder H (shaved first where it is about to be neglected) in ilo, ihi,
 * and with cut_item the slabs of it its items a .. e - 1 prove infeasible. */
static void ct_box_results(ct_batch *b, const ct_items *items, size_t a, size_t e, size_t o, int alive, iv *H,
                           const iv *R)
{
    const ct_tape *t = b->t;
    const size_t nd = b->nd, m = b->m;
    const int shave = alive && b->shave_below && R && ct_narrow(H, b->shave_below, nd);
    if (shave)
        ct_shave(t, items, a, e, b->no_inner, R, b->own, nd, b->S, b->W, b->F, &b->G, H);
    for (size_t k = 0; k < nd; k++) {
        b->ilo[k * m + o] = alive ? H[k].lo : INFINITY;
        b->ihi[k * m + o] = alive ? H[k].hi : -INFINITY;
    }
    if (b->cut_item) {
        int64_t *ci = b->cut_item + 2 * nd * o;
        double *ca = b->cut_at + 2 * nd * o;
        if (shave && !ivb_is_empty(H[0]))
            ct_shave_outer(t, items, a, e, b->outer, nd, b->S, b->W, b->F, 1, b->enough, &b->G, b->grads, b->gflags,
                           H, ci, ca);
        else
            for (size_t c = 0; c < 2 * nd; c++) { ci[c] = -1; ca[c] = NAN; }
    }
}

/* n items (design box, pose box) sorted by box (owner): per box, first the outer contraction with each of
 * its items in turn (ct_box_outer), then the hull of the inner regions of its items over the contracted box
 * (ct_box_inner), shaved where it is about to be neglected (ct_box_results).
 *   olo, ohi (nd x n): the box after item i's outer contraction (+inf, -inf when proved empty, and after)
 *   ilo, ihi (nd x m): per box, the hull of the inner regions (+inf, -inf: every item proved satisfied)
 * Design boxes plo, phi (nd x m, column per box), pose boxes qlo, qhi (nq x n), masks (cwords x n). */
static __attribute__((noinline)) void contract_batch(ct_batch *b, const ivd_refine_spec *gs)
{
    const ct_tape *t = b->t;
    const size_t nd = b->nd, n = b->n, m = b->m;
    if (!ct_batch_alloc(b, gs)) {
        ct_batch_nothing(b);
        ct_batch_free(b);
        return;
    }
    ct_owner_lists(t, b->owner_ops, b->own);
    for (size_t k = 0; k < t->nk; k++) b->S[t->n_in + k] = iv_make(t->klo[k], t->khi[k]);
    uint64_t item_mask[IVD_MAX1(b->cwords)], active[IVD_MAX1(t->words)];
    for (size_t e = 0; e < CT_LISTS; e++) b->lens[e] = SIZE_MAX;
    const ct_items items = { b->mask, n, b->cwords, b->qlo, b->qhi, item_mask, active, b->item_ops, b->keys, b->lens };
    iv P[IVD_MAX1(nd)], H[IVD_MAX1(nd)];
    for (size_t o = 0; o < m; o++) {  /* a box without items: nothing proved */
        for (size_t k = 0; k < nd; k++) { b->ilo[k * m + o] = b->plo[k * m + o]; b->ihi[k * m + o] = b->phi[k * m + o]; }
        if (b->cut_item)
            for (size_t c = 0; c < 2 * nd; c++) { b->cut_item[2 * nd * o + c] = -1; b->cut_at[2 * nd * o + c] = NAN; }
    }
    size_t a = 0;
    while (a < n) {  /* each box's items a .. e - 1 */
        const size_t o = (size_t)b->owner[a];
        size_t e = a;
        while (e < n && (size_t)b->owner[e] == o) e++;
        for (size_t k = 0; k < nd; k++) P[k] = iv_make(b->plo[k * m + o], b->phi[k * m + o]);
        const int alive = ct_box_outer(b, &items, a, e, P);
        const iv *R = ct_box_inner(b, &items, a, e, P, alive, H);
        ct_box_results(b, &items, a, e, o, alive, H, R);
        a = e;
    }
    ct_batch_free(b);
}

void ivd_contract(const ivd_ctape *t, size_t n, const int64_t *owner, size_t m, const double *plo,
                  const double *phi, const double *qlo, const double *qhi, const uint64_t *mask, size_t cwords,
                  const uint8_t *outer, const uint8_t *no_inner, int passes, double enough, const void *gradient,
                  const double *shave_below, double *olo, double *ohi, double *ilo, double *ihi,
                  int64_t *cut_item, double *cut_at)
{
    ct_batch b = { 0 };
    b.t = t; b.nd = t->n_design; b.nq = t->n_in - t->n_design; b.n = n; b.m = m; b.cwords = cwords;
    b.owner = owner; b.plo = plo; b.phi = phi; b.qlo = qlo; b.qhi = qhi; b.mask = mask;
    b.outer = outer; b.no_inner = no_inner; b.passes = passes; b.enough = enough; b.shave_below = shave_below;
    b.olo = olo; b.ohi = ohi; b.ilo = ilo; b.ihi = ihi; b.cut_item = cut_item; b.cut_at = cut_at;
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    contract_batch(&b, (const ivd_refine_spec *)gradient);
    iv_leave(saved);
}
