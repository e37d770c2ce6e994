/* Frequency grids: linear and log grids (exact ends, spacing), and the grid refined around the
 * exact poles and zeros, on which the drawn peaks and notches of pl_freqresp sit within 1e-6 of
 * pl_modes' natural frequencies and the clamped-beam zeros; bad input. */
#include "support.h"
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void linear_and_log(void **state)
{
    (void)state;
    double f[1001];
    pl_error e = {0};
    assert_int_equal(pl_grid_linear(0.0, 7.3, 1001, f, &e), PL_OK);
    assert_true(f[0] == 0.0 && f[1000] == 7.3);
    for (int i = 1; i < 1001; i++) assert_rel(f[i] - f[i - 1], 7.3e-3, 1e-12);
    assert_int_equal(pl_grid_log(0.1, 1e13, 400, f, &e), PL_OK);
    assert_true(f[0] == 0.1 && f[399] == 1e13);
    double r = pow(1e14, 1.0 / 399);
    for (int i = 1; i < 400; i++) assert_rel(f[i] / f[i - 1], r, 1e-12);
    for (int i = 1; i < 399; i++) /* the interior as bode has always computed it */
        assert_true(f[i] == pow(10.0, log10(0.1) + (log10(1e13) - log10(0.1)) * i / 399));
    assert_int_equal(pl_grid_log(3.0, 3.0, 1, f, &e), PL_OK);
    assert_true(f[0] == 3.0);
    assert_int_equal(pl_grid_linear(2.0, 5.0, 2, f, &e), PL_OK);
    assert_true(f[0] == 2.0 && f[1] == 5.0);
}

static void bad_input(void **state)
{
    (void)state;
    double f[8];
    pl_error e = {0};
    assert_int_equal(pl_grid_log(0.0, 10.0, 8, f, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "f_min = 0 Hz: out of range (allowed: a finite value > 0)"));
    assert_int_equal(pl_grid_log(-1.0, 10.0, 8, f, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_linear(-1.0, 10.0, 8, f, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_linear(NAN, 10.0, 8, f, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "f_min = nan"));
    assert_int_equal(pl_grid_log(1.0, INFINITY, 8, f, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "f_max = inf"));
    assert_int_equal(pl_grid_log(10.0, 1.0, 8, f, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_log(1.0, 10.0, 0, f, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "points = 0"));
    assert_int_equal(pl_grid_log(1.0, 10.0, -3, f, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_log(1.0, 10.0, 1, f, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_log(1.0, 1.0, 2, f, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_log(1.0, 10.0, 8, NULL, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_linear(1.0, 1.0 + 1e-15, 8, f, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "resolution"));
    assert_null(strchr(e.message, '\n'));
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    double *g = NULL;
    int n = 0;
    assert_int_equal(pl_grid_refined(NULL, 1, 10, 8, -1, -1, &g, &n, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "no system"));
    assert_int_equal(pl_grid_refined(s, 1, 10, 1, -1, -1, &g, &n, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_refined(s, 0, 10, 8, -1, -1, &g, &n, &e), PL_E_INVALID);
    assert_int_equal(pl_grid_refined(s, 1, 10, 8, 0, -1, &g, &n, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "output = -1"));
    assert_int_equal(pl_grid_refined(s, 1, 10, 8, 9, 0, &g, &n, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "input = 9"));
    assert_int_equal(pl_grid_refined(s, 1, 10, 8, -1, -1, NULL, &n, &e), PL_E_INVALID);
    assert_null(g);
    pl_system_free(s);
}

/* Index of the largest (sign 1) or smallest (-1) |G| among the points within +-5 % of fc. */
static int extremum_near(const double *f, const double *re, const double *im, int n, double fc, int sign)
{
    int best = -1;
    for (int i = 0; i < n; i++) {
        if (fabs(f[i] / fc - 1.0) > 0.05) continue;
        double g = hypot(re[i], im[i]);
        if (best < 0 || (sign > 0 ? g > hypot(re[best], im[best]) : g < hypot(re[best], im[best]))) best = i;
    }
    return best;
}

/* Undamped FEM: on the refined grid every resonance of theta/torque in the range is drawn (the
 * largest |G| near it) within 1.000001 of pl_modes' frequency and every antiresonance within
 * 1.000001 of the clamped-beam zero, no point is singular, the base log grid is kept, sorted,
 * no duplicates. The same 3-point-per-decade base alone misses them by percent. */
static void refined_draws_peaks(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 16);
    pl_error e = {0};
    double lo = 1.0, hi = 2000.0, *f = NULL;
    int n = 0, nb = 12;
    assert_int_equal(pl_grid_refined(s, lo, hi, nb, PL_IN_TORQUE, PL_OUT_THETA, &f, &n, &e), PL_OK);
    assert_true(f[0] == lo && f[n - 1] == hi);
    for (int i = 1; i < n; i++) assert_true(f[i] > f[i - 1]);
    double base[12];
    assert_int_equal(pl_grid_log(lo, hi, nb, base, &e), PL_OK);
    for (int i = 0; i < nb; i++) {
        int found = 0;
        for (int j = 0; j < n; j++) found |= f[j] == base[i];
        assert_true(found);
    }
    double *re = malloc(sizeof(double) * n), *im = malloc(sizeof(double) * n);
    int *sg = malloc(sizeof(int) * n);
    assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_THETA, f, n, re, im, sg, &e), PL_OK);
    for (int i = 0; i < n; i++) assert_int_equal(sg[i], 0);
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, pl_system_ndof(s), 0, &mr, &e), PL_OK);
    pl_zero_result z;
    assert_int_equal(pl_zeros(s, PL_IN_TORQUE, PL_OUT_THETA, &z, &e), PL_OK);
    int peaks = 0, notches = 0;
    for (int k = 1; k < mr.count; k++) {
        double fp = mr.freq_hz[k];
        if (fp < lo || fp > hi) continue;
        int i = extremum_near(f, re, im, n, fp, 1);
        if (!(fabs(f[i] / fp - 1.0) <= 1.0000001e-6)) fail_msg("peak near %.9g Hz drawn at %.9g Hz", fp, f[i]);
        peaks++;
    }
    for (int k = 0; k < z.count; k++) {
        double fz = z.im[k] / (2 * PL_PI);
        if (z.im[k] <= 0.0 || fz < lo || fz > hi) continue;
        int i = extremum_near(f, re, im, n, fz, -1);
        if (!(fabs(f[i] / fz - 1.0) <= 1.0000001e-6)) fail_msg("notch near %.9g Hz drawn at %.9g Hz", fz, f[i]);
        notches++;
    }
    assert_int_equal(peaks, 16); /* the modes below 2 kHz */
    assert_int_equal(notches, 16);
    /* the base grid alone: its largest |G| near the first resonance is off by more than 1 % */
    double rb[12], ib[12];
    int sb[12];
    assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_THETA, base, nb, rb, ib, sb, &e), PL_OK);
    int i = extremum_near(base, rb, ib, nb, mr.freq_hz[1], 1);
    assert_true(i < 0 || fabs(base[i] / mr.freq_hz[1] - 1.0) > 1e-2);
    free(re);
    free(im);
    free(sg);
    pl_free(f);
    pl_zero_result_free(&z);
    pl_mode_result_free(&mr);
    pl_system_free(s);
}

/* Poles beyond the first 16 modes are found (the mode count grows past f_max), damped poles are
 * refined at their damped frequency im / (2 pi), and the full FEM's electrical poles (about
 * 1.8e9 Hz) are refined on the paper's range. */
static void refined_counts(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 16);
    pl_error e = {0};
    double *f = NULL;
    int n = 0;
    assert_int_equal(pl_grid_refined(s, 0.1, 1e5, 50, -1, -1, &f, &n, &e), PL_OK);
    assert_int_equal(n, 50 + 32 * 10); /* every elastic mode of the 33 coordinates is below 1e5 Hz */
    pl_free(f);
    s = pl_test_damped(s, 0.0, 0.05, 4);
    pl_pole_result pr;
    assert_int_equal(pl_poles(s, 3, PL_POLES_AUTO, &pr, &e), PL_OK);
    assert_int_equal(pl_grid_refined(s, 1.0, 100.0, 20, -1, -1, &f, &n, &e), PL_OK);
    for (int k = 2; k < pr.count; k += 2) {
        double fd = pr.im[k] / (2 * PL_PI), want = fd * (1 - 1e-6);
        assert_true(pr.im[k] > 0.0 && pr.re[k] < 0.0);
        int found = 0;
        for (int i = 0; i < n; i++) found |= f[i] == want;
        assert_true(found);
    }
    pl_free(f);
    pl_pole_result_free(&pr);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 4);
    assert_int_equal(pl_grid_refined(s, 0.1, 1e13, 100, -1, -1, &f, &n, &e), PL_OK);
    int electrical = 0;
    for (int i = 0; i < n; i++) electrical += f[i] > 1e9 && f[i] < 1e10;
    assert_true(electrical >= 30); /* three electrical modes, ten points each */
    pl_free(f);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(linear_and_log),      cmocka_unit_test(bad_input),
        cmocka_unit_test(refined_draws_peaks), cmocka_unit_test(refined_counts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
