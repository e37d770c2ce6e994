/* Numerical failures are errors, never silent. Each test forces one failure
 * and checks its status and that the message says what failed and where (row, time, frequency,
 * bracket). Regression tests for inputs that produced a wrong number are at the end. */
#include "support.h"
#include "input_signal.h" /* src/signal.h was renamed: it shadowed <signal.h> */
#include "system.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The time "t = T s" quoted in a message (-1 if none). */
static double message_time(const char *msg)
{
    const char *at = strstr(msg, "t = ");
    return at ? strtod(at + 4, NULL) : -1.0;
}

/* ---- singular matrices ---- */

static void singular_band_factor(void **state)
{
    (void)state;
    /* S = 0 M + 0 K on the dynamic rows is the zero matrix: dgbtrf meets a zero pivot at once */
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 3; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 4);
        pl_bandlu lu = {0};
        pl_error e = {0};
        assert_int_equal(pl_sys_factor(s, &lu, 0.0, 0.0, 0.0, 0.0, NULL, &e), PL_E_NUMERIC);
        assert_int_equal(e.status, PL_E_NUMERIC);
        assert_non_null(strstr(e.message, "singular"));
        int row = 0, n = 0;
        const char *at = strstr(e.message, "row ");
        assert_non_null(at);
        assert_int_equal(sscanf(at, "row %d of %d", &row, &n), 2);
        assert_int_equal(n, s->nz); /* the order of the band */
        assert_true(row >= 1 && row <= n);
        /* the same system factors once it is regular again: M alone (alpha = 1) */
        assert_int_equal(pl_sys_factor(s, &lu, 1.0, 0.0, 0.0, 0.0, NULL, &e), PL_OK);
        pl_bandlu_free(&lu);
        pl_system_free(s);
    }
    /* AMM: the stiffness has an exact zero row for theta (free hub), so K alone is singular at
     * the hub row */
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    pl_bandlu lu = {0};
    pl_error e = {0};
    assert_int_equal(pl_sys_factor(s, &lu, 0.0, 0.0, 1.0, 0.0, NULL, &e), PL_E_NUMERIC);
    int row = 0, n = 0;
    assert_int_equal(sscanf(strstr(e.message, "row "), "row %d of %d", &row, &n), 2);
    assert_int_equal(row, s->hub + 1); /* LAPACK's 1-based pivot index is the hub row */
    pl_bandlu_free(&lu);
    pl_system_free(s);
}

static void singular_complex_band_factor(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 3);
    pl_zbandlu lu = {0};
    pl_error e = {0};
    assert_int_equal(pl_sys_zfactor(s, &lu, 0.0, 0.0, 0.0, NULL, &e), PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "singular matrix: zero pivot at row"));
    pl_zbandlu_free(&lu);
    pl_system_free(s);
}

/* ---- frequency response at an undamped resonance ---- */

static void freqresp_at_resonance(void **state)
{
    (void)state;
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 3; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 4);
        pl_mode_result r;
        pl_error e = {0};
        assert_int_equal(pl_modes(s, 3, 0, &r, &e), PL_OK);
        assert_true(r.freq_hz[0] == 0.0);
        /* 0 Hz (the free hub's rigid mode), the first two elastic natural frequencies exactly,
         * and two ordinary frequencies between them */
        double f[5] = {0.0, r.freq_hz[1], 0.5 * (r.freq_hz[1] + r.freq_hz[2]), r.freq_hz[2], 1.0};
        double re[5], im[5];
        int sing[5] = {-1, -1, -1, -1, -1};
        pl_status st = pl_freqresp(s, PL_IN_TORQUE, PL_OUT_TIP, f, 5, re, im, sing, &e);
        assert_int_equal(st, PL_OK);
        /* at a resonance: flagged singular with NaN, or (when rounding leaves the matrix
         * barely regular) a truthful value: finite and at least 1e6 times the response between
         * the resonances; never an ordinary-looking number */
        double mid = hypot(re[2], im[2]);
        assert_true(sing[2] == 0 && isfinite(mid) && mid > 0.0);
        assert_true(sing[4] == 0 && isfinite(re[4]) && isfinite(im[4]));
        int flagged = 0;
        for (int i = 0; i < 4; i++) {
            if (i == 2) continue;
            assert_true(sing[i] == 0 || sing[i] == 1);
            if (sing[i]) {
                flagged++;
                assert_true(isnan(re[i]) && isnan(im[i]));
            } else {
                double g = hypot(re[i], im[i]);
                if (!(isfinite(g) && g > 1e6 * mid))
                    print_error("model %d, f = %.17g Hz: |G| = %.6g, between resonances %.6g\n", m, f[i], g,
                                mid);
                assert_true(isfinite(g) && g > 1e6 * mid);
            }
        }
        print_message("model %d: %d of 3 resonance points flagged singular, the others huge\n", m, flagged);
        pl_mode_result_free(&r);
        pl_system_free(s);
    }
}

/* ---- integrator failures ---- */

static void integrator_too_much_work(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 4);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("pulse:1,0.01", &tau, &e), PL_OK);
    const pl_signal *in[8] = {tau};
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 0.05;
    o.inputs = in;
    o.max_steps = 1; /* one step per output interval cannot reach the first row */
    pl_sim_stats stats;
    pl_status st = pl_simulate(s, &o, NULL, NULL, &stats, &e);
    assert_int_equal(st, PL_E_SOLVER);
    assert_int_equal(e.status, PL_E_SOLVER);
    double t = message_time(e.message);
    assert_true(t > 0.0 && t < o.dt_out); /* where it stopped: inside the first interval */
    assert_non_null(strstr(e.message, "TOO_MUCH_WORK")); /* ARK_ or CV_, by the integrator */
    pl_signal_free(tau);
    pl_system_free(s);
}

static void diverging_open_loop(void **state)
{
    (void)state;
    /* h12 = 12 times the critical coupling: EI* < 0 (stability case 2), the open loop diverges */
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    p.h12 = 12.0 * d.h12_critical;
    pl_params_derive(&p, &d);
    assert_int_equal(d.stability_case, 2);
    pl_system *s = pl_test_build(&p, PL_MODEL_FEM, 8);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("pulse:0.1,0.01", &tau, &e), PL_OK);
    const pl_signal *in[8] = {tau};
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.inputs = in;
    pl_sim_stats stats;
    pl_status st = pl_simulate(s, &o, NULL, NULL, &stats, &e);
    /* a failure with the time, never a "successful" run to t_end */
    assert_true(st == PL_E_SOLVER || st == PL_E_NUMERIC);
    assert_int_equal(e.status, st);
    double t = message_time(e.message);
    assert_true(t >= 0.0 && t < o.t_end);
    assert_true(stats.t_reached <= t);
    pl_signal_free(tau);
    pl_system_free(s);

    /* just above critical (1.05x) the divergence is slow: the run stops when |w(L)| passes
     * max_tip, naming the tip deflection and the time */
    pl_params_default(&p);
    pl_params_derive(&p, &d);
    p.h12 = 1.05 * d.h12_critical;
    s = pl_test_build(&p, PL_MODEL_FEM, 8);
    assert_int_equal(pl_signal_parse("pulse:0.1,0.01", &tau, &e), PL_OK);
    in[0] = tau;
    o.max_tip = 0.05; /* m */
    st = pl_simulate(s, &o, NULL, NULL, &stats, &e);
    assert_true(st == PL_E_SOLVER || st == PL_E_NUMERIC);
    t = message_time(e.message);
    assert_true(t > 0.0 && t <= o.t_end);
    if (strstr(e.message, "diverged")) {
        /* the stop is at the first output row past the limit */
        assert_true(fabs(stats.peak_tip) > o.max_tip);
        assert_rel(stats.t_reached, t, 1e-8);
    }
    pl_signal_free(tau);
    pl_system_free(s);
}

static int nan_controller(double t, const double *q, const double *qdot, const double *y,
                          double *u, void *user)
{
    (void)q, (void)qdot, (void)y, (void)user;
    u[PL_IN_TORQUE] = t >= 0.005 ? NAN : 0.0; /* a controller that breaks at 5 ms */
    return 0;
}

static void nan_in_the_state(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM, 4);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 0.02;
    o.controller = nan_controller;
    pl_sim_stats stats;
    pl_error e = {0};
    pl_status st = pl_simulate(s, &o, NULL, NULL, &stats, &e);
    assert_true(st == PL_E_NUMERIC || st == PL_E_SOLVER);
    double t = message_time(e.message);
    /* the failure is placed at the time the NaN appeared, not later */
    assert_true(t >= 0.005 - 1e-9 && t < 0.006);
    assert_true(stats.t_reached < 0.005 + 1e-9);
    pl_system_free(s);
}

/* ---- root finders ---- */

static void root_finder_bracket(void **state)
{
    (void)state;
    /* a huge tip mass squeezes root i of eq. 46 against the clamped-pinned root below it: the
     * bracket scan must either resolve it (roots increasing, inside their brackets) or refuse,
     * naming the bracket; never return an unchecked number */
    double v[5];
    pl_error e = {0};
    pl_status st = pl_amm_roots(1e30, 5, v, &e);
    if (st == PL_OK) {
        for (int i = 1; i < 5; i++) assert_true(v[i] > v[i - 1]);
        for (int i = 0; i < 5; i++) assert_true(v[i] > 0.0 && v[i] <= (i + 1) * PL_PI);
    } else {
        assert_int_equal(st, PL_E_NUMERIC);
        assert_non_null(strstr(e.message, "bracket"));
        assert_non_null(strstr(e.message, "mass ratio"));
    }
    /* the exact PDE's degenerate case (EI* = 0, stability case 3) is refused with the reason */
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    p.h12 = d.h12_critical;
    pl_params_derive(&p, &d);
    if (d.stability_case == 3) {
        double om[4];
        assert_int_equal(pl_pde_frequencies(&p, 4, om, &e), PL_E_INVALID);
        assert_non_null(strstr(e.message, "case 3"));
    }
}

static void modes_degenerate_stiffness(void **state)
{
    (void)state;
    /* at the critical coupling K_red has a null space beyond the rigid mode: the modes refuse
     * with where the shift-invert factor broke down, or return eigenvalues ~ 0 */
    pl_params p;
    pl_params_default(&p);
    pl_derived d;
    pl_params_derive(&p, &d);
    p.h12 = d.h12_critical;
    pl_system *s = pl_test_build(&p, PL_MODEL_FEM, 4);
    pl_mode_result r;
    pl_error e = {0};
    pl_status st = pl_modes(s, 3, 0, &r, &e);
    if (st == PL_OK) {
        for (int i = 0; i < r.count; i++) assert_true(isfinite(r.freq_hz[i]));
        pl_mode_result_free(&r);
    } else {
        assert_int_equal(st, PL_E_NUMERIC);
        assert_true(e.message[0] != '\0');
        assert_non_null(strstr(e.message, "modes"));
    }
    pl_system_free(s);
}

/* ---- regression tests: inputs that gave a wrong number ---- */

/* tests/fuzz/corpus/fuzz_table/huge_values: a table whose values differ by more than DBL_MAX
 * interpolated as v0 + a (v1 - v0) gave v1 - v0 = inf and 0 * inf = NaN at the first knot. */
static void table_extreme_values_interpolate(void **state)
{
    (void)state;
    const char *text = "0,-1e308\n1,1e308\n";
    pl_signal *sig = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_table_from_text("t.csv", text, strlen(text), &sig, &e), PL_OK);
    assert_true(pl_signal_eval(sig, 0.0) == -1e308);
    assert_true(pl_signal_eval(sig, 1.0) == 1e308);
    double mid = pl_signal_eval(sig, 0.5);
    assert_true(isfinite(mid));
    assert_true(fabs(mid) <= 1e300); /* the midpoint of -1e308 and 1e308 is 0 */
    assert_rel_floor(pl_signal_eval(sig, 0.75), 0.5e308, 1e-12, 1.0);
    pl_signal_free(sig);
}

/* pl_amm_roots(ratio, n) for a tiny positive tip mass ratio: the roots are the clamped-free
 * ones to rounding (cos v cosh v = -1: 1.8751040687119611, 4.6940911329741746, ...), not an
 * error "0 sign changes in bracket 1". A payload of 1e-18 kg on Table 1's beam is such a case. */
static void amm_tiny_tip_mass(void **state)
{
    (void)state;
    double cf[4], v[4];
    pl_error e = {0};
    assert_int_equal(pl_amm_roots(0.0, 4, cf, &e), PL_OK);
    assert_rel(cf[0], 1.8751040687119611, 1e-13);
    assert_rel(cf[1], 4.6940911329741746, 1e-13);
    double ratios[3] = {1e-300, 1e-20, 1e-16};
    for (int k = 0; k < 3; k++) {
        pl_status st = pl_amm_roots(ratios[k], 4, v, &e);
        if (st) print_error("mass ratio %g: %s\n", ratios[k], e.message);
        assert_int_equal(st, PL_OK);
        for (int i = 0; i < 4; i++) assert_rel(v[i], cf[i], 1e-10);
    }
    pl_params p;
    pl_params_default(&p);
    p.tip_mass = 1e-18; /* kg */
    pl_system *s = pl_test_build(&p, PL_MODEL_AMM, 4);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(singular_band_factor),
        cmocka_unit_test(singular_complex_band_factor),
        cmocka_unit_test(freqresp_at_resonance),
        cmocka_unit_test(integrator_too_much_work),
        cmocka_unit_test(diverging_open_loop),
        cmocka_unit_test(nan_in_the_state),
        cmocka_unit_test(root_finder_bracket),
        cmocka_unit_test(modes_degenerate_stiffness),
        cmocka_unit_test(table_extreme_values_interpolate),
        cmocka_unit_test(amm_tiny_tip_mass),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
