/* tape.c: a straight-line interval program run from data (a tape) instead of compiled code.
 *
 * generator/tape.py writes a program of generator/program.py as arrays: each operation one runtime call,
 * as in the generated C, with its operands as slots of one array of intervals (the inputs, then the
 * constants, then the temporaries). Running a tape calls the same primitives in the same order as the
 * compiled code, so it gives the same enclosures, bit for bit (tests/test_tape.py), with nothing to
 * compile: `ivdesign forms` measures the rewritten forms of a constraint this way.
 */
#include "ivd_api.h"
#include "ivfixed.h"

/* The operation codes (generator/tape.py OPS, in this order). */
enum {
    T_ADD, T_SUB, T_NEG, T_MUL, T_DIV, T_INV, T_SQR, T_POWI, T_POWR, T_SQRT, T_EXP, T_LOG,
    T_SIN, T_COS, T_SINCOS, T_TAN, T_ASIN, T_ACOS, T_ATAN, T_ABS, T_MIN, T_MAX, T_ATAN2, T_COUNT
};

/* One operation: code, target slot, argument slots a and b (b: the second target of sincos, the power of
 * powi), and the index of its domain flag (-1: none). */
#define T_FIELDS 5

static __attribute__((noinline)) void tape_batch(size_t n_ops, const int32_t *ops, size_t n_slots,
                                                 size_t n_in, const double *klo, const double *khi, size_t nk,
                                                 size_t n_flags, size_t n_out, const int32_t *out_slot,
                                                 const int32_t *flag_start, const int32_t *flag_index,
                                                 size_t n, const double *xlo, const double *xhi,
                                                 double *glo, double *ghi, unsigned *dom)
{
    iv S[IVD_MAX1(n_slots)];
    unsigned F[IVD_MAX1(n_flags)];
    for (size_t k = 0; k < nk; k++) S[n_in + k] = iv_make(klo[k], khi[k]);
    for (size_t i = 0; i < n; i++) {
        for (size_t k = 0; k < n_in; k++) S[k] = iv_make(xlo[k * n + i], xhi[k * n + i]);
        for (size_t f = 0; f < n_flags; f++) F[f] = 0u;
        for (size_t o = 0; o < n_ops; o++) {
            const int32_t *op = ops + o * T_FIELDS;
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
        for (size_t o = 0; o < n_out; o++) {
            unsigned f = 0u;
            for (int32_t k = flag_start[o]; k < flag_start[o + 1]; k++) f |= F[flag_index[k]];
            const iv g = S[out_slot[o]];
            dom[o * n + i] = f;
            glo[o * n + i] = (f & IV_UNDEFINED) ? NAN : g.lo;
            ghi[o * n + i] = (f & IV_UNDEFINED) ? NAN : g.hi;
        }
    }
}

void ivd_tape(size_t n_ops, const int32_t *ops, size_t n_slots, size_t n_in, const double *klo,
              const double *khi, size_t nk, size_t n_flags, size_t n_out, const int32_t *out_slot,
              const int32_t *flag_start, const int32_t *flag_index, size_t n, const double *xlo,
              const double *xhi, double *glo, double *ghi, unsigned *dom)
{
    const iv_fpstate saved = iv_enter(FE_UPWARD);
    tape_batch(n_ops, ops, n_slots, n_in, klo, khi, nk, n_flags, n_out, out_slot, flag_start, flag_index, n, xlo,
               xhi, glo, ghi, dom);
    iv_leave(saved);
}
