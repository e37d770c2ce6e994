/* The stepping simulation state pl_sim: the integrator, the controller states, the held inputs
 * and the statistics of one run on a read-only system. Time advances in segments between stops
 * of the integrator: the breaks of the input signals and of the controller's reference (where
 * the integrator restarts: its history would carry the jump), the samples of sampled-data
 * control (restart after the controllers ran), t_end for pl_simulate, and the targets of
 * pl_sim_advance. */
#define _POSIX_C_SOURCE 200809L
#include "sim.h"

#include <float.h>
#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sundials/sundials_context.h>
#include <time.h>

struct pl_sim {
    pl_sim_options o;          /* copy; inputs points at sig, u_min/u_max at the ctx's copies */
    const pl_signal **sig;     /* nu, or NULL */
    pl_sim_ctx c;
    pl_sim_stats stats;        /* counters of the finished segments, peaks, energies */
    long rhs0, factor0, solve0; /* ctx counters at the start of the run */
    double horizon;            /* > 0: the integrator stops there (t_end of pl_simulate) */
    double *breaks;            /* sorted signal and reference breaks, without duplicates */
    int nbreaks, ib;           /* ib: the first break after t */
    double t, t_start;         /* current time, start of the run, s */
    double seg_end;            /* the stop that ends the current segment (INFINITY: none) */
    int seg_open, seg_break, seg_sample, restart, broken;
    long k_next;               /* sampled: index of the next sample, at t_start + k T */
    double *obs, *oq, *oqd, *oy, *ou, *oxc; /* the state at t (one block) */
    double ek, ep, tip, tip_rate;
    long rows;
    int first_root, diverged;
    pl_error div;
    double wall;
};

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Scatter the dynamic entries v (nd) into a zeroed z vector (nz). */
static void scatter(const pl_sim_ctx *c, const double *v, double *z)
{
    memset(z, 0, sizeof(double) * (size_t)c->nz);
    for (int i = 0; i < c->nd; i++) z[c->s->qz[i]] = v[i];
}

/* The elastic tip w(L) (or its rate) of the dynamic entries x: the row C of w(L) on z, which in
 * the FEM's absolute coordinates is y_N - (r + L) theta. At a fast spin the rigid parts cancel to
 * a small difference; the compensated dot product (exact products by fma, their rounding errors
 * summed) gives the difference of the stored values as if in twice the precision. *rigid gets
 * the largest |C_j x_j|, the scale of what cancelled. */
static double tip_rel(const pl_sim_ctx *c, const double *x, double *rigid)
{
    const pl_spvec *row = &c->s->C[PL_OUT_TIP];
    double v = 0.0, e = 0.0, big = 0.0;
    for (int n = 0; n < row->n; n++) {
        int i = pl_sys_q_index(c->s, row->idx[n]);
        if (i < 0) continue;
        double p = row->val[n] * x[i], pe = fma(row->val[n], x[i], -p); /* p + pe exact */
        double sv = v + p, bb = sv - v, se = (v - (sv - bb)) + (p - bb); /* v + p = sv + se */
        v = sv;
        e += pe + se;
        big = fmax(big, fabs(p));
    }
    if (rigid) *rigid = big;
    return v + e;
}

/* Root function: the tip rate w'(L) (its zeros are the extrema of the tip deflection), less a
 * floor of 4096 roundings of the largest rigid term: when the elastic rate is nothing but the
 * rounding left of the cancellation (a steady spin, a straight beam), it stays below the floor
 * instead of crossing zero at every step (ARKODE then stopped: "root found at and very near t").
 * At rest the floor is 0. */
static int tip_rate_root(sunrealtype t, N_Vector x, sunrealtype *g, void *user)
{
    (void)t;
    pl_sim_ctx *c = user;
    const double *xv = N_VGetArrayPointer(x);
    double rigid;
    double rate = tip_rel(c, xv + c->nd, &rigid);
    g[0] = rate - 4096.0 * DBL_EPSILON * rigid;
    return 0;
}

static void err_handler(int code, const char *module, const char *function, char *msg, void *user)
{
    pl_sim_ctx *c = user;
    (void)code;
    snprintf(c->integ_msg, sizeof c->integ_msg, "%s/%s: %s", module, function, msg);
}

/* Tip deflection and rate of the state x. */
static void tip_of(const pl_sim_ctx *c, const double *xv, double *tip, double *rate)
{
    *tip = tip_rel(c, xv, NULL);
    *rate = tip_rel(c, xv + c->nd, NULL);
}

static void track_peak(pl_sim *sim, double t, double tip)
{
    if (fabs(tip) > fabs(sim->stats.peak_tip)) {
        sim->stats.peak_tip = tip;
        sim->stats.peak_tip_time = t;
    }
}

/* Per-coordinate absolute tolerances: atol for mechanical coordinates (m, rad); on their rates
 * atol rate_scale, or, automatic (rate_scale 0): on the AMM atol omega_1, omega_1 the smallest
 * sqrt(K_ii / M0_ii) of its modal coordinates (rad/s, the first elastic mode's frequency): a
 * vibration of amplitude atol at omega_1 has rate amplitude atol omega_1, and every modal rate's
 * error goes straight into the tip through psi_i(L) (with 1e3 1/s the rates' absolute part, not
 * rtol, bounded the tip in slow closed loops); on the FEM atol PL_FEM_RATE_SCALE, its nodal
 * coordinates' own frequencies being far above it (docs/simulation.md: errors and step counts).
 * atol h_L/beta_L for the electrical coordinates d of the full FEM (they are about h_L/beta_L
 * times the strain: an unscaled atol would leave them unchecked);
 * a loose atol PL_ELEC_RATE_FACTOR atol on their rates, which are round-off (the electrical modes
 * near 1e10 rad/s follow the strain quasi-statically): holding them tightly makes the error test
 * chase noise (measured on the 8-element full FEM: 20000 refactorizations and a stall at the end
 * of the pulse with the scaled rate tolerance, 72000 steps like the reduced model with this one).
 * Controller states take atol. */
#define PL_ELEC_RATE_FACTOR 1e3
#define PL_FEM_RATE_SCALE 1e3
static double auto_rate_scale(const pl_system *s)
{
    if (s->opt.kind != PL_MODEL_AMM) return PL_FEM_RATE_SCALE;
    double w1 = INFINITY;
    for (int i = 0; i < s->nq; i++) {
        int j = s->qz[i];
        double k = PL_BAND_AT(&s->K, j, j), m = PL_BAND_AT(&s->M0, j, j);
        if (k > 0.0 && m > 0.0) w1 = fmin(w1, sqrt(k / m));
    }
    return isfinite(w1) ? w1 : PL_FEM_RATE_SCALE; /* no elastic coordinate */
}

static void fill_atol(const pl_sim_ctx *c, double atol, double rate_scale, double *a)
{
    const pl_system *s = c->s;
    double es = s->d.h_L > 0.0 ? s->d.h_L / s->d.beta_L : 1.0 / s->d.beta_L;
    double w = rate_scale > 0.0 ? rate_scale : auto_rate_scale(s);
    for (int i = 0; i < c->nd; i++) {
        int elec = s->dof_elec[s->qz[i]];
        a[i] = elec ? atol * es : atol;
        a[c->nd + i] = elec ? atol * PL_ELEC_RATE_FACTOR : atol * w;
    }
    for (int i = 2 * c->nd; i < c->nx; i++) a[i] = atol;
}

static pl_status integ_fail(pl_sim_ctx *c, int flag, const char *what, pl_error *err)
{
    double tc = pl_integ_time(c);
    if (c->fail_stop)
        return pl_fail(err, PL_E_INTERRUPTED, "interrupted at t = %.9g s", c->fail_t);
    if (c->fail_ctrl)
        return pl_fail(err, PL_E_INTERRUPTED, "stopped by the controller at t = %.9g s", c->fail_t);
    if (c->fail_nomem)
        return pl_fail(err, PL_E_NOMEM, "out of memory for the Newton matrix at t = %.9g s", (double)tc);
    if (c->fail_nan)
        return pl_fail(err, PL_E_NUMERIC, "the state or its rate became NaN or Inf at t = %.9g s", c->fail_t);
    if (c->fail_lu)
        return pl_fail(err, PL_E_SOLVER, "the Newton matrix is singular at t = %.9g s: %s", (double)tc,
                       c->lu_msg);
    char name[64];
    if (flag == PL_INTEG_NOMEM) return pl_fail(err, PL_E_NOMEM, "out of memory for the integrator (%s)", what);
    pl_integ_flag_name(c, flag, name, sizeof name);
    return pl_fail(err, PL_E_SOLVER, "%s failed at t = %.9g s (%s%s%s)", what, tc, name,
                   c->integ_msg[0] ? ": " : "", c->integ_msg);
}

/* Adds the integrator's counters of the current segment to the totals (they restart at a
 * re-initialization). */
static void collect_counters(pl_sim *sim)
{
    long steps, iters, fails;
    pl_integ_counters(&sim->c, &steps, &iters, &fails);
    sim->stats.steps += steps;
    sim->stats.nonlin_iters += iters;
    sim->stats.err_test_fails += fails;
    sim->c.conv_fails_seen = 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The smallest time counted as after t: breaks closer than 1e-14 relative are one break. */
static double after(double t) { return t >= 0.0 ? t * (1.0 + 1e-14) + 1e-300 : t * (1.0 - 1e-14) + 1e-300; }

/* Every break of the signals and of the controller's reference, sorted, without duplicates. */
static pl_status collect_breaks(pl_sim *sim, pl_error *err)
{
    const pl_system *s = sim->c.s;
    const pl_controller *k = sim->o.ctrl;
    double rb[2] = {0.0, 0.0};
    int nr = 0;
    if (k && k->ref.kind == PL_REF_STEP && isfinite(k->ref.t0)) rb[nr++] = k->ref.t0; /* -inf: constant */
    if (k && k->ref.kind == PL_REF_CYCLOID) rb[nr++] = k->ref.t0, rb[nr++] = k->ref.t0 + k->ref.duration;
    int nb = nr;
    for (int j = 0; sim->sig && j < s->nu; j++) nb += pl_signal_breaks(sim->sig[j], -INFINITY, INFINITY, NULL, 0);
    sim->breaks = pl_dalloc((size_t)nb + 1, err);
    if (!sim->breaks) return PL_E_NOMEM;
    int n = 0;
    for (int i = 0; i < nr; i++) sim->breaks[n++] = rb[i];
    for (int j = 0; sim->sig && j < s->nu; j++)
        n += pl_signal_breaks(sim->sig[j], -INFINITY, INFINITY, sim->breaks + n, nb - n);
    qsort(sim->breaks, (size_t)nb, sizeof(double), cmp_double);
    int nbu = 0;
    for (int i = 0; i < nb; i++)
        if (nbu == 0 || sim->breaks[i] > after(sim->breaks[nbu - 1])) sim->breaks[nbu++] = sim->breaks[i];
    sim->nbreaks = nbu;
    return PL_OK;
}

static void seek_breaks(pl_sim *sim)
{
    double ta = after(sim->t);
    while (sim->ib < sim->nbreaks && !(sim->breaks[sim->ib] > ta)) sim->ib++;
}

static double sample_time_of(const pl_sim *sim, long k) { return sim->t_start + (double)k * sim->o.sample_time; }

/* The state at sim->t into the observation arrays; record: a new time of the run (peaks,
 * energies, t_reached, the divergence test). */
static pl_status observe(pl_sim *sim, int record, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    const pl_system *s = c->s;
    const double *xv = N_VGetArrayPointer(c->x);
    double t = sim->t;
    scatter(c, xv, c->z);
    scatter(c, xv + c->nd, c->zd);
    double save_mid = c->seg_mid;
    c->seg_mid = t; /* right-continuous inputs */
    pl_simc_inputs(c, t, xv + 2 * c->nd, NULL);
    c->seg_mid = save_mid;
    double tau = 0.0;
    if (sim->o.hub_motion) { /* the torque that realizes the motion (c->f, c->work overwritten) */
        pl_sim_accel(c, t);
        tau = c->tau;
    }
    c->rc_valid = 0; /* its state is overwritten by the observation */
    pl_sys_z_to_q(s, c->z, sim->oq);
    pl_sys_z_to_q(s, c->zd, sim->oqd);
    pl_system_outputs(s, sim->oq, sim->oy);
    memcpy(sim->ou, c->u, sizeof(double) * (size_t)s->nu);
    if (sim->o.hub_motion) sim->ou[PL_IN_TORQUE] += tau; /* with any torque of a held input or callback */
    const pl_controller *k = sim->o.ctrl;
    if (k && k->nc > 0) memcpy(sim->oxc, c->nc > 0 ? xv + 2 * c->nd : c->xc_disc, sizeof(double) * (size_t)k->nc);
    tip_of(c, xv, &sim->tip, &sim->tip_rate);
    sim->ek = sim->ep = 0.0;
    pl_sys_energy(s, c->z, c->zd, c->u, &sim->ek, &sim->ep, c->work); /* also condenses c->z with u */
    if (!isfinite(sim->ek + sim->ep) || !isfinite(sim->tip) || !isfinite(sim->tip_rate))
        return pl_fail(err, PL_E_NUMERIC, "the state became NaN or Inf at t = %.9g s", t);
    if (sim->o.field_points > 0) {
        pl_sys_z_to_r(s, c->z, c->work);
        for (int i = 0; i < sim->o.field_points; i++) {
            double x = sim->o.field_points > 1
                           ? s->params.length * (double)i / (double)(sim->o.field_points - 1)
                           : s->params.length;
            double cv;
            pl_status st = s->deflection(s, c->work, x, &c->field[i], &cv);
            if (st) return pl_fail(err, st, "deflection at x = %.9g m failed at t = %.9g s", x, t);
        }
    }
    if (!record) return PL_OK;
    track_peak(sim, t, sim->tip);
    if (sim->rows == 0) sim->stats.energy_initial = sim->ek + sim->ep;
    sim->stats.energy_final = sim->ek + sim->ep;
    sim->stats.final_theta = sim->oq[0];
    sim->stats.t_reached = t;
    sim->rows++;
    if (sim->o.hub_motion && pl_simp_diverged(s, t, sim->tip, &sim->div)) {
        sim->diverged = 1;
        return pl_fail(err, PL_E_NUMERIC, "%s", sim->div.message);
    }
    double lim = sim->o.max_tip > 0.0 ? sim->o.max_tip : 10.0 * s->params.length;
    if (fabs(sim->tip) > lim) {
        sim->diverged = 1;
        pl_fail(&sim->div, PL_E_NUMERIC, "the response diverged: |w(L)| = %.6g m exceeds %.6g m at t = %.9g s",
                fabs(sim->tip), lim, t);
        return pl_fail(err, PL_E_NUMERIC, "%s", sim->div.message);
    }
    return PL_OK;
}

/* The controllers' sample at sim->t (sampled mode), with the integrator restarting after it. */
static pl_status run_sample(pl_sim *sim, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    if (pl_simc_sample(c, sim->t, N_VGetArrayPointer(c->x)))
        return pl_fail(err, PL_E_INTERRUPTED, "stopped by the controller at t = %.9g s", sim->t);
    sim->k_next++;
    return PL_OK;
}

/* Starts a run at sim->t from the state in c->x: counters, samples, the first observation. */
static pl_status start_run(pl_sim *sim, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    memset(&sim->stats, 0, sizeof sim->stats);
    sim->rhs0 = c->n_rhs;
    sim->factor0 = c->n_factor;
    sim->solve0 = c->n_solve;
    sim->t_start = sim->t;
    sim->rows = 0;
    sim->first_root = 1;
    sim->diverged = sim->broken = 0;
    sim->seg_open = sim->restart = 0;
    sim->k_next = 0;
    sim->ib = 0;
    seek_breaks(sim);
    if (c->sampled) {
        pl_status st = run_sample(sim, err);
        if (st) return st;
    }
    return observe(sim, 1, err);
}

static void sim_free(pl_sim *sim)
{
    pl_sim_ctx *c = &sim->c;
    pl_integ_free(c);
    if (c->ls) SUNLinSolFreeEmpty(c->ls);
    if (c->nls) SUNNonlinSolFree(c->nls);
    if (c->x) N_VDestroy(c->x);
    if (c->sunctx) SUNContext_Free(&c->sunctx);
    pl_sim_linsol_free(c);
    pl_simc_free(c);
    pl_free(c->mem);
    pl_free(sim->obs);
    pl_free(sim->breaks);
    pl_free(sim->sig);
    pl_free(sim);
}

void pl_sim_free(pl_sim *sim)
{
    if (sim) sim_free(sim);
}

pl_status pl_sim_create_run(const pl_system *s, const pl_sim_options *o, double horizon,
                            pl_sim **out, pl_error *err)
{
    double wall0 = now_seconds();
    *out = NULL;
    pl_status st = pl_sim_check_options(s, o, err);
    if (!st) st = pl_simp_check(s, o, err);
    if (st) return st;
    pl_sim *sim = pl_calloc(1, sizeof *sim);
    if (!sim) return pl_fail(err, PL_E_NOMEM, "out of memory for the simulation state");
    sim->o = *o;
    sim->o.q0 = sim->o.qdot0 = NULL;
    sim->horizon = horizon;
    pl_sim_ctx *c = &sim->c;
    c->s = s;
    c->o = &sim->o;
    c->stats = &sim->stats;
    c->nz = s->nz;
    c->nd = s->nq;
    size_t nz = (size_t)s->nz, nu = (size_t)s->nu, ny = (size_t)s->ny, nq = (size_t)s->nq;
    if (o->inputs) {
        sim->sig = pl_calloc(nu, sizeof *sim->sig);
        if (!sim->sig) {
            sim_free(sim);
            return pl_fail(err, PL_E_NOMEM, "out of memory for the input signals");
        }
        for (size_t j = 0; j < nu; j++) sim->sig[j] = o->inputs[j];
        sim->o.inputs = sim->sig;
    }
    st = pl_simc_alloc(c, err); /* sets nc and the modes, copies u_min, u_max */
    if (st) {
        sim_free(sim);
        return st;
    }
    sim->o.u_min = c->u_min;
    sim->o.u_max = c->u_max;
    int nd = c->nd;
    c->nx = 2 * nd + c->nc;
    /* The Newton matrix holds the linear controller's feedback; the linearized model without a
     * callback or saturation in the right-hand side is then linear with the exact matrix: one
     * Newton iteration solves a stage, and its derivative may be deduced from the solution
     * (sim_integrator.c). Otherwise (the centripetal terms, a callback, saturation) the stage
     * derivative is evaluated, except for the full FEM, whose electrical modes near 1e10 rad/s
     * would amplify the Newton error of an evaluated derivative by h 1e10: it deduces, and its
     * Newton iteration then converges until the correction itself is below the tolerance. */
    int sat_rhs = c->ctrl_rhs && (c->u_min || c->u_max);
    c->newton_fb = c->ctrl_rhs && o->method != PL_SIM_ADAMS && (o->ctrl->nd > 0 || c->nc > 0);
    c->newton_exact = o->linear && !c->fn_rhs && !sat_rhs;
    c->deduce = c->newton_exact || s->opt.kind == PL_MODEL_FEM_FULL;
    size_t fp = (size_t)o->field_points, nr = s->nr > 0 ? (size_t)s->nr : 0;
    size_t nco = o->ctrl ? (size_t)o->ctrl->nc : 0;
    c->mem = pl_dalloc(6 * nz + 3 * nq + 3 * nu + ny + fp + nr, err);
    sim->obs = c->mem ? pl_dalloc(ny + nu + nco + 1, err) : NULL;
    if (!sim->obs) {
        sim_free(sim);
        return PL_E_NOMEM;
    }
    double *m = c->mem;
    c->z = m, m += nz;
    c->zd = m, m += nz;
    c->f = m, m += nz;
    c->work = m, m += 3 * nz;
    c->q = c->f;
    c->qd = c->work + 2 * nz; /* nq <= nz */
    c->u = m, m += nu;
    c->uc = m, m += nu;
    c->y = m, m += ny;
    c->field = m, m += fp;
    c->rc_x = m, m += 2 * nq;
    c->rc_a = m, m += nq;
    c->rc_u = m, m += nu;
    c->wood = m;
    /* The observed q, q' share the held evaluation's state (2 nq): an observation drops the held
     * evaluation, and the next evaluation (a step: the state changes) overwrites them. */
    sim->oq = c->rc_x;
    sim->oqd = c->rc_x + nq;
    m = sim->obs;
    sim->oy = m, m += ny;
    sim->ou = m, m += nu;
    sim->oxc = m;
    st = pl_sim_linsol_alloc(c, err);
    if (!st) st = collect_breaks(sim, err);
    if (st) {
        sim_free(sim);
        return st;
    }

    if (SUNContext_Create(NULL, &c->sunctx) != 0) {
        sim_free(sim);
        return pl_fail(err, PL_E_NOMEM, "SUNDIALS context could not be created");
    }
    c->x = N_VNew_Serial(c->nx, c->sunctx);
    N_Vector av = c->x ? N_VNew_Serial(c->nx, c->sunctx) : NULL; /* the integrator keeps a copy */
    if (!c->x || !av) {
        if (av) N_VDestroy(av);
        sim_free(sim);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the integrator state (%d values)", c->nx);
    }
    double *xv = N_VGetArrayPointer(c->x);
    memset(xv, 0, sizeof(double) * (size_t)c->nx);
    if (o->q0) {
        pl_sys_q_to_z(s, o->q0, c->z);
        for (int i = 0; i < nd; i++) xv[i] = c->z[s->qz[i]];
    }
    if (o->qdot0) {
        pl_sys_q_to_z(s, o->qdot0, c->zd);
        for (int i = 0; i < nd; i++) xv[nd + i] = c->zd[s->qz[i]];
    }
    if (o->hub_motion) {
        pl_simp_set_hub(c, 0.0, xv);
        c->pin = pl_simp_pin(s);
    }
    double atol = o->atol > 0.0 ? o->atol : pl_sim_auto_atol(o->rtol, s->params.length);
    fill_atol(c, atol, o->rate_scale, N_VGetArrayPointer(av));

    /* BDF orders 3-5 are unstable near the imaginary axis, where the undamped high modes of a
     * fine FEM mesh sit: they would hold the step to h ~ 1/omega_max. Orders 1-2 are A-stable. */
    int fem = s->opt.kind != PL_MODEL_AMM;
    int qmax = o->max_order > 0 ? o->max_order : (o->method == PL_SIM_ADAMS ? 12 : (fem ? 2 : 5));
    int flag = pl_integ_create(c, pl_sim_rhs, tip_rate_root, err_handler, av, qmax,
                               o->max_steps > 0 ? o->max_steps : 100000);
    N_VDestroy(av); /* copied by the tolerance set-up: 2 nd values less at the peak */
    if (flag < 0) {
        st = integ_fail(c, flag, "the integrator set-up", err);
        sim_free(sim);
        return st;
    }
    sim->t = 0.0;
    st = start_run(sim, err);
    if (st) {
        sim_free(sim);
        return st;
    }
    sim->wall = now_seconds() - wall0;
    *out = sim;
    return PL_OK;
}

pl_status pl_sim_create(const pl_system *s, const pl_sim_options *o, pl_sim **out, pl_error *err)
{
    return pl_sim_create_run(s, o, 0.0, out, err);
}

pl_status pl_sim_reset(pl_sim *sim, double t, const double *q, const double *qdot, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    const pl_system *s = c->s;
    double wall0 = now_seconds();
    if (!isfinite(t)) return pl_fail(err, PL_E_INVALID, "reset time = %g: not finite (allowed: finite s)", t);
    char name[PL_NAME_LEN];
    for (int i = 0; i < s->nq; i++)
        if ((q && !isfinite(q[i])) || (qdot && !isfinite(qdot[i])))
            return pl_fail(err, PL_E_INVALID, "reset state: %s is not finite (allowed: finite values)",
                           pl_system_dof_name(s, i, name));
    int nd = c->nd;
    double *xv = N_VGetArrayPointer(c->x);
    memset(xv, 0, sizeof(double) * (size_t)c->nx);
    if (q) {
        pl_sys_q_to_z(s, q, c->z);
        for (int i = 0; i < nd; i++) xv[i] = c->z[s->qz[i]];
    }
    if (qdot) {
        pl_sys_q_to_z(s, qdot, c->zd);
        for (int i = 0; i < nd; i++) xv[nd + i] = c->zd[s->qz[i]];
    }
    if (sim->o.hub_motion) pl_simp_set_hub(c, t, xv);
    pl_simc_clear(c);
    c->fail_nan = c->fail_stop = c->fail_ctrl = c->fail_lu = c->fail_nomem = 0;
    c->integ_msg[0] = '\0';
    c->have_lu = 0;
    c->conv_fails_seen = 0;
    sim->t = t;
    int flag = pl_integ_reinit(c, t, pl_sim_rhs, 1);
    pl_status st = flag < 0 ? integ_fail(c, flag, "the reset", err) : start_run(sim, err);
    sim->broken = st != PL_OK;
    sim->wall += now_seconds() - wall0;
    return st;
}

pl_status pl_sim_set_held_inputs(pl_sim *sim, const double *u, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    const pl_system *s = c->s;
    int changed = 0;
    for (int j = 0; j < s->nu; j++) {
        double v = u ? u[j] : 0.0;
        if (!isfinite(v))
            return pl_fail(err, PL_E_INVALID, "held input %s = %g: not finite (allowed: finite values)",
                           pl_system_input_name(s, j), v);
        if (v != c->u_hold[j]) changed = 1;
    }
    if (!changed) return PL_OK;
    c->held = 0;
    for (int j = 0; j < s->nu; j++) {
        c->u_hold[j] = u ? u[j] : 0.0;
        if (c->u_hold[j] != 0.0) c->held = 1;
    }
    sim->restart = 1;
    return observe(sim, 0, err);
}

/* Integrates from sim->t to tk (<= the segment's end), locating the tip extrema on the way. */
static pl_status integrate(pl_sim *sim, double tk, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    const double *xv = N_VGetArrayPointer(c->x);
    double tret = sim->t;
    while (tret < tk) {
        if (sim->o.stop && *sim->o.stop)
            return pl_fail(err, PL_E_INTERRUPTED, "interrupted at t = %.9g s", (double)tret);
        int flag = pl_integ_advance(c, tk, &tret);
        if (flag < 0) return integ_fail(c, flag, "the integrator", err);
        if (flag == PL_INTEG_ROOT) {
            double tip, rate;
            tip_of(c, xv, &tip, &rate);
            if (sim->first_root && tret > sim->t_start) {
                sim->stats.first_extremum_tip = tip;
                sim->stats.first_extremum_time = tret;
                sim->first_root = 0;
            }
            track_peak(sim, tret, tip);
        }
        if (flag == PL_INTEG_TSTOP) tret = tk; /* exactly at the stop */
    }
    return PL_OK;
}

/* Opens the segment from sim->t to the next stop: a break, a sample or the horizon. */
static pl_status open_segment(pl_sim *sim, int dense, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    double t = sim->t, b = INFINITY;
    sim->seg_break = sim->seg_sample = 0;
    if (sim->ib < sim->nbreaks) b = sim->breaks[sim->ib], sim->seg_break = 1;
    if (c->sampled) {
        double ts = sample_time_of(sim, sim->k_next);
        if (sim->seg_break && fabs(ts - b) <= 1e-12 * fmax(fabs(b), 1.0)) sim->seg_sample = 1;
        else if (ts < b) b = ts, sim->seg_sample = 1, sim->seg_break = 0;
    }
    if (sim->horizon > 0.0 && sim->horizon < b) b = sim->horizon, sim->seg_break = sim->seg_sample = 0;
    sim->seg_end = b;
    c->seg_mid = isfinite(b) ? 0.5 * (t + b) : t + 1.0;
    sim->seg_open = 1;
    if (dense && isfinite(b)) {
        int flag = pl_integ_set_stop(c, b);
        if (flag < 0) return integ_fail(c, flag, "the stop time", err);
    }
    return PL_OK;
}

/* At the stop that ends the segment: the breaks passed, the sample, a restart. */
static pl_status end_segment(pl_sim *sim, pl_error *err)
{
    sim->seg_open = 0;
    seek_breaks(sim);
    if (sim->seg_break) sim->restart = 1;
    if (sim->seg_sample) {
        sim->restart = 1;
        return run_sample(sim, err);
    }
    return PL_OK;
}

static pl_status advance(pl_sim *sim, double t_target, int dense, pl_error *err)
{
    pl_sim_ctx *c = &sim->c;
    if (sim->broken)
        return pl_fail(err, PL_E_INVALID, "the simulation failed at t = %.9g s (reset it to go on)", sim->t);
    if (!(isfinite(t_target) && t_target >= sim->t))
        return pl_fail(err, PL_E_INVALID, "t_target = %.9g s: out of range (allowed: >= the current time %.9g s, finite)",
                       t_target, sim->t);
    sim->diverged = 0;
    if (t_target == sim->t) return PL_OK; /* already there */
    pl_status st = PL_OK;
    for (;;) {
        if (sim->restart) {
            collect_counters(sim);
            int flag = pl_integ_reinit(c, sim->t, pl_sim_rhs, 0);
            if (flag < 0) return integ_fail(c, flag, "the restart at an input break", err);
            sim->restart = 0;
        }
        if (!sim->seg_open && (st = open_segment(sim, dense, err)) != PL_OK) return st;
        double b = sim->seg_end, tk = t_target;
        int at_b = 0, last = 1;
        if (isfinite(b)) {
            double tol_b = 1e-12 * fmax(fabs(b), 1.0);
            if (tk > b + tol_b) tk = b, at_b = 1, last = 0; /* reach the stop, go on after it */
            else if (tk >= b - tol_b) tk = b, at_b = 1;
        }
        if (!dense) {
            int flag = pl_integ_set_stop(c, tk);
            if (flag < 0) return integ_fail(c, flag, "the stop time", err);
        }
        st = integrate(sim, tk, err);
        if (st) return st;
        sim->t = tk;
        if (at_b && (st = end_segment(sim, err)) != PL_OK) return st;
        if (last) break;
    }
    return observe(sim, 1, err);
}

pl_status pl_sim_advance_to(pl_sim *sim, double t_target, int dense, pl_error *err)
{
    double wall0 = now_seconds();
    pl_status st = advance(sim, t_target, dense, err);
    if (st && !sim->diverged && st != PL_E_INVALID) sim->broken = 1;
    sim->wall += now_seconds() - wall0;
    return st;
}

pl_status pl_sim_advance(pl_sim *sim, double t_target, pl_error *err)
{
    return pl_sim_advance_to(sim, t_target, 0, err);
}

int pl_sim_row_of(pl_sim *sim, pl_sim_row *row, pl_error *div)
{
    row->t = sim->t;
    row->q = sim->oq;
    row->qdot = sim->oqd;
    row->y = sim->oy;
    row->u = sim->ou;
    row->energy = sim->ek + sim->ep;
    row->tip_rate = sim->tip_rate;
    row->field = sim->o.field_points > 0 ? sim->c.field : NULL;
    row->n_xc = pl_sim_ncontroller_states(sim);
    row->xc = pl_sim_controller_states(sim);
    if (sim->diverged && div) *div = sim->div;
    return sim->diverged;
}

pl_status pl_sim_ga_fix_step(pl_sim *sim, double h, pl_error *err)
{
    if (sim->o.method != PL_SIM_GENALPHA)
        return pl_fail(err, PL_E_INVALID, "fixed steps need method genalpha");
    pl_ga_fix_step(&sim->c, h);
    return PL_OK;
}

pl_status pl_sim_ga_probe(pl_sim *sim, double h, const double *x0, const double *a0, double *x1,
                          double *a1, pl_error *err)
{
    if (sim->o.method != PL_SIM_GENALPHA)
        return pl_fail(err, PL_E_INVALID, "the probe of one step needs method genalpha");
    int flag = pl_ga_probe(&sim->c, sim->t, h, x0, a0, x1, a1);
    if (flag) return integ_fail(&sim->c, flag, "the step", err);
    return observe(sim, 0, err); /* its evaluations overwrote the observed q, q' (shared storage) */
}

double pl_sim_time(const pl_sim *sim) { return sim->t; }
const double *pl_sim_q(const pl_sim *sim) { return sim->oq; }
const double *pl_sim_qdot(const pl_sim *sim) { return sim->oqd; }
const double *pl_sim_outputs(const pl_sim *sim) { return sim->oy; }
const double *pl_sim_inputs(const pl_sim *sim) { return sim->ou; }
int pl_sim_ncontroller_states(const pl_sim *sim) { return sim->o.ctrl ? sim->o.ctrl->nc : 0; }
const double *pl_sim_controller_states(const pl_sim *sim)
{
    return pl_sim_ncontroller_states(sim) > 0 ? sim->oxc : NULL;
}

void pl_sim_energy(const pl_sim *sim, double *kinetic, double *potential)
{
    if (kinetic) *kinetic = sim->ek;
    if (potential) *potential = sim->ep;
}

void pl_sim_get_stats(const pl_sim *sim, pl_sim_stats *stats)
{
    *stats = sim->stats;
    if (sim->c.integ) {
        long steps, iters, fails;
        pl_integ_counters(&sim->c, &steps, &iters, &fails);
        stats->steps += steps;
        stats->nonlin_iters += iters;
        stats->err_test_fails += fails;
    }
    stats->rhs_evals = sim->c.n_rhs - sim->rhs0;
    stats->jac_evals = sim->c.n_factor - sim->factor0;
    stats->lin_solves = sim->c.n_solve - sim->solve0;
    stats->wall_seconds = sim->wall;
}
