/* backward_harness.c: batch entry points over the backward operators of ivcontract.h and a few forward
 * primitives of ivruntime.h, for tests/test_backward.py (loaded with cffi in ABI mode).
 *
 * Intervals travel as arrays of n (lo, hi) pairs of doubles. Each entry point switches to upward
 * rounding with iv_enter / iv_leave around one batch, as the generated modules do; the work itself is
 * done by a separate non-inlined function that reads its inputs from memory and writes its results to
 * memory (see ivruntime.h). Linked with prims.c, for the out-of-line sine and cosine (bh_cold_sincos).
 *
 * Built with -DBH_POISON (a second build of the tests), every forward operation that the backward
 * operators call (an interval one of ivruntime.h, a directed scalar one, the C library's pow) goes through
 * a counter, and the call numbered bh_poison(at, how) returns NaN in its lower bound (how 1), its upper
 * bound (2) or both (3): a NaN produced inside an operator, which no valid interval produces today. */
#include "ivruntime.h"

#ifdef BH_POISON
static long bh_calls, bh_at = -1;
static int bh_how;

/* The next forward result: NaN where bh_poison asked for it. */
static iv bh_pv(iv r)
{
    if (bh_calls++ == bh_at) {
        if (bh_how & 1) r.lo = NAN;
        if (bh_how & 2) r.hi = NAN;
    }
    return r;
}

static double bh_pd(double r) { return bh_calls++ == bh_at ? NAN : r; }

/* The forward call number `at` of the next operator run returns NaN (at < 0: none); how many calls the
 * last run made. */
void bh_poison(long at, int how) { bh_calls = 0; bh_at = at; bh_how = how; }
long bh_poison_calls(void) { return bh_calls; }

#define iv_add(...) bh_pv(iv_add(__VA_ARGS__))
#define iv_sub(...) bh_pv(iv_sub(__VA_ARGS__))
#define iv_neg(...) bh_pv(iv_neg(__VA_ARGS__))
#define iv_mul(...) bh_pv(iv_mul(__VA_ARGS__))
#define iv_div(...) bh_pv(iv_div(__VA_ARGS__))
#define iv_inv(...) bh_pv(iv_inv(__VA_ARGS__))
#define iv_sqr(...) bh_pv(iv_sqr(__VA_ARGS__))
#define iv_sqrt(...) bh_pv(iv_sqrt(__VA_ARGS__))
#define iv_powr(...) bh_pv(iv_powr(__VA_ARGS__))
#define iv_exp(...) bh_pv(iv_exp(__VA_ARGS__))
#define iv_log(...) bh_pv(iv_log(__VA_ARGS__))
#define iv_sin(...) bh_pv(iv_sin(__VA_ARGS__))
#define iv_cos(...) bh_pv(iv_cos(__VA_ARGS__))
#define iv_tan(...) bh_pv(iv_tan(__VA_ARGS__))
#define iv_asin(...) bh_pv(iv_asin(__VA_ARGS__))
#define iv_acos(...) bh_pv(iv_acos(__VA_ARGS__))
#define iv_atan(...) bh_pv(iv_atan(__VA_ARGS__))
#define iv_div_up(...) bh_pd(iv_div_up(__VA_ARGS__))
#define iv_div_dn(...) bh_pd(iv_div_dn(__VA_ARGS__))
#define iv_pow_up(...) bh_pd(iv_pow_up(__VA_ARGS__))
#define iv_pow_dn(...) bh_pd(iv_pow_dn(__VA_ARGS__))
#define iv_over_pi_up(...) bh_pd(iv_over_pi_up(__VA_ARGS__))
#define iv_over_pi_dn(...) bh_pd(iv_over_pi_dn(__VA_ARGS__))
#define iv_ceil(...) bh_pd(iv_ceil(__VA_ARGS__))
#define iv_floor(...) bh_pd(iv_floor(__VA_ARGS__))
#define pow(...) bh_pd(pow(__VA_ARGS__))
#endif

#include "ivcontract.h"

#ifdef BH_POISON /* (the harness's own forward batches are not poisoned) */
#undef iv_add
#undef iv_sub
#undef iv_neg
#undef iv_mul
#undef iv_div
#undef iv_inv
#undef iv_sqr
#undef iv_sqrt
#undef iv_powr
#undef iv_exp
#undef iv_log
#undef iv_sin
#undef iv_cos
#undef iv_tan
#undef iv_asin
#undef iv_acos
#undef iv_atan
#undef iv_div_up
#undef iv_div_dn
#undef iv_pow_up
#undef iv_pow_dn
#undef iv_over_pi_up
#undef iv_over_pi_dn
#undef iv_ceil
#undef iv_floor
#undef pow
#endif

#define IVCOLD_DEFINE /* the declarations of prims.c's copies, without renaming the inline primitives */
#include "ivcold.h"

#include <stddef.h>

/* Operators, numbered as in tests/test_backward.py (UNARY, BINARY). */
enum { U_NEG, U_INV, U_SQR, U_POWI, U_POWR, U_SQRT, U_EXP, U_LOG, U_SIN, U_COS, U_TAN, U_ASIN, U_ACOS, U_ATAN,
       U_ABS };
enum { B_ADD, B_SUB, B_MUL, B_DIV, B_MIN, B_MAX, B_ATAN2 };

static iv load(const double *a, size_t i) { return iv_make(a[2 * i], a[2 * i + 1]); }
static void save(double *a, size_t i, iv v) { a[2 * i] = v.lo; a[2 * i + 1] = v.hi; }

/* z[i] = f(x[i]) backwards: x (in and out), ok[i] the operator's result. n_pow is n for powi, e the
 * enclosure of r for powr. */
static __attribute__((noinline)) void unary_batch(int op, size_t n, const double *z, double *x, int *ok, int n_pow,
                                                  const double *e)
{
    const iv ee = iv_make(e[0], e[1]);
    for (size_t i = 0; i < n; i++) {
        const iv zi = load(z, i);
        iv xi = load(x, i);
        int r = 1;
        switch (op) {
        case U_NEG: r = ivb_neg(zi, &xi); break;
        case U_INV: r = ivb_inv(zi, &xi); break;
        case U_SQR: r = ivb_sqr(zi, &xi); break;
        case U_POWI: r = ivb_powi(zi, &xi, n_pow); break;
        case U_POWR: r = ivb_powr(zi, &xi, ee); break;
        case U_SQRT: r = ivb_sqrt(zi, &xi); break;
        case U_EXP: r = ivb_exp(zi, &xi); break;
        case U_LOG: r = ivb_log(zi, &xi); break;
        case U_SIN: r = ivb_sin(zi, &xi); break;
        case U_COS: r = ivb_cos(zi, &xi); break;
        case U_TAN: r = ivb_tan(zi, &xi); break;
        case U_ASIN: r = ivb_asin(zi, &xi); break;
        case U_ACOS: r = ivb_acos(zi, &xi); break;
        case U_ATAN: r = ivb_atan(zi, &xi); break;
        case U_ABS: r = ivb_abs(zi, &xi); break;
        default: r = -1; break;
        }
        save(x, i, xi);
        ok[i] = r;
    }
}

void bh_unary(int op, size_t n, const double *z, double *x, int *ok, int n_pow, const double *e)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    unary_batch(op, n, z, x, ok, n_pow, e);
    iv_leave(saved);
}

/* z[i] = f(x[i], y[i]) backwards (atan2: z = atan2(y, x)). */
static __attribute__((noinline)) void binary_batch(int op, size_t n, const double *z, double *x, double *y, int *ok)
{
    for (size_t i = 0; i < n; i++) {
        const iv zi = load(z, i);
        iv xi = load(x, i), yi = load(y, i);
        int r = 1;
        switch (op) {
        case B_ADD: r = ivb_add(zi, &xi, &yi); break;
        case B_SUB: r = ivb_sub(zi, &xi, &yi); break;
        case B_MUL: r = ivb_mul(zi, &xi, &yi); break;
        case B_DIV: r = ivb_div(zi, &xi, &yi); break;
        case B_MIN: r = ivb_min(zi, &xi, &yi); break;
        case B_MAX: r = ivb_max(zi, &xi, &yi); break;
        case B_ATAN2: r = ivb_atan2(zi, &yi, &xi); break;
        default: r = -1; break;
        }
        save(x, i, xi);
        save(y, i, yi);
        ok[i] = r;
    }
}

void bh_binary(int op, size_t n, const double *z, double *x, double *y, int *ok)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    binary_batch(op, n, z, x, y, ok);
    iv_leave(saved);
}

/* s[i] = sin(x[i]) and c[i] = cos(x[i]) backwards; and x := x meet y. */
static __attribute__((noinline)) void sincos_batch(size_t n, const double *s, const double *c, double *x, int *ok)
{
    for (size_t i = 0; i < n; i++) {
        iv xi = load(x, i);
        ok[i] = ivb_sincos(load(s, i), load(c, i), &xi);
        save(x, i, xi);
    }
}

void bh_sincos(size_t n, const double *s, const double *c, double *x, int *ok)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    sincos_batch(n, s, c, x, ok);
    iv_leave(saved);
}

static __attribute__((noinline)) void meet_batch(size_t n, double *x, const double *y, int *ok)
{
    for (size_t i = 0; i < n; i++) {
        iv xi = load(x, i);
        ok[i] = ivb_meet(&xi, load(y, i));
        save(x, i, xi);
    }
}

void bh_meet(size_t n, double *x, const double *y, int *ok)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    meet_batch(n, x, y, ok);
    iv_leave(saved);
}

/* Forward images, for the tests' targets Z = f(sub-box): z[i] = f(x[i]) (dom[i] its domain flags). */
static __attribute__((noinline)) void forward_unary_batch(int op, size_t n, const double *x, double *z, unsigned *dom,
                                                          int n_pow, const double *e)
{
    const iv ee = iv_make(e[0], e[1]);
    for (size_t i = 0; i < n; i++) {
        const iv xi = load(x, i);
        unsigned d = 0u;
        iv r = iv_entire();
        switch (op) {
        case U_NEG: r = iv_neg(xi); break;
        case U_INV: r = iv_inv(xi, &d); break;
        case U_SQR: r = iv_sqr(xi); break;
        case U_POWI: r = iv_powi(xi, n_pow); break;
        case U_POWR: r = iv_powr(xi, ee, &d); break;
        case U_SQRT: r = iv_sqrt(xi, &d); break;
        case U_EXP: r = iv_exp(xi); break;
        case U_LOG: r = iv_log(xi, &d); break;
        case U_SIN: r = iv_sin(xi); break;
        case U_COS: r = iv_cos(xi); break;
        case U_TAN: r = iv_tan(xi, &d); break;
        case U_ASIN: r = iv_asin(xi, &d); break;
        case U_ACOS: r = iv_acos(xi, &d); break;
        case U_ATAN: r = iv_atan(xi); break;
        case U_ABS: r = iv_abs(xi); break;
        default: d = ~0u; break;
        }
        save(z, i, r);
        dom[i] = d;
    }
}

void bh_forward_unary(int op, size_t n, const double *x, double *z, unsigned *dom, int n_pow, const double *e)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    forward_unary_batch(op, n, x, z, dom, n_pow, e);
    iv_leave(saved);
}

static __attribute__((noinline)) void forward_binary_batch(int op, size_t n, const double *x, const double *y,
                                                           double *z, unsigned *dom)
{
    for (size_t i = 0; i < n; i++) {
        const iv xi = load(x, i), yi = load(y, i);
        unsigned d = 0u;
        iv r = iv_entire();
        switch (op) {
        case B_ADD: r = iv_add(xi, yi); break;
        case B_SUB: r = iv_sub(xi, yi); break;
        case B_MUL: r = iv_mul(xi, yi); break;
        case B_DIV: r = iv_div(xi, yi, &d); break;
        case B_MIN: r = iv_min(xi, yi); break;
        case B_MAX: r = iv_max(xi, yi); break;
        case B_ATAN2: r = iv_atan2(yi, xi, &d); break;
        default: d = ~0u; break;
        }
        save(z, i, r);
        dom[i] = d;
    }
}

void bh_forward_binary(int op, size_t n, const double *x, const double *y, double *z, unsigned *dom)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    forward_binary_batch(op, n, x, y, z, dom);
    iv_leave(saved);
}

/* pt_atan2 in round to nearest, as the modules' point evaluation runs. */
static __attribute__((noinline)) void pt_atan2_batch(size_t n, const double *y, const double *x, double *out)
{
    for (size_t i = 0; i < n; i++) out[i] = pt_atan2(y[i], x[i]);
}

void bh_pt_atan2(size_t n, const double *y, const double *x, double *out)
{
    const iv_fpstate saved = iv_enter(FE_TONEAREST);
    pt_atan2_batch(n, y, x, out);
    iv_leave(saved);
}

/* sin and cos of each x[i] by prims.c's copy, which remembers its recent arguments (ivcold.h). */
static __attribute__((noinline)) void cold_sincos_batch(size_t n, const double *x, double *s, double *c)
{
    for (size_t i = 0; i < n; i++) {
        iv si, ci;
        ivx_sincos(load(x, i), &si, &ci);
        save(s, i, si);
        save(c, i, ci);
    }
}

void bh_cold_sincos(size_t n, const double *x, double *s, double *c)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    cold_sincos_batch(n, x, s, c);
    iv_leave(saved);
}
