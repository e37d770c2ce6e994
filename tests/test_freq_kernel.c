/* The frequency-response kernel (freq.c): its values against a dense complex LAPACK solve of the
 * same linearized system (zgesv on K + j omega D - omega^2 M from pl_system_dense), undamped,
 * Rayleigh- and modally damped, reduced and full FEM; where its iterative refinement takes
 * the double-double residual (the work counts of pl_freqresp_counted); and the real residual's
 * two builds (freq_kernel.c: fma, Dekker's product) against long double and against each other,
 * bit for bit. */
#include "support.h"
#include "freq.h"
#include "freq_kernel.h"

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

/* A random symmetric band pair K, M0 with condensed coordinates (M0 leaves out their rows and
 * columns), bordered (hub 7, in a block at the border, and hub 600, inside) and z, x and v:
 * r = v - F x against long double (80 bits on x86-64: the double-double r is exact to far
 * beyond its 64-bit significand), and the two builds equal bit for bit (the fma build where the
 * processor has one). n spans border blocks and whole inside blocks of the kernel. */
static void residual_builds_agree(void **state)
{
    (void)state;
    enum { n = 1100 };
    const int k = 5, wd = 2 * k + 1, hubs[3] = {-1, 7, 600};
    pl_band K, M;
    pl_error e = {0};
    assert_int_equal(pl_band_init(&K, n, k, &e), PL_OK);
    assert_int_equal(pl_band_init(&M, n, k, &e), PL_OK);
    static double m[n], mlo[n], kap[n], x[n], v[n], sc[n], r0[n], r1[n];
    static unsigned char alg[n];
    srand(12345);
#define RND() ((double)rand() / RAND_MAX - 0.5)
    for (int i = 0; i < n; i++) {
        alg[i] = i % 7 == 3;
        for (int j = i; j <= i + k && j < n; j++) {
            PL_BAND_AT(&K, i, j) = RND() * 1e6;
            PL_BAND_AT(&M, i, j) = RND() * (1.0 + 1e-9 * RND());
        }
        m[i] = RND(), mlo[i] = 1e-17 * RND(), kap[i] = 1e-3 * RND();
        x[i] = RND() * pow(10.0, 6.0 * RND()), v[i] = RND() * 1e6, sc[i] = 1.0 + RND();
    }
    double m2 = -(2.0 * PL_PI * 317.3) * (2.0 * PL_PI * 317.3), m2lo = fma(-(2.0 * PL_PI * 317.3), 2.0 * PL_PI * 317.3, -m2);
    double J = 2.5, Jlo = 1e-16, khh = 0.0;
    int builds = pl_fk_fma_available() ? 2 : 1;
    if (builds == 1) print_message("no fma kernel here: Dekker's build alone\n");
    for (int hi = 0; hi < 3; hi++)
        for (int exact = 0; exact < 2; exact++) {
            int hub = hubs[hi], zmode = hub < 0;
            double num[2], den[2];
            for (int b = 0; b < builds; b++) {
                pl_fk f;
                assert_int_equal(pl_fk_init(&f, &K, &M, alg, &e), PL_OK);
                f.fma = b;
                pl_fk_set(&f, m2, m2lo, hub, m, mlo, kap, J, Jlo, khh);
                pl_fk_residual(&f, v, x, b ? r1 : r0, sc, exact, &num[b], &den[b]);
                pl_fk_free(&f);
            }
            double worst = 0.0;
            for (int i = 0; i < n; i++) { /* long double reference, and the term sizes */
                long double fx = 0.0L, mag = 0.0L, m2l = (long double)m2 + m2lo;
                for (int d = 0; d < wd; d++) {
                    int j = i + d - k;
                    if (j < 0 || j >= n || (!zmode && (i == hub || j == hub))) continue;
                    double mij = alg[i] || alg[j] ? 0.0 : PL_BAND_AT(&M, i, j);
                    long double fij = PL_BAND_AT(&K, i, j) + m2l * mij;
                    fx += fij * x[j];
                    mag += fabsl(fij * x[j]);
                }
                if (!zmode) {
                    if (i == hub) {
                        for (int j = 0; j < n; j++) {
                            long double fij = j == hub ? m2l * ((long double)J + Jlo) + khh
                                                       : m2l * ((long double)m[j] + mlo[j]) + kap[j];
                            fx += fij * x[j];
                            mag += fabsl(fij * x[j]);
                        }
                    } else {
                        long double fij = m2l * ((long double)m[i] + mlo[i]) + kap[i];
                        fx += fij * x[hub];
                        mag += fabsl(fij * x[hub]);
                    }
                }
                /* the exact residual is rounded to double once: eps / 2 of |r|, plus its error
                 * relative to the terms (double-double: far below eps) */
                long double ref = v[i] - fx, err = fabsl(r0[i] - ref) - (exact ? 0x1p-53L * fabsl(ref) : 0.0L);
                worst = fmax(worst, (double)(err / (mag + (exact ? 0.0L : fabsl(ref)))));
                if (builds == 2 && memcmp(&r0[i], &r1[i], sizeof(double)))
                    fail_msg("hub %d exact %d row %d: fma %.17g, Dekker %.17g", hub, exact, i, r1[i], r0[i]);
            }
            print_message("hub %d exact %d: worst error of r vs long double, relative to |F||x| = %.3g\n", hub, exact,
                          worst);
            assert_true(worst < (exact ? 1e-18 : 1e-15));
            if (builds == 2) {
                assert_memory_equal(&num[0], &num[1], sizeof(double));
                assert_memory_equal(&den[0], &den[1], sizeof(double));
            }
        }
#undef RND
    pl_band_free(&K);
    pl_band_free(&M);
}

/* The whole response with either build of the residual, undamped reduced and full FEM over
 * the bench's range (the bordered and the z path): the same bits and the same work. */
static void frf_builds_agree(void **state)
{
    (void)state;
    if (!pl_fk_fma_available()) skip();
    enum { NP = 120 };
    double f[NP], re[2][NP], im[2][NP];
    int sing[2][NP];
    freqs(f, NP, 0.1, 1e4);
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 2; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 200);
        pl_freq_counts c[2];
        for (int b = 0; b < 2; b++) {
            pl_error e = {0};
            assert_int_equal(pl_freqresp_kernel(s, PL_IN_TORQUE, PL_OUT_TIP, f, NP, 1 + b, re[b], im[b], sing[b], &c[b], &e),
                             PL_OK);
        }
        assert_memory_equal(re[0], re[1], sizeof re[0]);
        assert_memory_equal(im[0], im[1], sizeof im[0]);
        assert_memory_equal(sing[0], sing[1], sizeof sing[0]);
        assert_int_equal(c[0].steps, c[1].steps);
        assert_int_equal(c[0].exact, c[1].exact);
        pl_system_free(s);
    }
    pl_error e = {0};
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 8);
    assert_int_equal(pl_freqresp_kernel(s, PL_IN_TORQUE, PL_OUT_TIP, f, NP, 3, re[0], im[0], sing[0], NULL, &e),
                     PL_E_INVALID);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(kernel_matches_dense_lapack),
        cmocka_unit_test(refinement_counts),
        cmocka_unit_test(residual_builds_agree),
        cmocka_unit_test(frf_builds_agree),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
