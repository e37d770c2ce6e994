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
#include "expm_small.h"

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

/* C = A B (N x N); small: plain loops (no BLAS call overhead for the tiny blocks of
 * pl_expm_small), else dgemm. */
static void mul(int N, int small, const double *A, const double *B, double *C)
{
    if (!small) {
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, N, N, N, 1.0, A, N, B, N, 0.0, C, N);
        return;
    }
    for (int j = 0; j < N; j++) {
        double *c = C + (size_t)N * (size_t)j;
        for (int i = 0; i < N; i++) c[i] = 0.0;
        for (int k = 0; k < N; k++) {
            double b = B[k + (size_t)N * (size_t)j];
            const double *a = A + (size_t)N * (size_t)k;
            for (int i = 0; i < N; i++) c[i] += a[i] * b;
        }
    }
}

/* Solves T X = E in place (E N x N): small: Gaussian elimination with partial pivoting in
 * loops, else LAPACK dgesv. Returns nonzero when T is singular. */
static int solve(int N, int small, double *T, double *E, lapack_int *ipiv)
{
    if (!small) return (int)LAPACKE_dgesv(LAPACK_COL_MAJOR, N, N, T, N, ipiv, E, N);
    for (int k = 0; k < N; k++) {
        int p = k;
        for (int i = k + 1; i < N; i++)
            if (fabs(PL_AT(T, N, i, k)) > fabs(PL_AT(T, N, p, k))) p = i;
        if (PL_AT(T, N, p, k) == 0.0) return k + 1;
        if (p != k) {
            for (int j = 0; j < N; j++) {
                double t = PL_AT(T, N, k, j);
                PL_AT(T, N, k, j) = PL_AT(T, N, p, j), PL_AT(T, N, p, j) = t;
                t = PL_AT(E, N, k, j);
                PL_AT(E, N, k, j) = PL_AT(E, N, p, j), PL_AT(E, N, p, j) = t;
            }
        }
        for (int i = k + 1; i < N; i++) {
            double l = PL_AT(T, N, i, k) / PL_AT(T, N, k, k);
            for (int j = k + 1; j < N; j++) PL_AT(T, N, i, j) -= l * PL_AT(T, N, k, j);
            for (int j = 0; j < N; j++) PL_AT(E, N, i, j) -= l * PL_AT(E, N, k, j);
        }
    }
    for (int j = 0; j < N; j++)
        for (int i = N - 1; i >= 0; i--) {
            double x = PL_AT(E, N, i, j);
            for (int c = i + 1; c < N; c++) x -= PL_AT(T, N, i, c) * PL_AT(E, N, c, j);
            PL_AT(E, N, i, j) = x / PL_AT(T, N, i, i);
        }
    return 0;
}

/* E = expm(M), M N x N (overwritten); w holds 6 N^2 doubles, ipiv N ints. */
static pl_status expm(int N, int small, double *M, double *E, double *w, lapack_int *ipiv, pl_error *err)
{
    size_t NN = (size_t)N * (size_t)N;
    double *M2 = w, *M4 = M2 + NN, *M6 = M4 + NN, *U = M6 + NN, *V = U + NN, *T = V + NN;
    double norm = 0.0;
    if (!small) norm = LAPACKE_dlange(LAPACK_COL_MAJOR, '1', N, N, M, N);
    for (int j = 0; small && j < N; j++) {
        double c = 0.0;
        for (int i = 0; i < N; i++) c += fabs(PL_AT(M, N, i, j));
        norm = fmax(norm, c);
    }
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
    mul(N, small, M, M, M2);
    mul(N, small, M2, M2, M4);
    mul(N, small, M2, M4, M6);
    /* U = M (odd part), V = even part: p(M) = V + U, q(M) = V - U */
    memset(T, 0, NN * sizeof *T);
    memset(V, 0, NN * sizeof *V);
    if (degree == 13) {
        const double *b = B13;
        for (size_t k = 0; k < NN; k++) T[k] = b[13] * M6[k] + b[11] * M4[k] + b[9] * M2[k];
        mul(N, small, M6, T, U);
        for (size_t k = 0; k < NN; k++) U[k] += b[7] * M6[k] + b[5] * M4[k] + b[3] * M2[k];
        for (int i = 0; i < N; i++) U[(size_t)i * (size_t)N + (size_t)i] += b[1];
        memcpy(T, U, NN * sizeof *T);
        mul(N, small, M, T, U);
        for (size_t k = 0; k < NN; k++) T[k] = b[12] * M6[k] + b[10] * M4[k] + b[8] * M2[k];
        mul(N, small, M6, T, V);
        for (size_t k = 0; k < NN; k++) V[k] += b[6] * M6[k] + b[4] * M4[k] + b[2] * M2[k];
        for (int i = 0; i < N; i++) V[(size_t)i * (size_t)N + (size_t)i] += b[0];
    } else {
        double b[10];
        pade_coefficients(degree, b);
        /* powers M^2, M^4, M^6 and, for degree 9, M^8 = M4 M4 (into V first) */
        const double *P[5] = {NULL, M2, M4, M6, NULL};
        if (degree == 9) {
            mul(N, small, M4, M4, V);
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
        mul(N, small, M, T, odd);
        memcpy(V, even, NN * sizeof *V);
    }
    /* (V - U) E = V + U */
    for (size_t k = 0; k < NN; k++) {
        E[k] = V[k] + U[k];
        T[k] = V[k] - U[k];
    }
    int info = solve(N, small, T, E, ipiv);
    if (info != 0)
        return pl_fail(err, PL_E_NUMERIC,
                       "c2d: the Pade denominator of the matrix exponential is singular (LAPACK "
                       "dgesv info %d)", (int)info);
    for (int k = 0; k < s; k++) { /* squaring: expm(M) = expm(M / 2^s)^(2^s) */
        mul(N, small, E, E, T);
        memcpy(E, T, NN * sizeof *E);
    }
    return PL_OK;
}

/* E = expm(M) (M overwritten) after the diagonal scaling M = D Ms D^-1, D = diag(scale) (powers
 * of 2, dgebal): expm(M) = D expm(Ms) D^-1. scale: N doubles; w, ipiv: as expm. */
static pl_status expm_balanced(int N, int small, double *M, double *E, double *scale, double *w,
                               lapack_int *ipiv, pl_error *err)
{
    lapack_int ilo = 1, ihi = N;
    if (LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', N, M, N, &ilo, &ihi, scale) != 0)
        for (int i = 0; i < N; i++) scale[i] = 1.0;
    pl_status st = expm(N, small, M, E, w, ipiv, err);
    if (!st)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) PL_AT(E, N, i, j) *= scale[i] / scale[j];
    return st;
}

pl_status pl_expm_small(int N, const double *A, double h, double *E, pl_error *err)
{
    if (N < 1 || N > PL_EXPM_SMALL_MAX)
        return pl_fail(err, PL_E_INVALID, "expm: order %d (allowed: 1 to %d)", N, PL_EXPM_SMALL_MAX);
    enum { NN = PL_EXPM_SMALL_MAX * PL_EXPM_SMALL_MAX };
    double M[NN], w[6 * NN], scale[PL_EXPM_SMALL_MAX];
    lapack_int ipiv[PL_EXPM_SMALL_MAX];
    for (int k = 0; k < N * N; k++) M[k] = h * A[k];
    pl_status st = expm_balanced(N, 1, M, E, scale, w, ipiv, err);
    for (int k = 0; k < N * N && !st; k++)
        if (!isfinite(E[k])) st = pl_fail(err, PL_E_NUMERIC, "expm: the exponential overflows");
    return st;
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
    st = expm_balanced(N, 0, M, E, scale, work, ipiv, err);
    if (!st) {
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) PL_AT(Ad, n, i, j) = PL_AT(E, N, i, j);
        for (int j = 0; j < m; j++)
            for (int i = 0; i < n; i++)
                PL_AT(Bd, n, i, j) = PL_AT(E, N, i, n + j);
        for (size_t k = 0; k < (size_t)n * (size_t)n && !st; k++)
            if (!isfinite(Ad[k])) st = pl_fail(err, PL_E_NUMERIC, "c2d: the exponential overflows");
        for (size_t k = 0; k < (size_t)n * (size_t)m && !st; k++)
            if (!isfinite(Bd[k])) st = pl_fail(err, PL_E_NUMERIC, "c2d: the exponential overflows");
    }
    pl_free(w);
    pl_free(ipiv);
    return st;
}
