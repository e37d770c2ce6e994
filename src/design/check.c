/* Shared pieces of the design routines: argument checks with one-line messages, sorted
 * eigenvalues, the stability margin and the search for a mode that no input reaches (SLICOT
 * AB01ND staircase form), used for the stabilizability and detectability tests. */
#include "design.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

pl_status pl_design_check_size(const char *who, const char *name, int value, int min,
                               pl_error *err)
{
    if (value < min)
        return pl_fail(err, PL_E_INVALID, "%s: %s = %d (allowed: %s >= %d)", who, name, value,
                       name, min);
    return PL_OK;
}

pl_status pl_design_check_ts(const char *who, double Ts, pl_error *err)
{
    if (!isfinite(Ts) || Ts < 0.0)
        return pl_fail(err, PL_E_INVALID,
                       "%s: Ts = %g (allowed: 0 for continuous time or a sample time > 0 s)",
                       who, Ts);
    return PL_OK;
}

pl_status pl_design_check_finite(const char *who, const char *name, const double *a, int rows,
                                 int cols, pl_error *err)
{
    if (!a)
        return pl_fail(err, PL_E_INVALID, "%s: %s is NULL (a %d x %d array is required)", who,
                       name, rows, cols);
    for (int j = 0; j < cols; j++)
        for (int i = 0; i < rows; i++)
            if (!isfinite(PL_AT(a, rows, i, j)))
                return pl_fail(err, PL_E_INVALID, "%s: %s[%d,%d] = %g (every entry must be finite)",
                               who, name, i, j, PL_AT(a, rows, i, j));
    return PL_OK;
}

pl_status pl_design_check_symmetric(const char *who, const char *name, const double *a, int n,
                                    pl_error *err)
{
    double big = 0.0;
    for (size_t k = 0; k < (size_t)n * (size_t)n; k++) big = fmax(big, fabs(a[k]));
    for (int j = 0; j < n; j++)
        for (int i = 0; i < j; i++) {
            double x = PL_AT(a, n, i, j), y = PL_AT(a, n, j, i);
            if (fabs(x - y) > 1e-10 * big)
                return pl_fail(err, PL_E_INVALID,
                               "%s: %s is not symmetric: %s[%d,%d] = %.17g but %s[%d,%d] = %.17g",
                               who, name, name, i, j, x, name, j, i, y);
        }
    return PL_OK;
}

pl_status pl_design_check_weights(const char *who, const char *qname, const char *rname,
                                  const char *nname, int n, int m, const double *Q,
                                  const double *R, const double *N, pl_error *err)
{
    pl_status st;
    if ((st = pl_design_check_finite(who, qname, Q, n, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_finite(who, rname, R, m, m, err)) != PL_OK) return st;
    if (N && (st = pl_design_check_finite(who, nname, N, n, m, err)) != PL_OK) return st;
    if ((st = pl_design_check_symmetric(who, qname, Q, n, err)) != PL_OK) return st;
    if ((st = pl_design_check_symmetric(who, rname, R, m, err)) != PL_OK) return st;

    size_t nn = (size_t)n * (size_t)n, mm = (size_t)m * (size_t)m, nm = (size_t)n * (size_t)m;
    double *w = pl_dalloc(mm + nm + nn + (size_t)n, err);
    if (!w) return PL_E_NOMEM;
    double *Rc = w, *Y = Rc + mm, *Qt = Y + nm, *ev = Qt + nn;
    memcpy(Rc, R, mm * sizeof *Rc);
    lapack_int info = LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', m, Rc, m);
    if (info != 0) {
        pl_free(w);
        return pl_fail(err, PL_E_INVALID,
                       "%s: %s is not positive definite (Cholesky fails at column %d of %d); %s "
                       "must be symmetric positive definite", who, rname, (int)info - 1, m, rname);
    }
    /* Qt = Q - N R^-1 N' (the weight left once the cross term is completed to a square). */
    memcpy(Qt, Q, nn * sizeof *Qt);
    if (N) {
        for (int i = 0; i < n; i++)
            for (int j = 0; j < m; j++) PL_AT(Y, m, j, i) = PL_AT(N, n, i, j);
        LAPACKE_dpotrs(LAPACK_COL_MAJOR, 'U', m, n, Rc, m, Y, m); /* Y = R^-1 N' */
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                double s = 0.0;
                for (int k = 0; k < m; k++) s += PL_AT(N, n, i, k) * PL_AT(Y, m, k, j);
                PL_AT(Qt, n, i, j) -= s;
            }
    }
    info = LAPACKE_dsyev(LAPACK_COL_MAJOR, 'N', 'U', n, Qt, n, ev);
    if (info != 0) {
        pl_free(w);
        return pl_fail(err, PL_E_NUMERIC, "%s: the eigenvalues of %s failed (LAPACK dsyev info %d)",
                       who, qname, (int)info);
    }
    double lo = ev[0], hi = fmax(fabs(ev[0]), fabs(ev[n - 1]));
    pl_free(w);
    if (lo < -1e3 * n * DBL_EPSILON * hi) {
        if (N)
            return pl_fail(err, PL_E_INVALID,
                           "%s: [%s %s; %s' %s] is not positive semidefinite: %s - %s %s^-1 %s' has "
                           "the eigenvalue %.6g (largest %.6g); it must be >= 0",
                           who, qname, nname, nname, rname, qname, nname, rname, nname, lo, hi);
        return pl_fail(err, PL_E_INVALID,
                       "%s: %s is not positive semidefinite: its smallest eigenvalue is %.6g "
                       "(largest %.6g); it must be >= 0", who, qname, lo, hi);
    }
    return PL_OK;
}

/* Order of the sorted eigenvalues: modulus, then imaginary part. */
static int cmp_pole(const void *a, const void *b)
{
    const double *x = a, *y = b;
    double mx = hypot(x[0], x[1]), my = hypot(y[0], y[1]);
    if (mx != my) return mx < my ? -1 : 1;
    if (x[1] != y[1]) return x[1] < y[1] ? -1 : 1;
    return (x[0] > y[0]) - (x[0] < y[0]);
}

pl_status pl_design_eig(const char *who, int n, const double *a, double *re, double *im,
                        pl_error *err)
{
    size_t nn = (size_t)n * (size_t)n;
    double *w = pl_dalloc(nn + 4 * (size_t)n, err);
    if (!w) return PL_E_NOMEM;
    double *c = w, *wr = c + nn, *wi = wr + n, *pairs = wi + n;
    memcpy(c, a, nn * sizeof *c);
    lapack_int info = LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, c, n, wr, wi, NULL, 1, NULL, 1);
    if (info != 0) {
        pl_free(w);
        return pl_fail(err, PL_E_NUMERIC, "%s: the eigenvalues failed (LAPACK dgeev info %d)", who,
                       (int)info);
    }
    for (int k = 0; k < n; k++) pairs[2 * k] = wr[k], pairs[2 * k + 1] = wi[k];
    qsort(pairs, (size_t)n, 2 * sizeof *pairs, cmp_pole);
    for (int k = 0; k < n; k++) re[k] = pairs[2 * k], im[k] = pairs[2 * k + 1];
    pl_free(w);
    return PL_OK;
}

double pl_design_margin(int n, const double *a)
{
    double f = LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, a, n);
    return 1e3 * DBL_EPSILON * fmax(1.0, f);
}

int pl_design_is_stable(double re, double im, double Ts, double margin)
{
    if (Ts > 0.0) return hypot(re, im) < 1.0 - margin;
    return re < -margin;
}

void pl_design_format_pole(char *buf, size_t len, double re, double im, double Ts)
{
    /* exact zeros print as 0, not -0 */
    snprintf(buf, len, "%s = %.6g%+.6gi", Ts > 0.0 ? "z" : "s", re + 0.0, im + 0.0);
}

/* The least stable of the nu eigenvalues (wr, wi) outside the stable region, or -1. */
static int least_stable(int nu, const double *wr, const double *wi, double Ts, double margin)
{
    int worst = -1;
    double wkey = -INFINITY;
    for (int k = 0; k < nu; k++) {
        if (pl_design_is_stable(wr[k], wi[k], Ts, margin)) continue;
        double key = Ts > 0.0 ? hypot(wr[k], wi[k]) : wr[k];
        if (worst < 0 || key > wkey || (key == wkey && wi[k] > wi[worst])) worst = k, wkey = key;
    }
    return worst;
}

/* The state in which the mode k of Au moves most: its left eigenvector in the staircase
 * coordinates is [0; u] (u from dgeev's left vectors: u = left(:, j) + i left(:, j + 1) for a
 * complex pair, j the first of the pair), in x it is Z [0; u], weighted by unscale. */
static int largest_state(int n, int ncont, const double *z, const double *left, const double *wi,
                         int k, const double *unscale)
{
    int nu = n - ncont, j = k, cplx = wi[k] != 0.0;
    if (cplx && wi[k] < 0.0) j = k - 1;
    int big = 0;
    double bigv = -1.0;
    for (int i = 0; i < n; i++) {
        double re = 0.0, im = 0.0;
        for (int l = 0; l < nu; l++) {
            re += PL_AT(z, n, i, ncont + l) * PL_AT(left, nu, l, j);
            if (cplx) im += PL_AT(z, n, i, ncont + l) * PL_AT(left, nu, l, j + 1);
        }
        double v = hypot(re, im) * (unscale ? unscale[i] : 1.0);
        if (v > bigv * (1.0 + 1e-12)) bigv = v, big = i;
    }
    return big;
}

int pl_design_unreachable_mode(const char *who, int n, int m, const double *A, const double *B,
                               double Ts, const double *unscale, char *desc, size_t desc_len,
                               pl_error *err)
{
    size_t nn = (size_t)n * (size_t)n, nm = (size_t)n * (size_t)m;
    int ldwork = 3 * m > n ? 3 * m : n;
    ldwork = (ldwork > 1 ? ldwork : 1) * 32;
    double *w = pl_dalloc(4 * nn + nm + 4 * (size_t)n + (size_t)ldwork, err);
    int *iw = pl_calloc((size_t)n + (size_t)m + 1, sizeof *iw);
    if (!w || !iw) {
        pl_free(w);
        pl_free(iw);
        if (w) pl_fail(err, PL_E_NOMEM, "%s: out of memory", who);
        return -1;
    }
    double *a = w, *z = a + nn, *au = z + nn, *left = au + nn, *b = left + nn, *tau = b + nm,
           *wr = tau + n, *wi = wr + n, *dwork = wi + 2 * (size_t)n;
    int *nblk = iw, *iwork = iw + n;
    memcpy(a, A, nn * sizeof *a);
    /* The staircase decides ranks relative to the norm of [B A]: scale B to the norm of A so
     * that an input's size in its own units does not decide whether it reaches a mode. */
    double fa = LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, n, A, n);
    double fb = LAPACKE_dlange(LAPACK_COL_MAJOR, 'F', n, m, B, n);
    double sb = (fa > 0.0 && fb > 0.0) ? fa / fb : 1.0;
    for (size_t k = 0; k < nm; k++) b[k] = sb * B[k];
    int ncont = 0, indcon = 0, info = 0, found = 0;
    double tol = 0.0; /* SLICOT default: n^2 eps */
    ab01nd_("I", &n, &m, a, &n, b, &n, &ncont, &indcon, nblk, z, &n, tau, &tol, iwork, dwork,
            &ldwork, &info, 1);
    if (info != 0) {
        pl_fail(err, PL_E_NUMERIC, "%s: the staircase form failed (SLICOT AB01ND info %d)", who, info);
        found = -1;
    } else if (ncont < n) {
        /* Z' A Z = [Ac *; 0 Au]: the modes of Au are those no input reaches */
        int nu = n - ncont;
        for (int j = 0; j < nu; j++)
            for (int i = 0; i < nu; i++) PL_AT(au, nu, i, j) = PL_AT(a, n, ncont + i, ncont + j);
        lapack_int li = LAPACKE_dgeev(LAPACK_COL_MAJOR, 'V', 'N', nu, au, nu, wr, wi, left, nu,
                                      NULL, 1);
        int k = li == 0 ? least_stable(nu, wr, wi, Ts, pl_design_margin(n, A)) : -1;
        if (li != 0) {
            pl_fail(err, PL_E_NUMERIC, "%s: the eigenvalues failed (LAPACK dgeev info %d)", who, (int)li);
            found = -1;
        } else if (k >= 0) {
            /* parts below the rounding of a double eigenvalue, sqrt(eps ||A||), print as 0:
             * the rigid mode reads s = 0, not s = 2e-07 */
            double flush = sqrt(DBL_EPSILON * fmax(1.0, fa)), one = Ts > 0.0 ? 1.0 : 0.0;
            double re = fabs(wr[k] - one) < flush ? one : wr[k];
            double im = fabs(wi[k]) < flush ? 0.0 : wi[k];
            char pole[64];
            pl_design_format_pole(pole, sizeof pole, re, im, Ts);
            snprintf(desc, desc_len, "%s (largest in state x[%d])", pole,
                     largest_state(n, ncont, z, left, wi, k, unscale));
            found = 1;
        }
    }
    pl_free(w);
    pl_free(iw);
    return found;
}
