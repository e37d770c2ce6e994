/* Band matrices of half bandwidth k: symmetric ones stored as their lower band (pl_band), their
 * Cholesky factors (pl_bandchol), and general LU factors, real and complex (pl_bandlu, pl_zbandlu,
 * LAPACK's general band layout). */
#ifndef PL_BAND_H
#define PL_BAND_H

#include "internal.h"
#include <complex.h>

/* Symmetric band matrix: only the lower triangle is stored, in LAPACK's 'L' band layout (the
 * layout dpbtrf takes), (k+1) x n doubles instead of (2k+1) x n. PL_BAND_AT(B, i, j) reads or
 * writes entry (i, j) of either triangle (both name the same stored value). */
typedef struct pl_band {
    int n, k;  /* order, half bandwidth */
    double *a; /* (k+1) x n: entry (i, j), 0 <= i-j <= k, at a[(i - j) + (k+1) j] */
} pl_band;

static inline size_t pl_band_index(int k, int i, int j)
{
    return i >= j ? (size_t)(i - j) + (size_t)(k + 1) * (size_t)j
                  : (size_t)(j - i) + (size_t)(k + 1) * (size_t)i;
}
#define PL_BAND_AT(B, i, j) ((B)->a[pl_band_index((B)->k, (i), (j))])

pl_status pl_band_init(pl_band *b, int n, int k, pl_error *err);
void pl_band_free(pl_band *b);
size_t pl_band_size(const pl_band *b); /* stored doubles, (k+1) n */
int pl_band_inside(const pl_band *b, int i, int j);
double pl_band_get(const pl_band *b, int i, int j); /* 0 outside the band */
/* Adds v to entry (i, j), i, j inside the band, for assembly of both triangles of a symmetric
 * matrix: the add to the lower triangle (i >= j) is kept, the mirrored one (i < j) dropped. */
void pl_band_add(pl_band *b, int i, int j, double v);
void pl_band_gemv(const pl_band *b, const double *x, double *y); /* y = A x */
double pl_band_dot(const pl_band *b, const double *x, const double *y); /* x^T A y */

/* Band Cholesky factor A = L L^T (dpbtrf, lower) of a symmetric positive definite band matrix. */
typedef struct pl_bandchol {
    int n, k;
    double *ab; /* (k+1) x n, the pl_band layout: A's lower triangle before, L after factoring
                 * with its diagonal held as 1 / L_jj (the solves multiply) */
} pl_bandchol;

pl_status pl_bandchol_init(pl_bandchol *f, int n, int k, pl_error *err);
void pl_bandchol_free(pl_bandchol *f);
#define PL_BANDCHOL_AT(F, i, j) ((F)->ab[(size_t)((i) - (j)) + (size_t)((F)->k + 1) * (size_t)(j)]) /* i >= j */
/* Factors in place; PL_E_NUMERIC with the failing minor's index when not positive definite. */
pl_status pl_bandchol_factor(pl_bandchol *f, pl_error *err);
/* Solves A X = B for nrhs columns of length n stored one after another. */
void pl_bandchol_solve(const pl_bandchol *f, double *b, int nrhs);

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

/* The same with complex right-hand sides (a real matrix): real and imaginary parts in one sweep. */
void pl_bandlu_solve_complex(const pl_bandlu *f, double complex *b, int nrhs);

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

/* Factors written out for narrow bands (the frequency responses' k = 5): the unblocked
 * dgbtf2/zgbtf2 algorithm (partial pivoting, the same layout and ipiv, so the solves above
 * apply) without one BLAS call per column; the complex pivot is the largest |re| + |im| (as
 * izamax), and no complex library call is made in the loops. The fill-in rows of ab need not be
 * zero on entry. PL_E_NUMERIC with the first zero pivot's index when singular. */
pl_status pl_bandlu_factor_narrow(pl_bandlu *f, pl_error *err);
pl_status pl_zbandlu_factor_narrow(pl_zbandlu *f, pl_error *err);
/* pl_zbandlu_solve of one right-hand side in real arithmetic (no complex division call). */
void pl_zbandlu_solve_narrow(const pl_zbandlu *f, double complex *b);

#endif
