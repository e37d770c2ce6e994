/* The matrix exponential of a small dense matrix without allocation (c2d.c): the scaling and
 * squaring of pl_c2d (balancing, Pade 13) with plain loops instead of BLAS and LAPACK calls,
 * for the many tiny blocks of the exact simulation. */
#ifndef PL_EXPM_SMALL_H
#define PL_EXPM_SMALL_H

#include "internal.h"

#define PL_EXPM_SMALL_MAX 16

/* E = expm(A h), A and E N x N column-major, 1 <= N <= PL_EXPM_SMALL_MAX. */
pl_status pl_expm_small(int N, const double *A, double h, double *E, pl_error *err);

#endif
