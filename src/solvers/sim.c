/* Nonlinear time simulation of the common system on SUNDIALS (sim_integrator.c: ARKODE ESDIRK
 * or CVODE BDF with Newton iterations, or CVODE Adams with fixed-point iterations): the options,
 * the right-hand side and pl_simulate, a loop over the stepping state of sim_state.c. The state
 * is x = [z_d; z_d'; xc] with z_d the dynamic solver coordinates (system.h) and xc the states
 * of a continuous linear controller: the condensed electrical coordinates of the reduced FEM are
 * solved for inside the right-hand side, never integrated. The Newton matrix I - gamma J,
 * J ~ [[0, I], [-M^-1 K, -M^-1 D]] plus the controller's feedback, is solved exactly by one band
 * solve with M + gamma D + gamma^2 K and a low-rank correction (sim_linsol), so a step costs
 * O(N) for the FEM. */
#define _POSIX_C_SOURCE 200809L
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

void pl_sim_options_default(pl_sim_options *o)
{
    memset(o, 0, sizeof *o);
    o->t_end = 2.0;
    o->dt_out = 1e-3;
    o->rtol = 1e-8;
    o->atol = 0.0; /* automatic: rtol * PL_SIM_ATOL_SIZE * L */
    o->rate_scale = 0.0; /* automatic (sim_state.c) */
    o->method = PL_SIM_ESDIRK;
    o->rho_inf = 0.9;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Scatter the dynamic entries v (nd) into z (nz), the condensed entries zeroed. */
static void scatter(const pl_sim_ctx *c, const double *v, double *z)
{
    const pl_system *s = c->s;
    for (int i = 0; i < c->nd; i++) z[s->qz[i]] = v[i];
    for (int a = 0; a < s->n_alg; a++) z[s->cond_z[a]] = 0.0;
}

/* Acceleration a = M(q)^-1 (B u - K z - D z' - g) in c->f, from c->z, c->zd, c->u; with a
 * prescribed hub motion the hub's theta''(t) and the elastic rows (sim_prescribed.c). */
void pl_sim_accel(pl_sim_ctx *c, double t)
{
    const pl_system *s = c->s;
    pl_sys_condense_fast(s, c->z, c->u, c->work);
    pl_sys_force(s, c->z, c->zd, c->u, c->f, c->work);
    double phi = 0.0;
    if (!c->o->linear) {
        pl_sys_add_gyroscopic_phi(s, c->z, c->zd, c->f, &phi, c->work);
    }
    c->phi_last = phi;
    if (c->o->hub_motion) c->tau = pl_simp_solve(c, t, phi, c->f);
    else pl_sys_mass_solve(s, phi, c->f);
}

int pl_sim_rhs(sunrealtype t, N_Vector x, N_Vector xdot, void *user)
{
    pl_sim_ctx *c = user;
    const double *xv = N_VGetArrayPointer(x);
    double *dv = N_VGetArrayPointer(xdot);
    int nd = c->nd;
    for (int i = 0; i < c->nx; i++)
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
    if (pl_simc_inputs(c, t, xv + 2 * nd, c->nc > 0 ? dv + 2 * nd : NULL)) {
        c->fail_ctrl = 1;
        c->fail_t = t;
        return -1;
    }
    /* The accelerations depend on t only through the inputs u and, with a prescribed hub
     * motion, theta''(t): the same mechanical state and inputs as a held evaluation give the
     * same accelerations, bit for bit. That is frequent: ARKODE's Newton iteration of every
     * stage starts at the step's initial state, and the inputs are constant between their
     * breaks. The held evaluation is replaced by a new one only when the call before was not
     * answered by it either: the stages' own evaluations between those at the initial state
     * (one each) leave it in place, a new step (two new states in a row) replaces it. The
     * linearized model with the exact Newton matrix deduces its stage derivatives (no
     * evaluations in between): there every new state replaces it. */
    size_t nx2 = sizeof(double) * 2 * (size_t)nd, nub = sizeof(double) * (size_t)c->s->nu;
    if (c->rc_valid && !c->o->hub_motion && memcmp(xv, c->rc_x, nx2) == 0 && memcmp(c->u, c->rc_u, nub) == 0) {
        for (int i = 0; i < nd; i++) {
            dv[i] = xv[nd + i];
            dv[nd + i] = c->rc_a[i];
        }
        c->phi_last = c->rc_phi;
        c->rc_hit = 1;
        return 0;
    }
    int keep = c->rc_valid && c->rc_hit && !c->newton_exact;
    c->rc_hit = 0;
    pl_sim_accel(c, t);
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
    if (keep) return 0;
    memcpy(c->rc_x, xv, nx2);
    memcpy(c->rc_u, c->u, nub);
    for (int i = 0; i < nd; i++) c->rc_a[i] = dv[nd + i];
    c->rc_phi = c->phi_last;
    c->rc_valid = 1;
    return 0;
}

/* atol = rtol s L: s = 1e-2 down to the default rtol 1e-8 (the runs as they were), 1e-5 from
 * rtol 1e-10 on, geometric in between. With s = 1e-2 the absolute part dominates the rates
 * (atol rate_scale = 10 rtol m/s against motions of 0.1-1 m/s): a tighter rtol would tighten
 * little; with 1e-5 the error follows rtol for motions above 10 um (measured on the PD and
 * state-feedback closed loops of tests/test_closed_loop.c: BDF's error then stays within
 * 1e-8 of the largest value at rtol 1e-10, 3e-8 with s = 1e-4). */
double pl_sim_auto_atol(double rtol, double length)
{
    double s = PL_SIM_ATOL_SIZE;
    if (rtol <= 1e-10) s = 1e-5;
    else if (rtol < 1e-8) s = PL_SIM_ATOL_SIZE * pow(rtol / 1e-8, 1.5);
    return rtol * (s * length);
}

/* t_end, dt_out and the number of rows: pl_simulate's own options. */
static pl_status check_run(const pl_sim_options *o, pl_error *err)
{
    if (!(isfinite(o->t_end) && o->t_end > 0.0))
        return pl_fail(err, PL_E_INVALID, "t_end = %g: out of range (allowed: > 0 s, finite)", o->t_end);
    if (!(isfinite(o->dt_out) && o->dt_out > 0.0))
        return pl_fail(err, PL_E_INVALID, "dt_out = %g: out of range (allowed: > 0 s, finite)", o->dt_out);
    if (o->t_end / o->dt_out > 1e9)
        return pl_fail(err, PL_E_INVALID, "t_end/dt_out = %g rows: too many (allowed: at most 1e9)",
                       o->t_end / o->dt_out);
    return PL_OK;
}

pl_status pl_sim_check_options(const pl_system *s, const pl_sim_options *o, pl_error *err)
{
    if (!(o->rtol > 0.0 && o->rtol < 1.0))
        return pl_fail(err, PL_E_INVALID, "rtol = %g: out of range (allowed: 0 < rtol < 1)", o->rtol);
    if (!(o->atol >= 0.0 && isfinite(o->atol)))
        return pl_fail(err, PL_E_INVALID, "atol = %g: out of range (allowed: 0 = automatic, or > 0, finite)",
                       o->atol);
    if (o->method == PL_SIM_EXACT)
        return pl_fail(err, PL_E_INVALID,
                       "method = exact: runs through pl_simulate only (allowed in the stepping API: "
                       "bdf, adams, esdirk, genalpha)");
    if (o->method != PL_SIM_BDF && o->method != PL_SIM_ADAMS && o->method != PL_SIM_ESDIRK &&
        o->method != PL_SIM_GENALPHA)
        return pl_fail(err, PL_E_INVALID, "method = %d: unknown (allowed: bdf, adams, esdirk, genalpha)",
                       (int)o->method);
    if (o->method == PL_SIM_GENALPHA && !(o->rho_inf >= 0.0 && o->rho_inf <= 1.0))
        return pl_fail(err, PL_E_INVALID, "rho_inf = %g: out of range (allowed: 0 to 1)", o->rho_inf);
    if (o->field_points < 0 || o->field_points > 100000)
        return pl_fail(err, PL_E_INVALID, "field_points = %d: out of range (allowed: 0 to 100000)",
                       o->field_points);
    if ((o->method == PL_SIM_ESDIRK || o->method == PL_SIM_GENALPHA) && o->max_order != 0)
        return pl_fail(err, PL_E_INVALID,
                       "max_order = %d: applies to the bdf and adams methods only (allowed with %s: 0)",
                       o->max_order, o->method == PL_SIM_ESDIRK ? "esdirk" : "genalpha");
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
    return pl_simc_check(s, o, err);
}

/* Hands the current row of sim to the sink; a diverged tip is reported after its row. */
static pl_status deliver(pl_sim *sim, double t, pl_sim_sink sink, void *su, pl_error *err)
{
    pl_sim_row row;
    pl_error div = {0};
    int diverged = pl_sim_row_of(sim, &row, &div);
    row.t = t;
    if (sink && sink(&row, su)) /* delivered even when it shows the divergence: it is finite */
        return pl_fail(err, PL_E_INTERRUPTED, "stopped by the output sink at t = %.9g s", t);
    if (diverged) return pl_fail(err, div.status, "%s", div.message);
    return PL_OK;
}

pl_status pl_simulate(const pl_system *s, const pl_sim_options *o, pl_sim_sink sink,
                      void *sink_user, pl_sim_stats *stats, pl_error *err)
{
    pl_sim_stats local;
    if (!stats) stats = &local;
    memset(stats, 0, sizeof *stats);
    double wall0 = now_seconds();
    pl_status st = check_run(o, err);
    if (st) return st;
    if (o->method == PL_SIM_EXACT) return pl_sim_exact(s, o, sink, sink_user, stats, err);
    pl_sim *sim = NULL;
    st = pl_sim_create_run(s, o, o->t_end, &sim, err);
    if (st) {
        stats->wall_seconds = now_seconds() - wall0;
        return st;
    }
    /* Rows at k dt_out (k = 1..n_out) and at t_end; the stepping state stops the integrator
     * at the input breaks and samples, and at t_end (its horizon). */
    long n_out = (long)floor(o->t_end / o->dt_out * (1.0 + 1e-12));
    double tol_end = 1e-12 * (o->t_end > 1.0 ? o->t_end : 1.0);
    st = deliver(sim, 0.0, sink, sink_user, err);
    for (long kout = 1; st == PL_OK; kout++) {
        double tk = kout <= n_out ? (double)kout * o->dt_out : o->t_end;
        pl_error div = {0};
        st = pl_sim_advance_to(sim, tk, 1, &div);
        double t = pl_sim_time(sim);
        int end = t >= o->t_end - tol_end;
        if (st != PL_OK) {
            pl_sim_row row;
            if (!pl_sim_row_of(sim, &row, &div)) { /* a failure: no row */
                pl_fail(err, st, "%s", div.message);
                break;
            }
        }
        st = deliver(sim, end ? o->t_end : t, sink, sink_user, err);
        if (end) break;
    }
    pl_sim_get_stats(sim, stats);
    stats->wall_seconds = now_seconds() - wall0;
    pl_sim_free(sim);
    return st;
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
