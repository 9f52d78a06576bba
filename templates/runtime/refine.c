/* refine.c: the derivative-based forms (`--form centered|monotone|best`), the same for every architecture.
 *
 * A module generated with these forms hands its programs to this code (ivd_refine_spec, ivfixed.h): the
 * value of every constraint over a box X of design and pose parameters, its interval gradient, and the
 * programs of the guarded forms (generator/program/refinement.py). Here:
 *   - the mean-value form g(m) + sum_v g_v(X) (x_v - m_v), intersected with the natural enclosure (bit 1
 *     of form_bits), the pose held as it is where it is a point (`rf_held`);
 *   - monotonicity (bit 2): where d g / d x_v keeps one sign over X, g's minimum (maximum) lies at one end
 *     of x_v, so g is evaluated again on that face (with more variables fixed where they turn monotone
 *     on the face);
 *   - the guarded forms of constraints defined on part of the pair only.
 * Every result is intersected with an enclosure already held, so it is sound whenever each form is.
 */
#include "ivfixed.h"

/* Gradients computed again on a face, to fix more variables there: FACE_ROUNDS for the constraints,
 * GUARD_FACE_ROUNDS for the guarded forms (on the wrist's check points, 2 instead of 0 tests 0.5% fewer
 * design boxes, in 1.5 times the time). -DGUARD_FACE_ROUNDS=2 (--cflags) changes it. */
#ifndef FACE_ROUNDS
#define FACE_ROUNDS 2
#endif
#ifndef GUARD_FACE_ROUNDS
#define GUARD_FACE_ROUNDS 0
#endif

static inline iv rf_meet(iv a, iv b) { return iv_make(iv_fmax(a.lo, b.lo), iv_fmin(a.hi, b.hi)); }

/* The mean-value form and monotonicity may take some variables as they are: with the values over
 * (m, Q), m the centre of the other variables, g(X) lies in g(m, Q) + sum_v g_v(X) (x_v - m_v) over the
 * others only (the mean-value theorem in them, at each pose of Q). Where every pose parameter of the pair
 * is a point but for its rounding (the check points), the forms hold the pose so, with the programs
 * that leave out the pose derivatives: that loses nothing, and those programs are about half as long.
 * held(k): variable k is held (the pose variables np .. np + nq - 1, when `hold`). */
static inline int rf_pose_is_point(const iv *Q, int nq)
{
    for (int k = 0; k < nq; k++)
        if (!(Q[k].hi - Q[k].lo <= 0x1p-40 * iv_fmax(1.0, iv_fmax(fabs(Q[k].lo), fabs(Q[k].hi))))) return 0;
    return 1;
}
typedef struct { int from, to; } rf_held; /* variables from .. to - 1 (none when from == to) */
static inline int rf_is_held(rf_held h, int k) { return k >= h.from && k < h.to; }

static inline int rf_bit(const uint64_t *mask, int o) { return (int)((mask[o / 64] >> (o % 64)) & 1u); }

/* Sizes of the scratch arrays for a spec: owners (constraints or guarded sub-expressions) and variables
 * (the parameters, then the guarded sub-expressions' values). */
static inline int rf_owners(const ivd_refine_spec *s) { return IVD_MAX1(s->nc > s->nk ? s->nc : s->nk); }
static inline int rf_vars(const ivd_refine_spec *s) { return s->np + s->nq + s->nk; }

/* M: the centre of X in the variables not held, X itself in the held ones. */
static inline void rf_centre(int nv, rf_held held, const iv *X, iv *M)
{
    for (int k = 0; k < nv; k++) {
        const double c = (X[k].lo + X[k].hi) * 0.5;
        M[k] = rf_is_held(held, k) ? X[k] : iv_make(c, c);
    }
}

/* E[o] for each output o in mask sel of f (n outputs): enclosures over the box X (nv variables), with
 * their domain flags EF[o]; where f is defined (EF[o] clear) and differentiable over all of X, E[o] is met
 * with the mean-value form at the midpoint (bit 1 of form_bits). GR and GF receive df over X, with GF[o]
 * set where EF[o] is: the derivatives that `faces` uses next. */
static void centred(const ivd_refine_spec *s, ivd_owned f, ivd_owned df, int nv, rf_held held, const iv *X,
                    const uint64_t *sel, int n, iv *E, const unsigned *EF, iv *GR, unsigned *GF)
{
    for (int o = 0; o < n; o++) GF[o] = IV_MAYBE_UNDEFINED;
    df(X, sel, GR, GF);
    for (int o = 0; o < n; o++) GF[o] |= EF[o];
    if (!(s->form_bits & 1)) return;
    iv V[rf_owners(s)], M[rf_vars(s)];
    unsigned VF[rf_owners(s)];
    rf_centre(nv, held, X, M);
    for (int o = 0; o < n; o++) VF[o] = IV_MAYBE_UNDEFINED;
    f(M, sel, V, VF);
    for (int o = 0; o < n; o++) {
        if (!rf_bit(sel, o) || GF[o] != 0u || VF[o] != 0u) continue;
        iv c = V[o];
        const iv *d = GR + (size_t)o * nv;
        for (int k = 0; k < nv; k++)
            if (!rf_is_held(held, k) && X[k].lo != X[k].hi) c = iv_add(c, iv_mul(d[k], iv_sub(X[k], M[k])));
        E[o] = rf_meet(E[o], c);
    }
}

/* Y fixed, in each variable where the derivative d (enclosed over a box containing Y) keeps one sign, at
 * the end where output o of f is least (side 0) or greatest (side 1); 1 when some variable was fixed. */
static int fix_ends(int nv, rf_held held, iv *Y, const iv *d, int side)
{
    int more = 0;
    for (int k = 0; k < nv; k++) {
        if (Y[k].lo == Y[k].hi || rf_is_held(held, k)) continue;
        const int up = d[k].lo >= 0.0, down = d[k].hi <= 0.0;
        if (!up && !down) continue;
        const double end = (up == (side == 1)) ? Y[k].hi : Y[k].lo;
        Y[k] = iv_make(end, end);
        more = 1;
    }
    return more;
}

/* An enclosure of output o of f on the face of X where it is least (side 0) or greatest (side 1): the
 * variables whose derivative d (over X) keeps one sign are fixed at that end; on the face, more
 * derivatives may keep a sign, and are fixed in turn (`rounds` gradients on the face). Then f over
 * the face, met with the mean-value form there (unless a gradient on the face had a flag). Returns 0 when
 * f is not defined on all of the face. */
static int face_value(const ivd_refine_spec *s, ivd_owned f, ivd_owned df, int nv, rf_held held, const iv *X,
                      const iv *d, int o, int side, int rounds, const uint64_t *one, iv *out)
{
    const int owners = rf_owners(s);
    iv Y[rf_vars(s)], GR[(size_t)owners * rf_vars(s)], V[owners];
    unsigned GF[owners], VF[owners];
    for (int k = 0; k < nv; k++) Y[k] = X[k];
    fix_ends(nv, held, Y, d, side);
    int have = 1; /* d encloses the derivatives over a box containing Y */
    for (int round = 0; round < rounds; round++) {
        GF[o] = IV_MAYBE_UNDEFINED;
        df(Y, one, GR, GF);
        if (GF[o] != 0u) { have = 0; break; }
        d = GR + (size_t)o * nv;  /* over Y, and so over every smaller face */
        if (!fix_ends(nv, held, Y, d, side)) break;
    }
    VF[o] = IV_MAYBE_UNDEFINED;
    f(Y, one, V, VF);
    if (VF[o] != 0u) return 0;
    *out = V[o];
    if (s->form_bits & 1) {
        iv M[rf_vars(s)];
        rf_centre(nv, held, Y, M);
        VF[o] = IV_MAYBE_UNDEFINED;
        if (have) f(M, one, V, VF);
        if (VF[o] == 0u) {
            iv c = V[o];
            for (int k = 0; k < nv; k++)
                if (!rf_is_held(held, k) && Y[k].lo != Y[k].hi) c = iv_add(c, iv_mul(d[k], iv_sub(Y[k], M[k])));
            *out = rf_meet(*out, c);
        }
    }
    return 1;
}

/* E, an enclosure of output o of f over X, tightened by monotonicity (bit 2 of form_bits): where its
 * derivative d[k] (over X) keeps one sign, f's least (greatest) value lies on the face where x_k is at
 * its lower (upper) end (face_value); `sides` says which of the two bounds to tighten (bit 0 lower). */
static iv faces(const ivd_refine_spec *s, ivd_owned f, ivd_owned df, int nv, rf_held held, const iv *X,
                const iv *d, int o, int rounds, int sides, iv E)
{
    if (!(s->form_bits & 2)) return E;
    iv v;
    uint64_t one[IVD_MAX1(s->refine_words)];
    int fixed = 0;
    for (int k = 0; k < nv; k++)
        fixed |= X[k].lo != X[k].hi && !rf_is_held(held, k) && (d[k].lo >= 0.0 || d[k].hi <= 0.0);
    if (!fixed) return E;
    for (int w = 0; w < s->refine_words; w++) one[w] = 0;
    one[o / 64] = (uint64_t)1 << (o % 64);
    for (int side = 0; side < 2; side++) {
        if (!((sides >> side) & 1)) continue;
        if (!face_value(s, f, df, nv, held, X, d, o, side, rounds, one, &v)) continue;
        if (side) E.hi = iv_fmin(E.hi, v.hi); else E.lo = iv_fmax(E.lo, v.lo);
    }
    return E;
}

uint64_t ivd_refine_pair(const ivd_refine_spec *s, const iv *P, const iv *Q, const uint64_t *m, iv *G,
                         const unsigned *D, int all)
{
    const int np = s->np, nq = s->nq, nc = s->nc, nv = s->np + s->nq;
    uint64_t und[IVD_MAX1(s->words)];
    int any = 0;
    if (s->form_bits == 0) return 0;  /* the programs are there for contraction only */
    for (int w = 0; w < s->words; w++) und[w] = 0;
    for (int j = 0; j < nc; j++)
        if (rf_bit(m, j) && D[j] == 0u && (all || iv_status(G[j], D[j], s->strict[j]) == IV_UNDECIDED)) {
            und[j / 64] |= (uint64_t)1 << (j % 64);
            any = 1;
        }
    if (!any) return 0;
    iv GR[(size_t)rf_owners(s) * rf_vars(s)], X[IVD_MAX1(nv)];
    unsigned GF[rf_owners(s)];
    for (int k = 0; k < np; k++) X[k] = P[k];
    for (int k = 0; k < nq; k++) X[np + k] = Q[k];
    const int hold = rf_pose_is_point(Q, nq);
    const rf_held held = {np, hold ? nv : np};
    const ivd_owned df = hold ? s->gradient_design : s->gradient;
    centred(s, s->value, df, nv, held, X, und, nc, G, D, GR, GF);
    /* Pose parameters in which every refined constraint is monotone over the pair: bisecting them
     * cannot help (the extremes lie on faces), so the caller may leave them alone. */
    uint64_t monotone = nq > 0 ? (((uint64_t)1 << (nq < 64 ? nq : 63)) - 1) : 0;
    for (int j = 0; j < nc; j++) {
        if (!rf_bit(und, j)) continue;
        for (int k = 0; k < nq && k < 63; k++) {
            const iv d = GR[j * nv + np + k];
            if (hold || GF[j] != 0u || !(d.lo >= 0.0 || d.hi <= 0.0)) monotone &= ~((uint64_t)1 << k);
        }
    }
    if (s->form_bits & 2)
        for (int j = 0; j < nc; j++) {
            if (!rf_bit(und, j) || GF[j] != 0u) continue;
            if (!all && iv_status(G[j], D[j], s->strict[j]) != IV_UNDECIDED) continue; /* decided by the centred form */
            G[j] = faces(s, s->value, df, nv, held, X, GR + (size_t)j * nv, j, FACE_ROUNDS, 3, G[j]);
        }
    return monotone;
}

/* The guarded forms. A constraint g whose domain-restricted sub-expressions w_k = f_k(b_k) may be undefined
 * on part of the pair has no usable derivative there. It is written g = H(x, u) with u_k standing for w_k:
 *   1. b_k over the pair, refined by the mean-value form and monotonicity (args, args_grad);
 *   2. U_k = f_k(b_k) over that enclosure (apply): its flag says whether w_k is defined on all of the
 *      pair, on none of it, or on part of it;
 *   3. H over X x U, refined by the same forms with the u_k as variables (h, h_grad).
 * At every point x of the pair where g is defined, b_k(x) is in B_k, so (x, u(x)) is in X x U: the
 * result encloses g over its domain, and the flags describe that domain. */
void ivd_refine_guarded(const ivd_refine_spec *s, const iv *P, const iv *Q, const uint64_t *m, iv *G, unsigned *D,
                        int all)
{
    const int np = s->np, nq = s->nq, nc = s->nc, nk = s->nk, nv = s->np + s->nq, nvu = rf_vars(s);
    const int rw = s->refine_words;
    if (nk == 0 || s->form_bits == 0) return;
    uint64_t sel[IVD_MAX1(s->words)], want[IVD_MAX1(rw)];
    int any = 0;
    for (int w = 0; w < s->words; w++) sel[w] = 0;
    for (int w = 0; w < rw; w++) want[w] = 0;
    for (int j = 0; j < nc; j++) {
        if (!rf_bit(m, j) || D[j] == 0u || (D[j] & IV_UNDEFINED)) continue;
        if (!all && iv_status(G[j], D[j], s->strict[j]) != IV_UNDECIDED) continue;
        const uint64_t *of = s->guards_of + (size_t)j * rw;
        int has = 0;
        for (int w = 0; w < rw; w++) { want[w] |= of[w]; has |= of[w] != 0; }
        if (!has) continue;
        sel[j / 64] |= (uint64_t)1 << (j % 64);
        any = 1;
    }
    if (!any) return;
    iv X[nvu], B[nk], U[nk], H[IVD_MAX1(nc)], GR[(size_t)rf_owners(s) * nvu];
    unsigned BF[nk], UF[nk], HF[IVD_MAX1(nc)], GF[rf_owners(s)];
    for (int k = 0; k < np; k++) X[k] = P[k];
    for (int k = 0; k < nq; k++) X[np + k] = Q[k];
    for (int k = 0; k < nk; k++) { BF[k] = UF[k] = IV_MAYBE_UNDEFINED; B[k] = U[k] = iv_make(0.0, 0.0); }
    const int hold = rf_pose_is_point(Q, nq);
    const rf_held held = {np, hold ? nv : np};
    const ivd_owned args_grad = hold ? s->args_grad_design : s->args_grad, h_grad = hold ? s->h_grad_design : s->h_grad;
    /* 1. the arguments b_k */
    s->args(X, want, B, BF);
    centred(s, s->args, args_grad, nv, held, X, want, nk, B, BF, GR, GF);
    for (int k = 0; k < nk; k++)
        if (rf_bit(want, k) && GF[k] == 0u)
            B[k] = faces(s, s->args, args_grad, nv, held, X, GR + (size_t)k * nv, k, GUARD_FACE_ROUNDS, 3, B[k]);
    /* 2. u_k = f_k(b_k) and its domain */
    s->apply(B, want, U, UF);
    for (int k = 0; k < nk; k++) X[nv + k] = U[k];
    uint64_t live[IVD_MAX1(rw)];
    for (int w = 0; w < rw; w++) live[w] = 0;
    for (int j = 0; j < nc; j++) {
        if (!rf_bit(sel, j)) continue;
        const uint64_t *of = s->guards_of + (size_t)j * rw;
        unsigned dom = 0u;
        for (int k = 0; k < nk; k++)
            if (rf_bit(of, k)) dom |= BF[k] | UF[k];
        D[j] = dom;
        if (!(dom & IV_UNDEFINED)) live[j / 64] |= (uint64_t)1 << (j % 64);
    }
    /* 3. H over X x U */
    for (int j = 0; j < nc; j++) HF[j] = IV_MAYBE_UNDEFINED;
    s->h(X, live, H, HF);
    for (int j = 0; j < nc; j++) {
        if (!rf_bit(live, j)) continue;
        D[j] |= HF[j];
        if (HF[j] & IV_UNDEFINED) live[j / 64] &= ~((uint64_t)1 << (j % 64));
        else G[j] = rf_meet(G[j], H[j]);
    }
    centred(s, s->h, h_grad, nvu, held, X, live, nc, G, HF, GR, GF);
    for (int j = 0; j < nc; j++) {
        if (!rf_bit(live, j) || GF[j] != 0u) continue;
        if (!all && iv_status(G[j], D[j], s->strict[j]) != IV_UNDECIDED) continue; /* decided by the centred form */
        /* where g is defined on part of the pair only, it can be proved violated, not satisfied: only
         * its least value matters */
        const int sides = (all || D[j] == 0u) ? 3 : 1;
        G[j] = faces(s, s->h, h_grad, nvu, held, X, GR + (size_t)j * nvu, j, GUARD_FACE_ROUNDS, sides, G[j]);
    }
}
