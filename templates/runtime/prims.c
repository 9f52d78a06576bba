/* prims.c: one out-of-line copy of each interval primitive of ivruntime.h, for the code that includes
 * ivcold.h. Each is the inline primitive itself; sin and cos also remember their last arguments. */
#include <string.h>

#define IVCOLD_DEFINE
#include "ivcold.h"

iv ivx_neg(iv x) { return iv_neg(x); }
iv ivx_add(iv x, iv y) { return iv_add(x, y); }
iv ivx_sub(iv x, iv y) { return iv_sub(x, y); }
iv ivx_mul(iv x, iv y) { return iv_mul(x, y); }
iv ivx_sqr(iv x) { return iv_sqr(x); }
iv ivx_powi(iv x, int n) { return iv_powi(x, n); }
iv ivx_inv(iv x, unsigned *dom) { return iv_inv(x, dom); }
iv ivx_div(iv x, iv y, unsigned *dom) { return iv_div(x, y, dom); }
iv ivx_abs(iv x) { return iv_abs(x); }
iv ivx_min(iv x, iv y) { return iv_min(x, y); }
iv ivx_max(iv x, iv y) { return iv_max(x, y); }
iv ivx_sqrt(iv x, unsigned *dom) { return iv_sqrt(x, dom); }
iv ivx_exp(iv x) { return iv_exp(x); }
iv ivx_log(iv x, unsigned *dom) { return iv_log(x, dom); }
iv ivx_powr(iv x, iv e, unsigned *dom) { return iv_powr(x, e, dom); }

/* The derivative forms run the cold programs many times per pair, on boxes that share most of their
 * parameters (the pair's midpoint, its faces), and every program starts with the sines and cosines of
 * the same angles: a small table per thread, keyed by the bits of both ends, returns the enclosure the
 * inline primitive computed for the same argument. The result is the same, bit for bit, because every
 * entry point that runs these programs computes under upward rounding (iv_enter): the table never
 * holds a result of another rounding mode. */
#define IVX_TRIG_MEMO 256 /* a power of 2 */
typedef struct { uint64_t lo, hi; iv s, c; int full; } ivx_trig_entry;
static _Thread_local ivx_trig_entry ivx_trig_memo[IVX_TRIG_MEMO];

void ivx_sincos(iv x, iv *s, iv *c)
{
    uint64_t lo, hi;
    memcpy(&lo, &x.lo, sizeof lo);
    memcpy(&hi, &x.hi, sizeof hi);
    uint64_t h = lo * 0x9e3779b97f4a7c15ULL ^ hi * 0xc2b2ae3d27d4eb4fULL;
    h ^= h >> 32;
    ivx_trig_entry *e = &ivx_trig_memo[(h ^ (h >> 16)) & (IVX_TRIG_MEMO - 1)];
    if (!(e->full && e->lo == lo && e->hi == hi)) {
        iv_sincos(x, &e->s, &e->c);
        e->lo = lo;
        e->hi = hi;
        e->full = 1;
    }
    *s = e->s;
    *c = e->c;
}
iv ivx_sin(iv x) { iv s, c; ivx_sincos(x, &s, &c); return s; }
iv ivx_cos(iv x) { iv s, c; ivx_sincos(x, &s, &c); return c; }
iv ivx_tan(iv x, unsigned *dom) { return iv_tan(x, dom); }
iv ivx_asin(iv x, unsigned *dom) { return iv_asin(x, dom); }
iv ivx_acos(iv x, unsigned *dom) { return iv_acos(x, dom); }
iv ivx_atan(iv x) { return iv_atan(x); }
iv ivx_atan2(iv y, iv x, unsigned *dom) { return iv_atan2(y, x, dom); }
