/* Control design (pl_lqr, pl_kalman, pl_lqg, pl_balred) against independent references: closed
 * forms of scalar and double-integrator regulators and filters, the residuals of the continuous
 * and discrete Riccati equations, closed-loop poles by a separate eigenvalue solve, Hankel
 * singular values from Gramians solved by Kronecker products, the H-infinity error of balanced
 * truncation on a frequency grid against its bound, and the refusals. */
#include "support.h"

#include <complex.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define AT(a, ld, i, j) ((a)[(size_t)(i) + (size_t)(ld) * (size_t)(j)])

static double rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return ((*s >> 8) & 0xffff) / 32768.0 - 1.0;
}

static double *dnew(size_t n)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    assert_non_null(p);
    return p;
}

/* c = alpha op(a) op(b) + beta c, op = transpose when ta/tb; a is (ta ? k x r : r x k). */
static void mul(int r, int c_, int k, double alpha, const double *a, int ta, const double *b,
                int tb, double beta, double *c)
{
    for (int j = 0; j < c_; j++)
        for (int i = 0; i < r; i++) {
            double s = 0.0;
            for (int l = 0; l < k; l++)
                s += (ta ? AT(a, k, l, i) : AT(a, r, i, l)) * (tb ? AT(b, c_, j, l) : AT(b, k, l, j));
            AT(c, r, i, j) = alpha * s + beta * AT(c, r, i, j);
        }
}

static double fro(const double *a, size_t n)
{
    double s = 0.0;
    for (size_t k = 0; k < n; k++) s += a[k] * a[k];
    return sqrt(s);
}

static double maxdiff(const double *a, const double *b, size_t n)
{
    double d = 0.0;
    for (size_t k = 0; k < n; k++) d = fmax(d, fabs(a[k] - b[k]));
    return d;
}

/* Relative residual of the Riccati equation of pl_lqr (continuous or discrete), with the gain
 * computed here from X: ||res||_F / (sum of the norms of its terms). */
static double riccati_residual(int n, int m, const double *A, const double *B, const double *Q,
                               const double *R, const double *N, double Ts, const double *X)
{
    size_t nn = (size_t)n * n, nm = (size_t)n * m;
    double *F = dnew(nm), *H = dnew((size_t)m * m), *G = dnew(nm), *res = dnew(nn), *t = dnew(nn),
           *Hi = dnew((size_t)m * m);
    double scale = fro(Q, nn);
    /* F = X B (continuous) or A'X B (discrete), plus N; H = R (+ B'XB) */
    memcpy(H, R, sizeof(double) * (size_t)m * m);
    if (Ts > 0.0) {
        double *XB = dnew(nm);
        mul(n, m, n, 1.0, X, 0, B, 0, 0.0, XB);
        mul(n, m, n, 1.0, A, 1, XB, 0, 0.0, F);
        mul(m, m, n, 1.0, B, 1, XB, 0, 1.0, H);
        mul(n, n, n, 1.0, X, 0, A, 0, 0.0, t);
        mul(n, n, n, 1.0, A, 1, t, 0, 0.0, res); /* A'XA */
        scale += fro(res, nn) + fro(X, nn);
        for (size_t k = 0; k < nn; k++) res[k] += Q[k] - X[k];
        free(XB);
    } else {
        mul(n, m, n, 1.0, X, 0, B, 0, 0.0, F);
        mul(n, n, n, 1.0, A, 1, X, 0, 0.0, res);
        mul(n, n, n, 1.0, X, 0, A, 0, 1.0, res); /* A'X + XA */
        mul(n, n, n, 1.0, A, 1, X, 0, 0.0, t);
        scale += 2.0 * fro(t, nn);
        for (size_t k = 0; k < nn; k++) res[k] += Q[k];
    }
    if (N)
        for (size_t k = 0; k < nm; k++) F[k] += N[k];
    /* res -= F H^-1 F' */
    memcpy(Hi, H, sizeof(double) * (size_t)m * m);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < m; j++) AT(G, m, j, i) = AT(F, n, i, j);
    assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', m, n, Hi, m, G, m), 0); /* G = H^-1 F' */
    mul(n, n, m, 1.0, F, 0, G, 0, 0.0, t);
    scale += fro(t, nn);
    for (size_t k = 0; k < nn; k++) res[k] -= t[k];
    double r = fro(res, nn) / scale;
    free(F), free(H), free(G), free(res), free(t), free(Hi);
    return r;
}

/* Sorted eigenvalues (modulus, then imaginary part) by LAPACK, for comparisons. */
static int cmp2(const void *a, const void *b)
{
    const double *x = a, *y = b;
    double mx = hypot(x[0], x[1]), my = hypot(y[0], y[1]);
    if (fabs(mx - my) > 1e-9 * fmax(mx, my)) return mx < my ? -1 : 1;
    return (x[1] > y[1]) - (x[1] < y[1]);
}
static void eig_sorted(int n, const double *a, double *re, double *im)
{
    double *c = dnew((size_t)n * n), *p = dnew(2 * (size_t)n);
    memcpy(c, a, sizeof(double) * (size_t)n * n);
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, c, n, re, im, NULL, 1, NULL, 1), 0);
    for (int k = 0; k < n; k++) p[2 * k] = re[k], p[2 * k + 1] = im[k];
    qsort(p, (size_t)n, 2 * sizeof *p, cmp2);
    for (int k = 0; k < n; k++) re[k] = p[2 * k], im[k] = p[2 * k + 1];
    free(c), free(p);
}

/* ---- regulator: closed forms ----------------------------------------------------------- */

static void lqr_scalar_closed_forms(void **state)
{
    (void)state;
    const double cases[][4] = {{-1.0, 1.0, 1.0, 1.0}, {2.0, 0.5, 3.0, 0.1}, {0.0, 2.0, 5.0, 7.0},
                               {-3.0, -1.5, 0.2, 4.0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double a = cases[c][0], b = cases[c][1], q = cases[c][2], r = cases[c][3];
        double K, X, pr, pi;
        pl_error e;
        /* continuous: 2 a x - b^2 x^2 / r + q = 0, k = b x / r, pole -sqrt(a^2 + b^2 q / r) */
        assert_int_equal(pl_lqr(1, 1, &a, &b, &q, &r, NULL, 0.0, &K, &X, &pr, &pi, &e), PL_OK);
        double x = r * (a + sqrt(a * a + b * b * q / r)) / (b * b);
        assert_rel(X, x, 1e-13);
        assert_rel(K, b * x / r, 1e-13);
        assert_rel(pr, -sqrt(a * a + b * b * q / r), 1e-13);
        assert_true(pi == 0.0);
        /* with a cross weight n: the same for a - b n / r, q - n^2 / r, and k = (b x + n) / r */
        double nw = 0.3 * sqrt(q * r), at = a - b * nw / r, qt = q - nw * nw / r;
        assert_int_equal(pl_lqr(1, 1, &a, &b, &q, &r, &nw, 0.0, &K, &X, NULL, NULL, &e), PL_OK);
        x = r * (at + sqrt(at * at + b * b * qt / r)) / (b * b);
        assert_rel(X, x, 1e-13);
        assert_rel(K, (b * x + nw) / r, 1e-13);
        /* discrete, Ts = 0.1: b^2 x^2 + (r (1 - a^2) - q b^2) x - q r = 0 for a -> ad */
        double ad = 0.5 * a + 0.3, Ts = 0.1;
        assert_int_equal(pl_lqr(1, 1, &ad, &b, &q, &r, NULL, Ts, &K, &X, &pr, &pi, &e), PL_OK);
        double bb = r * (1.0 - ad * ad) - q * b * b;
        x = (-bb + sqrt(bb * bb + 4.0 * b * b * q * r)) / (2.0 * b * b);
        assert_rel(X, x, 1e-12);
        assert_rel(K, ad * b * x / (r + b * b * x), 1e-12);
        assert_rel(pr, ad - b * K, 1e-12);
    }
}

/* theta'' = u: K = [sqrt(q1/r), sqrt(2 sqrt(q1 r)/r + q2/r)], X = [x2 x3 / r, x2; x2, x3] with
 * x2 = sqrt(q1 r), x3 = sqrt(r (2 x2 + q2)) (the three scalar equations of the ARE). */
static void lqr_double_integrator_closed_form(void **state)
{
    (void)state;
    const double A[4] = {0, 0, 1, 0}, B[2] = {0, 1};
    const double w[][3] = {{1, 0, 1}, {4, 1, 2}, {1e4, 3, 0.01}, {0.5, 20, 10}};
    for (size_t c = 0; c < sizeof w / sizeof w[0]; c++) {
        double q1 = w[c][0], q2 = w[c][1], r = w[c][2];
        double Q[4] = {q1, 0, 0, q2}, K[2], X[4], pr[2], pi[2];
        pl_error e;
        assert_int_equal(pl_lqr(2, 1, A, B, Q, &r, NULL, 0.0, K, X, pr, pi, &e), PL_OK);
        double x2 = sqrt(q1 * r), x3 = sqrt(r * (2.0 * x2 + q2));
        assert_rel(K[0], sqrt(q1 / r), 1e-10);
        assert_rel(K[1], sqrt(2.0 * sqrt(q1 * r) / r + q2 / r), 1e-9);
        assert_rel(X[0], x2 * x3 / r, 1e-9);
        assert_rel(X[1], x2, 1e-9);
        assert_rel(X[2], x2, 1e-9);
        assert_rel(X[3], x3, 1e-9);
        /* poles: s^2 + k2 s + k1 = 0 */
        double disc = K[1] * K[1] - 4.0 * K[0];
        for (int k = 0; k < 2; k++) {
            double er = disc < 0 ? -K[1] / 2 : (-K[1] + (k ? 1 : -1) * sqrt(disc)) / 2;
            double ei = disc < 0 ? (k ? 1 : -1) * sqrt(-disc) / 2 : 0.0;
            if (disc >= 0 && k == 0) er = (-K[1] + sqrt(disc)) / 2; /* smaller modulus first */
            if (disc >= 0 && k == 1) er = (-K[1] - sqrt(disc)) / 2;
            assert_rel_floor(pr[k], er, 1e-10, K[1]);
            assert_rel_floor(pi[k], ei, 1e-10, K[1]);
        }
    }
}

/* ---- regulator: residuals on random systems -------------------------------------------- */

static void random_problem(unsigned *seed, int n, int m, double *A, double *B, double *Q,
                           double *R, double *N, double scale_a)
{
    for (int k = 0; k < n * n; k++) A[k] = scale_a * rnd(seed);
    for (int k = 0; k < n * m; k++) B[k] = rnd(seed);
    /* [Q N; N' R] = W' W + [0 0; 0 I/2] >= 0, W random (n + m) x (n + m) */
    int k = n + m;
    double *W = dnew((size_t)k * k), *M = dnew((size_t)k * k);
    for (int i = 0; i < k * k; i++) W[i] = rnd(seed);
    mul(k, k, k, 1.0, W, 1, W, 0, 0.0, M);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) AT(Q, n, i, j) = AT(M, k, i, j);
    for (int j = 0; j < m; j++)
        for (int i = 0; i < m; i++) AT(R, m, i, j) = AT(M, k, n + i, n + j) + (i == j ? 0.5 : 0.0);
    if (N)
        for (int j = 0; j < m; j++)
            for (int i = 0; i < n; i++) AT(N, n, i, j) = AT(M, k, i, n + j);
    free(W), free(M);
}

static void lqr_riccati_residuals_random(void **state)
{
    (void)state;
    unsigned seed = 17;
    const int sizes[][2] = {{2, 1}, {4, 2}, {6, 2}, {9, 3}, {12, 4}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++)
        for (int disc = 0; disc < 2; disc++)
            for (int cross = 0; cross < 2; cross++) {
                int n = sizes[c][0], m = sizes[c][1];
                double *A = dnew((size_t)n * n), *B = dnew((size_t)n * m), *Q = dnew((size_t)n * n),
                       *R = dnew((size_t)m * m), *N = dnew((size_t)n * m), *K = dnew((size_t)n * m),
                       *X = dnew((size_t)n * n), *pr = dnew(n), *pi = dnew(n), *Acl = dnew((size_t)n * n),
                       *er = dnew(n), *ei = dnew(n);
                random_problem(&seed, n, m, A, B, Q, R, cross ? N : NULL, disc ? 0.6 : 1.5);
                double Ts = disc ? 0.05 : 0.0;
                pl_error e;
                pl_status st = pl_lqr(n, m, A, B, Q, R, cross ? N : NULL, Ts, K, X, pr, pi, &e);
                if (st != PL_OK) print_error("%s\n", e.message);
                assert_int_equal(st, PL_OK);
                double res = riccati_residual(n, m, A, B, Q, R, cross ? N : NULL, Ts, X);
                if (res > 1e-12) print_error("n %d m %d disc %d cross %d: residual %.3g\n", n, m, disc, cross, res);
                assert_true(res <= 1e-12);
                /* X symmetric positive semidefinite */
                for (int i = 0; i < n; i++)
                    for (int j = 0; j < n; j++) assert_true(AT(X, n, i, j) == AT(X, n, j, i));
                double *Xc = dnew((size_t)n * n), *xe = dnew(n);
                memcpy(Xc, X, sizeof(double) * (size_t)n * n);
                assert_int_equal(LAPACKE_dsyev(LAPACK_COL_MAJOR, 'N', 'U', n, Xc, n, xe), 0);
                assert_true(xe[0] >= -1e-12 * fabs(xe[n - 1]));
                /* K from X by the formula of the header, and the poles of A - B K */
                double *F = dnew((size_t)n * m), *H = dnew((size_t)m * m), *Kx = dnew((size_t)m * n);
                memcpy(H, R, sizeof(double) * (size_t)m * m);
                if (disc) {
                    double *XB = dnew((size_t)n * m);
                    mul(n, m, n, 1.0, X, 0, B, 0, 0.0, XB);
                    mul(n, m, n, 1.0, A, 1, XB, 0, 0.0, F);
                    mul(m, m, n, 1.0, B, 1, XB, 0, 1.0, H);
                    free(XB);
                } else {
                    mul(n, m, n, 1.0, X, 0, B, 0, 0.0, F);
                }
                for (int i = 0; i < n; i++)
                    for (int j = 0; j < m; j++) AT(Kx, m, j, i) = AT(F, n, i, j) + (cross ? AT(N, n, i, j) : 0.0);
                assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', m, n, H, m, Kx, m), 0);
                assert_true(maxdiff(K, Kx, (size_t)n * m) <= 1e-12 * fro(Kx, (size_t)n * m));
                memcpy(Acl, A, sizeof(double) * (size_t)n * n);
                mul(n, n, m, -1.0, B, 0, K, 0, 1.0, Acl);
                eig_sorted(n, Acl, er, ei);
                for (int k = 0; k < n; k++) {
                    assert_rel_floor(pr[k], er[k], 1e-10, 1.0);
                    assert_rel_floor(pi[k], ei[k], 1e-10, 1.0);
                    if (disc) assert_true(hypot(pr[k], pi[k]) < 1.0);
                    else assert_true(pr[k] < 0.0);
                }
                free(A), free(B), free(Q), free(R), free(N), free(K), free(X), free(pr), free(pi);
                free(Acl), free(er), free(ei), free(Xc), free(xe), free(F), free(H), free(Kx);
            }
}

/* ---- the plant: the assumed-modes model, rigid hub angle --------------------------------- */

typedef struct plant {
    int nq, n, m, p;
    double *A, *B, *C; /* x = [q; q'], 2 nq states */
} plant;

static plant plant_build_kind(pl_model_kind kind, int size, double beta)
{
    pl_params par;
    pl_params_default(&par);
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    o.damping.beta = beta; /* s, D = beta K */
    pl_system *s = NULL;
    pl_error e = {0};
    if (pl_system_build(&par, &o, &s, &e)) fail_msg("build: %s", e.message);
    plant P;
    P.nq = pl_system_ndof(s);
    P.n = 2 * P.nq;
    P.m = pl_system_ninputs(s);
    P.p = pl_system_noutputs(s);
    int nq = P.nq, n = P.n;
    double *M = dnew((size_t)nq * nq), *D = dnew((size_t)nq * nq), *K = dnew((size_t)nq * nq),
           *Bq = dnew((size_t)nq * P.m), *Cq = dnew((size_t)P.p * nq),
           *X = dnew((size_t)nq * (2 * nq + P.m));
    assert_int_equal(pl_system_dense(s, 1000, M, D, K, Bq, Cq, &e), PL_OK);
    memcpy(X, K, sizeof(double) * (size_t)nq * nq);
    memcpy(X + (size_t)nq * nq, D, sizeof(double) * (size_t)nq * nq);
    memcpy(X + 2 * (size_t)nq * nq, Bq, sizeof(double) * (size_t)nq * P.m);
    assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', nq, 2 * nq + P.m, M, nq, X, nq), 0);
    P.A = dnew((size_t)n * n);
    P.B = dnew((size_t)n * P.m);
    P.C = dnew((size_t)P.p * n);
    for (int i = 0; i < nq; i++) {
        AT(P.A, n, i, nq + i) = 1.0;
        for (int j = 0; j < nq; j++) {
            AT(P.A, n, nq + i, j) = -AT(X, nq, i, j);
            AT(P.A, n, nq + i, nq + j) = -AT(X, nq, i, nq + j);
        }
        for (int j = 0; j < P.m; j++) AT(P.B, n, nq + i, j) = AT(X, nq, i, 2 * nq + j);
    }
    for (int j = 0; j < nq; j++)
        for (int i = 0; i < P.p; i++) AT(P.C, P.p, i, j) = AT(Cq, P.p, i, j);
    assert_string_equal(pl_system_output_name(s, 0), "theta");
    assert_string_equal(pl_system_output_name(s, 1), "tip");
    assert_string_equal(pl_system_input_name(s, 0), "tau");
    free(M), free(D), free(K), free(Bq), free(Cq), free(X);
    pl_system_free(s);
    return P;
}

static plant plant_build(int modes, double beta) { return plant_build_kind(PL_MODEL_AMM, modes, beta); }

static void plant_free(plant *P) { free(P->A), free(P->B), free(P->C); }

/* Q = sum w_k c_k' c_k over output rows k of C (p x n). */
static void output_weight(const plant *P, const double *w, double *Q)
{
    int n = P->n;
    memset(Q, 0, sizeof(double) * (size_t)n * n);
    for (int k = 0; k < P->p; k++)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) AT(Q, n, i, j) += w[k] * AT(P->C, P->p, k, i) * AT(P->C, P->p, k, j);
}

static void lqr_plant_rigid_mode(void **state)
{
    (void)state;
    /* the reduced FEM first, 8 elements: ||A|| = 5e9 with poles up to 2e4 rad/s. Undamped, its
     * top mode barely moves under this design (closed loop Re s = -8e-6 at 1.8e4 rad/s), on the
     * stability boundary to working precision; with stiffness damping 1e-5 s it is well posed. */
    plant F = plant_build_kind(PL_MODEL_FEM, 8, 1e-5);
    {
        int n = F.n;
        double *Q = dnew((size_t)n * n), *K = dnew((size_t)n), *X = dnew((size_t)n * n), r = 1.0;
        double w[16] = {1.0, 1e4};
        assert_true(F.p <= 16);
        output_weight(&F, w, Q);
        pl_error e;
        pl_status st = pl_lqr(n, 1, F.A, F.B, Q, &r, NULL, 0.0, K, X, NULL, NULL, &e);
        if (st != PL_OK) print_error("fem: %s (p %d)\n", e.message, F.p);
        assert_int_equal(st, PL_OK);
        double res = riccati_residual(n, 1, F.A, F.B, Q, &r, NULL, 0.0, X);
        print_message("fem 8 lqr: Riccati residual %.3g, K[theta] %.12g\n", res, K[0]);
        assert_true(res <= 1e-9);
        assert_rel(K[0], 1.0, 1e-8);
        free(Q), free(K), free(X);
    }
    plant_free(&F);

    plant P = plant_build(4, 0.0); /* undamped: elastic modes on the imaginary axis */
    int n = P.n;
    double *Q = dnew((size_t)n * n), *K = dnew((size_t)n), *X = dnew((size_t)n * n), *pr = dnew(n),
           *pi = dnew(n), r = 1.0;
    pl_error e;
    /* theta and tip weighted, torque only */
    const double w1[3] = {1.0, 1e4, 0.0};
    output_weight(&P, w1, Q);
    pl_status st = pl_lqr(n, 1, P.A, P.B, Q, &r, NULL, 0.0, K, X, pr, pi, &e);
    if (st != PL_OK) print_error("%s\n", e.message);
    assert_int_equal(st, PL_OK);
    double res = riccati_residual(n, 1, P.A, P.B, Q, &r, NULL, 0.0, X);
    print_message("plant lqr: Riccati residual %.3g, K[theta] %.6g, slowest pole %.4g%+.4gi\n", res,
                  K[0], pr[0], pi[0]);
    assert_true(res <= 1e-11);
    for (int k = 0; k < n; k++) assert_true(pr[k] < 0.0);
    /* theta enters no equation of motion (column 0 of A is zero), so entry (0,0) of the
     * Riccati equation reads q_theta = r K_theta^2: K_theta = sqrt(1 / 1) */
    assert_rel(K[0], 1.0, 1e-10);

    /* no weight on theta: the rigid mode is not detectable */
    const double w2[3] = {0.0, 1e4, 1.0};
    output_weight(&P, w2, Q);
    memset(K, 0, sizeof(double) * (size_t)n);
    st = pl_lqr(n, 1, P.A, P.B, Q, &r, NULL, 0.0, K, X, pr, pi, &e);
    print_message("no theta weight: %s\n", e.message);
    assert_int_equal(st, PL_E_INVALID);
    assert_non_null(strstr(e.message, "not detectable"));
    assert_non_null(strstr(e.message, "s = 0"));
    assert_non_null(strstr(e.message, "x[0]")); /* theta */
    for (int k = 0; k < n; k++) assert_true(K[k] == 0.0); /* no partial output */

    /* an input that reaches nothing: the marginal modes are not stabilizable */
    double *Bz = dnew((size_t)n);
    output_weight(&P, w1, Q);
    st = pl_lqr(n, 1, P.A, Bz, Q, &r, NULL, 0.0, K, X, pr, pi, &e);
    assert_int_equal(st, PL_E_INVALID);
    assert_non_null(strstr(e.message, "not stabilizable"));
    free(Bz);
    free(Q), free(K), free(X), free(pr), free(pi);
    plant_free(&P);
}

/* ---- refusals ---------------------------------------------------------------------------- */

static void lqr_refusals(void **state)
{
    (void)state;
    const double A[4] = {0, 0, 1, 0}, B[2] = {0, 1};
    double Q[4] = {1, 0, 0, 1}, R = 1.0, K[2], N[2] = {0, 0};
    pl_error e;
    struct {
        int n, m;
        const double *A, *B;
        double *Q, *R, *N, Ts;
        const char *want;
    } c[] = {
        {0, 1, A, B, Q, &R, NULL, 0.0, "n = 0 (allowed: n >= 1)"},
        {2, 0, A, B, Q, &R, NULL, 0.0, "m = 0 (allowed: m >= 1)"},
        {2, 1, A, B, Q, &R, NULL, -1.0, "Ts = -1 (allowed: 0 for continuous time"},
        {2, 1, A, B, Q, &R, NULL, NAN, "Ts = nan"},
        {2, 1, NULL, B, Q, &R, NULL, 0.0, "A is NULL"},
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        assert_int_equal(pl_lqr(c[k].n, c[k].m, c[k].A, c[k].B, c[k].Q, c[k].R, c[k].N, c[k].Ts, K,
                                NULL, NULL, NULL, &e), PL_E_INVALID);
        if (!strstr(e.message, c[k].want)) print_error("got '%s', want '%s'\n", e.message, c[k].want);
        assert_non_null(strstr(e.message, c[k].want));
        assert_int_equal(e.status, PL_E_INVALID);
    }
    double An[4] = {0, NAN, 1, 0};
    assert_int_equal(pl_lqr(2, 1, An, B, Q, &R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_string_equal(e.message, "lqr: A[1,0] = nan (every entry must be finite)");
    double Qa[4] = {1, 0.5, 0, 1};
    assert_int_equal(pl_lqr(2, 1, A, B, Qa, &R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "lqr: Q is not symmetric: Q[0,1] = 0 but Q[1,0] = 0.5"));
    double Qi[4] = {1, 0, 0, -0.5};
    assert_int_equal(pl_lqr(2, 1, A, B, Qi, &R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "lqr: Q is not positive semidefinite: its smallest eigenvalue is -0.5"));
    double R0 = 0.0, Rn = -2.0;
    assert_int_equal(pl_lqr(2, 1, A, B, Q, &R0, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "lqr: R is not positive definite"));
    assert_int_equal(pl_lqr(2, 1, A, B, Q, &Rn, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "R must be symmetric positive definite"));
    /* a cross weight too large for [Q N; N' R] >= 0 */
    N[0] = 2.0;
    assert_int_equal(pl_lqr(2, 1, A, B, Q, &R, N, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "[Q N; N' R] is not positive semidefinite: Q - N R^-1 N' has the eigenvalue -3"));
    /* not stabilizable: the second state is unstable and no input reaches it */
    const double Au[4] = {-1, 0, 0, 0.5}, Bu[2] = {1, 0};
    assert_int_equal(pl_lqr(2, 1, Au, Bu, Q, &R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_string_equal(e.message, "lqr: (A, B) is not stabilizable: the mode at s = 0.5+0i "
                                   "(largest in state x[1]) is not reached by any input");
    /* the same unreachable mode, stable: fine */
    const double As[4] = {-1, 0, 0, -0.5};
    assert_int_equal(pl_lqr(2, 1, As, Bu, Q, &R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_OK);
    /* the double integrator with only the rate weighted: theta is not detectable */
    double Qv[4] = {0, 0, 0, 1};
    assert_int_equal(pl_lqr(2, 1, A, B, Qv, &R, NULL, 0.0, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_string_equal(e.message, "lqr: (Q, A) is not detectable: the mode at s = 0+0i (largest in "
                                   "state x[0]) has no weight in Q (weight a state or an output that "
                                   "moves with it)");
    /* discrete: the double integrator sampled at 0.1 s, rate only: z = 1 not detectable */
    const double Ad[4] = {1, 0, 0.1, 1}, Bd[2] = {0.005, 0.1};
    assert_int_equal(pl_lqr(2, 1, Ad, Bd, Qv, &R, NULL, 0.1, K, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "not detectable: the mode at z = 1"));
    assert_int_equal(pl_lqr(2, 1, Ad, Bd, Q, &R, NULL, 0.1, K, NULL, NULL, NULL, &e), PL_OK);
    /* K required */
    assert_int_equal(pl_lqr(2, 1, A, B, Q, &R, NULL, 0.0, NULL, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_string_equal(e.message, "lqr: K is NULL (an m x n array is required)");
}

/* ---- Kalman filter ----------------------------------------------------------------------- */

static void kalman_closed_forms_and_duality(void **state)
{
    (void)state;
    pl_error e;
    /* scalar: x' = a x + g w, y = c x + v: 2 a p - (c p)^2 / rn + g^2 qn = 0, l = p c / rn */
    double a = 0.7, g = 2.0, c = 1.5, qn = 0.3, rn = 0.02, L, P, pr, pi;
    assert_int_equal(pl_kalman(1, 1, 1, &a, &g, &c, &qn, &rn, NULL, 0.0, &L, &P, &pr, &pi, &e), PL_OK);
    double p = rn * (a + sqrt(a * a + c * c * g * g * qn / rn)) / (c * c);
    assert_rel(P, p, 1e-13);
    assert_rel(L, p * c / rn, 1e-13);
    assert_rel(pr, a - L * c, 1e-12);
    /* discrete predictor: p = a^2 p - (a p c)^2 / (rn + c^2 p) + g^2 qn, l = a p c / (rn + c^2 p) */
    double ad = 0.9;
    assert_int_equal(pl_kalman(1, 1, 1, &ad, &g, &c, &qn, &rn, NULL, 0.01, &L, &P, &pr, &pi, &e), PL_OK);
    double bq = rn * (1.0 - ad * ad) - g * g * qn * c * c;
    p = (-bq + sqrt(bq * bq + 4.0 * c * c * g * g * qn * rn)) / (2.0 * c * c);
    assert_rel(P, p, 1e-12);
    assert_rel(L, ad * p * c / (rn + c * c * p), 1e-12);

    /* random MIMO, continuous and discrete, with correlated noise: the filter Riccati residual
     * (the regulator equation of A', C', G Qn G', Rn, G Nn) and L from P by the header's formula */
    unsigned seed = 5;
    for (int disc = 0; disc < 2; disc++) {
        int n = 6, mw = 2, np = 3;
        double *A = dnew(36), *G = dnew(12), *C = dnew(18), *Qn = dnew(4), *Rn = dnew(9), *Nn = dnew(6),
               *Lk = dnew(18), *Pk = dnew(36), *At = dnew(36), *Ct = dnew(18), *Qd = dnew(36),
               *Nd = dnew(18), *GQ = dnew(12), *Lx = dnew(18), *H = dnew(9), *F = dnew(18),
               *lr = dnew(6), *li = dnew(6), *er = dnew(6), *ei = dnew(6), *Acl = dnew(36);
        for (int k = 0; k < 36; k++) A[k] = (disc ? 0.5 : 1.2) * rnd(&seed);
        for (int k = 0; k < 12; k++) G[k] = rnd(&seed);
        for (int k = 0; k < 18; k++) C[k] = rnd(&seed);
        double W[4] = {1.0, 0.3, 0.3, 0.5}, V[9] = {0.2, 0.05, 0, 0.05, 0.3, 0.01, 0, 0.01, 0.1};
        memcpy(Qn, W, sizeof W);
        memcpy(Rn, V, sizeof V);
        for (int k = 0; k < 6; k++) Nn[k] = 0.05 * rnd(&seed);
        double Ts = disc ? 0.01 : 0.0;
        pl_status st = pl_kalman(n, mw, np, A, G, C, Qn, Rn, Nn, Ts, Lk, Pk, lr, li, &e);
        if (st != PL_OK) print_error("%s\n", e.message);
        assert_int_equal(st, PL_OK);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) AT(At, n, i, j) = AT(A, n, j, i);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < np; j++) AT(Ct, n, i, j) = AT(C, np, j, i);
        mul(n, mw, mw, 1.0, G, 0, Qn, 0, 0.0, GQ);
        mul(n, n, mw, 1.0, GQ, 0, G, 1, 0.0, Qd);
        mul(n, np, mw, 1.0, G, 0, Nn, 0, 0.0, Nd);
        double res = riccati_residual(n, np, At, Ct, Qd, Rn, Nd, Ts, Pk);
        assert_true(res <= 1e-12);
        /* L = (P C' + G Nn) Rn^-1, or (A P C' + G Nn)(Rn + C P C')^-1 */
        mul(n, np, n, 1.0, Pk, 0, Ct, 0, 0.0, F);
        memcpy(H, Rn, sizeof V);
        if (disc) {
            double *AF = dnew(18);
            mul(n, np, n, 1.0, A, 0, F, 0, 0.0, AF);
            mul(np, np, n, 1.0, C, 0, F, 0, 1.0, H);
            memcpy(F, AF, sizeof(double) * 18);
            free(AF);
        }
        for (int k = 0; k < 18; k++) F[k] += Nd[k];
        /* Lx H = F: solve H' Lx' = F' (H symmetric) */
        for (int i = 0; i < n; i++)
            for (int j = 0; j < np; j++) AT(Lx, np, j, i) = AT(F, n, i, j);
        assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', np, n, H, np, Lx, np), 0);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < np; j++) assert_rel_floor(AT(Lk, n, i, j), AT(Lx, np, j, i), 1e-11, fro(Lx, 18));
        /* the duality itself: pl_lqr on the dual problem gives L' */
        double *Kd = dnew(18);
        assert_int_equal(pl_lqr(n, np, At, Ct, Qd, Rn, Nd, Ts, Kd, NULL, NULL, NULL, &e), PL_OK);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < np; j++) assert_rel_floor(AT(Lk, n, i, j), AT(Kd, np, j, i), 1e-12, fro(Kd, 18));
        /* the poles are those of A - L C */
        memcpy(Acl, A, sizeof(double) * 36);
        mul(n, n, np, -1.0, Lk, 0, C, 0, 1.0, Acl);
        eig_sorted(n, Acl, er, ei);
        for (int k = 0; k < n; k++) {
            assert_rel_floor(lr[k], er[k], 1e-10, 1.0);
            assert_rel_floor(li[k], ei[k], 1e-10, 1.0);
        }
        free(A), free(G), free(C), free(Qn), free(Rn), free(Nn), free(Lk), free(Pk), free(At), free(Ct);
        free(Qd), free(Nd), free(GQ), free(Lx), free(H), free(F), free(lr), free(li), free(er), free(ei);
        free(Acl), free(Kd);
    }
}

static void kalman_refusals(void **state)
{
    (void)state;
    pl_error e;
    /* the double integrator measured by its rate only: the angle is not detectable */
    const double A[4] = {0, 0, 1, 0}, G[2] = {0, 1}, Crate[2] = {0, 1}, Cpos[2] = {1, 0};
    double qn = 1.0, rn = 0.01, L[2], P[4];
    assert_int_equal(pl_kalman(2, 1, 1, A, G, Crate, &qn, &rn, NULL, 0.0, L, P, NULL, NULL, &e), PL_E_INVALID);
    print_message("%s\n", e.message);
    assert_non_null(strstr(e.message, "kalman: (C, A) is not detectable: the mode at s = 0+0i"));
    assert_non_null(strstr(e.message, "x[0]"));
    /* measured by its angle: fine, and the closed form of the double integrator (dual of the
     * regulator above: L = [sqrt(2 sqrt(qn/rn)), sqrt(qn/rn)]) */
    assert_int_equal(pl_kalman(2, 1, 1, A, G, Cpos, &qn, &rn, NULL, 0.0, L, P, NULL, NULL, &e), PL_OK);
    assert_rel(L[0], sqrt(2.0 * sqrt(qn / rn)), 1e-12);
    assert_rel(L[1], sqrt(qn / rn), 1e-12);
    /* no process noise on the unstable mode */
    const double Au[4] = {0.5, 0, 0, -1}, Gu[2] = {0, 1}, Cu[2] = {1, 1};
    assert_int_equal(pl_kalman(2, 1, 1, Au, Gu, Cu, &qn, &rn, NULL, 0.0, L, P, NULL, NULL, &e), PL_E_INVALID);
    assert_string_equal(e.message, "kalman: (A, G) is not stabilizable: the mode at s = 0.5+0i "
                                   "(largest in state x[0]) is not driven by the process noise G w");
    double rbad = 0.0;
    assert_int_equal(pl_kalman(2, 1, 1, A, G, Cpos, &qn, &rbad, NULL, 0.0, L, P, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "kalman: Rn is not positive definite"));
    assert_int_equal(pl_kalman(2, 1, 0, A, G, Cpos, &qn, &rn, NULL, 0.0, L, P, NULL, NULL, &e), PL_E_INVALID);
    assert_string_equal(e.message, "kalman: p = 0 (allowed: p >= 1)");
    double qneg = -1.0;
    assert_int_equal(pl_kalman(2, 1, 1, A, G, Cpos, &qneg, &rn, NULL, 0.0, L, P, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "kalman: Qn is not positive semidefinite"));
}

/* ---- LQG --------------------------------------------------------------------------------- */

static void lqg_controller_and_separation(void **state)
{
    (void)state;
    unsigned seed = 23;
    pl_error e;
    for (int disc = 0; disc < 2; disc++) {
        int n = 5, m = 2, p = 2;
        double *A = dnew(25), *B = dnew(10), *C = dnew(10), *D = dnew(4), *Q = dnew(25), *R = dnew(4),
               *K = dnew(10), *L = dnew(10), *Ac = dnew(25), *Bc = dnew(10), *Cc = dnew(10), *Dc = dnew(4),
               *pr = dnew(10), *pi = dnew(10), *kr = dnew(5), *ki = dnew(5), *lr = dnew(5), *li = dnew(5),
               *W = dnew(25), *V = dnew(4), *ref = dnew(25);
        random_problem(&seed, n, m, A, B, Q, R, NULL, disc ? 0.6 : 1.0);
        for (int k = 0; k < 10; k++) C[k] = rnd(&seed);
        for (int k = 0; k < 4; k++) D[k] = 0.3 * rnd(&seed);
        for (int i = 0; i < n; i++) AT(W, n, i, i) = 1.0;
        V[0] = V[3] = 0.1;
        double Ts = disc ? 0.02 : 0.0;
        assert_int_equal(pl_lqr(n, m, A, B, Q, R, NULL, Ts, K, NULL, kr, ki, &e), PL_OK);
        assert_int_equal(pl_kalman(n, n, p, A, W, C, W, V, NULL, Ts, L, NULL, lr, li, &e), PL_OK);
        assert_int_equal(pl_lqg(n, m, p, A, B, C, D, K, L, Ts, Ac, Bc, Cc, Dc, pr, pi, &e), PL_OK);
        /* Ac = A - B K - L C + L D K, Bc = L, Cc = -K, Dc = 0 */
        memcpy(ref, A, sizeof(double) * 25);
        mul(n, n, m, -1.0, B, 0, K, 0, 1.0, ref);
        mul(n, n, p, -1.0, L, 0, C, 0, 1.0, ref);
        double *DK = dnew(10);
        mul(p, n, m, 1.0, D, 0, K, 0, 0.0, DK);
        mul(n, n, p, 1.0, L, 0, DK, 0, 1.0, ref);
        assert_true(maxdiff(Ac, ref, 25) <= 1e-13 * fro(ref, 25));
        assert_true(maxdiff(Bc, L, 10) == 0.0);
        for (int k = 0; k < 10; k++) assert_true(Cc[k] == -K[k]);
        for (int k = 0; k < 4; k++) assert_true(Dc[k] == 0.0);
        /* separation: the closed-loop poles are those of A - B K and of A - L C */
        double *un = dnew(20);
        for (int k = 0; k < 5; k++) un[2 * k] = kr[k], un[2 * k + 1] = ki[k];
        for (int k = 0; k < 5; k++) un[10 + 2 * k] = lr[k], un[10 + 2 * k + 1] = li[k];
        qsort(un, 10, 2 * sizeof *un, cmp2);
        for (int k = 0; k < 10; k++) {
            assert_rel_floor(pr[k], un[2 * k], 1e-8, 1.0);
            assert_rel_floor(fabs(pi[k]), fabs(un[2 * k + 1]), 1e-8, 1.0);
        }
        /* a gain that destabilizes: refused, nothing written */
        for (int k = 0; k < 10; k++) K[k] = -10.0 * K[k] - (disc ? 3.0 : 0.0);
        memset(Ac, 0, sizeof(double) * 25);
        assert_int_equal(pl_lqg(n, m, p, A, B, C, D, K, L, Ts, Ac, Bc, Cc, Dc, pr, pi, &e), PL_E_INVALID);
        assert_non_null(strstr(e.message, "lqg: the closed loop of the plant and the controller is not stable"));
        for (int k = 0; k < 25; k++) assert_true(Ac[k] == 0.0);
        free(A), free(B), free(C), free(D), free(Q), free(R), free(K), free(L), free(Ac), free(Bc), free(Cc);
        free(Dc), free(pr), free(pi), free(kr), free(ki), free(lr), free(li), free(W), free(V), free(ref);
        free(DK), free(un);
    }
}

/* The flexible link: a Kalman filter on the measured outputs and the LQG controller. Without
 * theta among the measurements the rigid mode cannot be estimated. */
static void lqg_plant(void **state)
{
    (void)state;
    plant P = plant_build(4, 1e-4);
    int n = P.n, p = P.p;
    double *Q = dnew((size_t)n * n), *K = dnew((size_t)n), *L = dnew((size_t)n * p), *Gw = dnew((size_t)n),
           *Ac = dnew((size_t)n * n), *Bc = dnew((size_t)n * p), *Cc = dnew((size_t)n), *pr = dnew(2 * (size_t)n),
           *pi = dnew(2 * (size_t)n), *lr = dnew(n), *li = dnew(n), *kr = dnew(n), *ki = dnew(n), r = 1.0;
    const double w[3] = {1.0, 1e4, 0.0};
    output_weight(&P, w, Q);
    pl_error e;
    assert_int_equal(pl_lqr(n, 1, P.A, P.B, Q, &r, NULL, 0.0, K, NULL, kr, ki, &e), PL_OK);
    /* torque noise, every output measured */
    memcpy(Gw, P.B, sizeof(double) * (size_t)n);
    double qn = 1e-2, Rn[9] = {1e-6, 0, 0, 0, 1e-8, 0, 0, 0, 1e-6};
    pl_status st = pl_kalman(n, 1, p, P.A, Gw, P.C, &qn, Rn, NULL, 0.0, L, NULL, lr, li, &e);
    if (st != PL_OK) print_error("%s\n", e.message);
    assert_int_equal(st, PL_OK);
    for (int k = 0; k < n; k++) assert_true(lr[k] < 0.0);
    assert_int_equal(pl_lqg(n, 1, p, P.A, P.B, P.C, NULL, K, L, 0.0, Ac, Bc, Cc, NULL, pr, pi, &e), PL_OK);
    for (int k = 0; k < 2 * n; k++) assert_true(pr[k] < 0.0);
    /* tip and strain only (rows 1, 2 of C): theta is not detectable */
    double *C2 = dnew(2 * (size_t)n), R2[4] = {1e-8, 0, 0, 1e-6};
    for (int j = 0; j < n; j++) AT(C2, 2, 0, j) = AT(P.C, p, 1, j), AT(C2, 2, 1, j) = AT(P.C, p, 2, j);
    assert_int_equal(pl_kalman(n, 1, 2, P.A, Gw, C2, &qn, R2, NULL, 0.0, L, NULL, NULL, NULL, &e), PL_E_INVALID);
    print_message("tip and strain measured: %s\n", e.message);
    assert_non_null(strstr(e.message, "kalman: (C, A) is not detectable: the mode at s = 0+0i (largest in state x[0])"));
    free(Q), free(K), free(L), free(Gw), free(Ac), free(Bc), free(Cc), free(pr), free(pi), free(lr), free(li);
    free(kr), free(ki), free(C2);
    plant_free(&P);
}

/* ---- balanced truncation ----------------------------------------------------------------- */

/* Gramians of a stable (A, B, C) by Kronecker products, then the Hankel singular values
 * sqrt(eig(P Q)), decreasing. */
static void hankel_reference(int n, int m, int p, const double *A, const double *B,
                             const double *C, int disc, double *hsv)
{
    int N = n * n;
    double *Kr = dnew((size_t)N * N), *P = dnew(N), *Qg = dnew(N), *PQ = dnew(N), *wr = dnew(n),
           *wi = dnew(n);
    int *piv = calloc((size_t)N, sizeof *piv);
    for (int pass = 0; pass < 2; pass++) {
        /* pass 0: A P + P A' + B B' = 0 (or A P A' - P + B B' = 0); pass 1: with A', C' C */
        double *X = pass ? Qg : P;
        memset(Kr, 0, sizeof(double) * (size_t)N * N);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double s = 0.0;
                if (pass == 0)
                    for (int k = 0; k < m; k++) s += AT(B, n, i, k) * AT(B, n, j, k);
                else
                    for (int k = 0; k < p; k++) s += AT(C, p, k, i) * AT(C, p, k, j);
                X[i + n * j] = disc ? s : -s;
            }
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                for (int k = 0; k < n; k++)
                    for (int l = 0; l < n; l++) {
                        /* row (i, j), column (k, l) of the operator on vec(X), X(k, l) */
                        double aik = pass ? AT(A, n, k, i) : AT(A, n, i, k);
                        double ajl = pass ? AT(A, n, l, j) : AT(A, n, j, l);
                        double v;
                        if (disc) v = (i == k && j == l ? 1.0 : 0.0) - aik * ajl;
                        else v = (j == l ? aik : 0.0) + (i == k ? ajl : 0.0);
                        AT(Kr, N, i + n * j, k + n * l) = v;
                    }
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, N, 1, Kr, N, piv, X, N), 0);
    }
    mul(n, n, n, 1.0, P, 0, Qg, 0, 0.0, PQ);
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, PQ, n, wr, wi, NULL, 1, NULL, 1), 0);
    for (int k = 0; k < n; k++) hsv[k] = sqrt(fmax(wr[k], 0.0));
    for (int i = 0; i < n; i++) /* decreasing */
        for (int j = i + 1; j < n; j++)
            if (hsv[j] > hsv[i]) {
                double t = hsv[i];
                hsv[i] = hsv[j], hsv[j] = t;
            }
    free(Kr), free(P), free(Qg), free(PQ), free(wr), free(wi), free(piv);
}

/* Largest singular value of (C (zI - A)^-1 B + D) - (Cr (zI - Ar)^-1 Br + Dr) at z = i w (or
 * e^{i w Ts}). */
static double error_gain(int n, int m, int p, const double *A, const double *B, const double *C,
                         const double *D, int r, const double *Ar, const double *Br,
                         const double *Cr, const double *Dr, double complex z)
{
    /* padded: OpenBLAS kernels of zgesvd read a vector length past small matrices */
    double complex *G = calloc((size_t)p * m + 16, sizeof *G);
    for (int pass = 0; pass < 2; pass++) {
        int k = pass ? r : n;
        const double *a = pass ? Ar : A, *b = pass ? Br : B, *c = pass ? Cr : C, *d = pass ? Dr : D;
        double complex *M = calloc((size_t)k * k + 1, sizeof *M), *X = calloc((size_t)k * m + 1, sizeof *X);
        lapack_int *piv = calloc((size_t)k + 1, sizeof *piv);
        for (int j = 0; j < k; j++)
            for (int i = 0; i < k; i++) M[i + (size_t)k * j] = (i == j ? z : 0.0) - AT(a, k, i, j);
        for (int j = 0; j < m; j++)
            for (int i = 0; i < k; i++) X[i + (size_t)k * j] = AT(b, k, i, j);
        if (k > 0)
            assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, k, m, (lapack_complex_double *)M, k, piv,
                                           (lapack_complex_double *)X, k), 0);
        double sg = pass ? -1.0 : 1.0;
        for (int j = 0; j < m; j++)
            for (int i = 0; i < p; i++) {
                double complex s = d ? AT(d, p, i, j) : 0.0;
                for (int l = 0; l < k; l++) s += AT(c, p, i, l) * X[l + (size_t)k * j];
                G[i + (size_t)p * j] += sg * s;
            }
        free(M), free(X), free(piv);
    }
    double sv[8];
    double complex u[1], vt[1];
    double superb[8];
    assert_int_equal(LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', 'N', p, m, (lapack_complex_double *)G, p, sv,
                                    (lapack_complex_double *)u, 1, (lapack_complex_double *)vt, 1, superb), 0);
    free(G);
    return sv[0];
}

/* A = T blockdiag(Au, As) T^-1 with Au the rigid double integrator (or its sampled form), As a
 * stable block of damped oscillators and a real pole; B and C random. Returns the unstable part
 * (Au, Bu, Cu: 2 states) and the stable part (As, Bs, Cs: n - 2 states) in block coordinates. */
static void split_system(unsigned *seed, int n, int m, int p, int disc, double *A, double *B,
                         double *C, double *Au, double *Bu, double *Cu, double *As, double *Bs,
                         double *Cs)
{
    int ns = n - 2;
    double *Ab = dnew((size_t)n * n), *T = dnew((size_t)n * n), *Ti = dnew((size_t)n * n),
           *W = dnew((size_t)n * n), *Bb = dnew((size_t)n * m), *Cb = dnew((size_t)p * n);
    lapack_int *piv = calloc((size_t)n, sizeof *piv);
    double h = 0.05; /* sample time of the discrete case */
    AT(Ab, n, 0, 1) = disc ? h : 1.0;
    if (disc) AT(Ab, n, 0, 0) = AT(Ab, n, 1, 1) = 1.0;
    for (int k = 2; k + 1 < n; k += 2) { /* zeta w = 0.05 .. , w = 1 .. */
        double w = 1.0 + 1.7 * (k - 2), z = 0.05 + 0.1 * k;
        double a11 = 0, a12 = 1, a21 = -w * w, a22 = -2 * z * w;
        if (disc) { /* a stable discrete pair: radius 0.95 - 0.1 k / n, angle w h */
            double rho = 0.95 - 0.1 * k / n, th = w * h;
            a11 = a22 = rho * cos(th), a12 = rho * sin(th), a21 = -a12;
        }
        AT(Ab, n, k, k) = a11, AT(Ab, n, k, k + 1) = a12, AT(Ab, n, k + 1, k) = a21, AT(Ab, n, k + 1, k + 1) = a22;
    }
    if (n % 2) AT(Ab, n, n - 1, n - 1) = disc ? 0.3 : -2.5;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) AT(T, n, i, j) = (i == j ? 1.0 : 0.0) + 0.3 * rnd(seed);
    for (int k = 0; k < n * m; k++) Bb[k] = rnd(seed);
    for (int k = 0; k < p * n; k++) Cb[k] = rnd(seed);
    memcpy(Ti, T, sizeof(double) * (size_t)n * n);
    for (int j = 0; j < n; j++) AT(W, n, j, j) = 1.0;
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, n, Ti, n, piv, W, n), 0); /* W = T^-1 */
    double *t = dnew((size_t)n * n);
    mul(n, n, n, 1.0, T, 0, Ab, 0, 0.0, t);
    mul(n, n, n, 1.0, t, 0, W, 0, 0.0, A);
    mul(n, m, n, 1.0, T, 0, Bb, 0, 0.0, B);
    mul(p, n, n, 1.0, Cb, 0, W, 0, 0.0, C);
    for (int j = 0; j < 2; j++) {
        for (int i = 0; i < 2; i++) AT(Au, 2, i, j) = AT(Ab, n, i, j);
        for (int i = 0; i < p; i++) AT(Cu, p, i, j) = AT(Cb, p, i, j);
    }
    for (int j = 0; j < m; j++)
        for (int i = 0; i < 2; i++) AT(Bu, 2, i, j) = AT(Bb, n, i, j);
    for (int j = 0; j < ns; j++)
        for (int i = 0; i < ns; i++) AT(As, ns, i, j) = AT(Ab, n, 2 + i, 2 + j);
    for (int j = 0; j < m; j++)
        for (int i = 0; i < ns; i++) AT(Bs, ns, i, j) = AT(Bb, n, 2 + i, j);
    for (int j = 0; j < ns; j++)
        for (int i = 0; i < p; i++) AT(Cs, p, i, j) = AT(Cb, p, i, 2 + j);
    free(Ab), free(T), free(Ti), free(W), free(Bb), free(Cb), free(piv), free(t);
}

/* max over a log grid [w0, w1] (2000 points, below the Nyquist frequency in discrete time)
 * and the frequencies extra[] of the error gain. */
static double grid_error(int disc, double w0, double w1, int n, int m, int p, const double *A,
                         const double *B, const double *C, const double *D, int r,
                         const double *Ar, const double *Br, const double *Cr, const double *Dr,
                         double Ts, const double *extra, int nextra)
{
    double worst = 0.0;
    int pts = 2000;
    for (int k = 0; k < pts + nextra; k++) {
        double w = k < pts ? w0 * pow(w1 / w0, (double)k / (pts - 1)) : extra[k - pts];
        if (disc && w * Ts > 3.14159265358979323846) continue;
        double complex z = disc ? cexp(I * w * Ts) : I * w;
        worst = fmax(worst, error_gain(n, m, p, A, B, C, D, r, Ar, Br, Cr, Dr, z));
    }
    return worst;
}

/* The block (r0 .. r0 + k - 1) of a reduced model with leading dimension nr. */
static void sub_model(int nr, int m, int p, const double *Ar, const double *Br, const double *Cr,
                      int r0, int k, double *a, double *b, double *c)
{
    for (int j = 0; j < k; j++) {
        for (int i = 0; i < k; i++) AT(a, k, i, j) = AT(Ar, nr, r0 + i, r0 + j);
        for (int i = 0; i < p; i++) AT(c, p, i, j) = AT(Cr, p, i, r0 + j);
    }
    for (int j = 0; j < m; j++)
        for (int i = 0; i < k; i++) AT(b, k, i, j) = AT(Br, nr, r0 + i, j);
}

static void balred_hankel_values_and_bound(void **state)
{
    (void)state;
    unsigned seed = 41;
    pl_error e;
    for (int disc = 0; disc < 2; disc++)
        for (int c = 0; c < 3; c++) {
            int n = 9 - c, m = 1 + c % 2, p = 2 - c % 2, ns0 = n - 2;
            double Ts = disc ? 0.05 : 0.0;
            double *A = dnew((size_t)n * n), *B = dnew((size_t)n * m), *C = dnew((size_t)p * n),
                   *D = dnew((size_t)p * m), *As = dnew((size_t)ns0 * ns0), *Bs = dnew((size_t)ns0 * m),
                   *Cs = dnew((size_t)p * ns0), *Au = dnew(4), *Bu = dnew(2 * (size_t)m), *Cu = dnew(2 * (size_t)p),
                   *Ar = dnew((size_t)n * n), *Br = dnew((size_t)n * m), *Cr = dnew((size_t)p * n),
                   *Dr = dnew((size_t)p * m), *hsv = dnew(n), *ref = dnew(ns0), *a = dnew((size_t)n * n),
                   *b = dnew((size_t)n * m), *cc = dnew((size_t)p * n);
            split_system(&seed, n, m, p, disc, A, B, C, Au, Bu, Cu, As, Bs, Cs);
            for (int k = 0; k < p * m; k++) D[k] = 0.1 * rnd(&seed);
            hankel_reference(ns0, m, p, As, Bs, Cs, disc, ref);
            double extra[8];
            int ne = 0;
            for (int k = 2; k + 1 < n; k += 2) extra[ne++] = 1.0 + 1.7 * (k - 2);
            for (int order = 2; order <= n; order++) {
                int nr = -1, ns = -1;
                double bound = -1.0;
                pl_status st = pl_balred(n, m, p, A, B, C, D, Ts, 0.0, order, 0.0, &nr, &ns, Ar, Br,
                                         Cr, Dr, hsv, &bound, &e);
                if (st != PL_OK) print_error("%s\n", e.message);
                assert_int_equal(st, PL_OK);
                assert_int_equal(ns, ns0);
                assert_int_equal(nr, order);
                for (int k = 0; k < ns; k++) assert_rel_floor(hsv[k], ref[k], 1e-9, 1e-6 * ref[0]);
                for (int k = 0; k < p * m; k++) assert_true(Dr[k] == D[k]);
                double sum = 0.0;
                for (int k = order - 2; k < ns; k++) sum += ref[k];
                assert_rel_floor(bound, 2.0 * sum, 1e-8, 1e-12 * ref[0]);
                /* Ar = blockdiag(Aur, Asr): the kept part first */
                for (int j = 0; j < nr; j++)
                    for (int i = 0; i < nr; i++)
                        if ((i < 2) != (j < 2)) assert_true(AT(Ar, nr, i, j) == 0.0);
                /* the kept part is the rigid pair: its transfer function equals Cu (zI - Au)^-1 Bu,
                 * to 1e-9 from w = 0.01 (closer to a double pole, rounding delta in Au moves it by
                 * delta / w^2) */
                sub_model(nr, m, p, Ar, Br, Cr, 0, 2, a, b, cc);
                for (int k = 0; k < 4; k++) {
                    double w = pow(10.0, -2.0 + 1.5 * k);
                    if (disc && w * Ts > 3.0) w = 3.0 / Ts;
                    double complex z = disc ? cexp(I * w * Ts) : I * w;
                    double gu = error_gain(2, m, p, Au, Bu, Cu, NULL, 0, NULL, NULL, NULL, NULL, z);
                    double du = error_gain(2, m, p, Au, Bu, Cu, NULL, 2, a, b, cc, NULL, z);
                    if (!(du <= 1e-9 * gu)) print_error("disc %d n %d order %d w %g: du %.3g gu %.3g\n", disc, n, order, w, du, gu);
                    assert_true(du <= 1e-9 * gu);
                }
                /* ||Gs - Gsr||_inf on a grid, with the stable block's frequencies added: between the
                 * first discarded Hankel value and the bound */
                int kr = nr - 2;
                sub_model(nr, m, p, Ar, Br, Cr, 2, kr, a, b, cc);
                double gerr = grid_error(disc, 1e-3, 1e4, ns0, m, p, As, Bs, Cs, D, kr, a, b, cc, D, Ts, extra, ne);
                /* and ||G - Gr|| over the band of the stable part, where the rigid parts cancel to
                 * rounding */
                double gfull = grid_error(disc, 0.1, 1e4, n, m, p, A, B, C, D, nr, Ar, Br, Cr, Dr, Ts, extra, ne);
                if (order == n) {
                    assert_true(gerr <= 1e-9 * ref[0]); /* nothing discarded */
                    assert_true(gfull <= 1e-6 * ref[0]);
                } else {
                    double first = ref[order - 2];
                    if (!(gerr <= bound * (1.0 + 1e-9) && gerr >= 0.5 * first))
                        print_error("disc %d n %d order %d: grid %.6g, first discarded %.6g, bound %.6g\n",
                                    disc, n, order, gerr, first, bound);
                    assert_true(gerr > 0.0);
                    assert_true(gerr <= bound * (1.0 + 1e-9));
                    assert_true(gerr >= 0.5 * first);
                    assert_true(gfull <= bound + 1e-6 * ref[0]);
                }
            }
            /* by tolerance: the stable states with a Hankel value above tol */
            int nr = -1, ns = -1;
            double tol = 0.5 * (ref[1] + ref[2]);
            assert_int_equal(pl_balred(n, m, p, A, B, C, D, Ts, 0.0, -1, tol, &nr, &ns, Ar, Br, Cr, Dr,
                                       hsv, NULL, &e), PL_OK);
            assert_int_equal(nr, 2 + 2);
            /* below the kept part: refused */
            assert_int_equal(pl_balred(n, m, p, A, B, C, D, Ts, 0.0, 1, 0.0, &nr, &ns, Ar, Br, Cr, Dr, hsv,
                                       NULL, &e), PL_E_INVALID);
            assert_non_null(strstr(e.message, "balred: order = 1 is below the 2 states of the unstable and marginal part"));
            free(A), free(B), free(C), free(D), free(As), free(Bs), free(Cs), free(Au), free(Bu), free(Cu);
            free(Ar), free(Br), free(Cr), free(Dr), free(hsv), free(ref), free(a), free(b), free(cc);
        }
}

/* The damped assumed-modes model: the rigid hub mode kept, the elastic part reduced. */
static void balred_plant(void **state)
{
    (void)state;
    plant P = plant_build(6, 1e-4);
    int n = P.n, m = P.m, p = P.p;
    double *Ar = dnew((size_t)n * n), *Br = dnew((size_t)n * m), *Cr = dnew((size_t)p * n),
           *Dr = dnew((size_t)p * m), *hsv = dnew(n), bound = 0.0;
    int nr, ns;
    pl_error e;
    for (int order = 4; order <= 8; order += 2) {
        pl_status st = pl_balred(n, m, p, P.A, P.B, P.C, NULL, 0.0, 0.0, order, 0.0, &nr, &ns, Ar, Br,
                                 Cr, Dr, hsv, &bound, &e);
        if (st != PL_OK) print_error("%s\n", e.message);
        assert_int_equal(st, PL_OK);
        assert_int_equal(ns, n - 2);
        assert_int_equal(nr, order);
        for (int k = 1; k < ns; k++) assert_true(hsv[k] <= hsv[k - 1]);
        double *wd = dnew(n), *wi = dnew(n);
        eig_sorted(n, P.A, wd, wi); /* increasing modulus */
        double extra[32];
        int ne = 0;
        for (int k = 0; k < n; k++)
            if (wi[k] > 0) extra[ne++] = wi[k];
        assert_true(ne == n / 2 - 1);
        /* over the elastic band (from a tenth of the first elastic frequency) */
        double gerr = grid_error(0, 0.1 * extra[0], 100.0 * extra[ne - 1], n, m, p, P.A, P.B, P.C,
                                 NULL, nr, Ar, Br, Cr, Dr, 0.0, extra, ne);
        /* the rigid part kept: s^2 (G - Gr) -> 0 against s^2 G as s -> 0 */
        double complex s0 = I * 1e-3 * extra[0];
        double g0 = error_gain(n, m, p, P.A, P.B, P.C, NULL, 0, NULL, NULL, NULL, NULL, s0);
        double d0 = error_gain(n, m, p, P.A, P.B, P.C, NULL, nr, Ar, Br, Cr, Dr, s0);
        print_message("plant balred order %d: hsv[0] %.4g, first discarded %.4g, grid error %.4g, bound "
                      "%.4g; at s = %.3gi: |G - Gr| %.3g of |G| %.3g\n", order, hsv[0], hsv[order - 2],
                      gerr, bound, cimag(s0), d0, g0);
        assert_true(gerr <= bound * (1.0 + 1e-6));
        assert_true(gerr >= 0.5 * hsv[order - 2]);
        assert_true(d0 <= 1e-6 * g0);
        free(wd), free(wi);
    }
    free(Ar), free(Br), free(Cr), free(Dr), free(hsv);
    plant_free(&P);
}

static void balred_refusals(void **state)
{
    (void)state;
    const double A[4] = {0, 0, 1, -1}, B[2] = {0, 1}, C[2] = {1, 0};
    double Ar[4], Br[2], Cr[2], hsv[2];
    int nr, ns;
    pl_error e;
    assert_int_equal(pl_balred(2, 1, 1, A, B, C, NULL, 0.0, 0.5, 1, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, NULL, &e),
                     PL_E_INVALID);
    assert_non_null(strstr(e.message, "balred: alpha = 0.5 (allowed in continuous time: alpha < 0"));
    assert_int_equal(pl_balred(2, 1, 1, A, B, C, NULL, 0.1, 1.5, 1, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, NULL, &e),
                     PL_E_INVALID);
    assert_non_null(strstr(e.message, "balred: alpha = 1.5 (allowed in discrete time: 0 < alpha < 1"));
    assert_int_equal(pl_balred(2, 1, 1, A, B, C, NULL, 0.0, 0.0, 3, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, NULL, &e),
                     PL_E_INVALID);
    assert_string_equal(e.message, "balred: order = 3 (allowed: 0 .. n = 2, or < 0 to choose it by tol)");
    assert_int_equal(pl_balred(2, 1, 1, A, B, C, NULL, 0.0, 0.0, 0, INFINITY, &nr, &ns, Ar, Br, Cr, NULL, hsv, NULL, &e),
                     PL_E_INVALID);
    assert_int_equal(pl_balred(2, 1, 1, A, B, NULL, NULL, 0.0, 0.0, 1, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, NULL, &e),
                     PL_E_INVALID);
    assert_string_equal(e.message, "balred: C is NULL (a 1 x 2 array is required)");
    /* s = 0 and s = -1: order 1 keeps the integrator, drops the stable pole */
    double bound = 0.0;
    assert_int_equal(pl_balred(2, 1, 1, A, B, C, NULL, 0.0, 0.0, 1, 0.0, &nr, &ns, Ar, Br, Cr, NULL, hsv, &bound, &e),
                     PL_OK);
    assert_int_equal(nr, 1);
    assert_int_equal(ns, 1);
    assert_true(fabs(Ar[0]) < 1e-12);
    /* 1/(s (s + 1)) = 1/s - 1/(s + 1): the stable part -1/(s+1) has the Hankel value 1/2 */
    assert_rel(hsv[0], 0.5, 1e-12);
    assert_rel(bound, 1.0, 1e-12);
}

/* pl_condense on q = [x, d]: a mass m on a spring k1 to ground, tied by a spring k2 to a node d of
 * mass eps (the fast coordinate), forced at x by u1 and at d by u2, measured y = d. With d'' = 0,
 * d = x + u2 / k2, so m x'' = -k1 x + u1 + u2 and y = x + u2 / k2: the closed forms. */
static int near(double a, double b) { return fabs(a - b) <= 1e-14; }

static void condense_closed_form(void **state)
{
    (void)state;
    const double m = 2.0, k1 = 3.0, k2 = 5.0, eps = 1e-9;
    /* A = [0 I; -M^-1 K 0], B = [0; M^-1 Bq], x = [x, d, x', d'] */
    double A[16] = {0}, B[8] = {0}, C[4] = {0, 1, 0, 0}, D[2] = {0, 0};
    A[0 + 4 * 2] = 1, A[1 + 4 * 3] = 1;
    A[2 + 4 * 0] = -(k1 + k2) / m, A[2 + 4 * 1] = k2 / m;
    A[3 + 4 * 0] = k2 / eps, A[3 + 4 * 1] = -k2 / eps;
    B[2 + 4 * 0] = 1 / m, B[3 + 4 * 1] = 1 / eps;
    const int fast[2] = {0, 1};
    double Ar[4], Br[4], Cr[2], Dr[2], T[8], S[8];
    int nr = 0;
    pl_error e = {0};
    assert_int_equal(pl_condense(2, 2, 1, A, B, C, D, fast, &nr, Ar, Br, Cr, Dr, T, S, &e), PL_OK);
    assert_int_equal(nr, 2);
    const double Ar_want[4] = {0, -k1 / m, 1, 0}, Br_want[4] = {0, 1 / m, 0, 1 / m};
    const double T_want[8] = {1, 1, 0, 0, 0, 0, 1, 1}, S_want[8] = {0, 0, 0, 0, 0, 1 / k2, 0, 0};
    for (int i = 0; i < 4; i++) assert_true(near(Ar[i], Ar_want[i]));
    for (int i = 0; i < 4; i++) assert_true(near(Br[i], Br_want[i]));
    for (int i = 0; i < 8; i++) assert_true(near(T[i], T_want[i]));
    for (int i = 0; i < 8; i++) assert_true(near(S[i], S_want[i]));
    assert_true(near(Cr[0], 1.0));
    assert_true(near(Cr[1], 0.0));
    assert_true(near(Dr[0], 0.0));
    assert_true(near(Dr[1], 1 / k2));
    /* refusals: every coordinate fast, a fast block that has no static relation, NULL outputs */
    const int all[2] = {1, 1};
    assert_int_equal(pl_condense(2, 2, 1, A, B, C, D, all, &nr, Ar, Br, Cr, Dr, T, S, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "condense: all 2 coordinates are fast (allowed: at least one slow)"));
    double A0[16];
    memcpy(A0, A, sizeof A0);
    A0[3 + 4 * 1] = 0.0, A0[3 + 4 * 0] = 0.0;
    assert_int_equal(pl_condense(2, 2, 1, A0, B, C, D, fast, &nr, Ar, Br, Cr, Dr, T, S, &e), PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "condense: the stiffness of the fast coordinates is singular"));
    assert_int_equal(pl_condense(2, 2, 1, A, B, C, D, fast, &nr, Ar, Br, Cr, Dr, NULL, S, &e), PL_E_INVALID);
    A0[0] = NAN;
    assert_int_equal(pl_condense(2, 2, 1, A0, B, C, D, fast, &nr, Ar, Br, Cr, Dr, T, S, &e), PL_E_INVALID);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(lqr_scalar_closed_forms),
        cmocka_unit_test(lqr_double_integrator_closed_form),
        cmocka_unit_test(lqr_riccati_residuals_random),
        cmocka_unit_test(lqr_plant_rigid_mode),
        cmocka_unit_test(lqr_refusals),
        cmocka_unit_test(kalman_closed_forms_and_duality),
        cmocka_unit_test(kalman_refusals),
        cmocka_unit_test(lqg_controller_and_separation),
        cmocka_unit_test(lqg_plant),
        cmocka_unit_test(balred_hankel_values_and_bound),
        cmocka_unit_test(balred_plant),
        cmocka_unit_test(balred_refusals),
        cmocka_unit_test(condense_closed_form),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
