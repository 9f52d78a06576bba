/* tape.c: a straight-line interval program run from data (a tape) instead of compiled code.
 *
 * generator/program/tape.py writes a program of generator/program/structure.py as arrays: each operation
 * one runtime call, as in the generated C, with its operands as slots of one array of intervals (the
 * inputs, then the constants, then the temporaries). Running a tape calls the same primitives in the same
 * order as the compiled code, so it gives the same enclosures, bit for bit (tests/test_tape.py), with
 * nothing to compile: `ivdesign forms` measures the rewritten forms of a constraint this way.
 */
#include "ivd_api.h"
#include "ivfixed.h"
#include "ivtape.h"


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
        for (size_t o = 0; o < n_ops; o++) tape_op(ops + o * T_FIELDS, S, F);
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
