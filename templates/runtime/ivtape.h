/* ivtape.h: one operation of a tape (generator/program/tape.py), for the tape runner (tape.c) and the
 * contractors (contract.c): the same primitives in the same order as the generated C.
 */
#ifndef IVTAPE_H
#define IVTAPE_H

#include "ivfixed.h"

/* The operation codes (generator/program/tape.py OPS, in this order). */
enum {
    T_ADD, T_SUB, T_NEG, T_MUL, T_DIV, T_INV, T_SQR, T_POWI, T_POWR, T_SQRT, T_EXP, T_LOG,
    T_SIN, T_COS, T_SINCOS, T_TAN, T_ASIN, T_ACOS, T_ATAN, T_ABS, T_MIN, T_MAX, T_ATAN2, T_COUNT
};

/* One operation: code, target slot, argument slots a and b (b: the second target of sincos, the power of
 * powi), and the index of its domain flag (-1: none). */
#define T_FIELDS 5

/* Run operation `op` on the slots S, or-ing its domain flags into F. */
static inline void tape_op(const int32_t *op, iv *S, unsigned *F)
{
    const int t = op[1], a = op[2], b = op[3];
    unsigned spare = 0u, *d = op[4] >= 0 ? &F[op[4]] : &spare;
    switch (op[0]) {
    case T_ADD: S[t] = iv_add(S[a], S[b]); break;
    case T_SUB: S[t] = iv_sub(S[a], S[b]); break;
    case T_NEG: S[t] = iv_neg(S[a]); break;
    case T_MUL: S[t] = iv_mul(S[a], S[b]); break;
    case T_DIV: S[t] = iv_div(S[a], S[b], d); break;
    case T_INV: S[t] = iv_inv(S[a], d); break;
    case T_SQR: S[t] = iv_sqr(S[a]); break;
    case T_POWI: S[t] = iv_powi(S[a], b); break;
    case T_POWR: S[t] = iv_powr(S[a], S[b], d); break;
    case T_SQRT: S[t] = iv_sqrt(S[a], d); break;
    case T_EXP: S[t] = iv_exp(S[a]); break;
    case T_LOG: S[t] = iv_log(S[a], d); break;
    case T_SIN: S[t] = iv_sin(S[a]); break;
    case T_COS: S[t] = iv_cos(S[a]); break;
    case T_SINCOS: iv_sincos(S[a], &S[t], &S[b]); break;
    case T_TAN: S[t] = iv_tan(S[a], d); break;
    case T_ASIN: S[t] = iv_asin(S[a], d); break;
    case T_ACOS: S[t] = iv_acos(S[a], d); break;
    case T_ATAN: S[t] = iv_atan(S[a]); break;
    case T_ABS: S[t] = iv_abs(S[a]); break;
    case T_MIN: S[t] = iv_min(S[a], S[b]); break;
    case T_MAX: S[t] = iv_max(S[a], S[b]); break;
    case T_ATAN2: S[t] = iv_atan2(S[a], S[b], d); break;
    default: S[t] = iv_entire(); break;  /* (not written by tape.py) */
    }
}

#endif /* IVTAPE_H */
