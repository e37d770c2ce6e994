/* Zero-order-hold discretization (pl_c2d) against closed forms: the double integrator, a damped
 * oscillator (slow, and stiff enough to need many squarings), and the undamped flexible link
 * from its modes (the generalized eigenproblem K phi = w^2 M phi solved here, each mode's
 * rotation written in closed form and mapped back to x = [q; q']); and the refusals. */
#include "support.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define AT(a, ld, i, j) ((a)[(size_t)(i) + (size_t)(ld) * (size_t)(j)])

static double *dnew(size_t n)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    assert_non_null(p);
    return p;
}

static void double_integrator(void **state)
{
    (void)state;
    const double A[4] = {0.0, 0.0, 1.0, 0.0}, B[2] = {0.0, 1.0};
    const double Ts[3] = {1e-3, 0.37, 25.0};
    for (int k = 0; k < 3; k++) {
        double T = Ts[k], Ad[4], Bd[2];
        pl_error e = {0};
        assert_int_equal(pl_c2d(2, 1, A, B, T, Ad, Bd, &e), PL_OK);
        assert_rel(Ad[0], 1.0, 1e-15);
        assert_true(fabs(Ad[1]) == 0.0);
        assert_rel(Ad[2], T, 1e-14);
        assert_rel(Ad[3], 1.0, 1e-15);
        assert_rel(Bd[0], T * T / 2.0, 1e-14);
        assert_rel(Bd[1], T, 1e-14);
    }
}

/* x'' + 2 zeta w x' + w^2 x = u: the closed form of expm(A T) and Bd = A^-1 (Ad - I) B. */
static void oscillator_case(double w, double zeta, double T, double tol)
{
    double A[4] = {0.0, -w * w, 1.0, -2.0 * zeta * w}, B[2] = {0.0, 1.0}, Ad[4], Bd[2];
    pl_error e = {0};
    assert_int_equal(pl_c2d(2, 1, A, B, T, Ad, Bd, &e), PL_OK);
    double a = zeta * w, wd = w * sqrt(1.0 - zeta * zeta), ex = exp(-a * T);
    double c = cos(wd * T), s = sin(wd * T);
    double ref[4] = {ex * (c + a / wd * s), ex * (-w * w / wd * s), ex * (s / wd), ex * (c - a / wd * s)};
    /* A^-1 = [-2 zeta / w, -1/w^2; 1, 0]; Bd = A^-1 (Ad - I) [0; 1] */
    double d0 = ref[2], d1 = ref[3] - 1.0;
    double bref[2] = {-2.0 * zeta / w * d0 - d1 / (w * w), d0};
    double scale = fmax(fmax(fabs(ref[0]), fabs(ref[3])), fmax(fabs(ref[1]) / w, fabs(ref[2]) * w));
    for (int k = 0; k < 4; k++) {
        double unit = k == 1 ? w : k == 2 ? 1.0 / w : 1.0; /* entries in the units of x */
        assert_rel_floor(Ad[k], ref[k], tol, scale * unit);
    }
    assert_rel_floor(Bd[0], bref[0], tol, 1.0 / (w * w));
    assert_rel_floor(Bd[1], bref[1], tol, 1.0 / w);
}

static void damped_oscillator(void **state)
{
    (void)state;
    oscillator_case(2.0, 0.1, 0.05, 1e-14);  /* no scaling */
    oscillator_case(2.0, 0.1, 1.5, 1e-13);   /* a few squarings */
    oscillator_case(1e4, 0.02, 1e-3, 1e-10); /* ||A T|| = 1e5: 15 squarings */
}

/* The undamped AMM plant of 4 modes: x = [q; q'], q = Phi eta with Phi' M Phi = I, each modal
 * coordinate a rotation [cos, sin/w; -w sin, cos] (the rigid one [1, T; 0, 1]). */
static void flexible_link_by_modes(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    int nq = pl_system_ndof(s), n = 2 * nq, m = pl_system_ninputs(s);
    double *M = dnew((size_t)nq * nq), *K = dnew((size_t)nq * nq), *Bq = dnew((size_t)nq * m);
    double *A = dnew((size_t)n * n), *B = dnew((size_t)n * m), *Ad = dnew((size_t)n * n), *Bd = dnew((size_t)n * m);
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, nq, M, NULL, K, Bq, NULL, &e), PL_OK);
    assert_int_equal(pl_system_state_space(s, n, A, B, NULL, NULL, &e), PL_OK);
    double *Phi = dnew((size_t)nq * nq), *Mc = dnew((size_t)nq * nq), *w2 = dnew((size_t)nq);
    memcpy(Phi, K, sizeof(double) * (size_t)nq * nq);
    memcpy(Mc, M, sizeof(double) * (size_t)nq * nq);
    for (int i = 0; i < nq; i++) AT(Phi, nq, i, 0) = AT(Phi, nq, 0, i) = 0.0; /* rigid: exactly 0 */
    assert_int_equal(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'V', 'U', nq, Phi, nq, Mc, nq, w2), 0);
    const double T = 2e-3;
    assert_int_equal(pl_c2d(n, m, A, B, T, Ad, Bd, &e), PL_OK);
    /* Ad = blockdiag(Phi, Phi) R blockdiag(Phi' M, Phi' M), Bd = blockdiag(Phi, Phi) [c; d] Phi' Bq */
    double *PtM = dnew((size_t)nq * nq), *PtB = dnew((size_t)nq * m);
    for (int i = 0; i < nq; i++)
        for (int j = 0; j < nq; j++) {
            double v = 0.0;
            for (int k = 0; k < nq; k++) v += AT(Phi, nq, k, i) * AT(M, nq, k, j);
            AT(PtM, nq, i, j) = v;
        }
    for (int i = 0; i < nq; i++)
        for (int j = 0; j < m; j++) {
            double v = 0.0;
            for (int k = 0; k < nq; k++) v += AT(Phi, nq, k, i) * AT(Bq, nq, k, j);
            AT(PtB, nq, i, j) = v;
        }
    double *r11 = dnew((size_t)nq), *r12 = dnew((size_t)nq), *r21 = dnew((size_t)nq), *bd1 = dnew((size_t)nq),
           *bd2 = dnew((size_t)nq);
    for (int k = 0; k < nq; k++) {
        double w = w2[k] > 0.0 ? sqrt(w2[k]) : 0.0;
        if (k == 0) { /* the rigid mode: w^2 at rounding level */
            assert_true(fabs(w2[0]) < 1e-6 * w2[1]);
            r11[k] = 1.0, r12[k] = T, r21[k] = 0.0, bd1[k] = T * T / 2.0, bd2[k] = T;
        } else {
            r11[k] = cos(w * T), r12[k] = sin(w * T) / w, r21[k] = -w * sin(w * T);
            bd1[k] = (1.0 - cos(w * T)) / w2[k], bd2[k] = sin(w * T) / w;
        }
    }
    double err_a = 0.0, big_a = 0.0, err_b = 0.0, big_b = 0.0;
    for (int bi = 0; bi < 2; bi++)
        for (int bj = 0; bj < 2; bj++)
            for (int i = 0; i < nq; i++)
                for (int j = 0; j < nq; j++) {
                    double v = 0.0;
                    for (int k = 0; k < nq; k++) {
                        double r = bi == 0 ? (bj == 0 ? r11[k] : r12[k]) : (bj == 0 ? r21[k] : r11[k]);
                        v += AT(Phi, nq, i, k) * r * AT(PtM, nq, k, j);
                    }
                    double got = AT(Ad, n, bi * nq + i, bj * nq + j);
                    err_a = fmax(err_a, fabs(got - v));
                    big_a = fmax(big_a, fabs(v));
                }
    for (int bi = 0; bi < 2; bi++)
        for (int i = 0; i < nq; i++)
            for (int j = 0; j < m; j++) {
                double v = 0.0;
                for (int k = 0; k < nq; k++) v += AT(Phi, nq, i, k) * (bi ? bd2[k] : bd1[k]) * AT(PtB, nq, k, j);
                err_b = fmax(err_b, fabs(AT(Bd, n, bi * nq + i, j) - v));
                big_b = fmax(big_b, fabs(v));
            }
    print_message("c2d of the AMM (4 modes, T = 2 ms) against its modes: Ad %.2g, Bd %.2g of the largest entry\n",
                  err_a / big_a, err_b / big_b);
    assert_true(err_a <= 1e-10 * big_a);
    assert_true(err_b <= 1e-10 * big_b);
    free(M), free(K), free(Bq), free(A), free(B), free(Ad), free(Bd), free(Phi), free(Mc), free(w2);
    free(PtM), free(PtB), free(r11), free(r12), free(r21), free(bd1), free(bd2);
    pl_system_free(s);
}

static void refusals(void **state)
{
    (void)state;
    const double A[4] = {0.0, 0.0, 1.0, 0.0}, B[2] = {0.0, 1.0};
    double Ad[4], Bd[2], bad[4] = {0.0, NAN, 1.0, 0.0};
    pl_error e = {0};
    assert_int_equal(pl_c2d(2, 1, A, B, 0.0, Ad, Bd, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "Ts = 0"));
    assert_int_equal(pl_c2d(2, 1, A, B, INFINITY, Ad, Bd, &e), PL_E_INVALID);
    assert_int_equal(pl_c2d(2, 1, bad, B, 1.0, Ad, Bd, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "A[1,0]"));
    assert_int_equal(pl_c2d(0, 1, A, B, 1.0, Ad, Bd, &e), PL_E_INVALID);
    assert_int_equal(pl_c2d(2, 1, A, B, 1.0, Ad, NULL, &e), PL_E_INVALID);
    assert_int_equal(pl_c2d(2, 0, A, NULL, 1.0, Ad, NULL, &e), PL_OK); /* no inputs */
    assert_rel(Ad[2], 1.0, 1e-15);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(double_integrator),
        cmocka_unit_test(damped_oscillator),
        cmocka_unit_test(flexible_link_by_modes),
        cmocka_unit_test(refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
