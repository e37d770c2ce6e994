/* The frequency-response kernel (freq.c): its values against a dense complex LAPACK solve of the
 * same linearized system (zgesv on K + j omega D - omega^2 M from pl_system_dense), undamped,
 * Rayleigh- and modally damped, reduced and full FEM; and where its iterative refinement takes
 * the double-double residual (the work counts of pl_freqresp_counted). */
#include "support.h"
#include "freq.h"

#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NF 25

static void freqs(double *f, int n, double f0, double f1)
{
    for (int i = 0; i < n; i++) f[i] = f0 * pow(f1 / f0, (double)i / (n - 1));
}

/* G(j 2 pi f) from input j to output k by a dense solve in the paper's coordinates. */
static double complex dense_g(const pl_system *s, int j, int k, double f)
{
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    size_t nn = (size_t)n * (size_t)n;
    double *M = malloc(sizeof(double) * nn), *D = malloc(sizeof(double) * nn), *K = malloc(sizeof(double) * nn);
    double *B = malloc(sizeof(double) * (size_t)n * (size_t)nu), *C = malloc(sizeof(double) * (size_t)n * (size_t)ny);
    double complex *F = malloc(sizeof(double complex) * nn), *x = malloc(sizeof(double complex) * (size_t)n);
    int *piv = malloc(sizeof(int) * (size_t)n);
    assert_non_null(piv);
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, n, M, D, K, B, C, &e), PL_OK);
    double w = 2.0 * PL_PI * f;
    for (size_t i = 0; i < nn; i++) F[i] = K[i] + I * w * D[i] - w * w * M[i];
    for (int i = 0; i < n; i++) x[i] = B[(size_t)j * (size_t)n + (size_t)i];
    assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, n, 1, (lapack_complex_double *)F, n, piv,
                                   (lapack_complex_double *)x, n), 0);
    double complex y = 0.0;
    for (int i = 0; i < n; i++) y += C[(size_t)i * (size_t)ny + (size_t)k] * x[i];
    free(M), free(D), free(K), free(B), free(C), free(F), free(x), free(piv);
    return y;
}

static void kernel_matches_dense_lapack(void **state)
{
    (void)state;
    struct {
        pl_model_kind kind;
        int size;
        double beta, zeta;
        int modes;
    } cases[] = {{PL_MODEL_FEM, 12, 0.0, 0.0, 0},
                 {PL_MODEL_FEM, 12, 1e-4, 0.0, 0},
                 {PL_MODEL_FEM, 10, 0.0, 0.02, 3},
                 {PL_MODEL_FEM_FULL, 8, 0.0, 0.0, 0},
                 {PL_MODEL_FEM_FULL, 8, 1e-4, 0.0, 0}};
    double f[NF], re[NF], im[NF];
    int sing[NF];
    freqs(f, NF, 0.13, 7.3e3); /* no exact resonance on the grid */
    int pairs[][2] = {{PL_IN_TORQUE, PL_OUT_TIP}, {PL_IN_TORQUE, PL_OUT_THETA}, {1, PL_OUT_TIP}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        pl_system *s = pl_test_build(NULL, cases[c].kind, cases[c].size);
        if (cases[c].beta > 0.0 || cases[c].zeta > 0.0)
            s = pl_test_damped(s, cases[c].beta, cases[c].zeta, cases[c].modes);
        for (size_t p = 0; p < sizeof pairs / sizeof pairs[0]; p++) {
            pl_error e = {0};
            assert_int_equal(pl_freqresp(s, pairs[p][0], pairs[p][1], f, NF, re, im, sing, &e), PL_OK);
            for (int i = 0; i < NF; i++) {
                double complex g = dense_g(s, pairs[p][0], pairs[p][1], f[i]);
                double d = cabs(re[i] + I * im[i] - g), a = cabs(g);
                assert_int_equal(sing[i], 0);
                if (!(d <= 1e-8 * a))
                    fail_msg("case %zu pair %zu f = %g Hz: %.17g%+.17gj vs dense %.17g%+.17gj", c, p, f[i], re[i],
                             im[i], creal(g), cimag(g));
            }
        }
        pl_system_free(s);
    }
}

/* Every solve takes a double-double residual; each refinement step after it is updated in
 * double when its correction is small (a coarse mesh, well conditioned: one double-double
 * residual per solve), and takes a new double-double residual when it is not (a fine mesh at
 * a low frequency: cond(F) eps ~ N^4 eps). */
static void refinement_counts(void **state)
{
    (void)state;
    double f[NF], re[NF], im[NF];
    int sing[NF];
    freqs(f, NF, 0.13, 7.3e3);
    pl_freq_counts n;
    pl_error e = {0};
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 8);
    assert_int_equal(pl_freqresp_counted(s, PL_IN_TORQUE, PL_OUT_TIP, f, NF, re, im, sing, &n, &e), PL_OK);
    print_message("N = 8: %ld solves, %ld steps, %ld double-double residuals\n", n.solves, n.steps, n.exact);
    assert_int_equal(n.solves, NF);
    assert_true(n.steps >= n.solves);
    assert_int_equal(n.exact, n.solves);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_FEM, 600);
    double flow[3] = {0.2, 0.5, 1.0};
    assert_int_equal(pl_freqresp_counted(s, PL_IN_TORQUE, PL_OUT_TIP, flow, 3, re, im, sing, &n, &e), PL_OK);
    print_message("N = 600: %ld solves, %ld steps, %ld double-double residuals\n", n.solves, n.steps, n.exact);
    assert_int_equal(n.solves, 3);
    assert_true(n.exact > n.solves);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(kernel_matches_dense_lapack),
        cmocka_unit_test(refinement_counts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
