/* The generalized-alpha integrator (method PL_SIM_GENALPHA) against independent references:
 * second order against the exact linear solution (PL_SIM_EXACT), the eigenvalues of its one-step
 * amplification matrix against Chung and Hulbert's at infinite frequency (-rho_inf, the rigid
 * mode's 1, 1 and (1 - 2 rho)/(2 - rho)), the nonlinear model, the full FEM, a prescribed hub
 * motion and closed loops against ESDIRK at rtol 1e-12, the energy of a free vibration, and the
 * refusals. */
#include "support.h"

#include "sim.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXR 2048

typedef struct rows {
    int n;
    double t[MAXR], tip[MAXR], th[MAXR];
} rows;

static int sink(const pl_sim_row *r, void *user)
{
    rows *R = user;
    if (R->n >= MAXR) return 1;
    R->t[R->n] = r->t;
    R->tip[R->n] = r->y[PL_OUT_TIP];
    R->th[R->n] = r->q[0];
    R->n++;
    return 0;
}

typedef struct spec {
    const char *torque, *ctrl, *hub;
    double t_end, rtol, rho, sample_time, dt_out;
    int method, linear;
    const double *q0, *qd0;
} spec;

static pl_status run(const pl_system *s, const spec *sp, rows *R, pl_sim_stats *st, pl_error *e)
{
    pl_signal *sg[8] = {0};
    if (sp->torque) assert_int_equal(pl_signal_parse(sp->torque, &sg[0], e), PL_OK);
    pl_controller *k = NULL;
    if (sp->ctrl) assert_int_equal(pl_controller_parse(s, sp->ctrl, &k, e), PL_OK);
    pl_hub_motion *hm = NULL;
    if (sp->hub) assert_int_equal(pl_hub_motion_parse(sp->hub, &hm, e), PL_OK);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.inputs = (const pl_signal *const *)sg;
    o.linear = sp->linear;
    o.t_end = sp->t_end;
    o.dt_out = sp->dt_out > 0.0 ? sp->dt_out : 1e-3;
    o.method = (pl_sim_method)sp->method;
    o.rtol = sp->rtol;
    if (sp->method == PL_SIM_GENALPHA) o.rho_inf = sp->rho;
    o.ctrl = k;
    o.sample_time = sp->sample_time;
    o.hub_motion = hm;
    o.q0 = sp->q0;
    o.qdot0 = sp->qd0;
    R->n = 0;
    pl_status r = pl_simulate(s, &o, sink, R, st, e);
    pl_signal_free(sg[0]);
    pl_controller_free(k);
    pl_hub_motion_free(hm);
    return r;
}

static double peak_of(const rows *R)
{
    double p = 0.0;
    for (int i = 0; i < R->n; i++) p = fmax(p, fabs(R->tip[i]));
    return p;
}

/* max over the rows of |tip_a - tip_b| and |theta_a - theta_b| */
static void row_errors(const rows *a, const rows *b, double *dtip, double *dth)
{
    assert_int_equal(a->n, b->n);
    *dtip = *dth = 0.0;
    for (int i = 0; i < a->n; i++) {
        assert_rel(a->t[i], b->t[i], 1e-14);
        *dtip = fmax(*dtip, fabs(a->tip[i] - b->tip[i]));
        *dth = fmax(*dth, fabs(a->th[i] - b->th[i]));
    }
}

/* genalpha at rtol against a reference method at rtol 1e-12: every row's tip within tol of the
 * peak, theta within tol_th (rad), and the located peak */
static void against(const pl_system *s, spec sp, int ref_method, double tol, double tol_th)
{
    static rows a, b;
    pl_sim_stats sa, sb;
    pl_error e = {0};
    pl_status st = run(s, &sp, &a, &sa, &e);
    if (st) fail_msg("genalpha: %s", e.message);
    spec r = sp;
    r.method = ref_method;
    r.rtol = ref_method == PL_SIM_ESDIRK && s->opt.kind == PL_MODEL_FEM_FULL ? 1e-10 : 1e-12; /* ESDIRK stalls below */
    st = run(s, &r, &b, &sb, &e);
    if (st) fail_msg("reference: %s", e.message);
    double pk = peak_of(&b), dtip, dth;
    assert_true(pk > 0.0);
    row_errors(&a, &b, &dtip, &dth);
    if (dtip > tol * pk || dth > tol_th)
        fail_msg("rtol %g rho %g: max |tip - ref| = %g (allowed %g of the peak %g), |theta - ref| = %g (allowed %g)",
                 sp.rtol, sp.rho, dtip, tol, pk, dth, tol_th);
    assert_rel(sa.peak_tip, sb.peak_tip, tol);
    assert_true(sa.steps > 0 && sa.rhs_evals >= sa.steps);
}

/* Fixed steps h on the linearized AMM (3 modes, the paper's pulse): the error against the exact
 * solution falls by 4 when h halves (second order), for rho_inf 0.9, 0.5 and 0 (at 1 it is the
 * trapezoidal rule). */
static void test_second_order(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    static rows ex;
    pl_sim_stats st;
    pl_error e = {0};
    spec sp = {.torque = "pulse:0.1,0.1", .t_end = 0.3, .rtol = 1e-12, .method = PL_SIM_EXACT, .linear = 1,
               .dt_out = 0.01};
    assert_int_equal(run(s, &sp, &ex, &st, &e), PL_OK);
    double pk = peak_of(&ex);
    const double rhos[3] = {0.9, 0.5, 0.0};
    for (int c = 0; c < 3; c++) {
        double err[3];
        for (int k = 0; k < 3; k++) {
            double h = 4e-4 / (double)(1 << k);
            pl_signal *tau = NULL;
            assert_int_equal(pl_signal_parse("pulse:0.1,0.1", &tau, &e), PL_OK);
            const pl_signal *sig[8] = {tau};
            pl_sim_options o;
            pl_sim_options_default(&o);
            o.method = PL_SIM_GENALPHA;
            o.rho_inf = rhos[c];
            o.linear = 1;
            o.inputs = sig;
            pl_sim *sim = NULL;
            assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
            assert_int_equal(pl_sim_ga_fix_step(sim, h, &e), PL_OK);
            double d = 0.0;
            for (int i = 1; i < ex.n; i++) {
                pl_status r = pl_sim_advance(sim, ex.t[i], &e);
                if (r) fail_msg("h %g: %s", h, e.message);
                d = fmax(d, fabs(pl_sim_outputs(sim)[PL_OUT_TIP] - ex.tip[i]));
            }
            pl_sim_stats ss;
            pl_sim_get_stats(sim, &ss);
            assert_true(ss.steps >= (long)(0.3 / h) - 1 && ss.steps <= (long)(0.3 / h) + 40); /* fixed h (+ stops) */
            err[k] = d / pk;
            pl_sim_free(sim);
            pl_signal_free(tau);
        }
        double o1 = log2(err[0] / err[1]), o2 = log2(err[1] / err[2]);
        if (!(o1 > 1.8 && o1 < 2.3 && o2 > 1.8 && o2 < 2.3) || err[2] > 1e-3)
            fail_msg("rho %g: errors %g %g %g of the peak, orders %.3f %.3f (expected 2)", rhos[c], err[0], err[1],
                     err[2], o1, o2);
    }
    pl_system_free(s);
}

static int cmp_abs(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The one-step map of (q, h v, h^2 a) on the linearized undamped AMM with one mode (hub and
 * one elastic coordinate) at h omega = 1e5: its six eigenvalues are the rigid mode's 1, 1 (the
 * angle and the rate) and (1 - 2 rho)/(2 - rho) (its pseudo-acceleration, -am/(1 - am)), and the
 * elastic mode's three, which tend to -rho_inf at infinite frequency (within 2e-4 at 1e5). Loose
 * tolerances: the Newton iteration stops at 1e-5 of the state, the band solve at h omega = 1e5
 * being accurate to about 1e-6 only. */
static void test_spectral_radius(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 1);
    pl_error e = {0};
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 2, 1, &mr, &e), PL_OK);
    double w = mr.omega_rad_s[1];
    pl_mode_result_free(&mr);
    assert_true(w > 1.0);
    double h = 1e5 / w;
    const double rhos[5] = {0.0, 0.3, 0.5, 0.9, 1.0};
    for (int c = 0; c < 5; c++) {
        double rho = rhos[c];
        pl_sim_options o;
        pl_sim_options_default(&o);
        o.method = PL_SIM_GENALPHA;
        o.rho_inf = rho;
        o.linear = 1;
        o.rtol = 1e-3;
        o.atol = 1.0;
        pl_sim *sim = NULL;
        assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
        double A[36], x0[4], a0[2], x1[4], a1[2];
        const double sc[6] = {1.0, 1.0, h, h, h * h, h * h}; /* (q, h v, h^2 a) */
        for (int k = 0; k < 6; k++) {
            memset(x0, 0, sizeof x0);
            memset(a0, 0, sizeof a0);
            if (k < 4) x0[k] = 1.0 / sc[k];
            else a0[k - 4] = 1.0 / sc[k];
            pl_status r = pl_sim_ga_probe(sim, h, x0, a0, x1, a1, &e);
            if (r) fail_msg("probe: %s", e.message);
            for (int i = 0; i < 4; i++) A[i + 6 * k] = x1[i] * sc[i];
            for (int i = 0; i < 2; i++) A[4 + i + 6 * k] = a1[i] * sc[4 + i];
        }
        double wr[6], wi[6];
        assert_int_equal(LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', 6, A, 6, wr, wi, NULL, 1, NULL, 1), 0);
        double rs = (1.0 - 2.0 * rho) / (2.0 - rho), rest[6];
        int n_one = 0, n_rs = 0, n = 0;
        for (int i = 0; i < 6; i++) {
            double mod = hypot(wr[i], wi[i]);
            if (hypot(wr[i] - 1.0, wi[i]) < 1e-6 && n_one < 2) n_one++;
            else if (hypot(wr[i] - rs, wi[i]) < 1e-6 && n_rs < 1) n_rs++;
            else rest[n++] = mod;
        }
        if (n_one != 2 || n_rs != 1)
            fail_msg("rho %g: the rigid mode's eigenvalues 1, 1, %g not found (%d, %d)", rho, rs, n_one, n_rs);
        qsort(rest, 3, sizeof(double), cmp_abs);
        for (int i = 0; i < 3; i++)
            if (fabs(rest[i] - rho) > 1e-3)
                fail_msg("rho %g: elastic eigenvalue modulus %.6f (expected rho_inf)", rho, rest[i]);
        pl_sim_free(sim);
    }
    pl_system_free(s);
}

/* The nonlinear model (a hub turn of 10 rad with its centripetal terms) on the AMM and the
 * reduced FEM, and the paper's pulse, against ESDIRK at rtol 1e-12. */
static void test_nonlinear(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 6);
    spec sp = {.torque = "pulse:1,0.5", .t_end = 1.0, .rtol = 1e-10, .rho = 0.9, .method = PL_SIM_GENALPHA};
    against(s, sp, PL_SIM_ESDIRK, 2e-6, 1e-6);
    sp.rtol = 1e-8;
    against(s, sp, PL_SIM_ESDIRK, 1e-4, 1e-4);
    sp.torque = "pulse:0.1,0.1";
    sp.rtol = 1e-10;
    sp.rho = 0.5;
    against(s, sp, PL_SIM_ESDIRK, 2e-6, 1e-6);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_FEM, 8);
    s = pl_test_damped(s, 1e-4, 0.0, 0);
    sp.rho = 0.9;
    sp.t_end = 0.4;
    against(s, sp, PL_SIM_ESDIRK, 2e-6, 1e-6);
    pl_system_free(s);
}

/* The full FEM (its electrical coordinates, modes near 1e10 rad/s), a prescribed spin-up and
 * the linearized model against the exact solution. */
static void test_models_and_motion(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_FEM_FULL, 4);
    spec sp = {.torque = "pulse:0.1,0.1", .t_end = 0.4, .rtol = 1e-10, .rho = 0.9, .method = PL_SIM_GENALPHA,
               .linear = 1};
    against(s, sp, PL_SIM_EXACT, 2e-6, 1e-6);
    sp.linear = 0;
    sp.rtol = 1e-8;
    against(s, sp, PL_SIM_ESDIRK, 1e-4, 1e-4);
    pl_system_free(s);
    s = pl_test_build(NULL, PL_MODEL_AMM, 6);
    spec hm = {.hub = "spinup:2,0.5", .t_end = 0.8, .rtol = 1e-10, .rho = 0.9, .method = PL_SIM_GENALPHA};
    against(s, hm, PL_SIM_ESDIRK, 2e-6, 1e-6);
    spec lin = {.torque = "pulse:0.1,0.1", .t_end = 0.6, .rtol = 1e-10, .rho = 0.9, .method = PL_SIM_GENALPHA,
                .linear = 1};
    against(s, lin, PL_SIM_EXACT, 2e-6, 1e-6);
    pl_system_free(s);
}

/* Closed loops: a continuous PD (inside the Newton matrix), the same sampled, and a continuous
 * LTI controller with a state (a filtered PD) against ESDIRK at rtol 1e-12. */
static void test_closed_loop(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 5);
    spec sp = {.ctrl = "pd:5,1,0.3", .t_end = 0.6, .rtol = 1e-10, .rho = 0.9, .method = PL_SIM_GENALPHA};
    against(s, sp, PL_SIM_ESDIRK, 2e-6, 1e-6);
    sp.sample_time = 1e-3;
    against(s, sp, PL_SIM_ESDIRK, 2e-6, 1e-6);

    /* u = -(kp theta + kd xc'), xc' = a (theta - xc): a lag of the angle, a derivative through it */
    double a = 200.0, kp = 5.0, kd = 1.0;
    double Ac = -a, Bc = a, Cc = kd * a, Dc = -kp - kd * a;
    const char *in[1] = {"theta"}, *out[1] = {"tau"};
    pl_controller *k = NULL;
    pl_error e = {0};
    assert_int_equal(pl_controller_lti(s, 1, 1, 1, &Ac, &Bc, &Cc, &Dc, 0.0, in, out, NULL, &k, &e), PL_OK);
    static rows ra, rb;
    pl_sim_stats sa, sb;
    for (int m = 0; m < 2; m++) {
        pl_signal *tau = NULL;
        assert_int_equal(pl_signal_parse("pulse:0.1,0.1", &tau, &e), PL_OK);
        const pl_signal *sig[8] = {tau};
        pl_sim_options o;
        pl_sim_options_default(&o);
        o.method = m ? PL_SIM_ESDIRK : PL_SIM_GENALPHA;
        o.rtol = m ? 1e-12 : 1e-10;
        o.t_end = 0.6;
        o.inputs = sig;
        o.ctrl = k;
        rows *R = m ? &rb : &ra;
        R->n = 0;
        pl_status r = pl_simulate(s, &o, sink, R, m ? &sb : &sa, &e);
        if (r) fail_msg("lti: %s", e.message);
        pl_signal_free(tau);
    }
    double dtip, dth, pk = peak_of(&rb);
    row_errors(&ra, &rb, &dtip, &dth);
    if (dtip > 2e-6 * pk || dth > 1e-6) fail_msg("lti: |tip - ref| = %g of %g, |theta - ref| = %g", dtip, pk, dth);
    pl_controller_free(k);
    pl_system_free(s);
}

/* 1/2 q'^T M q' + 1/2 q^T K q of the stepping state (M, K n x n) */
static double quad_energy(const pl_sim *sim, int n, const double *M, const double *K)
{
    const double *q = pl_sim_q(sim), *qd = pl_sim_qdot(sim);
    double en = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            size_t ij = (size_t)i + (size_t)n * (size_t)j;
            en += 0.5 * (qd[i] * M[ij] * qd[j] + q[i] * K[ij] * q[j]);
        }
    return en;
}

/* A free vibration of the undamped linearized AMM (first mode, hub turning), read at the stops of
 * pl_sim_advance (step ends, not interpolated): at rho_inf = 1 the method is the trapezoidal
 * rule, which keeps the energy 1/2 q'^T M q' + 1/2 q^T K q of a linear system exactly (whatever
 * the steps); below 1 the resolved motion loses a little of it, more at a smaller rho_inf (from
 * step to step it may rise, by up to 2e-7 here: the method's own decaying quantity includes the
 * pseudo-accelerations). */
static void test_energy(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    int n = pl_system_ndof(s);
    pl_error e = {0};
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 3, 1, &mr, &e), PL_OK);
    double q0[8] = {0}, qd0[8] = {0};
    for (int i = 0; i < n; i++) q0[i] = 1e-2 * mr.shapes[(size_t)n + (size_t)i];
    qd0[0] = 0.5;
    pl_mode_result_free(&mr);
    double *M = calloc((size_t)(n * n), sizeof *M), *K = calloc((size_t)(n * n), sizeof *K);
    assert_int_equal(pl_system_dense(s, 100, M, NULL, K, NULL, NULL, &e), PL_OK);
    const double rhos[3] = {1.0, 0.9, 0.6};
    double loss[3];
    for (int c = 0; c < 3; c++) {
        pl_sim_options o;
        pl_sim_options_default(&o);
        o.method = PL_SIM_GENALPHA;
        o.rho_inf = rhos[c];
        o.linear = 1;
        o.q0 = q0;
        o.qdot0 = qd0;
        pl_sim *sim = NULL;
        assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
        double e0 = quad_energy(sim, n, M, K), en = e0;
        assert_true(e0 > 0.0);
        for (int k = 1; k <= 100; k++) {
            assert_int_equal(pl_sim_advance(sim, 0.01 * k, &e), PL_OK);
            en = quad_energy(sim, n, M, K);
            if (c == 0 && fabs(en - e0) > 1e-12 * e0)
                fail_msg("rho 1: energy %.15g -> %.15g at t = %g s", e0, en, 0.01 * k);
            if (en > e0 * (1.0 + 1e-6))
                fail_msg("rho %g: energy %.15g above the initial %.15g at t = %g s", rhos[c], en, e0, 0.01 * k);
        }
        loss[c] = 1.0 - en / e0;
        pl_sim_free(sim);
    }
    if (!(loss[1] > 0.0 && loss[2] > loss[1] && loss[2] < 1e-4))
        fail_msg("energy lost in 1 s: %g (rho 0.9), %g (rho 0.6); expected 0 < the first < the second < 1e-4",
                 loss[1], loss[2]);
    free(M);
    free(K);
    pl_system_free(s);
}

static void test_refusals(void **state)
{
    (void)state;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 3);
    pl_sim_options o;
    pl_sim_options_default(&o);
    assert_true(o.rho_inf == 0.9);
    o.method = PL_SIM_GENALPHA;
    o.t_end = 0.01;
    pl_error e = {0};
    const double bad[3] = {-0.1, 1.5, NAN};
    for (int i = 0; i < 3; i++) {
        o.rho_inf = bad[i];
        assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
        assert_non_null(strstr(e.message, "rho_inf"));
        assert_null(strchr(e.message, '\n'));
    }
    o.rho_inf = 0.0; /* valid */
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_OK);
    o.max_order = 2;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "genalpha"));
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_second_order), cmocka_unit_test(test_spectral_radius),
        cmocka_unit_test(test_nonlinear),    cmocka_unit_test(test_models_and_motion),
        cmocka_unit_test(test_closed_loop),  cmocka_unit_test(test_energy),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
