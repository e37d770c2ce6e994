/* Banded matrices (half bandwidth k) in LAPACK's general band layout, and their LU factors. */
#ifndef PL_BAND_H
#define PL_BAND_H

#include "internal.h"
#include <complex.h>

typedef struct pl_band {
    int n, k;  /* order, half bandwidth */
    double *a; /* (2k+1) x n: entry (i, j), |i-j| <= k, at a[(k + i - j) + (2k+1) j] */
} pl_band;

#define PL_BAND_AT(B, i, j) \
    ((B)->a[(size_t)((B)->k + (i) - (j)) + (size_t)(2 * (B)->k + 1) * (size_t)(j)])

pl_status pl_band_init(pl_band *b, int n, int k, pl_error *err);
void pl_band_free(pl_band *b);
int pl_band_inside(const pl_band *b, int i, int j);
double pl_band_get(const pl_band *b, int i, int j); /* 0 outside the band */
void pl_band_add(pl_band *b, int i, int j, double v); /* i, j must lie inside the band */
void pl_band_gemv(const pl_band *b, const double *x, double *y); /* y = A x */
double pl_band_dot(const pl_band *b, const double *x, const double *y); /* x^T A y */

/* Real LU factor (dgbtrf) of a band matrix of half bandwidth k. */
typedef struct pl_bandlu {
    int n, k;
    double *ab; /* (3k+1) x n */
    int *ipiv;
} pl_bandlu;

pl_status pl_bandlu_init(pl_bandlu *f, int n, int k, pl_error *err);
void pl_bandlu_free(pl_bandlu *f);
void pl_bandlu_zero(pl_bandlu *f);
#define PL_BANDLU_AT(F, i, j) \
    ((F)->ab[(size_t)(2 * (F)->k + (i) - (j)) + (size_t)(3 * (F)->k + 1) * (size_t)(j)])
/* Factors in place; PL_E_NUMERIC with the pivot's index when singular. */
pl_status pl_bandlu_factor(pl_bandlu *f, pl_error *err);
/* Solves A X = B for nrhs columns of length n stored one after another. */
void pl_bandlu_solve(const pl_bandlu *f, double *b, int nrhs);

/* Complex LU factor (zgbtrf). */
typedef struct pl_zbandlu {
    int n, k;
    double complex *ab;
    int *ipiv;
} pl_zbandlu;

pl_status pl_zbandlu_init(pl_zbandlu *f, int n, int k, pl_error *err);
void pl_zbandlu_free(pl_zbandlu *f);
void pl_zbandlu_zero(pl_zbandlu *f);
pl_status pl_zbandlu_factor(pl_zbandlu *f, pl_error *err);
void pl_zbandlu_solve(const pl_zbandlu *f, double complex *b, int nrhs);

#endif
