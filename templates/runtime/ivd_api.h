/* ivd_api.h: the C interface of every module ivdesign builds (plain C, the same for every architecture).
 *
 * A module is a shared library exporting the functions below (and nothing else: everything else is
 * hidden). Python loads it with cffi in ABI mode (generator/build/module.py) from the declarations between
 * the two markers below, which carry no preprocessor line.
 *
 * Layout: structure of arrays. A batch holds n (design box, pose box) pairs. Design boxes are given as
 * plo, phi of NP rows of np entries (row k = parameter k); pose boxes as qlo, qhi of NQ rows of nq
 * entries. Pair i uses design box pidx[i] and pose box qidx[i] (or box i when the index is NULL).
 * mask holds NW = ceil(NC / 64) rows of n words: bit j of word j/64 says constraint j is to be
 * evaluated (NULL: all). Outputs are NC rows of n entries; any output pointer may be NULL.
 *
 *   glo, ghi   enclosure of g_j over the points of the pair where g_j is defined (NaN: defined nowhere,
 *              or not evaluated)
 *   status     -1 violated (g_j > 0 wherever defined, or defined nowhere), 1 satisfied (g_j <= 0 and
 *              defined everywhere), 0 undecided, 2 not evaluated
 *   cls        per pair: -1 if some evaluated constraint is violated, 1 if all are satisfied, else 0
 *   undecided  NW rows of n words: the evaluated constraints left undecided
 *
 * The operations on pose parameters alone can be computed once per pose box with ivd_pose_part (qt:
 * ivd_pose_part_size() intervals [lo, hi] per box, qf: ivd_pose_flags_size() flags per box) and handed
 * to ivd_eval, whose pose index then refers to them too; with qt = NULL ivd_eval computes them itself.
 * The operations on design parameters alone are computed once per run of consecutive pairs sharing a
 * design box.
 *
 * A module generated with derivative-based forms tightens the enclosures of constraints left
 * undecided by the natural one (refine_all = 0), or of every evaluated constraint (refine_all = 1,
 * to measure the forms); without them refine_all is ignored. monotone (n words, may be NULL) then
 * receives, per pair, the pose parameters (bit k: pose parameter k) in which every refined constraint
 * is monotone over the pair (0 without derivative forms).
 *
 * ivd_meta() is a JSON text describing what shapes the module (names, constraints, form); ivd_key() the
 * key the module was built under (generator/build/compile.py).
 *
 * Accuracy and singularity (modules of architectures that declare actuators or an inverse Jacobian; the
 * others do not export ivd_accuracy). J^-1 has NA rows (actuators) and NX = NA columns (error
 * coordinates). Pairs as for ivd_eval. The requirement: every pose error |Delta X_k| <= DeltaX_k whenever
 * every actuator error |Delta rho_i| <= Delta rho^m_i; dx_lo, dx_hi (NX) and drho_lo, drho_hi (NA)
 * enclose those bounds (equal for doubles). Per pair, -1 / 0 / 1 as for constraints (violated everywhere
 * in the pair / undecided / satisfied):
 *   paper      the paper's F_a (section 5): U_i = sum_k |J^-1_ik| DeltaX_k against Delta rho^m_i; a
 *              necessary condition of the requirement, not a sufficient one
 *   certified  the requirement itself: sum_i |J_ki| Delta rho^m_i <= DeltaX_k, J = (J^-1)^-1 enclosed by
 *              preconditioned interval Gauss elimination; undecided when regularity is not proved
 *   regular    1: J^-1 proved regular over the whole pair; -1: for every design of the box, J^-1 is
 *              singular at some pose of the box (a proved sign change of det J^-1); 0 otherwise
 * Optional outputs (NULL to skip): elo, ehi (NX rows of n) the worst pose error sum_i |J_ki| Delta rho^m_i;
 * ulo, uhi (NA rows) the paper's U_i; alo, ahi (NA * NX rows, entry (i, k) in row i * NX + k) J^-1;
 * jlo, jhi (NX * NA rows, entry (k, i) in row k * NA + i) J. NaN where not proved or not defined.
 *
 * The solver's bookkeeping between evaluations (templates/runtime/bookkeeping.c): pairs sorted by owner,
 * masks of `words` rows.
 *
 * ivd_contract narrows design boxes by forward-backward propagation on a constraint tape
 * (templates/runtime/contract.c, generator/program/tape.py); ivd_contract_tape is the module's own (the
 * constraints in the module's form, generated in <name>_contract.c).
 *
 * ivd_tape runs a program given as data (templates/runtime/tape.c, generator/program/tape.py) on n boxes of its
 * n_in inputs (xlo, xhi: n_in rows of n): glo, ghi, dom (n_out rows of n) receive each output's enclosure
 * and domain flags, as ivd_eval's for the same program.
 */
#ifndef IVD_API_H
#define IVD_API_H

#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define IVD_EXPORT __attribute__((visibility("default")))
#else
#define IVD_EXPORT
#endif

/* cdef begin */
IVD_EXPORT const char *ivd_meta(void);
IVD_EXPORT const char *ivd_key(void);
IVD_EXPORT void ivd_eval(size_t n,
              const double *plo, const double *phi, size_t np,
              const double *qlo, const double *qhi, size_t nq,
              const int64_t *pidx, const int64_t *qidx, const uint64_t *mask,
              const double *qt, const unsigned *qf, int refine_all,
              double *glo, double *ghi, int8_t *status, int8_t *cls, uint64_t *undecided,
              uint64_t *monotone);
IVD_EXPORT void ivd_pose_part(size_t n, const double *qlo, const double *qhi, size_t nq, double *qt, unsigned *qf);
IVD_EXPORT size_t ivd_pose_part_size(void);
IVD_EXPORT size_t ivd_pose_flags_size(void);
IVD_EXPORT void ivd_point(size_t n, const double *p, size_t np, const double *q, size_t nq,
               const int64_t *pidx, const int64_t *qidx, double *g);
IVD_EXPORT void ivd_accuracy(size_t n,
                  const double *plo, const double *phi, size_t np,
                  const double *qlo, const double *qhi, size_t nq,
                  const int64_t *pidx, const int64_t *qidx,
                  const double *dx_lo, const double *dx_hi, const double *drho_lo, const double *drho_hi,
                  int8_t *paper, int8_t *certified, int8_t *regular,
                  double *elo, double *ehi, double *ulo, double *uhi,
                  double *alo, double *ahi, double *jlo, double *jhi);
IVD_EXPORT void ivd_pose_axes(size_t k, size_t ns, size_t stride, size_t words, const int64_t *owner,
                   const int64_t *piece, const double *tlo, const double *thi, const uint8_t *inside,
                   const double *varpi, const double *range, double factor, const double *design_rel,
                   const uint64_t *mask, const uint64_t *prefer, const uint64_t *monotone,
                   int64_t *axis, uint8_t *worth);
IVD_EXPORT void ivd_triage(size_t k, size_t words, const int64_t *owner, const int64_t *piece, const uint8_t *inside,
                const int8_t *cls, const uint8_t *splittable, const uint8_t *fresh, const uint64_t *mask,
                const uint64_t *und, int scan_on, uint8_t *infeasible, uint8_t *must_bisect,
                uint64_t *new_mask, int8_t *action, int64_t *counts);
IVD_EXPORT size_t ivd_regroup(size_t k, size_t words, size_t m, const int64_t *owner, const int64_t *piece,
                   const uint64_t *new_mask, const int8_t *action, size_t cut, const uint8_t *half_kept,
                   const int64_t *half_piece, size_t total, int64_t *out_owner, int64_t *out_piece,
                   uint64_t *out_mask, int64_t *count);
IVD_EXPORT size_t ivd_inherit(size_t k, size_t words, const int64_t *owner, const int64_t *piece, const uint64_t *mask,
                   const int64_t *new_index, int copies, size_t total, int64_t *out_owner, int64_t *out_piece,
                   uint64_t *out_mask);
IVD_EXPORT void ivd_tape(size_t n_ops, const int32_t *ops, size_t n_slots, size_t n_in, const double *klo,
              const double *khi, size_t nk, size_t n_flags, size_t n_out, const int32_t *out_slot,
              const int32_t *flag_start, const int32_t *flag_index, size_t n, const double *xlo,
              const double *xhi, double *glo, double *ghi, unsigned *dom);
/* A constraints tape with owners, for contraction (generator/program/tape.py ContractTape): each module's own in
 * <name>_contract.c (ivd_contract_tape), or one made by Python (tests). */
typedef struct {
    size_t n_ops, words, n_slots, n_in, nk, n_flags, nc, ng, n_design;
    const int32_t *ops;          /* n_ops x 5: code, target, a, b, flag (tape.c) */
    const uint64_t *owners;      /* n_ops x words: the owners each operation is computed for */
    const double *klo, *khi;     /* constants, in slots n_in .. n_in + nk - 1 */
    const int32_t *root;         /* nc + ng: the slot each owner's relation bears on */
    const double *guard_lo, *guard_hi; /* ng: where a guard's argument leaves its function's domain */
    const int32_t *guard_flag;   /* ng: the domain flag of the guard's operation */
    const int32_t *cflag_start, *cflag_index;   /* constraint j's domain flags (CSR) */
    const int32_t *cguard_start, *cguard_index; /* constraint j's guards (CSR) */
    const int32_t *strict;       /* nc: 1 where constraint j is g < 0 */
} ivd_ctape;
IVD_EXPORT const ivd_ctape *ivd_contract_tape(void);
IVD_EXPORT void ivd_contract(const ivd_ctape *t, size_t n, const int64_t *owner, size_t m, const double *plo,
                             const double *phi, const double *qlo, const double *qhi, const uint64_t *mask,
                             size_t cwords, const uint8_t *outer, const uint8_t *no_inner, int passes,
                             double enough, const void *gradient, const double *shave_below, double *olo,
                             double *ohi, double *ilo, double *ihi, int64_t *cut_item, double *cut_at);
/* The module's derivative programs for the gradient step of ivd_contract (NULL: a module without a
 * derivative form). */
IVD_EXPORT const void *ivd_gradient_programs(void);
/* cdef end */

#endif /* IVD_API_H */
