/* pl_system_state_space: the first-order form x = [q; q'] against independent references. Its
 * transfer function C (j w I - A)^-1 B (a dense complex LU, zgesv) equals pl_freqresp's structured
 * second-order solve; the eigenvalues of A (dgeev) are +-j w_k of pl_modes for the undamped model
 * and -beta w_k^2 / 2 +- j w_k sqrt(1 - (beta w_k / 2)^2) with D = beta K (each mode obeys
 * lambda^2 + beta w^2 lambda + w^2 = 0); the block structure is exact. */
#include "support.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct ss {
    int n, nu, ny, nx;
    double *A, *B, *C, *D;
} ss;

static pl_system *build(pl_model_kind kind, int size, double beta, double zeta, int n_modes)
{
    pl_params p;
    pl_params_default(&p);
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    o.damping.beta = beta;
    o.damping.zeta = zeta;
    o.damping.n_modes = n_modes;
    pl_system *s = NULL;
    pl_error e = {0};
    pl_status st = pl_system_build(&p, &o, &s, &e);
    if (st) print_error("build: %s\n", e.message);
    assert_int_equal(st, PL_OK);
    return s;
}

static ss state_space(const pl_system *s)
{
    ss m;
    m.n = pl_system_ndof(s);
    m.nu = pl_system_ninputs(s);
    m.ny = pl_system_noutputs(s);
    m.nx = 2 * m.n;
    m.A = malloc(sizeof(double) * (size_t)m.nx * (size_t)m.nx);
    m.B = malloc(sizeof(double) * (size_t)m.nx * (size_t)m.nu);
    m.C = malloc(sizeof(double) * (size_t)m.ny * (size_t)m.nx);
    m.D = malloc(sizeof(double) * (size_t)m.ny * (size_t)m.nu);
    pl_error e = {0};
    pl_status st = pl_system_state_space(s, m.nx, m.A, m.B, m.C, m.D, &e);
    if (st) print_error("state space: %s\n", e.message);
    assert_int_equal(st, PL_OK);
    return m;
}

static void ss_free(ss *m)
{
    free(m->A);
    free(m->B);
    free(m->C);
    free(m->D);
}

/* A = [0 I; * *], B = [0; *], C = [* 0], D = 0, exactly. */
static void check_structure(const ss *m)
{
    size_t nx = (size_t)m->nx, n = (size_t)m->n;
    for (size_t j = 0; j < nx; j++)
        for (size_t i = 0; i < n; i++) {
            double want = j == n + i ? 1.0 : 0.0;
            if (m->A[i + nx * j] != want) fail_msg("A(%zu, %zu) = %g, not %g", i, j, m->A[i + nx * j], want);
        }
    for (size_t j = 0; j < (size_t)m->nu; j++)
        for (size_t i = 0; i < n; i++) assert_true(m->B[i + nx * j] == 0.0);
    for (size_t j = n; j < nx; j++)
        for (size_t k = 0; k < (size_t)m->ny; k++) assert_true(m->C[k + (size_t)m->ny * j] == 0.0);
    for (size_t i = 0; i < (size_t)m->ny * (size_t)m->nu; i++) assert_true(m->D[i] == 0.0);
}

/* G(j 2 pi f) = C (j w I - A)^-1 B(:, input), output row `output`, by a dense complex solve. */
static double complex dense_response(const ss *m, int input, int output, double f)
{
    size_t nx = (size_t)m->nx;
    double complex *S = malloc(sizeof(double complex) * nx * nx), *x = malloc(sizeof(double complex) * nx);
    lapack_int *piv = malloc(sizeof(lapack_int) * nx);
    double w = 2.0 * 3.14159265358979323846 * f;
    for (size_t j = 0; j < nx; j++) {
        for (size_t i = 0; i < nx; i++) S[i + nx * j] = -m->A[i + nx * j];
        S[j + nx * j] += I * w;
        x[j] = m->B[j + nx * (size_t)input];
    }
    assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, m->nx, 1, S, m->nx, piv, x, m->nx), 0);
    double complex g = 0.0;
    for (size_t j = 0; j < nx; j++) g += m->C[(size_t)output + (size_t)m->ny * j] * x[j];
    free(S);
    free(x);
    free(piv);
    return g;
}

/* Torque to tip, tip force to theta and, unless voltage is 0, patch 1 voltage to root strain. */
static void check_response(const pl_system *s, const ss *m, int voltage, const char *what)
{
    double f[4] = {0.7, 5.3, 41.0, 390.0}; /* Hz, away from the resonances */
    int pairs[3][2] = {{PL_IN_TORQUE, PL_OUT_TIP}, {pl_system_input_tipforce(s), PL_OUT_THETA}, {1, PL_OUT_STRAIN}};
    for (int c = 0; c < (voltage ? 3 : 2); c++) {
        double re[4], im[4];
        pl_error e = {0};
        assert_int_equal(pl_freqresp(s, pairs[c][0], pairs[c][1], f, 4, re, im, NULL, &e), PL_OK);
        for (int i = 0; i < 4; i++) {
            double complex g = dense_response(m, pairs[c][0], pairs[c][1], f[i]);
            double mag = hypot(re[i], im[i]), d = cabs(g - (re[i] + I * im[i]));
            if (d > 1e-8 * mag) fail_msg("%s: input %d output %d at %g Hz: |G| = %.9g, differs by %.3g", what,
                                         pairs[c][0], pairs[c][1], f[i], mag, d);
        }
    }
}

static int by_imag(const void *a, const void *b)
{
    const double *x = a, *y = b;
    return (x[1] > y[1]) - (x[1] < y[1]);
}

/* The eigenvalues of A with positive imaginary part, ascending, against the modes of s:
 * lambda_k = -beta w_k^2 / 2 + j w_k sqrt(1 - (beta w_k / 2)^2). */
static void check_eigenvalues(const pl_system *s, const ss *m, double beta, int count, double tol)
{
    size_t nx = (size_t)m->nx;
    double *A = malloc(sizeof(double) * nx * nx), *wr = malloc(sizeof(double) * nx), *wi = malloc(sizeof(double) * nx);
    memcpy(A, m->A, sizeof(double) * nx * nx);
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', m->nx, A, m->nx, wr, wi, NULL, 1, NULL, 1), 0);
    double *ev = malloc(sizeof(double) * 2 * nx);
    int np = 0;
    for (size_t i = 0; i < nx; i++)
        if (wi[i] > 0.0) {
            ev[2 * np] = wr[i];
            ev[2 * np + 1] = wi[i];
            np++;
        }
    qsort(ev, (size_t)np, 2 * sizeof(double), by_imag);
    pl_mode_result r;
    pl_error e = {0};
    assert_int_equal(pl_modes(s, count + 1, 0, &r, &e), PL_OK);
    assert_true(np >= count);
    for (int k = 0; k < count; k++) {
        double w = r.omega_rad_s[k + 1], h = 0.5 * beta * w;
        assert_rel(ev[2 * k + 1], w * sqrt(1.0 - h * h), tol);
        assert_rel_floor(ev[2 * k], -h * w, tol, w);
    }
    pl_mode_result_free(&r);
    free(A);
    free(wr);
    free(wi);
    free(ev);
}

static void undamped_models(void **state)
{
    (void)state;
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    int sizes[3] = {6, 8, 4};
    for (int c = 0; c < 3; c++) {
        pl_system *s = build(kinds[c], sizes[c], 0.0, 0.0, 0);
        ss m = state_space(s);
        check_structure(&m);
        check_response(s, &m, 1, "undamped");
        if (kinds[c] != PL_MODEL_FEM_FULL) check_eigenvalues(s, &m, 0.0, 4, 1e-7);
        ss_free(&m);
        pl_system_free(s);
    }
}

static void damped_models(void **state)
{
    (void)state;
    /* stiffness-proportional: closed-form eigenvalues */
    pl_system *s = build(PL_MODEL_AMM, 6, 1e-4, 0.0, 0);
    ss m = state_space(s);
    check_structure(&m);
    check_response(s, &m, 1, "beta AMM");
    check_eigenvalues(s, &m, 1e-4, 4, 1e-7);
    ss_free(&m);
    pl_system_free(s);
    s = build(PL_MODEL_FEM, 8, 1e-4, 0.0, 0);
    m = state_space(s);
    /* not the voltage of the damped reduced FEM: pl_freqresp damps its condensed path as well
     * (beta K on [q; e], which adds beta KC' KE^-1 BE u' to the load), D = beta K_red does not */
    check_response(s, &m, 0, "beta FEM");
    check_eigenvalues(s, &m, 1e-4, 3, 1e-7);
    ss_free(&m);
    pl_system_free(s);
    /* modal damping (dense D) on both FEM forms */
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int c = 0; c < 2; c++) {
        s = build(kinds[c], 6, 2e-5, 0.03, 3);
        m = state_space(s);
        check_structure(&m);
        check_response(s, &m, kinds[c] == PL_MODEL_FEM_FULL, "modal");
        ss_free(&m);
        pl_system_free(s);
    }
}

static void limits_and_null(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM, 8, 0.0, 0.0, 0);
    int n = pl_system_ndof(s), ny = pl_system_noutputs(s), nu = pl_system_ninputs(s);
    pl_error e = {0};
    double *C = calloc((size_t)ny * 2 * (size_t)n, sizeof(double));
    assert_int_equal(pl_system_state_space(s, 2 * n - 1, NULL, NULL, C, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "refused"));
    /* C alone: the outputs of pl_system_outputs, column by column */
    assert_int_equal(pl_system_state_space(s, 2 * n, NULL, NULL, C, NULL, &e), PL_OK);
    double *q = calloc((size_t)n, sizeof(double)), y[16];
    for (int j = 0; j < n; j++) {
        memset(q, 0, sizeof(double) * (size_t)n);
        q[j] = 1.0;
        pl_system_outputs(s, q, y);
        for (int k = 0; k < ny; k++) assert_rel_floor(C[k + (size_t)ny * (size_t)j], y[k], 1e-14, 1e-300);
    }
    (void)nu;
    free(q);
    free(C);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(undamped_models),
        cmocka_unit_test(damped_models),
        cmocka_unit_test(limits_and_null),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
