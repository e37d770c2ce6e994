/* The real residual of the frequency response's iterative refinement (freq.c): r = v - F x for
 * F = K + m2 M0 at one point, in double-double (one Dot2 per band entry) or in double. F is
 * formed in double-double block by block from the system's bands as the residual runs (no
 * copy of the band: the memory stays that of the model). Two builds of the same error-free transformations: with
 * the hardware fma (x86-64 with FMA, chosen at run time) and with Dekker's product; their
 * results are the same bit for bit. */
#ifndef PL_FREQ_KERNEL_H
#define PL_FREQ_KERNEL_H

#include <stddef.h>

#include "system.h"

typedef struct pl_fk {
    int n, k;            /* order and half bandwidth */
    int np;              /* n rounded up to whole blocks of rows (the rows past n are zero) */
    int hub;             /* bordered r operator: the hub's index (its row and column dense), or -1 (z band) */
    int fma;             /* 1: the fma build of the kernels (pl_fk_fma_available), 0: Dekker's */
    const pl_band *K, *M; /* the system's K and M0 (symmetric band storage) */
    double *dyn;         /* np: 1 on a dynamic coordinate, 0 on a condensed one (M0 acts on the former) */
    double m2hi, m2lo, om2; /* the point: m2 in double-double and |m2| */
    double *chi, *clo;   /* np: the hub column (= row) of the bordered operator, hub entry at hub */
    double *cab;         /* np: its term sizes */
    double *xp, *xa;     /* np + 2k: x and |x| with k zeros before and at least k after */
} pl_fk;

/* 1 when the processor has FMA and this build has the fma kernels. */
int pl_fk_fma_available(void);
/* For the bands K and M0 of order n, half bandwidth k (held, not copied: they must outlive f);
 * alg (n flags, or NULL) marks the condensed coordinates, whose rows and columns M0 leaves out. */
pl_status pl_fk_init(pl_fk *f, const pl_band *K, const pl_band *M0, const unsigned char *alg, pl_error *err);
void pl_fk_free(pl_fk *f);

/* The operator K + m2 M0 at one point, m2 = m2hi + m2lo. hub >= 0: the bordered operator in the
 * paper's coordinates, whose hub column (= row) is m2 (m + mlo) + kap, hub entry
 * m2 (J + Jlo) + kap_hh, and whose band leaves out the hub's row and column; hub < 0: the z band
 * (m etc. unused). */
void pl_fk_set(pl_fk *f, double m2hi, double m2lo, int hub, const double *m, const double *mlo, const double *kap,
               double J, double Jlo, double kap_hh);

/* r = v - F x in double-double (exact) or double; num = max sc |r|, den = max sc (|F||x| + |v|)
 * (|F| the term sizes of ab, cab). */
void pl_fk_residual(pl_fk *f, const double *v, const double *x, double *r, const double *sc, int exact,
                    double *num, double *den);

#endif
