/* Time simulation: linear limit against the modal solution, energy balance, full vs reduced FEM,
 * AMM vs FEM, divergence, closed loop, damping, the static shape, the CLI, the tolerances, and
 * the stepping API (against pl_simulate, reset, held inputs; threads: test_threads.c). */
#define _POSIX_C_SOURCE 200809L
#include "support.h"
#include "controller.h"

#include <cjson/cJSON.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Rows kept in memory: t, theta, omega, tip, tip rate, energy. */
typedef struct series {
    int n, cap, nq;
    double last_q[64], last_qd[64]; /* the last row's state (nq <= 64) */
    double *t, *theta, *omega, *tip, *rate, *energy;
    int all_finite;
} series;

static int keep(const pl_sim_row *r, void *user)
{
    series *s = user;
    if (s->n == s->cap) {
        s->cap = s->cap ? 2 * s->cap : 4096;
        double **a[] = {&s->t, &s->theta, &s->omega, &s->tip, &s->rate, &s->energy};
        for (int i = 0; i < 6; i++) *a[i] = realloc(*a[i], sizeof(double) * (size_t)s->cap);
    }
    s->t[s->n] = r->t;
    s->theta[s->n] = r->q[0];
    s->omega[s->n] = r->qdot[0];
    s->tip[s->n] = r->y[PL_OUT_TIP];
    s->rate[s->n] = r->tip_rate;
    s->energy[s->n] = r->energy;
    if (!isfinite(r->t + r->q[0] + r->y[PL_OUT_TIP] + r->energy)) s->all_finite = 0;
    for (int i = 0; i < s->nq && i < 64; i++) s->last_q[i] = r->q[i], s->last_qd[i] = r->qdot[i];
    s->n++;
    return 0;
}

static void series_free(series *s)
{
    free(s->t);
    free(s->theta);
    free(s->omega);
    free(s->tip);
    free(s->rate);
    free(s->energy);
    memset(s, 0, sizeof *s);
}

static pl_system *build(pl_model_kind kind, int size, double h12)
{
    pl_params p;
    pl_params_default(&p);
    if (h12 > 0) p.h12 = h12;
    return pl_test_build(&p, kind, size);
}

/* Builds the Table 1 model with damping (pl_model_options.damping); asserts the build's status
 * and returns the system (NULL when refused). */
static pl_system *build_damped(pl_model_kind kind, int size, double beta, double zeta, int n_modes,
                               pl_status want)
{
    pl_params p;
    pl_params_default(&p);
    pl_model_options o;
    pl_model_options_default(&o);
    o.kind = kind;
    o.size = size;
    o.damping.beta = beta;
    o.damping.zeta = zeta;
    o.damping.n_modes = n_modes;
    pl_system *s = NULL;
    pl_error e = {0};
    assert_int_equal(pl_system_build(&p, &o, &s, &e), want);
    return s;
}

/* Runs the torque input `spec` on s; returns the status and fills the series and stats. */
static pl_status run(const pl_system *s, const char *spec, pl_sim_options *o, series *out,
                     pl_sim_stats *st, pl_error *e)
{
    pl_signal *tau = NULL;
    assert_int_equal(pl_signal_parse(spec, &tau, e), PL_OK);
    const pl_signal *in[PL_MAX_PATCHES + 2] = {0};
    in[PL_IN_TORQUE] = tau;
    o->inputs = in;
    memset(out, 0, sizeof *out);
    out->all_finite = 1;
    out->nq = pl_system_ndof(s);
    pl_status r = pl_simulate(s, o, keep, out, st, e);
    o->inputs = NULL;
    pl_signal_free(tau);
    return r;
}

static double max_abs(const double *v, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++)
        if (fabs(v[i]) > m) m = fabs(v[i]);
    return m;
}

/* Linear limit: a torque pulse of 1e-4 N m (the centripetal terms are 1e-8 of the response)
 * integrated nonlinearly equals the modal superposition of the linearized model, computed here
 * from the dense M, K (LAPACKE_dsygvd) and exact for a pulse:
 *   rigid: eta = f t^2/2 (t < T), f T (t - T/2) after; elastic: eta = f/w^2 (1 - cos w t),
 *   then f/w^2 (cos w (t - T) - cos w t). */
static void linear_limit_one(pl_model_kind kind, int size)
{
    pl_system *s = build(kind, size, 0);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny = pl_system_noutputs(s);
    double *M = calloc((size_t)n * n, sizeof(double)), *K = calloc((size_t)n * n, sizeof(double));
    double *B = calloc((size_t)n * nu, sizeof(double)), *C = calloc((size_t)ny * n, sizeof(double));
    double *w = calloc((size_t)n, sizeof(double));
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, 1000, M, NULL, K, B, C, &e), PL_OK);
    assert_int_equal(LAPACKE_dsygvd(LAPACK_COL_MAJOR, 1, 'V', 'U', n, K, n, M, n, w), 0);
    /* K now holds the M-normalized mode shapes */
    const double amp = 1e-4, T = 0.1;
    double *f = calloc((size_t)n, sizeof(double)), *ct = calloc((size_t)n, sizeof(double));
    for (int i = 0; i < n; i++) {
        double fi = 0.0, ci = 0.0;
        for (int j = 0; j < n; j++) {
            fi += K[(size_t)i * n + j] * B[j] * amp;       /* phi_i^T b tau */
            ci += C[(size_t)j * ny + PL_OUT_TIP] * K[(size_t)i * n + j]; /* C_tip phi_i */
        }
        f[i] = fi;
        ct[i] = ci;
    }
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-11;
    o.atol = 1e-16;
    series r;
    pl_sim_stats st;
    char spec[64];
    snprintf(spec, sizeof spec, "pulse:%g,%g", amp, T);
    assert_int_equal(run(s, spec, &o, &r, &st, &e), PL_OK);
    assert_int_equal(r.n, 2001);
    double *ref = calloc((size_t)r.n, sizeof(double));
    for (int k = 0; k < r.n; k++) {
        double t = r.t[k], y = 0.0;
        for (int i = 0; i < n; i++) {
            double eta;
            if (fabs(w[i]) < 1e-9 * w[n - 1]) /* the rigid mode: it does not move the tip */
                eta = t < T ? 0.5 * f[i] * t * t : f[i] * T * (t - 0.5 * T);
            else {
                double om = sqrt(w[i]);
                eta = t < T ? f[i] / w[i] * (1.0 - cos(om * t)) : f[i] / w[i] * (cos(om * (t - T)) - cos(om * t));
            }
            y += ct[i] * eta;
        }
        ref[k] = y;
    }
    double peak = max_abs(ref, r.n), dmax = 0.0;
    for (int k = 0; k < r.n; k++) dmax = fmax(dmax, fabs(r.tip[k] - ref[k]));
    print_message("linear limit (%s %d): peak %.6e m, max difference %.3e of the peak\n",
                  kind == PL_MODEL_AMM ? "amm" : "fem", size, peak, dmax / peak);
    assert_true(peak > 5e-6);
    assert_true(dmax <= 1e-6 * peak);
    free(ref);
    series_free(&r);
    free(M), free(K), free(B), free(C), free(w), free(f), free(ct);
    pl_system_free(s);
}

static void linear_limit(void **state)
{
    (void)state;
    linear_limit_one(PL_MODEL_AMM, 4);
    linear_limit_one(PL_MODEL_FEM, 4);
}

/* Energy: constant after the pulse (drift < 1e-6), and E(T) = work of the torque. The torque is
 * constant while it acts, so int tau omega dt = tau (theta(T) - theta(0)) exactly. */
static void energy_one(pl_model_kind kind, int size)
{
    pl_system *s = build(kind, size, 0);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-10;
    o.atol = 1e-13;
    series r;
    pl_sim_stats st;
    pl_error e = {0};
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, &r, &st, &e), PL_OK);
    int k0 = 100; /* t = 0.1 s */
    assert_true(fabs(r.t[k0] - 0.1) < 1e-12);
    double e0 = r.energy[k0], drift = 0.0;
    for (int k = k0; k < r.n; k++) drift = fmax(drift, fabs(r.energy[k] - e0));
    double work = 0.1 * (r.theta[k0] - r.theta[0]);
    print_message("energy (%s %d): E(0.1) = %.12e J, work = %.12e J, drift %.3e, steps %ld\n",
                  kind == PL_MODEL_AMM ? "amm" : "fem", size, e0, work, drift / e0, st.steps);
    assert_true(r.energy[0] == 0.0);
    assert_true(drift <= 1e-6 * e0);
    assert_rel(e0, work, 1e-6);
    /* while it acts: E(t) equals the work tau theta(t) at every row */
    for (int k = 1; k <= k0; k++) assert_rel(r.energy[k], 0.1 * r.theta[k], 1e-6);
    series_free(&r);
    pl_system_free(s);
}

static void energy_balance(void **state)
{
    (void)state;
    energy_one(PL_MODEL_AMM, 4);
    energy_one(PL_MODEL_FEM, 8);
}

/* Full vs reduced FEM (8 elements): the electrical dynamics do not show in the tip. */
static void full_vs_reduced(void **state)
{
    (void)state;
    pl_system *sr = build(PL_MODEL_FEM, 8, 0), *sf = build(PL_MODEL_FEM_FULL, 8, 0);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-9;
    o.atol = 1e-12;
    series a, b;
    pl_sim_stats sa, sb;
    pl_error e = {0};
    assert_int_equal(run(sr, "pulse:0.1,0.1", &o, &a, &sa, &e), PL_OK);
    pl_status st = run(sf, "pulse:0.1,0.1", &o, &b, &sb, &e);
    if (st) print_error("full FEM: %s\n", e.message);
    assert_int_equal(st, PL_OK);
    assert_int_equal(a.n, b.n);
    double peak = max_abs(a.tip, a.n), d = 0.0;
    for (int k = 0; k < a.n; k++) d = fmax(d, fabs(a.tip[k] - b.tip[k]));
    print_message("full vs reduced FEM (8): peak %.9e m, max difference %.3e of the peak; steps %ld / %ld\n",
                  peak, d / peak, sa.steps, sb.steps);
    assert_true(d <= 1e-6 * peak);
    assert_rel(sb.first_extremum_time, sa.first_extremum_time, 1e-6);
    series_free(&a);
    series_free(&b);
    pl_system_free(sr);
    pl_system_free(sf);
}

/* AMM (4 modes) vs reduced FEM (16 elements): peak and first extremum within 1%; the first
 * extremum near 0.124 s (NOTES). */
static void amm_vs_fem(void **state)
{
    (void)state;
    pl_system *sa = build(PL_MODEL_AMM, 4, 0), *sf = build(PL_MODEL_FEM, 16, 0);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-7;
    o.atol = 1e-10;
    series a, b;
    pl_sim_stats ta, tb;
    pl_error e = {0};
    assert_int_equal(run(sa, "pulse:0.1,0.1", &o, &a, &ta, &e), PL_OK);
    assert_int_equal(run(sf, "pulse:0.1,0.1", &o, &b, &tb, &e), PL_OK);
    print_message("AMM 4: peak %.8e at %.5f s, first %.8e at %.6f; FEM 16: peak %.8e at %.5f, first %.8e at %.6f\n",
                  ta.peak_tip, ta.peak_tip_time, ta.first_extremum_tip, ta.first_extremum_time, tb.peak_tip,
                  tb.peak_tip_time, tb.first_extremum_tip, tb.first_extremum_time);
    assert_rel(fabs(ta.peak_tip), fabs(tb.peak_tip), 0.01);
    assert_rel(ta.first_extremum_tip, tb.first_extremum_tip, 0.01);
    assert_true(fabs(ta.first_extremum_time - 0.124) < 0.002);
    assert_true(fabs(tb.first_extremum_time - 0.124) < 0.002);
    /* the root-found extremum is an extremum of the rows too */
    for (int k = 0; k < a.n; k++) assert_true(fabs(a.tip[k]) <= fabs(ta.peak_tip) * (1.0 + 1e-9));
    series_free(&a);
    series_free(&b);
    pl_system_free(sa);
    pl_system_free(sf);
}

/* Unstable parameters (h12 = 1e11 > critical 8.2e10, EI* = -1.09 N m^2): a clean error with the
 * time, finite rows up to it, in bounded time (the divergence limit of 10 L stops it). */
static void unstable_one(pl_model_kind kind, int size, double h12, int min_rows)
{
    pl_system *s = build(kind, size, h12);
    pl_sim_options o;
    pl_sim_options_default(&o);
    series r;
    pl_sim_stats st;
    pl_error e = {0};
    pl_status res = run(s, "pulse:0.1,0.1", &o, &r, &st, &e);
    print_message("unstable: status %d '%s', rows %d, t_reached %.6g\n", (int)res, e.message, r.n, st.t_reached);
    assert_true(res == PL_E_NUMERIC || res == PL_E_SOLVER);
    assert_non_null(strstr(e.message, "t = "));
    assert_true(r.n >= min_rows);
    assert_true(r.all_finite);
    assert_true(st.t_reached < 2.0);
    assert_true(fabs(r.tip[r.n - 1]) > 10.0); /* the last row shows the divergence */
    assert_true(fabs(r.t[r.n - 1] - st.t_reached) < 1e-12);
    series_free(&r);
    pl_system_free(s);
}

static void unstable_stops(void **state)
{
    (void)state;
    unstable_one(PL_MODEL_AMM, 2, 1e11, 20);
    unstable_one(PL_MODEL_FEM, 4, 1e12, 2); /* fast divergence: within the first rows */
}

/* Closed loop through the API: PD on theta (with strain feedback) drives theta to THETA_REF and
 * the tip vibration decays. */
typedef struct pd {
    double kp, kd, ref, ks;
    long calls;
} pd;

static int pd_law(double t, const double *q, const double *qdot, const double *y, double *u, void *user)
{
    (void)t;
    pd *c = user;
    c->calls++;
    u[PL_IN_TORQUE] = c->kp * (c->ref - q[0]) - c->kd * qdot[0] - c->ks * y[PL_OUT_STRAIN];
    return 0;
}

/* max |a - ref| / max |ref| over the rows for theta and for the tip, the larger. */
static double theta_tip_error(const series *a, const series *ref)
{
    assert_int_equal(a->n, ref->n);
    double dth = 0.0, pth = 0.0, dtp = 0.0, ptp = 0.0;
    for (int k = 0; k < a->n; k++) {
        dth = fmax(dth, fabs(a->theta[k] - ref->theta[k]));
        pth = fmax(pth, fabs(ref->theta[k]));
        dtp = fmax(dtp, fabs(a->tip[k] - ref->tip[k]));
        ptp = fmax(ptp, fabs(ref->tip[k]));
    }
    return fmax(dth / pth, dtp / ptp);
}

/* Closed loop through the API: a PD callback on the nonlinear AMM (4 modes) driving theta to
 * THETA_REF = 0.5 rad. Accuracy over the first 2 s against BDF at rtol 1e-12: the default ESDIRK
 * at rtol 1e-8 and 1e-10, BDF at 1e-10 (the callback is outside the Newton matrix: the stages are
 * iterated to convergence); then over 20 s theta settles and the tip vibration decays. */
static void closed_loop(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 4, 0);
    pd c = {2.0, 0.6, 0.5, 0.0, 0};
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 2.0;
    o.dt_out = 0.01;
    o.controller = pd_law;
    o.controller_user = &c;
    series ref, r;
    pl_sim_stats st;
    pl_error e = {0};
    o.method = PL_SIM_BDF;
    o.rtol = 1e-12;
    assert_int_equal(run(s, "0", &o, &ref, &st, &e), PL_OK);
    struct { pl_sim_method m; double rtol, limit; } cases[] = {
        {PL_SIM_ESDIRK, 1e-8, 3e-5}, {PL_SIM_ESDIRK, 1e-10, 1e-8}, {PL_SIM_BDF, 1e-10, 1e-8}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        o.method = cases[i].m;
        o.rtol = cases[i].rtol;
        assert_int_equal(run(s, "0", &o, &r, &st, &e), PL_OK);
        double err = theta_tip_error(&r, &ref);
        print_message("closed loop %s rtol %g: error %.3g of the largest theta and tip (allowed %g)\n",
                      cases[i].m == PL_SIM_BDF ? "bdf" : "esdirk", cases[i].rtol, err, cases[i].limit);
        assert_true(err < cases[i].limit);
        series_free(&r);
    }
    series_free(&ref);
    pl_sim_options_default(&o);
    o.t_end = 20.0;
    o.dt_out = 0.01;
    o.controller = pd_law;
    o.controller_user = &c;
    c.calls = 0;
    assert_int_equal(run(s, "0", &o, &r, &st, &e), PL_OK);
    double early = 0.0, late = 0.0;
    for (int k = 0; k < r.n; k++) {
        if (r.t[k] <= 2.0) early = fmax(early, fabs(r.tip[k]));
        if (r.t[k] >= 18.0) late = fmax(late, fabs(r.tip[k]));
    }
    print_message("closed loop: theta(20) = %.8f rad, tip early %.3e, late %.3e m, %ld controller calls\n",
                  st.final_theta, early, late, c.calls);
    assert_true(c.calls >= st.rhs_evals);
    assert_true(fabs(st.final_theta - 0.5) < 1e-3); /* settled (physics, not accuracy) */
    assert_true(early > 1e-3);
    assert_true(late < 0.01 * early);
    series_free(&r);
    pl_system_free(s);
}

/* Modal damping: a single elastic mode, started alone, decays as exp(-zeta w t) with the damped
 * frequency w sqrt(1 - zeta^2); stiffness-proportional damping gives zeta_i = beta w_i / 2. */
static void damping_one(double beta, double zeta)
{
    pl_system *s = build_damped(PL_MODEL_AMM, 4, beta, zeta, zeta > 0 ? 4 : 0, PL_OK);
    pl_error e = {0};
    int n = pl_system_ndof(s);
    pl_mode_result mr;
    assert_int_equal(pl_modes(s, 2, 1, &mr, &e), PL_OK);
    double w = mr.omega_rad_s[1], z = zeta > 0 ? zeta : 0.5 * beta * w;
    double *q0 = calloc((size_t)n, sizeof(double)), y[8];
    pl_system_outputs(s, &mr.shapes[n], y);
    for (int i = 0; i < n; i++) q0[i] = 1e-3 / y[PL_OUT_TIP] * mr.shapes[n + i]; /* tip 1 mm */
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.linear = 1;
    o.rtol = 1e-10;
    o.atol = 1e-15;
    o.q0 = q0;
    series r;
    pl_sim_stats st;
    assert_int_equal(run(s, "0", &o, &r, &st, &e), PL_OK);
    double wd = w * sqrt(1.0 - z * z), d = 0.0;
    for (int k = 0; k < r.n; k++) {
        double t = r.t[k];
        double ref = 1e-3 * exp(-z * w * t) * (cos(wd * t) + z / sqrt(1.0 - z * z) * sin(wd * t));
        d = fmax(d, fabs(r.tip[k] - ref));
    }
    print_message("damping beta %g zeta %g: w1 = %.6f rad/s, zeta1 = %.5f, max error %.3e m (of 1e-3)\n", beta,
                  zeta, w, z, d);
    assert_true(d <= 1e-8);
    assert_true(fabs(r.tip[r.n - 1]) < 1e-3 * exp(-z * w * 2.0) * 1.01 + 1e-9);
    free(q0);
    series_free(&r);
    pl_mode_result_free(&mr);
    pl_system_free(s);
}

static void damping(void **state)
{
    (void)state;
    damping_one(0.0, 0.02);
    damping_one(1e-3, 0.0);
    /* bad damping requests */
    assert_null(build_damped(PL_MODEL_AMM, 4, -1.0, 0, 0, PL_E_INVALID));
    assert_null(build_damped(PL_MODEL_AMM, 4, 0.0, 0.1, 0, PL_E_INVALID));
    assert_null(build_damped(PL_MODEL_AMM, 4, 0.0, 0.1, 9, PL_E_INVALID));
}

/* Damped reduced FEM: Woodbury path of the Newton solver and beta K_red; the energy decays after
 * the pulse, and the rigid rotation keeps its momentum (never damped). BDF2 is G-stable, so its
 * energy decays monotonically to round-off; the ESDIRK is A-stable but not algebraically stable:
 * its energy may rise by the local error (rtol) from one row to the next, no more. */
static void damped_fem_one(pl_sim_method method, double rise)
{
    pl_system *s = build_damped(PL_MODEL_FEM, 8, 1e-4, 0.05, 3, PL_OK);
    pl_error e = {0};
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.method = method;
    o.rtol = 1e-9;
    o.atol = 1e-12;
    series r;
    pl_sim_stats st;
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, &r, &st, &e), PL_OK);
    double worst = 0.0;
    for (int k = 101; k < r.n; k++) worst = fmax(worst, r.energy[k] / r.energy[k - 1] - 1.0);
    print_message("damped FEM (%s): largest energy rise per row %.3g (allowed %.3g)\n",
                  method == PL_SIM_BDF ? "bdf" : "esdirk", worst, rise);
    assert_true(worst <= rise);
    /* the momentum of theta, p = (M(q) q')_theta, obeys p' = tau (D never acts on the rigid
     * rotation): p = tau T after the pulse; M0 only (the hub term phi is ~3e-5 of J here) */
    int n = pl_system_ndof(s);
    double *mq = calloc((size_t)n, sizeof(double));
    assert_int_equal(pl_system_mass_apply(s, r.last_qd, mq, &e), PL_OK);
    print_message("damped FEM: p_theta(2) = %.9e, tau T = 0.01, energy %.6e -> %.6e J\n", mq[0],
                  r.energy[100], r.energy[r.n - 1]);
    assert_rel(mq[0], 0.01, 1e-4);
    free(mq);
    assert_true(r.energy[r.n - 1] < r.energy[100]);
    series_free(&r);
    pl_system_free(s);
}

static void damped_fem(void **state)
{
    (void)state;
    damped_fem_one(PL_SIM_BDF, 1e-12);
    damped_fem_one(PL_SIM_ESDIRK, 1e-8);
}

/* Static shape under a tip force, hub pinned: F L^3 / (3 EI) for h12 = 0 (cubic Hermite
 * elements are exact for a tip load). */
static void static_shape(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    p.h12 = 0.0;
    pl_system *s = pl_test_build(&p, PL_MODEL_FEM, 6);
    pl_error e = {0};
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
    double *q = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)nu, sizeof(double)), y[8];
    u[pl_system_input_tipforce(s)] = 0.02;
    assert_int_equal(pl_sim_static_deflection(s, u, q, &e), PL_OK);
    pl_system_outputs(s, q, y);
    pl_derived d;
    pl_params_derive(&p, &d);
    assert_true(q[0] == 0.0);
    assert_rel(y[PL_OUT_TIP], 0.02 * pow(p.length, 3) / (3.0 * d.c_L), 1e-10);
    free(q);
    free(u);
    pl_system_free(s);
}

/* Global accuracy of the integrators on the paper's scenario (linearized reduced FEM, N = 10,
 * 2 s, rtol 1e-8): each against an ESDIRK run at rtol 1e-12 / atol 1e-14. The 4th-order ESDIRK
 * keeps its global error near 1e-6 of the peak; BDF2's grows to ~1e-4 over the 36 periods of
 * the first mode (the reason ESDIRK is the default), and it must converge as rtol shrinks. */
static double tip_error(const series *a, const series *ref)
{
    assert_int_equal(a->n, ref->n);
    double d = 0.0, pk = 0.0;
    for (int k = 0; k < a->n; k++) {
        d = fmax(d, fabs(a->tip[k] - ref->tip[k]));
        pk = fmax(pk, fabs(ref->tip[k]));
    }
    return d / pk;
}

/* The paper's scenario at rtol 1e-12, atol 1e-14 with the default integrator: the reference
 * of the accuracy tests (linear: the linearized model). */
static void tight_reference(const pl_system *s, int linear, series *ref)
{
    pl_error e = {0};
    pl_sim_stats st;
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.linear = linear;
    o.rtol = 1e-12;
    o.atol = 1e-14;
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, ref, &st, &e), PL_OK);
}

/* The nonlinear model (centripetal terms, hub term) through ARKODE with the own Newton solver:
 * the ESDIRK at rtol 1e-8 against a rtol 1e-12 run, confirmed by CVODE's BDF (another method,
 * another Newton path); the rate estimate kept across stages gives about one iteration per
 * implicit stage (5 per step). */
static void integrator_accuracy_nonlinear(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM, 10, 0);
    pl_error e = {0};
    pl_sim_stats st;
    pl_sim_options o;
    series ref, r;
    tight_reference(s, 0, &ref);
    pl_sim_options_default(&o);
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, &r, &st, &e), PL_OK);
    double err = tip_error(&r, &ref), per_stage = (double)st.nonlin_iters / (5.0 * (double)st.steps);
    print_message("esdirk nonlinear rtol 1e-8: %ld steps, %.3f Newton iterations per stage, error %.3g\n",
                  st.steps, per_stage, err);
    assert_true(err <= 1e-5);
    assert_true(per_stage >= 1.0 && per_stage < 1.2);
    series_free(&r);
    o.method = PL_SIM_BDF;
    o.rtol = 1e-10;
    o.atol = 1e-12;
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, &r, &st, &e), PL_OK);
    err = tip_error(&r, &ref);
    print_message("bdf nonlinear rtol 1e-10: error %.3g against the esdirk reference\n", err);
    assert_true(err <= 3e-6);
    series_free(&r);
    series_free(&ref);
    pl_system_free(s);
}

static void integrator_accuracy(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM, 10, 0);
    pl_error e = {0};
    pl_sim_stats st;
    pl_sim_options o;
    series ref, r;
    tight_reference(s, 1, &ref);
    struct { pl_sim_method m; double rtol, atol, limit; const char *name; } cases[] = {
        {PL_SIM_ESDIRK, 1e-8, 1e-10, 1e-5, "esdirk"},
        {PL_SIM_ESDIRK, 1e-10, 1e-12, 1e-7, "esdirk"},
        {PL_SIM_BDF, 1e-8, 1e-10, 3e-4, "bdf"},
        {PL_SIM_BDF, 1e-10, 1e-12, 3e-6, "bdf"},
    };
    long steps_esdirk = 0, steps_bdf = 0;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pl_sim_options_default(&o);
        o.linear = 1;
        o.method = cases[i].m;
        o.rtol = cases[i].rtol;
        o.atol = cases[i].atol;
        assert_int_equal(run(s, "pulse:0.1,0.1", &o, &r, &st, &e), PL_OK);
        double err = tip_error(&r, &ref);
        print_message("%s rtol %g: %ld steps, error %.3g of the peak (allowed %g)\n", cases[i].name,
                      cases[i].rtol, st.steps, err, cases[i].limit);
        assert_true(err <= cases[i].limit);
        if (i == 0) steps_esdirk = st.steps;
        if (i == 2) steps_bdf = st.steps;
        series_free(&r);
    }
    assert_true(steps_esdirk < steps_bdf); /* more accurate and fewer steps */
    /* max_order belongs to the multistep methods */
    pl_sim_options_default(&o);
    o.max_order = 3;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "max_order = 3"));
    series_free(&ref);
    pl_system_free(s);
}

/* Adams (fixed point) agrees with BDF on the non-stiff AMM. */
static void adams_matches_bdf(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 3, 0);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-10;
    o.atol = 1e-13;
    series a, b;
    pl_sim_stats sa, sb;
    pl_error e = {0};
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, &a, &sa, &e), PL_OK);
    o.method = PL_SIM_ADAMS;
    assert_int_equal(run(s, "pulse:0.1,0.1", &o, &b, &sb, &e), PL_OK);
    double peak = max_abs(a.tip, a.n), d = 0.0;
    for (int k = 0; k < a.n; k++) d = fmax(d, fabs(a.tip[k] - b.tip[k]));
    assert_true(d <= 1e-6 * peak);
    assert_true(sb.lin_solves == 0 && sa.lin_solves > 0);
    series_free(&a);
    series_free(&b);
    pl_system_free(s);
}

/* Every input form drives the system; a step and a table equal to the same step agree. */
static void input_forms(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 2, 0);
    char dir[256], path[300], spec[340];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/step.csv", dir);
    /* a ramp from 0 to 0.05 N m over 0.2 s, then constant */
    assert_int_equal(pl_test_write_file(path, "t_s,tau_Nm\n0,0\n0.2,0.05\n"), 0);
    snprintf(spec, sizeof spec, "table:%s", path);
    const char *specs[] = {"step:0.05,0.3", "sine:0.05,2", "chirp:0.05,1,20,0.5", spec, "0"};
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 0.6;
    for (int i = 0; i < 5; i++) {
        series r;
        pl_sim_stats st;
        pl_error e = {0};
        assert_int_equal(run(s, specs[i], &o, &r, &st, &e), PL_OK);
        assert_int_equal(r.n, 601);
        if (i == 0) assert_true(r.theta[300] == 0.0 && r.theta[600] > 0.0);
        if (i == 3) {
            /* the work of the torque equals the energy: int tau omega dt by the trapezoid rule */
            double wsum = 0.0;
            for (int k = 1; k < r.n; k++) {
                double t0 = r.t[k - 1], t1 = r.t[k];
                double u0 = t0 < 0.2 ? 0.25 * t0 : 0.05, u1 = t1 < 0.2 ? 0.25 * t1 : 0.05;
                wsum += 0.5 * (t1 - t0) * (u0 * r.omega[k - 1] + u1 * r.omega[k]);
            }
            assert_rel(r.energy[r.n - 1], wsum, 1e-5);
        }
        if (i == 4) assert_true(max_abs(r.tip, r.n) == 0.0);
        else assert_true(max_abs(r.tip, r.n) > 1e-5);
        series_free(&r);
    }
    pl_test_rmdir(dir);
    pl_system_free(s);
}

/* The CLI: CSV header and rows, summary, JSON, bad input, divergence with a valid partial CSV. */
static int count_lines(const char *path, int *fields_ok, double *last_t)
{
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[8192];
    int n = 0, nf0 = -1;
    *fields_ok = 1;
    while (fgets(line, sizeof line, f)) {
        int nf = 1;
        for (char *c = line; *c; c++) nf += *c == ',';
        if (nf0 < 0) nf0 = nf;
        else if (nf != nf0 || line[strlen(line) - 1] != '\n') *fields_ok = 0;
        if (n > 0) *last_t = strtod(line, NULL);
        n++;
    }
    fclose(f);
    return n;
}

static void cli(void **state)
{
    (void)state;
    static char out[1 << 16], errb[4096];
    char dir[256], path[300], cmd[1024];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/sim.csv", dir);
    snprintf(cmd, sizeof cmd, "simulate --t-end 0.2 --field-points 3 -o %s --summary", path);
    assert_int_equal(pl_test_cli(cmd, out, sizeof out, errb, sizeof errb), 0);
    assert_non_null(strstr(out, "peak_tip_m"));
    assert_non_null(strstr(out, "first_extremum_tip_m"));
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char head[1024];
    assert_non_null(fgets(head, sizeof head, f));
    fclose(f);
    assert_string_equal(head, "t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J,tau_Nm,V1_V,"
                              "V2_V,V3_V,V4_V,F_tip_N,w_x0.000_m,w_x0.500_m,w_x1.000_m\n");
    int ok;
    double last = 0;
    assert_int_equal(count_lines(path, &ok, &last), 202);
    assert_true(ok && fabs(last - 0.2) < 1e-12);

    /* JSON: numbers equal the API's */
    assert_int_equal(pl_test_cli("simulate --model fem --elements 4 --t-end 0.3 --json", out, sizeof out, errb,
                                 sizeof errb), 0);
    cJSON *doc = cJSON_Parse(out);
    assert_non_null(doc);
    double first = cJSON_GetObjectItem(doc, "first_extremum_time_s")->valuedouble;
    assert_true(fabs(first - 0.124) < 0.002);
    assert_string_equal(cJSON_GetObjectItem(doc, "status")->valuestring, "ok");
    assert_true(cJSON_GetObjectItem(doc, "steps")->valuedouble > 10);
    cJSON_Delete(doc);

    /* bad input: exit 2, one line naming the option, the value and what is allowed */
    assert_int_equal(pl_test_cli("simulate --torque pulse:abc", out, sizeof out, errb, sizeof errb), 2);
    assert_non_null(strstr(errb, "--torque = pulse:abc: AMP is not a number (allowed: pulse:AMP,DURATION"));
    assert_int_equal(pl_test_cli("simulate --voltage 9=step:1", out, sizeof out, errb, sizeof errb), 2);
    assert_non_null(strstr(errb, "no patch 9"));
    assert_int_equal(pl_test_cli("simulate --voltage 1=sine:1", out, sizeof out, errb, sizeof errb), 2);
    assert_non_null(strstr(errb, "--voltage = 1=sine:1: FREQ_HZ is missing"));
    assert_int_equal(pl_test_cli("simulate --method rk4", out, sizeof out, errb, sizeof errb), 2);
    assert_int_equal(pl_test_cli("simulate --controller pd:1,2", out, sizeof out, errb, sizeof errb), 2);
    assert_int_equal(pl_test_cli("simulate --damping-zeta 0.1", out, sizeof out, errb, sizeof errb), 2);
    assert_int_equal(pl_test_cli("simulate --rtol 0", out, sizeof out, errb, sizeof errb), 2);
    assert_int_equal(pl_test_cli("simulate --tipforce table:/nonexistent.csv", out, sizeof out, errb, sizeof errb), 2);

    /* divergence: exit 1, the reason and the time, and a CSV whose rows are all complete */
    snprintf(cmd, sizeof cmd, "simulate --modes 2 --set piezo.h12=1e11 -o %s", path);
    assert_int_equal(pl_test_cli(cmd, out, sizeof out, errb, sizeof errb), 1);
    assert_non_null(strstr(errb, "diverged"));
    assert_non_null(strstr(errb, "rows up to t = "));
    int nl = count_lines(path, &ok, &last);
    assert_true(nl >= 20 && ok && last < 2.0);

    /* closed loop, initial shapes and damping through the CLI */
    assert_int_equal(pl_test_cli("simulate --torque 0 --controller pd:2,0.6,0.5 --t-end 20 --dt-out 0.1 --json",
                                 out, sizeof out, errb, sizeof errb), 0);
    doc = cJSON_Parse(out);
    assert_non_null(doc);
    assert_true(fabs(cJSON_GetObjectItem(doc, "final_theta_rad")->valuedouble - 0.5) < 1e-3);
    cJSON_Delete(doc);
    assert_int_equal(pl_test_cli("simulate --torque 0 --mode-init 1=0.001 --t-end 0.01 --json", out, sizeof out,
                                 errb, sizeof errb), 0);
    doc = cJSON_Parse(out);
    assert_rel(cJSON_GetObjectItem(doc, "peak_tip_m")->valuedouble, 0.001, 1e-9);
    cJSON_Delete(doc);
    assert_int_equal(pl_test_cli("simulate --torque 0 --tip-static 0.01 --t-end 0.01 --damping-zeta 0.02 "
                                 "--damping-modes 2 --summary",
                                 out, sizeof out, errb, sizeof errb), 0);
    pl_test_rmdir(dir);
}

/* rtol matters at the automatic atol: on the paper's scenario (AMM 4 modes, nonlinear) rtol
 * 1e-6, 1e-8, 1e-10 take more and more steps and the error shrinks (against rtol 1e-12). */
static void rtol_matters(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 4, 0);
    series ref, r;
    pl_sim_stats st;
    pl_error e = {0};
    tight_reference(s, 0, &ref);
    double rt[3] = {1e-6, 1e-8, 1e-10}, err[3];
    long steps[3];
    for (int i = 0; i < 3; i++) {
        pl_sim_options o;
        pl_sim_options_default(&o);
        o.rtol = rt[i];
        assert_int_equal(run(s, "pulse:0.1,0.1", &o, &r, &st, &e), PL_OK);
        err[i] = tip_error(&r, &ref);
        steps[i] = st.steps;
        series_free(&r);
    }
    print_message("rtol 1e-6/1e-8/1e-10 at the automatic atol: %ld/%ld/%ld steps, error %.2e/%.2e/%.2e of the peak\n",
                  steps[0], steps[1], steps[2], err[0], err[1], err[2]);
    assert_true(steps[0] < steps[1] && steps[1] < steps[2]);
    assert_true(err[1] < err[0] && err[2] < err[1] && err[2] < 1e-8);
    series_free(&ref);
    pl_system_free(s);
}

/* ---- the stepping API ---- */

typedef struct snap {
    int n, nq;
    double t[64], q[64][24], qd[64][24], u[64][8];
} snap;

/* Advances sim to k dt (k = 1..n), keeping the state after each call. */
static void step_rows(pl_sim *sim, double dt, int n, snap *out)
{
    pl_error e = {0};
    out->n = n;
    for (int k = 1; k <= n; k++) {
        pl_status st = pl_sim_advance(sim, k * dt, &e);
        if (st) print_error("advance: %s\n", e.message);
        assert_int_equal(st, PL_OK);
        out->t[k - 1] = pl_sim_time(sim);
        memcpy(out->q[k - 1], pl_sim_q(sim), sizeof(double) * (size_t)out->nq);
        memcpy(out->qd[k - 1], pl_sim_qdot(sim), sizeof(double) * (size_t)out->nq);
        memcpy(out->u[k - 1], pl_sim_inputs(sim), sizeof(double) * 6);
    }
}

/* The stepping state against pl_simulate (which takes its rows from the dense output: the two
 * agree to the tolerance, not bit for bit), and reset repeating a run bit for bit. */
static void stepping(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_FEM, 8, 0);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("pulse:0.1,0.1", &tau, &e), PL_OK);
    const pl_signal *in[PL_MAX_PATCHES + 2] = {0};
    in[PL_IN_TORQUE] = tau;
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 0.3;
    o.dt_out = 0.01;
    o.inputs = in;
    series ref;
    pl_sim_stats st, st1, st2;
    memset(&ref, 0, sizeof ref);
    ref.nq = pl_system_ndof(s);
    assert_int_equal(pl_simulate(s, &o, keep, &ref, &st, &e), PL_OK);
    pl_sim *sim = NULL;
    assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
    assert_true(pl_sim_time(sim) == 0.0 && pl_sim_q(sim)[0] == 0.0 && pl_sim_inputs(sim)[PL_IN_TORQUE] == 0.1);
    static snap a, b;
    a.nq = b.nq = pl_system_ndof(s);
    assert_true(a.nq <= 24);
    step_rows(sim, 0.01, 30, &a);
    pl_sim_get_stats(sim, &st1);
    double d = 0.0, pk = 0.0;
    for (int k = 0; k < 30; k++) {
        double tip[3];
        pl_system_outputs(s, a.q[k], tip);
        assert_true(fabs(a.t[k] - ref.t[k + 1]) < 1e-15);
        d = fmax(d, fabs(tip[PL_OUT_TIP] - ref.tip[k + 1]));
        pk = fmax(pk, fabs(ref.tip[k + 1]));
    }
    print_message("stepping vs pl_simulate: %ld / %ld steps, tip difference %.2e of the peak; peaks %.12e / %.12e\n",
                  st1.steps, st.steps, d / pk, st1.peak_tip, st.peak_tip);
    assert_true(d < 1e-7 * pk);
    assert_rel(st1.peak_tip, st.peak_tip, 1e-7);
    assert_rel(st1.first_extremum_time, st.first_extremum_time, 1e-6);
    /* a reset repeats the run bit for bit */
    assert_int_equal(pl_sim_reset(sim, 0.0, NULL, NULL, &e), PL_OK);
    step_rows(sim, 0.01, 30, &b);
    pl_sim_get_stats(sim, &st2);
    assert_memory_equal(&a, &b, sizeof a);
    assert_int_equal(st1.steps, st2.steps);
    assert_int_equal(st1.rhs_evals, st2.rhs_evals);
    assert_true(st1.peak_tip == st2.peak_tip);
    /* errors: backwards in time; a non-finite held input; then the run goes on */
    assert_int_equal(pl_sim_advance(sim, 0.1, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "t_target = 0.1 s"));
    double bad[8] = {NAN};
    assert_int_equal(pl_sim_set_held_inputs(sim, bad, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "held input tau = nan"));
    assert_int_equal(pl_sim_advance(sim, 0.31, &e), PL_OK);
    double ek = -1.0, ep = -1.0;
    pl_sim_energy(sim, &ek, &ep);
    assert_true(ek > 0.0 && ep > 0.0);
    assert_int_equal(pl_sim_ncontroller_states(sim), 0);
    assert_null(pl_sim_controller_states(sim));
    pl_sim_free(sim);
    series_free(&ref);
    pl_signal_free(tau);
    pl_system_free(s);
}

/* Held inputs: a torque of 0.1 N m held over [0, 0.1) s and released equals the pulse signal
 * (both exact at 0.1 s); holding the same values again keeps the integrator running (the same
 * steps, bit for bit, as without the calls). */
static void held_inputs(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 4, 0);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("pulse:0.1,0.1", &tau, &e), PL_OK);
    const pl_signal *in[PL_MAX_PATCHES + 2] = {0};
    in[PL_IN_TORQUE] = tau;
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-10;
    o.inputs = in;
    pl_sim *ps = NULL, *hs = NULL, *hs2 = NULL;
    assert_int_equal(pl_sim_create(s, &o, &ps, &e), PL_OK);
    o.inputs = NULL;
    assert_int_equal(pl_sim_create(s, &o, &hs, &e), PL_OK);
    assert_int_equal(pl_sim_create(s, &o, &hs2, &e), PL_OK);
    double u[6] = {0.1, 0, 0, 0, 0, 0}, zero[6] = {0};
    assert_int_equal(pl_sim_set_held_inputs(hs, u, &e), PL_OK);
    assert_int_equal(pl_sim_set_held_inputs(hs2, u, &e), PL_OK);
    assert_true(pl_sim_inputs(hs)[PL_IN_TORQUE] == 0.1);
    static snap a, b, c;
    a.nq = b.nq = c.nq = pl_system_ndof(s);
    for (int k = 1; k <= 40; k++) {
        double t = k * 0.01;
        assert_int_equal(pl_sim_advance(ps, t, &e), PL_OK);
        assert_int_equal(pl_sim_advance(hs, t, &e), PL_OK);
        assert_int_equal(pl_sim_advance(hs2, t, &e), PL_OK);
        if (k == 10) {
            assert_int_equal(pl_sim_set_held_inputs(hs, zero, &e), PL_OK);
            assert_int_equal(pl_sim_set_held_inputs(hs2, zero, &e), PL_OK);
        }
        if (k != 10) assert_int_equal(pl_sim_set_held_inputs(hs2, pl_sim_inputs(hs2), &e), PL_OK);
        a.t[k % 64] = pl_sim_q(ps)[0], b.t[k % 64] = pl_sim_q(hs)[0], c.t[k % 64] = pl_sim_q(hs2)[0];
    }
    pl_sim_stats sp, sh, sh2;
    pl_sim_get_stats(ps, &sp);
    pl_sim_get_stats(hs, &sh);
    pl_sim_get_stats(hs2, &sh2);
    double d = 0.0;
    for (int k = 1; k <= 40; k++) d = fmax(d, fabs(a.t[k] - b.t[k]));
    print_message("held torque vs pulse signal: theta difference %.2e rad (of %.3e), %ld / %ld steps\n", d,
                  fabs(a.t[40]), sh.steps, sp.steps);
    assert_true(d < 1e-9 * fabs(a.t[40]));
    assert_memory_equal(b.t, c.t, sizeof b.t);
    assert_int_equal(sh.steps, sh2.steps);
    pl_sim_free(ps);
    pl_sim_free(hs);
    pl_sim_free(hs2);
    pl_signal_free(tau);
    pl_system_free(s);
}

static int stop_at_half(double t, const double *q, const double *qdot, const double *y, double *u, void *user)
{
    (void)q, (void)qdot, (void)y, (void)user;
    u[PL_IN_TORQUE] = 0.01;
    return t > 0.05;
}

/* A callback that asks to stop ends the advance with PL_E_INTERRUPTED; the state then refuses
 * to go on until it is reset. */
static void callback_stops(void **state)
{
    (void)state;
    pl_system *s = build(PL_MODEL_AMM, 4, 0);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.controller = stop_at_half;
    pl_error e = {0};
    pl_sim *sim = NULL;
    assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
    assert_int_equal(pl_sim_advance(sim, 0.1, &e), PL_E_INTERRUPTED);
    assert_non_null(strstr(e.message, "stopped by the controller"));
    assert_true(pl_sim_time(sim) == 0.0);
    assert_int_equal(pl_sim_advance(sim, 0.2, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "reset it"));
    assert_int_equal(pl_sim_reset(sim, 0.0, NULL, NULL, &e), PL_OK);
    assert_int_equal(pl_sim_advance(sim, 0.04, &e), PL_OK);
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INTERRUPTED);
    pl_sim_free(sim);
    pl_system_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(linear_limit),   cmocka_unit_test(energy_balance), cmocka_unit_test(full_vs_reduced),
        cmocka_unit_test(amm_vs_fem),     cmocka_unit_test(unstable_stops), cmocka_unit_test(closed_loop),
        cmocka_unit_test(damping),        cmocka_unit_test(damped_fem),     cmocka_unit_test(static_shape),
        cmocka_unit_test(adams_matches_bdf), cmocka_unit_test(integrator_accuracy),
        cmocka_unit_test(integrator_accuracy_nonlinear), cmocka_unit_test(input_forms), cmocka_unit_test(cli),
        cmocka_unit_test(rtol_matters), cmocka_unit_test(stepping), cmocka_unit_test(held_inputs),
        cmocka_unit_test(callback_stops),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
