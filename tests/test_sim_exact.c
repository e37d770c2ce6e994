/* The exact linear simulation (method PL_SIM_EXACT) against independent references: the
 * momentum balance of the free hub (rigid body, closed form), the modal closed form of a step
 * on the modes of pl_modes, and the integrators at rtol 1e-12 (ESDIRK) for every input kind,
 * damping and the linear controllers (continuous and sampled); and its refusals. */
#include "support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXR 4096

typedef struct rows {
    int n, nq;
    double t[MAXR], tip[MAXR], th[MAXR];
    double *m0;      /* row theta of M: H = m0 . q' (NULL: not kept) */
    double H[MAXR], P[MAXR];
} rows;

static int sink(const pl_sim_row *r, void *user)
{
    rows *R = user;
    if (R->n >= MAXR) return 1;
    R->t[R->n] = r->t;
    R->tip[R->n] = r->y[PL_OUT_TIP];
    R->th[R->n] = r->q[0];
    if (R->m0) {
        double h = 0.0, p = 0.0;
        for (int i = 0; i < R->nq; i++) h += R->m0[i] * r->qdot[i], p += R->m0[i] * r->q[i];
        R->H[R->n] = h;
        R->P[R->n] = p;
    }
    R->n++;
    return 0;
}

typedef struct run_spec {
    const char *sig[8]; /* per input, NULL: 0 */
    const char *ctrl;
    double sample_time, t_end, beta;
    int method;
} run_spec;

static pl_status run(pl_system *s, const run_spec *sp, rows *R, pl_sim_stats *st, pl_error *e)
{
    int nu = pl_system_ninputs(s);
    pl_signal *sg[8] = {0};
    for (int j = 0; j < nu; j++)
        if (sp->sig[j]) assert_int_equal(pl_signal_parse(sp->sig[j], &sg[j], e), PL_OK);
    pl_controller *k = NULL;
    if (sp->ctrl) assert_int_equal(pl_controller_parse(s, sp->ctrl, &k, e), PL_OK);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.inputs = (const pl_signal *const *)sg;
    o.linear = 1;
    o.t_end = sp->t_end > 0.0 ? sp->t_end : 0.5;
    o.method = (pl_sim_method)sp->method;
    o.rtol = 1e-12;
    o.ctrl = k;
    o.sample_time = sp->sample_time;
    R->n = 0;
    pl_status r = pl_simulate(s, &o, sink, R, st, e);
    for (int j = 0; j < nu; j++) pl_signal_free(sg[j]);
    pl_controller_free(k);
    return r;
}

static double peak_of(const rows *R)
{
    double p = 0.0;
    for (int i = 0; i < R->n; i++) p = fmax(p, fabs(R->tip[i]));
    return p;
}

/* exact against ESDIRK at rtol 1e-12: rows within tol of the peak, and the located peak */
static void against_integrator(pl_system *s, const run_spec *sp, double tol)
{
    static rows a, b;
    pl_sim_stats sa, sb;
    pl_error e = {0};
    run_spec x = *sp;
    x.method = PL_SIM_EXACT;
    assert_int_equal(run(s, &x, &a, &sa, &e), PL_OK);
    x.method = PL_SIM_ESDIRK;
    assert_int_equal(run(s, &x, &b, &sb, &e), PL_OK);
    assert_int_equal(a.n, b.n);
    double pk = peak_of(&b), d = 0.0;
    assert_true(pk > 0.0);
    for (int i = 0; i < a.n; i++) {
        assert_rel(a.t[i], b.t[i], 1e-14);
        d = fmax(d, fabs(a.tip[i] - b.tip[i]));
    }
    if (d > tol * pk) fail_msg("max |tip_exact - tip_esdirk| = %g > %g of the peak %g", d, tol, pk);
    assert_rel(sa.peak_tip, sb.peak_tip, tol);
    assert_rel(sa.peak_tip_time, sb.peak_tip_time, 1e-6);
    assert_rel(sa.first_extremum_tip, sb.first_extremum_tip, tol);
    assert_rel(sa.first_extremum_time, sb.first_extremum_time, 1e-6);
    assert_rel(sa.energy_final, sb.energy_final, 1e-8);
}

/* Free hub: K and D have a zero row theta, so the angular momentum H = m0 . q' obeys H' = tau
 * exactly: H = tau0 min(t, T) and m0 . q = tau0 t^2/2 (t <= T), tau0 T (t - T/2) after. */
static void test_rigid_momentum(void **state)
{
    (void)state;
    pl_model_kind kinds[2] = {PL_MODEL_FEM, PL_MODEL_AMM};
    for (int c = 0; c < 2; c++) {
        pl_system *s = pl_test_build(NULL, kinds[c], c == 0 ? 10 : 6);
        if (c == 0) s = pl_test_damped(s, 1e-4, 0.0, 0);
        int n = pl_system_ndof(s);
        double *M = calloc((size_t)n * (size_t)n, sizeof *M), *m0 = calloc((size_t)n, sizeof *m0);
        pl_error e = {0};
        assert_int_equal(pl_system_dense(s, 1000, M, NULL, NULL, NULL, NULL, &e), PL_OK);
        for (int i = 0; i < n; i++) m0[i] = M[(size_t)n * (size_t)i]; /* row theta (symmetric) */
        static rows R;
        R.m0 = m0;
        R.nq = n;
        run_spec sp = {.sig = {"pulse:0.1,0.1"}, .method = PL_SIM_EXACT, .t_end = 0.5};
        pl_sim_stats st;
        assert_int_equal(run(s, &sp, &R, &st, &e), PL_OK);
        assert_int_equal(R.n, 501);
        double tau0 = 0.1, T = 0.1;
        for (int i = 0; i < R.n; i++) {
            double t = R.t[i];
            double H = tau0 * fmin(t, T), P = t <= T ? 0.5 * tau0 * t * t : tau0 * T * (t - 0.5 * T);
            assert_rel_floor(R.H[i], H, 1e-11, tau0 * T);
            assert_rel_floor(R.P[i], P, 1e-11, tau0 * T * 0.5);
        }
        R.m0 = NULL;
        free(M);
        free(m0);
        pl_system_free(s);
    }
}

/* A torque step at t0 on the modes of pl_modes (M0-normalized, the rigid one first): the rigid
 * mode eta = f (t - t0)^2 / 2, a mode of w, zeta = beta w / 2 the damped step response
 * f / w^2 (1 - e^(-zeta w s) (cos wd s + zeta / sqrt(1 - zeta^2) sin wd s)). */
static void test_modal_closed_form(void **state)
{
    (void)state;
    double betas[2] = {0.0, 2e-4};
    for (int c = 0; c < 2; c++) {
        pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 5);
        if (betas[c] > 0.0) s = pl_test_damped(s, betas[c], 0.0, 0);
        int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
        pl_error e = {0};
        pl_mode_result mr;
        assert_int_equal(pl_modes(s, n, 1, &mr, &e), PL_OK);
        double *B = calloc((size_t)n * (size_t)nu, sizeof *B), *C = calloc((size_t)ny * (size_t)n, sizeof *C);
        assert_int_equal(pl_system_dense(s, 1000, NULL, NULL, NULL, B, C, &e), PL_OK);
        static rows R;
        R.m0 = NULL;
        double amp = 0.1, t0 = 0.05;
        run_spec sp = {.sig = {"step:0.1,0.05"}, .method = PL_SIM_EXACT, .t_end = 1.0};
        pl_sim_stats st;
        assert_int_equal(run(s, &sp, &R, &st, &e), PL_OK);
        double pk = peak_of(&R), dmax = 0.0;
        for (int i = 0; i < R.n; i++) {
            double ts = R.t[i] - t0, tip = 0.0;
            if (ts < 0.0) ts = 0.0;
            for (int m = 0; m < n; m++) {
                const double *ph = mr.shapes + (size_t)n * (size_t)m;
                double f = 0.0, ct = 0.0;
                for (int k = 0; k < n; k++) f += ph[k] * B[k] * amp, ct += C[PL_OUT_TIP + (size_t)ny * (size_t)k] * ph[k];
                double w = mr.omega_rad_s[m], eta;
                if (m == 0) eta = 0.5 * f * ts * ts;
                else {
                    double z = 0.5 * betas[c] * w, wd = w * sqrt(1.0 - z * z);
                    eta = f / (w * w) * (1.0 - exp(-z * w * ts) * (cos(wd * ts) + z / sqrt(1.0 - z * z) * sin(wd * ts)));
                }
                tip += ct * eta;
            }
            dmax = fmax(dmax, fabs(R.tip[i] - tip));
        }
        if (dmax > 1e-10 * pk) fail_msg("beta %g: max |tip - closed form| = %g of the peak %g", betas[c], dmax, pk);
        free(B);
        free(C);
        pl_mode_result_free(&mr);
        pl_system_free(s);
    }
}

/* The paper's pulse on the AMM, the reduced FEM (undamped, beta K, modal damping) and the full FEM */
static void test_pulse_against_esdirk(void **state)
{
    (void)state;
    run_spec sp = {.sig = {"pulse:0.1,0.1"}, .t_end = 0.6};
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 6);
    against_integrator(s, &sp, 1e-10);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_FEM, 6);
    against_integrator(s, &sp, 1e-10);
    s = pl_test_damped(s, 1e-4, 0.0, 0);
    against_integrator(s, &sp, 1e-10);
    s = pl_test_damped(s, 0.0, 0.02, 3); /* modal damping on 3 modes: classical */
    against_integrator(s, &sp, 1e-10);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 6); /* electrical modes near 1e10 rad/s */
    against_integrator(s, &sp, 1e-10);
    pl_system_free(s);
}

/* Sine (exact generator), chirp (Hermite sub-steps), table and step inputs on the voltages and
 * the tip force, all at once. */
static void test_inputs_against_esdirk(void **state)
{
    (void)state;
    char dir[256], path[300], spec[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/f.csv", dir);
    assert_int_equal(pl_test_write_file(path, "t_s,F_N\n0,0\n0.05,0.02\n0.12,-0.01\n0.2,0\n"), 0);
    snprintf(spec, sizeof spec, "table:%s", path);
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 5);
    int nu = pl_system_ninputs(s);
    run_spec sp = {.t_end = 0.4};
    sp.sig[0] = "sine:0.05,7,0.3";
    sp.sig[1] = "chirp:20,1,40,0.3";
    sp.sig[2] = "step:-10,0.1";
    sp.sig[nu - 1] = spec;
    against_integrator(s, &sp, 1e-9);
    run_spec ch = {.sig = {"chirp:0.1,1,60,0.3"}, .t_end = 0.4}; /* the chirp alone on the torque */
    against_integrator(s, &ch, 1e-9);
    pl_system_free(s);
    pl_test_rmdir(dir);
}

/* Continuous PD (the closed-loop matrix exponential), a zero-gain PD (the same path open loop:
 * it must equal the modal one), and the sampled PD (the exact discrete-time closed loop). */
static void test_controllers(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 5);
    run_spec sp = {.sig = {"pulse:0.1,0.1"}, .ctrl = "pd:2,0.5,0", .t_end = 0.5};
    against_integrator(s, &sp, 1e-9);
    sp.sample_time = 2e-3;
    against_integrator(s, &sp, 1e-9);
    sp.sample_time = 0.0;
    sp.ctrl = "pd:2,0.5,0.3"; /* a constant reference */
    against_integrator(s, &sp, 1e-9);

    static rows a, b;
    pl_sim_stats st;
    pl_error e = {0};
    run_spec z = {.sig = {"pulse:0.1,0.1"}, .ctrl = "pd:0,0,0", .t_end = 0.5, .method = PL_SIM_EXACT};
    assert_int_equal(run(s, &z, &a, &st, &e), PL_OK);
    z.ctrl = NULL;
    assert_int_equal(run(s, &z, &b, &st, &e), PL_OK);
    double pk = peak_of(&b);
    for (int i = 0; i < a.n; i++) assert_rel_floor(a.tip[i], b.tip[i], 1e-10, pk);
    pl_system_free(s);
}

static void test_refusals(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.method = PL_SIM_EXACT;
    pl_error e = {0};
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "linearized"));
    o.linear = 1;
    pl_sim *sim = NULL;
    assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_E_INVALID);
    assert_null(sim);
    assert_non_null(strstr(e.message, "pl_simulate only"));
    double lo[8], hi[8];
    for (int j = 0; j < 8; j++) lo[j] = -INFINITY, hi[j] = INFINITY;
    lo[0] = -1.0;
    o.u_min = lo, o.u_max = hi;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "saturation"));
    lo[0] = -INFINITY; /* no finite limit: accepted */
    pl_sim_stats st;
    o.t_end = 0.01;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, &st, &e), PL_OK);
    assert_true(st.t_reached == 0.01);
    pl_system_free(s);

    char out[4096], err[4096];
    assert_int_equal(pl_test_cli("simulate --method exact --t-end 0.01", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "exact"));
    assert_null(strchr(err, '\n') ? strchr(strchr(err, '\n') + 1, '\n') : NULL); /* one line */
    assert_int_equal(out[0], '\0');
    assert_int_equal(pl_test_cli("simulate --linear --method exact --t-end 0.01", out, sizeof out, err, sizeof err), 0);
    assert_non_null(strstr(out, "t_s,"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rigid_momentum),   cmocka_unit_test(test_modal_closed_form),
        cmocka_unit_test(test_pulse_against_esdirk), cmocka_unit_test(test_inputs_against_esdirk),
        cmocka_unit_test(test_controllers),      cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
