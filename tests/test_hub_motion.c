/* Prescribed hub motion (pl_sim_options.hub_motion, simulate --hub-motion): the motion laws
 * against their closed forms and finite differences, the table's cubic spline, bad specs; the
 * linearized prescribed-motion equations against the matrix exponential of the hub-pinned
 * beam forced by -M_e,theta theta''; the work of the realizing torque against the change of
 * the total energy; Kane's spin-up (AMM against FEM, the large-deformation references' tip
 * deflection, the divergence of the conventional model); the refusals; the CLI. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define BUF 65536
#define KANE PL_SOURCE_DIR "/examples/kane1987.ini"

/* ---- the laws ------------------------------------------------------------------------------ */

static pl_hub_motion *parse_ok(const char *spec)
{
    pl_hub_motion *m = NULL;
    pl_error e = {0};
    pl_status st = pl_hub_motion_parse(spec, &m, &e);
    if (st) fprintf(stderr, "%s\n", e.message);
    assert_int_equal(st, PL_OK);
    assert_non_null(m);
    return m;
}

/* Kane's law written out: theta' = (W/T)(t - (T/(2 pi)) sin(2 pi t/T)) for t < T, then W; its
 * integral theta = (W/T)(t^2/2 - (T/(2 pi))^2 (1 - cos(2 pi t/T))), W T/2 at T. */
static void spinup_laws(void **state)
{
    (void)state;
    pl_hub_motion *m = parse_ok("spinup:6,15");
    const double W = 6.0, T = 15.0, tt[] = {0.0, 1.0, 7.5, 14.9, 15.0, 20.0};
    for (int i = 0; i < 6; i++) {
        double t = tt[i], th[3];
        pl_hub_motion_eval(m, t, th);
        double a = T / (2.0 * PI);
        double rate = t < T ? W / T * (t - a * sin(t / a)) : W;
        double ang = t < T ? W / T * (0.5 * t * t - a * a * (1.0 - cos(t / a))) : W * T / 2.0 + W * (t - T);
        assert_rel_floor(th[0], ang, 1e-13, 1.0);
        assert_rel_floor(th[1], rate, 1e-13, 1.0);
        /* derivatives by central differences of the law itself */
        double h = 1e-4, p[3], q[3];
        pl_hub_motion_eval(m, t + h, p);
        pl_hub_motion_eval(m, t - h, q);
        if (t > 0.0 && fabs(t - T) > h) {
            assert_rel_floor((p[0] - q[0]) / (2.0 * h), th[1], 1e-7, 1.0);
            assert_rel_floor((p[1] - q[1]) / (2.0 * h), th[2], 1e-7, 1.0);
        }
    }
    double a[3], b[3]; /* theta'' continuous at T (both sides 0) */
    pl_hub_motion_eval(m, 15.0 - 1e-9, a);
    pl_hub_motion_eval(m, 15.0 + 1e-9, b);
    assert_true(fabs(a[2] - b[2]) < 1e-8);
    pl_hub_motion_free(m);

    m = parse_ok("cycloid:2,0.5"); /* rest to rest: 2 rad in 0.5 s */
    pl_hub_motion_eval(m, 0.25, a);
    assert_rel(a[0], 1.0, 1e-14);
    assert_rel(a[1], 2.0 * 2.0 / 0.5, 1e-14); /* peak rate 2 ANGLE/T */
    pl_hub_motion_eval(m, 0.5, a);
    pl_hub_motion_eval(m, 3.0, b);
    assert_rel(a[0], 2.0, 1e-14);
    assert_rel(b[0], 2.0, 1e-14);
    assert_true(fabs(a[1]) < 1e-13 && b[1] == 0.0 && b[2] == 0.0);
    pl_hub_motion_free(m);
}

/* The table's natural cubic spline: exact for a straight line, the cycloid within its
 * interpolation error h^4 max|theta''''| / 384 through 101 knots, theta'' continuous at a
 * knot, straight on after the last one. */
static void table_spline(void **state)
{
    (void)state;
    char dir[256], path[300], spec[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/line.csv", dir);
    assert_int_equal(pl_test_write_file(path, "t_s,theta_rad\n0,1\n0.5,2\n2,5\n"), 0);
    snprintf(spec, sizeof spec, "table:%s", path);
    pl_hub_motion *m = parse_ok(spec);
    double th[3];
    pl_hub_motion_eval(m, 1.3, th);
    assert_rel(th[0], 1.0 + 2.0 * 1.3, 1e-14);
    assert_rel(th[1], 2.0, 1e-14);
    assert_true(fabs(th[2]) < 1e-12);
    pl_hub_motion_eval(m, 3.0, th);
    assert_rel(th[0], 7.0, 1e-14);
    pl_hub_motion_free(m);

    const double A = 1.0, T = 1.0;
    snprintf(path, sizeof path, "%s/cyc.csv", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int i = 0; i <= 100; i++) {
        double t = i * 0.01;
        fprintf(f, "%.17g,%.17g\n", t, A * (t / T - sin(2.0 * PI * t / T) / (2.0 * PI)));
    }
    fclose(f);
    snprintf(spec, sizeof spec, "table:%s", path);
    m = parse_ok(spec);
    /* |theta''''| <= A (2 pi)^3 / T^4 = 248 rad/s^4: error <= 1e-8 * 248 / 384 in theta */
    for (int i = 0; i < 200; i++) {
        double t = (i + 0.37) * 0.005;
        pl_hub_motion_eval(m, t, th);
        assert_true(fabs(th[0] - A * (t / T - sin(2.0 * PI * t / T) / (2.0 * PI))) < 1e-8);
        assert_true(fabs(th[1] - A / T * (1.0 - cos(2.0 * PI * t / T))) < 2e-5);
        assert_true(fabs(th[2] - A * 2.0 * PI / (T * T) * sin(2.0 * PI * t / T)) < 5e-3);
    }
    double a[3], b[3];
    pl_hub_motion_eval(m, 0.5 - 1e-12, a);
    pl_hub_motion_eval(m, 0.5 + 1e-12, b);
    assert_true(fabs(a[2] - b[2]) < 1e-9);
    pl_hub_motion_eval(m, 2.0, th); /* after the end: at the end rate, no acceleration */
    assert_true(fabs(th[0] - A) < 1e-4 && fabs(th[1]) < 1e-3 && th[2] == 0.0);
    pl_hub_motion_free(m);
    pl_test_rmdir(dir);
}

static void bad_specs(void **state)
{
    (void)state;
    char dir[256], path[300], spec[320];
    pl_test_tmpdir(dir, sizeof dir);
    static const struct {
        const char *spec, *says;
    } bad[] = {
        {"", "unknown hub motion"},
        {"spin:6,15", "unknown hub motion"},
        {"spinup:6", "T is missing"},
        {"spinup:x,15", "OMEGA is not a finite number"},
        {"spinup:6,", "T is not a finite number"},
        {"spinup:6,15,1", "too many values"},
        {"spinup:6,0", "T = 0 s (allowed: 1e-6 to 1e9 s)"},
        {"spinup:6,2e9", "T = 2e+09 s"},
        {"cycloid:1,-2", "T = -2 s"},
        {"cycloid:nan,1", "ANGLE is not a finite number"},
        {"cycloid:1e9,1", "out of range"},
        {"table:", "FILE is missing"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        pl_hub_motion *m = (pl_hub_motion *)&m;
        pl_error e = {0};
        assert_int_equal(pl_hub_motion_parse(bad[i].spec, &m, &e), PL_E_INVALID);
        assert_null(m);
        if (!strstr(e.message, bad[i].says)) fprintf(stderr, "%s -> %s\n", bad[i].spec, e.message);
        assert_non_null(strstr(e.message, bad[i].says));
        assert_null(strchr(e.message, '\n'));
    }
    static const struct {
        const char *text, *says;
    } tables[] = {
        {"0,1\n", "1 rows"},
        {"0.5,1\n1,2\n", "first row is at t = 0.5 s"},
        {"0,1\n0,2\n", "csv:2"},
        {"0,1\n1,x\n", "csv:2"},
    };
    for (size_t i = 0; i < sizeof tables / sizeof tables[0]; i++) {
        snprintf(path, sizeof path, "%s/t%zu.csv", dir, i);
        assert_int_equal(pl_test_write_file(path, tables[i].text), 0);
        snprintf(spec, sizeof spec, "table:%s", path);
        pl_hub_motion *m = NULL;
        pl_error e = {0};
        assert_int_equal(pl_hub_motion_parse(spec, &m, &e), PL_E_INVALID);
        assert_null(m);
        if (!strstr(e.message, tables[i].says)) fprintf(stderr, "%s -> %s\n", tables[i].text, e.message);
        assert_non_null(strstr(e.message, tables[i].says));
    }
    snprintf(spec, sizeof spec, "table:%s/none.csv", dir);
    pl_hub_motion *m = NULL;
    pl_error e = {0};
    assert_int_not_equal(pl_hub_motion_parse(spec, &m, &e), PL_OK);
    assert_null(m);
    pl_test_rmdir(dir);
}

/* ---- runs ------------------------------------------------------------------------------------ */

#define MAXR 40001
typedef struct rows {
    int n;
    double t[MAXR], tip[MAXR], tau[MAXR], rate[MAXR], energy[MAXR], theta[MAXR];
} rows;

static int keep(const pl_sim_row *r, void *user)
{
    rows *w = user;
    if (w->n < MAXR) {
        w->t[w->n] = r->t;
        w->tip[w->n] = r->y[PL_OUT_TIP];
        w->tau[w->n] = r->u[PL_IN_TORQUE];
        w->rate[w->n] = r->qdot[0];
        w->theta[w->n] = r->q[0];
        w->energy[w->n] = r->energy;
        w->n++;
    }
    return 0;
}

static pl_status run(const pl_system *s, const char *spec, double t_end, double dt, int linear, rows *w,
                     pl_error *e)
{
    pl_hub_motion *m = parse_ok(spec);
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = t_end;
    o.dt_out = dt;
    o.rtol = 1e-10;
    o.linear = linear;
    o.hub_motion = m;
    w->n = 0;
    pl_status st = pl_simulate(s, &o, keep, w, NULL, e);
    pl_hub_motion_free(m);
    return st;
}

static pl_system *build(const pl_params *p, pl_model_kind kind, int size, int stiff)
{
    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = kind;
    mo.size = size;
    mo.stiffening = stiff;
    pl_system *s = NULL;
    pl_error e = {0};
    assert_int_equal(pl_system_build(p, &mo, &s, &e), PL_OK);
    return s;
}

/* The linearized prescribed motion (a slow, small cycloid: the small-rate limit) against the
 * hub-pinned beam of the linearized torque-driven model, M_ee w'' + K_ee w = -M_e0 theta''(t),
 * theta'' = (2 pi A/T^2) sin(2 pi t/T), solved by the matrix exponential of the beam with the
 * sine and cosine as two more states (then free after T); the torque against
 * M_00 theta'' + M_0e w''. Paper's robot, AMM with 4 modes. */
static void linear_limit_expm(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = build(&p, PL_MODEL_AMM, 4, 0);
    int n = pl_system_ndof(s), ne = n - 1, nx = 2 * ne + 2;
    double M[25], K[25];
    pl_error e = {0};
    assert_int_equal(pl_system_dense(s, 5, M, NULL, K, NULL, NULL, &e), PL_OK);
    const double A = 0.02, T = 0.8, om = 2.0 * PI / T, acc = 2.0 * PI * A / (T * T);
    /* Mi = M_ee^-1 [K_ee, M_e0] */
    double Mee[16], R[20];
    for (int j = 0; j < ne; j++)
        for (int i = 0; i < ne; i++) Mee[j * ne + i] = M[(j + 1) * n + i + 1], R[j * ne + i] = K[(j + 1) * n + i + 1];
    for (int i = 0; i < ne; i++) R[ne * ne + i] = M[i + 1];
    int piv[4];
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, ne, ne + 1, Mee, ne, piv, R, ne), 0);
    double Af[100] = {0}, Ab[100] = {0}, E[100];
    for (int i = 0; i < ne; i++) {
        Af[(ne + i) * nx + i] = 1.0; /* w' */
        for (int j = 0; j < ne; j++) Af[j * nx + ne + i] = -R[j * ne + i];
    }
    memcpy(Ab, Af, sizeof Af);
    for (int i = 0; i < ne; i++) Af[(2 * ne) * nx + ne + i] = -R[ne * ne + i] * acc; /* sin state */
    Af[(2 * ne + 1) * nx + 2 * ne] = om;                                               /* s' = om c */
    Af[(2 * ne) * nx + 2 * ne + 1] = -om;                                              /* c' = -om s */
    rows *w = malloc(sizeof *w);
    assert_int_equal(run(s, "cycloid:0.02,0.8", 1.6, 0.02, 1, w, &e), PL_OK);
    assert_int_equal(w->n, 81);
    double XT[10] = {0}, peak = 0.0, err_tip = 0.0, err_tau = 0.0, peak_tau = 0.0;
    for (int k = 1; k < w->n; k++) {
        double t = w->t[k], X[10] = {0}, X0[10] = {0};
        if (t <= T + 1e-12) {
            X0[2 * ne + 1] = 1.0;
            assert_int_equal(pl_c2d(nx, 0, Af, NULL, t, E, NULL, &e), PL_OK);
        } else {
            memcpy(X0, XT, sizeof X0);
            X0[2 * ne] = X0[2 * ne + 1] = 0.0;
            assert_int_equal(pl_c2d(nx, 0, Ab, NULL, t - T, E, NULL, &e), PL_OK);
        }
        for (int j = 0; j < nx; j++)
            for (int i = 0; i < nx; i++) X[i] += E[j * nx + i] * X0[j];
        if (fabs(t - T) < 1e-12) memcpy(XT, X, sizeof XT);
        double q[5] = {0}, y[8], th[3];
        pl_hub_motion *m = parse_ok("cycloid:0.02,0.8");
        pl_hub_motion_eval(m, t, th);
        pl_hub_motion_free(m);
        q[0] = th[0];
        for (int i = 0; i < ne; i++) q[i + 1] = X[i];
        pl_system_outputs(s, q, y);
        /* tau = M_00 theta'' + M_0e w'', w'' = -Mi (K w + M_e0 theta'') */
        double tau = M[0] * th[2];
        for (int i = 0; i < ne; i++) {
            double wdd = -R[ne * ne + i] * th[2];
            for (int j = 0; j < ne; j++) wdd -= R[j * ne + i] * X[j];
            tau += M[(i + 1) * n] * wdd;
        }
        peak = fmax(peak, fabs(y[PL_OUT_TIP]));
        peak_tau = fmax(peak_tau, fabs(tau));
        err_tip = fmax(err_tip, fabs(w->tip[k] - y[PL_OUT_TIP]));
        err_tau = fmax(err_tau, fabs(w->tau[k] - tau));
        assert_rel_floor(w->theta[k], th[0], 1e-7, A);
    }
    assert_true(peak > 1e-4); /* the beam does move */
    assert_true(err_tip < 1e-6 * peak);
    assert_true(err_tau < 1e-6 * peak_tau);
    /* the nonlinear equations at this small rate (0.05 rad/s): the same within 0.01 % of the peak */
    rows *v = malloc(sizeof *v);
    assert_int_equal(run(s, "cycloid:0.02,0.8", 1.6, 0.02, 0, v, &e), PL_OK);
    double dmax = 0.0;
    for (int k = 0; k < v->n; k++) dmax = fmax(dmax, fabs(v->tip[k] - w->tip[k]));
    assert_true(dmax < 1e-4 * peak);
    free(v);
    free(w);
    pl_system_free(s);
}

/* The work of the realizing torque, int tau theta' dt (Simpson), equals the change of the
 * total energy (kinetic with the hub term, strain) with the stiffening on: Kane's beam on a
 * massless hub, where the elastic energy is a measurable part of the total. */
static void work_energy(void **state)
{
    (void)state;
    pl_params p;
    pl_error e = {0};
    assert_int_equal(pl_config_load(KANE, &p, &e), PL_OK);
    p.hub_inertia = 0.0;
    pl_system *s = build(&p, PL_MODEL_AMM, 5, 1);
    rows *w = malloc(sizeof *w);
    assert_int_equal(run(s, "spinup:6,15", 20.0, 0.005, 0, w, &e), PL_OK);
    assert_int_equal(w->n, 4001);
    double W = 0.0;
    for (int k = 0; k + 2 < w->n; k += 2)
        W += (w->t[k + 2] - w->t[k]) / 6.0 *
             (w->tau[k] * w->rate[k] + 4.0 * w->tau[k + 1] * w->rate[k + 1] + w->tau[k + 2] * w->rate[k + 2]);
    double dE = w->energy[w->n - 1] - w->energy[0];
    pl_derived d;
    pl_params_derive(&p, &d);
    double rigid = 0.5 * d.J_total * 36.0; /* the rigid beam's energy at 6 rad/s */
    assert_rel(W, dE, 1e-9);
    /* the balance sees the elastic part: the rigid energy misses it by 5e-4 */
    assert_true(fabs(dE - rigid) > 1e-5 * rigid);
    free(w);
    pl_system_free(s);
}

/* Kane, Ryan and Banerjee's spin-up (6 rad/s over 15 s): FEM (10 elements) and AMM (5 modes)
 * with the stiffening agree, the tip deflection peaks near t = 7 s at about -0.575 m (the
 * large-deformation references; this linear-elastic model with the second-order axial
 * foreshortening is within 1 % of them), and after the spin-up stays within a few mm. Without
 * the stiffening the run stops with the divergence message. */
static void kane_spinup(void **state)
{
    (void)state;
    pl_params p;
    pl_error e = {0};
    assert_int_equal(pl_config_load(KANE, &p, &e), PL_OK);
    pl_system *fem = build(&p, PL_MODEL_FEM, 10, 1), *amm = build(&p, PL_MODEL_AMM, 5, 1);
    rows *a = malloc(sizeof *a), *f = malloc(sizeof *f);
    assert_int_equal(run(fem, "spinup:6,15", 20.0, 0.01, 0, f, &e), PL_OK);
    assert_int_equal(run(amm, "spinup:6,15", 20.0, 0.01, 0, a, &e), PL_OK);
    assert_int_equal(a->n, f->n);
    double peak = 0.0, tpk = 0.0, diff = 0.0, after = 0.0;
    for (int k = 0; k < f->n; k++) {
        if (fabs(f->tip[k]) > fabs(peak)) peak = f->tip[k], tpk = f->t[k];
        diff = fmax(diff, fabs(f->tip[k] - a->tip[k]));
        if (f->t[k] >= 15.0) after = fmax(after, fabs(f->tip[k]));
    }
    assert_true(peak < 0.0);
    assert_rel(peak, -0.575, 0.01);
    assert_true(tpk > 6.0 && tpk < 8.0);
    assert_true(diff < 1e-3 * fabs(peak)); /* AMM and FEM: 0.1 % of the peak */
    assert_true(after < 5e-3);
    pl_system_free(fem);
    pl_system_free(amm);

    pl_system *conv = build(&p, PL_MODEL_FEM, 10, 0);
    pl_status st = run(conv, "spinup:6,15", 20.0, 0.01, 0, f, &e);
    assert_int_equal(st, PL_E_NUMERIC);
    assert_non_null(strstr(e.message, "diverged"));
    assert_non_null(strstr(e.message, "--stiffening"));
    assert_true(f->n > 100 && f->t[f->n - 1] < 15.0);
    pl_system_free(conv);
    free(a);
    free(f);
}

/* The stepping API with a prescribed motion: advancing to t = 7 s gives pl_simulate's row
 * there, the torque in pl_sim_inputs, and a reset to t = 0 starts the motion again. */
static void stepping_api(void **state)
{
    (void)state;
    pl_params p;
    pl_error e = {0};
    assert_int_equal(pl_config_load(KANE, &p, &e), PL_OK);
    pl_system *s = build(&p, PL_MODEL_AMM, 5, 1);
    rows *w = malloc(sizeof *w);
    assert_int_equal(run(s, "spinup:6,15", 7.0, 0.5, 0, w, &e), PL_OK);
    pl_hub_motion *m = parse_ok("spinup:6,15");
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.rtol = 1e-10;
    o.hub_motion = m;
    pl_sim *sim = NULL;
    assert_int_equal(pl_sim_create(s, &o, &sim, &e), PL_OK);
    for (int pass = 0; pass < 2; pass++) {
        assert_int_equal(pl_sim_advance(sim, 7.0, &e), PL_OK);
        assert_rel(pl_sim_outputs(sim)[PL_OUT_TIP], w->tip[w->n - 1], 1e-6);
        assert_rel(pl_sim_inputs(sim)[PL_IN_TORQUE], w->tau[w->n - 1], 1e-6);
        assert_rel(pl_sim_q(sim)[0], w->theta[w->n - 1], 1e-9);
        assert_int_equal(pl_sim_reset(sim, 0.0, NULL, NULL, &e), PL_OK);
        assert_true(fabs(pl_sim_q(sim)[0]) < 1e-15 && fabs(pl_sim_qdot(sim)[0]) < 1e-15);
    }
    pl_sim_free(sim);
    pl_hub_motion_free(m);
    free(w);
    pl_system_free(s);
}

static int never(double t, const double *q, const double *qd, const double *y, double *u, void *user)
{
    (void)q, (void)qd, (void)t, (void)y, (void)u, (void)user;
    return 0;
}

static void refusals(void **state)
{
    (void)state;
    pl_params p;
    pl_params_default(&p);
    pl_system *s = build(&p, PL_MODEL_AMM, 3, 0);
    pl_hub_motion *m = parse_ok("cycloid:1,1");
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.hub_motion = m;
    pl_signal *sig[8] = {0};
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("step:1", &sig[0], &e), PL_OK);
    o.inputs = (const pl_signal *const *)sig;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "torque signal"));
    o.inputs = NULL;
    pl_controller *k = NULL;
    assert_int_equal(pl_controller_parse(s, "pd:10,1,0.5", &k, &e), PL_OK);
    o.ctrl = k;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "controller on the torque"));
    o.ctrl = NULL;
    o.controller = never; /* a callback may drive the voltages: accepted */
    o.t_end = 0.01;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_OK);
    pl_controller_free(k);
    pl_signal_free(sig[0]);
    pl_system_free(s);

    pl_model_options mo;
    pl_model_options_default(&mo);
    mo.kind = PL_MODEL_AMM;
    mo.size = 3;
    mo.spin_rate = 2.0;
    assert_int_equal(pl_system_build(&p, &mo, &s, &e), PL_OK);
    pl_sim_options_default(&o);
    o.hub_motion = m;
    assert_int_equal(pl_simulate(s, &o, NULL, NULL, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "spin rate"));
    pl_system_free(s);
    pl_hub_motion_free(m);

    /* the estimate refuses the dense FEM sizes the build refuses */
    pl_model_options_default(&mo);
    mo.size = 600;
    mo.spin_rate = 1.0;
    double bytes = 0.0;
    pl_error e1 = {0}, e2 = {0};
    assert_int_equal(pl_system_estimate(&p, &mo, &bytes, &e1), PL_E_INVALID);
    assert_int_equal(pl_system_build(&p, &mo, &s, &e2), PL_E_INVALID);
    assert_string_equal(e1.message, e2.message);
    mo.stiffening = 1;
    assert_int_equal(pl_system_estimate(&p, &mo, &bytes, &e1), PL_OK);
}

/* A torque-driven steady spin of a straight beam (the elastic tip rate nothing but rounding):
 * the root finding of the tip extrema used to stop with "root found at and very near t". */
static void steady_spin_roots(void **state)
{
    (void)state;
    char out[BUF], err[BUF];
    int rc = pl_test_cli("simulate -c " KANE " --model fem --elements 10 --stiffening --omega0 6 --torque 0 "
                         "--t-end 2 --summary", out, sizeof out, err, sizeof err);
    if (rc) fprintf(stderr, "%s", err);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "t_reached_s           2\n"));
}

static double csv_col(const char *line, int col)
{
    const char *p = line;
    for (int i = 0; i < col && p; i++) {
        p = strchr(p, ',');
        if (p) p++;
    }
    return p ? atof(p) : NAN;
}

static void cli(void **state)
{
    (void)state;
    char dir[256], args[1024], out[BUF], err[BUF];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(args, sizeof args,
             "simulate -c " KANE " --model fem --elements 10 --stiffening --hub-motion spinup:6,15 --t-end 20 "
             "--dt-out 0.5 -o %s/fem.csv", dir);
    assert_int_equal(pl_test_cli(args, out, sizeof out, err, sizeof err), 0);
    snprintf(args, sizeof args, "%s/fem.csv", dir);
    char *text = pl_test_read_file(args, NULL);
    assert_non_null(text);
    assert_non_null(strstr(text, "t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J,tau_Nm"));
    const char *l7 = strstr(text, "\n7,");
    assert_non_null(l7);
    assert_rel(csv_col(l7 + 1, 3), -0.5718, 2e-3);
    assert_rel(csv_col(l7 + 1, 2), 6.0 / 15.0 * (7.0 - 15.0 / (2.0 * PI) * sin(2.0 * PI * 7.0 / 15.0)), 1e-8);
    /* the torque: about the hub inertia 1e9 kg m^2 times theta'' */
    assert_rel(csv_col(l7 + 1, 7), 1e9 * 6.0 / 15.0 * (1.0 - cos(2.0 * PI * 7.0 / 15.0)), 1e-3);
    free(text);
    snprintf(args, sizeof args,
             "simulate -c " KANE " --model amm --modes 5 --stiffening --hub-motion spinup:6,15 --t-end 20 --summary");
    assert_int_equal(pl_test_cli(args, out, sizeof out, err, sizeof err), 0);
    assert_non_null(strstr(out, "peak_tip_m            -0.574"));

    /* the conventional model: one line, exit 1, no file */
    snprintf(args, sizeof args,
             "simulate -c " KANE " --model fem --elements 10 --hub-motion spinup:6,15 --t-end 20 -o %s/conv.csv", dir);
    assert_int_equal(pl_test_cli(args, out, sizeof out, err, sizeof err), 1);
    assert_non_null(strstr(err, "diverged"));
    assert_non_null(strstr(err, "add --stiffening"));
    assert_ptr_equal(strchr(err, '\n'), err + strlen(err) - 1);
    snprintf(args, sizeof args, "%s/conv.csv", dir);
    assert_false(pl_test_file_exists(args));

    static const struct {
        const char *opts, *says;
    } bad[] = {
        {"--hub-motion spinup:6,15 --torque step:1", "--hub-motion and --torque"},
        {"--hub-motion spinup:6,15 --omega0 1", "--hub-motion and --omega0"},
        {"--hub-motion spinup:6,15 --controller pd:1,1,0 --reference step:1", "--hub-motion and --reference"},
        {"--hub-motion spinup:6,15 --controller pd:1,1,0", "controller on the torque"},
        {"--hub-motion spinup:6", "--hub-motion = spinup:6: T is missing"},
        {"--hub-motion table:/nonexistent/x.csv", "--hub-motion = "},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(args, sizeof args, "simulate -c " KANE " --model amm --modes 2 %s -o %s/bad.csv", bad[i].opts, dir);
        int rc = pl_test_cli(args, out, sizeof out, err, sizeof err);
        if (!strstr(err, bad[i].says)) fprintf(stderr, "%s -> %s", bad[i].opts, err);
        assert_int_equal(rc, 2);
        assert_non_null(strstr(err, bad[i].says));
        snprintf(args, sizeof args, "%s/bad.csv", dir);
        assert_false(pl_test_file_exists(args));
    }
    pl_test_rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(spinup_laws),       cmocka_unit_test(table_spline), cmocka_unit_test(bad_specs),
        cmocka_unit_test(linear_limit_expm), cmocka_unit_test(work_energy),  cmocka_unit_test(kane_spinup),
        cmocka_unit_test(stepping_api),      cmocka_unit_test(refusals),     cmocka_unit_test(steady_spin_roots),
        cmocka_unit_test(cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
