/* ivcontract.h: the backward (projection) operators of the interval runtime, for HC4Revise-style
 * contraction (plain C, header only; compiled with the interval flags of generator/build/toolchain.py, in
 * upward rounding as set by iv_enter(FE_UPWARD), like everything in ivruntime.h).
 *
 * A node z = f(x[, y]) has been evaluated forward; the constraint then restricts z to an interval Z.
 * The backward operator of f narrows the argument boxes to (a superset of) their points whose image
 * lies in Z:
 *
 *     x := hull { x in X : f(x) in Z }            (two arguments: each projection of the solution set)
 *
 * and returns 0 when it has proved that set empty (the arguments are then unspecified), 1 otherwise.
 *
 *  - Outward. Every preimage is computed with the runtime's own outward-rounded forward operations
 *    (the preimage of sqrt is iv_sqr of Z, of log iv_exp of Z, of sin the branches k pi +- iv_asin(Z)),
 *    then intersected exactly with the argument. Soundness of contraction thus reduces to soundness of
 *    the forward arithmetic, which tests/test_primitives.py checks against mpmath.
 *  - Unions. Where the preimage has several pieces (products and quotients by an interval containing 0,
 *    even powers, abs, the branches of the periodic functions), the result is the hull of the pieces'
 *    intersections with the argument.
 *  - NaN means no information, wherever it appears: when a bound of z or of an argument is NaN, or when a
 *    forward operation called inside the operator gives one, the operator returns 1 and changes nothing
 *    (tests/test_backward.py makes each forward call of each operator return NaN in turn). Infinite
 *    bounds are legal everywhere (z = [-inf, 0] for a constraint g <= 0); no NaN is produced from valid
 *    intervals today (0 * inf counts as 0, as in the runtime).
 *  - Domains. For the functions defined on part of the line (div, inv, powr, sqrt, log, tan, asin, acos,
 *    atan2) the relation is "z = f(x) and x in the domain": points outside the domain are removed. Both
 *    contractions of contract.c want that: the outer one, where undefined counts as violated, and the
 *    inner one, which finds where a constraint may be undefined by a propagation of its own, from the
 *    guard's argument outside the domain.
 *  - Periodic functions enumerate the monotone branches k pi + [-pi/2, pi/2] (sin, tan) or
 *    k pi + [0, pi] (cos) that meet the argument, with k pi enclosed by directed products with the
 *    enclosure [IV_PI_LO, IV_PI_HI]; they leave the argument unchanged when it spans 2 pi (pi for tan)
 *    or more, or when a bound lies beyond +-IV_TRIG_LIMIT.
 *
 * Three kinds of interval meet inside this file: valid ones (lo <= hi, lo < +inf, hi > -inf); the empty
 * set, always the canonical [+inf, -inf] (ivb_empty), which only a proof makes (an exact intersection
 * without a common point, a case without solution), the unit of ivb_hull; and "no information", an
 * interval with a NaN bound (ivb_unknown), which ivb_inter and ivb_hull keep and ivb_is_empty never takes
 * for empty. Neither the empty set nor a NaN reaches a forward operation or the caller.
 */
#ifndef IVCONTRACT_H
#define IVCONTRACT_H

#include "ivruntime.h"

#define IVB_INLINE static inline

/* Enclosures of pi/2, pi/4 and 3 pi/4 (lo < value < hi); pi/2 and pi/4 are IV_PI_LO/HI scaled exactly. */
#define IVB_HALF_PI_LO 0x1.921fb54442d18p+0
#define IVB_QUARTER_PI_LO 0x1.921fb54442d18p-1
#define IVB_QUARTER_PI_HI 0x1.921fb54442d19p-1
#define IVB_3QUARTER_PI_LO 0x1.2d97c7f3321d2p+1
#define IVB_3QUARTER_PI_HI 0x1.2d97c7f3321d3p+1

/* ---- sets: empty, no information, intersection, hull ------------------------------------------ */
IVB_INLINE iv ivb_empty(void) { return iv_make(INFINITY, -INFINITY); }
IVB_INLINE iv ivb_unknown(void) { return iv_make(NAN, NAN); }

IVB_INLINE int ivb_nan(double a) { return a != a; }
IVB_INLINE int ivb_isnan(iv a) { return ivb_nan(a.lo) || ivb_nan(a.hi); }

/* Whether a is the empty set: no real point (lo > hi, or a bound at the infinity on the wrong side). Each
 * comparison is false on NaN: an interval with a NaN bound is never taken for empty. */
IVB_INLINE int ivb_is_empty(iv a) { return a.lo > a.hi || a.lo == INFINITY || a.hi == -INFINITY; }

/* Exact intersection: the canonical [+inf, -inf] when nothing is common (so that a hull with it changes
 * nothing), no information when a bound of either is NaN. */
IVB_INLINE iv ivb_inter(iv a, iv b)
{
    if (ivb_isnan(a) || ivb_isnan(b)) return ivb_unknown();
    const iv r = iv_make(iv_fmax(a.lo, b.lo), iv_fmin(a.hi, b.hi));
    return ivb_is_empty(r) ? ivb_empty() : r;
}

/* Hull (the empty set its unit): no information when a bound of either is NaN. */
IVB_INLINE iv ivb_hull(iv a, iv b)
{
    if (ivb_isnan(a) || ivb_isnan(b)) return ivb_unknown();
    return iv_make(iv_fmin(a.lo, b.lo), iv_fmax(a.hi, b.hi));
}

/* max(a, b) and min(a, b) that keep a NaN a (iv_fmax and iv_fmin return b then). */
IVB_INLINE double ivb_fmax(double a, double b) { return ivb_nan(a) ? a : iv_fmax(a, b); }
IVB_INLINE double ivb_fmin(double a, double b) { return ivb_nan(a) ? a : iv_fmin(a, b); }

/* An operator's end with one argument: r stored in *x and 1; 0 when r is empty (proved); 1 and *x
 * unchanged when r has a NaN bound. */
IVB_INLINE int ivb_store(iv *x, iv r)
{
    if (ivb_isnan(r)) return 1;
    if (ivb_is_empty(r)) return 0;
    *x = r;
    return 1;
}

/* The same with two: both stored, or neither (and 1) when either has a NaN bound. */
IVB_INLINE int ivb_store2(iv *x, iv rx, iv *y, iv ry)
{
    if (ivb_isnan(rx) || ivb_isnan(ry)) return 1;
    if (ivb_is_empty(rx) || ivb_is_empty(ry)) return 0;
    *x = rx;
    *y = ry;
    return 1;
}

/* x := x intersected with y; 0 when empty (x is then unchanged). A NaN bound gives 1, x unchanged. */
IVB_INLINE int ivb_meet(iv *x, iv y)
{
    if (ivb_isnan(*x) || ivb_isnan(y)) return 1;
    return ivb_store(x, ivb_inter(*x, y));
}

IVB_INLINE int ivb_contains_zero(iv a) { return a.lo <= 0.0 && a.hi >= 0.0; }

/* ---- relational division ------------------------------------------------------------------- */
/* x intersected with { t : t y in z for some y in Y }: the projection on t of t y = z (the preimage of
 * a product). With 0 in Y that set is the whole line when 0 is in Z (t 0 = 0), and otherwise the two
 * half lines z / y over y < 0 and over y > 0 (none when Y = [0, 0]). Empty when nothing remains; no
 * information (NaN) when a bound of z, y or x is NaN, or a quotient is. */
IVB_INLINE iv ivb_divrel(iv z, iv y, iv x)
{
    if (ivb_isnan(z) || ivb_isnan(y) || ivb_isnan(x)) return ivb_unknown();
    if (y.lo > 0.0 || y.hi < 0.0) {
        unsigned dom = 0u;
        return ivb_inter(x, iv_div(z, y, &dom));
    }
    if (ivb_contains_zero(z)) return x;
    iv neg = ivb_empty(), pos = ivb_empty();
    if (z.lo > 0.0) { /* t = z / y: negative for y < 0, positive for y > 0; |t| >= z.lo / |y| */
        if (y.lo < 0.0) neg = iv_make(-INFINITY, iv_div_up(z.lo, y.lo));
        if (y.hi > 0.0) pos = iv_make(iv_div_dn(z.lo, y.hi), INFINITY);
    } else { /* z.hi < 0: |t| >= |z.hi| / |y| */
        if (y.lo < 0.0) pos = iv_make(iv_div_dn(z.hi, y.lo), INFINITY);
        if (y.hi > 0.0) neg = iv_make(-INFINITY, iv_div_up(z.hi, y.hi));
    }
    return ivb_hull(ivb_inter(x, neg), ivb_inter(x, pos));
}

/* ---- arithmetic ---------------------------------------------------------------------------- */
/* z = x + y: x in z - y, then y in z - x (with the narrowed x). */
IVB_INLINE int ivb_add(iv z, iv *x, iv *y)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(*y)) return 1;
    const iv nx = ivb_inter(*x, iv_sub(z, *y));
    if (ivb_isnan(nx)) return 1;
    if (ivb_is_empty(nx)) return 0;
    return ivb_store2(x, nx, y, ivb_inter(*y, iv_sub(z, nx)));
}

/* z = x - y: x in z + y, then y in x - z. */
IVB_INLINE int ivb_sub(iv z, iv *x, iv *y)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(*y)) return 1;
    const iv nx = ivb_inter(*x, iv_add(z, *y));
    if (ivb_isnan(nx)) return 1;
    if (ivb_is_empty(nx)) return 0;
    return ivb_store2(x, nx, y, ivb_inter(*y, iv_sub(nx, z)));
}

/* z = -x (exact). */
IVB_INLINE int ivb_neg(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    return ivb_store(x, ivb_inter(*x, iv_neg(z)));
}

/* z = x y: x in z / y, then y in z / x, both relational (see ivb_divrel). */
IVB_INLINE int ivb_mul(iv z, iv *x, iv *y)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(*y)) return 1;
    const iv nx = ivb_divrel(z, *y, *x);
    if (ivb_isnan(nx)) return 1;
    if (ivb_is_empty(nx)) return 0;
    return ivb_store2(x, nx, y, ivb_divrel(z, nx, *y));
}

/* z = x / y, defined for y != 0: x = z y, and y = x / z relationally (y any when x = z = 0). */
IVB_INLINE int ivb_div(iv z, iv *x, iv *y)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(*y)) return 1;
    if (y->lo == 0.0 && y->hi == 0.0) return 0;
    const iv nx = ivb_inter(*x, iv_mul(z, *y));
    if (ivb_isnan(nx)) return 1;
    if (ivb_is_empty(nx)) return 0;
    const iv ny = ivb_divrel(nx, z, *y);
    if (ny.lo == 0.0 && ny.hi == 0.0) return 0; /* only 0 left, outside the domain */
    return ivb_store2(x, nx, y, ny);
}

/* z = 1 / x, defined for x != 0: x = 1 / z relationally. */
IVB_INLINE int ivb_inv(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    const iv r = ivb_divrel(iv_make(1.0, 1.0), z, *x);
    if (r.lo == 0.0 && r.hi == 0.0) return 0; /* only 0 left, outside the domain */
    return ivb_store(x, r);
}

/* z = |x|: x in Z' or -Z', Z' = Z intersected with [0, inf] (exact). */
IVB_INLINE int ivb_abs(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (z.hi < 0.0) return 0;
    const iv r = iv_make(iv_fmax(z.lo, 0.0), z.hi);
    return ivb_store(x, ivb_hull(ivb_inter(*x, r), ivb_inter(*x, iv_neg(r))));
}

/* z = min(x, y): x >= z.lo and y >= z.lo; min <= z.hi needs x <= z.hi or y <= z.hi, so when one of
 * them is proved greater than z.hi the other is <= z.hi (exact). */
IVB_INLINE int ivb_min(iv z, iv *x, iv *y)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(*y)) return 1;
    const iv above = iv_make(z.lo, INFINITY), below = iv_make(-INFINITY, z.hi);
    iv nx = ivb_inter(*x, above), ny = ivb_inter(*y, above);
    if (ivb_is_empty(nx) || ivb_is_empty(ny)) return 0;
    if (ny.lo > z.hi) nx = ivb_inter(nx, below);
    if (nx.lo > z.hi) ny = ivb_inter(ny, below);
    if (ivb_is_empty(nx) || ivb_is_empty(ny)) return 0;
    *x = nx; *y = ny;
    return 1;
}

/* z = max(x, y): the mirror image of ivb_min. */
IVB_INLINE int ivb_max(iv z, iv *x, iv *y)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(*y)) return 1;
    const iv above = iv_make(z.lo, INFINITY), below = iv_make(-INFINITY, z.hi);
    iv nx = ivb_inter(*x, below), ny = ivb_inter(*y, below);
    if (ivb_is_empty(nx) || ivb_is_empty(ny)) return 0;
    if (ny.hi < z.lo) nx = ivb_inter(nx, above);
    if (nx.hi < z.lo) ny = ivb_inter(ny, above);
    if (ivb_is_empty(nx) || ivb_is_empty(ny)) return 0;
    *x = nx; *y = ny;
    return 1;
}

/* ---- squares, powers, roots ---------------------------------------------------------------- */
/* z = x^2: |x| in sqrt(Z'), Z' = Z intersected with [0, inf]; the two branches +-sqrt(Z'). */
IVB_INLINE int ivb_sqr(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (z.hi < 0.0) return 0;
    unsigned dom = 0u;
    const iv r = iv_sqrt(iv_make(iv_fmax(z.lo, 0.0), z.hi), &dom);
    if (ivb_isnan(r)) return 1;
    return ivb_store(x, ivb_hull(ivb_inter(*x, r), ivb_inter(*x, iv_neg(r))));
}

/* An approximation of a^(1/n), a > 0 finite: the C library's pow (whose rounded exponent 1/n costs up
 * to |log a| 2^-54 relative), then one Newton step r + (a / r^(n-1) - r) / n, which brings it within a
 * few ulps. Only a starting point: ivb_root_dn and ivb_root_up verify their bounds exactly. (NaN when pow
 * gives NaN.) */
IVB_INLINE double ivb_root_guess(double a, int n)
{
    const double r = pow(a, 1.0 / n);
    double p = r;
    for (int k = 2; k < n; k++) p = p * r;
    const double r1 = r + (a / p - r) / n;
    return (r1 > 0.0 && r1 < INFINITY && fabs(r1 - r) <= r * 0x1p-30) ? r1 : r;
}

/* A lower bound of a^(1/n) for 0 <= a < inf: a guess, lowered until lo^n <= a is proved by the product
 * rounded up (iv_pow_up); 0 (always a lower bound) if that fails after six widenings; NaN (no
 * information) when the guess or a product is NaN. */
IVB_INLINE double ivb_root_dn(double a, int n)
{
    if (a <= 0.0) return 0.0;
    double lo = ivb_root_guess(a, n), step = 0x1p-51;
    for (int k = 0; k < 6; k++) {
        lo = lo - lo * step;
        const double p = iv_pow_up(lo, n);
        if (ivb_nan(p)) return NAN;
        if (p <= a) return lo;
        step *= 16.0;
    }
    return 0.0;
}

/* An upper bound of a^(1/n) for a >= 0: a guess, raised until hi^n >= a is proved by the product
 * rounded down (iv_pow_dn); max(a, 1) (always an upper bound) if that fails after six widenings; NaN
 * (no information) when the guess or a product is NaN. */
IVB_INLINE double ivb_root_up(double a, int n)
{
    if (a <= 0.0) return 0.0;
    if (a == INFINITY) return INFINITY;
    double hi = ivb_root_guess(a, n), step = 0x1p-51;
    for (int k = 0; k < 6; k++) {
        hi = hi + hi * step;
        const double p = iv_pow_dn(hi, n);
        if (ivb_nan(p)) return NAN;
        if (p >= a) return hi;
        step *= 16.0;
    }
    return iv_fmax(a, 1.0);
}

/* z = x^n, n >= 3 (as iv_powi). Odd n: x^n is increasing, x in [root(z.lo), root(z.hi)] with signed
 * roots. Even n: |x| in root(Z'), Z' = Z intersected with [0, inf], two branches. */
IVB_INLINE int ivb_powi(iv z, iv *x, int n)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (n % 2 != 0) {
        const double lo = z.lo >= 0.0 ? ivb_root_dn(z.lo, n) : -ivb_root_up(-z.lo, n);
        const double hi = z.hi >= 0.0 ? ivb_root_up(z.hi, n) : -ivb_root_dn(-z.hi, n);
        return ivb_store(x, ivb_inter(*x, iv_make(lo, hi)));
    }
    if (z.hi < 0.0) return 0;
    const iv r = iv_make(ivb_root_dn(iv_fmax(z.lo, 0.0), n), ivb_root_up(z.hi, n));
    if (ivb_isnan(r)) return 1;
    return ivb_store(x, ivb_hull(ivb_inter(*x, r), ivb_inter(*x, iv_neg(r))));
}

/* z = x^r for a constant r (not an integer) given by its enclosure e, defined for x >= 0 (x > 0 when
 * r < 0), as iv_powr: x = z^(1/r) over Z' = Z intersected with [0, inf], computed as iv_powr(Z', 1 / e)
 * (1 / e outward), so that the uncertainty of r is accounted for. An e containing 0 gives no
 * information (the argument is returned unchanged). */
IVB_INLINE int ivb_powr(iv z, iv *x, iv e)
{
    if (ivb_isnan(z) || ivb_isnan(*x) || ivb_isnan(e)) return 1;
    if (ivb_contains_zero(e)) return 1;
    const int open = e.hi < 0.0; /* 0 is outside the domain */
    iv in = ivb_inter(*x, iv_make(0.0, INFINITY));
    if (z.hi < 0.0) in = ivb_empty();
    if (!ivb_is_empty(in)) {
        unsigned dom = 0u;
        const iv inv_e = iv_inv(e, &dom);
        if (ivb_isnan(inv_e)) return 1;
        in = ivb_inter(in, iv_powr(iv_make(iv_fmax(z.lo, 0.0), z.hi), inv_e, &dom));
    }
    if (open && !ivb_is_empty(in) && in.hi <= 0.0) in = ivb_empty();
    return ivb_store(x, in);
}

/* z = sqrt(x), defined for x >= 0: x in iv_sqr(Z'), Z' = Z intersected with [0, inf]. */
IVB_INLINE int ivb_sqrt(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    iv in = ivb_empty();
    if (z.hi >= 0.0) in = ivb_inter(*x, iv_sqr(iv_make(iv_fmax(z.lo, 0.0), z.hi)));
    return ivb_store(x, in);
}

/* ---- exponential and logarithm ------------------------------------------------------------- */
/* z = exp(x): exp > 0, so x in iv_log(Z intersected with [0, inf]) (-inf where Z reaches 0). */
IVB_INLINE int ivb_exp(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (z.hi <= 0.0) return 0;
    unsigned dom = 0u;
    return ivb_store(x, ivb_inter(*x, iv_log(iv_make(iv_fmax(z.lo, 0.0), z.hi), &dom)));
}

/* z = log(x), defined for x > 0: x in iv_exp(Z) (which lies in [0, inf]). */
IVB_INLINE int ivb_log(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    iv in = ivb_inter(*x, iv_exp(z));
    if (!ivb_is_empty(in) && in.hi <= 0.0) in = ivb_empty(); /* only 0 left, outside the domain */
    return ivb_store(x, in);
}

/* ---- inverse trigonometric functions ------------------------------------------------------- */
/* Bounds of sin, cos and tan at one double, from the forward primitives (which apply the runtime's
 * widening and, for tan, its pole check). */
IVB_INLINE double ivb_sin_dn(double a) { return iv_sin(iv_make(a, a)).lo; }
IVB_INLINE double ivb_sin_up(double a) { return iv_sin(iv_make(a, a)).hi; }
IVB_INLINE double ivb_cos_dn(double a) { return iv_cos(iv_make(a, a)).lo; }
IVB_INLINE double ivb_cos_up(double a) { return iv_cos(iv_make(a, a)).hi; }
IVB_INLINE iv ivb_tan_at(double a) { unsigned dom = 0u; return iv_tan(iv_make(a, a), &dom); }

/* z = asin(x), defined for -1 <= x <= 1, with values in [-pi/2, pi/2]: x = sin(z) over that range,
 * where sin is increasing. An end of Z that may lie beyond +-pi/2 gives +-1. (An end of Z between pi/2
 * and its enclosure's upper bound admits no solution: whatever bound it gives is sound.) */
IVB_INLINE int ivb_asin(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    iv in = ivb_empty();
    if (z.hi > -IV_HALF_PI_HI && z.lo < IV_HALF_PI_HI) {
        const double lo = z.lo <= -IVB_HALF_PI_LO ? -1.0 : ivb_fmax(ivb_sin_dn(z.lo), -1.0);
        const double hi = z.hi >= IVB_HALF_PI_LO ? 1.0 : ivb_fmin(ivb_sin_up(z.hi), 1.0);
        in = ivb_inter(*x, iv_make(lo, hi));
    }
    return ivb_store(x, in);
}

/* z = acos(x), defined for -1 <= x <= 1, with values in [0, pi]: x = cos(z) over that range, where cos
 * is decreasing. */
IVB_INLINE int ivb_acos(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    iv in = ivb_empty();
    if (z.hi >= 0.0 && z.lo < IV_PI_HI) {
        const double lo = z.hi >= IV_PI_LO ? -1.0 : ivb_fmax(ivb_cos_dn(z.hi), -1.0);
        const double hi = z.lo <= 0.0 ? 1.0 : ivb_fmin(ivb_cos_up(z.lo), 1.0);
        in = ivb_inter(*x, iv_make(lo, hi));
    }
    return ivb_store(x, in);
}

/* z = atan(x), with values in (-pi/2, pi/2): x = tan(z) over that range, where tan is increasing; an
 * end of Z that may lie beyond +-pi/2 gives +-inf. */
IVB_INLINE int ivb_atan(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (z.hi <= -IV_HALF_PI_HI || z.lo >= IV_HALF_PI_HI) return 0;
    const double lo = z.lo <= -IVB_HALF_PI_LO ? -INFINITY : ivb_tan_at(z.lo).lo;
    const double hi = z.hi >= IVB_HALF_PI_LO ? INFINITY : ivb_tan_at(z.hi).hi;
    return ivb_store(x, ivb_inter(*x, iv_make(lo, hi)));
}

/* ---- periodic functions -------------------------------------------------------------------- */
/* Whether x is narrow enough for the branches to be enumerated: bounds within +-IV_TRIG_LIMIT and a
 * width (rounded up) below `span` (a lower bound of 2 pi, or of pi for tan). */
IVB_INLINE int ivb_trig_narrow(iv x, double span) { return !iv_trig_huge(x) && x.hi - x.lo < span; }

/* The integers m whose branch [(m + s0) pi, (m + s1) pi] (s0 < s1) meets x: m from
 * ceil(x.lo / pi - s1) to floor(x.hi / pi - s0), from directed bounds of x / pi, so that the range may
 * hold one more integer at either end, never one less. |x| <= IV_TRIG_LIMIT keeps the conversions exact.
 * 0 when a bound of x / pi or an end of the range is NaN (no information: no range, which an empty loop
 * would take for "no branch"). */
IVB_INLINE int ivb_branches(iv x, double s0, double s1, double *m0, double *m1)
{
    const double lo = iv_over_pi_dn(x.lo), hi = iv_over_pi_up(x.hi);
    if (ivb_nan(lo) || ivb_nan(hi)) return 0; /* (a NaN converted to an integer is undefined) */
    *m0 = iv_ceil(-(s1 - lo));
    *m1 = iv_floor(hi - s0);
    return !ivb_nan(*m0) && !ivb_nan(*m1);
}

/* m pi + a, outward (m pi by directed products with the enclosure of pi); NaN when a part is. */
IVB_INLINE iv ivb_shift_pi(double m, iv a)
{
    const iv mpi = iv_mul(iv_make(m, m), iv_make(IV_PI_LO, IV_PI_HI));
    if (ivb_isnan(mpi) || ivb_isnan(a)) return ivb_unknown();
    return iv_add(mpi, a);
}

IVB_INLINE int ivb_odd(double m) { return ((int64_t)m & 1) != 0; }

/* z = cos(x): on the branch [m pi, (m + 1) pi], cos x = (-1)^m cos(x - m pi), so
 * x in m pi + acos((-1)^m Z'). The narrowed x (z, x without NaN), empty, or NaN (no information). */
IVB_INLINE iv ivb_cos_of(iv z, iv x)
{
    if (z.hi < -1.0 || z.lo > 1.0) return ivb_empty();
    if (!ivb_trig_narrow(x, 2.0 * IV_PI_LO)) return x;
    unsigned dom = 0u;
    const iv zc = iv_make(iv_fmax(z.lo, -1.0), iv_fmin(z.hi, 1.0));
    const iv a_even = iv_acos(zc, &dom), nzc = iv_neg(zc);
    if (ivb_isnan(a_even) || ivb_isnan(nzc)) return ivb_unknown();
    const iv a_odd = iv_acos(nzc, &dom);
    double m0, m1;
    if (ivb_isnan(a_odd) || !ivb_branches(x, 0.0, 1.0, &m0, &m1)) return ivb_unknown();
    iv r = ivb_empty();
    for (double m = m0; m <= m1; m += 1.0)
        r = ivb_hull(r, ivb_inter(x, ivb_shift_pi(m, ivb_odd(m) ? a_odd : a_even)));
    return r;
}

IVB_INLINE int ivb_cos(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    return ivb_store(x, ivb_cos_of(z, *x));
}

/* The hull of the pieces of x where sin is in z, before any other constraint: on the branch
 * [(m - 1/2) pi, (m + 1/2) pi], sin x = (-1)^m sin(x - m pi), so x in m pi + (-1)^m asin(Z'). With
 * `c` (when non-NULL), each piece is narrowed by cos x in *c before the hull (ivb_sincos). NaN (no
 * information) when a NaN was met. */
IVB_INLINE iv ivb_sin_pieces(iv z, iv x, const iv *c)
{
    unsigned dom = 0u;
    const iv a = iv_asin(iv_make(iv_fmax(z.lo, -1.0), iv_fmin(z.hi, 1.0)), &dom);
    double m0, m1;
    if (ivb_isnan(a) || !ivb_branches(x, -0.5, 0.5, &m0, &m1)) return ivb_unknown();
    iv r = ivb_empty();
    for (double m = m0; m <= m1; m += 1.0) {
        iv piece = ivb_inter(x, ivb_shift_pi(m, ivb_odd(m) ? iv_neg(a) : a));
        if (c != NULL && !ivb_is_empty(piece) && !ivb_isnan(piece)) piece = ivb_cos_of(*c, piece);
        r = ivb_hull(r, piece);
    }
    return r;
}

/* z = sin(x). */
IVB_INLINE int ivb_sin(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (z.hi < -1.0 || z.lo > 1.0) return 0;
    if (!ivb_trig_narrow(*x, 2.0 * IV_PI_LO)) return 1;
    return ivb_store(x, ivb_sin_pieces(z, *x, NULL));
}

/* s = sin(x) and c = cos(x) together: each branch piece of sin is narrowed by cos before the hull, so
 * that a piece where cos has the wrong sign is dropped (which ivb_sin then ivb_cos would keep when it
 * lies between two good ones). */
IVB_INLINE int ivb_sincos(iv s, iv c, iv *x)
{
    if (ivb_isnan(s) || ivb_isnan(c) || ivb_isnan(*x)) return 1;
    if (s.hi < -1.0 || s.lo > 1.0 || c.hi < -1.0 || c.lo > 1.0) return 0;
    if (!ivb_trig_narrow(*x, 2.0 * IV_PI_LO)) return 1;
    return ivb_store(x, ivb_sin_pieces(s, *x, &c));
}

/* z = tan(x), defined away from the poles (m + 1/2) pi: on the branch ((m - 1/2) pi, (m + 1/2) pi),
 * x in m pi + atan(Z). */
IVB_INLINE int ivb_tan(iv z, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*x)) return 1;
    if (!ivb_trig_narrow(*x, IV_PI_LO)) return 1;
    const iv a = iv_atan(z);
    double m0, m1;
    if (ivb_isnan(a) || !ivb_branches(*x, -0.5, 0.5, &m0, &m1)) return 1;
    iv r = ivb_empty();
    for (double m = m0; m <= m1; m += 1.0) r = ivb_hull(r, ivb_inter(*x, ivb_shift_pi(m, a)));
    return ivb_store(x, r);
}

/* ---- atan2 --------------------------------------------------------------------------------- */
/* z = atan2(y, x), the angle of (x, y) in (-pi, pi], undefined at (0, 0). The angles are split into
 * five closed sectors, in each of which the cone { (x, y) : atan2(y, x) in Z } is a linear relation
 * with a bounded slope t in [-1, 1] and a sign condition:
 *
 *     east   [-pi/4, pi/4]       x >= 0, y = x t, t = tan(angle)
 *     north  [pi/4, 3 pi/4]      y >= 0, x = y t, t = cot(angle) = tan(pi/2 - angle)
 *     west+  [3 pi/4, pi]        x <= 0, y = x t, t = tan(angle) in [-1, 0]
 *     west-  [-pi, -3 pi/4]      x <= 0, y = x t, t = tan(angle) in [0, 1]
 *     south  [-3 pi/4, -pi/4]    y <= 0, x = y t, t = cot(angle)
 *
 * For each sector that Z may meet, t is enclosed from the ends of Z inside the sector (the sector's
 * own end values, exactly +-1 or 0, where Z may reach past them), the product relation is contracted
 * as in ivb_mul, and the result is the hull of the sectors' boxes; a box reduced to the origin is
 * dropped. */

/* Bounds of tan (cot = 0) or cot (cot = 1) at the angle a, from iv_tan (cot a = tan(pi/2 - a)). */
IVB_INLINE iv ivb_slope_at(double a, int cot)
{
    unsigned dom = 0u;
    if (!cot) return iv_tan(iv_make(a, a), &dom);
    const iv d = iv_sub(iv_make(IVB_HALF_PI_LO, IV_HALF_PI_HI), iv_make(a, a));
    return ivb_isnan(d) ? ivb_unknown() : iv_tan(d, &dom);
}

/* The slopes t of the angles of Z in the sector [sa, sb] (sa_hi, sb_lo: the inner bounds of the
 * enclosures of its ends), where t goes monotonically from ta at sa to tb at sb (increasing for tan,
 * decreasing for cot). An end of Z strictly inside the enclosed sector gives its own slope; otherwise
 * the sector's end value. */
IVB_INLINE iv ivb_sector_slopes(iv z, double sa_hi, double sb_lo, double ta, double tb, int cot)
{
    double from_lo = ta, from_hi = tb; /* slope bounds from z.lo and from z.hi */
    if (z.lo > sa_hi) { const iv t = ivb_slope_at(z.lo, cot); from_lo = cot ? t.hi : t.lo; }
    if (z.hi < sb_lo) { const iv t = ivb_slope_at(z.hi, cot); from_hi = cot ? t.lo : t.hi; }
    if (cot) return ivb_inter(iv_make(from_hi, from_lo), iv_make(tb, ta));
    return ivb_inter(iv_make(from_lo, from_hi), iv_make(ta, tb));
}

/* The box of one sector: u is the coordinate with the sign condition (u >= 0 when positive, else
 * u <= 0), v = u t. Returns 0 when the sector holds no solution; 1 with u and v NaN (no information)
 * when a NaN was met. */
IVB_INLINE int ivb_sector_box(iv t, int positive, iv *u, iv *v)
{
    iv nv = ivb_unknown(), nu2 = ivb_unknown();
    if (!ivb_isnan(t)) {
        if (ivb_is_empty(t)) return 0;
        const iv nu = ivb_inter(*u, positive ? iv_make(0.0, INFINITY) : iv_make(-INFINITY, 0.0));
        if (ivb_is_empty(nu)) return 0;
        nv = ivb_inter(*v, iv_mul(nu, t));
        if (ivb_is_empty(nv)) return 0;
        nu2 = ivb_divrel(nv, t, nu);
        if (ivb_is_empty(nu2)) return 0;
    }
    *u = nu2;
    *v = nv;
    return 1;
}

IVB_INLINE int ivb_atan2(iv z, iv *y, iv *x)
{
    if (ivb_isnan(z) || ivb_isnan(*y) || ivb_isnan(*x)) return 1;
    /* sector: angle enclosures of its ends, slopes at its ends, cot or tan, x or y the signed one */
    static const struct { double sa_lo, sa_hi, sb_lo, sb_hi, ta, tb; int cot, on_x, positive; } sec[5] = {
        {-IVB_QUARTER_PI_HI, -IVB_QUARTER_PI_LO, IVB_QUARTER_PI_LO, IVB_QUARTER_PI_HI, -1.0, 1.0, 0, 1, 1},
        {IVB_QUARTER_PI_LO, IVB_QUARTER_PI_HI, IVB_3QUARTER_PI_LO, IVB_3QUARTER_PI_HI, 1.0, -1.0, 1, 0, 1},
        {IVB_3QUARTER_PI_LO, IVB_3QUARTER_PI_HI, IV_PI_LO, IV_PI_HI, -1.0, 0.0, 0, 1, 0},
        {-IV_PI_HI, -IV_PI_LO, -IVB_3QUARTER_PI_HI, -IVB_3QUARTER_PI_LO, 0.0, 1.0, 0, 1, 0},
        {-IVB_3QUARTER_PI_HI, -IVB_3QUARTER_PI_LO, -IVB_QUARTER_PI_HI, -IVB_QUARTER_PI_LO, 1.0, -1.0, 1, 0, 0},
    };
    iv rx = ivb_empty(), ry = ivb_empty();
    for (int s = 0; s < 5; s++) {
        if (z.hi < sec[s].sa_lo || z.lo > sec[s].sb_hi) continue; /* Z misses the sector */
        const iv t = ivb_sector_slopes(z, sec[s].sa_hi, sec[s].sb_lo, sec[s].ta, sec[s].tb, sec[s].cot);
        iv bx = *x, by = *y;
        if (sec[s].on_x ? ivb_sector_box(t, sec[s].positive, &bx, &by)
                        : ivb_sector_box(t, sec[s].positive, &by, &bx)) {
            rx = ivb_hull(rx, bx);
            ry = ivb_hull(ry, by);
        }
    }
    if (rx.lo == 0.0 && rx.hi == 0.0 && ry.lo == 0.0 && ry.hi == 0.0) return 0; /* the origin: outside the domain */
    return ivb_store2(x, rx, y, ry);
}

#endif /* IVCONTRACT_H */
