/* accuracy.c: the accuracy and singularity tests of section 5 of the paper, the same for every architecture.
 *
 * J^-1 (na x na) maps pose errors to actuator errors: Delta rho = J^-1 Delta X (equation 23). A module
 * with actuators (or an explicit J^-1) hands the programs of J^-1's entries and of their derivatives to
 * this code (ivd_accuracy_spec, ivfixed.h); here is the interval linear algebra over the interval matrix
 * (preconditioning, Gauss elimination, a parametric Krawczyk step, the sign of the determinant), the
 * mean-value form of J^-1, the cuts of undecided design boxes and the three tests per pair (see
 * ivd_api.h for their definitions).
 */
#include <stdlib.h>

#include "ivfixed.h"

/* The preconditioner C of accuracy_pair is either copied or computed, which gcc cannot always see. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

/* |x| bounds: magnitude max |x| and mignitude min |x| over the interval. */
static inline double acc_mag(iv x) { return iv_fmax(-x.lo, x.hi); }
static inline double acc_mig(iv x) { return x.lo > 0.0 ? x.lo : (x.hi < 0.0 ? -x.hi : 0.0); }
/* a + b rounded down (the batch rounds upward). */
static inline double acc_add_dn(double a, double b) { return -((-a) - b); }
static inline iv acc_meet(iv a, iv b) { return iv_make(iv_fmax(a.lo, b.lo), iv_fmin(a.hi, b.hi)); }
/* c x, a double times an interval: iv_mul(iv_make(c, c), x) bit for bit (the same products, rounded up,
 * chosen the same way), without its duplicate products and its call (this file's iv_mul is the cold one,
 * ivcold.h): the preconditioned products C A, C G_j and (C G_j) C were a fifth of an accuracy solve. */
static inline iv acc_scale(double c, iv x)
{
    const double ac = c * x.lo, ad = c * x.hi, nac = (-c) * x.lo, nad = (-c) * x.hi;
    const double s1 = ac + ad, s2 = nac + nad;
    if (s1 + s2 != s1 + s2) return iv_mul(iv_make(c, c), x);  /* 0 * inf, or infinite bounds: its cases */
    return iv_make(-iv_fmax(nac, nad), iv_fmax(ac, ad));
}

/* ---- interval linear algebra (n x n, row-major) ----------------------------------------------------- */

/* C ~ mid(A)^-1 by Gauss-Jordan elimination with partial pivoting, in floating point: C only
 * preconditions, so its round-off does not matter for soundness. 0 when mid(A) is numerically
 * singular or not finite. */
static int acc_approx_inverse(int n, const iv *A, double *C)
{
    double M[n][n], R[n][n];
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++) {
            const double m = 0.5 * A[i * n + k].lo + 0.5 * A[i * n + k].hi;
            if (!isfinite(m)) return 0;
            M[i][k] = m;
            R[i][k] = i == k ? 1.0 : 0.0;
        }
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(M[r][c]) > fabs(M[p][c])) p = r;
        if (!(fabs(M[p][c]) > 0.0)) return 0;
        if (p != c)
            for (int k = 0; k < n; k++) {
                double t = M[p][k]; M[p][k] = M[c][k]; M[c][k] = t;
                t = R[p][k]; R[p][k] = R[c][k]; R[c][k] = t;
            }
        const double inv = 1.0 / M[c][c];
        for (int k = 0; k < n; k++) { M[c][k] *= inv; R[c][k] *= inv; }
        for (int r = 0; r < n; r++) {
            const double f = M[r][c];
            if (r == c || f == 0.0) continue;
            for (int k = 0; k < n; k++) { M[r][k] -= f * M[c][k]; R[r][k] -= f * R[c][k]; }
        }
    }
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++) {
            if (!isfinite(R[i][k])) return 0;
            C[i * n + k] = R[i][k];
        }
    return 1;
}

/* M = C A (interval, outward rounded), C a matrix of doubles. */
static void acc_precondition(int n, const double *C, const iv *A, iv *M)
{
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++) {
            iv s = iv_make(0.0, 0.0);
            for (int j = 0; j < n; j++) s = iv_add(s, acc_scale(C[i * n + j], A[j * n + k]));
            M[i * n + k] = s;
        }
}

/* Interval Gauss elimination with partial pivoting (largest mignitude) on M (n x n, overwritten)
 * and nrhs right-hand sides B (n x nrhs, row-major). Succeeds (returns 1) when every pivot excludes 0:
 * then every real matrix M' in M is regular, B holds an enclosure of M'^-1 B' for every M' in M and B'
 * in B, and *sign is the sign of det M' (the same for every M': the row exchanges and the signs of the
 * pivots). Returns 0 otherwise (nothing is proved). */
static int acc_gauss(int n, iv *M, iv *B, int nrhs, int *sign)
{
    int s = 1;
    for (int c = 0; c < n; c++) {
        int p = -1;
        double best = 0.0;
        for (int r = c; r < n; r++) {
            const double m = acc_mig(M[r * n + c]);
            if (m > best) { best = m; p = r; }
        }
        if (p < 0) return 0; /* every candidate pivot contains 0 */
        if (p != c) {
            for (int k = 0; k < n; k++) { iv t = M[p * n + k]; M[p * n + k] = M[c * n + k]; M[c * n + k] = t; }
            for (int k = 0; k < nrhs; k++) { iv t = B[p * nrhs + k]; B[p * nrhs + k] = B[c * nrhs + k]; B[c * nrhs + k] = t; }
            s = -s;
        }
        const iv piv = M[c * n + c];
        if (piv.hi < 0.0) s = -s;
        for (int r = c + 1; r < n; r++) {
            unsigned dom = 0u;
            const iv f = iv_div(M[r * n + c], piv, &dom);
            for (int k = c + 1; k < n; k++) M[r * n + k] = iv_sub(M[r * n + k], iv_mul(f, M[c * n + k]));
            for (int k = 0; k < nrhs; k++) B[r * nrhs + k] = iv_sub(B[r * nrhs + k], iv_mul(f, B[c * nrhs + k]));
        }
    }
    for (int r = n - 1; r >= 0; r--)
        for (int k = 0; k < nrhs; k++) {
            unsigned dom = 0u;
            iv t = B[r * nrhs + k];
            for (int j = r + 1; j < n; j++) t = iv_sub(t, iv_mul(M[r * n + j], B[j * nrhs + k]));
            B[r * nrhs + k] = iv_div(t, M[r * n + r], &dom);
        }
    *sign = s;
    return 1;
}

/* The sign of det A' for every A' in A (1 or -1), using the preconditioner C; 0 when not proved. */
static int acc_det_sign(int n, const double *C, const iv *A)
{
    iv M[n * n], B[1];
    int sign = 0;
    acc_precondition(n, C, A, M);
    return acc_gauss(n, M, B, 0, &sign) ? sign : 0;
}

/* About the spectral radius of the non-negative n x n matrix D (power iterations from the ones vector;
 * a heuristic measure, invariant under diagonal scalings, which the units of J^-1's columns make matter):
 * a Krawczyk step with |I - C J^-1| <= D succeeds about when it is below 1. */
static double acc_radius(int n, const double *D)
{
    double v[n], w[n], r = 0.0;
    for (int i = 0; i < n; i++) v[i] = 1.0;
    for (int it = 0; it < 12; it++) {
        double m = 0.0;
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += D[i * n + k] * v[k];
            w[i] = s;
            if (s > m) m = s;
        }
        if (!(m > 0.0) || !isfinite(m)) return isfinite(m) ? 0.0 : INFINITY;
        for (int i = 0; i < n; i++) v[i] = w[i] / m;
        r = m;
    }
    return r;
}

/* A parametric Krawczyk-type enclosure of J (Rump's inclusion theorem, column by column): for every
 * point p of the pair, Z contains C (I - J^-1(p) C) and D = I - M contains I - C J^-1(p). With
 * Y = J(p) - C: C J^-1(p) Y = C (I - J^-1(p) C), i.e. Y = C (I - J^-1(p) C) + (I - C J^-1(p)) Y. If an
 * interval matrix Y satisfies Z + D Y in the interior of Y (each column), then for every p, C and
 * J^-1(p) are regular and J(p) - C lies in Z + D Y (the fixed point of y -> z + d y, which maps Y into
 * itself). Returns 1 with J = C + Z + D Y; 0 when the inclusion is not found (nothing is proved). */
static int acc_krawczyk(int n, const double *C, const iv *M, const iv *Z, iv *J)
{
    iv D[n * n], Y[n * n], W[n * n];
    for (int k = 0; k < n * n; k++) {
        const double one = (k / n == k % n) ? 1.0 : 0.0;
        D[k] = iv_sub(iv_make(one, one), M[k]);
        if (!(isfinite(D[k].lo) && isfinite(D[k].hi) && isfinite(Z[k].lo) && isfinite(Z[k].hi))) return 0;
        Y[k] = Z[k];
    }
    for (int it = 0; it < 8; it++) {
        for (int k = 0; k < n * n; k++) { /* epsilon-inflation: any Y will do, the check below proves */
            const double w = Y[k].hi - Y[k].lo, t = 0.1 * w + 1e-300 + 1e-15 * acc_mag(Y[k]);
            Y[k] = iv_make(-((-Y[k].lo) + t), Y[k].hi + t);
        }
        int inside = 1;
        for (int i = 0; i < n; i++)
            for (int k = 0; k < n; k++) {
                iv s = Z[i * n + k];
                for (int l = 0; l < n; l++) s = iv_add(s, iv_mul(D[i * n + l], Y[l * n + k]));
                W[i * n + k] = s;
                if (!(s.lo > Y[i * n + k].lo && s.hi < Y[i * n + k].hi)) inside = 0;
            }
        if (inside) {
            for (int k = 0; k < n * n; k++) J[k] = iv_add(iv_make(C[k], C[k]), W[k]);
            return 1;
        }
        for (int k = 0; k < n * n; k++) Y[k] = W[k];
    }
    return 0;
}

/* ---- one batch's context: the spec, and what the centred forms read of each box ------------------------ */

/* What the centred forms read of one design box or one pose box, computed once per box: the midpoint m,
 * dx = X - m, J^-1's part (design or pose side) at the midpoint, and each derivative program's part over
 * the box (gT, gF: gradient g's at offsets goff[g], gfoff[g]). */
typedef struct {
    iv *box, *m, *dx, *T, *gT;
    unsigned *F, *gF;
    int wide;           /* some width > 0 */
} acc_side;

#define ACC_POSE_CACHE 8

typedef struct {
    const ivd_accuracy_spec *s;
    int na, np, nq;
    size_t side_iv[2], side_flags[2];   /* storage of a design (0) and a pose (1) side */
    int *goff[2], *gfoff[2];            /* per gradient: its part's offsets in gT, gF on each side */
    const double *dx_lo, *dx_hi, *dr_lo, *dr_hi;   /* the bounds of the requirement */
    /* the pose sides of the last pose boxes seen (by value) */
    acc_side pose[ACC_POSE_CACHE];
    int n_pose, next_pose;
    iv *pose_iv;
    unsigned *pose_flags;
} acc_ctx;

static const ivd_sided *acc_gsided(const acc_ctx *c, int g) { return &c->s->gradients[g].program; }

/* side 0 (design) or 1 (pose) storage: box (pose only), m, dx (n each), T and F (J^-1's part), then the
 * gradients' parts */
static void acc_side_sizes(acc_ctx *c)
{
    const ivd_accuracy_spec *s = c->s;
    for (int side = 0; side < 2; side++) {
        int values = 0, flags = 0;  /* the gradients' parts, one after the other */
        for (int g = 0; g < s->n_gradients; g++) {
            const ivd_sided *p = acc_gsided(c, g);
            c->goff[side][g] = values;
            c->gfoff[side][g] = flags;
            values += IVD_MAX1(side ? p->npt : p->ndt);
            flags += IVD_MAX1(side ? p->npf : p->ndf);
        }
        c->side_iv[side] = (size_t)3 * IVD_MAX1(side ? c->nq : c->np) + IVD_MAX1(side ? s->jinv.npt : s->jinv.ndt)
                           + (size_t)values;
        c->side_flags[side] = (size_t)IVD_MAX1(side ? s->jinv.npf : s->jinv.ndf) + (size_t)IVD_MAX1(flags);
    }
}

static void acc_side_at(const acc_ctx *c, int side, acc_side *S, iv *ivs, unsigned *flags)
{
    const int n = IVD_MAX1(side ? c->nq : c->np);
    S->box = ivs;
    S->m = ivs + n;
    S->dx = ivs + 2 * n;
    S->T = ivs + 3 * n;
    S->gT = S->T + IVD_MAX1(side ? c->s->jinv.npt : c->s->jinv.ndt);
    S->F = flags;
    S->gF = flags + IVD_MAX1(side ? c->s->jinv.npf : c->s->jinv.ndf);
    S->wide = 0;
}

/* A design side with its storage on the caller's stack. */
#define ACC_DESIGN_SIDE(c, S) \
    iv S##_iv[(c)->side_iv[0]]; unsigned S##_fl[(c)->side_flags[0]]; acc_side S; acc_side_at((c), 0, &S, S##_iv, S##_fl)

/* m = mid(X) (a point of X in any rounding) and dx = X - m, outward rounded. */
static inline void acc_mid(const iv *X, int n, const unsigned char *read, iv *m, iv *dx, int *wide)
{
    *wide = 0;
    for (int k = 0; k < n; k++) {
        const double c = 0.5 * X[k].lo + 0.5 * X[k].hi;
        m[k] = iv_make(c, c);
        dx[k] = iv_sub(X[k], m[k]);
        if (X[k].lo != X[k].hi && (!read || read[k])) *wide = 1;
    }
}

static void acc_design_side_of(const acc_ctx *c, const iv *P, acc_side *S)
{
    const ivd_accuracy_spec *s = c->s;
    acc_mid(P, c->np, s->design_read, S->m, S->dx, &S->wide);
    s->jinv.design(S->m, S->T, S->F);
    for (int g = 0; g < s->n_gradients; g++)
        acc_gsided(c, g)->design(P, S->gT + c->goff[0][g], S->gF + c->gfoff[0][g]);
}

static void acc_pose_side_of(const acc_ctx *c, const iv *Q, acc_side *S)
{
    const ivd_accuracy_spec *s = c->s;
    acc_mid(Q, c->nq, NULL, S->m, S->dx, &S->wide);
    s->jinv.pose(S->m, S->T, S->F);
    for (int g = 0; g < s->n_gradients; g++)
        acc_gsided(c, g)->pose(Q, S->gT + c->goff[1][g], S->gF + c->gfoff[1][g]);
}

static const acc_side *acc_pose_lookup(acc_ctx *c, const iv *Q)
{
    for (int i = 0; i < c->n_pose; i++) {
        int same = 1;
        for (int k = 0; k < c->nq; k++)
            if (!(c->pose[i].box[k].lo == Q[k].lo && c->pose[i].box[k].hi == Q[k].hi)) same = 0;
        if (same) return &c->pose[i];
    }
    acc_side *S = &c->pose[c->next_pose];
    c->next_pose = (c->next_pose + 1) % ACC_POSE_CACHE;
    if (c->n_pose < ACC_POSE_CACHE) c->n_pose++;
    for (int k = 0; k < c->nq; k++) S->box[k] = Q[k];
    acc_pose_side_of(c, Q, S);
    return S;
}

/* ---- violations proved without J: pose errors the sensors allow ---------------------------------------- */

/* A violation of the requirement that needs no enclosure of J: a pose error y (a vector of doubles) with
 * y_k > DeltaX_k for some error coordinate k and |(J^-1(p, q) y)_i| <= Delta rho^m_i for every actuator i and
 * every (p, q) of the pair. At a design p and pose q where J^-1 is regular, y = J w for the sensor error
 * w = J^-1 y, which is admissible, so e_k = sum_i |J_ki| Delta rho^m_i >= |y_k| > DeltaX_k: the requirement
 * is violated; where J^-1 is singular no pose error is bounded by the sensors' and it fails too. So it
 * proves violations where J^-1 is not proved regular on the pair (near a singularity, where the error
 * grows without bound and the certified test gives up). The candidates come from the centre: with C ~ J
 * there, y = t C (s o Delta rho^m), s the signs of row k of C, scaled by t so that y_k is just above
 * DeltaX_k (which leaves the sensor bounds a margin of 1 - t at the centre). Y (n x n): one candidate per
 * row, for the coordinates in ks; returns how many. */
static int acc_witness_directions(const acc_ctx *c, const double *C, double *Y, int *ks)
{
    const int n = c->na;
    int count = 0;
    double w[n];
    for (int k = 0; k < n; k++) {
        if (!(c->dx_hi[k] < INFINITY)) continue;
        double e = 0.0;
        for (int i = 0; i < n; i++) {
            w[i] = C[k * n + i] < 0.0 ? -c->dr_lo[i] : c->dr_lo[i];
            e += fabs(C[k * n + i]) * c->dr_lo[i];
        }
        const double goal = c->dx_hi[k] * (1.0 + 0x1p-20);
        if (!(e > goal)) continue;  /* (below the bound at the centre: no violation to prove) */
        const double t = goal / e;
        double *y = Y + count * n;
        for (int r = 0; r < n; r++) {
            double v = 0.0;
            for (int i = 0; i < n; i++) v += C[r * n + i] * w[i];
            y[r] = t * v;
        }
        if (!(y[k] > c->dx_hi[k] && isfinite(y[k]))) continue;  /* the check that counts: exact */
        ks[count++] = k;
    }
    return count;
}

/* F (n) encloses J^-1(p, q) y over the pair: within the sensors' bounds? (their lower bounds: hardest) */
static int acc_witness_holds(const acc_ctx *c, const iv *F)
{
    for (int i = 0; i < c->na; i++)
        if (!(F[i].lo >= -c->dr_lo[i] && F[i].hi <= c->dr_lo[i])) return 0;
    return 1;
}

/* F = A y, A an n x n enclosure. */
static void acc_times(int n, const iv *A, const double *y, iv *F)
{
    for (int i = 0; i < n; i++) {
        iv u = iv_make(0.0, 0.0);
        for (int j = 0; j < n; j++) u = iv_add(u, acc_scale(y[j], A[i * n + j]));
        F[i] = u;
    }
}

/* The violation above from the enclosure A of J^-1 over the pair (dom == 0), with candidates from J^-1 at
 * the centre (m, mid Q). 1 when proved, with *k the error coordinate and *bound = y_k (the pose error in it
 * is at least that at every point of the pair). */
static int acc_error_witness(const acc_ctx *c, const iv *P, const iv *Q, const iv *A, int *kw, double *bound)
{
    const ivd_accuracy_spec *s = c->s;
    const int n = c->na, np = c->np, nq = c->nq;
    iv M[IVD_MAX1(np)], N[IVD_MAX1(nq)], DT[IVD_MAX1(s->jinv.ndt)], PT[IVD_MAX1(s->jinv.npt)], Am[n * n], F[n];
    unsigned DF[IVD_MAX1(s->jinv.ndf)], PF[IVD_MAX1(s->jinv.npf)], dom = 0u;
    double C[n * n], Y[n * n];
    int ks[n];
    for (int k = 0; k < np; k++) { const double m = 0.5 * P[k].lo + 0.5 * P[k].hi; M[k] = iv_make(m, m); }
    for (int k = 0; k < nq; k++) { const double m = 0.5 * Q[k].lo + 0.5 * Q[k].hi; N[k] = iv_make(m, m); }
    s->jinv.design(M, DT, DF);
    s->jinv.pose(N, PT, PF);
    s->jinv.pair(M, N, DT, DF, PT, PF, Am, &dom);
    if (dom != 0u || !acc_approx_inverse(n, Am, C)) return 0;
    const int count = acc_witness_directions(c, C, Y, ks);
    for (int r = 0; r < count; r++) {
        acc_times(n, A, Y + r * n, F);
        if (acc_witness_holds(c, F)) {
            *kw = ks[r];
            *bound = Y[r * n + ks[r]];
            return 1;
        }
    }
    return 0;
}

/* ---- the mean-value form of J^-1 ---------------------------------------------------------------------- */

/* M += (C G_j) dx_j, B += G_j dx_j and Z -= ((C G_j) C) dx_j for one parameter j (G_j: na x na, the
 * derivatives of J^-1 by it over the pair; dx_j = x_j - m_j). 0 when some derivative is not finite.
 * *score += the spectral radius of the magnitudes of (C G_j) dx_j: how much v_j moves C J^-1 away from I
 * on the pair (a heuristic only: it chooses the parameter acc_split cuts). */
static int acc_add_slopes(int n, const double *C, const iv *Gj, iv dx, iv *M, iv *B, iv *Z, double *score,
                          double *Dsum)
{
    iv S[n * n];
    double Dj[n * n];
    for (int k = 0; k < n * n; k++)
        if (!(isfinite(Gj[k].lo) && isfinite(Gj[k].hi))) return 0;
    for (int k = 0; k < n * n; k++) B[k] = iv_add(B[k], iv_mul(Gj[k], dx));
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++) {
            iv s = iv_make(0.0, 0.0);
            for (int l = 0; l < n; l++) s = iv_add(s, acc_scale(C[i * n + l], Gj[l * n + k]));
            S[i * n + k] = s;
            M[i * n + k] = iv_add(M[i * n + k], iv_mul(s, dx));
            Dj[i * n + k] = acc_mag(iv_mul(s, dx));
        }
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++) {
            iv s = iv_make(0.0, 0.0);
            for (int l = 0; l < n; l++) s = iv_add(s, acc_scale(C[l * n + k], S[i * n + l]));
            Z[i * n + k] = iv_sub(Z[i * n + k], iv_mul(s, dx));
        }
    for (int k = 0; k < n * n; k++) Dsum[k] += Dj[k];
    *score += acc_radius(n, Dj);
    return 1;
}

/* The mean-value (centred) form of J^-1 over a pair where J^-1 and its derivatives are defined and
 * continuous (every domain flag 0, so J^-1 is C^1 on the convex pair): for every point p of the pair
 * and every entry, J^-1_ik(p) = J^-1_ik(m) + sum_j d J^-1_ik / d v_j (xi_ik) (p_j - m_j), xi_ik in the
 * pair (mean value theorem). With D_j the matrix of those derivatives (in the enclosure G_j), for any
 * matrix C: C J^-1(p) = C J^-1(m) + sum_j (C D_j)(p_j - m_j), in Mc = C J^-1(m) + sum_j (C G_j) dx_j,
 * which keeps the dependence on each parameter through the product (far tighter than C times the hull).
 * Likewise, with X~ = C (an approximate J(m)): C (I - J^-1(p) X~) = C (I - J^-1(m) C) - sum_j ((C D_j) C)
 * (p_j - m_j), in Z = C (I - J^-1(m) C) - sum_j ((C G_j) C) dx_j (for acc_krawczyk).
 * Returns 1 with C = mid(J^-1(m))^-1 (approximate), Mc, Z, and A intersected with J^-1(m) + sum_j G_j dx_j;
 * 0 (A unchanged) when the form is not available. score[j] += the split score of design parameter j. With
 * `witness`, *witness is 1 when the centred form of J^-1 y proves a violation (acc_error_witness), with *kw
 * and *bound as there. */
static int acc_centred(const acc_ctx *c, const iv *P, const iv *Q, const acc_side *SD, const acc_side *SQ, iv *A,
                       double *C, iv *Mc, iv *Z, double *score, double *delta, int *witness, int *kw, double *bound)
{
    const ivd_accuracy_spec *s = c->s;
    const int n = c->na;
    double pose_score = 0.0, Dsum[n * n];
    for (int k = 0; k < n * n; k++) Dsum[k] = 0.0;
    iv Am[n * n], B[n * n];
    unsigned dom = 0u;
    if (!SD->wide && !SQ->wide) return 0;
    s->jinv.pair(SD->m, SQ->m, SD->T, SD->F, SQ->T, SQ->F, Am, &dom);
    if (dom != 0u || !acc_approx_inverse(n, Am, C)) return 0;
    /* the candidates of acc_witness_directions, J^-1 y in J^-1(m) y + sum_j (G_j y) dx_j (one parameter at
     * a time, as for Mc: tighter than A y) */
    double Y[n * n];
    int ks[n];
    const int count = witness ? acc_witness_directions(c, C, Y, ks) : 0;
    iv F[IVD_MAX1(count) * n];
    for (int r = 0; r < count; r++) acc_times(n, Am, Y + r * n, F + r * n);
    acc_precondition(n, C, Am, Mc);
    for (int k = 0; k < n * n; k++) B[k] = Am[k];
    {   /* Z = C (I - J^-1(m) C), then minus the slopes */
        iv R[n * n];
        for (int i = 0; i < n; i++)
            for (int k = 0; k < n; k++) {
                iv t = iv_make(i == k ? 1.0 : 0.0, i == k ? 1.0 : 0.0);
                for (int l = 0; l < n; l++) t = iv_sub(t, acc_scale(C[l * n + k], Am[i * n + l]));
                R[i * n + k] = t;
            }
        acc_precondition(n, C, R, Z);
    }
    /* parameters without a derivative program: J^-1 does not depend on them */
    for (int g = 0; g < s->n_gradients; g++) {
        const ivd_jinv_gradient *gr = &s->gradients[g];
        const iv dx = gr->side == 0 ? SD->dx[gr->index] : SQ->dx[gr->index];
        if (dx.lo != 0.0 || dx.hi != 0.0) {
            iv G[n * n];
            gr->program.pair(P, Q, SD->gT + c->goff[0][g], SD->gF + c->gfoff[0][g], SQ->gT + c->goff[1][g],
                             SQ->gF + c->gfoff[1][g], G, &dom);
            if (dom != 0u || !acc_add_slopes(n, C, G, dx, Mc, B, Z, gr->side == 0 ? score + gr->index : &pose_score,
                                             Dsum))
                return 0;
            for (int r = 0; r < count; r++) {
                iv GY[n];
                acc_times(n, G, Y + r * n, GY);
                for (int i = 0; i < n; i++) F[r * n + i] = iv_add(F[r * n + i], iv_mul(GY[i], dx));
            }
        }
    }
    for (int k = 0; k < n * n; k++) {
        const iv t = acc_meet(A[k], B[k]);
        if (!(t.lo <= t.hi)) return 0; /* not expected (both enclose J^-1_ik): keep the natural form */
    }
    for (int k = 0; k < n * n; k++) A[k] = acc_meet(A[k], B[k]);
    if (witness) {
        *witness = 0;
        for (int r = 0; r < count && !*witness; r++)
            if ((*witness = acc_witness_holds(c, F + r * n))) {
                *kw = ks[r];
                *bound = Y[r * n + ks[r]];
            }
    }
    (void)pose_score;
    *delta = acc_radius(n, Dsum);
    return 1;
}

/* ---- the tests on one pair ------------------------------------------------------------------------------ */

/* The three tests on one pair, from the enclosure A of J^-1 and its domain flags:
 *  paper      the paper's F_a: U_i = sum_k |A_ik| DeltaX_k; -1 if some upper(U_i) < Delta rho^m_i,
 *             1 if every lower(U_i) >= Delta rho^m_i (and A is defined on the whole pair), else 0;
 *  certified  J = A^-1 enclosed by preconditioned interval Gauss elimination (which proves A regular);
 *             E_k = sum_i |J_ki| Delta rho^m_i, the worst pose error; 1 if upper(E_k) <= DeltaX_k for every
 *             k (A defined on the whole pair), -1 if lower(E_k) > DeltaX_k for some k, else 0;
 *  regular    1 when A is proved regular over the whole pair (returned: 0 otherwise; the batch may then
 *             prove a singularity).
 * Thresholds are enclosures [lo, hi]: satisfied uses the bounds that make it hardest, violated too.
 * Where J^-1 is undefined (a leg that cannot be assembled) counts as violated, as for the constraints;
 * defined nowhere: both accuracy tests violated. Cc, Mc, Zc (or NULL): a preconditioner, an enclosure of
 * Cc A' for every A' = J^-1(p) of the pair, used instead of mid(A)^-1 and intersected with Cc A, and Z for
 * acc_krawczyk (acc_centred); J is then the intersection of the Gauss and Krawczyk enclosures (either
 * proves regularity). E (na), U (na), J (na x na) receive the enclosures (E and J NaN when regularity is not
 * proved, everything NaN when J^-1 is defined nowhere). */
static int accuracy_pair(const acc_ctx *c, const iv *A, unsigned dom, const double *Cc, const iv *Mc, const iv *Zc,
                         int *paper, int *certified, iv *E, iv *U, iv *J)
{
    const int n = c->na;
    const iv none = iv_make(NAN, NAN);
    if (dom & IV_UNDEFINED) {
        for (int k = 0; k < n; k++) E[k] = none;
        for (int i = 0; i < n; i++) U[i] = none;
        for (int k = 0; k < n * n; k++) J[k] = none;
        *paper = *certified = IV_VIOLATED;
        return 0;
    }
    /* the paper's test */
    int low = 0, high = 1;
    for (int i = 0; i < n; i++) {
        double lo = 0.0, hi = 0.0;
        for (int k = 0; k < n; k++) {
            lo = acc_add_dn(lo, iv_mul_dn(acc_mig(A[i * n + k]), c->dx_lo[k]));
            hi = hi + iv_mul_up(acc_mag(A[i * n + k]), c->dx_hi[k]);
        }
        U[i] = iv_make(lo, hi);
        if (hi < c->dr_lo[i]) low = 1;
        if (!(lo >= c->dr_hi[i])) high = 0;
    }
    *paper = low ? IV_VIOLATED : ((high && dom == 0u) ? IV_SATISFIED : IV_UNDECIDED);
    /* the certified test */
    double C[n * n];
    iv M[n * n];
    int sign = 0, ok = Cc ? 1 : acc_approx_inverse(n, A, C);
    if (ok) {
        if (Cc)
            for (int k = 0; k < n * n; k++) C[k] = Cc[k];
        acc_precondition(n, C, A, M);
        /* both contain C A' for every A' = J^-1(p) of the pair: their intersection too */
        if (Mc)
            for (int k = 0; k < n * n; k++) {
                const iv t = acc_meet(M[k], Mc[k]);
                if (t.lo <= t.hi) M[k] = t; /* else (not expected: NaN) keep C A */
            }
        iv M0[n * n], JK[n * n];
        for (int k = 0; k < n * n; k++) { J[k] = iv_make(C[k], C[k]); M0[k] = M[k]; }
        ok = acc_gauss(n, M, J, n, &sign);
        if (Zc && acc_krawczyk(n, C, M0, Zc, JK)) {
            /* two enclosures of J(p) for every p: intersect them */
            for (int k = 0; k < n * n; k++) J[k] = ok ? acc_meet(J[k], JK[k]) : JK[k];
            ok = 1;
        }
    }
    if (!ok) {
        for (int k = 0; k < n; k++) E[k] = none;
        for (int k = 0; k < n * n; k++) J[k] = none;
        *certified = IV_UNDECIDED;
        return 0;
    }
    int violated = 0, satisfied = 1;
    for (int k = 0; k < n; k++) {
        double lo = 0.0, hi = 0.0;
        for (int i = 0; i < n; i++) {
            lo = acc_add_dn(lo, iv_mul_dn(acc_mig(J[k * n + i]), c->dr_lo[i]));
            hi = hi + iv_mul_up(acc_mag(J[k * n + i]), c->dr_hi[i]);
        }
        E[k] = iv_make(lo, hi);
        if (lo > c->dx_hi[k]) violated = 1;
        if (!(hi <= c->dx_lo[k])) satisfied = 0;
    }
    *certified = violated ? IV_VIOLATED : ((satisfied && dom == 0u) ? IV_SATISFIED : IV_UNDECIDED);
    return dom == 0u;
}

/* A singular configuration for every design of the box: J^-1 is defined and continuous on the whole
 * pair (no domain flag), and det J^-1 has one proved sign for all designs at one pose of the box and
 * the other sign at another (poses: the lower corner, the midpoint, the upper corner; the segment
 * joining two of them lies in the box): then for every design, det J^-1 vanishes on that segment.
 * The signs are those of det(C A) for one preconditioner C at all three poses (sign det C cancels). */
static int acc_singular(const acc_ctx *c, const iv *P, const iv *Q, const iv *DT, const unsigned *DF)
{
    const ivd_accuracy_spec *s = c->s;
    const int n = c->na, nq = c->nq;
    iv Qs[3 * IVD_MAX1(nq)], PT[IVD_MAX1(s->jinv.npt)], A[3][n * n];
    unsigned PF[IVD_MAX1(s->jinv.npf)], dom = 0u;
    double C[n * n];
    int degenerate = 1, have_c = 0, pos = 0, neg = 0;
    for (int k = 0; k < nq; k++) {
        Qs[k] = iv_make(Q[k].lo, Q[k].lo);
        const double m = 0.5 * Q[k].lo + 0.5 * Q[k].hi; /* in [lo, hi] in any rounding */
        Qs[nq + k] = iv_make(m, m);
        Qs[2 * nq + k] = iv_make(Q[k].hi, Q[k].hi);
        if (Q[k].lo != Q[k].hi) degenerate = 0;
    }
    if (degenerate) return 0;
    for (int t = 0; t < 3; t++) {
        s->jinv.pose(Qs + t * nq, PT, PF);
        s->jinv.pair(P, Qs + t * nq, DT, DF, PT, PF, A[t], &dom);
        if (dom != 0u) return 0;
        if (!have_c) have_c = acc_approx_inverse(n, A[t], C);
    }
    if (!have_c) return 0;
    for (int t = 0; t < 3; t++) {
        const int sign = acc_det_sign(n, C, A[t]);
        pos |= sign > 0;
        neg |= sign < 0;
    }
    return pos && neg;
}

/* E[k], the enclosure of the pose error e_k over a pair, where a witness proved e_k >= bound at every point
 * of it: its lower end raised to the bound (an enclosure left undefined, J not enclosed: [bound, +inf]). */
static void acc_error_at_least(iv *E, int k, double bound)
{
    if (!(E[k].lo <= E[k].hi)) E[k] = iv_make(bound, INFINITY);
    else if (E[k].lo < bound) E[k].lo = bound <= E[k].hi ? bound : E[k].hi;
}

/* The tests on one (design box P, pose box Q) pair: the natural enclosure of J^-1 (DT, DF: the design part
 * of P; PT, PF: the pose part of Q), then, where the certified test is undecided and J^-1 is defined and
 * continuous on the pair, the centred forms (acc_centred; SD is their design side of P, computed here
 * unless *sd_ready). Results as accuracy_pair (re: 1 when J^-1 is proved regular on the pair); score[j] (np)
 * is the split score of design parameter j (0 when the centred forms were not used). */
static void acc_test(acc_ctx *c, const iv *P, const iv *DT, const unsigned *DF, const iv *Q, const iv *PT,
                     const unsigned *PF, acc_side *SD, int *sd_ready, iv *A, unsigned *dom, int *pa, int *ce,
                     int *re, iv *E, iv *U, iv *J, double *score, double *delta)
{
    const int n = c->na;
    for (int k = 0; k < c->np; k++) score[k] = 0.0;
    *delta = INFINITY;
    c->s->jinv.pair(P, Q, DT, DF, PT, PF, A, dom);
    *re = accuracy_pair(c, A, *dom, NULL, NULL, NULL, pa, ce, E, U, J) ? IV_SATISFIED : IV_UNDECIDED;
    if (*ce != IV_UNDECIDED || *dom != 0u) return;
    /* undecided by the natural enclosure: again with the centred forms (A is tightened) */
    double C[n * n];
    iv Mc[n * n], Z[n * n], E2[n], U2[n], J2[n * n];
    int pa2 = 0, ce2 = 0;
    if (!*sd_ready) {
        acc_design_side_of(c, P, SD);
        *sd_ready = 1;
    }
    const acc_side *SQ = acc_pose_lookup(c, Q);
    int witness = 0, kw = 0;
    double bound = 0.0;
    if (!acc_centred(c, P, Q, SD, SQ, A, C, Mc, Z, score, delta, &witness, &kw, &bound)) {
        if (acc_error_witness(c, P, Q, A, &kw, &bound)) {
            *ce = IV_VIOLATED;
            acc_error_at_least(E, kw, bound);
        }
        return;
    }
    const int re2 = accuracy_pair(c, A, *dom, C, Mc, Z, &pa2, &ce2, E2, U2, J2);
    if (re2 || *re != IV_SATISFIED) { /* keep one consistent set of results */
        *re = re2 ? IV_SATISFIED : IV_UNDECIDED;
        *pa = pa2;
        *ce = ce2;
        for (int k = 0; k < n; k++) E[k] = E2[k];
        for (int k = 0; k < n; k++) U[k] = U2[k];
        for (int k = 0; k < n * n; k++) J[k] = J2[k];
    }
    if (*ce == IV_UNDECIDED && witness) {
        *ce = IV_VIOLATED;
        acc_error_at_least(E, kw, bound);
    }
}

/* The certified test at the midpoint of the design box P (a point, with the pose box Q): 1 when the midpoint
 * design meets the requirement at every pose of Q, -1 when it fails it at some pose of Q, 0 otherwise. */
static int acc_at_midpoint(acc_ctx *c, const iv *P, const iv *Q, const iv *PT, const unsigned *PF)
{
    const ivd_accuracy_spec *s = c->s;
    const int n = c->na;
    iv M[IVD_MAX1(c->np)], DT[IVD_MAX1(s->jinv.ndt)], A[n * n], E[n], U[n], J[n * n];
    unsigned DF[IVD_MAX1(s->jinv.ndf)], dom = 0u;
    double score[IVD_MAX1(c->np)], delta = 0.0;
    int pa = 0, ce = 0, re = 0, sd_ready = 0;
    ACC_DESIGN_SIDE(c, SD);
    for (int k = 0; k < c->np; k++) {
        const double m = 0.5 * P[k].lo + 0.5 * P[k].hi; /* in [lo, hi] in any rounding */
        M[k] = iv_make(m, m);
    }
    s->jinv.design(M, DT, DF);
    acc_test(c, M, DT, DF, Q, PT, PF, &SD, &sd_ready, A, &dom, &pa, &ce, &re, E, U, J, score, &delta);
    return ce;
}

/* The depth of the cuts (the spec's, unless -DACC_SPLIT_DEPTH=6 in --cflags says otherwise), and the largest
 * measure acc_radius of the whole box's |C dJ^-1/dv_j dx_j| for which the batch cuts (larger boxes are left
 * to the solver: cuts there rarely decide). The cflags are part of the cache key of the fixed C. */
static int acc_split_depth(const ivd_accuracy_spec *s)
{
#ifdef ACC_SPLIT_DEPTH
    (void)s;
    return ACC_SPLIT_DEPTH;
#else
    return s->split_depth;
#endif
}
#ifndef ACC_SPLIT_DELTA
#define ACC_SPLIT_DELTA 2.0
#endif

/* The certified test on a pair left undecided, by cutting the design box P into parts (in two along the
 * design parameter of largest split score, recursively, at most acc_split_depth times on each path): 1 when
 * every part is proved satisfied (so every design of P is), -1 when every part is proved violated (every
 * design of every part violates the requirement at some pose of Q), 0 otherwise. Stops at the first part
 * that makes both impossible (a part left undecided at the last depth, or parts proved each way; the
 * certified test at a part's midpoint design tells which of the two that part still allows). When every
 * part was proved regular, *regular is 1 and E and J receive the hulls of the parts' enclosures (over the
 * whole pair); otherwise they are left as they are. */
static int acc_split(acc_ctx *c, const iv *P, const double *score, const iv *Q, const iv *PT, const unsigned *PF,
                     int *regular, iv *E, iv *J)
{
    const ivd_accuracy_spec *s = c->s;
    const int n = c->na, np = c->np, np1 = IVD_MAX1(c->np), max_depth = acc_split_depth(s);
    /* the stack: each entry a box (np intervals), its scores (np) and its depth */
    iv stack_box[(max_depth + 1) * np1];
    double stack_score[(max_depth + 1) * np1];
    int stack_depth[max_depth + 1];
    iv EH[n], JH[n * n];
    int top = 1, can_hold = 1, can_fail = 1, all_regular = 1, first = 1;
    for (int k = 0; k < np; k++) { stack_box[k] = P[k]; stack_score[k] = score[k]; }
    stack_depth[0] = 0;
    while (top > 0) {
        top--;
        iv B[np1];
        double sc[np1];
        const int depth = stack_depth[top];
        for (int k = 0; k < np; k++) { B[k] = stack_box[top * np1 + k]; sc[k] = stack_score[top * np1 + k]; }
        /* the midpoint first (cheap): it may already rule out both verdicts */
        const int mid = acc_at_midpoint(c, B, Q, PT, PF);
        if (mid == IV_VIOLATED) can_hold = 0;
        if (mid == IV_SATISFIED) can_fail = 0;
        if (!can_hold && !can_fail) return IV_UNDECIDED;
        int ce = IV_UNDECIDED;
        if (depth > 0) { /* the whole box (depth 0) was tested by the caller */
            iv DT[IVD_MAX1(s->jinv.ndt)], A[n * n], E2[n], U2[n], J2[n * n];
            unsigned DF[IVD_MAX1(s->jinv.ndf)], dom = 0u;
            double sc2[np1], delta = 0.0;
            int pa = 0, re = 0, sd_ready = 0, any = 0;
            ACC_DESIGN_SIDE(c, SD);
            s->jinv.design(B, DT, DF);
            acc_test(c, B, DT, DF, Q, PT, PF, &SD, &sd_ready, A, &dom, &pa, &ce, &re, E2, U2, J2, sc2, &delta);
            if (re == IV_SATISFIED) {
                for (int k = 0; k < n; k++)
                    EH[k] = first ? E2[k] : iv_make(iv_fmin(EH[k].lo, E2[k].lo), iv_fmax(EH[k].hi, E2[k].hi));
                for (int k = 0; k < n * n; k++)
                    JH[k] = first ? J2[k] : iv_make(iv_fmin(JH[k].lo, J2[k].lo), iv_fmax(JH[k].hi, J2[k].hi));
                first = 0;
            } else {
                all_regular = 0;
            }
            for (int k = 0; k < np; k++) any |= sc2[k] > 0.0;
            if (any) /* else (no centred form on this part) the parent's scores */
                for (int k = 0; k < np; k++) sc[k] = sc2[k];
        }
        if (ce == IV_SATISFIED) can_fail = 0;
        else if (ce == IV_VIOLATED) can_hold = 0;
        else {
            int axis = -1;
            for (int k = 0; k < np; k++)
                if (B[k].lo < B[k].hi && sc[k] > 0.0 && (axis < 0 || sc[k] > sc[axis])) axis = k;
            if (depth >= max_depth || axis < 0) return IV_UNDECIDED;
            const double m = 0.5 * B[axis].lo + 0.5 * B[axis].hi;
            for (int h = 0; h < 2; h++) {
                for (int k = 0; k < np; k++) { stack_box[top * np1 + k] = B[k]; stack_score[top * np1 + k] = sc[k]; }
                stack_score[top * np1 + axis] = 0.5 * sc[axis];
                if (h == 0) stack_box[top * np1 + axis].hi = m;
                else stack_box[top * np1 + axis].lo = m;
                stack_depth[top] = depth + 1;
                top++;
            }
        }
        if (!can_hold && !can_fail) return IV_UNDECIDED;
    }
    if (all_regular && !first) {
        *regular = IV_SATISFIED;
        for (int k = 0; k < n; k++) E[k] = EH[k];
        for (int k = 0; k < n * n; k++) J[k] = JH[k];
    }
    return can_hold ? IV_SATISFIED : IV_VIOLATED;
}

/* ---- results reused within a batch ------------------------------------------------------------------- */

/* Results already computed in this batch, by pose box index and the bounds of the design parameters J^-1
 * reads (design_read): pairs that differ only in the others get the same results (every function above
 * reads only those), so only the statuses are kept, and only when no enclosure is asked for. An entry's
 * key is 2 np doubles at key + 2 np * slot. */
typedef struct {
    double *key;
    size_t *q;
    int8_t *status;     /* 3 per slot */
    unsigned char *used;
    size_t mask;
    int np;
} acc_memo;

static uint64_t acc_memo_hash(const double *key, int np, size_t q)
{
    uint64_t h = 0x9e3779b97f4a7c15ULL ^ (uint64_t)q;
    for (int k = 0; k < 2 * np; k++) {
        uint64_t b;
        memcpy(&b, &key[k], sizeof b);
        h = (h ^ b) * 0xff51afd7ed558ccdULL;
        h ^= h >> 32;
    }
    return h;
}

static void acc_memo_key(const acc_ctx *c, const iv *P, double *key)
{
    for (int k = 0; k < c->np; k++) {
        key[2 * k] = c->s->design_read[k] ? P[k].lo : 0.0;
        key[2 * k + 1] = c->s->design_read[k] ? P[k].hi : 0.0;
    }
}

/* The slot for (key, q): a used one holding the results, or the free one to fill; -1 without a table. */
static long acc_memo_find(const acc_memo *memo, const double *key, size_t q)
{
    if (!memo->used) return -1;
    const size_t width = 2 * (size_t)IVD_MAX1(memo->np);
    size_t at = (size_t)acc_memo_hash(key, memo->np, q) & memo->mask;
    for (;;) {
        if (!memo->used[at]) return (long)at;
        if (memo->q[at] == q && memcmp(memo->key + at * width, key, width * sizeof *key) == 0) return (long)at;
        at = (at + 1) & memo->mask;
    }
}

/* ---- the batch ------------------------------------------------------------------------------------------ */

static __attribute__((noinline)) void accuracy_batch(acc_ctx *c, size_t n,
              const double *plo, const double *phi, size_t np,
              const double *qlo, const double *qhi, size_t nq,
              const int64_t *pidx, const int64_t *qidx,
              int8_t *paper, int8_t *certified, int8_t *regular,
              double *elo, double *ehi, double *ulo, double *uhi,
              double *alo, double *ahi, double *jlo, double *jhi)
{
    const ivd_accuracy_spec *s = c->s;
    const int na = c->na, NP = c->np, NQ = c->nq;
    iv P[IVD_MAX1(NP)], Q[IVD_MAX1(NQ)], DT[IVD_MAX1(s->jinv.ndt)], PT[IVD_MAX1(s->jinv.npt)];
    unsigned DF[IVD_MAX1(s->jinv.ndf)], PF[IVD_MAX1(s->jinv.npf)];
    size_t last = (size_t)-1, last_q = (size_t)-1;
    ACC_DESIGN_SIDE(c, SD); /* the centred forms' design side of P, once per design box */
    int sd_ready = 0;
    const size_t width = 2 * (size_t)IVD_MAX1(NP);
    acc_memo memo = { NULL, NULL, NULL, NULL, 0, NP };
    if (!(elo || ehi || ulo || uhi || alo || ahi || jlo || jhi) && n > 1) {
        size_t size = 2;
        while (size < 2 * n) size *= 2;   /* at most half full: the probes end */
        memo.key = malloc(size * width * sizeof *memo.key);
        memo.q = malloc(size * sizeof *memo.q);
        memo.status = malloc(3 * size);
        memo.used = calloc(size, 1);
        memo.mask = size - 1;
        if (!(memo.key && memo.q && memo.status && memo.used)) {  /* no table: every pair is computed */
            free(memo.key); free(memo.q); free(memo.status); free(memo.used);
            memo.used = NULL;
        }
    }
    for (size_t i = 0; i < n; i++) {
        const size_t ip = pidx ? (size_t)pidx[i] : i;
        const size_t iq = qidx ? (size_t)qidx[i] : i;
        iv A[na * na], E[na], U[na], J[na * na];
        double score[IVD_MAX1(NP)], delta = 0.0;
        unsigned dom = 0u;
        int pa = 0, ce = 0, re = 0;
        if (ip != last) {
            for (int k = 0; k < NP; k++) P[k] = iv_make(plo[k * np + ip], phi[k * np + ip]);
            s->jinv.design(P, DT, DF);
            last = ip;
            sd_ready = 0;
        }
        if (iq != last_q) {
            for (int k = 0; k < NQ; k++) Q[k] = iv_make(qlo[k * nq + iq], qhi[k * nq + iq]);
            s->jinv.pose(Q, PT, PF);
            last_q = iq;
        }
        double key[width];
        acc_memo_key(c, P, key);
        const long seen = acc_memo_find(&memo, key, iq);
        if (seen >= 0 && memo.used[seen]) {
            if (paper) paper[i] = memo.status[3 * seen];
            if (certified) certified[i] = memo.status[3 * seen + 1];
            if (regular) regular[i] = memo.status[3 * seen + 2];
            continue;
        }
        acc_test(c, P, DT, DF, Q, PT, PF, &SD, &sd_ready, A, &dom, &pa, &ce, &re, E, U, J, score, &delta);
        if (acc_split_depth(s) > 0 && ce == IV_UNDECIDED && dom == 0u && delta <= ACC_SPLIT_DELTA)
            ce = acc_split(c, P, score, Q, PT, PF, &re, E, J);
        if (re != IV_SATISFIED && dom == 0u && acc_singular(c, P, Q, DT, DF)) re = IV_VIOLATED;
        if (paper) paper[i] = (int8_t)pa;
        if (certified) certified[i] = (int8_t)ce;
        if (regular) regular[i] = (int8_t)re;
        if (seen >= 0) {
            memcpy(memo.key + (size_t)seen * width, key, width * sizeof *key);
            memo.q[seen] = iq;
            memo.status[3 * seen] = (int8_t)pa;
            memo.status[3 * seen + 1] = (int8_t)ce;
            memo.status[3 * seen + 2] = (int8_t)re;
            memo.used[seen] = 1;
        }
        for (int k = 0; k < na; k++) {
            if (elo) elo[k * n + i] = E[k].lo;
            if (ehi) ehi[k * n + i] = E[k].hi;
        }
        for (int k = 0; k < na; k++) {
            if (ulo) ulo[k * n + i] = U[k].lo;
            if (uhi) uhi[k * n + i] = U[k].hi;
        }
        for (int k = 0; k < na * na; k++) {
            const int undefined = (dom & IV_UNDEFINED) != 0u;
            if (alo) alo[k * n + i] = undefined ? NAN : A[k].lo;
            if (ahi) ahi[k * n + i] = undefined ? NAN : A[k].hi;
            if (jlo) jlo[k * n + i] = J[k].lo;
            if (jhi) jhi[k * n + i] = J[k].hi;
        }
    }
    free(memo.key);
    free(memo.q);
    free(memo.status);
    free(memo.used);
}

void ivd_accuracy_run(const ivd_accuracy_spec *s, size_t n,
                      const double *plo, const double *phi, size_t np,
                      const double *qlo, const double *qhi, size_t nq,
                      const int64_t *pidx, const int64_t *qidx,
                      const double *dx_lo, const double *dx_hi, const double *drho_lo, const double *drho_hi,
                      int8_t *paper, int8_t *certified, int8_t *regular,
                      double *elo, double *ehi, double *ulo, double *uhi,
                      double *alo, double *ahi, double *jlo, double *jhi)
{
    acc_ctx c;
    const int ng = IVD_MAX1(s->n_gradients);
    int offsets[4 * ng];
    c.s = s;
    c.na = s->na;
    c.np = s->np;
    c.nq = s->nq;
    c.goff[0] = offsets; c.goff[1] = offsets + ng; c.gfoff[0] = offsets + 2 * ng; c.gfoff[1] = offsets + 3 * ng;
    c.dx_lo = dx_lo; c.dx_hi = dx_hi; c.dr_lo = drho_lo; c.dr_hi = drho_hi;
    acc_side_sizes(&c);
    c.n_pose = c.next_pose = 0;
    c.pose_iv = malloc(ACC_POSE_CACHE * c.side_iv[1] * sizeof *c.pose_iv);
    c.pose_flags = malloc(ACC_POSE_CACHE * c.side_flags[1] * sizeof *c.pose_flags);
    if (!c.pose_iv || !c.pose_flags) {   /* out of memory: nothing is proved */
        for (size_t i = 0; i < n; i++) {
            if (paper) paper[i] = IV_UNDECIDED;
            if (certified) certified[i] = IV_UNDECIDED;
            if (regular) regular[i] = IV_UNDECIDED;
        }
        free(c.pose_iv);
        free(c.pose_flags);
        return;
    }
    for (int k = 0; k < ACC_POSE_CACHE; k++)
        acc_side_at(&c, 1, &c.pose[k], c.pose_iv + k * c.side_iv[1], c.pose_flags + k * c.side_flags[1]);
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    accuracy_batch(&c, n, plo, phi, np, qlo, qhi, nq, pidx, qidx, paper, certified, regular, elo, ehi, ulo, uhi,
                   alo, ahi, jlo, jhi);
    iv_leave(saved);
    free(c.pose_iv);
    free(c.pose_flags);
}
