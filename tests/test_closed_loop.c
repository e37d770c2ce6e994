/* Closed-loop simulation against exact references: the linearized models (AMM 6 modes, reduced
 * FEM 16 elements) under PD, full state feedback and an LTI controller with a state, for every
 * integrator, against the matrix exponential of the closed-loop first-order system (with a
 * tolerance study); sampled-data control against the exact discrete-time closed loop (c2d by
 * the matrix exponential, then the recurrence) with and without delay; saturation against the
 * hub's angular momentum under a constant torque; the nonlinear model against a rtol 1e-12 BDF
 * run; the refusals of controllers that do not fit. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"
#include "controller.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PL_TEST_PI 3.14159265358979323846

/* ---------------------------------------------------------------------------------------- */
/* Dense linear algebra of the references                                                    */
/* ---------------------------------------------------------------------------------------- */

/* C = A B, all n x n column-major (C distinct from A and B). */
static void matmul(int n, const double *A, const double *B, double *C)
{
    memset(C, 0, sizeof(double) * (size_t)n * (size_t)n);
    for (int j = 0; j < n; j++)
        for (int l = 0; l < n; l++) {
            double b = B[(size_t)j * n + l];
            if (b == 0.0) continue;
            for (int i = 0; i < n; i++) C[(size_t)j * n + i] += A[(size_t)l * n + i] * b;
        }
}

/* E = exp(A) by scaling and squaring with the diagonal Pade approximant of degree 6
 * (Golub and Van Loan, Algorithm 11.3.1): ||A / 2^s||_1 <= 1/2 makes its error below 1e-16.
 * A is first balanced by an exact diagonal similarity of powers of 2 (LAPACK dgebal): for an
 * oscillator in first-order form it brings ||A|| from omega^2 down to omega, and every squaring
 * saved halves the error of an undamped oscillation (each doubles it). */
static void expm_unbalanced(int n, const double *A, double *E);
static void expm(int n, const double *A, double *E)
{
    size_t nn = (size_t)n * (size_t)n;
    double *B = malloc(sizeof(double) * nn), *d = malloc(sizeof(double) * (size_t)n);
    memcpy(B, A, sizeof(double) * nn);
    int ilo, ihi;
    assert_int_equal(LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', n, B, n, &ilo, &ihi, d), 0);
    expm_unbalanced(n, B, E);
    for (int j = 0; j < n; j++) /* exp(A) = D exp(D^-1 A D) D^-1 */
        for (int i = 0; i < n; i++) E[(size_t)j * n + i] *= d[i] / d[j];
    free(B), free(d);
}

static void expm_unbalanced(int n, const double *A, double *E)
{
    size_t nn = (size_t)n * (size_t)n;
    double nrm = 0.0;
    for (int j = 0; j < n; j++) {
        double cs = 0.0;
        for (int i = 0; i < n; i++) cs += fabs(A[(size_t)j * n + i]);
        nrm = fmax(nrm, cs);
    }
    int s = nrm > 0.5 ? (int)ceil(log2(nrm / 0.5)) : 0;
    double sc = ldexp(1.0, -s);
    double *X = malloc(sizeof(double) * nn), *T = malloc(sizeof(double) * nn);
    double *N = malloc(sizeof(double) * nn), *D = malloc(sizeof(double) * nn);
    double *As = malloc(sizeof(double) * nn);
    int *piv = malloc(sizeof(int) * (size_t)n);
    for (size_t i = 0; i < nn; i++) As[i] = A[i] * sc, X[i] = N[i] = D[i] = 0.0;
    for (int i = 0; i < n; i++) X[(size_t)i * n + i] = N[(size_t)i * n + i] = D[(size_t)i * n + i] = 1.0;
    const int q = 6;
    double cfac = 1.0;
    for (int k = 1; k <= q; k++) {
        cfac *= (double)(q - k + 1) / (double)(k * (2 * q - k + 1));
        matmul(n, As, X, T);
        memcpy(X, T, sizeof(double) * nn);
        for (size_t i = 0; i < nn; i++) {
            N[i] += cfac * X[i];
            D[i] += (k % 2 ? -cfac : cfac) * X[i];
        }
    }
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, n, D, n, piv, N, n), 0);
    for (int k = 0; k < s; k++) {
        matmul(n, N, N, T);
        memcpy(N, T, sizeof(double) * nn);
    }
    memcpy(E, N, sizeof(double) * nn);
    free(X), free(T), free(N), free(D), free(As), free(piv);
}

/* y = A x (n x n) */
static void matvec(int n, const double *A, const double *x, double *y)
{
    for (int i = 0; i < n; i++) y[i] = 0.0;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) y[i] += A[(size_t)j * n + i] * x[j];
}

/* The matrix exponential against the closed form of a damped oscillator
 * x'' + 2 z w x' + w^2 x = 0: exp(A t) = e^(-z w t) [[c + z w s/wd, s/wd], [-w^2 s/wd, c - z w s/wd]]
 * with c = cos(wd t), s = sin(wd t), wd = w sqrt(1 - z^2); at w t = 300. */
static void expm_closed_form(void **state)
{
    (void)state;
    double w = 30.0, z = 0.01, t = 10.0, wd = w * sqrt(1.0 - z * z);
    double A[4] = {0.0, -w * w * t, t, -2.0 * z * w * t}, E[4];
    expm(2, A, E);
    double e = exp(-z * w * t), c = cos(wd * t), s = sin(wd * t);
    double ref[4] = {e * (c + z * w * s / wd), e * (-w * w * s / wd), e * (s / wd), e * (c - z * w * s / wd)};
    for (int i = 0; i < 4; i++) {
        print_message("expm 2x2: %+.17e vs %+.17e\n", E[i], ref[i]);
        assert_true(fabs(E[i] - ref[i]) <= 1e-12 * e * w);
    }
}

/* ---------------------------------------------------------------------------------------- */
/* The linearized plant x = [q; q'] and controllers built by hand                            */
/* ---------------------------------------------------------------------------------------- */

typedef struct plant {
    int n, nu, ny, nx;       /* ndof, inputs, outputs, 2 ndof */
    double *A, *Bx, *C;      /* nx x nx, nx x nu, ny x n */
    double *M, *Bq;          /* n x n, n x nu (second order) */
} plant;

static void plant_build(const pl_system *s, plant *P)
{
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s), nx = 2 * n;
    P->n = n, P->nu = nu, P->ny = ny, P->nx = nx;
    double *M = calloc((size_t)n * n, sizeof(double)), *D = calloc((size_t)n * n, sizeof(double));
    double *K = calloc((size_t)n * n, sizeof(double)), *B = calloc((size_t)n * nu, sizeof(double));
    P->C = calloc((size_t)ny * n, sizeof(double));
    P->M = calloc((size_t)n * n, sizeof(double));
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, 1000, M, D, K, B, P->C, &e), PL_OK);
    memcpy(P->M, M, sizeof(double) * (size_t)n * n);
    P->Bq = calloc((size_t)n * nu, sizeof(double));
    memcpy(P->Bq, B, sizeof(double) * (size_t)n * nu);
    /* R = M^-1 [K D B] */
    int nr = 2 * n + nu;
    double *R = calloc((size_t)n * nr, sizeof(double));
    memcpy(R, K, sizeof(double) * (size_t)n * n);
    memcpy(R + (size_t)n * n, D, sizeof(double) * (size_t)n * n);
    memcpy(R + (size_t)2 * n * n, B, sizeof(double) * (size_t)n * nu);
    int *piv = malloc(sizeof(int) * (size_t)n);
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, nr, M, n, piv, R, n), 0);
    P->A = calloc((size_t)nx * nx, sizeof(double));
    P->Bx = calloc((size_t)nx * nu, sizeof(double));
    for (int i = 0; i < n; i++) P->A[(size_t)(n + i) * nx + i] = 1.0;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            P->A[(size_t)j * nx + n + i] = -R[(size_t)j * n + i];
            P->A[(size_t)(n + j) * nx + n + i] = -R[(size_t)(n + j) * n + i];
        }
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < n; i++) P->Bx[(size_t)j * nx + n + i] = R[(size_t)(2 * n + j) * n + i];
    free(M), free(D), free(K), free(B), free(R), free(piv);
}

static void plant_free(plant *P)
{
    free(P->A), free(P->Bx), free(P->C), free(P->M), free(P->Bq);
    memset(P, 0, sizeof *P);
}

/* A controller block with its arrays in one allocation (ctl_free). */
static pl_controller *ctl_new(int nq, int nm, int nc, int nd, int full_state)
{
    pl_controller *k = calloc(1, sizeof *k);
    k->nq = nq, k->nm = nm, k->nc = nc, k->nd = nd, k->full_state = full_state;
    if (!full_state) k->Sx = calloc((size_t)nm * 2 * nq, sizeof(double));
    k->R = calloc((size_t)nm * 2, sizeof(double));
    if (nc > 0) {
        k->Ac = calloc((size_t)nc * nc, sizeof(double));
        k->Bc = calloc((size_t)nc * nm, sizeof(double));
        k->Cc = calloc((size_t)nd * nc, sizeof(double));
    }
    k->Dc = calloc((size_t)nd * nm + 1, sizeof(double));
    k->in = calloc((size_t)nd + 1, sizeof(int));
    return k;
}

static void ctl_free(pl_controller *k)
{
    free(k->Sx), free(k->R), free(k->Ac), free(k->Bc), free(k->Cc), free(k->Dc), free(k->in);
    free(k);
}

/* The CLI's pd:KP,KD,REF as a block: m = [theta - REF; theta'], tau = -KP m1 - KD m2. */
static pl_controller *ctl_pd(int nq, double kp, double kd, double ref)
{
    pl_controller *k = ctl_new(nq, 2, 0, 1, 0);
    k->Sx[0] = 1.0;                      /* m1 = theta */
    k->Sx[(size_t)nq * 2 + 1] = 1.0;     /* m2 = theta' (column nq) */
    k->R[0] = 1.0, k->R[3] = 1.0;        /* m -= rho */
    k->Dc[0] = -kp, k->Dc[1] = -kd;
    k->in[0] = PL_IN_TORQUE;
    k->ref.kind = ref != 0.0 ? PL_REF_STEP : PL_REF_NONE;
    k->ref.angle = ref;
    return k;
}

/* The reference, evaluated as the controller contract defines it. */
static void ref_eval(const pl_reference *r, double t, double rho[2])
{
    rho[0] = rho[1] = 0.0;
    if (r->kind == PL_REF_STEP && t >= r->t0) rho[0] = r->angle;
    if (r->kind == PL_REF_CYCLOID) {
        double s = (t - r->t0) / r->duration;
        if (s >= 1.0) rho[0] = r->angle;
        else if (s > 0.0) {
            rho[0] = r->angle * (s - sin(2.0 * PL_TEST_PI * s) / (2.0 * PL_TEST_PI));
            rho[1] = r->angle / r->duration * (1.0 - cos(2.0 * PL_TEST_PI * s));
        }
    }
}

/* Sx as a dense nm x nx matrix. */
static double *sx_dense(const pl_controller *k, int nx)
{
    double *S = calloc((size_t)k->nm * nx, sizeof(double));
    if (k->full_state)
        for (int i = 0; i < nx; i++) S[(size_t)i * k->nm + i] = 1.0;
    else
        memcpy(S, k->Sx, sizeof(double) * (size_t)k->nm * nx);
    return S;
}

/* The generator of X = [x; xc; 1] for the continuous closed loop of P and k under the constant
 * plant input u0 (nu values, may be NULL) and the constant reference rho: N = nx + nc + 1. */
static double *closed_loop(const plant *P, const pl_controller *k, const double *u0, const double rho[2], int *Nout)
{
    int nx = P->nx, nc = k ? k->nc : 0, N = nx + nc + 1, nm = k ? k->nm : 0, nd = k ? k->nd : 0;
    double *G = calloc((size_t)N * N, sizeof(double));
    for (int j = 0; j < nx; j++)
        for (int i = 0; i < nx; i++) G[(size_t)j * N + i] = P->A[(size_t)j * nx + i];
    for (int i = 0; i < nx; i++)
        for (int l = 0; u0 && l < P->nu; l++) G[(size_t)(N - 1) * N + i] += P->Bx[(size_t)l * nx + i] * u0[l];
    if (k) {
        double *S = sx_dense(k, nx), *m0 = calloc((size_t)nm + 1, sizeof(double));
        for (int r = 0; r < nm; r++) m0[r] = -(k->R[r] * rho[0] + k->R[nm + r] * rho[1]);
        for (int j = 0; j < nd; j++) {
            const double *b = &P->Bx[(size_t)k->in[j] * nx];
            for (int r = 0; r < nm; r++) { /* x' += b Dc_jr (Sx_r x + m0_r) */
                double d = k->Dc[(size_t)r * nd + j];
                for (int i = 0; i < nx; i++) {
                    for (int c = 0; c < nx; c++) G[(size_t)c * N + i] += b[i] * d * S[(size_t)c * nm + r];
                    G[(size_t)(N - 1) * N + i] += b[i] * d * m0[r];
                }
            }
            for (int l = 0; l < nc; l++)
                for (int i = 0; i < nx; i++) G[(size_t)(nx + l) * N + i] += b[i] * k->Cc[(size_t)l * nd + j];
        }
        for (int l = 0; l < nc; l++) {
            for (int c = 0; c < nc; c++) G[(size_t)(nx + c) * N + nx + l] = k->Ac[(size_t)c * nc + l];
            for (int r = 0; r < nm; r++) {
                double bc = k->Bc[(size_t)r * nc + l];
                for (int c = 0; c < nx; c++) G[(size_t)c * N + nx + l] += bc * S[(size_t)c * nm + r];
                G[(size_t)(N - 1) * N + nx + l] += bc * m0[r];
            }
        }
        free(S), free(m0);
    }
    *Nout = N;
    return G;
}

/* ---------------------------------------------------------------------------------------- */
/* Runs                                                                                      */
/* ---------------------------------------------------------------------------------------- */

#define MAXROWS 4096
typedef struct rows {
    int n, nq;
    double t[MAXROWS], theta[MAXROWS], tip[MAXROWS], tau[MAXROWS], v1[MAXROWS];
    double h[MAXROWS]; /* hub row of M q' (angular momentum about the hub, N m s) */
    const double *M;   /* dense M for h (may be NULL) */
} rows;

static int keep(const pl_sim_row *r, void *user)
{
    rows *k = user;
    assert_true(k->n < MAXROWS);
    k->t[k->n] = r->t;
    k->theta[k->n] = r->q[0];
    k->tip[k->n] = r->y[PL_OUT_TIP];
    k->tau[k->n] = r->u[PL_IN_TORQUE];
    k->v1[k->n] = r->u[PL_IN_TORQUE + 1];
    double h = 0.0;
    for (int j = 0; k->M && j < k->nq; j++) h += k->M[(size_t)j * k->nq] * r->qdot[j];
    k->h[k->n] = h;
    k->n++;
    return 0;
}

static pl_status simulate(const pl_system *s, const pl_sim_options *o, rows *r, pl_sim_stats *st)
{
    pl_error e = {0};
    const double *M = r->M;
    memset(r, 0, sizeof *r);
    r->M = M;
    r->nq = pl_system_ndof(s);
    pl_status ret = pl_simulate(s, o, keep, r, st, &e);
    if (ret) print_error("simulate: %s\n", e.message);
    return ret;
}

/* The reference rows from X0 at the times k dt: X(t) = exp(G1 t) X0 up to row k_switch, then
 * exp(G2 (t - t_switch)) (G2 NULL: G1 throughout); N x N generators. */
static void reference_rows(const plant *P, const double *G1, const double *G2, int k_switch, int N,
                           const double *X0, double dt, int nrows, rows *ref)
{
    size_t nn = (size_t)N * N;
    double *Gd = calloc(nn, sizeof(double)), *E1 = calloc(nn, sizeof(double)), *E2 = calloc(nn, sizeof(double));
    double *X = malloc(sizeof(double) * (size_t)N), *Y = malloc(sizeof(double) * (size_t)N);
    for (size_t i = 0; i < nn; i++) Gd[i] = G1[i] * dt;
    expm(N, Gd, E1);
    for (size_t i = 0; G2 && i < nn; i++) Gd[i] = G2[i] * dt;
    if (G2) expm(N, Gd, E2);
    memcpy(X, X0, sizeof(double) * (size_t)N);
    memset(ref, 0, sizeof *ref);
    for (int k = 0; k < nrows; k++) {
        ref->t[k] = k * dt;
        ref->theta[k] = X[0];
        double tip = 0.0;
        for (int j = 0; j < P->n; j++) tip += P->C[(size_t)j * P->ny + PL_OUT_TIP] * X[j];
        ref->tip[k] = tip;
        matvec(N, G2 && k >= k_switch ? E2 : E1, X, Y);
        memcpy(X, Y, sizeof(double) * (size_t)N);
    }
    ref->n = nrows;
    free(Gd), free(E1), free(E2), free(X), free(Y);
}

/* The largest real part of the eigenvalues of the leading n x n block of G (N x N). */
static double max_real_eig(const double *G, int N, int n)
{
    double *A = malloc(sizeof(double) * (size_t)n * n), *wr = malloc(sizeof(double) * (size_t)n);
    double *wi = malloc(sizeof(double) * (size_t)n), m = -INFINITY;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) A[(size_t)j * n + i] = G[(size_t)j * N + i];
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, A, n, wr, wi, NULL, 1, NULL, 1), 0);
    for (int i = 0; i < n; i++) m = fmax(m, wr[i]);
    free(A), free(wr), free(wi);
    return m;
}

/* max over rows of |a - ref| / max |ref|, for theta and tip, the larger of the two. */
static double row_error(const rows *a, const rows *ref)
{
    assert_true(a->n <= ref->n); /* a shorter run: its rows */
    double dth = 0.0, pth = 0.0, dtp = 0.0, ptp = 0.0;
    for (int k = 0; k < a->n; k++) {
        assert_true(fabs(a->t[k] - ref->t[k]) <= 1e-12);
        dth = fmax(dth, fabs(a->theta[k] - ref->theta[k]));
        pth = fmax(pth, fabs(ref->theta[k]));
        dtp = fmax(dtp, fabs(a->tip[k] - ref->tip[k]));
        ptp = fmax(ptp, fabs(ref->tip[k]));
    }
    return fmax(dth / pth, dtp / ptp);
}

static const char *method_name(pl_sim_method m)
{
    return m == PL_SIM_BDF ? "bdf" : m == PL_SIM_ADAMS ? "adams" : "esdirk";
}

/* The tolerance study of one closed loop and method: errors at rtol 1e-6, 1e-8, 1e-10 (the
 * automatic atol) shrink, and the last is below `limit` of the largest value. */
static void tolerance_study(const char *what, const pl_system *s, pl_sim_options *o, const rows *ref,
                            pl_sim_method m, const double rt[3], double limit)
{
    double err[3];
    long steps[3];
    rows *r = malloc(sizeof *r);
    r->M = NULL;
    o->method = m;
    for (int i = 0; i < 3; i++) {
        pl_sim_stats st;
        o->rtol = rt[i];
        assert_int_equal(simulate(s, o, r, &st), PL_OK);
        err[i] = row_error(r, ref);
        steps[i] = st.steps;
    }
    print_message("%-16s %-6s %4.2f s: error %.2e %.2e %.2e of the largest value at rtol %g %g %g "
                  "(%ld %ld %ld steps)\n", what, method_name(m), o->t_end, err[0], err[1], err[2], rt[0],
                  rt[1], rt[2], steps[0], steps[1], steps[2]);
    assert_true(err[2] < limit);
    assert_true(err[1] < err[0] && err[2] < err[1]);
    free(r);
}

static pl_system *build(pl_model_kind kind, int size) { return pl_test_build(NULL, kind, size); }

/* Every method on a linear closed loop, rtol 1e-6, 1e-8, 1e-10: ESDIRK, BDF and, on the AMM,
 * Adams. On the FEM, whose undamped high modes hold BDF to order 2, BDF2 needs about 1e7 steps
 * a second at rtol 1e-10: its study there is rtol 1e-6, 1e-7, 1e-8 over 0.25 s, to 1e-5. */
static void all_methods(const char *what, const pl_system *s, pl_sim_options *o, const rows *ref)
{
    static const double tight[3] = {1e-6, 1e-8, 1e-10}, bdf2[3] = {1e-6, 1e-7, 1e-8};
    int amm = pl_system_kind(s) == PL_MODEL_AMM;
    tolerance_study(what, s, o, ref, PL_SIM_ESDIRK, tight, 1e-8);
    if (amm) {
        tolerance_study(what, s, o, ref, PL_SIM_BDF, tight, 1e-8);
        tolerance_study(what, s, o, ref, PL_SIM_ADAMS, tight, 1e-8);
    } else {
        double t_end = o->t_end;
        o->t_end = 0.25;
        tolerance_study(what, s, o, ref, PL_SIM_BDF, bdf2, 1e-5);
        o->t_end = t_end;
    }
}

static void linear_options(pl_sim_options *o, const pl_controller *k)
{
    pl_sim_options_default(o);
    o->linear = 1;
    o->t_end = 1.0;
    o->dt_out = 0.01;
    o->ctrl = k;
}

/* The default options (rtol 1e-8, automatic atol and rate scale, ESDIRK): within `limit` of the
 * largest value of theta and of the tip. */
static void default_tolerances(const char *what, const pl_system *s, const pl_sim_options *o0, const rows *ref,
                               double limit)
{
    pl_sim_options o, d;
    pl_sim_options_default(&d);
    o = *o0;
    o.rtol = d.rtol, o.atol = d.atol, o.rate_scale = d.rate_scale, o.method = d.method;
    rows *r = malloc(sizeof *r);
    r->M = NULL;
    pl_sim_stats st;
    assert_int_equal(simulate(s, &o, r, &st), PL_OK);
    double e = row_error(r, ref);
    print_message("%-16s default tolerances (rtol %g, esdirk): error %.2e of the largest value, %ld steps\n",
                  what, d.rtol, e, st.steps);
    assert_true(e < limit);
    free(r);
}

/* The same PD as a callback (the Newton matrix does not know it). */
typedef struct pd_gains {
    double kp, kd, ref;
} pd_gains;

static int pd_callback(double t, const double *q, const double *qdot, const double *y, double *u, void *user)
{
    (void)t, (void)y;
    const pd_gains *g = user;
    u[PL_IN_TORQUE] = g->kp * (g->ref - q[0]) - g->kd * qdot[0];
    return 0;
}

/* PD on the hub with a step reference of 0.5 rad (the CLI's pd:2,0.5,0.5), from rest, at the
 * default tolerances and in the tolerance study; on the AMM also as a callback, for which the
 * integrators iterate every stage to convergence. The full FEM (electrical DOFs dynamic, eq. 95)
 * at the default tolerances only: its reference carries the electrical modes near 1e10 rad/s
 * (exp of G dt with |G dt| ~ 1e8, 27 squarings) and differs from the integrated run by 4.05e-6
 * of the largest value at rtol 1e-8 and at rtol 1e-10 alike, so the level asserted there, 1e-5,
 * is the reference's, not the integrator's. */
static void pd_one(pl_model_kind kind, int size)
{
    pl_system *s = build(kind, size);
    plant P;
    plant_build(s, &P);
    pl_controller *k = ctl_pd(P.n, 2.0, 0.5, 0.5);
    double rho[2];
    ref_eval(&k->ref, 0.0, rho);
    int N;
    double *G = closed_loop(&P, k, NULL, rho, &N);
    double *X0 = calloc((size_t)N, sizeof(double));
    X0[N - 1] = 1.0;
    rows *ref = malloc(sizeof *ref);
    reference_rows(&P, G, NULL, 0, N, X0, 0.01, 101, ref);
    pl_sim_options o;
    linear_options(&o, k);
    const char *what = kind == PL_MODEL_AMM ? "pd amm 6" : kind == PL_MODEL_FEM ? "pd fem 16" : "pd fem-full 16";
    default_tolerances(what, s, &o, ref, kind == PL_MODEL_FEM_FULL ? 1e-5 : 1e-6);
    if (kind != PL_MODEL_FEM_FULL) all_methods(what, s, &o, ref);
    if (kind == PL_MODEL_AMM) {
        static const double tight[3] = {1e-6, 1e-8, 1e-10};
        pd_gains g = {2.0, 0.5, 0.5};
        o.ctrl = NULL;
        o.controller = pd_callback;
        o.controller_user = &g;
        tolerance_study("pd callback amm", s, &o, ref, PL_SIM_ESDIRK, tight, 1e-8);
        tolerance_study("pd callback amm", s, &o, ref, PL_SIM_BDF, tight, 1e-8);
    }
    free(ref), free(X0), free(G);
    ctl_free(k);
    plant_free(&P);
    pl_system_free(s);
}

static void pd_amm(void **state)
{
    (void)state;
    pd_one(PL_MODEL_AMM, 6);
}

static void pd_fem(void **state)
{
    (void)state;
    pd_one(PL_MODEL_FEM, 16);
}

static void pd_fem_full(void **state)
{
    (void)state;
    pd_one(PL_MODEL_FEM_FULL, 16);
}

/* Full state feedback on two inputs (a rank-2 correction of the Newton matrix): the hub torque
 * tau = -KP theta - KD theta' and patch 1's voltage V1 = -KV b1^T q' with b1 its input column,
 * the collocated (passive) rate feedback of the patch, under a torque pulse of 0.1 N m for 0.1 s.
 * (Feedback of the tip rate on the torque, not collocated, destabilizes the elastic modes.) */
static void state_feedback_one(pl_model_kind kind, int size)
{
    pl_system *s = build(kind, size);
    plant P;
    plant_build(s, &P);
    int n = P.n, nx = P.nx;
    pl_controller *k = ctl_new(n, nx, 0, 2, 1);
    double kp = 2.0, kd = 0.5, kv = 1e10;
    k->in[0] = PL_IN_TORQUE;
    k->in[1] = PL_IN_TORQUE + 1;
    k->Dc[0] = -kp;                           /* row 0, column theta */
    k->Dc[(size_t)n * 2] = -kd;               /* row 0, column theta' */
    for (int j = 0; j < n; j++) k->Dc[(size_t)(n + j) * 2 + 1] = -kv * P.Bq[(size_t)(PL_IN_TORQUE + 1) * n + j];
    double rho[2] = {0.0, 0.0}, *u0 = calloc((size_t)P.nu, sizeof(double));
    u0[PL_IN_TORQUE] = 0.1;
    int N;
    double *G1 = closed_loop(&P, k, u0, rho, &N), *G2 = closed_loop(&P, k, NULL, rho, &N);
    print_message("state feedback: closed-loop eigenvalues have real parts <= %.3g 1/s\n", max_real_eig(G2, N, N - 1));
    assert_true(max_real_eig(G2, N, N - 1) < 1e-9);
    double *X0 = calloc((size_t)N, sizeof(double));
    X0[N - 1] = 1.0;
    rows *ref = malloc(sizeof *ref);
    reference_rows(&P, G1, G2, 10, N, X0, 0.01, 101, ref);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("pulse:0.1,0.1", &tau, &e), PL_OK);
    const pl_signal *in[PL_MAX_PATCHES + 2] = {0};
    in[PL_IN_TORQUE] = tau;
    pl_sim_options o;
    linear_options(&o, k);
    o.inputs = in;
    all_methods(kind == PL_MODEL_AMM ? "state fb amm 6" : "state fb fem 16", s, &o, ref);
    pl_signal_free(tau);
    free(ref), free(X0), free(G1), free(G2), free(u0);
    ctl_free(k);
    plant_free(&P);
    pl_system_free(s);
}

static void state_feedback_amm(void **state)
{
    (void)state;
    state_feedback_one(PL_MODEL_AMM, 6);
}

static void state_feedback_fem(void **state)
{
    (void)state;
    state_feedback_one(PL_MODEL_FEM, 16);
}

/* An LTI controller with a state integrated with the plant: xc' = -a xc + w'(L) (a low-pass
 * of the tip rate), tau = -KP theta - KD theta' - KF xc; from an initial hub rate. */
static void lti_one(pl_model_kind kind, int size)
{
    pl_system *s = build(kind, size);
    plant P;
    plant_build(s, &P);
    int n = P.n;
    pl_controller *k = ctl_new(n, 3, 1, 1, 0);
    double kp = 2.0, kd = 0.5, kf = 0.5, a = 20.0;
    k->Sx[0] = 1.0;                /* m1 = theta */
    k->Sx[(size_t)n * 3 + 1] = 1.0; /* m2 = theta' */
    for (int j = 0; j < n; j++) k->Sx[(size_t)(n + j) * 3 + 2] = P.C[(size_t)j * P.ny + PL_OUT_TIP];
    k->Ac[0] = -a;
    k->Bc[2] = 1.0;
    k->Cc[0] = -kf;
    k->Dc[0] = -kp, k->Dc[1] = -kd;
    k->in[0] = PL_IN_TORQUE;
    double rho[2] = {0.0, 0.0};
    int N;
    double *G = closed_loop(&P, k, NULL, rho, &N);
    print_message("lti: closed-loop eigenvalues have real parts <= %.3g 1/s\n", max_real_eig(G, N, N - 1));
    double *X0 = calloc((size_t)N, sizeof(double)), *qd0 = calloc((size_t)n, sizeof(double));
    X0[n] = qd0[0] = 1.0; /* theta' = 1 rad/s */
    X0[N - 1] = 1.0;
    rows *ref = malloc(sizeof *ref);
    reference_rows(&P, G, NULL, 0, N, X0, 0.01, 101, ref);
    pl_sim_options o;
    linear_options(&o, k);
    o.qdot0 = qd0;
    all_methods(kind == PL_MODEL_AMM ? "lti amm 6" : "lti fem 16", s, &o, ref);
    free(ref), free(X0), free(G), free(qd0);
    ctl_free(k);
    plant_free(&P);
    pl_system_free(s);
}

static void lti_amm(void **state)
{
    (void)state;
    lti_one(PL_MODEL_AMM, 6);
}


/* The nonlinear AMM (centripetal terms, hub term; outside the Newton matrix) under the PD block:
 * every method against a BDF run at rtol 1e-12. */
static void nonlinear_pd(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 6);
    pl_controller *k = ctl_pd(pl_system_ndof(s), 2.0, 0.5, 0.5);
    pl_sim_options o;
    linear_options(&o, k);
    o.linear = 0;
    o.method = PL_SIM_BDF;
    o.rtol = 1e-12;
    rows *ref = malloc(sizeof *ref);
    ref->M = NULL;
    pl_sim_stats st;
    assert_int_equal(simulate(s, &o, ref, &st), PL_OK);
    static const double tight[3] = {1e-6, 1e-8, 1e-10};
    tolerance_study("nonlinear pd amm", s, &o, ref, PL_SIM_ESDIRK, tight, 1e-8);
    tolerance_study("nonlinear pd amm", s, &o, ref, PL_SIM_BDF, tight, 1e-8);
    tolerance_study("nonlinear pd amm", s, &o, ref, PL_SIM_ADAMS, tight, 1e-8);
    free(ref);
    ctl_free(k);
    pl_system_free(s);
}

/* ---------------------------------------------------------------------------------------- */
/* Sampled-data control                                                                      */
/* ---------------------------------------------------------------------------------------- */

/* The zero-order-hold discretization of the plant over T: [Ad Bd; 0 I] = exp([A Bx; 0 0] T). */
static void c2d(const plant *P, double T, double *Ad, double *Bd)
{
    int nx = P->nx, nu = P->nu, N = nx + nu;
    double *G = calloc((size_t)N * N, sizeof(double)), *E = calloc((size_t)N * N, sizeof(double));
    for (int j = 0; j < nx; j++)
        for (int i = 0; i < nx; i++) G[(size_t)j * N + i] = P->A[(size_t)j * nx + i] * T;
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < nx; i++) G[(size_t)(nx + j) * N + i] = P->Bx[(size_t)j * nx + i] * T;
    expm(N, G, E);
    for (int j = 0; j < nx; j++)
        for (int i = 0; i < nx; i++) Ad[(size_t)j * nx + i] = E[(size_t)j * N + i];
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < nx; i++) Bd[(size_t)j * nx + i] = E[(size_t)(nx + j) * N + i];
    free(G), free(E);
}

/* The exact sampled closed loop: x[k+1] = Ad x[k] + Bd u[k] with u[k] the controller's output on
 * x[k] (discrete states xc[k+1] = Ac xc[k] + Bc m[k]), clipped to [lo, hi] (NULL: none), applied
 * one sample later with delay (zero before). Rows every sample, nrows of them. */
static void sampled_reference(const plant *P, const pl_controller *k, double T, int delay, const double *lo,
                              const double *hi, int nrows, rows *ref)
{
    int nx = P->nx, nu = P->nu, nm = k->nm, nc = k->nc, nd = k->nd;
    double *Ad = calloc((size_t)nx * nx, sizeof(double)), *Bd = calloc((size_t)nx * nu, sizeof(double));
    c2d(P, T, Ad, Bd);
    double *S = sx_dense(k, nx), *x = calloc((size_t)nx, sizeof(double)), *y = calloc((size_t)nx, sizeof(double));
    double *m = calloc((size_t)nm, sizeof(double)), *xc = calloc((size_t)nc + 1, sizeof(double));
    double *xn = calloc((size_t)nc + 1, sizeof(double)), *u = calloc((size_t)nu, sizeof(double));
    double *unext = calloc((size_t)nu, sizeof(double)), *uk = calloc((size_t)nu, sizeof(double));
    memset(ref, 0, sizeof *ref);
    for (int kk = 0; kk < nrows; kk++) {
        double t = kk * T, rho[2];
        ref_eval(&k->ref, t, rho);
        for (int r = 0; r < nm; r++) {
            m[r] = -(k->R[r] * rho[0] + k->R[nm + r] * rho[1]);
            for (int c = 0; c < nx; c++) m[r] += S[(size_t)c * nm + r] * x[c];
        }
        memset(uk, 0, sizeof(double) * (size_t)nu);
        for (int j = 0; j < nd; j++) {
            double v = 0.0;
            for (int l = 0; l < nc; l++) v += k->Cc[(size_t)l * nd + j] * xc[l];
            for (int r = 0; r < nm; r++) v += k->Dc[(size_t)r * nd + j] * m[r];
            uk[k->in[j]] += v;
        }
        for (int j = 0; j < nu; j++) {
            if (lo && uk[j] < lo[j]) uk[j] = lo[j];
            if (hi && uk[j] > hi[j]) uk[j] = hi[j];
        }
        for (int l = 0; l < nc; l++) {
            xn[l] = 0.0;
            for (int c = 0; c < nc; c++) xn[l] += k->Ac[(size_t)c * nc + l] * xc[c];
            for (int r = 0; r < nm; r++) xn[l] += k->Bc[(size_t)r * nc + l] * m[r];
        }
        memcpy(xc, xn, sizeof(double) * (size_t)nc);
        if (delay) memcpy(u, unext, sizeof(double) * (size_t)nu), memcpy(unext, uk, sizeof(double) * (size_t)nu);
        else memcpy(u, uk, sizeof(double) * (size_t)nu);
        ref->t[kk] = t;
        ref->theta[kk] = x[0];
        double tip = 0.0;
        for (int j = 0; j < P->n; j++) tip += P->C[(size_t)j * P->ny + PL_OUT_TIP] * x[j];
        ref->tip[kk] = tip;
        ref->tau[kk] = u[PL_IN_TORQUE];
        for (int i = 0; i < nx; i++) {
            y[i] = 0.0;
            for (int c = 0; c < nx; c++) y[i] += Ad[(size_t)c * nx + i] * x[c];
            for (int j = 0; j < nu; j++) y[i] += Bd[(size_t)j * nx + i] * u[j];
        }
        memcpy(x, y, sizeof(double) * (size_t)nx);
    }
    ref->n = nrows;
    free(Ad), free(Bd), free(S), free(x), free(y), free(m), free(xc), free(xn), free(u), free(unext), free(uk);
}

static double tau_error(const rows *a, const rows *ref)
{
    double d = 0.0, p = 0.0;
    for (int k = 0; k < a->n; k++) d = fmax(d, fabs(a->tau[k] - ref->tau[k])), p = fmax(p, fabs(ref->tau[k]));
    return d / p;
}

/* A sampled run (rows at the samples) against the exact recurrence: theta, tip and the held
 * torque to `limit` of their largest values. */
static void sampled_check(const char *what, const pl_system *s, const plant *P, const pl_controller *k,
                          pl_sim_options *o, pl_sim_method m, double limit)
{
    rows *ref = malloc(sizeof *ref), *r = malloc(sizeof *r);
    int nrows = (int)floor(o->t_end / o->sample_time + 0.5) + 1;
    sampled_reference(P, k, o->sample_time, o->delay, o->u_min, o->u_max, nrows, ref);
    o->method = m;
    o->dt_out = o->sample_time;
    r->M = NULL;
    pl_sim_stats st;
    assert_int_equal(simulate(s, o, r, &st), PL_OK);
    double err = row_error(r, ref), eu = tau_error(r, ref);
    print_message("%-22s %-6s T %g s delay %d: error %.2e (torque %.2e) of the largest value, %ld steps\n", what,
                  method_name(m), o->sample_time, o->delay, err, eu, st.steps);
    assert_true(err < limit && eu < limit);
    free(ref), free(r);
}

/* A sampled PD (the block without states) on the linearized AMM (6 modes) and reduced FEM
 * (16 elements), every 1 ms, with and without one sample of delay: ESDIRK at rtol 1e-10; BDF,
 * which restarts at order 1 at every sample (1.7e-9 at rtol 1e-10), at rtol 1e-11. */
static void sampled_pd_one(pl_model_kind kind, int size)
{
    pl_system *s = build(kind, size);
    plant P;
    plant_build(s, &P);
    pl_controller *k = ctl_pd(P.n, 2.0, 0.5, 0.5);
    pl_sim_options o;
    linear_options(&o, k);
    o.sample_time = 1e-3;
    o.rtol = 1e-10;
    o.t_end = kind == PL_MODEL_AMM ? 1.0 : 0.5;
    const char *what = kind == PL_MODEL_AMM ? "sampled pd amm 6" : "sampled pd fem 16";
    for (o.delay = 0; o.delay <= 1; o.delay++) {
        o.rtol = 1e-10;
        sampled_check(what, s, &P, k, &o, PL_SIM_ESDIRK, 1e-9);
        o.rtol = 1e-11;
        if (kind == PL_MODEL_AMM) sampled_check(what, s, &P, k, &o, PL_SIM_BDF, 1e-9);
    }
    ctl_free(k);
    plant_free(&P);
    pl_system_free(s);
}

static void sampled_pd_amm(void **state)
{
    (void)state;
    sampled_pd_one(PL_MODEL_AMM, 6);
}

static void sampled_pd_fem(void **state)
{
    (void)state;
    sampled_pd_one(PL_MODEL_FEM, 16);
}

/* A discrete controller with a state (Ts = the sample time): the hub rate filtered,
 * xc[k+1] = a xc[k] + (1 - a) theta'[k], tau = -KP (theta - REF) - KD xc; with delay. */
static void sampled_discrete_lti(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 6);
    plant P;
    plant_build(s, &P);
    int n = P.n;
    double T = 2e-3, a = 0.8;
    pl_controller *k = ctl_new(n, 2, 1, 1, 0);
    k->Sx[0] = 1.0, k->Sx[(size_t)n * 2 + 1] = 1.0;
    k->R[0] = 1.0, k->R[3] = 1.0;
    k->ref.kind = PL_REF_STEP, k->ref.angle = 0.5;
    k->Ac[0] = a, k->Bc[1] = 1.0 - a, k->Cc[0] = -0.5;
    k->Dc[0] = -2.0;
    k->in[0] = PL_IN_TORQUE;
    k->Ts = T;
    pl_sim_options o;
    linear_options(&o, k);
    o.sample_time = T;
    o.rtol = 1e-10;
    for (o.delay = 0; o.delay <= 1; o.delay++) sampled_check("discrete lti amm 6", s, &P, k, &o, PL_SIM_ESDIRK, 1e-9);
    /* the state read through the stepping API is the recurrence's */
    pl_sim *sim = NULL;
    pl_error e = {0};
    o.delay = 0;
    assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
    assert_int_equal(pl_sim_ncontroller_states(sim), 1);
    double xc = (1.0 - a) * 0.0; /* xc[1] after the sample at 0 (theta'(0) = 0) */
    assert_true(pl_sim_controller_states(sim)[0] == xc);
    assert_int_equal(pl_sim_advance(sim, T, &e), PL_OK);
    xc = a * xc + (1.0 - a) * pl_sim_qdot(sim)[0]; /* the sample at T updated it */
    assert_true(fabs(pl_sim_controller_states(sim)[0] - xc) <= 1e-15 * fabs(xc));
    pl_sim_free(sim);
    /* a discrete controller needs its sample time */
    o.sample_time = 0.0;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "sample_time = Ts"));
    ctl_free(k);
    plant_free(&P);
    pl_system_free(s);
}

/* The stepping API as a digital controller of the caller's: advance to each sample, compute the
 * PD there, hold it. It is the built-in sampled mode, bit for bit. */
static void user_zero_order_hold(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM, 8);
    int n = pl_system_ndof(s);
    pl_controller *k = ctl_pd(n, 2.0, 0.5, 0.5);
    pl_sim_options o;
    linear_options(&o, k);
    o.linear = 0;
    o.sample_time = 1e-3;
    pl_sim *in = NULL, *user = NULL;
    pl_error e = {0};
    assert_int_equal(pl_sim_create(s, &o, &in, &e), PL_OK);
    o.ctrl = NULL;
    o.sample_time = 0.0;
    assert_int_equal(pl_sim_create(s, &o, &user, &e), PL_OK);
    double u[PL_MAX_PATCHES + 2] = {0};
    long differ = 0;
    for (int kk = 0; kk <= 300; kk++) {
        double t = kk * 1e-3;
        if (kk > 0) {
            assert_int_equal(pl_sim_advance(in, t, &e), PL_OK);
            assert_int_equal(pl_sim_advance(user, t, &e), PL_OK);
        }
        const double *q = pl_sim_q(user), *qd = pl_sim_qdot(user);
        u[PL_IN_TORQUE] = -2.0 * (q[0] - 0.5) + -0.5 * qd[0];
        assert_int_equal(pl_sim_set_held_inputs(user, u, &e), PL_OK);
        differ += memcmp(pl_sim_q(in), pl_sim_q(user), sizeof(double) * (size_t)n) != 0;
        differ += memcmp(pl_sim_inputs(in), pl_sim_inputs(user), sizeof(double) * 6) != 0;
    }
    pl_sim_stats a, b;
    pl_sim_get_stats(in, &a);
    pl_sim_get_stats(user, &b);
    print_message("user zero-order hold vs sampled mode: %ld differing samples, %ld / %ld steps\n", differ, b.steps,
                  a.steps);
    assert_int_equal(differ, 0);
    assert_int_equal(a.steps, b.steps);
    pl_sim_free(in);
    pl_sim_free(user);
    ctl_free(k);
    pl_system_free(s);
}

/* Saturation, by hand: a stiff sampled PD (KP = 50) from rest to 0.5 rad asks for 25 N m, held
 * at the limit of 1 N m; while it is, the hub's angular momentum (M q')_theta grows as 1 N m x t
 * (the torque is the only generalized force on theta: K and B put nothing else there). Then the
 * whole run against the recurrence with the clipped law; the continuous PD saturates likewise. */
static void saturation(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 6);
    plant P;
    plant_build(s, &P);
    pl_controller *k = ctl_pd(P.n, 50.0, 5.0, 0.5);
    double lo[PL_MAX_PATCHES + 2], hi[PL_MAX_PATCHES + 2];
    for (int j = 0; j < PL_MAX_PATCHES + 2; j++) lo[j] = -INFINITY, hi[j] = INFINITY;
    lo[PL_IN_TORQUE] = -1.0, hi[PL_IN_TORQUE] = 1.0;
    pl_sim_options o;
    linear_options(&o, k);
    o.u_min = lo;
    o.u_max = hi;
    o.rtol = 1e-10;
    rows *r = malloc(sizeof *r);
    r->M = P.M;
    pl_sim_stats st;
    for (int sampled = 1; sampled >= 0; sampled--) {
        o.sample_time = sampled ? 1e-3 : 0.0;
        o.dt_out = 1e-3;
        o.t_end = 1.0;
        assert_int_equal(simulate(s, &o, r, &st), PL_OK);
        int sat = 0;
        double dh = 0.0;
        while (sat < r->n && r->tau[sat] == 1.0) {
            dh = fmax(dh, fabs(r->h[sat] - r->t[sat] * 1.0));
            sat++;
        }
        print_message("%s saturated PD: torque at its limit for the first %d rows (to %.3f s), angular momentum "
                      "within %.2e N m s of 1 N m x t\n", sampled ? "sampled" : "continuous", sat, r->t[sat - 1], dh);
        assert_true(sat > 20 && sat < r->n);
        assert_true(dh < 1e-11);
        for (int i = 0; i < r->n; i++) assert_true(fabs(r->tau[i]) <= 1.0);
    }
    o.sample_time = 1e-3;
    o.t_end = 1.0;
    sampled_check("saturated pd amm 6", s, &P, k, &o, PL_SIM_ESDIRK, 1e-9);
    free(r);
    ctl_free(k);
    plant_free(&P);
    pl_system_free(s);
}

/* The reference maneuvers: the library's evaluation is the contract's (closed forms at the ends
 * and the middle of the cycloid), and a PD following a cycloid (0 to 1 rad over [0.1, 0.6] s)
 * from ESDIRK agrees with BDF (another method) at rtol 1e-10, both restarting at its ends. */
static void reference_maneuver(void **state)
{
    (void)state;
    pl_reference cy = {PL_REF_CYCLOID, 1.0, 0.1, 0.5}, st = {PL_REF_STEP, 0.3, 0.2, 0.0};
    double rho[2], mine[2];
    double ts[] = {-1.0, 0.1, 0.2, 0.35, 0.5, 0.6, 0.7};
    for (size_t i = 0; i < sizeof ts / sizeof ts[0]; i++) {
        pl_reference_eval(&cy, ts[i], rho);
        ref_eval(&cy, ts[i], mine);
        assert_true(fabs(rho[0] - mine[0]) <= 1e-15 && fabs(rho[1] - mine[1]) <= 1e-15);
        pl_reference_eval(&st, ts[i], rho);
        assert_true(rho[0] == (ts[i] >= 0.2 ? 0.3 : 0.0) && rho[1] == 0.0);
    }
    pl_reference_eval(&cy, 0.35, rho); /* the middle: half the angle at twice the mean rate */
    assert_true(fabs(rho[0] - 0.5) < 1e-15 && fabs(rho[1] - 4.0) < 1e-14);
    pl_system *s = build(PL_MODEL_AMM, 6);
    int n = pl_system_ndof(s);
    pl_controller *k = ctl_pd(n, 2.0, 0.5, 0.0);
    k->ref = cy;
    pl_sim_options o;
    linear_options(&o, k);
    o.linear = 0;
    o.method = PL_SIM_BDF;
    o.rtol = 1e-12;
    rows *ref = malloc(sizeof *ref), *r = malloc(sizeof *r);
    ref->M = r->M = NULL;
    pl_sim_stats sta;
    assert_int_equal(simulate(s, &o, ref, &sta), PL_OK);
    o.method = PL_SIM_ESDIRK;
    o.rtol = 1e-10;
    assert_int_equal(simulate(s, &o, r, &sta), PL_OK);
    double err = row_error(r, ref);
    print_message("pd on a cycloid: theta(1) = %.9f rad, esdirk rtol 1e-10 within %.2e of bdf rtol 1e-12\n",
                  r->theta[r->n - 1], err);
    assert_true(err < 1e-8);
    assert_true(r->theta[r->n - 1] > 0.9);
    free(ref), free(r);
    ctl_free(k);
    pl_system_free(s);
}

/* Controllers and sampling options that do not fit are refused with one line naming why. */
static void refusals(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 4);
    int n = pl_system_ndof(s);
    pl_controller *k = ctl_pd(n, 2.0, 0.5, 0.5);
    pl_sim_options o;
    linear_options(&o, k);
    pl_error e = {0};
    struct {
        const char *expect;
    } cases[] = {{"built for"}, {"drives input"}, {"Ts = 0.002 s, sample_time = 0.001 s"},
                 {"continuous with 1 states"}, {"delay = 1: needs sample_time"}, {"saturation of tau"},
                 {"non-finite entry"}, {"sample_time = -1"}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pl_controller *kk = ctl_pd(n, 2.0, 0.5, 0.5), *k1 = NULL;
        double lo[PL_MAX_PATCHES + 2], hi[PL_MAX_PATCHES + 2];
        for (int j = 0; j < PL_MAX_PATCHES + 2; j++) lo[j] = -1.0, hi[j] = 1.0;
        linear_options(&o, kk);
        switch (i) {
        case 0: kk->nq = n + 1; break;
        case 1: kk->in[0] = pl_system_ninputs(s); break;
        case 2: kk->Ts = 0.002, o.sample_time = 0.001; break;
        case 3:
            k1 = ctl_new(n, 2, 1, 1, 0);
            k1->Sx[0] = 1.0, k1->Ac[0] = -1.0, k1->Bc[0] = 1.0, k1->Cc[0] = 1.0;
            o.ctrl = k1;
            o.sample_time = 0.001;
            break;
        case 4: o.delay = 1; break;
        case 5: lo[PL_IN_TORQUE] = 2.0, o.u_min = lo, o.u_max = hi; break;
        case 6: kk->Dc[1] = NAN; break;
        case 7: o.sample_time = -1.0; break;
        }
        pl_sim *sim = (pl_sim *)&e;
        assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_E_INVALID);
        assert_null(sim);
        print_message("refused: %s\n", e.message);
        assert_non_null(strstr(e.message, cases[i].expect));
        assert_null(strchr(e.message, '\n'));
        assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
        ctl_free(kk);
        if (k1) ctl_free(k1);
    }
    ctl_free(k);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(expm_closed_form),
        cmocka_unit_test(pd_amm),
        cmocka_unit_test(pd_fem),
        cmocka_unit_test(pd_fem_full),
        cmocka_unit_test(state_feedback_amm),
        cmocka_unit_test(state_feedback_fem),
        cmocka_unit_test(lti_amm),
        cmocka_unit_test(nonlinear_pd),
        cmocka_unit_test(sampled_pd_amm),
        cmocka_unit_test(sampled_pd_fem),
        cmocka_unit_test(sampled_discrete_lti),
        cmocka_unit_test(user_zero_order_hold),
        cmocka_unit_test(saturation),
        cmocka_unit_test(reference_maneuver),
        cmocka_unit_test(refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
