/* The kernels of the simulation's right-hand side and Newton solve against dense references:
 * the band products and Cholesky solves at the specialized half bandwidths 3, 4, 5 (and others)
 * for every order around the band's width (LAPACK dposv, dense products), and, on the reduced FEM,
 * both condensations (pl_sys_condense_fast on the condensed coordinates, pl_sys_condense over all
 * of z) against a dense solve of K_cc z_c = b_c - K_cd z_d,
 * the mass solve on the dynamic coordinates (dense (M0 + phi e e^T) a = f) and the gyroscopic
 * terms with the hub term from one product (pl_sys_add_gyroscopic, pl_sys_hub_terms). */
#include "support.h"
#include "system.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void band_kernels_match_dense(void **state)
{
    (void)state;
    unsigned seed = 17;
    int ks[] = {1, 2, 3, 4, 5, 7};
    for (size_t c = 0; c < sizeof ks / sizeof ks[0]; c++)
        for (int n = 1; n <= 3 * ks[c] + 3; n++) {
            int k = ks[c] < n ? ks[c] : n - 1;
            pl_band a;
            pl_bandchol f;
            assert_int_equal(pl_band_init(&a, n, k, NULL), PL_OK);
            assert_int_equal(pl_bandchol_init(&f, n, k, NULL), PL_OK);
            double *d = malloc(sizeof(double) * (size_t)n * (size_t)n), *x = malloc(sizeof(double) * 2 * (size_t)n),
                   *y = malloc(sizeof(double) * 2 * (size_t)n), *ax = malloc(sizeof(double) * (size_t)n);
            pl_test_fill_sym_band(&a, d, 2.0 * k + 1.5, &seed);
            for (int i = 0; i < n; i++) x[i] = pl_test_rnd(&seed), y[i] = pl_test_rnd(&seed);
            pl_band_gemv(&a, x, ax);
            double xay = 0.0, scale = 0.0;
            for (int i = 0; i < n; i++) {
                double s = 0.0, m = 0.0;
                for (int j = 0; j < n; j++) {
                    s += d[(size_t)i + (size_t)n * (size_t)j] * x[j];
                    m += fabs(d[(size_t)i + (size_t)n * (size_t)j] * x[j]);
                }
                assert_rel_floor(ax[i], s, 1e-14, m);
                xay += y[i] * s;
                scale += fabs(y[i]) * m;
            }
            assert_rel_floor(pl_band_dot(&a, y, x), xay, 1e-14, scale);
            memcpy(f.ab, a.a, sizeof(double) * pl_band_size(&a));
            assert_int_equal(pl_bandchol_factor(&f, NULL), PL_OK);
            for (int i = 0; i < 2 * n; i++) x[i] = y[i] = pl_test_rnd(&seed);
            pl_bandchol_solve(&f, x, 2);
            assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', n, 2, d, n, y, n), 0);
            for (int i = 0; i < 2 * n; i++) assert_rel_floor(x[i], y[i], 1e-12, 1.0);
            free(d), free(x), free(y), free(ax);
            pl_band_free(&a);
            pl_bandchol_free(&f);
        }
}

/* Dense solve A x = b (n x n, column-major, A destroyed). */
static void dense_solve(int n, double *A, double *b)
{
    int *piv = malloc(sizeof(int) * (size_t)n);
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, 1, A, n, piv, b, n), 0);
    free(piv);
}

static void condensation_and_mass_solve(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 7);
    int nz = s->nz, na = s->n_alg, nq = s->nq;
    assert_true(na > 0 && na + nq == nz);
    unsigned seed = 23;
    double *z = calloc((size_t)nz, sizeof(double)), *w = calloc(3 * (size_t)nz, sizeof(double));
    double *u = calloc((size_t)s->nu, sizeof(double));
    double *A = calloc((size_t)nz * (size_t)nz, sizeof(double)), *b = calloc((size_t)nz, sizeof(double));
    int *ca = calloc((size_t)na, sizeof(int)), *cd = calloc((size_t)nq, sizeof(int));
    for (int i = 0, a = 0, q = 0; i < nz; i++) {
        if (s->alg[i]) ca[a++] = i;
        else cd[q++] = i;
    }
    for (int j = 0; j < s->nu; j++) u[j] = 10.0 * pl_test_rnd(&seed);
    for (int q = 0; q < nq; q++) z[cd[q]] = 1e-3 * pl_test_rnd(&seed);
    for (int a = 0; a < na; a++) z[ca[a]] = 1.0; /* overwritten */
    /* reference: K_cc z_c = (B u)_c - K_cd z_d */
    for (int a = 0; a < na; a++) {
        double v = 0.0;
        for (int j = 0; j < s->nu; j++)
            for (int n = 0; n < s->B[j].n; n++)
                if (s->B[j].idx[n] == ca[a]) v += s->B[j].val[n] * u[j];
        for (int q = 0; q < nq; q++) v -= pl_band_get(&s->K, ca[a], cd[q]) * z[cd[q]];
        b[a] = v;
        for (int c = 0; c < na; c++) A[(size_t)a + (size_t)na * (size_t)c] = pl_band_get(&s->K, ca[a], ca[c]);
    }
    dense_solve(na, A, b);
    double zd[64];
    assert_true(nq <= 64);
    for (int q = 0; q < nq; q++) zd[q] = z[cd[q]];
    double *z2 = calloc((size_t)nz, sizeof(double));
    memcpy(z2, z, sizeof(double) * (size_t)nz);
    pl_sys_condense(s, z2, u, w); /* the band solve over all nz */
    pl_sys_condense_fast(s, z, u, w);
    for (int q = 0; q < nq; q++) assert_true(z[cd[q]] == zd[q] && z2[cd[q]] == zd[q]); /* dynamic entries kept */
    double bmax = 0.0;
    for (int a = 0; a < na; a++) bmax = fmax(bmax, fabs(b[a]));
    assert_true(bmax > 0.0);
    for (int a = 0; a < na; a++) {
        assert_rel_floor(z[ca[a]], b[a], 1e-10, 1e-12 * bmax);
        assert_rel_floor(z2[ca[a]], b[a], 1e-10, 1e-12 * bmax);
    }
    free(z2);

    /* (M0 + phi e_hub e_hub^T) a = f on the dynamic rows, 0 on the condensed ones */
    double phi = 0.37 * PL_BAND_AT(&s->M0, s->hub, s->hub);
    for (int i = 0; i < nz; i++) w[i] = s->alg[i] ? 0.0 : pl_test_rnd(&seed);
    for (int q = 0; q < nq; q++) {
        b[q] = w[cd[q]];
        for (int c = 0; c < nq; c++)
            A[(size_t)q + (size_t)nq * (size_t)c] =
                pl_band_get(&s->M0, cd[q], cd[c]) + (cd[q] == s->hub && cd[c] == s->hub ? phi : 0.0);
    }
    dense_solve(nq, A, b);
    pl_sys_mass_solve(s, phi, w);
    bmax = 0.0;
    for (int q = 0; q < nq; q++) bmax = fmax(bmax, fabs(b[q]));
    for (int q = 0; q < nq; q++) assert_rel_floor(w[cd[q]], b[q], 1e-10, 1e-12 * bmax);
    for (int a = 0; a < na; a++) assert_true(w[ca[a]] == 0.0);

    /* the gyroscopic terms and phi from one product equal the separate evaluations */
    double *zdot = calloc((size_t)nz, sizeof(double)), *f1 = calloc((size_t)nz, sizeof(double)),
           *f2 = calloc((size_t)nz, sizeof(double));
    for (int q = 0; q < nq; q++) zdot[cd[q]] = pl_test_rnd(&seed);
    zdot[s->hub] = 3.0;
    double phi1, phi2;
    pl_sys_add_gyroscopic_phi(s, z, zdot, f1, &phi1, w);
    pl_sys_add_gyroscopic(s, z, zdot, f2, w);
    pl_sys_hub_terms(s, z, NULL, &phi2, NULL, w);
    assert_rel(phi1, phi2, 1e-13);
    for (int i = 0; i < nz; i++) assert_true(f1[i] == f2[i]);
    free(zdot), free(f1), free(f2);
    free(z), free(w), free(u), free(A), free(b), free(ca), free(cd);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(band_kernels_match_dense),
        cmocka_unit_test(condensation_and_mass_solve),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
