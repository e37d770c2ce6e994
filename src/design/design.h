/* Private helpers of the control design routines (src/design): the SLICOT and LAPACK entry
 * points they call, input checks with one-line messages, eigenvalues and the stabilizability test
 * shared by the Riccati, LQG and balanced truncation code.
 *
 * SLICOT (Debian libslicot, Fortran 77) is called through the gfortran ABI: lowercase name with a
 * trailing underscore, every argument by pointer, INTEGER and LOGICAL as int, and one hidden
 * length (size_t) per CHARACTER argument appended after the last argument, in order.
 */
#ifndef PL_DESIGN_H
#define PL_DESIGN_H

#include "internal.h"

#include <stddef.h>

/* X of the continuous ARE  Q + A'X + XA - (N + XB) R^-1 (N + XB)' = 0  or the discrete ARE
 * X = A'XA - (N + A'XB)(R + B'XB)^-1 (N + A'XB)' + Q, by the generalized Schur method
 * (deflating subspaces of the extended pencil). */
void sb02od_(const char *dico, const char *jobb, const char *fact, const char *uplo,
             const char *jobl, const char *sort, const int *n, const int *m, const int *p,
             const double *a, const int *lda, const double *b, const int *ldb, double *q,
             const int *ldq, double *r, const int *ldr, double *l, const int *ldl, double *rcond,
             double *x, const int *ldx, double *alfar, double *alfai, double *beta, double *s,
             const int *lds, double *t, const int *ldt, double *u, const int *ldu,
             const double *tol, int *iwork, double *dwork, const int *ldwork, int *bwork,
             int *info, size_t dico_len, size_t jobb_len, size_t fact_len, size_t uplo_len,
             size_t jobl_len, size_t sort_len);

/* Orthogonal controllability staircase form of (A, B): Z' A Z = [Ac *; 0 Au], Z' B = [Bc; 0]. */
void ab01nd_(const char *jobz, const int *n, const int *m, double *a, const int *lda, double *b,
             const int *ldb, int *ncont, int *indcon, int *nblk, double *z, const int *ldz,
             double *tau, const double *tol, int *iwork, double *dwork, const int *ldwork,
             int *info, size_t jobz_len);

/* Balanced truncation (square root B & T) of the ALPHA-stable part, the ALPHA-unstable part
 * kept: A = blockdiag(Au, Ar_s) on exit. */
void ab09md_(const char *dico, const char *job, const char *equil, const char *ordsel,
             const int *n, const int *m, const int *p, int *nr, const double *alpha, double *a,
             const int *lda, double *b, const int *ldb, double *c, const int *ldc, int *ns,
             double *hsv, const double *tol, int *iwork, double *dwork, const int *ldwork,
             int *iwarn, int *info, size_t dico_len, size_t job_len, size_t equil_len,
             size_t ordsel_len);

/* Column-major element (i, j) of a matrix with leading dimension ld. */
#define PL_AT(a, ld, i, j) ((a)[(size_t)(i) + (size_t)(ld) * (size_t)(j)])

/* Argument checks; each returns PL_OK or PL_E_INVALID with "WHO: ..." naming the matrix. */
pl_status pl_design_check_size(const char *who, const char *name, int value, int min,
                               pl_error *err);
pl_status pl_design_check_ts(const char *who, double Ts, pl_error *err);
/* A non-NULL rows x cols matrix of finite numbers. */
pl_status pl_design_check_finite(const char *who, const char *name, const double *a, int rows,
                                 int cols, pl_error *err);
/* Symmetric to 1e-10 of its largest entry. */
pl_status pl_design_check_symmetric(const char *who, const char *name, const double *a, int n,
                                    pl_error *err);
/* R symmetric positive definite (Cholesky) and [Q N; N' R] positive semidefinite (the smallest
 * eigenvalue of Q - N R^-1 N' above -1e3 n eps times the largest); N may be NULL. */
pl_status pl_design_check_weights(const char *who, const char *qname, const char *rname,
                                  const char *nname, int n, int m, const double *Q,
                                  const double *R, const double *N, pl_error *err);

/* Eigenvalues of the n x n matrix a (not modified), sorted by increasing modulus, then by
 * increasing imaginary part; re, im have n values. */
pl_status pl_design_eig(const char *who, int n, const double *a, double *re, double *im,
                        pl_error *err);

/* The smallest margin by which a pole counts as stable: 1e3 eps max(1, ||a||_F). A continuous
 * pole is stable when Re s < -margin, a discrete one when |z| < 1 - margin. */
double pl_design_margin(int n, const double *a);
int pl_design_is_stable(double re, double im, double Ts, double margin);
/* "s = -1.5+2i" or "z = 0.9-0.1i" (Ts > 0) into buf. */
void pl_design_format_pole(char *buf, size_t len, double re, double im, double Ts);

/* Finds a mode of A that no column of B reaches (the uncontrollable part of the orthogonal
 * staircase form, B scaled to the norm of A) and is not stable (pl_design_is_stable with
 * pl_design_margin(A)). Returns 1 and describes the least stable one in desc ("s = 0+0i (largest
 * in state x[3])", from its left eigenvector w, component i weighted by unscale[i] when unscale
 * is not NULL: the coordinates the caller names), 0 when every such mode is stable, -1 on failure
 * (err set). */
int pl_design_unreachable_mode(const char *who, int n, int m, const double *A, const double *B,
                               double Ts, const double *unscale, char *desc, size_t desc_len,
                               pl_error *err);

#endif
