/* ivcold.h: the interval primitives as calls, for generated code that is long and run less often (the
 * programs of J^-1 and of its derivatives): a translation unit that includes this header after ivruntime.h
 * calls one out-of-line copy of each primitive (prims.c) instead of inlining it, which makes it several
 * times faster to compile. The operations, and so the results, are the same: only the calls differ.
 */
#ifndef IVCOLD_H
#define IVCOLD_H

#include "ivfixed.h"

IVD_HIDDEN iv ivx_neg(iv x);
IVD_HIDDEN iv ivx_add(iv x, iv y);
IVD_HIDDEN iv ivx_sub(iv x, iv y);
IVD_HIDDEN iv ivx_mul(iv x, iv y);
IVD_HIDDEN iv ivx_sqr(iv x);
IVD_HIDDEN iv ivx_powi(iv x, int n);
IVD_HIDDEN iv ivx_inv(iv x, unsigned *dom);
IVD_HIDDEN iv ivx_div(iv x, iv y, unsigned *dom);
IVD_HIDDEN iv ivx_abs(iv x);
IVD_HIDDEN iv ivx_min(iv x, iv y);
IVD_HIDDEN iv ivx_max(iv x, iv y);
IVD_HIDDEN iv ivx_sqrt(iv x, unsigned *dom);
IVD_HIDDEN iv ivx_exp(iv x);
IVD_HIDDEN iv ivx_log(iv x, unsigned *dom);
IVD_HIDDEN iv ivx_powr(iv x, iv e, unsigned *dom);
IVD_HIDDEN void ivx_sincos(iv x, iv *s, iv *c);
IVD_HIDDEN iv ivx_sin(iv x);
IVD_HIDDEN iv ivx_cos(iv x);
IVD_HIDDEN iv ivx_tan(iv x, unsigned *dom);
IVD_HIDDEN iv ivx_asin(iv x, unsigned *dom);
IVD_HIDDEN iv ivx_acos(iv x, unsigned *dom);
IVD_HIDDEN iv ivx_atan(iv x);
IVD_HIDDEN iv ivx_atan2(iv y, iv x, unsigned *dom);

#ifndef IVCOLD_DEFINE /* (prims.c defines the copies, from the inline primitives) */
#define iv_neg ivx_neg
#define iv_add ivx_add
#define iv_sub ivx_sub
#define iv_mul ivx_mul
#define iv_sqr ivx_sqr
#define iv_powi ivx_powi
#define iv_inv ivx_inv
#define iv_div ivx_div
#define iv_abs ivx_abs
#define iv_min ivx_min
#define iv_max ivx_max
#define iv_sqrt ivx_sqrt
#define iv_exp ivx_exp
#define iv_log ivx_log
#define iv_powr ivx_powr
#define iv_sincos ivx_sincos
#define iv_sin ivx_sin
#define iv_cos ivx_cos
#define iv_tan ivx_tan
#define iv_asin ivx_asin
#define iv_acos ivx_acos
#define iv_atan ivx_atan
#define iv_atan2 ivx_atan2
#endif

#endif /* IVCOLD_H */
