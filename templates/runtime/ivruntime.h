/* ivruntime.h: the interval runtime of ivdesign, shared by every generated module and by the fixed C
 * (plain C: the same for every architecture; compiled with the interval flags of generator/build/toolchain.py).
 *
 * An interval is a pair of doubles [lo, hi] with lo <= hi, lo < +inf and hi > -inf; it stands for the
 * closed set of reals between its bounds (infinite bounds mean unbounded). Every function returns an
 * interval that contains the exact range of the operation over its arguments, despite round-off:
 *
 *  - Rounding. The caller switches the FPU to upward rounding (FE_UPWARD) once per batch (ivd_eval in
 *    the module does). An upper bound is then an operation done directly; a lower bound is the negation
 *    of an upper bound of the negated quantity: RD(a + b) = -RU((-a) + (-b)). The module is compiled
 *    with -frounding-math -fno-fast-math -ffp-contract=off, so the compiler keeps these as written.
 *  - Elementary functions (exp, log, sin, cos, tan, asin, acos, atan, pow) come from the C library. Their
 *    results are widened by IV_REL relative and IV_ABS absolute (IV_LIBM_ULPS units in the last place),
 *    which bounds their error by a wide margin (glibc documents at most a few ulps, in every rounding
 *    mode), then clamped to the function's range. sqrt is correctly rounded (IEEE 754).
 *  - sin, cos and tan locate their extrema and poles k*pi/2 with rigorous bounds on pi; arguments beyond
 *    +-IV_TRIG_LIMIT give [-1, 1] (sin, cos) or the whole line (tan).
 *  - Domains. Functions defined on part of the line (sqrt, log, asin, acos, tan, 1/x, x/y, x^r) take a
 *    flag: IV_MAYBE_UNDEFINED when the argument is partly outside the domain (the result then encloses
 *    the function over the part inside), IV_UNDEFINED when it is wholly outside. A division by an
 *    interval containing 0 gives the whole line (or a half line when 0 is an end point).
 *  - No NaN is produced from valid intervals: 0 * inf counts as 0, as in IEEE 1788.
 */
#ifndef IVRUNTIME_H
#define IVRUNTIME_H

#include <fenv.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#if defined(__x86_64__) || defined(__SSE2__)
#include <xmmintrin.h>
#endif

typedef struct { double lo, hi; } iv;

/* Every primitive is inlined: a call per operation would cost more than the operation. */
#if defined(__GNUC__)
#define IV_INLINE static inline __attribute__((always_inline))
#define IV_UNLIKELY(c) __builtin_expect(!!(c), 0)
#else
#define IV_INLINE static inline
#define IV_UNLIKELY(c) (c)
#endif

#define IV_MAYBE_UNDEFINED 1u
#define IV_UNDEFINED 2u

#define IV_LIBM_ULPS 8
#define IV_REL 0x1p-49   /* IV_LIBM_ULPS ulps, relative: ulp(y) <= |y| * 2^-52 */
#define IV_ABS 0x1p-1060   /* absolute margin for results in the subnormal range */
#define IV_TRIG_LIMIT 0x1p40

/* Enclosures of pi, pi/2 and 1/pi (lo < value < hi). */
#define IV_PI_LO 0x1.921fb54442d18p+1
#define IV_PI_HI 0x1.921fb54442d19p+1
#define IV_HALF_PI_HI 0x1.921fb54442d19p+0
#define IV_INV_PI_LO 0x1.45f306dc9c882p-2
#define IV_INV_PI_HI 0x1.45f306dc9c883p-2

IV_INLINE iv iv_make(double lo, double hi) { iv r; r.lo = lo; r.hi = hi; return r; }
IV_INLINE iv iv_entire(void) { return iv_make(-INFINITY, INFINITY); }
IV_INLINE double iv_fmax(double a, double b) { return a > b ? a : b; }
IV_INLINE double iv_fmin(double a, double b) { return a < b ? a : b; }

/* Products rounded up / down; 0 * inf is 0 (the only NaN a product of valid bounds can give). */
IV_INLINE double iv_mul_up(double a, double b) { double p = a * b; return p == p ? p : 0.0; }
IV_INLINE double iv_mul_dn(double a, double b) { double p = (-a) * b; return p == p ? -p : 0.0; }
IV_INLINE double iv_div_up(double a, double b) { return a / b; }
IV_INLINE double iv_div_dn(double a, double b) { return -((-a) / b); }

/* The double just below s, for 0 < s (a bit step: exact). */
IV_INLINE double iv_pred_pos(double s)
{
    uint64_t bits;
    memcpy(&bits, &s, sizeof bits);
    bits -= 1;
    memcpy(&s, &bits, sizeof s);
    return s;
}

/* Bounds of f(x) from y = the C library's f(x), whose error is at most IV_LIBM_ULPS ulps. */
IV_INLINE double iv_libm_lo(double y)
{
    if (y == INFINITY) return 0x1.ffffffffffff7p+1023; /* DBL_MAX minus IV_LIBM_ULPS ulps */
    return -((-y) + (fabs(y) * IV_REL + IV_ABS));
}
IV_INLINE double iv_libm_hi(double y)
{
    if (y == -INFINITY) return -DBL_MAX;
    return y + (fabs(y) * IV_REL + IV_ABS);
}

/* ---- arithmetic ---------------------------------------------------------------------------- */
IV_INLINE iv iv_neg(iv x) { return iv_make(-x.hi, -x.lo); }
IV_INLINE iv iv_add(iv x, iv y) { return iv_make(-((-x.lo) - y.lo), x.hi + y.hi); }
IV_INLINE iv iv_sub(iv x, iv y) { return iv_make(-(y.hi - x.lo), x.hi - y.lo); }

/* The case analysis of IEEE 1788 (used when some bound is infinite: 0 * inf counts as 0). */
static iv iv_mul_cases(iv x, iv y)
{
    double a = x.lo, b = x.hi, c = y.lo, d = y.hi;
    if (a >= 0.0) {
        if (c >= 0.0) return iv_make(iv_mul_dn(a, c), iv_mul_up(b, d));
        if (d <= 0.0) return iv_make(iv_mul_dn(b, c), iv_mul_up(a, d));
        return iv_make(iv_mul_dn(b, c), iv_mul_up(b, d));
    }
    if (b <= 0.0) {
        if (c >= 0.0) return iv_make(iv_mul_dn(a, d), iv_mul_up(b, c));
        if (d <= 0.0) return iv_make(iv_mul_dn(b, d), iv_mul_up(a, c));
        return iv_make(iv_mul_dn(a, d), iv_mul_up(a, c));
    }
    if (c >= 0.0) return iv_make(iv_mul_dn(a, d), iv_mul_up(b, d));
    if (d <= 0.0) return iv_make(iv_mul_dn(b, c), iv_mul_up(a, c));
    return iv_make(iv_fmin(iv_mul_dn(a, d), iv_mul_dn(b, c)), iv_fmax(iv_mul_up(a, c), iv_mul_up(b, d)));
}

/* Product: the extremes of the four end-point products, without branches on the signs (which are
 * unpredictable across a batch). A product is NaN only for 0 * inf; the sum of the eight products
 * is then NaN too, and the case analysis takes over. */
IV_INLINE iv iv_mul(iv x, iv y)
{
    double a = x.lo, b = x.hi, c = y.lo, d = y.hi;
    double ac = a * c, ad = a * d, bc = b * c, bd = b * d;                    /* rounded up */
    double nac = (-a) * c, nad = (-a) * d, nbc = (-b) * c, nbd = (-b) * d;    /* -(rounded down) */
    double check = ((ac + ad) + (bc + bd)) + ((nac + nad) + (nbc + nbd));
    if (IV_UNLIKELY(check != check)) return iv_mul_cases(x, y);
    double hi = iv_fmax(iv_fmax(ac, ad), iv_fmax(bc, bd));
    double lo = -iv_fmax(iv_fmax(nac, nad), iv_fmax(nbc, nbd));
    return iv_make(lo, hi);
}

/* Square: [d^2, max(lo^2, hi^2)] with d the distance from 0 to the interval (no branch). */
IV_INLINE iv iv_sqr(iv x)
{
    double d = iv_fmax(iv_fmax(x.lo, -x.hi), 0.0);
    return iv_make(iv_mul_dn(d, d), iv_fmax(x.lo * x.lo, x.hi * x.hi));
}

/* a^n for a >= 0, n >= 1, rounded up / down (each partial product stays on its side). */
IV_INLINE double iv_pow_up(double a, int n)
{
    double r = a;
    for (int k = 1; k < n; k++) r = r * a;
    return r;
}
IV_INLINE double iv_pow_dn(double a, int n)
{
    double r = a;
    for (int k = 1; k < n; k++) r = -((-r) * a);
    return r;
}

IV_INLINE iv iv_powi(iv x, int n)
{
    if (n % 2 == 0) {
        if (x.lo >= 0.0) return iv_make(iv_pow_dn(x.lo, n), iv_pow_up(x.hi, n));
        if (x.hi <= 0.0) return iv_make(iv_pow_dn(-x.hi, n), iv_pow_up(-x.lo, n));
        return iv_make(0.0, iv_pow_up(iv_fmax(-x.lo, x.hi), n));
    }
    return iv_make(x.lo >= 0.0 ? iv_pow_dn(x.lo, n) : -iv_pow_up(-x.lo, n),
                   x.hi >= 0.0 ? iv_pow_up(x.hi, n) : -iv_pow_dn(-x.hi, n));
}

IV_INLINE iv iv_inv(iv x, unsigned *dom)
{
    if (x.lo > 0.0 || x.hi < 0.0) return iv_make(iv_div_dn(1.0, x.hi), iv_div_up(1.0, x.lo));
    if (x.lo == 0.0 && x.hi == 0.0) { *dom |= IV_UNDEFINED; return iv_entire(); }
    *dom |= IV_MAYBE_UNDEFINED;
    if (x.lo == 0.0) return iv_make(iv_div_dn(1.0, x.hi), INFINITY);
    if (x.hi == 0.0) return iv_make(-INFINITY, iv_div_up(1.0, x.lo));
    return iv_entire();
}

IV_INLINE iv iv_div(iv x, iv y, unsigned *dom)
{
    double a = x.lo, b = x.hi, c = y.lo, d = y.hi;
    if (c > 0.0) {
        if (a >= 0.0) return iv_make(iv_div_dn(a, d), iv_div_up(b, c));
        if (b <= 0.0) return iv_make(iv_div_dn(a, c), iv_div_up(b, d));
        return iv_make(iv_div_dn(a, c), iv_div_up(b, c));
    }
    if (d < 0.0) {
        if (a >= 0.0) return iv_make(iv_div_dn(b, d), iv_div_up(a, c));
        if (b <= 0.0) return iv_make(iv_div_dn(b, c), iv_div_up(a, d));
        return iv_make(iv_div_dn(b, d), iv_div_up(a, d));
    }
    /* 0 in y */
    if (c == 0.0 && d == 0.0) { *dom |= IV_UNDEFINED; return iv_entire(); }
    *dom |= IV_MAYBE_UNDEFINED;
    if ((a <= 0.0 && b >= 0.0) || (c < 0.0 && d > 0.0)) return iv_entire();
    return iv_mul(x, iv_inv(y, dom));
}

IV_INLINE iv iv_abs(iv x)
{
    if (x.lo >= 0.0) return x;
    if (x.hi <= 0.0) return iv_neg(x);
    return iv_make(0.0, iv_fmax(-x.lo, x.hi));
}

IV_INLINE iv iv_min(iv x, iv y) { return iv_make(iv_fmin(x.lo, y.lo), iv_fmin(x.hi, y.hi)); }
IV_INLINE iv iv_max(iv x, iv y) { return iv_make(iv_fmax(x.lo, y.lo), iv_fmax(x.hi, y.hi)); }

/* ---- roots, exponentials, powers ----------------------------------------------------------- */
IV_INLINE iv iv_sqrt(iv x, unsigned *dom)
{
    if (x.hi < 0.0) { *dom |= IV_UNDEFINED; return iv_make(0.0, 0.0); }
    double lo = 0.0;
    if (x.lo < 0.0) *dom |= IV_MAYBE_UNDEFINED;
    else if (x.lo > 0.0) {
        const double r = sqrt(x.lo); /* rounded up: exact, or one step down is below */
        lo = (r * r == x.lo && -((-r) * r) == x.lo) ? r : iv_pred_pos(r);
    }
    return iv_make(lo, sqrt(x.hi));
}

IV_INLINE iv iv_exp(iv x)
{
    return iv_make(iv_fmax(0.0, iv_libm_lo(exp(x.lo))), iv_libm_hi(exp(x.hi)));
}

IV_INLINE iv iv_log(iv x, unsigned *dom)
{
    if (x.hi <= 0.0) { *dom |= IV_UNDEFINED; return iv_make(0.0, 0.0); }
    double lo = -INFINITY;
    if (x.lo <= 0.0) *dom |= IV_MAYBE_UNDEFINED;
    else lo = iv_libm_lo(log(x.lo));
    return iv_make(lo, iv_libm_hi(log(x.hi)));
}

/* x^r for a constant r given by its enclosure e (r not an integer): defined for x >= 0 (x > 0 when
 * r < 0). x^r is monotone in x for fixed r and in r for fixed x, and its only critical point (x = 1,
 * r = 0) is a saddle, so its extrema over x and e lie at the four corners (pow(0, r < 0) is +inf). */
IV_INLINE iv iv_powr(iv x, iv e, unsigned *dom)
{
    if (x.hi < 0.0 || (e.hi < 0.0 && x.hi <= 0.0)) { *dom |= IV_UNDEFINED; return iv_make(0.0, 0.0); }
    double a = x.lo, b = x.hi;
    if (a < 0.0) { *dom |= IV_MAYBE_UNDEFINED; a = 0.0; }
    if (a == 0.0 && e.lo < 0.0) *dom |= IV_MAYBE_UNDEFINED; /* 0^r is undefined for r < 0 */
    const double c1 = pow(a, e.lo), c2 = pow(a, e.hi), c3 = pow(b, e.lo), c4 = pow(b, e.hi);
    const double lo = iv_fmin(iv_fmin(c1, c2), iv_fmin(c3, c4)), hi = iv_fmax(iv_fmax(c1, c2), iv_fmax(c3, c4));
    return iv_make(iv_fmax(0.0, iv_libm_lo(lo)), iv_libm_hi(hi));
}

/* ---- trigonometry -------------------------------------------------------------------------- */
/* sin and cos of one double, computed here for |x| <= IV_KERNEL_LIMIT (no library call, so no rounding
 * mode switch inside the C library, which costs more than the evaluation) and by the C library beyond.
 * Reduction: x = k pi/2 + r, k an integer near x 2/pi, with pi/2 = C1 + C2 + C3 (C1, C2 of at most 33
 * significant bits, so k C1 and k C2 are exact for |k| < 2^20; |pi/2 - (C1 + C2 + C3)| < 2^-122):
 * |r| <= pi/4 (1 + 2^-40), and r has an error of at most 3 ulp(|r|) + 2^-75 (none when k = 0, r = x).
 * Then Taylor polynomials of degree 15 (sin r) and 16 (cos r), whose remainders at |r| = pi/4 are
 * 2^-53.8 (sin) and 2^-58.3 (cos) relative, evaluated by Estrin's scheme: each operation errs by at
 * most one ulp in any rounding mode, which sums to under 7 ulps of the result (4.8 observed over two
 * million arguments against 60-digit references). Both the kernel and the library are covered by the
 * widening of iv_trig_lo / iv_trig_hi: IV_TRIG_REL (16 ulps) relative, plus IV_TRIG_ABS absolute when
 * k != 0 (IV_TRIG_ABS0, a few subnormal ulps, when k = 0, so that sin keeps its sign near 0). */
#define IV_KERNEL_LIMIT 1024.0
#define IV_TRIG_REL 0x1p-48
#define IV_TRIG_ABS 0x1p-70
#define IV_TRIG_ABS0 0x1p-1070
#define IV_TWO_OVER_PI 0x1.45f306dc9c883p-1
#define IV_PIO2_1 0x1.921fb54400000p+0
#define IV_PIO2_2 0x1.0b4611a600000p-34
#define IV_PIO2_3 0x1.3198a2e037073p-69

/* Quadrant index: the integer nearest x 2/pi (any nearby integer would do: it only has to keep |r|
 * small; conversion truncates whatever the rounding mode). */
IV_INLINE double iv_quadrant(double x)
{
    double t = x * IV_TWO_OVER_PI;
    return (double)(int64_t)(t + (t >= 0.0 ? 0.5 : -0.5));
}

/* sin and cos at both ends of an interval at once: the two reductions and polynomials are one
 * two-lane vector computation (GCC and clang vector extensions: the runtime needs one of them).
 * *err is the absolute error margin that applies to the four values. */
typedef double iv_v2 __attribute__((vector_size(16)));

IV_INLINE void iv_sincos_ends(double a, double b, double *sa, double *ca, double *sb, double *cb,
                               double *err)
{
    if (IV_UNLIKELY(!(fabs(a) <= IV_KERNEL_LIMIT && fabs(b) <= IV_KERNEL_LIMIT))) {
        *sa = sin(a); *ca = cos(a); *sb = sin(b); *cb = cos(b);
        *err = IV_TRIG_ABS;
        return;
    }
    const double ka = iv_quadrant(a), kb = iv_quadrant(b);
    *err = (ka == 0.0 && kb == 0.0) ? IV_TRIG_ABS0 : IV_TRIG_ABS;
    const iv_v2 x = {a, b}, k = {ka, kb};
    const iv_v2 r = ((x - k * IV_PIO2_1) - k * IV_PIO2_2) - k * IV_PIO2_3;
    const iv_v2 z = r * r;
    const iv_v2 z2 = z * z, z4 = z2 * z2; /* Estrin's scheme: short dependency chains */
    const iv_v2 sp = ((-0x1.5555555555555p-3 + z * 0x1.1111111111111p-7)
                      + z2 * (-0x1.a01a01a01a01ap-13 + z * 0x1.71de3a556c734p-19))
                     + z4 * ((-0x1.ae64567f544e4p-26 + z * 0x1.6124613a86d09p-33) - z2 * 0x1.ae7f3e733b81fp-41);
    const iv_v2 cp = ((-0.5 + z * 0x1.5555555555555p-5) + z2 * (-0x1.6c16c16c16c17p-10 + z * 0x1.a01a01a01a01ap-16))
                     + z4 * ((-0x1.27e4fb7789f5cp-22 + z * 0x1.1eed8eff8d898p-29)
                             + z2 * (-0x1.93974a8c07c9dp-37 + z * 0x1.ae7f3e733b81fp-45));
    const iv_v2 sr = r + r * (z * sp), cr = 1.0 + z * cp;
    const double k2[2] = {ka, kb};
    double *outs[2] = {sa, sb}, *outc[2] = {ca, cb};
    for (int lane = 0; lane < 2; lane++) { /* sin(r + q pi/2), cos(r + q pi/2) */
        const int q = (int)((int64_t)k2[lane] & 3);
        const double ss = (q & 1) ? cr[lane] : sr[lane], cc = (q & 1) ? sr[lane] : cr[lane];
        *outs[lane] = (q & 2) ? -ss : ss;
        *outc[lane] = ((q + 1) & 2) ? -cc : cc;
    }
}

IV_INLINE double iv_trig_lo(double y, double err) { return -((-y) + (fabs(y) * IV_TRIG_REL + err)); }
IV_INLINE double iv_trig_hi(double y, double err) { return y + (fabs(y) * IV_TRIG_REL + err); }

/* Lower / upper bounds of x / pi, without a branch on the sign of x. */
IV_INLINE double iv_over_pi_dn(double x) { return iv_fmin(iv_mul_dn(x, IV_INV_PI_LO), iv_mul_dn(x, IV_INV_PI_HI)); }
IV_INLINE double iv_over_pi_up(double x) { return iv_fmax(iv_mul_up(x, IV_INV_PI_LO), iv_mul_up(x, IV_INV_PI_HI)); }

/* floor and ceil of |u| < 2^53 (the conversion truncates exactly in any rounding mode). */
IV_INLINE double iv_floor(double u) { double t = (double)(int64_t)u; return t - (double)(t > u); }
IV_INLINE double iv_ceil(double u) { double t = (double)(int64_t)u; return t + (double)(t < u); }

/* Range of cos (shift 0, extrema at m pi) or sin (shift 1/2, extrema at pi/2 + m pi) over x, given
 * qa <= x.lo / pi and qb >= x.hi / pi: every m with an extremum inside x lies in [m0, m1] (the range
 * may hold one more integer near an end point, never one less), and both functions equal (-1)^m at
 * their m-th extremum. fa, fb are the values at the end points (see iv_sincos_ends). */
IV_INLINE iv iv_trig_range(double qa, double qb, double shift, double fa, double fb, double err)
{
    const double m0 = iv_ceil(-(shift - qa)), m1 = iv_floor(qb - shift);
    double lo = iv_trig_lo(iv_fmin(fa, fb), err), hi = iv_trig_hi(iv_fmax(fa, fb), err);
    if (m0 <= m1) {
        if (m1 > m0) return iv_make(-1.0, 1.0);
        if (((int64_t)m0 & 1) == 0) hi = 1.0; else lo = -1.0; /* |m0| < 2^39: exact */
    }
    return iv_make(iv_fmax(lo, -1.0), iv_fmin(hi, 1.0));
}

IV_INLINE int iv_trig_huge(iv x) { return !(x.lo >= -IV_TRIG_LIMIT && x.hi <= IV_TRIG_LIMIT); }

IV_INLINE void iv_sincos(iv x, iv *s, iv *c)
{
    double sa, ca, sb, cb, err;
    if (iv_trig_huge(x)) { *s = *c = iv_make(-1.0, 1.0); return; }
    iv_sincos_ends(x.lo, x.hi, &sa, &ca, &sb, &cb, &err);
    const double qa = iv_over_pi_dn(x.lo), qb = iv_over_pi_up(x.hi);
    *s = iv_trig_range(qa, qb, 0.5, sa, sb, err);
    *c = iv_trig_range(qa, qb, 0.0, ca, cb, err);
}

IV_INLINE iv iv_sin(iv x) { iv s, c; iv_sincos(x, &s, &c); (void)c; return s; }
IV_INLINE iv iv_cos(iv x) { iv s, c; iv_sincos(x, &s, &c); (void)s; return c; }

IV_INLINE iv iv_tan(iv x, unsigned *dom)
{
    if (iv_trig_huge(x)) { *dom |= IV_MAYBE_UNDEFINED; return iv_entire(); }
    /* poles at pi/2 + m pi: as for the extrema of sin */
    if (iv_ceil(-(0.5 - iv_over_pi_dn(x.lo))) <= iv_floor(iv_over_pi_up(x.hi) - 0.5)) {
        *dom |= IV_MAYBE_UNDEFINED; /* a pole may lie inside */
        return iv_entire();
    }
    return iv_make(iv_libm_lo(tan(x.lo)), iv_libm_hi(tan(x.hi)));
}

IV_INLINE iv iv_asin(iv x, unsigned *dom)
{
    if (x.hi < -1.0 || x.lo > 1.0) { *dom |= IV_UNDEFINED; return iv_make(0.0, 0.0); }
    if (x.lo < -1.0 || x.hi > 1.0) *dom |= IV_MAYBE_UNDEFINED;
    double a = iv_fmax(x.lo, -1.0), b = iv_fmin(x.hi, 1.0);
    return iv_make(iv_fmax(iv_libm_lo(asin(a)), -IV_HALF_PI_HI), iv_fmin(iv_libm_hi(asin(b)), IV_HALF_PI_HI));
}

IV_INLINE iv iv_acos(iv x, unsigned *dom)
{
    if (x.hi < -1.0 || x.lo > 1.0) { *dom |= IV_UNDEFINED; return iv_make(0.0, 0.0); }
    if (x.lo < -1.0 || x.hi > 1.0) *dom |= IV_MAYBE_UNDEFINED;
    double a = iv_fmax(x.lo, -1.0), b = iv_fmin(x.hi, 1.0);
    return iv_make(iv_fmax(iv_libm_lo(acos(b)), 0.0), iv_fmin(iv_libm_hi(acos(a)), IV_PI_HI));
}

IV_INLINE iv iv_atan(iv x)
{
    return iv_make(iv_fmax(iv_libm_lo(atan(x.lo)), -IV_HALF_PI_HI), iv_fmin(iv_libm_hi(atan(x.hi)), IV_HALF_PI_HI));
}

/* ---- atan2 ---------------------------------------------------------------------------------- */
/* atan2(y, x): the angle of the point (x, y), in (-pi, pi] (pi on the negative x axis, y = 0 being
 * taken as +0), undefined at (0, 0). Off the branch cut (x < 0, y = 0, where the angle jumps from pi
 * to -pi from below), the angles of a box form an arc whose ends are the angles of corners: a corner
 * at (0, 0) has none and is skipped; a corner infinite in both coordinates stands for every direction
 * of its quadrant. Each corner's angle comes from the C library, widened as the other functions.
 * A box with points on both sides of the cut (x < 0 with y < 0 and with y >= 0) gives [-pi, pi].
 * Domain: IV_MAYBE_UNDEFINED when the box holds (0, 0) and other points, IV_UNDEFINED when it is that
 * point alone (the result is then [-pi, pi], no information). */
IV_INLINE void iv_atan2_corner(double y, double x, double *lo, double *hi)
{
    if (y == 0.0 && x == 0.0) return;
    if (isinf(y) && isinf(x)) { /* the quadrant's directions */
        const double qlo = y > 0.0 ? (x > 0.0 ? 0.0 : 0.5 * IV_PI_LO) : (x > 0.0 ? -IV_HALF_PI_HI : -IV_PI_HI);
        const double qhi = y > 0.0 ? (x > 0.0 ? IV_HALF_PI_HI : IV_PI_HI) : (x > 0.0 ? 0.0 : -0.5 * IV_PI_LO);
        *lo = iv_fmin(*lo, qlo);
        *hi = iv_fmax(*hi, qhi);
        return;
    }
    const double a = atan2(y == 0.0 ? 0.0 : y, x); /* y = -0 would give -pi for x < 0 */
    *lo = iv_fmin(*lo, iv_libm_lo(a));
    *hi = iv_fmax(*hi, iv_libm_hi(a));
}

IV_INLINE iv iv_atan2(iv y, iv x, unsigned *dom)
{
    if (y.lo <= 0.0 && y.hi >= 0.0 && x.lo <= 0.0 && x.hi >= 0.0) {
        if (y.lo == 0.0 && y.hi == 0.0 && x.lo == 0.0 && x.hi == 0.0) {
            *dom |= IV_UNDEFINED;
            return iv_make(-IV_PI_HI, IV_PI_HI);
        }
        *dom |= IV_MAYBE_UNDEFINED;
    }
    if (x.lo < 0.0 && y.lo < 0.0 && y.hi >= 0.0) return iv_make(-IV_PI_HI, IV_PI_HI); /* across the cut */
    double lo = INFINITY, hi = -INFINITY;
    iv_atan2_corner(y.lo, x.lo, &lo, &hi);
    iv_atan2_corner(y.lo, x.hi, &lo, &hi);
    iv_atan2_corner(y.hi, x.lo, &lo, &hi);
    iv_atan2_corner(y.hi, x.hi, &lo, &hi);
    /* the half planes and quadrants the box lies in bound its angles (off the cut, the lower half plane
     * y <= 0 has angles in [-pi, 0]) */
    double qlo = y.lo >= 0.0 ? 0.0 : -IV_PI_HI, qhi = (y.hi <= 0.0 && y.lo < 0.0) ? 0.0 : IV_PI_HI;
    if (x.lo >= 0.0) { qlo = iv_fmax(qlo, -IV_HALF_PI_HI); qhi = iv_fmin(qhi, IV_HALF_PI_HI); }
    if (x.hi <= 0.0 && y.lo >= 0.0) qlo = 0.5 * IV_PI_LO;
    if (x.hi <= 0.0 && y.hi < 0.0) qhi = -0.5 * IV_PI_LO;
    return iv_make(iv_fmax(lo, qlo), iv_fmin(hi, qhi));
}
/* ---- end of atan2 --------------------------------------------------------------------------- */

/* ---- the floating-point state of a batch ---------------------------------------------------- */
/* Upward rounding, and gradual underflow: flush-to-zero and denormals-are-zero (which any library built
 * with -ffast-math may have switched on in this process) would round tiny bounds to 0 on the wrong side.
 * iv_enter() sets that state and returns the caller's, which iv_leave() restores. The evaluation between
 * them must read its inputs from memory and store its results to memory (the compiler does not order
 * register computations against these calls): the module runs it in a separate, non-inlined function. */
typedef struct { int round; uint64_t control; } iv_fpstate;

static __attribute__((unused)) iv_fpstate iv_enter(int round)
{
    iv_fpstate saved;
    saved.round = fegetround();
    saved.control = 0;
#if defined(__x86_64__) || defined(__SSE2__)
    saved.control = _mm_getcsr();
    _mm_setcsr((unsigned)saved.control & ~0x8040u); /* FTZ (bit 15), DAZ (bit 6) off */
#elif defined(__aarch64__)
    uint64_t fpcr;
    __asm__ __volatile__("mrs %0, fpcr" : "=r"(fpcr));
    saved.control = fpcr;
    fpcr &= ~((uint64_t)1 << 24); /* FZ off */
    __asm__ __volatile__("msr fpcr, %0" : : "r"(fpcr));
#endif
    fesetround(round);
    return saved;
}

static __attribute__((unused)) void iv_leave(iv_fpstate saved)
{
#if defined(__x86_64__) || defined(__SSE2__)
    _mm_setcsr((unsigned)saved.control);
#elif defined(__aarch64__)
    __asm__ __volatile__("msr fpcr, %0" : : "r"(saved.control));
#endif
    fesetround(saved.round);
}

/* ---- constraint status --------------------------------------------------------------------- */
#define IV_VIOLATED (-1)
#define IV_UNDECIDED 0
#define IV_SATISFIED 1
#define IV_SKIPPED 2

/* Status of g <= 0 (g < 0 when strict) over a box pair from g's enclosure and its domain flags:
 * violated when g > 0 wherever g is defined, or g is defined nowhere (the mechanism cannot be
 * assembled); satisfied only when g <= 0 and g is defined everywhere. NaN bounds give undecided. */
IV_INLINE int iv_status(iv g, unsigned dom, int strict)
{
    if (dom & IV_UNDEFINED) return IV_VIOLATED;
    if (strict ? g.lo >= 0.0 : g.lo > 0.0) return IV_VIOLATED;
    if (dom == 0u && (strict ? g.hi < 0.0 : g.hi <= 0.0)) return IV_SATISFIED;
    return IV_UNDECIDED;
}

/* ---- point evaluation in double precision (round to nearest): the same program, no certificate -- */
IV_INLINE double pt_neg(double x) { return -x; }
IV_INLINE double pt_add(double x, double y) { return x + y; }
IV_INLINE double pt_sub(double x, double y) { return x - y; }
IV_INLINE double pt_mul(double x, double y) { return x * y; }
IV_INLINE double pt_div(double x, double y) { return x / y; }
IV_INLINE double pt_inv(double x) { return 1.0 / x; }
IV_INLINE double pt_sqr(double x) { return x * x; }
IV_INLINE double pt_powi(double x, int n) { double r = x; for (int k = 1; k < n; k++) r *= x; return r; }
IV_INLINE double pt_powr(double x, double e) { return x >= 0.0 ? pow(x, e) : NAN; }
IV_INLINE double pt_sqrt(double x) { return sqrt(x); }
IV_INLINE double pt_exp(double x) { return exp(x); }
IV_INLINE double pt_log(double x) { return log(x); }
IV_INLINE double pt_sin(double x) { return sin(x); }
IV_INLINE double pt_cos(double x) { return cos(x); }
IV_INLINE void pt_sincos(double x, double *s, double *c) { *s = sin(x); *c = cos(x); }
IV_INLINE double pt_tan(double x) { return tan(x); }
IV_INLINE double pt_asin(double x) { return asin(x); }
IV_INLINE double pt_acos(double x) { return acos(x); }
IV_INLINE double pt_atan(double x) { return atan(x); }
/* atan2 in (-pi, pi] (y = -0 taken as +0), NaN at (0, 0) where it is undefined. */
IV_INLINE double pt_atan2(double y, double x)
{
    return (y == 0.0 && x == 0.0) ? NAN : atan2(y == 0.0 ? 0.0 : y, x);
}
IV_INLINE double pt_abs(double x) { return fabs(x); }
IV_INLINE double pt_min(double x, double y) { return x < y ? x : y; }
IV_INLINE double pt_max(double x, double y) { return x > y ? x : y; }

#endif /* IVRUNTIME_H */
