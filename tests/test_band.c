/* Band storage and factors: products and solves against dense LAPACK on random band systems. */
#include "support.h"
#include "band.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static double rnd(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return ((*s >> 8) & 0xffff) / 32768.0 - 1.0;
}

/* A random band matrix (not diagonally dominant, so that pivoting is exercised). */
static void fill(pl_band *a, double *dense, unsigned *seed)
{
    int n = a->n, k = a->k;
    memset(dense, 0, sizeof(double) * (size_t)n * (size_t)n);
    for (int j = 0; j < n; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++) {
            double v = rnd(seed);
            PL_BAND_AT(a, i, j) = v;
            dense[(size_t)i + (size_t)n * (size_t)j] = v;
        }
}

static void real_solve_matches_dense(void **state)
{
    (void)state;
    unsigned seed = 7;
    int sizes[][2] = {{1, 0}, {2, 1}, {7, 5}, {40, 5}, {60, 3}, {33, 32}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++) {
        int n = sizes[c][0], k = sizes[c][1];
        pl_band a;
        pl_bandlu lu;
        assert_int_equal(pl_band_init(&a, n, k, NULL), PL_OK);
        assert_int_equal(pl_bandlu_init(&lu, n, k, NULL), PL_OK);
        double *dense = malloc(sizeof(double) * (size_t)n * (size_t)n), *x = malloc(sizeof(double) * 2 * (size_t)n),
               *y = malloc(sizeof(double) * 2 * (size_t)n), *ax = malloc(sizeof(double) * (size_t)n);
        int *piv = malloc(sizeof(int) * (size_t)n);
        fill(&a, dense, &seed);
        for (int i = 0; i < 2 * n; i++) x[i] = y[i] = rnd(&seed);
        /* product against the dense one */
        pl_band_gemv(&a, x, ax);
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < n; j++) s += dense[(size_t)i + (size_t)n * (size_t)j] * x[j];
            assert_rel_floor(ax[i], s, 1e-13, 1.0);
        }
        for (int j = 0; j < n; j++)
            for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++)
                PL_BANDLU_AT(&lu, i, j) = PL_BAND_AT(&a, i, j);
        assert_int_equal(pl_bandlu_factor(&lu, NULL), PL_OK);
        pl_bandlu_solve(&lu, x, 2); /* two right-hand sides */
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, 2, dense, n, piv, y, n), 0);
        for (int i = 0; i < 2 * n; i++) assert_rel_floor(x[i], y[i], 1e-9, 1.0);
        free(dense), free(x), free(y), free(ax), free(piv);
        pl_band_free(&a);
        pl_bandlu_free(&lu);
    }
}

static void complex_solve_matches_dense(void **state)
{
    (void)state;
    unsigned seed = 11;
    int sizes[][2] = {{1, 0}, {9, 5}, {50, 5}, {20, 19}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++) {
        int n = sizes[c][0], k = sizes[c][1];
        pl_zbandlu lu;
        assert_int_equal(pl_zbandlu_init(&lu, n, k, NULL), PL_OK);
        double complex *dense = calloc((size_t)n * (size_t)n, sizeof(double complex));
        double complex *x = malloc(sizeof(double complex) * (size_t)n), *y = malloc(sizeof(double complex) * (size_t)n);
        int *piv = malloc(sizeof(int) * (size_t)n);
        for (int j = 0; j < n; j++)
            for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++) {
                double complex v = rnd(&seed) + I * rnd(&seed);
                lu.ab[(size_t)(2 * k + i - j) + (size_t)(3 * k + 1) * (size_t)j] = v;
                dense[(size_t)i + (size_t)n * (size_t)j] = v;
            }
        for (int i = 0; i < n; i++) x[i] = y[i] = rnd(&seed) + I * rnd(&seed);
        assert_int_equal(pl_zbandlu_factor(&lu, NULL), PL_OK);
        pl_zbandlu_solve(&lu, x, 1);
        assert_int_equal(LAPACKE_zgesv(LAPACK_COL_MAJOR, n, 1, (lapack_complex_double *)dense, n, piv,
                                       (lapack_complex_double *)y, n), 0);
        for (int i = 0; i < n; i++) {
            assert_rel_floor(creal(x[i]), creal(y[i]), 1e-9, 1.0);
            assert_rel_floor(cimag(x[i]), cimag(y[i]), 1e-9, 1.0);
        }
        free(dense), free(x), free(y), free(piv);
        pl_zbandlu_free(&lu);
    }
}

static void singular_band_is_reported(void **state)
{
    (void)state;
    pl_bandlu lu;
    assert_int_equal(pl_bandlu_init(&lu, 4, 1, NULL), PL_OK);
    PL_BANDLU_AT(&lu, 0, 0) = 1.0; /* row and column 1..3 zero: singular */
    pl_error e = {0};
    assert_int_equal(pl_bandlu_factor(&lu, &e), PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "singular"));
    pl_bandlu_free(&lu);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(real_solve_matches_dense),
        cmocka_unit_test(complex_solve_matches_dense),
        cmocka_unit_test(singular_band_is_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
