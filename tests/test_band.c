/* Band storage and factors: symmetric band products, Cholesky, real and complex LU solves
 * against dense LAPACK on random band systems. */
#include "support.h"
#include "band.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A random general band matrix in the LU factor's layout (not diagonally dominant, so that
 * pivoting is exercised), and its dense copy. */
static void fill_lu(pl_bandlu *f, double *dense, unsigned *seed)
{
    int n = f->n, k = f->k;
    memset(dense, 0, sizeof(double) * (size_t)n * (size_t)n);
    for (int j = 0; j < n; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++) {
            double v = pl_test_rnd(seed);
            PL_BANDLU_AT(f, i, j) = v;
            dense[(size_t)i + (size_t)n * (size_t)j] = v;
        }
}

static void symmetric_products_match_dense(void **state)
{
    (void)state;
    unsigned seed = 3;
    int sizes[][2] = {{1, 0}, {2, 1}, {7, 5}, {40, 5}, {33, 32}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++) {
        int n = sizes[c][0], k = sizes[c][1];
        pl_band a;
        assert_int_equal(pl_band_init(&a, n, k, NULL), PL_OK);
        assert_int_equal((int)pl_band_size(&a), (k + 1) * n);
        double *dense = malloc(sizeof(double) * (size_t)n * (size_t)n), *x = malloc(sizeof(double) * (size_t)n),
               *y = malloc(sizeof(double) * (size_t)n), *ax = malloc(sizeof(double) * (size_t)n);
        pl_test_fill_sym_band(&a, dense, 0.0, &seed);
        for (int i = 0; i < n; i++) x[i] = pl_test_rnd(&seed), y[i] = pl_test_rnd(&seed);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double d = dense[(size_t)i + (size_t)n * (size_t)j];
                assert_true(pl_band_get(&a, i, j) == d); /* both triangles, 0 outside */
            }
        /* assembly of both triangles adds once */
        if (n > 1) {
            double before = PL_BAND_AT(&a, 1, 0);
            pl_band_add(&a, 1, 0, 0.5);
            pl_band_add(&a, 0, 1, 0.5);
            assert_true(PL_BAND_AT(&a, 0, 1) == before + 0.5);
            PL_BAND_AT(&a, 1, 0) = before;
        }
        pl_band_gemv(&a, x, ax);
        double xay = 0.0;
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < n; j++) s += dense[(size_t)i + (size_t)n * (size_t)j] * x[j];
            assert_rel_floor(ax[i], s, 1e-13, 1.0);
            xay += y[i] * s;
        }
        assert_rel_floor(pl_band_dot(&a, y, x), xay, 1e-13, 1.0);
        free(dense), free(x), free(y), free(ax);
        pl_band_free(&a);
    }
}

static void real_solve_matches_dense(void **state)
{
    (void)state;
    unsigned seed = 7;
    int sizes[][2] = {{1, 0}, {2, 1}, {7, 5}, {40, 5}, {60, 3}, {33, 32}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++) {
        int n = sizes[c][0], k = sizes[c][1];
        pl_bandlu lu;
        assert_int_equal(pl_bandlu_init(&lu, n, k, NULL), PL_OK);
        double *dense = malloc(sizeof(double) * (size_t)n * (size_t)n), *x = malloc(sizeof(double) * 2 * (size_t)n),
               *y = malloc(sizeof(double) * 2 * (size_t)n);
        int *piv = malloc(sizeof(int) * (size_t)n);
        fill_lu(&lu, dense, &seed);
        for (int i = 0; i < 2 * n; i++) x[i] = y[i] = pl_test_rnd(&seed);
        assert_int_equal(pl_bandlu_factor(&lu, NULL), PL_OK);
        pl_bandlu_solve(&lu, x, 2); /* two right-hand sides */
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, 2, dense, n, piv, y, n), 0);
        for (int i = 0; i < 2 * n; i++) assert_rel_floor(x[i], y[i], 1e-9, 1.0);
        free(dense), free(x), free(y), free(piv);
        pl_bandlu_free(&lu);
    }
}

/* Band Cholesky against dense LAPACK (dposv) on random positive definite band systems; a
 * matrix that is not positive definite is reported. */
static void cholesky_solve_matches_dense(void **state)
{
    (void)state;
    unsigned seed = 5;
    int sizes[][2] = {{1, 0}, {2, 1}, {7, 5}, {40, 5}, {300, 5}, {60, 3}, {33, 32}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++) {
        int n = sizes[c][0], k = sizes[c][1];
        pl_band a;
        pl_bandchol f;
        assert_int_equal(pl_band_init(&a, n, k, NULL), PL_OK);
        assert_int_equal(pl_bandchol_init(&f, n, k, NULL), PL_OK);
        double *dense = malloc(sizeof(double) * (size_t)n * (size_t)n), *x = malloc(sizeof(double) * 3 * (size_t)n),
               *y = malloc(sizeof(double) * 3 * (size_t)n);
        /* diagonal shift 2k + 1.5 > the off-diagonal row sums: positive definite, yet not by far */
        pl_test_fill_sym_band(&a, dense, 2.0 * k + 1.5, &seed);
        memcpy(f.ab, a.a, sizeof(double) * pl_band_size(&a)); /* the same layout */
        for (int i = 0; i < 3 * n; i++) x[i] = y[i] = pl_test_rnd(&seed);
        assert_int_equal(pl_bandchol_factor(&f, NULL), PL_OK);
        pl_bandchol_solve(&f, x, 3);
        assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', n, 3, dense, n, y, n), 0);
        for (int i = 0; i < 3 * n; i++) assert_rel_floor(x[i], y[i], 1e-12, 1.0);
        free(dense), free(x), free(y);
        pl_band_free(&a);
        pl_bandchol_free(&f);
    }
    pl_bandchol f;
    assert_int_equal(pl_bandchol_init(&f, 3, 1, NULL), PL_OK);
    memset(f.ab, 0, sizeof(double) * 6);
    PL_BANDCHOL_AT(&f, 0, 0) = 1.0;
    PL_BANDCHOL_AT(&f, 1, 0) = 2.0; /* minor 2: 1 - 4 < 0 */
    PL_BANDCHOL_AT(&f, 1, 1) = 1.0;
    PL_BANDCHOL_AT(&f, 2, 2) = 1.0;
    pl_error e = {0};
    assert_int_equal(pl_bandchol_factor(&f, &e), PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "not positive definite"));
    pl_bandchol_free(&f);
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
                double complex v = pl_test_rnd(&seed) + I * pl_test_rnd(&seed);
                lu.ab[(size_t)(2 * k + i - j) + (size_t)(3 * k + 1) * (size_t)j] = v;
                dense[(size_t)i + (size_t)n * (size_t)j] = v;
            }
        for (int i = 0; i < n; i++) x[i] = y[i] = pl_test_rnd(&seed) + I * pl_test_rnd(&seed);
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

/* The narrow-band factors against LAPACK's dgbsv / zgbsv on the same random bands (fill-in rows
 * of the factor's storage left as garbage: the factor must clear them), including a first
 * column with a zero diagonal (pivoting required) and a band as wide as the matrix. */
static void narrow_factors_match_lapack_band(void **state)
{
    (void)state;
    unsigned seed = 13;
    int sizes[][2] = {{1, 0}, {2, 1}, {9, 5}, {50, 5}, {300, 5}, {60, 3}, {20, 19}};
    for (size_t c = 0; c < sizeof sizes / sizeof sizes[0]; c++) {
        int n = sizes[c][0], k = sizes[c][1], ld = 3 * k + 1;
        size_t nab = (size_t)ld * (size_t)n;
        pl_bandlu lu;
        pl_zbandlu zl;
        assert_int_equal(pl_bandlu_init(&lu, n, k, NULL), PL_OK);
        assert_int_equal(pl_zbandlu_init(&zl, n, k, NULL), PL_OK);
        double *ab = calloc(nab, sizeof(double)), *x = malloc(sizeof(double) * (size_t)n),
               *y = malloc(sizeof(double) * (size_t)n);
        double complex *zab = calloc(nab, sizeof(double complex)), *zx = malloc(sizeof(double complex) * (size_t)n),
                       *zy = malloc(sizeof(double complex) * (size_t)n);
        int *piv = malloc(sizeof(int) * (size_t)n);
        for (size_t i = 0; i < nab; i++) lu.ab[i] = 7.0, zl.ab[i] = 7.0 - 3.0 * I; /* garbage */
        for (int j = 0; j < n; j++)
            for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < n; i++) {
                double v = (i == 0 && j == 0 && n > 1) ? 0.0 : pl_test_rnd(&seed);
                double complex z = (i == 0 && j == 0 && n > 1) ? 0.0 : pl_test_rnd(&seed) + I * pl_test_rnd(&seed);
                size_t at = (size_t)(2 * k + i - j) + (size_t)ld * (size_t)j;
                lu.ab[at] = ab[at] = v;
                zl.ab[at] = zab[at] = z;
            }
        for (int i = 0; i < n; i++) x[i] = y[i] = pl_test_rnd(&seed), zx[i] = zy[i] = pl_test_rnd(&seed) + I * pl_test_rnd(&seed);
        assert_int_equal(pl_bandlu_factor_narrow(&lu, NULL), PL_OK);
        pl_bandlu_solve(&lu, x, 1);
        assert_int_equal(LAPACKE_dgbsv(LAPACK_COL_MAJOR, n, k, k, 1, ab, ld, piv, y, n), 0);
        for (int i = 0; i < n; i++) assert_rel_floor(x[i], y[i], 1e-11, 1.0);
        for (int i = 0; i < n; i++) assert_int_equal(lu.ipiv[i], piv[i]); /* the same pivots */
        assert_int_equal(pl_zbandlu_factor_narrow(&zl, NULL), PL_OK);
        pl_zbandlu_solve_narrow(&zl, zx);
        assert_int_equal(LAPACKE_zgbsv(LAPACK_COL_MAJOR, n, k, k, 1, (lapack_complex_double *)zab, ld, piv,
                                       (lapack_complex_double *)zy, n), 0);
        for (int i = 0; i < n; i++) {
            assert_rel_floor(creal(zx[i]), creal(zy[i]), 1e-11, 1.0);
            assert_rel_floor(cimag(zx[i]), cimag(zy[i]), 1e-11, 1.0);
            assert_int_equal(zl.ipiv[i], piv[i]);
        }
        free(ab), free(x), free(y), free(zab), free(zx), free(zy), free(piv);
        pl_bandlu_free(&lu);
        pl_zbandlu_free(&zl);
    }
    /* a zero column: singular, with its index, as dgbtrf reports it */
    pl_bandlu lu;
    pl_zbandlu zl;
    assert_int_equal(pl_bandlu_init(&lu, 4, 1, NULL), PL_OK);
    assert_int_equal(pl_zbandlu_init(&zl, 4, 1, NULL), PL_OK);
    pl_bandlu_zero(&lu);
    pl_zbandlu_zero(&zl);
    for (int i = 0; i < 4; i++)
        if (i != 2) PL_BANDLU_AT(&lu, i, i) = 1.0, zl.ab[2 + 4 * (size_t)i] = I;
    pl_error e = {0};
    assert_int_equal(pl_bandlu_factor_narrow(&lu, &e), PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "zero pivot at row 3 of 4"));
    assert_int_equal(pl_zbandlu_factor_narrow(&zl, &e), PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "zero pivot at row 3 of 4"));
    pl_bandlu_free(&lu);
    pl_zbandlu_free(&zl);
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
        cmocka_unit_test(symmetric_products_match_dense),
        cmocka_unit_test(real_solve_matches_dense),
        cmocka_unit_test(cholesky_solve_matches_dense),
        cmocka_unit_test(complex_solve_matches_dense),
        cmocka_unit_test(narrow_factors_match_lapack_band),
        cmocka_unit_test(singular_band_is_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
