/* Symmetric band storage and products, band Cholesky (dpbtrf) and LU (dgbtrf/zgbtrf)
 * factorizations. Cost O(n k^2).
 * The LAPACKE _work entry points skip the NaN scan of the whole band on every call (inputs
 * are checked where they are built); that scan was a tenth of a simulation step. */
#include "band.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

pl_status pl_band_init(pl_band *b, int n, int k, pl_error *err)
{
    b->n = n;
    b->k = k;
    b->a = pl_dalloc((size_t)(k + 1) * (size_t)n, err);
    return b->a ? PL_OK : PL_E_NOMEM;
}

void pl_band_free(pl_band *b)
{
    if (!b) return;
    pl_free(b->a);
    b->a = NULL;
}

size_t pl_band_size(const pl_band *b) { return (size_t)(b->k + 1) * (size_t)b->n; }

int pl_band_inside(const pl_band *b, int i, int j)
{
    return i >= 0 && j >= 0 && i < b->n && j < b->n && i - j <= b->k && j - i <= b->k;
}

double pl_band_get(const pl_band *b, int i, int j)
{
    return pl_band_inside(b, i, j) ? PL_BAND_AT(b, i, j) : 0.0;
}

void pl_band_add(pl_band *b, int i, int j, double v)
{
    if (i >= j) PL_BAND_AT(b, i, j) += v;
}

/* The kernels below take the half bandwidth k as an argument and are inlined into callers that
 * pass a constant: the models' k = 3 (the reduced FEM's M0 on its dynamic coordinates), 4 (the
 * FEM's G) and 5 (its M0, K) get loops of fixed length over the interior columns, any other k
 * the same loops with a variable bound. The operations and their order are the same either way,
 * so the results do not depend on the specialization. */
#define PL_KERNEL static inline __attribute__((always_inline))

/* Column j of the lower triangle serves row j (its transpose) and column j below the diagonal. */
PL_KERNEL void gemv_k(const double *a, int n, int k, const double *x, double *y)
{
    for (int i = 0; i < n; i++) y[i] = 0.0;
    for (int j = 0; j < n; j++) {
        int m = j + k >= n ? n - 1 - j : k;
        const double *col = &a[(size_t)(k + 1) * (size_t)j];
        double xj = x[j], yj = col[0] * xj;
        if (m == k)
            for (int l = 1; l <= k; l++) {
                y[j + l] += col[l] * xj;
                yj += col[l] * x[j + l];
            }
        else
            for (int l = 1; l <= m; l++) {
                y[j + l] += col[l] * xj;
                yj += col[l] * x[j + l];
            }
        y[j] += yj;
    }
}

void pl_band_gemv(const pl_band *b, const double *x, double *y)
{
    switch (b->k) {
    case 3: gemv_k(b->a, b->n, 3, x, y); break;
    case 4: gemv_k(b->a, b->n, 4, x, y); break;
    case 5: gemv_k(b->a, b->n, 5, x, y); break;
    default: gemv_k(b->a, b->n, b->k, x, y); break;
    }
}

PL_KERNEL double dot_k(const double *a, int n, int k, const double *x, const double *y)
{
    double s = 0.0;
    for (int j = 0; j < n; j++) {
        int m = j + k >= n ? n - 1 - j : k;
        const double *col = &a[(size_t)(k + 1) * (size_t)j];
        double c = col[0] * x[j] * y[j];
        if (m == k)
            for (int l = 1; l <= k; l++) c += col[l] * (x[j + l] * y[j] + x[j] * y[j + l]);
        else
            for (int l = 1; l <= m; l++) c += col[l] * (x[j + l] * y[j] + x[j] * y[j + l]);
        s += c;
    }
    return s;
}

double pl_band_dot(const pl_band *b, const double *x, const double *y)
{
    switch (b->k) {
    case 3: return dot_k(b->a, b->n, 3, x, y);
    case 4: return dot_k(b->a, b->n, 4, x, y);
    case 5: return dot_k(b->a, b->n, 5, x, y);
    default: return dot_k(b->a, b->n, b->k, x, y);
    }
}

pl_status pl_bandchol_init(pl_bandchol *f, int n, int k, pl_error *err)
{
    f->n = n;
    f->k = k;
    f->ab = pl_dalloc((size_t)(k + 1) * (size_t)n, err);
    if (!f->ab) return pl_fail(err, PL_E_NOMEM, "out of memory for a band factor of order %d", n);
    return PL_OK;
}

void pl_bandchol_free(pl_bandchol *f)
{
    if (!f) return;
    pl_free(f->ab);
    f->ab = NULL;
}

pl_status pl_bandchol_factor(pl_bandchol *f, pl_error *err)
{
    lapack_int info = LAPACKE_dpbtrf_work(LAPACK_COL_MAJOR, 'L', f->n, f->k, f->ab, f->k + 1);
    if (info > 0)
        return pl_fail(err, PL_E_NUMERIC, "matrix not positive definite: leading minor %d of %d",
                       (int)info, f->n);
    if (info < 0) return pl_fail(err, PL_E_NUMERIC, "dpbtrf: bad argument %d", (int)-info);
    /* the solves multiply by the reciprocal pivots: a division on the sweeps' dependency chain
     * cost more than the rest of a column */
    for (int j = 0; j < f->n; j++) f->ab[(size_t)(f->k + 1) * (size_t)j] = 1.0 / f->ab[(size_t)(f->k + 1) * (size_t)j];
    return PL_OK;
}

/* L y = b, then L^T x = y, each entry as its row's sum in the order that leaves the entry just
 * computed (kept in a register) for the last product: the chain from one entry to the next is
 * one product and one multiplication by the reciprocal pivot (dpbtrs would make one BLAS call
 * per column). Row j of L left of the diagonal is read from the columns j - l (offset l). */
PL_KERNEL void chol_solve_k(const double *ab, int n, int k, double *b)
{
    const int ld = k + 1;
    double prev = 0.0;
    for (int j = 0; j < n; j++) {
        int lo = j < k ? j : k;
        double v = b[j];
        if (lo == k)
            for (int l = k; l >= 2; l--) v -= ab[(size_t)ld * (size_t)(j - l) + (size_t)l] * b[j - l];
        else
            for (int l = lo; l >= 2; l--) v -= ab[(size_t)ld * (size_t)(j - l) + (size_t)l] * b[j - l];
        if (lo >= 1) v -= ab[(size_t)ld * (size_t)(j - 1) + 1] * prev;
        prev = v * ab[(size_t)ld * (size_t)j];
        b[j] = prev;
    }
    for (int j = n - 1; j >= 0; j--) {
        int hi = n - 1 - j < k ? n - 1 - j : k;
        const double *col = &ab[(size_t)ld * (size_t)j];
        double v = b[j];
        if (hi == k)
            for (int l = k; l >= 2; l--) v -= col[l] * b[j + l];
        else
            for (int l = hi; l >= 2; l--) v -= col[l] * b[j + l];
        if (hi >= 1) v -= col[1] * prev;
        prev = v * ab[(size_t)ld * (size_t)j];
        b[j] = prev;
    }
}

void pl_bandchol_solve(const pl_bandchol *f, double *b, int nrhs)
{
    const int n = f->n, k = f->k;
    for (int c = 0; c < nrhs; c++, b += n) switch (k) {
        case 3: chol_solve_k(f->ab, n, 3, b); break;
        case 4: chol_solve_k(f->ab, n, 4, b); break;
        case 5: chol_solve_k(f->ab, n, 5, b); break;
        default: chol_solve_k(f->ab, n, k, b); break;
        }
}

pl_status pl_bandlu_init(pl_bandlu *f, int n, int k, pl_error *err)
{
    f->n = n;
    f->k = k;
    f->ab = pl_dalloc((size_t)(3 * k + 1) * (size_t)n, err);
    f->ipiv = pl_calloc((size_t)n, sizeof(int));
    if (!f->ab || !f->ipiv) {
        pl_bandlu_free(f);
        return pl_fail(err, PL_E_NOMEM, "out of memory for a band factor of order %d", n);
    }
    return PL_OK;
}

void pl_bandlu_free(pl_bandlu *f)
{
    if (!f) return;
    pl_free(f->ab);
    pl_free(f->ipiv);
    f->ab = NULL;
    f->ipiv = NULL;
}

void pl_bandlu_zero(pl_bandlu *f)
{
    memset(f->ab, 0, sizeof(double) * (size_t)(3 * f->k + 1) * (size_t)f->n);
}

pl_status pl_bandlu_factor(pl_bandlu *f, pl_error *err)
{
    lapack_int info = LAPACKE_dgbtrf_work(LAPACK_COL_MAJOR, f->n, f->n, f->k, f->k, f->ab,
                                     3 * f->k + 1, f->ipiv);
    if (info > 0)
        return pl_fail(err, PL_E_NUMERIC, "singular matrix: zero pivot at row %d of %d", (int)info, f->n);
    if (info < 0) return pl_fail(err, PL_E_NUMERIC, "dgbtrf: bad argument %d", (int)-info);
    return PL_OK;
}

/* Forward and back substitution with dgbtrf's factor (its layout and pivots), written out: for
 * the narrow bands here (k = 5) dgbtrs spends most of its time in one BLAS call per column. */
#define PL_DEFINE_BANDLU_SOLVE(NAME, FACTOR, FT, BT)                                         \
    void NAME(const FACTOR *f, BT *b, int nrhs)                                            \
    {                                                                                      \
        const int n = f->n, k = f->k, kd = 2 * k, ld = 3 * k + 1;                          \
        for (int c = 0; c < nrhs; c++, b += n) {                                           \
            for (int j = 0; j < n - 1; j++) { /* L, with the row interchanges */            \
                int lm = k < n - 1 - j ? k : n - 1 - j, l = f->ipiv[j] - 1;                \
                if (l != j) {                                                              \
                    BT t = b[l];                                                           \
                    b[l] = b[j];                                                           \
                    b[j] = t;                                                              \
                }                                                                          \
                const FT *col = &f->ab[(size_t)kd + (size_t)ld * (size_t)j];               \
                BT bj = b[j];                                                              \
                for (int i = 1; i <= lm; i++) b[j + i] -= bj * col[i];                     \
            }                                                                              \
            for (int j = n - 1; j >= 0; j--) { /* U, half bandwidth 2k */                   \
                const FT *col = &f->ab[(size_t)kd + (size_t)ld * (size_t)j];               \
                BT bj = b[j] / col[0];                                                     \
                b[j] = bj;                                                                 \
                int i0 = j - kd > 0 ? j - kd : 0;                                          \
                for (int i = i0; i < j; i++) b[i] -= bj * col[i - j];                      \
            }                                                                              \
        }                                                                                  \
    }

/* One substitution body for the three factor / right-hand-side pairs: real factor and real or
 * complex right-hand sides (undamped frequency responses), complex factor and right-hand side. */
static void bandlu_solve_any(const pl_bandlu *f, double *b, int nrhs);
PL_DEFINE_BANDLU_SOLVE(bandlu_solve_any, pl_bandlu, double, double)
PL_DEFINE_BANDLU_SOLVE(pl_bandlu_solve_complex, pl_bandlu, double, double complex)
PL_DEFINE_BANDLU_SOLVE(pl_zbandlu_solve, pl_zbandlu, double complex, double complex)

/* The real solve for half bandwidth 5 (the FEM's): the same operations in the same order as
 * bandlu_solve_any, with the inner loops of constant length away from the last rows (the
 * compiler unrolls them), so the same bits. */
static void bandlu_solve_k5(const pl_bandlu *f, double *b, int nrhs)
{
    enum { K = 5, KD = 10, LD = 16 };
    const int n = f->n;
    for (int c = 0; c < nrhs; c++, b += n) {
        for (int j = 0; j < n - 1; j++) {
            int l = f->ipiv[j] - 1;
            if (l != j) {
                double t = b[l];
                b[l] = b[j];
                b[j] = t;
            }
            const double *col = &f->ab[(size_t)KD + (size_t)LD * (size_t)j];
            double bj = b[j];
            if (j < n - 1 - K)
                for (int i = 1; i <= K; i++) b[j + i] -= bj * col[i];
            else
                for (int i = 1; i <= n - 1 - j; i++) b[j + i] -= bj * col[i];
        }
        for (int j = n - 1; j >= 0; j--) {
            const double *col = &f->ab[(size_t)KD + (size_t)LD * (size_t)j];
            double bj = b[j] / col[0];
            b[j] = bj;
            if (j >= KD) {
                double *bb = &b[j - KD];
                const double *cc = col - KD;
                for (int i = 0; i < KD; i++) bb[i] -= bj * cc[i];
            } else {
                for (int i = 0; i < j; i++) b[i] -= bj * col[i - j];
            }
        }
    }
}

void pl_bandlu_solve(const pl_bandlu *f, double *b, int nrhs)
{
    if (f->k == 5) bandlu_solve_k5(f, b, nrhs);
    else bandlu_solve_any(f, b, nrhs);
}


pl_status pl_zbandlu_init(pl_zbandlu *f, int n, int k, pl_error *err)
{
    f->n = n;
    f->k = k;
    f->ab = pl_calloc((size_t)(3 * k + 1) * (size_t)n, sizeof(double complex));
    f->ipiv = pl_calloc((size_t)n, sizeof(int));
    if (!f->ab || !f->ipiv) {
        pl_zbandlu_free(f);
        return pl_fail(err, PL_E_NOMEM, "out of memory for a complex band factor of order %d", n);
    }
    return PL_OK;
}

void pl_zbandlu_free(pl_zbandlu *f)
{
    if (!f) return;
    pl_free(f->ab);
    pl_free(f->ipiv);
    f->ab = NULL;
    f->ipiv = NULL;
}

void pl_zbandlu_zero(pl_zbandlu *f)
{
    memset(f->ab, 0, sizeof(double complex) * (size_t)(3 * f->k + 1) * (size_t)f->n);
}

pl_status pl_zbandlu_factor(pl_zbandlu *f, pl_error *err)
{
    lapack_int info = LAPACKE_zgbtrf_work(LAPACK_COL_MAJOR, f->n, f->n, f->k, f->k,
                                     (lapack_complex_double *)f->ab, 3 * f->k + 1, f->ipiv);
    if (info > 0)
        return pl_fail(err, PL_E_NUMERIC, "singular matrix: zero pivot at row %d of %d", (int)info, f->n);
    if (info < 0) return pl_fail(err, PL_E_NUMERIC, "zgbtrf: bad argument %d", (int)-info);
    return PL_OK;
}


/* Column j of the factor in dgbtrf's layout, indexed by the matrix row: AB(i, j) = col[i]. */
#define PL_LU_COL(F, T, j) ((T *)(F)->ab + (size_t)(3 * (F)->k + 1) * (size_t)(j) + 2 * (F)->k - (j))

/* Records row j + p as column j's pivot (1-based, as LAPACK) and widens ju, the last column
 * its row interchange reaches; PL_E_NUMERIC when the pivot is zero (the first one, as dgbtrf). */
static pl_status pivot_taken(int *ipiv, int j, int p, int k, int n, double big, int *ju, pl_error *err)
{
    ipiv[j] = j + p + 1;
    if (big == 0.0) return pl_fail(err, PL_E_NUMERIC, "singular matrix: zero pivot at row %d of %d", j + 1, n);
    int jr = j + k + p < n - 1 ? j + k + p : n - 1;
    if (jr > *ju) *ju = jr;
    return PL_OK;
}

pl_status pl_bandlu_factor_narrow(pl_bandlu *f, pl_error *err)
{
    const int n = f->n, k = f->k, ld = 3 * k + 1;
    for (int j = 0; j < n; j++) /* rows above the original k superdiagonals: fill-in, zero */
        memset(&f->ab[(size_t)ld * (size_t)j], 0, sizeof(double) * (size_t)k);
    int ju = 0; /* last column reached by a row interchange so far */
    for (int j = 0; j < n; j++) {
        double *cj = PL_LU_COL(f, double, j);
        int km = k < n - 1 - j ? k : n - 1 - j, p = 0;
        double big = fabs(cj[j]);
        for (int i = 1; i <= km; i++)
            if (fabs(cj[j + i]) > big) big = fabs(cj[j + i]), p = i;
        if (pivot_taken(f->ipiv, j, p, k, n, big, &ju, err)) return PL_E_NUMERIC;
        if (p != 0)
            for (int c = j; c <= ju; c++) {
                double *cc = PL_LU_COL(f, double, c), t = cc[j];
                cc[j] = cc[j + p];
                cc[j + p] = t;
            }
        double d = 1.0 / cj[j];
        for (int i = 1; i <= km; i++) cj[j + i] *= d;
        for (int c = j + 1; c <= ju; c++) { /* rank-1 update of the trailing band */
            double *cc = PL_LU_COL(f, double, c), a = cc[j];
            if (a == 0.0) continue;
            for (int i = 1; i <= km; i++) cc[j + i] -= cj[j + i] * a;
        }
    }
    return PL_OK;
}

pl_status pl_zbandlu_factor_narrow(pl_zbandlu *f, pl_error *err)
{
    const int n = f->n, k = f->k, ld = 3 * k + 1;
    for (int j = 0; j < n; j++)
        memset(&f->ab[(size_t)ld * (size_t)j], 0, sizeof(double complex) * (size_t)k);
    int ju = 0;
    for (int j = 0; j < n; j++) {
        double *cj = (double *)PL_LU_COL(f, double complex, j); /* re, im pairs */
        int km = k < n - 1 - j ? k : n - 1 - j, p = 0;
        double big = fabs(cj[2 * j]) + fabs(cj[2 * j + 1]);
        for (int i = 1; i <= km; i++) {
            double a = fabs(cj[2 * (j + i)]) + fabs(cj[2 * (j + i) + 1]);
            if (a > big) big = a, p = i;
        }
        if (pivot_taken(f->ipiv, j, p, k, n, big, &ju, err)) return PL_E_NUMERIC;
        if (p != 0)
            for (int c = j; c <= ju; c++) {
                double complex *cc = PL_LU_COL(f, double complex, c), t = cc[j];
                cc[j] = cc[j + p];
                cc[j + p] = t;
            }
        /* 1 / pivot by Smith's division: no overflow for any scale of the pivot */
        double pr = cj[2 * j], pi = cj[2 * j + 1], dr, di;
        if (fabs(pr) >= fabs(pi)) {
            double t = pi / pr, den = pr + pi * t;
            dr = 1.0 / den;
            di = -t / den;
        } else {
            double t = pr / pi, den = pr * t + pi;
            dr = t / den;
            di = -1.0 / den;
        }
        for (int i = 1; i <= km; i++) {
            double *l = &cj[2 * (j + i)], lr = l[0], li = l[1];
            l[0] = lr * dr - li * di;
            l[1] = lr * di + li * dr;
        }
        for (int c = j + 1; c <= ju; c++) {
            double *cc = (double *)PL_LU_COL(f, double complex, c), ar = cc[2 * j], ai = cc[2 * j + 1];
            if (ar == 0.0 && ai == 0.0) continue;
            for (int i = 1; i <= km; i++) {
                const double *l = &cj[2 * (j + i)];
                double *t = &cc[2 * (j + i)];
                t[0] -= l[0] * ar - l[1] * ai;
                t[1] -= l[0] * ai + l[1] * ar;
            }
        }
    }
    return PL_OK;
}

void pl_zbandlu_solve_narrow(const pl_zbandlu *f, double complex *bc)
{
    const int n = f->n, k = f->k, kd = 2 * k;
    double *b = (double *)bc;
    for (int j = 0; j < n - 1; j++) { /* L, with the row interchanges */
        int lm = k < n - 1 - j ? k : n - 1 - j, l = f->ipiv[j] - 1;
        if (l != j) {
            double tr = b[2 * l], ti = b[2 * l + 1];
            b[2 * l] = b[2 * j];
            b[2 * l + 1] = b[2 * j + 1];
            b[2 * j] = tr;
            b[2 * j + 1] = ti;
        }
        const double *col = (const double *)PL_LU_COL(f, double complex, j);
        double br = b[2 * j], bi = b[2 * j + 1];
        for (int i = 1; i <= lm; i++) {
            const double *c = &col[2 * (j + i)];
            b[2 * (j + i)] -= br * c[0] - bi * c[1];
            b[2 * (j + i) + 1] -= br * c[1] + bi * c[0];
        }
    }
    for (int j = n - 1; j >= 0; j--) { /* U, half bandwidth 2k */
        const double *col = (const double *)PL_LU_COL(f, double complex, j);
        double pr = col[2 * j], pi = col[2 * j + 1], xr, xi, br = b[2 * j], bi = b[2 * j + 1];
        if (fabs(pr) >= fabs(pi)) { /* Smith's division b / pivot */
            double t = pi / pr, den = pr + pi * t;
            xr = (br + bi * t) / den;
            xi = (bi - br * t) / den;
        } else {
            double t = pr / pi, den = pr * t + pi;
            xr = (br * t + bi) / den;
            xi = (bi * t - br) / den;
        }
        b[2 * j] = xr;
        b[2 * j + 1] = xi;
        int i0 = j - kd > 0 ? j - kd : 0;
        for (int i = i0; i < j; i++) {
            const double *c = &col[2 * i];
            b[2 * i] -= xr * c[0] - xi * c[1];
            b[2 * i + 1] -= xr * c[1] + xi * c[0];
        }
    }
}
