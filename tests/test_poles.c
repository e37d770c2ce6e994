/* Poles of the linearized system: the undamped ones against pl_modes, the damped ones against a
 * 2-DOF closed form, the dense QZ pencil, a standard eigenproblem of the explicit first-order
 * matrix (LAPACKE_dgeev) and the modal damping ratios; sizes above the dense limit; bad input. */
#include "support.h"
#include "system.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static pl_pole_result poles_ok(const pl_system *s, int count, pl_pole_method m)
{
    pl_pole_result r;
    pl_error e = {0};
    if (pl_poles(s, count, m, &r, &e) != PL_OK) fail_msg("poles: %s", e.message);
    return r;
}

/* Undamped: re = 0 and im = +-omega of pl_modes bit for bit, the rigid double pole at 0 first,
 * kinds as pl_modes tells them (electrical modes of the full FEM). */
static void undamped_equal_modes(void **state)
{
    (void)state;
    struct {
        pl_model_kind kind;
        int size, count;
    } cases[] = {{PL_MODEL_AMM, 8, 9}, {PL_MODEL_FEM, 16, 33}, {PL_MODEL_FEM_FULL, 4, 14}, {PL_MODEL_FEM, 3000, 6}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pl_system *s = pl_test_build(NULL, cases[c].kind, cases[c].size);
        pl_error e = {0};
        pl_mode_result mr;
        assert_int_equal(pl_modes(s, cases[c].count, 0, &mr, &e), PL_OK);
        pl_pole_result r = poles_ok(s, cases[c].count, PL_POLES_AUTO);
        assert_int_equal(r.count, 2 * cases[c].count);
        assert_int_equal(r.method, PL_POLES_AUTO);
        for (int i = 0; i < cases[c].count; i++)
            for (int k = 0; k < 2; k++) {
                int j = 2 * i + k;
                assert_true(r.re[j] == 0.0);
                assert_true(r.im[j] == (k ? -mr.omega_rad_s[i] : mr.omega_rad_s[i]));
                assert_int_equal(r.mode[j], i);
                int kind = i == 0 ? PL_POLE_RIGID : mr.is_electrical[i] ? PL_POLE_ELECTRICAL : PL_POLE_ELASTIC;
                assert_int_equal(r.kind[j], kind);
            }
        if (cases[c].kind == PL_MODEL_FEM_FULL) assert_int_equal(r.kind[2 * 13], PL_POLE_ELECTRICAL);
        /* the dense pencil: the same poles to its (QZ) accuracy, also the electrical ones */
        if (s->nq <= 1000) {
            pl_pole_result d = poles_ok(s, cases[c].count, PL_POLES_DENSE);
            assert_int_equal(d.count, r.count);
            for (int j = 0; j < r.count; j++) {
                assert_int_equal(d.mode[j], r.mode[j]);
                assert_int_equal(d.kind[j], r.kind[j]);
                double m = fmax(fabs(r.im[j]), 1.0);
                if (fabs(d.re[j]) > 1e-9 * m || fabs(d.im[j] - r.im[j]) > 1e-9 * m)
                    fail_msg("case %zu pole %d: dense %.17g%+.17gj vs %.17g", c, j, d.re[j], d.im[j], r.im[j]);
            }
            pl_pole_result_free(&d);
        }
        pl_pole_result_free(&r);
        pl_mode_result_free(&mr);
        pl_system_free(s);
    }
}

/* AMM with one mode: M = [[J, m], [m, m11]], K = diag(0, k11), D = beta K, so
 * det(s^2 M + s D + K) = s^2 [(J m11 - m^2) s^2 + J beta k11 s + J k11]: a closed form for the
 * damped pair, in both methods. */
static void two_dof_closed_form(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 1);
    double beta = 2e-3;
    pl_error e = {0};
    s = pl_test_damped(s, beta, 0.0, 0);
    double M[4], K[4];
    assert_int_equal(pl_system_dense(s, 2, M, NULL, K, NULL, NULL, &e), PL_OK);
    double J = M[0], m = M[1], m11 = M[3], k11 = K[3];
    double a = J * m11 - m * m, b = J * beta * k11, c = J * k11;
    double complex p = (-b + csqrt(b * b - 4 * a * c)) / (2 * a); /* im > 0 */
    assert_true(cimag(p) > 0.0);
    for (int meth = 0; meth < 2; meth++) {
        pl_pole_result r = poles_ok(s, 2, meth ? PL_POLES_DENSE : PL_POLES_AUTO);
        assert_int_equal(r.count, 4);
        assert_int_equal(r.method, meth ? PL_POLES_DENSE : PL_POLES_AUTO);
        assert_true(r.re[0] == 0.0 && r.im[0] == 0.0 && r.re[1] == 0.0 && r.im[1] == 0.0);
        assert_int_equal(r.kind[0], PL_POLE_RIGID);
        assert_rel(r.re[2], creal(p), 1e-12);
        assert_rel(r.im[2], cimag(p), 1e-12);
        assert_rel(r.re[3], creal(p), 1e-12);
        assert_rel(r.im[3], -cimag(p), 1e-12);
        assert_int_equal(r.mode[2], 1);
        assert_int_equal(r.kind[2], PL_POLE_ELASTIC);
        pl_pole_result_free(&r);
    }
    /* overdamped: two real poles, the larger first, with s1 s2 = k11 J / a and s1 + s2 = -b / a */
    s = pl_test_damped(s, 1.0, 0.0, 0);
    b = J * 1.0 * k11;
    assert_true(b * b > 4 * a * c);
    for (int meth = 0; meth < 2; meth++) {
        pl_pole_result r = poles_ok(s, 2, meth ? PL_POLES_DENSE : PL_POLES_AUTO);
        assert_true(r.im[2] == 0.0 && r.im[3] == 0.0);
        assert_true(r.re[2] > r.re[3]);
        assert_rel(r.re[2] * r.re[3], c / a, 1e-10);
        assert_rel(r.re[2] + r.re[3], -b / a, 1e-10);
        pl_pole_result_free(&r);
    }
    pl_system_free(s);
}

/* Eigenvalues of the explicit first-order A = [[0, I], [-M^-1 K, -M^-1 D]] (LAPACKE_dgeev):
 * another algorithm on another matrix; n x 2 complex values sorted by (|im|, re). */
static int cmp_pole(const void *a, const void *b)
{
    const double *x = a, *y = b;
    if (fabs(x[1]) != fabs(y[1])) return fabs(x[1]) < fabs(y[1]) ? -1 : 1;
    if (x[0] != y[0]) return x[0] > y[0] ? -1 : 1;
    return (x[1] < y[1]) - (x[1] > y[1]);
}

static double *geev_poles(const pl_system *s, int *count)
{
    int n = pl_system_ndof(s), N = 2 * n;
    double *M = calloc((size_t)n * n, sizeof(double)), *D = calloc((size_t)n * n, sizeof(double));
    double *K = calloc((size_t)n * n, sizeof(double)), *A = calloc((size_t)N * N, sizeof(double));
    double *wr = calloc((size_t)N, sizeof(double)), *wi = calloc((size_t)N, sizeof(double));
    lapack_int *piv = calloc((size_t)n, sizeof(lapack_int));
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, n, M, D, K, NULL, NULL, &e), PL_OK);
    double dmax = 0.0, dhub = 0.0;
    for (int i = 0; i < n * n; i++) dmax = fmax(dmax, fabs(D[i]));
    for (int i = 0; i < n; i++) dhub = fmax(dhub, fmax(fabs(D[i]), fabs(D[(size_t)i * n])));
    for (int i = 0; i < n; i++) { /* K e_theta = 0 and (stiffness or modal damping) D e_theta = 0 exactly */
        K[i] = K[(size_t)i * n] = 0.0;
        if (dhub <= 1e-9 * dmax) D[i] = D[(size_t)i * n] = 0.0;
    }
    double *R = calloc((size_t)n * 2 * n, sizeof(double)); /* [K D], then M^-1 [K D] */
    memcpy(R, K, sizeof(double) * (size_t)n * n);
    memcpy(R + (size_t)n * n, D, sizeof(double) * (size_t)n * n);
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, 2 * n, M, n, piv, R, n), 0);
    for (int i = 0; i < n; i++) A[(size_t)i + (size_t)N * (n + i)] = 1.0;
    for (int j = 0; j < 2 * n; j++)
        for (int i = 0; i < n; i++) A[(size_t)(n + i) + (size_t)N * j] = -R[(size_t)i + (size_t)n * j];
    assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', N, A, N, wr, wi, NULL, 1, NULL, 1), 0);
    double *p = malloc(sizeof(double) * 2 * (size_t)N);
    for (int i = 0; i < N; i++) {
        p[2 * i] = wr[i];
        p[2 * i + 1] = wi[i];
    }
    qsort(p, (size_t)N, 2 * sizeof(double), cmp_pole);
    *count = N;
    free(M);
    free(D);
    free(K);
    free(A);
    free(wr);
    free(wi);
    free(piv);
    free(R);
    return p;
}

/* Non-classical damping (modal damping vectors that are not mode shapes): AUTO falls back to the
 * dense pencil, whose poles equal those of dgeev on the explicit first-order matrix. With the
 * models' own damping (stiffness-proportional and modal) the modal formula is used and agrees
 * with the dense pencil and with dgeev; modal damping gives the damping ratio zeta and |s| =
 * omega on the damped modes. */
static void damped_against_dense(void **state)
{
    (void)state;
    for (int variant = 0; variant < 3; variant++) {
        pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 8);
        pl_error e = {0};
        if (variant == 0) s = pl_test_damped(s, 1e-4, 0.0, 0);
        if (variant == 1) s = pl_test_damped(s, 0.0, 0.03, 4);
        if (variant == 2) { /* two vectors that couple the modes */
            s->nr = 2;
            s->U = pl_dalloc((size_t)s->nz * 2, NULL);
            s->c = pl_dalloc(2, NULL);
            for (int i = 0; i < s->nz; i++) {
                s->U[i] = sin(0.3 * i + 0.1) * 1e-2;
                s->U[s->nz + i] = cos(0.7 * i) * 1e-2;
            }
            s->c[0] = 3.0;
            s->c[1] = 0.5;
        }
        int n = pl_system_ndof(s), ng;
        pl_pole_result a = poles_ok(s, n, PL_POLES_AUTO), d = poles_ok(s, n, PL_POLES_DENSE);
        assert_int_equal(a.method, variant == 2 ? PL_POLES_DENSE : PL_POLES_AUTO);
        assert_int_equal(a.count, 2 * n);
        double *g = geev_poles(s, &ng);
        assert_int_equal(ng, a.count);
        double scale = 0.0;
        for (int i = 0; i < a.count; i++) scale = fmax(scale, hypot(a.re[i], a.im[i]));
        /* each pole against the nearest unused dgeev pole; dgeev on M^-1 K carries eps |A| ~
         * eps omega_max^2 / omega absolute error on each pole */
        int *used = calloc((size_t)ng, sizeof(int));
        for (int i = 0; i < a.count; i++) {
            int best = -1;
            double bd = INFINITY, m = hypot(a.re[i], a.im[i]);
            for (int j = 0; j < ng; j++) {
                double dj = hypot(a.re[i] - g[2 * j], a.im[i] - g[2 * j + 1]);
                if (!used[j] && dj < bd) {
                    bd = dj;
                    best = j;
                }
            }
            used[best] = 1;
            if (bd > 1e-9 * m + 1e-13 * scale)
                fail_msg("variant %d pole %d: %.17g%+.17gj vs dgeev %.17g%+.17gj", variant, i, a.re[i], a.im[i],
                         g[2 * best], g[2 * best + 1]);
        }
        free(used);
        for (int i = 0; i < a.count; i++) { /* by mode, both methods */
            double m = hypot(a.re[i], a.im[i]);
            assert_true(hypot(a.re[i] - d.re[i], a.im[i] - d.im[i]) <= 1e-9 * m + 1e-13 * scale);
        }
        if (variant == 1) {
            pl_mode_result mr;
            assert_int_equal(pl_modes(s, n, 0, &mr, &e), PL_OK);
            for (int i = 1; i < n; i++) {
                double z = -a.re[2 * i] / hypot(a.re[2 * i], a.im[2 * i]);
                assert_rel(hypot(a.re[2 * i], a.im[2 * i]), mr.omega_rad_s[i], 1e-12);
                if (i <= 4) assert_rel(z, 0.03, 1e-9);
                else assert_true(z == 0.0); /* not damped: exactly on the axis */
            }
            pl_mode_result_free(&mr);
        }
        free(g);
        pl_pole_result_free(&a);
        pl_pole_result_free(&d);
        pl_system_free(s);
    }
}

/* Stability case 2 (h12 above the critical value, EI* < 0): undamped divergent modes give real
 * pairs +-sigma with sigma the divergence rate of pl_modes. */
static void divergent_pairs(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    p.h12 = 1.05 * d.h12_critical;
    pl_params_derive(&p, &d);
    assert_int_equal(d.stability_case, 2);
    pl_system *s = pl_test_build(&p, PL_MODEL_AMM, 4);
    pl_error e = {0};
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 5, 0, &mr, &e), PL_OK);
    pl_pole_result r = poles_ok(s, 5, PL_POLES_AUTO);
    int divergent = 0;
    for (int i = 1; i < 5; i++) {
        if (mr.omega_rad_s[i] >= 0.0) continue;
        divergent++;
        assert_true(r.im[2 * i] == 0.0 && r.im[2 * i + 1] == 0.0);
        assert_true(r.re[2 * i] == -mr.omega_rad_s[i] && r.re[2 * i + 1] == mr.omega_rad_s[i]);
    }
    assert_true(divergent > 0);
    pl_pole_result_free(&r);
    pl_mode_result_free(&mr);
    pl_system_free(s);
}

/* Above the dense limit: the modal formula still works (damped too), the dense method and
 * non-classical damping are refused with the limit named; bad arguments. */
static void limits_and_bad_input(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 600); /* 1201 coordinates */
    pl_error e = {0};
    s = pl_test_damped(s, 1e-5, 0.01, 2);
    pl_pole_result r = poles_ok(s, 4, PL_POLES_AUTO);
    assert_int_equal(r.count, 8);
    assert_rel(-r.re[2] / hypot(r.re[2], r.im[2]), 0.01 + 1e-5 * hypot(r.re[2], r.im[2]) / 2, 1e-9);
    pl_pole_result_free(&r);
    assert_int_equal(pl_poles(s, 4, PL_POLES_DENSE, &r, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "limit 1000"));
    assert_null(r.re);
    s->U[0] += 1e-3; /* no longer a mode shape times M: not classical */
    assert_int_equal(pl_poles(s, 4, PL_POLES_AUTO, &r, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "not classical"));
    assert_null(strchr(e.message, '\n'));
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    assert_int_equal(pl_poles(NULL, 1, PL_POLES_AUTO, &r, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "no system"));
    assert_int_equal(pl_poles(s, 1, PL_POLES_AUTO, NULL, &e), PL_E_INVALID);
    assert_int_equal(pl_poles(s, 0, PL_POLES_AUTO, &r, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "count = 0: out of range (allowed: 1 to 4"));
    assert_int_equal(pl_poles(s, 5, PL_POLES_DENSE, &r, &e), PL_E_INVALID);
    assert_int_equal(pl_poles(s, 1, (pl_pole_method)7, &r, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "method = 7"));
    pl_pole_result_free(NULL);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(undamped_equal_modes), cmocka_unit_test(two_dof_closed_form),
        cmocka_unit_test(damped_against_dense), cmocka_unit_test(divergent_pairs),
        cmocka_unit_test(limits_and_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
