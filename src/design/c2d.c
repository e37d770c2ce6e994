/* Zero-order-hold discretization of a continuous state-space model: the input held constant over
 * each sample interval Ts gives x[k+1] = Ad x[k] + Bd u[k] with
 *
 *   [Ad Bd; 0 I] = expm([A B; 0 0] Ts),
 *
 * the matrix exponential by scaling and squaring with the degree-13 Pade approximant (Higham,
 * "The scaling and squaring method for the matrix exponential revisited", SIAM J. Matrix Anal.
 * Appl. 26, 2005, Algorithm 2.3), after a diagonal scaling by powers of 2 (LAPACK dgebal, exact)
 * that evens out the rows and columns of the flexible link, whose states differ in scale by
 * orders of magnitude. */
#include "design.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

/* Lower degrees with their largest 1-norms (Higham's theta_m, unit roundoff 2^-53). */
static const int PADE_DEGREE[4] = {3, 5, 7, 9};
static const double PADE_THETA[4] = {1.495585217958292e-2, 2.539398330063230e-1,
                                     9.504178996162932e-1, 2.097847961257068e0};
#define THETA13 5.371920351148152

/* Coefficients b_0..b_13 of the degree-13 approximant; the lower degrees take theirs from
 * pade_coefficients. */
static const double B13[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                               1187353796428800.0,  129060195264000.0,   10559470521600.0,
                               670442572800.0,      33522128640.0,       1323241920.0,
                               40840800.0,          960960.0,            16380.0,
                               182.0,               1.0};

/* b_k = (2m - k)! m! / ((2m)! k! (m - k)!) for the degree-m approximant. */
static void pade_coefficients(int m, double *b)
{
    b[0] = 1.0;
    for (int k = 1; k <= m; k++) b[k] = b[k - 1] * (double)(m - k + 1) / ((double)(2 * m - k + 1) * k);
}

/* E = expm(M), M N x N (overwritten); w holds 6 N^2 doubles, ipiv N ints. */
static pl_status expm(int N, double *M, double *E, double *w, lapack_int *ipiv, pl_error *err)
{
    size_t NN = (size_t)N * (size_t)N;
    double *M2 = w, *M4 = M2 + NN, *M6 = M4 + NN, *U = M6 + NN, *V = U + NN, *T = V + NN;
    double norm = LAPACKE_dlange(LAPACK_COL_MAJOR, '1', N, N, M, N);
    int degree = 13, s = 0;
    for (int k = 0; k < 4; k++)
        if (norm <= PADE_THETA[k]) {
            degree = PADE_DEGREE[k];
            break;
        }
    if (degree == 13 && norm > THETA13) {
        s = (int)ceil(log2(norm / THETA13));
        double f = ldexp(1.0, -s);
        for (size_t k = 0; k < NN; k++) M[k] *= f;
    }
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M, N, M, N, 0.0, M2, N);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M2, N, M2, N, 0.0, M4, N);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M2, N, M4, N, 0.0, M6, N);
    /* U = M (odd part), V = even part: p(M) = V + U, q(M) = V - U */
    memset(T, 0, NN * sizeof *T);
    memset(V, 0, NN * sizeof *V);
    if (degree == 13) {
        const double *b = B13;
        for (size_t k = 0; k < NN; k++) T[k] = b[13] * M6[k] + b[11] * M4[k] + b[9] * M2[k];
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M6, N, T, N, 0.0, U, N);
        for (size_t k = 0; k < NN; k++) U[k] += b[7] * M6[k] + b[5] * M4[k] + b[3] * M2[k];
        for (int i = 0; i < N; i++) U[(size_t)i * (size_t)N + (size_t)i] += b[1];
        memcpy(T, U, NN * sizeof *T);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M, N, T, N, 0.0, U, N);
        for (size_t k = 0; k < NN; k++) T[k] = b[12] * M6[k] + b[10] * M4[k] + b[8] * M2[k];
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M6, N, T, N, 0.0, V, N);
        for (size_t k = 0; k < NN; k++) V[k] += b[6] * M6[k] + b[4] * M4[k] + b[2] * M2[k];
        for (int i = 0; i < N; i++) V[(size_t)i * (size_t)N + (size_t)i] += b[0];
    } else {
        double b[10];
        pade_coefficients(degree, b);
        /* powers M^2, M^4, M^6 and, for degree 9, M^8 = M4 M4 (into V first) */
        const double *P[5] = {NULL, M2, M4, M6, NULL};
        if (degree == 9) {
            cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M4, N, M4, N, 0.0, V, N);
            P[4] = V;
        }
        double *odd = U, *even = E; /* E is free until the end */
        memset(even, 0, NN * sizeof *even);
        for (size_t k = 0; k < NN; k++) T[k] = 0.0;
        for (int j = degree / 2; j >= 1; j--)
            for (size_t k = 0; k < NN; k++) {
                T[k] += b[2 * j + 1] * P[j][k];
                even[k] += b[2 * j] * P[j][k];
            }
        for (int i = 0; i < N; i++) {
            T[(size_t)i * (size_t)N + (size_t)i] += b[1];
            even[(size_t)i * (size_t)N + (size_t)i] += b[0];
        }
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, M, N, T, N, 0.0, odd, N);
        memcpy(V, even, NN * sizeof *V);
    }
    /* (V - U) E = V + U */
    for (size_t k = 0; k < NN; k++) {
        E[k] = V[k] + U[k];
        T[k] = V[k] - U[k];
    }
    lapack_int info = LAPACKE_dgesv(LAPACK_COL_MAJOR, N, N, T, N, ipiv, E, N);
    if (info != 0)
        return pl_fail(err, PL_E_NUMERIC,
                       "c2d: the Pade denominator of the matrix exponential is singular (LAPACK "
                       "dgesv info %d)", (int)info);
    for (int k = 0; k < s; k++) { /* squaring: expm(M) = expm(M / 2^s)^(2^s) */
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, E, N, E, N, 0.0, T, N);
        memcpy(E, T, NN * sizeof *E);
    }
    return PL_OK;
}

pl_status pl_c2d(int n, int m, const double *A, const double *B, double Ts, double *Ad,
                 double *Bd, pl_error *err)
{
    pl_error_clear(err);
    const char *who = "c2d";
    pl_status st;
    if ((st = pl_design_check_size(who, "n", n, 1, err)) != PL_OK) return st;
    if ((st = pl_design_check_size(who, "m", m, 0, err)) != PL_OK) return st;
    if (!isfinite(Ts) || Ts <= 0.0)
        return pl_fail(err, PL_E_INVALID, "c2d: Ts = %g (allowed: a sample time > 0 s)", Ts);
    if ((st = pl_design_check_finite(who, "A", A, n, n, err)) != PL_OK) return st;
    if (m > 0 && (st = pl_design_check_finite(who, "B", B, n, m, err)) != PL_OK) return st;
    if (!Ad || (m > 0 && !Bd))
        return pl_fail(err, PL_E_INVALID, "c2d: %s is NULL (the discrete matrices are required)",
                       !Ad ? "Ad" : "Bd");
    int N = n + m;
    size_t NN = (size_t)N * (size_t)N;
    double *w = pl_dalloc(8 * NN + (size_t)N, err);
    lapack_int *ipiv = pl_calloc((size_t)N, sizeof *ipiv);
    if (!w || !ipiv) {
        pl_free(w);
        pl_free(ipiv);
        return w ? pl_fail(err, PL_E_NOMEM, "c2d: out of memory") : PL_E_NOMEM;
    }
    double *M = w, *E = M + NN, *scale = E + NN, *work = scale + N;
    memset(M, 0, NN * sizeof *M);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) PL_AT(M, N, i, j) = Ts * PL_AT(A, n, i, j);
    for (int j = 0; j < m; j++)
        for (int i = 0; i < n; i++) PL_AT(M, N, i, n + j) = Ts * PL_AT(B, n, i, j);
    /* M = D Ms D^-1 with D = diag(scale) (powers of 2): expm(M) = D expm(Ms) D^-1 */
    lapack_int ilo = 1, ihi = N;
    if (LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', N, M, N, &ilo, &ihi, scale) != 0)
        for (int i = 0; i < N; i++) scale[i] = 1.0;
    st = expm(N, M, E, work, ipiv, err);
    if (!st) {
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) PL_AT(Ad, n, i, j) = PL_AT(E, N, i, j) * scale[i] / scale[j];
        for (int j = 0; j < m; j++)
            for (int i = 0; i < n; i++)
                PL_AT(Bd, n, i, j) = PL_AT(E, N, i, n + j) * scale[i] / scale[n + j];
        for (size_t k = 0; k < (size_t)n * (size_t)n && !st; k++)
            if (!isfinite(Ad[k])) st = pl_fail(err, PL_E_NUMERIC, "c2d: the exponential overflows");
        for (size_t k = 0; k < (size_t)n * (size_t)m && !st; k++)
            if (!isfinite(Bd[k])) st = pl_fail(err, PL_E_NUMERIC, "c2d: the exponential overflows");
    }
    pl_free(w);
    pl_free(ipiv);
    return st;
}
