/* prims.c: one out-of-line copy of each interval primitive of ivruntime.h, for the code that includes
 * ivcold.h. Each is the inline primitive itself. */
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
void ivx_sincos(iv x, iv *s, iv *c) { iv_sincos(x, s, c); }
iv ivx_sin(iv x) { return iv_sin(x); }
iv ivx_cos(iv x) { return iv_cos(x); }
iv ivx_tan(iv x, unsigned *dom) { return iv_tan(x, dom); }
iv ivx_asin(iv x, unsigned *dom) { return iv_asin(x, dom); }
iv ivx_acos(iv x, unsigned *dom) { return iv_acos(x, dom); }
iv ivx_atan(iv x) { return iv_atan(x); }
iv ivx_atan2(iv y, iv x, unsigned *dom) { return iv_atan2(y, x, dom); }
