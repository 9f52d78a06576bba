/* ivfixed.h: what the generated code of a module hands to the fixed C (the .c files beside this header),
 * which is the same for every architecture: compiled once per toolchain and linked into every module.
 *
 * The generated code describes an architecture to the fixed C by tables of sizes and function pointers:
 * its interval programs (printed from the straight-line programs of generator/program/structure.py) and, for the
 * accuracy tests, the programs of J^-1. Everything here is hidden from the module's interface
 * (ivd_api.h).
 */
#ifndef IVFIXED_H
#define IVFIXED_H

#include <stddef.h>
#include <stdint.h>

#include "ivruntime.h"

#if defined(__GNUC__)
#define IVD_HIDDEN __attribute__((visibility("hidden")))
#else
#define IVD_HIDDEN
#endif

#define IVD_MAX1(n) ((n) > 0 ? (n) : 1)

/* ---- derivative-based forms (refine.c) ----------------------------------------------------------------
 * A program with outputs per owner (generator/program/structure.py `Owned`): for each owner o in mask,
 * OUT[o * stride + slot] encloses its outputs over the box X, OF[o] their domain flags (not 0: not to be
 * used). */
typedef void (*ivd_owned)(const iv *X, const uint64_t *mask, iv *OUT, unsigned *OF);

typedef struct {
    int np, nq, nc;          /* design parameters, pose parameters, constraints */
    int words;               /* 64-bit words of a constraint mask */
    int form_bits;           /* 1: the mean-value form, 2: monotonicity (3: both) */
    const int *strict;       /* nc: 1 where the constraint is g < 0 */
    ivd_owned value;         /* every constraint of mask over X = (design, pose), owner by owner */
    ivd_owned gradient;      /* d g_j / d x_v (stride np + nq) */
    ivd_owned gradient_design;  /* the same with the pose slots 0: for a pose that is a point */
    /* the guarded forms (nk = 0: none), see generator/program/refinement.py */
    int nk;                  /* guarded sub-expressions w_k = f_k(b_k) */
    int refine_words;        /* words of a mask of constraints or of guarded sub-expressions */
    const uint64_t *guards_of;  /* nc rows of refine_words: constraint j's guarded sub-expressions */
    ivd_owned args, args_grad, args_grad_design;  /* b_k over X, d b_k / d x (the pose slots 0) */
    ivd_owned apply;            /* u_k = f_k(b_k) from the enclosures of b */
    ivd_owned h, h_grad, h_grad_design;  /* H_j(x, u) over X x U, its gradient (stride np + nq + nk; the
                                          * pose slots 0) */
} ivd_refine_spec;

/* Tighten the enclosures G (domain flags D) of the constraints of mask m left undecided on the pair (P, Q)
 * (all of them when `all`), where g is defined and differentiable over the whole pair. Returns the pose
 * parameters (bits) in which every refined constraint is monotone over the pair. */
IVD_HIDDEN uint64_t ivd_refine_pair(const ivd_refine_spec *s, const iv *P, const iv *Q, const uint64_t *m, iv *G,
                                    const unsigned *D, int all);
/* The constraints of mask m left undecided (all when `all`) whose flags say "defined on part of the pair":
 * G[j] and D[j] replaced by their guarded form's enclosure and domain flags. */
IVD_HIDDEN void ivd_refine_guarded(const ivd_refine_spec *s, const iv *P, const iv *Q, const uint64_t *m, iv *G,
                                   unsigned *D, int all);

/* ---- accuracy and singularity (accuracy.c) ------------------------------------------------------------
 * A program of J^-1's entries (or of their derivatives by one parameter) in three parts, as
 * generator/program/structure.py `SidedProgram`: the design part once per design box, the pose part once per pose
 * box, the pair function A[i * NX + k] for the entries (0 where not written), *dom their domain flags. */
typedef void (*ivd_part)(const iv *X, iv *T, unsigned *F);
typedef void (*ivd_entries)(const iv *P, const iv *Q, const iv *DT, const unsigned *DF, const iv *PT,
                            const unsigned *PF, iv *A, unsigned *dom);

typedef struct {
    int ndt, ndf, npt, npf;  /* sizes of the design part (values, flags) and of the pose part */
    ivd_part design, pose;
    ivd_entries pair;
} ivd_sided;

typedef struct {
    int side;                /* 0: a design parameter, 1: a pose parameter */
    int index;               /* of the parameter on its side */
    ivd_sided program;       /* d J^-1 / d v over the pair */
} ivd_jinv_gradient;

typedef struct {
    int np, nq, na;          /* design and pose parameters; J^-1 is na x na */
    ivd_sided jinv;          /* J^-1 */
    int n_gradients;
    const ivd_jinv_gradient *gradients;  /* the parameters J^-1 depends on (the centred forms) */
    int split_depth;         /* cuts of the design box inside the certified test (0: none) */
    const unsigned char *design_read;    /* np: design parameters some program reads */
} ivd_accuracy_spec;

IVD_HIDDEN void ivd_accuracy_run(const ivd_accuracy_spec *s, size_t n,
                                 const double *plo, const double *phi, size_t np,
                                 const double *qlo, const double *qhi, size_t nq,
                                 const int64_t *pidx, const int64_t *qidx,
                                 const double *dx_lo, const double *dx_hi, const double *drho_lo,
                                 const double *drho_hi, int8_t *paper, int8_t *certified, int8_t *regular,
                                 double *elo, double *ehi, double *ulo, double *uhi,
                                 double *alo, double *ahi, double *jlo, double *jhi);

#endif /* IVFIXED_H */
