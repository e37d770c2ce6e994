/* Sensors and named outputs: every named output against a direct evaluation (deflections,
 * finite differences, a dense solve, a simulation); patch charges and open-circuit voltages
 * against the closed forms of the statically determinate cantilever and across the AMM, the
 * reduced FEM and the full FEM's electrical coordinates; the stiffening of an open-circuit
 * sensor against a dense constrained eigenproblem; bad names; the CLI's --output. */
#define _POSIX_C_SOURCE 200809L
#include "support.h"

#include <cjson/cJSON.h>
#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* Table 1 with the patch roles of `roles` ('a' actuator, 's' sensor, 'b' both; one per patch). */
static void params_roles(pl_params *p, const char *roles)
{
    pl_params_default(p);
    for (int k = 0; roles[k] && k < p->n_patches; k++)
        p->patch[k].role = roles[k] == 's'   ? PL_PATCH_SENSOR
                           : roles[k] == 'b' ? PL_PATCH_BOTH
                                             : PL_PATCH_ACTUATOR;
}

static pl_system *build_roles(pl_model_kind kind, int size, const char *roles)
{
    pl_params p;
    params_roles(&p, roles);
    return pl_test_build(&p, kind, size);
}

static pl_output *output(const pl_system *s, const char *name)
{
    pl_output *o = NULL;
    pl_error e = {0};
    pl_status st = pl_output_parse(s, name, &o, &e);
    if (st) print_error("%s: %s\n", name, e.message);
    assert_int_equal(st, PL_OK);
    assert_non_null(o);
    return o;
}

/* A deterministic state with every coordinate of the order of its static scale. */
static void state(const pl_system *s, double *q, double *qd, double *u, unsigned seed)
{
    int n = pl_system_ndof(s);
    for (int i = 0; i < n; i++) {
        seed = seed * 1103515245u + 12345u;
        double r = ((seed >> 8) & 0xffff) / 65536.0 - 0.5;
        int elec = pl_system_dof_is_electrical(s, i);
        q[i] = elec ? 1e-6 * r : 1e-3 * r;
        qd[i] = elec ? 3e-5 * r : 0.02 * (r + 0.1);
    }
    for (int j = 0; u && j < pl_system_ninputs(s); j++) u[j] = 0.1 * (j + 1) * (j % 2 ? -1.0 : 1.0);
}

/* ---- closed forms of the cantilever, hub held (Table 1, L = 1 m, no tip mass) ----------- */

/* int_xa^xb (L^3/3 - x L^2/2 + x^3/6) dx: the bending moment -rho_L alpha (...) of the inertial
 * load rho_L alpha x of a hub accelerating at alpha, integrated over a patch (L = 1). */
static double inertial_moment_integral(double xa, double xb)
{
    double F = 0.0;
    for (int s = 0; s < 2; s++) {
        double x = s ? xb : xa, v = x / 3.0 - x * x / 4.0 + x * x * x * x / 24.0;
        F += s ? v : -v;
    }
    return F;
}

/* ---- named outputs against direct evaluations -------------------------------------------- */

static void check_outputs_of(pl_system *s)
{
    const pl_params *p = pl_system_params(s);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
    double L = p->length, e = -(p->a / 2 + p->c1);
    double *q = calloc((size_t)n, sizeof(double)), *qd = calloc((size_t)n, sizeof(double));
    double *qdd = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)nu, sizeof(double));
    double y[64];
    pl_error err = {0};
    state(s, q, qd, u, 7u);
    pl_system_outputs(s, q, y);
    pl_output *o = output(s, "theta");
    assert_true(pl_output_eval(o, q, qd, NULL, u) == q[0]);
    pl_output_free(o);
    o = output(s, "hub_rate");
    assert_true(pl_output_eval(o, q, qd, NULL, u) == qd[0]);
    assert_null(pl_output_row(o, PL_OUTPUT_Q));
    pl_output_free(o);
    o = output(s, "tip");
    assert_rel(pl_output_eval(o, q, NULL, NULL, NULL), y[PL_OUT_TIP], 1e-12);
    pl_output_free(o);
    o = output(s, "strain");
    assert_rel(pl_output_eval(o, q, NULL, NULL, NULL), y[PL_OUT_STRAIN], 1e-12);
    pl_output_free(o);
    /* tip_abs = L theta + w(L) from the deflection */
    double wL, cL;
    assert_int_equal(pl_system_deflection(s, q, L, &wL, &cL, &err), PL_OK);
    o = output(s, "tip_abs");
    assert_rel(pl_output_eval(o, q, NULL, NULL, NULL), L * q[0] + wL, 1e-12);
    pl_output_free(o);
    /* strain@X against central differences of w(x) (h = 1e-4 m: truncation and rounding well
     * below 1e-5 for the AMM's smooth modes and exact for the FEM's cubics); @0 is the root */
    static const double xs[] = {0.1, 0.3, 0.77, 0.9};
    for (size_t k = 0; k < sizeof xs / sizeof xs[0]; k++) {
        char name[32];
        snprintf(name, sizeof name, "strain@%g", xs[k]);
        double h = 1e-4, w0, w1, w2, c;
        assert_int_equal(pl_system_deflection(s, q, xs[k] - h, &w0, &c, &err), PL_OK);
        assert_int_equal(pl_system_deflection(s, q, xs[k], &w1, &c, &err), PL_OK);
        assert_int_equal(pl_system_deflection(s, q, xs[k] + h, &w2, &c, &err), PL_OK);
        o = output(s, name);
        assert_string_equal(pl_output_unit(o), "1");
        assert_rel(pl_output_eval(o, q, NULL, NULL, NULL), e * (w0 - 2 * w1 + w2) / (h * h), 1e-5);
        pl_output_free(o);
    }
    o = output(s, "strain@0");
    assert_rel(pl_output_eval(o, q, NULL, NULL, NULL), y[PL_OUT_STRAIN], 1e-12);
    pl_output_free(o);
    /* the linear acceleration against a dense solve M q'' = B u - K q - D q' */
    double *M = calloc((size_t)n * n, sizeof(double)), *K = calloc((size_t)n * n, sizeof(double));
    double *D = calloc((size_t)n * n, sizeof(double)), *B = calloc((size_t)n * nu, sizeof(double));
    double *rhs = calloc((size_t)n, sizeof(double));
    assert_int_equal(pl_system_dense(s, n, M, D, K, B, NULL, &err), PL_OK);
    for (int i = 0; i < n; i++) {
        double v = 0.0;
        for (int j = 0; j < nu; j++) v += B[i + (size_t)n * j] * u[j];
        for (int j = 0; j < n; j++) v -= K[i + (size_t)n * j] * q[j] + D[i + (size_t)n * j] * qd[j];
        rhs[i] = v;
    }
    assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', n, 1, M, n, rhs, n), 0);
    assert_int_equal(pl_system_acceleration(s, q, qd, u, 1, qdd, &err), PL_OK);
    double amax = 0.0;
    for (int i = 0; i < n; i++) amax = fmax(amax, fabs(rhs[i]));
    for (int i = 0; i < n; i++)
        if (!pl_system_dof_is_electrical(s, i)) assert_rel_floor(qdd[i], rhs[i], 1e-7, 1e-6 * amax);
    /* tip_acc = L theta'' + w''(L): its row on q'' is tip_abs's */
    o = output(s, "tip_acc");
    assert_null(pl_output_row(o, PL_OUTPUT_Q));
    double wdd;
    assert_int_equal(pl_system_deflection(s, qdd, L, &wdd, &cL, &err), PL_OK);
    assert_rel(pl_output_eval(o, q, qd, qdd, u), L * qdd[0] + wdd, 1e-12);
    assert_string_equal(pl_output_unit(o), "m/s^2");
    pl_output_free(o);
    free(M);
    free(K);
    free(D);
    free(B);
    free(rhs);
    free(q);
    free(qd);
    free(qdd);
    free(u);
}

static void outputs_direct(void **state_)
{
    (void)state_;
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    int sizes[3] = {8, 8, 4};
    for (int m = 0; m < 3; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], sizes[m]);
        check_outputs_of(s);
        pl_system_free(s);
    }
    pl_system *s = build_roles(PL_MODEL_FEM, 8, "sa");
    check_outputs_of(s);
    pl_system_free(s);
}

/* Rows of a row record while simulating (for the acceleration check below). */
typedef struct rows {
    int n, nq, nu, cap;
    double *t, *q, *qd, *u;
} rows;

static int keep_rows(const pl_sim_row *r, void *user)
{
    rows *c = user;
    if (c->n >= c->cap) return 1;
    c->t[c->n] = r->t;
    memcpy(&c->q[(size_t)c->n * c->nq], r->q, sizeof(double) * (size_t)c->nq);
    memcpy(&c->qd[(size_t)c->n * c->nq], r->qdot, sizeof(double) * (size_t)c->nq);
    memcpy(&c->u[(size_t)c->n * c->nu], r->u, sizeof(double) * (size_t)c->nu);
    c->n++;
    return 0;
}

/* The nonlinear acceleration (and tip_acc) against central differences of the simulated rates,
 * extrapolated (Richardson, spacings h and 2h: error O(h^4)). */
static void acceleration_matches_simulation(void **state_)
{
    (void)state_;
    pl_system *s = pl_test_build(NULL, PL_MODEL_AMM, 4);
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
    pl_signal *tau = NULL;
    pl_error e = {0};
    assert_int_equal(pl_signal_parse("sine:2,3", &tau, &e), PL_OK);
    const pl_signal *sig[8] = {tau};
    double qd0[8] = {3.0}; /* a fast hub: the centripetal terms count */
    pl_sim_options o;
    pl_sim_options_default(&o);
    o.t_end = 0.02;
    o.dt_out = 1e-4;
    o.rtol = 1e-12;
    o.atol = 1e-14;
    o.inputs = sig;
    o.qdot0 = qd0;
    rows r = {0,
              n,
              nu,
              400,
              calloc(400, sizeof(double)),
              calloc(400 * (size_t)n, sizeof(double)),
              calloc(400 * (size_t)n, sizeof(double)),
              calloc(400 * (size_t)nu, sizeof(double))};
    pl_sim_stats st;
    assert_int_equal(pl_simulate(s, &o, keep_rows, &r, &st, &e), PL_OK);
    assert_true(r.n > 150);
    pl_output *acc = output(s, "tip_acc"), *rate = output(s, "tip_abs");
    double qdd[8], lin[8];
    for (int k = 50; k <= 150; k += 50) {
        double h = r.t[k + 1] - r.t[k];
        assert_int_equal(pl_system_acceleration(s, &r.q[(size_t)k * n], &r.qd[(size_t)k * n],
                                                &r.u[(size_t)k * nu], 0, qdd, &e),
                         PL_OK);
        assert_int_equal(pl_system_acceleration(s, &r.q[(size_t)k * n], &r.qd[(size_t)k * n],
                                                &r.u[(size_t)k * nu], 1, lin, &e),
                         PL_OK);
        double scale = 0.0, diff = 0.0, fderr = 0.0;
        for (int i = 0; i < n; i++) {
            double d1 = (r.qd[(size_t)(k + 1) * n + i] - r.qd[(size_t)(k - 1) * n + i]) / (2 * h);
            double d2 = (r.qd[(size_t)(k + 2) * n + i] - r.qd[(size_t)(k - 2) * n + i]) / (4 * h);
            scale = fmax(scale, fabs(qdd[i]));
            fderr = fmax(fderr, fabs(qdd[i] - (4 * d1 - d2) / 3));
            diff = fmax(diff, fabs(qdd[i] - lin[i]));
        }
        print_message("t = %g s: |q'' - finite differences| = %.3g, |nonlinear - linear| = %.3g of %.3g\n",
                      r.t[k], fderr, diff, scale);
        assert_true(fderr <= 1e-6 * scale);
        assert_true(diff > 100.0 * fderr); /* the nonlinear form is not the linear one here */
        /* tip_acc = d/dt of tip_abs's rate */
        double ya = pl_output_eval(acc, NULL, NULL, qdd, NULL);
        double v[4];
        for (int j = 0; j < 4; j++)
            v[j] = pl_output_eval(rate, &r.qd[(size_t)(k - 2 + j + (j >= 2)) * n], NULL, NULL, NULL);
        double d1 = (v[2] - v[1]) / (2 * h), d2 = (v[3] - v[0]) / (4 * h);
        assert_rel_floor(ya, (4 * d1 - d2) / 3, 1e-6, scale);
    }
    pl_output_free(acc);
    pl_output_free(rate);
    free(r.t);
    free(r.q);
    free(r.qd);
    free(r.u);
    pl_signal_free(tau);
    pl_system_free(s);
}

/* ---- bad names --------------------------------------------------------------------------- */

static void bad_names(void **state_)
{
    (void)state_;
    pl_system *s = build_roles(PL_MODEL_FEM, 8, "asba");
    static const struct {
        const char *name, *why;
    } bad[] = {
        {"voltage:1", "patch 1 is an actuator"},
        {"voltage:4", "role sensor or both: 2, 3"},
        {"strain@2", "beyond the tip"},
        {"strain@-0.1", "before the hub"},
        {"strain@abc", "not a number"},
        {"strain@", "not a number"},
        {"strain@0.5m", "not a number"},
        {"strain@ 0.5", "not a number"},
        {"strain@nan", "not a number"},
        {"charge:9", "no patch 9 (allowed: K = 1 to 4"},
        {"charge:0", "not a patch number"},
        {"charge:01", "not a patch number"},
        {"charge:", "not a patch number"},
        {"charge:-1", "not a patch number"},
        {"voltage:1x", "not a patch number"},
        {"Theta", "unknown"},
        {"tip_accel", "unknown"},
        {"", "empty name"},
        {"strain@0.00000000000000000000000000001", "name too long"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        pl_output *o = (pl_output *)&o;
        pl_error e = {0};
        pl_status st = pl_output_parse(s, bad[i].name, &o, &e);
        char prefix[80];
        snprintf(prefix, sizeof prefix, "output '%.20s", bad[i].name);
        int ok = st == PL_E_INVALID && o == NULL && !strncmp(e.message, prefix, strlen(prefix)) &&
                 strstr(e.message, bad[i].why) && strstr(e.message, "(allowed: ") && !strchr(e.message, '\n');
        if (!ok) print_error("%s: status %d, message '%s'\n", bad[i].name, (int)st, e.message);
        assert_true(ok);
    }
    pl_system_free(s);
    /* no patches at all */
    pl_params p;
    pl_params_default(&p);
    p.n_patches = 0;
    s = pl_test_build(&p, PL_MODEL_AMM, 3);
    pl_output *o = NULL;
    pl_error e = {0};
    assert_int_equal(pl_output_parse(s, "charge:1", &o, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "the parameters define no patch"));
    pl_system_free(s);
    /* the CLI names the option and refuses with exit status 2 */
    char out[4096], err[4096];
    assert_int_equal(
        pl_test_cli("bode --model amm --input torque --output charge:9", out, sizeof out, err, sizeof err),
        2);
    assert_non_null(strstr(err, "--output 'charge:9': no patch 9"));
    assert_int_equal(
        pl_test_cli("simulate --model fem --elements 4 --output strain@2", out, sizeof out, err, sizeof err),
        2);
    assert_non_null(strstr(err, "--output 'strain@2'"));
    assert_int_equal(pl_test_cli("export --model amm --format json -o - --output voltage:2", out, sizeof out,
                                 err, sizeof err),
                     2);
    assert_non_null(strstr(err, "patch 2 is an actuator"));
    assert_int_equal(
        pl_test_cli("bode --model pde --input torque --output tip_acc", out, sizeof out, err, sizeof err), 2);
    assert_non_null(strstr(err, "not for --model pde"));
}

/* ---- charges -------------------------------------------------------------------------------- */

/* Response at f (Hz) of input `in` to the named output. */
static double complex response(const pl_system *s, int in, const char *name, double f)
{
    pl_output *o = output(s, name);
    double re, im;
    int sing = 0;
    pl_error e = {0};
    pl_status st = pl_freqresp_output(s, in, o, &f, 1, &re, &im, &sing, &e);
    if (st) print_error("%s: %s\n", name, e.message);
    assert_int_equal(st, PL_OK);
    assert_int_equal(sing, 0);
    pl_output_free(o);
    return re + I * im;
}

/* Below the first resonance (3.3855 Hz) the charge of a shorted patch under the hub torque is
 * the quasi-static Q = -(b h_L/beta_L)(w'(x_b) - w'(x_a)) of the cantilever under the inertial
 * load of alpha = tau/J_total: EI* w'' = -rho_L alpha (L^3/3 - x L^2/2 + x^3/6). The reduced
 * FEM's condensed charge equals the full FEM's electrical coordinates to 1e-6 (measured 1e-11;
 * the electrical inertia is (k_e L)^2 = 3e-19 omega^2 away); the AMM (10 modes) agrees with the
 * FEM (16 elements) to their truncation errors (measured 1.7e-6 for patch 1, 4.7e-5 for patch
 * 4, where the charge is 28 times smaller), both with the closed form to 1e-4 at 1 mHz. */
static void charge_low_frequency(void **state_)
{
    (void)state_;
    pl_system *amm = pl_test_build(NULL, PL_MODEL_AMM, 10), *fem = pl_test_build(NULL, PL_MODEL_FEM, 16);
    pl_system *full = pl_test_build(NULL, PL_MODEL_FEM_FULL, 16);
    const pl_params *p = pl_system_params(fem);
    pl_derived d;
    pl_params_derive(p, &d);
    static const double fs[] = {1e-3, 0.01, 0.1, 1.0, 2.5};
    for (int k = 1; k <= 4; k++) {
        char name[16];
        snprintf(name, sizeof name, "charge:%d", k);
        for (size_t i = 0; i < sizeof fs / sizeof fs[0]; i++) {
            double complex qf = response(fem, PL_IN_TORQUE, name, fs[i]),
                           qu = response(full, PL_IN_TORQUE, name, fs[i]);
            double complex qa = response(amm, PL_IN_TORQUE, name, fs[i]);
            assert_rel(creal(qf), creal(qu), 1e-6);
            assert_rel(creal(qa), creal(qf), k == 1 ? 1e-5 : 1e-4);
            assert_true(fabs(cimag(qf)) <= 1e-12 * fabs(creal(qf)));
        }
        const pl_patch *pt = &p->patch[k - 1];
        double alpha = 1.0 / d.J_total; /* rad/s^2 per N m */
        double dslope = -d.rho_L * alpha * inertial_moment_integral(pt->x_start, pt->x_end) / d.EI_eff;
        double expect = -(p->b * d.h_L / d.beta_L) * dslope;
        assert_rel(creal(response(fem, PL_IN_TORQUE, name, 1e-3)), expect, 1e-4);
        assert_rel(creal(response(amm, PL_IN_TORQUE, name, 1e-3)), expect, 1e-4);
    }
    /* patch 1: 3.0304e-10 C per N m */
    assert_rel(creal(response(fem, PL_IN_TORQUE, "charge:1", 1e-3)), 3.0304e-10, 1e-4);
    /* a voltage on the patch adds its capacitive charge; the full FEM agrees (its d's carry it) */
    double complex cf = response(fem, 1, "charge:1", 0.01), cu = response(full, 1, "charge:1", 0.01);
    double complex ca = response(amm, 1, "charge:1", 0.01);
    assert_rel(creal(cf), creal(cu), 1e-6);
    assert_rel(creal(ca), pl_patch_capacitance(p, 0), 1e-3); /* C_p plus the small strain part */
    assert_rel(creal(cf), creal(ca), 0.05);                  /* the FEM's capacitance, O(h) */
    pl_system_free(amm);
    pl_system_free(fem);
    pl_system_free(full);
}

/* The exact PDE's charge, the slope difference of its solution across the patch (eq. 31), against
 * the FEM at 256 elements (its discretization error, 5e-10 to 1.5e-6 below the first resonance
 * and below 1e-5 to 100 Hz, measured) and the closed form (1e-6); a voltage on the patch adds
 * C_p V, and the PDE's patches do not couple (the FEM's continuous D couples neighbours: 0.9 % of
 * C_p at 64 elements). */
static void charge_pde(void **state_)
{
    (void)state_;
    pl_params p;
    pl_params_default(&p);
    pl_system *fem = pl_test_build(&p, PL_MODEL_FEM, 256);
    double f[4] = {1e-3, 1.0, 30.0, 100.0}, re[4], im[4];
    pl_error e = {0};
    for (int k = 1; k <= 4; k++) {
        char name[16];
        snprintf(name, sizeof name, "charge:%d", k);
        assert_int_equal(pl_pde_freqresp(&p, PL_IN_TORQUE, PL_OUT_STRAIN + k, 0, f, 4, re, im, NULL, &e),
                         PL_OK);
        for (int i = 0; i < 4; i++) {
            double complex q = response(fem, PL_IN_TORQUE, name, f[i]);
            assert_rel(re[i], creal(q), 1e-5);
        }
        pl_derived d;
        pl_params_derive(&p, &d);
        double expect = (p.b * d.h_L / d.beta_L) * d.rho_L / (d.J_total * d.EI_eff) *
                        inertial_moment_integral(p.patch[k - 1].x_start, p.patch[k - 1].x_end);
        assert_rel(re[0], expect, 1e-6);
    }
    assert_int_equal(pl_pde_freqresp(&p, 1, PL_OUT_STRAIN + 1, 0, f, 1, re, im, NULL, &e), PL_OK);
    assert_rel(re[0], pl_patch_capacitance(&p, 0), 1e-3);
    assert_int_equal(pl_pde_freqresp(&p, 1, PL_OUT_STRAIN + 2, 0, f, 1, re, im, NULL, &e), PL_OK);
    assert_true(fabs(re[0]) < 1e-9 * pl_patch_capacitance(&p, 0));
    /* refusals: with mu_L, a sensor patch, a patch that is not there */
    assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_STRAIN + 1, 1, f, 1, re, im, NULL, &e), PL_E_INVALID);
    assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_STRAIN + 5, 0, f, 1, re, im, NULL, &e), PL_E_INVALID);
    p.patch[1].role = PL_PATCH_SENSOR;
    assert_int_equal(pl_pde_freqresp(&p, 0, PL_OUT_THETA, 0, f, 1, re, im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "patch.2 has role sensor"));
    pl_system_free(fem);
    char out[8192], err[2048];
    assert_int_equal(pl_test_cli("bode --model pde --input torque --output charge:3 --points 3", out,
                                 sizeof out, err, sizeof err),
                     0);
    assert_int_equal(
        pl_test_cli("bode --model pde --input torque --output voltage:3", out, sizeof out, err, sizeof err),
        2);
}

/* The command of the issue: bode fem 16 torque -> charge:1 against fem-full below the first
 * resonance (1e-6) and the AMM (1e-5). */
static int read_bode_csv(const char *text, double *f, double *re, int max)
{
    const char *l = strchr(text, '\n');
    int n = 0;
    while (l && n < max) {
        double mag, ph, im;
        if (sscanf(l + 1, "%lf,%lf,%lf,%lf,%lf", &f[n], &mag, &ph, &re[n], &im) == 5) n++;
        l = strchr(l + 1, '\n');
    }
    return n;
}

static void charge_cli(void **state_)
{
    (void)state_;
    static char out[3][65536];
    char err[4096];
    const char *models[3] = {"fem --elements 16", "fem-full --elements 16", "amm"};
    double f[3][64], re[3][64];
    int n[3];
    for (int m = 0; m < 3; m++) {
        char cmd[256];
        snprintf(cmd, sizeof cmd,
                 "bode --model %s --input torque --output charge:1 --fmin 0.01 --fmax 3 --points 30",
                 models[m]);
        assert_int_equal(pl_test_cli(cmd, out[m], sizeof out[m], err, sizeof err), 0);
        assert_non_null(strstr(out[m], "f_Hz,mag_dB,phase_deg,re,im\n"));
        n[m] = read_bode_csv(out[m], f[m], re[m], 64);
        assert_int_equal(n[m], 30);
    }
    for (int i = 0; i < 30; i++) {
        assert_true(f[0][i] == f[1][i] && f[0][i] < 3.3855);
        assert_rel(re[0][i], re[1][i], 1e-6);
        assert_rel(re[2][i], re[0][i], 1e-5);
    }
}

/* ---- open-circuit voltages ------------------------------------------------------------------ */

/* Static tip force F, hub held: the bending moment m = F (L - x) does not depend on the
 * stiffness, and with b V = beta_L D + h_L w'', m = c_L w'' + h_L D and int_patch D = 0 an open
 * patch reads V = h_L int_patch m dx / (b l c_L); a shorted one has the charge
 * Q = -(b h_L/(beta_L EI*)) int_patch m dx. */
static double static_voltage(const pl_params *p, int k, double F)
{
    pl_derived d;
    pl_params_derive(p, &d);
    double xa = p->patch[k].x_start, xb = p->patch[k].x_end, L = p->length;
    double im = F * (L * (xb - xa) - 0.5 * (xb * xb - xa * xa));
    return d.h_L * im / (p->b * (xb - xa) * d.c_L);
}

static double static_output(const pl_system *s, const char *name, double F)
{
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s);
    double *q = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)nu, sizeof(double));
    pl_error e = {0};
    u[pl_system_input_tipforce(s)] = F;
    assert_int_equal(pl_sim_static_deflection(s, u, q, &e), PL_OK);
    pl_output *o = output(s, name);
    double v = pl_output_eval(o, q, NULL, NULL, u);
    pl_output_free(o);
    free(q);
    free(u);
    return v;
}

/* Patches 1, 2 and 4 open (1 and 2 share a node), 3 shorted. Measured: the AMM (10 modes) within
 * 1.5e-4 (patch 1), 5.3e-4 (patch 2), 3e-5 (the charge of patch 3) and 2.2e-2 (patch 4, at the
 * tip) of the closed forms; the
 * reduced FEM equal to the full FEM's electrical coordinates to 1e-9 and converging at first
 * order in h (the continuous D of eq. 80 cannot jump at an electrode's edge between an open and
 * a shorted patch): 16, 64, 256 elements 1.0 %, 0.26 %, 0.065 % off for patch 1, 2.3 %, 0.55 %,
 * 0.14 % for patch 2, 7.4 %, 1.8 %, 0.45 % for the charge of patch 3 between two open ones. */
static void voltage_static(void **state_)
{
    (void)state_;
    const char *roles = "ssas";
    pl_params p;
    params_roles(&p, roles);
    pl_system *amm = pl_test_build(&p, PL_MODEL_AMM, 10), *full = pl_test_build(&p, PL_MODEL_FEM_FULL, 16);
    int sizes[3] = {16, 64, 256};
    pl_system *fem[3];
    for (int i = 0; i < 3; i++) fem[i] = pl_test_build(&p, PL_MODEL_FEM, sizes[i]);
    double F = 1.0;
    for (int k = 0; k < 4; k++) {
        char name[16];
        snprintf(name, sizeof name, k == 2 ? "charge:%d" : "voltage:%d", k + 1);
        double expect;
        if (k == 2) {
            pl_derived d;
            pl_params_derive(&p, &d);
            double xa = p.patch[k].x_start, xb = p.patch[k].x_end;
            expect = -(p.b * d.h_L / (d.beta_L * d.EI_eff)) * F * ((xb - xa) - 0.5 * (xb * xb - xa * xa));
        } else {
            expect = static_voltage(&p, k, F);
        }
        /* patch 4 reaches the tip, where the open patch bends the beam (w''(L) = -kv V/EI*) and
         * every assumed mode has psi''(L) = 0: the AMM converges as 1/N there */
        assert_rel(static_output(amm, name, F), expect, k == 3 ? 0.05 : 1e-3);
        double vf = static_output(fem[0], name, F);
        assert_rel(static_output(full, name, F), vf, 1e-9);
        double e16 = fabs(vf / expect - 1), e64 = fabs(static_output(fem[1], name, F) / expect - 1);
        double e256 = fabs(static_output(fem[2], name, F) / expect - 1);
        print_message("%s: %.6g expected, amm %.3g, fem 16/64/256 elements %.3g %.3g %.3g off\n", name,
                      expect, static_output(amm, name, F) / expect - 1, e16, e64, e256);
        assert_true(e16 < 0.1);
        assert_true(e64 < e16 / 3.0 && e256 < e64 / 3.0); /* first order */
    }
    /* patch 1: 15625 V per N */
    assert_rel(static_output(amm, "voltage:1", F), 15625.0, 2e-4);
    /* an open patch's charge is -C_K V (the charge a short would let flow) */
    assert_rel(static_output(amm, "charge:1", F),
               -pl_patch_capacitance(&p, 0) * static_output(amm, "voltage:1", F), 1e-12);
    pl_system_free(amm);
    pl_system_free(full);
    for (int i = 0; i < 3; i++) pl_system_free(fem[i]);
}

/* Under the hub torque at 0.01 Hz: the quasi-static open-circuit voltage of patch 2 (1 open, 3
 * both) is h_L int_patch m dx/(b l c_L) with the inertial moment m; the full FEM's electrical
 * coordinates give the reduced FEM's value (1e-6), the AMM the closed form (1e-4). */
static void voltage_low_frequency(void **state_)
{
    (void)state_;
    pl_params p;
    params_roles(&p, "ssba");
    pl_system *amm = pl_test_build(&p, PL_MODEL_AMM, 10), *fem = pl_test_build(&p, PL_MODEL_FEM, 16);
    pl_system *full = pl_test_build(&p, PL_MODEL_FEM_FULL, 16);
    pl_derived d;
    pl_params_derive(&p, &d);
    for (int k = 1; k <= 2; k++) {
        char name[16];
        snprintf(name, sizeof name, "voltage:%d", k);
        double complex vf = response(fem, PL_IN_TORQUE, name, 0.01),
                       vu = response(full, PL_IN_TORQUE, name, 0.01);
        double complex va = response(amm, PL_IN_TORQUE, name, 0.01);
        const pl_patch *pt = &p.patch[k - 1];
        double m = -d.rho_L / d.J_total * inertial_moment_integral(pt->x_start, pt->x_end);
        double expect = d.h_L * m / (p.b * (pt->x_end - pt->x_start) * d.c_L);
        assert_rel(creal(vf), creal(vu), 1e-6);
        assert_rel(creal(va), expect, 1e-4);
        assert_rel(creal(vf), expect, 0.05);
    }
    /* patch 3 (both): its strain voltage -Q_sc/C_p of the shorted patch */
    double complex vb = response(amm, PL_IN_TORQUE, "voltage:3", 0.01),
                   qb = response(amm, PL_IN_TORQUE, "charge:3", 0.01);
    assert_rel(creal(vb), -creal(qb) / pl_patch_capacitance(&p, 2), 1e-12);
    assert_rel(creal(response(fem, PL_IN_TORQUE, "voltage:3", 0.01)),
               creal(response(full, PL_IN_TORQUE, "voltage:3", 0.01)), 1e-6);
    /* the both patch is driven: its voltage input reaches the structure, and its strain voltage
     * has no feedthrough of its own voltage */
    pl_output *o = output(amm, "voltage:3");
    const double *du = pl_output_row(o, PL_OUTPUT_U);
    assert_true(!du || fabs(du[3]) < 1e-12);
    pl_output_free(o);
    o = output(fem, "voltage:3");
    du = pl_output_row(o, PL_OUTPUT_U);
    assert_true(!du || fabs(du[3]) < 1e-12);
    pl_output_free(o);
    pl_system_free(amm);
    pl_system_free(fem);
    pl_system_free(full);
}

/* ---- stiffening --------------------------------------------------------------------------- */

/* Generalized eigenvalues of (K, M), ascending, n x n dense (overwritten). */
static void eig(int n, double *K, double *M, double *lam)
{
    assert_int_equal(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'N', 'U', n, K, n, M, n, lam), 0);
}

/* The AMM: K + g g^T/C_p with g the patch's voltage column of B of the actuator model and
 * C_p = b l/((c1 + c2) beta22), dense; the reduced FEM: the full FEM's dense K with the charge
 * constraint gamma . d = 0 imposed by a null-space basis (a Householder reflector) and the d's
 * condensed, against pl_modes of the models built with the sensor (1e-9 on omega^2). */
static void stiffening(void **state_)
{
    (void)state_;
    pl_params pa, ps;
    params_roles(&pa, "aaaa");
    params_roles(&ps, "saaa");
    /* AMM */
    pl_system *a = pl_test_build(&pa, PL_MODEL_AMM, 10), *as = pl_test_build(&ps, PL_MODEL_AMM, 10);
    int n = pl_system_ndof(a), nu = pl_system_ninputs(a);
    double *M = calloc((size_t)n * n, sizeof(double)), *K = calloc((size_t)n * n, sizeof(double));
    double *B = calloc((size_t)n * nu, sizeof(double)), lam[64];
    pl_error e = {0};
    assert_int_equal(pl_system_dense(a, n, M, NULL, K, B, NULL, &e), PL_OK);
    double cp = pa.b * (pa.patch[0].x_end - pa.patch[0].x_start) / ((pa.c1 + pa.c2) * pa.beta22);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) K[i + (size_t)n * j] += B[i + (size_t)n * 1] * B[j + (size_t)n * 1] / cp;
    eig(n, K, M, lam);
    pl_mode_result ra, rs;
    assert_int_equal(pl_modes(a, 6, 0, &ra, &e), PL_OK);
    assert_int_equal(pl_modes(as, 6, 0, &rs, &e), PL_OK);
    for (int m = 1; m < 6; m++) {
        double w = rs.omega_rad_s[m];
        assert_rel(w * w, lam[m], 1e-9);
        assert_true(rs.freq_hz[m] > ra.freq_hz[m]); /* the open circuit stiffens */
    }
    /* the amount: mode 1 rises by 1.698e-4 Hz (5.0e-5 relative) */
    assert_rel(rs.freq_hz[1] - ra.freq_hz[1], 1.6984e-4, 1e-3);
    pl_mode_result_free(&ra);
    pl_mode_result_free(&rs);
    free(M);
    free(K);
    free(B);
    pl_system_free(a);
    pl_system_free(as);

    /* FEM, 8 elements: the dense reference from the full FEM of the actuator patches */
    int N = 8;
    pl_system *full = pl_test_build(&pa, PL_MODEL_FEM_FULL, N), *red = pl_test_build(&ps, PL_MODEL_FEM, N);
    pl_system *fulls = pl_test_build(&ps, PL_MODEL_FEM_FULL, N), *reda = pl_test_build(&pa, PL_MODEL_FEM, N);
    n = pl_system_ndof(full);
    int ny = pl_system_noutputs(full);
    M = calloc((size_t)n * n, sizeof(double));
    K = calloc((size_t)n * n, sizeof(double));
    double *C = calloc((size_t)ny * n, sizeof(double));
    assert_int_equal(pl_system_dense(full, n, M, NULL, K, NULL, C, &e), PL_OK);
    int mi[64], ei[64], nm = 0, ne = 0;
    for (int i = 0; i < n; i++) {
        if (pl_system_dof_is_electrical(full, i))
            ei[ne++] = i;
        else
            mi[nm++] = i;
    }
    /* gamma: the charge row of patch 1 on the d's; H = I - 2 v v^T / v^T v maps gamma to a
     * multiple of e_1, so H's columns 2..ne span gamma's orthogonal complement */
    double g[64], v[64], Nb[64 * 64], gn = 0.0;
    for (int i = 0; i < ne; i++) {
        g[i] = C[3 + (size_t)ny * ei[i]];
        gn += g[i] * g[i];
    }
    gn = sqrt(gn);
    for (int i = 0; i < ne; i++) v[i] = g[i] + (i == 0 ? (g[0] >= 0 ? gn : -gn) : 0.0);
    double vv = 0.0;
    for (int i = 0; i < ne; i++) vv += v[i] * v[i];
    int nc = ne - 1;
    for (int c = 0; c < nc; c++)
        for (int i = 0; i < ne; i++)
            Nb[i + (size_t)ne * c] = (i == c + 1 ? 1.0 : 0.0) - 2.0 * v[i] * v[c + 1] / vv;
    /* Kc = N^T K_ee N, Kx = N^T K_em; K_red = K_mm - Kx^T Kc^-1 Kx */
    double *Kc = calloc((size_t)nc * nc, sizeof(double)), *Kx = calloc((size_t)nc * nm, sizeof(double));
    for (int a1 = 0; a1 < nc; a1++) {
        for (int b1 = 0; b1 < nc; b1++) {
            double s = 0.0;
            for (int i = 0; i < ne; i++)
                for (int j = 0; j < ne; j++)
                    s += Nb[i + (size_t)ne * a1] * K[ei[i] + (size_t)n * ei[j]] * Nb[j + (size_t)ne * b1];
            Kc[a1 + (size_t)nc * b1] = s;
        }
        for (int m = 0; m < nm; m++) {
            double s = 0.0;
            for (int i = 0; i < ne; i++) s += Nb[i + (size_t)ne * a1] * K[ei[i] + (size_t)n * mi[m]];
            Kx[a1 + (size_t)nc * m] = s;
        }
    }
    double *X = calloc((size_t)nc * nm, sizeof(double)), *Kr = calloc((size_t)nm * nm, sizeof(double));
    double *Mr = calloc((size_t)nm * nm, sizeof(double));
    memcpy(X, Kx, sizeof(double) * (size_t)nc * nm);
    assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', nc, nm, Kc, nc, X, nc), 0);
    for (int i = 0; i < nm; i++)
        for (int j = 0; j < nm; j++) {
            double s = K[mi[i] + (size_t)n * mi[j]];
            for (int c = 0; c < nc; c++) s -= Kx[c + (size_t)nc * i] * X[c + (size_t)nc * j];
            Kr[i + (size_t)nm * j] = s;
            Mr[i + (size_t)nm * j] = M[mi[i] + (size_t)n * mi[j]];
        }
    eig(nm, Kr, Mr, lam);
    pl_mode_result rr, rf, r0;
    assert_int_equal(pl_modes(red, 6, 0, &rr, &e), PL_OK);
    assert_int_equal(pl_modes(fulls, 6, 0, &rf, &e), PL_OK);
    assert_int_equal(pl_modes(reda, 6, 0, &r0, &e), PL_OK);
    for (int m = 1; m < 6; m++) {
        double w = rr.omega_rad_s[m];
        assert_rel(w * w, lam[m], 1e-9);
        assert_rel(rf.omega_rad_s[m], w, 1e-9); /* the full FEM with the constrained d's */
        assert_true(rr.freq_hz[m] > r0.freq_hz[m]);
    }
    pl_mode_result_free(&rr);
    pl_mode_result_free(&rf);
    pl_mode_result_free(&r0);
    /* the full FEM with the sensor has one electrical coordinate fewer, its patch's s_k */
    assert_int_equal(pl_system_ndof(fulls), n - 1);
    char nb[PL_NAME_LEN];
    assert_string_equal(pl_system_dof_name(fulls, 1, nb), "s0");
    free(M);
    free(K);
    free(C);
    free(Kc);
    free(Kx);
    free(X);
    free(Kr);
    free(Mr);
    pl_system_free(full);
    pl_system_free(red);
    pl_system_free(fulls);
    pl_system_free(reda);
}

/* A both patch is driven like an actuator: the same natural frequencies. */
static void both_is_not_stiffened(void **state_)
{
    (void)state_;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    for (int m = 0; m < 2; m++) {
        pl_system *a = build_roles(kinds[m], 8, "aaaa"), *b = build_roles(kinds[m], 8, "bbbb");
        pl_mode_result ra, rb;
        pl_error e = {0};
        assert_int_equal(pl_modes(a, 4, 0, &ra, &e), PL_OK);
        assert_int_equal(pl_modes(b, 4, 0, &rb, &e), PL_OK);
        for (int k = 0; k < 4; k++) assert_true(ra.omega_rad_s[k] == rb.omega_rad_s[k]);
        pl_mode_result_free(&ra);
        pl_mode_result_free(&rb);
        pl_system_free(a);
        pl_system_free(b);
    }
}

/* ---- inputs of sensor patches, refused in the CLI; frequency responses of rates --------- */

static void sensor_is_no_input(void **state_)
{
    (void)state_;
    pl_model_kind kinds[3] = {PL_MODEL_AMM, PL_MODEL_FEM, PL_MODEL_FEM_FULL};
    for (int m = 0; m < 3; m++) {
        pl_system *s = build_roles(kinds[m], 6, "as");
        double f = 1.0, re = 1, im = 1;
        pl_error e = {0};
        assert_int_equal(pl_freqresp(s, 2, PL_OUT_TIP, &f, 1, &re, &im, NULL, &e), PL_OK);
        assert_true(re == 0.0 && im == 0.0);
        assert_int_equal(pl_freqresp(s, 1, PL_OUT_TIP, &f, 1, &re, &im, NULL, &e), PL_OK);
        assert_true(re != 0.0);
        pl_system_free(s);
    }
    char out[4096], err[4096];
    assert_int_equal(pl_test_cli("bode --model fem --set patch.2.role=sensor --input patch:2 --output tip",
                                 out, sizeof out, err, sizeof err),
                     2);
    assert_non_null(strstr(err, "patch 2 is an open-circuit sensor"));
    assert_int_equal(pl_test_cli("simulate --model amm --set patch.1.role=sensor --voltage 1=step:1", out,
                                 sizeof out, err, sizeof err),
                     2);
    assert_non_null(strstr(err, "patch 1 is an open-circuit sensor"));
    /* two open patches inside one element cannot be constrained apart */
    assert_int_equal(
        pl_test_cli("modes --model fem --elements 2 --set patch.1.role=sensor --set patch.2.role=sensor", out,
                    sizeof out, err, sizeof err),
        2);
    assert_non_null(strstr(err, "patch.1 and patch.2: two open-circuit sensor patches in one element"));
    assert_int_equal(
        pl_test_cli("modes --model fem --elements 4 --set patch.1.role=sensor --set patch.2.role=sensor", out,
                    sizeof out, err, sizeof err),
        0);
}

static void rates_in_frequency(void **state_)
{
    (void)state_;
    pl_model_kind kinds[2] = {PL_MODEL_AMM, PL_MODEL_FEM};
    for (int m = 0; m < 2; m++) {
        pl_system *s = pl_test_build(NULL, kinds[m], 8);
        double fs[3] = {0.3, 7.0, 120.0}, tr[3], ti[3], wr[3], wi[3];
        pl_error e = {0};
        assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_THETA, fs, 3, tr, ti, NULL, &e), PL_OK);
        assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_TIP, fs, 3, wr, wi, NULL, &e), PL_OK);
        for (int i = 0; i < 3; i++) {
            double om = 2 * PI * fs[i];
            double complex th = tr[i] + I * ti[i], w = wr[i] + I * wi[i];
            double complex rate = response(s, PL_IN_TORQUE, "hub_rate", fs[i]);
            double complex pos = response(s, PL_IN_TORQUE, "tip_abs", fs[i]);
            double complex acc = response(s, PL_IN_TORQUE, "tip_acc", fs[i]);
            assert_true(cabs(rate - I * om * th) <= 1e-12 * cabs(om * th));
            assert_true(cabs(pos - (w + th)) <= 1e-12 * cabs(w + th) + 1e-14 * cabs(th));
            assert_true(cabs(acc + om * om * pos) <= 1e-12 * cabs(om * om * pos));
        }
        /* strain@0 is the root strain */
        double sr[1], si[1], f = 7.0;
        assert_int_equal(pl_freqresp(s, PL_IN_TORQUE, PL_OUT_STRAIN, &f, 1, sr, si, NULL, &e), PL_OK);
        assert_rel(creal(response(s, PL_IN_TORQUE, "strain@0", f)), sr[0], 1e-10);
        pl_system_free(s);
    }
}

/* ---- export and simulate with named outputs ------------------------------------------------ */

static double *json_matrix(cJSON *doc, const char *name, int *rows, int *cols)
{
    cJSON *m = cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "matrices"), name);
    if (!m) return NULL;
    *rows = cJSON_GetObjectItem(m, "rows")->valueint;
    *cols = cJSON_GetObjectItem(m, "cols")->valueint;
    double *v = calloc((size_t)*rows * *cols + 1, sizeof(double));
    cJSON *data = cJSON_GetObjectItem(m, "data");
    for (int i = 0; i < *rows; i++)
        for (int j = 0; j < *cols; j++)
            v[i + (size_t)*rows * j] = cJSON_GetArrayItem(cJSON_GetArrayItem(data, i), j)->valuedouble;
    return v;
}

/* The exported rows of tip_acc and voltage:1 (open) evaluate, with x = [q; q'], to the outputs
 * of pl_output_eval with the linear acceleration of the state. */
static void export_outputs(void **state_)
{
    (void)state_;
    pl_system *s = build_roles(PL_MODEL_FEM_FULL, 3, "sa");
    int n = pl_system_ndof(s), nu = pl_system_ninputs(s), ny0 = pl_system_noutputs(s);
    const char *names[3] = {"tip_acc", "voltage:1", "strain@0.4"};
    pl_output *o[3];
    for (int k = 0; k < 3; k++) o[k] = output(s, names[k]);
    char dir[256], path[320];
    pl_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/x.json", dir);
    pl_export_options eo;
    pl_export_options_default(&eo);
    eo.format = PL_EXPORT_JSON;
    eo.outputs = (const pl_output *const *)o;
    eo.n_outputs = 3;
    pl_error e = {0};
    assert_int_equal(pl_export(s, &eo, path, &e), PL_OK);
    char *text = pl_test_read_file(path, NULL);
    cJSON *doc = cJSON_Parse(text);
    assert_non_null(doc);
    cJSON *on = cJSON_GetObjectItem(doc, "output_names"), *ou = cJSON_GetObjectItem(doc, "output_units");
    assert_int_equal(cJSON_GetArraySize(on), ny0 + 3);
    assert_string_equal(cJSON_GetArrayItem(on, ny0)->valuestring, "tip_acc");
    assert_string_equal(cJSON_GetArrayItem(ou, ny0 + 1)->valuestring, "V");
    int r, c, rd, cd;
    double *C = json_matrix(doc, "C", &r, &c), *D = json_matrix(doc, "D", &rd, &cd);
    double *Ca = json_matrix(doc, "Ca", &rd, &cd);
    assert_non_null(C);
    assert_non_null(Ca);
    assert_null(json_matrix(doc, "Cv", &rd, &cd)); /* no output has a row on q' */
    assert_int_equal(r, ny0 + 3);
    assert_int_equal(c, 2 * n);
    double *q = calloc((size_t)n, sizeof(double)), *qd = calloc((size_t)n, sizeof(double));
    double *qdd = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)nu, sizeof(double));
    state(s, q, qd, u, 3u);
    u[2] = 0.0; /* the sensor's column */
    assert_int_equal(pl_system_acceleration(s, q, qd, u, 1, qdd, &e), PL_OK);
    for (int k = 0; k < 3; k++) {
        double y = 0.0;
        for (int j = 0; j < n; j++)
            y += C[ny0 + k + (size_t)r * j] * q[j] + C[ny0 + k + (size_t)r * (n + j)] * qd[j];
        for (int j = 0; j < nu; j++) y += D[ny0 + k + (size_t)r * j] * u[j];
        double expect = pl_output_eval(o[k], q, qd, qdd, u);
        assert_rel(y, expect, 1e-7);
    }
    free(q);
    free(qd);
    free(qdd);
    free(u);
    free(C);
    free(D);
    free(Ca);
    cJSON_Delete(doc);
    free(text);
    for (int k = 0; k < 3; k++) pl_output_free(o[k]);
    /* an output of another system is refused */
    pl_system *other = pl_test_build(NULL, PL_MODEL_AMM, 2);
    pl_output *x = output(other, "theta");
    eo.outputs = (const pl_output *const *)&x;
    eo.n_outputs = 1;
    assert_int_equal(pl_export(s, &eo, path, &e), PL_E_INVALID);
    double f = 1.0, re, im;
    assert_int_equal(pl_freqresp_output(s, 0, x, &f, 1, &re, &im, NULL, &e), PL_E_INVALID);
    assert_non_null(strstr(e.message, "made for another system"));
    pl_output_free(x);
    pl_system_free(other);
    pl_system_free(s);
    pl_test_rmdir(dir);
}

/* simulate --output: the columns (named with their units), equal to the rows' own columns, and
 * the extremes in the JSON summary. */
static void simulate_outputs(void **state_)
{
    (void)state_;
    static char out[1 << 16];
    char err[4096];
    assert_int_equal(
        pl_test_cli("simulate --model amm --modes 2 --t-end 0.005 --dt-out 0.0001 --output tip_abs "
                    "--output hub_rate --output tip_acc --output charge:1 --set patch.2.role=sensor "
                    "--output voltage:2 --output strain@0.5",
                    out, sizeof out, err, sizeof err),
        0);
    const char *head =
        "t_s,theta_rad,omega_rad_s,tip_m,tip_rate_m_s,root_strain,energy_J,tau_Nm,V1_V,V2_V,V3_V,V4_V,"
        "F_tip_N,tip_abs_m,hub_rate_rad_s,tip_acc_m_s2,charge1_C,voltage2_V,strain_x0.5\n";
    assert_memory_equal(out, head, strlen(head));
    double row[64][19];
    int n = 0;
    for (const char *l = strchr(out, '\n'); l && l[1] && n < 64; l = strchr(l + 1, '\n')) {
        int k = 0, used = 0;
        const char *c = l + 1;
        while (k < 19 && sscanf(c, "%lf%n", &row[n][k], &used) == 1) {
            k++;
            c += used;
            if (*c == ',') c++;
        }
        assert_int_equal(k, 19);
        n++;
    }
    assert_int_equal(n, 51);
    for (int i = 1; i + 1 < n; i++) {
        assert_rel_floor(row[i][13], 1.0 * row[i][1] + row[i][3], 1e-9, 1e-12);
        assert_rel(row[i][14], row[i][2], 1e-12);
        /* tip_acc against the central difference of the tip's absolute rate */
        double dt = row[i + 1][0] - row[i - 1][0];
        double fd = ((row[i + 1][4] + row[i + 1][2]) - (row[i - 1][4] + row[i - 1][2])) / dt;
        assert_rel_floor(row[i][15], fd, 2e-3, 1e-3);
    }
    assert_int_equal(pl_test_cli("simulate --model amm --modes 4 --t-end 0.05 --output hub_rate --json", out,
                                 sizeof out, err, sizeof err),
                     0);
    cJSON *doc = cJSON_Parse(out);
    assert_non_null(doc);
    cJSON *o = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "outputs"), 0);
    assert_string_equal(cJSON_GetObjectItem(o, "name")->valuestring, "hub_rate");
    assert_string_equal(cJSON_GetObjectItem(o, "column")->valuestring, "hub_rate_rad_s");
    assert_true(cJSON_GetObjectItem(o, "max")->valuedouble > 0.0);
    assert_true(cJSON_GetObjectItem(o, "min")->valuedouble == 0.0);
    cJSON_Delete(doc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(outputs_direct),     cmocka_unit_test(acceleration_matches_simulation),
        cmocka_unit_test(bad_names),          cmocka_unit_test(charge_low_frequency),
        cmocka_unit_test(charge_cli),         cmocka_unit_test(charge_pde),
        cmocka_unit_test(voltage_static),     cmocka_unit_test(voltage_low_frequency),
        cmocka_unit_test(stiffening),         cmocka_unit_test(both_is_not_stiffened),
        cmocka_unit_test(sensor_is_no_input), cmocka_unit_test(rates_in_frequency),
        cmocka_unit_test(export_outputs),     cmocka_unit_test(simulate_outputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
