/* Nonlinear time simulation of the common system on SUNDIALS (sim_integrator.c: ARKODE ESDIRK
 * or CVODE BDF with Newton iterations, or CVODE Adams with fixed-point iterations). The state
 * is x = [z_d; z_d'] with z_d the dynamic solver coordinates (system.h): the condensed
 * electrical coordinates of the reduced FEM are solved for inside the right-hand side, never
 * integrated. The Newton matrix I - gamma J, J ~ [[0, I], [-M^-1 K, -M^-1 D]], is solved exactly
 * by one band solve with M + gamma D + gamma^2 K (sim_linsol), so a step costs O(N) for the FEM. */
#define _POSIX_C_SOURCE 200809L
#include "sim.h"

#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sundials/sundials_context.h>
#include <time.h>

void pl_sim_options_default(pl_sim_options *o)
{
    memset(o, 0, sizeof *o);
    o->t_end = 2.0;
    o->dt_out = 1e-3;
    o->rtol = 1e-8;
    o->atol = 1e-10;
    o->rate_scale = 1e3;
    o->method = PL_SIM_ESDIRK;
}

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

/* u = signals (the piece active in the current segment) + controller. Needs c->z, c->zd with
 * their dynamic entries set. Returns nonzero when the controller asks to stop. */
static int eval_inputs(pl_sim_ctx *c, double t)
{
    const pl_system *s = c->s;
    for (int j = 0; j < s->nu; j++)
        c->u[j] = c->o->inputs ? pl_signal_eval_piece(c->o->inputs[j], t, c->seg_mid) : 0.0;
    if (!c->o->controller) return 0;
    pl_sys_z_to_q(s, c->z, c->q);
    pl_sys_z_to_q(s, c->zd, c->qd);
    pl_system_outputs(s, c->q, c->y);
    memset(c->uc, 0, sizeof(double) * (size_t)s->nu);
    int r = c->o->controller(t, c->q, c->qd, c->y, c->uc, c->o->controller_user);
    for (int j = 0; j < s->nu; j++) c->u[j] += c->uc[j];
    return r;
}

/* Acceleration a = M(q)^-1 (B u - K z - D z' - g) in c->f, from c->z, c->zd, c->u. */
static void acceleration(pl_sim_ctx *c)
{
    const pl_system *s = c->s;
    pl_sys_condense(s, c->z, c->u, c->work);
    pl_sys_force(s, c->z, c->zd, c->u, c->f, c->work);
    double phi = 0.0;
    if (!c->o->linear) {
        pl_sys_add_gyroscopic(s, c->z, c->zd, c->f, c->work);
        pl_sys_hub_terms(s, c->z, NULL, &phi, NULL, c->work);
    }
    c->phi_last = phi;
    pl_sys_mass_solve(s, phi, c->f);
}

static int rhs(sunrealtype t, N_Vector x, N_Vector xdot, void *user)
{
    pl_sim_ctx *c = user;
    const double *xv = N_VGetArrayPointer(x);
    double *dv = N_VGetArrayPointer(xdot);
    int nd = c->nd;
    for (int i = 0; i < 2 * nd; i++)
        if (!isfinite(xv[i])) {
            c->fail_nan = 1;
            c->fail_t = t;
            return -1;
        }
    if (c->o->stop && *c->o->stop) {
        c->fail_stop = 1;
        c->fail_t = t;
        return -1;
    }
    scatter(c, xv, c->z);
    scatter(c, xv + nd, c->zd);
    if (eval_inputs(c, t)) {
        c->fail_ctrl = 1;
        c->fail_t = t;
        return -1;
    }
    acceleration(c);
    c->n_rhs++;
    for (int i = 0; i < nd; i++) {
        dv[i] = xv[nd + i];
        dv[nd + i] = c->f[c->s->qz[i]];
        if (!isfinite(dv[nd + i])) {
            /* a NaN input or controller: recoverable, so CVODE shrinks the step and the
             * failure is located where the NaN appears, not at a trial point beyond it */
            c->fail_nan = 1;
            c->fail_t = t;
            return 1;
        }
    }
    return 0;
}

/* Root function: the tip rate w'(L) (its zeros are the extrema of the tip deflection). */
static int tip_rate_root(sunrealtype t, N_Vector x, sunrealtype *g, void *user)
{
    (void)t;
    pl_sim_ctx *c = user;
    const double *xv = N_VGetArrayPointer(x);
    g[0] = pl_sys_output_dot_q(c->s, PL_OUT_TIP, xv + c->nd);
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
    *tip = pl_sys_output_dot_q(c->s, PL_OUT_TIP, xv);
    *rate = pl_sys_output_dot_q(c->s, PL_OUT_TIP, xv + c->nd);
}

static void track_peak(pl_sim_ctx *c, double t, double tip)
{
    if (fabs(tip) > fabs(c->stats->peak_tip)) {
        c->stats->peak_tip = tip;
        c->stats->peak_tip_time = t;
    }
}

/* Emits the output row of state x at time t. */
static pl_status emit_row(pl_sim_ctx *c, double t, const double *xv, pl_sim_sink sink, void *su,
                          pl_error *err)
{
    const pl_system *s = c->s;
    scatter(c, xv, c->z);
    scatter(c, xv + c->nd, c->zd);
    double save_mid = c->seg_mid;
    c->seg_mid = t; /* right-continuous inputs on the row */
    eval_inputs(c, t);
    c->seg_mid = save_mid;
    pl_sys_z_to_q(s, c->z, c->q);
    pl_sys_z_to_q(s, c->zd, c->qd);
    pl_system_outputs(s, c->q, c->y);
    double tip, rate;
    tip_of(c, xv, &tip, &rate);
    double ek = 0.0, ep = 0.0;
    pl_sys_energy(s, c->z, c->zd, c->u, &ek, &ep, c->work); /* also condenses c->z with u */
    if (!isfinite(ek + ep) || !isfinite(tip) || !isfinite(rate))
        return pl_fail(err, PL_E_NUMERIC, "the state became NaN or Inf at t = %.9g s", t);
    if (c->o->field_points > 0) {
        pl_sys_z_to_r(s, c->z, c->work);
        for (int k = 0; k < c->o->field_points; k++) {
            double x = c->o->field_points > 1
                           ? s->params.length * (double)k / (double)(c->o->field_points - 1)
                           : s->params.length;
            double cv;
            pl_status st = s->deflection(s, c->work, x, &c->field[k], &cv);
            if (st) return pl_fail(err, st, "deflection at x = %.9g m failed at t = %.9g s", x, t);
        }
    }
    track_peak(c, t, tip);
    if (c->rows == 0) c->stats->energy_initial = ek + ep;
    c->stats->energy_final = ek + ep;
    c->stats->final_theta = c->q[0];
    c->stats->t_reached = t;
    c->rows++;
    if (sink) { /* the row is delivered even when it shows the divergence: it is finite */
        pl_sim_row row = {t, c->q, c->qd, c->y, c->u, ek + ep, rate,
                          c->o->field_points > 0 ? c->field : NULL};
        if (sink(&row, su))
            return pl_fail(err, PL_E_INTERRUPTED, "stopped by the output sink at t = %.9g s", t);
    }
    double lim = c->o->max_tip > 0.0 ? c->o->max_tip : 10.0 * s->params.length;
    if (fabs(tip) > lim)
        return pl_fail(err, PL_E_NUMERIC,
                       "the response diverged: |w(L)| = %.6g m exceeds %.6g m at t = %.9g s", fabs(tip),
                       lim, t);
    return PL_OK;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static pl_status check_options(const pl_system *s, const pl_sim_options *o, pl_error *err)
{
    if (!(isfinite(o->t_end) && o->t_end > 0.0))
        return pl_fail(err, PL_E_INVALID, "t_end = %g: out of range (allowed: > 0 s, finite)", o->t_end);
    if (!(isfinite(o->dt_out) && o->dt_out > 0.0))
        return pl_fail(err, PL_E_INVALID, "dt_out = %g: out of range (allowed: > 0 s, finite)", o->dt_out);
    if (o->t_end / o->dt_out > 1e9)
        return pl_fail(err, PL_E_INVALID, "t_end/dt_out = %g rows: too many (allowed: at most 1e9)",
                       o->t_end / o->dt_out);
    if (!(o->rtol > 0.0 && o->rtol < 1.0))
        return pl_fail(err, PL_E_INVALID, "rtol = %g: out of range (allowed: 0 < rtol < 1)", o->rtol);
    if (!(o->atol > 0.0 && isfinite(o->atol)))
        return pl_fail(err, PL_E_INVALID, "atol = %g: out of range (allowed: > 0, finite)", o->atol);
    if (o->method != PL_SIM_BDF && o->method != PL_SIM_ADAMS && o->method != PL_SIM_ESDIRK)
        return pl_fail(err, PL_E_INVALID, "method = %d: unknown (allowed: bdf, adams, esdirk)",
                       (int)o->method);
    if (o->field_points < 0 || o->field_points > 100000)
        return pl_fail(err, PL_E_INVALID, "field_points = %d: out of range (allowed: 0 to 100000)",
                       o->field_points);
    if (o->method == PL_SIM_ESDIRK && o->max_order != 0)
        return pl_fail(err, PL_E_INVALID,
                       "max_order = %d: applies to the bdf and adams methods only (allowed with esdirk: 0)",
                       o->max_order);
    if (o->max_order < 0 || o->max_order > (o->method == PL_SIM_ADAMS ? 12 : 5))
        return pl_fail(err, PL_E_INVALID, "max_order = %d: out of range (allowed: 0 = automatic, 1 to %d)",
                       o->max_order, o->method == PL_SIM_ADAMS ? 12 : 5);
    if (!(o->rate_scale >= 0.0 && isfinite(o->rate_scale)))
        return pl_fail(err, PL_E_INVALID, "rate_scale = %g: out of range (allowed: >= 0 1/s, finite)", o->rate_scale);
    if (!(o->max_tip >= 0.0) || o->max_steps < 0)
        return pl_fail(err, PL_E_INVALID, "max_tip and max_steps must be >= 0");
    int nq = s->nq;
    char name[PL_NAME_LEN];
    for (int i = 0; i < nq; i++)
        if ((o->q0 && !isfinite(o->q0[i])) || (o->qdot0 && !isfinite(o->qdot0[i])))
            return pl_fail(err, PL_E_INVALID, "initial state: %s is not finite (allowed: finite values)",
                           pl_system_dof_name(s, i, name));
    return PL_OK;
}

/* Per-coordinate absolute tolerances: atol for mechanical coordinates (m, rad) and their rates;
 * atol h_L/beta_L for the electrical coordinates d of the full FEM (they are about h_L/beta_L
 * times the strain, NOTES "Numerical cautions": an unscaled atol would leave them unchecked);
 * a loose atol PL_ELEC_RATE_FACTOR atol on their rates, which are round-off (the electrical modes
 * near 1e10 rad/s follow the strain quasi-statically): holding them tightly makes the error test
 * chase noise (measured on the 8-element full FEM: 20000 refactorizations and a stall at the end
 * of the pulse with the scaled rate tolerance, 72000 steps like the reduced model with this one). */
#define PL_ELEC_RATE_FACTOR 1e3
static void fill_atol(const pl_sim_ctx *c, double atol, double rate_scale, double *a)
{
    const pl_system *s = c->s;
    double es = s->d.h_L > 0.0 ? s->d.h_L / s->d.beta_L : 1.0 / s->d.beta_L;
    for (int i = 0; i < c->nd; i++) {
        double v = s->dof_elec[s->qz[i]] ? atol * es : atol;
        a[i] = v;
        a[c->nd + i] = s->dof_elec[s->qz[i]] ? atol * PL_ELEC_RATE_FACTOR : atol * rate_scale;
    }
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
static void collect_counters(pl_sim_ctx *c)
{
    long steps, iters, fails;
    pl_integ_counters(c, &steps, &iters, &fails);
    c->stats->steps += steps;
    c->stats->nonlin_iters += iters;
    c->stats->err_test_fails += fails;
    c->conv_fails_seen = 0;
}

static void ctx_free(pl_sim_ctx *c)
{
    pl_integ_free(c);
    if (c->ls) SUNLinSolFreeEmpty(c->ls);
    if (c->nls) SUNNonlinSolFree(c->nls);
    if (c->x) N_VDestroy(c->x);
    if (c->sunctx) SUNContext_Free(&c->sunctx);
    pl_sim_linsol_free(c);
    pl_free(c->mem);
}

pl_status pl_simulate(const pl_system *s, const pl_sim_options *o, pl_sim_sink sink,
                      void *sink_user, pl_sim_stats *stats, pl_error *err)
{
    pl_sim_stats local;
    if (!stats) stats = &local;
    memset(stats, 0, sizeof *stats);
    double wall0 = now_seconds();
    pl_status st = check_options(s, o, err);
    if (st) return st;

    pl_sim_ctx c;
    memset(&c, 0, sizeof c);
    c.s = s;
    c.o = o;
    c.stats = stats;
    c.nz = s->nz;
    c.nd = s->nq;
    size_t nz = (size_t)s->nz, nu = (size_t)s->nu, ny = (size_t)s->ny;
    size_t fp = (size_t)o->field_points, nr = s->nr > 0 ? (size_t)s->nr : 0;
    c.mem = pl_dalloc(6 * nz + 2 * nu + ny + fp + nr, err);
    if (!c.mem) return PL_E_NOMEM;
    double *m = c.mem;
    c.z = m, m += nz;
    c.zd = m, m += nz;
    c.f = m, m += nz;
    c.work = m, m += 3 * nz;
    c.q = c.f;
    c.qd = c.work + 2 * nz; /* nq <= nz */
    c.u = m, m += nu;
    c.uc = m, m += nu;
    c.y = m, m += ny;
    c.field = m, m += fp;
    c.wood = m;
    st = pl_sim_linsol_alloc(&c, err);
    if (st) {
        ctx_free(&c);
        return st;
    }

    /* Breaks of every input inside (0, t_end), sorted and without duplicates. */
    int nb = 0;
    for (int j = 0; o->inputs && j < s->nu; j++) nb += pl_signal_breaks(o->inputs[j], 0.0, o->t_end, NULL, 0);
    double *breaks = pl_dalloc((size_t)nb + 1, err);
    if (!breaks) {
        ctx_free(&c);
        return PL_E_NOMEM;
    }
    int k = 0;
    for (int j = 0; o->inputs && j < s->nu; j++)
        k += pl_signal_breaks(o->inputs[j], 0.0, o->t_end, breaks + k, nb - k);
    qsort(breaks, (size_t)nb, sizeof(double), cmp_double);
    int nbu = 0;
    for (int i = 0; i < nb; i++)
        if (nbu == 0 || breaks[i] > breaks[nbu - 1] * (1.0 + 1e-14) + 1e-300) breaks[nbu++] = breaks[i];
    breaks[nbu] = o->t_end;

    /* Initial state. */
    int nd = c.nd, flag = 0;
    pl_error ierr = {0};
    if (SUNContext_Create(NULL, &c.sunctx) != 0) {
        pl_free(breaks);
        ctx_free(&c);
        return pl_fail(err, PL_E_NOMEM, "SUNDIALS context could not be created");
    }
    c.x = N_VNew_Serial(2 * nd, c.sunctx);
    N_Vector av = c.x ? N_VNew_Serial(2 * nd, c.sunctx) : NULL; /* the integrator keeps a copy */
    if (!c.x || !av) {
        if (av) N_VDestroy(av);
        pl_free(breaks);
        ctx_free(&c);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the integrator state (%d values)", 2 * nd);
    }
    double *xv = N_VGetArrayPointer(c.x);
    memset(xv, 0, sizeof(double) * 2 * (size_t)nd);
    if (o->q0) {
        pl_sys_q_to_z(s, o->q0, c.z);
        for (int i = 0; i < nd; i++) xv[i] = c.z[s->qz[i]];
    }
    if (o->qdot0) {
        pl_sys_q_to_z(s, o->qdot0, c.zd);
        for (int i = 0; i < nd; i++) xv[nd + i] = c.zd[s->qz[i]];
    }
    fill_atol(&c, o->atol, o->rate_scale > 0.0 ? o->rate_scale : 1e3, N_VGetArrayPointer(av));

    c.seg_mid = 0.5 * breaks[0];
#define PL_CV(call, what)                                        \
    do {                                                         \
        flag = (call);                                           \
        if (flag < 0) {                                          \
            st = integ_fail(&c, flag, what, err);                \
            goto done;                                           \
        }                                                        \
    } while (0)
    {
        /* BDF orders 3-5 are unstable near the imaginary axis, where the undamped high modes
         * of a fine FEM mesh sit: they would hold the step to h ~ 1/omega_max. Orders 1-2 are
         * A-stable. */
        int fem = s->opt.kind != PL_MODEL_AMM;
        int qmax = o->max_order > 0 ? o->max_order : (o->method == PL_SIM_ADAMS ? 12 : (fem ? 2 : 5));
        flag = pl_integ_create(&c, rhs, tip_rate_root, err_handler, av, qmax,
                               o->max_steps > 0 ? o->max_steps : 100000);
        N_VDestroy(av); /* copied by the tolerance set-up: 2 nd values less at the peak */
        if (flag < 0) {
            st = integ_fail(&c, flag, "the integrator set-up", err);
            goto done;
        }
    }

    st = emit_row(&c, 0.0, xv, sink, sink_user, err);
    if (st) goto done;
    {
        /* Rows at k dt_out (k = 1..n_out) and at t_end; segments end at the input breaks. */
        long n_out = (long)floor(o->t_end / o->dt_out * (1.0 + 1e-12));
        long kout = 1;
        int end_row = 0, first_root = 1;
        double t = 0.0;
        for (int seg = 0; seg <= nbu && !end_row; seg++) {
            double b = breaks[seg], tol_b = 1e-12 * (fabs(b) > 1.0 ? fabs(b) : 1.0);
            c.seg_mid = 0.5 * (t + b);
            if (seg > 0) {
                collect_counters(&c);
                PL_CV(pl_integ_reinit(&c, t, rhs), "the restart at an input break");
            }
            PL_CV(pl_integ_set_stop(&c, b), "the stop time");
            for (;;) {
                double tk = kout <= n_out ? (double)kout * o->dt_out : o->t_end;
                int row = 1;
                if (tk > b + tol_b) tk = b, row = 0; /* reach the break, no row there */
                else if (tk >= b - tol_b) tk = b;
                double tret = t;
                while (tret < tk) {
                    if (o->stop && *o->stop) {
                        st = pl_fail(err, PL_E_INTERRUPTED, "interrupted at t = %.9g s", (double)tret);
                        goto done;
                    }
                    flag = pl_integ_advance(&c, tk, &tret);
                    if (flag < 0) {
                        st = integ_fail(&c, flag, "the integrator", err);
                        goto done;
                    }
                    if (flag == PL_INTEG_ROOT) {
                        double tip, rate;
                        tip_of(&c, xv, &tip, &rate);
                        if (first_root && tret > 0.0) {
                            stats->first_extremum_tip = tip;
                            stats->first_extremum_time = tret;
                            first_root = 0;
                        }
                        track_peak(&c, tret, tip);
                    }
                    if (flag == PL_INTEG_TSTOP) tret = tk; /* exactly at the break */
                }
                t = tk;
                if (row) {
                    if (t >= o->t_end - tol_b) end_row = 1, t = o->t_end;
                    st = emit_row(&c, t, xv, sink, sink_user, err);
                    if (st) goto done;
                    if (kout <= n_out) kout++;
                }
                if (end_row || t >= b) break;
            }
        }
    }
    st = PL_OK;
done:
    if (c.integ) collect_counters(&c);
    stats->rhs_evals = c.n_rhs;
    stats->jac_evals = c.n_factor;
    stats->lin_solves = c.n_solve;
    stats->wall_seconds = now_seconds() - wall0;
    (void)ierr;
    pl_free(breaks);
    ctx_free(&c);
    return st;
#undef PL_CV
}

pl_status pl_sim_static_deflection(const pl_system *s, const double *u, double *q, pl_error *err)
{
    int nz = s->nz, k = s->k, hub = s->hub;
    pl_bandlu lu = {0};
    pl_status st = pl_bandlu_init(&lu, nz, k, err);
    if (st) return st;
    double *z = pl_dalloc((size_t)nz, err);
    if (!z) {
        pl_bandlu_free(&lu);
        return PL_E_NOMEM;
    }
    /* K with the hub row and column replaced by the identity (theta = z_hub = 0); the condensed
     * rows keep K, so the solve applies K_red for the reduced FEM. */
    for (int j = 0; j < nz; j++)
        for (int i = j - k < 0 ? 0 : j - k; i <= j + k && i < nz; i++)
            PL_BANDLU_AT(&lu, i, j) = (i == hub || j == hub) ? (i == j ? 1.0 : 0.0) : PL_BAND_AT(&s->K, i, j);
    st = pl_bandlu_factor(&lu, err);
    if (st) {
        pl_free(z);
        pl_bandlu_free(&lu);
        return pl_fail(err, PL_E_NUMERIC, "static deflection: the stiffness with the hub pinned is singular");
    }
    for (int j = 0; u && j < s->nu; j++) pl_spvec_axpy(&s->B[j], u[j], z); /* z = B u */
    z[hub] = 0.0;
    pl_bandlu_solve(&lu, z, 1);
    st = PL_OK;
    for (int i = 0; i < nz; i++)
        if (!isfinite(z[i])) st = pl_fail(err, PL_E_NUMERIC, "static deflection is not finite");
    if (st == PL_OK) pl_sys_z_to_q(s, z, q);
    pl_free(z);
    pl_bandlu_free(&lu);
    return st;
}
