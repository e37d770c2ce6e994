/* Sparse vectors: the nonzeros of one input column of B or one output row of C, in increasing
 * index order (so that sums over them run in the order of the dense loops they replace). */
#ifndef PL_SPARSE_H
#define PL_SPARSE_H

#include "internal.h"

typedef struct pl_spvec {
    int n;       /* stored nonzeros */
    int *idx;    /* n indices, increasing */
    double *val; /* n values */
} pl_spvec;

/* Stores the nonzeros of the dense x[0..len-1] (v's old contents freed). */
pl_status pl_spvec_from_dense(pl_spvec *v, const double *x, int len, pl_error *err);
void pl_spvec_free(pl_spvec *v);
/* sum of v_i x_i over the nonzeros, in index order. */
double pl_spvec_dot(const pl_spvec *v, const double *x);
/* y += a v. */
void pl_spvec_axpy(const pl_spvec *v, double a, double *y);
/* v as the dense x[0..len-1] (zeros elsewhere). */
void pl_spvec_to_dense(const pl_spvec *v, double *x, int len);

#endif
