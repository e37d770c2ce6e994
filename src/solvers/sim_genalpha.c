/* The generalized-alpha integrator (Chung and Hulbert 1993) of the second-order system, in the
 * form of Arnold and Bruls (2007) that keeps the equations of motion exact at every step end:
 *     q1 = q0 + h v0 + h^2 ((1/2 - beta) a0 + beta a1),   v1 = v0 + h ((1 - gam) a0 + gam a1),
 *     (1 - am) a1 + am a0 = (1 - af) q''1 + af q''0,       q''1 = accel(t1, q1, v1),
 * with the pseudo-accelerations a and, from the spectral radius rho at infinite frequency,
 * am = (2 rho - 1)/(rho + 1), af = rho/(rho + 1), gam = 1/2 - am + af, beta = (1 - am + af)^2/4:
 * second order, unconditionally stable on linear undamped systems, the three roots of an
 * unresolved mode at -rho. The states xc of a continuous controller take the velocity update
 * with their derivative in place of q''. The state is x = [q; v; xc] as for the other methods.
 *
 * Newton iteration on the step's accelerations A = [q''1; xc'1]: q1 and v1 are affine in A with
 * slopes kb = h^2 beta (1 - af)/(1 - am) and ka = h gam (1 - af)/(1 - am), so the Newton matrix
 * is M + ka D + kb K (+ the controller's feedback). The structured solve of sim_linsol.c factors
 * M + g D + g^2 K with g = sqrt(kb): exact in the mass and the stiffness, ka/g - 1 (under 7 % for
 * any rho) off in the damping, so the iteration contracts by about that times the damping
 * ratio; the hub row's nonlinearity is left to the iteration as in ESDIRK.
 *
 * Step control: the local error of q is (beta - 1/6 + (am - af)/2) h^3 q''' (the pseudo-
 * acceleration lags q'' by (am - af) h), estimated with h q''' ~ q''1 - q''0 and held to
 * rtol |q| + atol per coordinate as in the other methods. The rates and the controller states
 * are not tested: they follow from q over a step, and a test of the rates (h^3 q'''' from second
 * differences) cost 5 times the steps for no gain on the paper's scenario (errors against the
 * exact solution 2e-8 m at the peak and 1e-6 rad of theta with it, 1e-7 m and 7e-7 rad without).
 * A restart (an input break or a sample, where q'' jumps) takes a0 = q''0 + (am - af)(q''1 - q''0)
 * in its first step, so the restart costs no order. Between steps the state is the cubic Hermite
 * interpolant (dense output for rows and for the tip-rate root). */
#include "sim.h"

#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <string.h>

#define PL_GA_MAX_ITERS 6
#define PL_GA_NEWTON_TOL 0.01 /* Newton correction in units of the error tolerance */
#define PL_GA_GROW 2.0        /* largest step growth per accepted step */
#define PL_GA_SHRINK 0.2      /* smallest step ratio after a failed error test */
#define PL_GA_SAFETY 0.9
#define PL_GA_H0 1e-6 /* s: first step of a fresh start; grows by PL_GA_GROW per step */

typedef struct pl_ga {
    pl_sim_ctx *c;
    CVRhsFn rhs;
    CVRootFn root;
    int nd, nc, nx, na;      /* na = nd + nc: the accelerated entries x[nd..nx) */
    double am, af, beta, gam, cerr; /* coefficients, error constant of q */
    double *mem;
    double *x0, *f0, *a0;    /* accepted state at t0: x, x' = [v; q''; xc'], pseudo-accel */
    double *xp, *fp;         /* the state at tp (start of the last step) for the interpolant */
    double *x1, *f1, *a1, *acc, *dx, *atol;
    N_Vector nx1, nf1, nout;
    double t0, tp, h, g, rate, gp_root, g0_root;
    double tstop, t_root, h_fixed;
    int have_stop, root_pending, first, need_start;
    long steps, iters, err_fails, conv_fails, max_steps;
    long factor_seen;        /* c->n_factor when the rate estimate was reset */
} pl_ga;

void pl_ga_coefficients(double rho, double *am, double *af, double *beta, double *gam)
{
    *am = (2.0 * rho - 1.0) / (rho + 1.0);
    *af = rho / (rho + 1.0);
    *gam = 0.5 - *am + *af;
    *beta = 0.25 * (1.0 - *am + *af) * (1.0 - *am + *af);
}

void pl_ga_free(pl_sim_ctx *c)
{
    pl_ga *ga = c->integ;
    if (!ga) return;
    if (ga->nx1) N_VDestroy(ga->nx1);
    if (ga->nf1) N_VDestroy(ga->nf1);
    if (ga->nout) N_VDestroy(ga->nout);
    pl_free(ga->mem);
    pl_free(ga);
    c->integ = NULL;
}

int pl_ga_create(pl_sim_ctx *c, CVRhsFn rhs, CVRootFn root, N_Vector atol, long max_steps)
{
    pl_ga *ga = pl_calloc(1, sizeof *ga);
    if (!ga) return PL_INTEG_NOMEM;
    c->integ = ga;
    ga->c = c;
    ga->rhs = rhs;
    ga->root = root;
    ga->nd = c->nd;
    ga->nc = c->nc;
    ga->nx = c->nx;
    ga->na = c->nx - c->nd;
    ga->max_steps = max_steps;
    pl_ga_coefficients(c->o->rho_inf, &ga->am, &ga->af, &ga->beta, &ga->gam);
    ga->cerr = fabs(ga->beta - 1.0 / 6.0 + 0.5 * (ga->am - ga->af));
    size_t nx = (size_t)ga->nx, na = (size_t)ga->na;
    ga->mem = pl_dalloc(8 * nx + 3 * na, NULL);
    if (!ga->mem) return PL_INTEG_NOMEM;
    double *m = ga->mem;
    ga->x0 = m, m += nx;
    ga->f0 = m, m += nx;
    ga->xp = m, m += nx;
    ga->fp = m, m += nx;
    ga->x1 = m, m += nx;
    ga->f1 = m, m += nx;
    ga->dx = m, m += nx;
    ga->atol = m, m += nx;
    ga->a0 = m, m += na;
    ga->a1 = m, m += na;
    ga->acc = m;
    memcpy(ga->atol, N_VGetArrayPointer(atol), sizeof(double) * nx);
    ga->nx1 = N_VMake_Serial(ga->nx, ga->x1, c->sunctx);
    ga->nf1 = N_VMake_Serial(ga->nx, ga->f1, c->sunctx);
    ga->nout = N_VMake_Serial(ga->nx, ga->dx, c->sunctx);
    if (!ga->nx1 || !ga->nf1 || !ga->nout) return PL_INTEG_NOMEM;
    return pl_ga_reinit(c, 0.0, 1); /* from c->x at t = 0, as the SUNDIALS packages' creation */
}

/* The right-hand side at (t, x1) into f1: 0, > 0 recoverable (a NaN), < 0 not. */
static int eval(pl_ga *ga, double t)
{
    return ga->rhs(t, ga->nx1, ga->nf1, ga->c);
}

static double root_fn(pl_ga *ga, double t, N_Vector x)
{
    double g = 0.0;
    ga->root(t, x, &g, ga->c);
    return g;
}

/* The derivative at the start of a run or a restart, on the first advance: the stepping state
 * opens the segment (its inputs) after the restart. */
static int start(pl_ga *ga)
{
    memcpy(ga->x1, ga->x0, sizeof(double) * (size_t)ga->nx);
    if (eval(ga, ga->t0) != 0) return PL_GA_RHS_FAIL;
    memcpy(ga->f0, ga->f1, sizeof(double) * (size_t)ga->nx);
    memcpy(ga->xp, ga->x0, sizeof(double) * (size_t)ga->nx);
    memcpy(ga->fp, ga->f0, sizeof(double) * (size_t)ga->nx);
    memcpy(ga->a0, ga->f0 + ga->nd, sizeof(double) * (size_t)ga->na);
    ga->g0_root = root_fn(ga, ga->t0, ga->nx1);
    ga->need_start = 0;
    return 0;
}

int pl_ga_reinit(pl_sim_ctx *c, double t, int fresh)
{
    pl_ga *ga = c->integ;
    memcpy(ga->x0, N_VGetArrayPointer(c->x), sizeof(double) * (size_t)ga->nx);
    ga->t0 = ga->tp = t;
    ga->first = ga->need_start = 1;
    ga->have_stop = ga->root_pending = 0;
    ga->steps = ga->iters = ga->err_fails = ga->conv_fails = 0;
    ga->rate = 1.0;
    if (fresh || !(ga->h > 0.0)) ga->h = PL_GA_H0;
    return 0;
}

int pl_ga_set_stop(pl_sim_ctx *c, double t)
{
    pl_ga *ga = c->integ;
    ga->tstop = t;
    ga->have_stop = 1;
    return 0;
}

void pl_ga_fix_step(pl_sim_ctx *c, double h) { ((pl_ga *)c->integ)->h_fixed = h > 0.0 ? h : 0.0; }

double pl_ga_time(const pl_sim_ctx *c) { return c->integ ? ((const pl_ga *)c->integ)->t0 : 0.0; }
double pl_ga_gamma(const pl_sim_ctx *c) { return ((const pl_ga *)c->integ)->g; }
long pl_ga_conv_fails(const pl_sim_ctx *c) { return ((const pl_ga *)c->integ)->conv_fails; }

void pl_ga_counters(const pl_sim_ctx *c, long *steps, long *iters, long *fails)
{
    const pl_ga *ga = c->integ;
    *steps = ga->steps;
    *iters = ga->iters;
    *fails = ga->err_fails;
}

const char *pl_ga_flag_name(int flag)
{
    switch (flag) {
    case PL_GA_TOO_MUCH_WORK: return "GA_TOO_MUCH_WORK: max_steps steps taken before the output time";
    case PL_GA_STEP_TINY: return "GA_STEP_TINY: the step size fell below the time's resolution";
    case PL_GA_RHS_FAIL: return "GA_RHS_FAIL: the right-hand side failed";
    case PL_GA_LSOLVE_FAIL: return "GA_LSOLVE_FAIL: the Newton solve failed unrecoverably";
    default: return "GA_UNKNOWN";
    }
}

/* x1 from the accelerations acc: the Newmark updates with a1 from the alpha relation. */
static void update(pl_ga *ga, double h)
{
    int nd = ga->nd;
    double am = ga->am, af = ga->af, beta = ga->beta, gam = ga->gam, d = am - af;
    for (int j = 0; j < ga->na; j++) {
        int i = nd + j;
        double a0 = ga->first ? ga->f0[i] + d * (ga->acc[j] - ga->f0[i]) : ga->a0[j];
        double a1 = ((1.0 - af) * ga->acc[j] + af * ga->f0[i] - am * a0) / (1.0 - am);
        ga->a1[j] = a1;
        if (i < 2 * nd) ga->x1[i - nd] = ga->x0[i - nd] + h * ga->x0[i] + h * h * ((0.5 - beta) * a0 + beta * a1);
        ga->x1[i] = ga->x0[i] + h * ((1.0 - gam) * a0 + gam * a1);
    }
}

/* The slopes dq1/dA and dv1/dA of the step (the first after a restart has its own). */
static void slopes(const pl_ga *ga, double h, double *ka, double *kb)
{
    double am = ga->am, af = ga->af, d = am - af;
    double da1 = ga->first ? ((1.0 - af) - am * d) / (1.0 - am) : (1.0 - af) / (1.0 - am);
    double da0 = ga->first ? d : 0.0;
    *kb = h * h * ((0.5 - ga->beta) * da0 + ga->beta * da1);
    *ka = h * ((1.0 - ga->gam) * da0 + ga->gam * da1);
}

/* The weighted RMS norm of the first n entries of e (weights of the state's first n entries). */
static double wrms(const pl_ga *ga, const double *e, int n)
{
    double rtol = ga->c->o->rtol, sum = 0.0;
    for (int i = 0; i < n; i++) {
        double w = rtol * fabs(ga->x1[i]) + ga->atol[i];
        double r = e[i] / w;
        sum += r * r;
    }
    return n > 0 ? sqrt(sum / n) : 0.0;
}

/* One step of size h from (t0, x0): 0 accepted or rejected by the error test (*err set),
 * > 0 the Newton iteration failed recoverably, < 0 unrecoverably. */
static int try_step(pl_ga *ga, double h, double *err)
{
    pl_sim_ctx *c = ga->c;
    int nd = ga->nd, nx = ga->nx, na = ga->na;
    double t1 = ga->t0 + h, ka, kb;
    slopes(ga, h, &ka, &kb);
    ga->g = sqrt(kb);
    memcpy(ga->acc, ga->f0 + nd, sizeof(double) * (size_t)na); /* predictor: constant acceleration */
    update(ga, h);
    int r = eval(ga, t1);
    if (r) return r < 0 ? PL_GA_RHS_FAIL : 1;
    double del_prev = 0.0;
    for (int k = 0;; k++) {
        ga->iters++;
        /* (I - g J) [dq; dv; dxc] = [0; g R] gives dv = g dA for the residual R = f(x1) - A */
        memset(ga->dx, 0, sizeof(double) * (size_t)nd);
        for (int j = 0; j < na; j++) ga->dx[nd + j] = ga->g * (ga->f1[nd + j] - ga->acc[j]);
        int ls = pl_sim_structured_solve(c, ga->dx, ga->dx);
        if (ls < 0) return PL_GA_LSOLVE_FAIL;
        if (ls > 0) return 1;
        for (int j = 0; j < na; j++) ga->acc[j] += ga->dx[nd + j] / ga->g;
        /* the change of x1 (positions kb dA, rates ka dA) in units of the tolerance */
        for (int j = 0; j < na; j++) {
            double dA = ga->dx[nd + j] / ga->g;
            if (j < nd) ga->dx[j] = kb * dA;
            ga->dx[nd + j] = ka * dA;
        }
        double del = wrms(ga, ga->dx, nx);
        int noise = 1; /* the correction is at the rounding of x1: nothing left to converge */
        for (int i = 0; i < nx && noise; i++) noise = fabs(ga->dx[i]) <= 1e-13 * fabs(ga->x1[i]);
        update(ga, h);
        r = eval(ga, t1);
        if (r) return r < 0 ? PL_GA_RHS_FAIL : 1;
        if (c->n_factor != ga->factor_seen) { /* a new factor: forget the old rate */
            ga->factor_seen = c->n_factor;
            ga->rate = 1.0;
        }
        if (k > 0) ga->rate = fmax(0.3 * ga->rate, del / del_prev);
        if (fmin(ga->rate, 1.0) * del <= PL_GA_NEWTON_TOL || noise) break;
        if ((k > 0 && del > 2.0 * del_prev) || k + 1 >= PL_GA_MAX_ITERS) return 1;
        del_prev = del;
    }
    /* local error of the positions: cerr h^2 (q''1 - q''0). The full FEM's electrical
     * coordinates are left out: their modes near 1e10 rad/s are never resolved, and their
     * deviation from the quasi-static value rings at -rho per step. */
    for (int i = 0; i < nd; i++)
        ga->dx[i] = c->s->dof_elec[c->s->qz[i]] ? 0.0 : ga->cerr * h * h * (ga->f1[nd + i] - ga->f0[nd + i]);
    *err = ga->h_fixed > 0.0 ? 0.0 : wrms(ga, ga->dx, nd);
    return 0;
}

/* Hermite interpolation of the last step [tp, t0] at t into out (nx values). */
static void interp(const pl_ga *ga, double t, double *out)
{
    double h = ga->t0 - ga->tp;
    if (!(h > 0.0) || t >= ga->t0) {
        memcpy(out, ga->x0, sizeof(double) * (size_t)ga->nx);
        return;
    }
    double s = (t - ga->tp) / h, s2 = s * s, s3 = s2 * s;
    double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    for (int i = 0; i < ga->nx; i++)
        out[i] = h00 * ga->xp[i] + h10 * h * ga->fp[i] + h01 * ga->x0[i] + h11 * h * ga->f0[i];
}

/* The root of the tip rate in the last step (sign change from gp to g1), by the Illinois
 * variant of regula falsi on the interpolant. */
static double locate_root(pl_ga *ga, double gp, double g1)
{
    double ta = ga->tp, tb = ga->t0, ga_ = gp, gb = g1;
    int side = 0;
    for (int it = 0; it < 100 && tb - ta > 1e-15 * fmax(1.0, fabs(tb)); it++) {
        double tm = tb - gb * (tb - ta) / (gb - ga_);
        if (!(tm > ta && tm < tb)) tm = 0.5 * (ta + tb);
        interp(ga, tm, ga->dx);
        double gm = root_fn(ga, tm, ga->nout);
        if (gm == 0.0) return tm;
        if ((gm < 0.0) == (gb < 0.0)) {
            tb = tm, gb = gm;
            if (side == -1) ga_ *= 0.5;
            side = -1;
        } else {
            ta = tm, ga_ = gm;
            if (side == 1) gb *= 0.5;
            side = 1;
        }
    }
    return tb;
}

/* Takes one accepted step (shrinking on failures); the stop time bounds it. */
static int step(pl_ga *ga)
{
    int nx = ga->nx;
    for (;;) {
        double h = ga->h_fixed > 0.0 ? ga->h_fixed : ga->h;
        int clipped = 0;
        if (ga->have_stop) {
            double rem = ga->tstop - ga->t0;
            if (h >= rem || rem - h < 1e-9 * h) h = rem, clipped = 1; /* no sliver left */
            else if (h > 0.75 * rem && ga->h_fixed == 0.0) h = 0.5 * rem;
        }
        if (!(h > 4.0 * 2.2e-16 * fmax(1.0, fabs(ga->t0)))) return PL_GA_STEP_TINY;
        double err = 0.0;
        int r = try_step(ga, h, &err);
        if (r < 0) return r;
        if (r > 0) { /* Newton failure, singular matrix or a NaN: a smaller step */
            ga->conv_fails++;
            if (ga->h_fixed > 0.0) return PL_GA_LSOLVE_FAIL;
            ga->h = 0.25 * h;
            continue;
        }
        double fac = err > 0.0 ? PL_GA_SAFETY * pow(err, -1.0 / 3.0) : PL_GA_GROW;
        if (err > 1.0) {
            ga->err_fails++;
            ga->h = h * fmax(PL_GA_SHRINK, fmin(fac, 0.9));
            continue;
        }
        /* accepted: the step becomes the interpolation interval */
        ga->steps++;
        memcpy(ga->xp, ga->x0, sizeof(double) * (size_t)nx);
        memcpy(ga->fp, ga->f0, sizeof(double) * (size_t)nx);
        memcpy(ga->x0, ga->x1, sizeof(double) * (size_t)nx);
        memcpy(ga->f0, ga->f1, sizeof(double) * (size_t)nx);
        memcpy(ga->a0, ga->a1, sizeof(double) * (size_t)ga->na);
        ga->tp = ga->t0;
        ga->t0 = clipped ? ga->tstop : ga->t0 + h;
        ga->first = 0;
        /* keep the step where the change would be small: every change costs a factorization */
        fac = fmin(fac, PL_GA_GROW);
        if (!clipped || fac < 1.0) {
            if (fac < 1.0 || fac > 1.2) ga->h = h * fac;
            else ga->h = h;
        }
        return 0;
    }
}

int pl_ga_advance(pl_sim_ctx *c, double tout, double *tret)
{
    pl_ga *ga = c->integ;
    double *out = N_VGetArrayPointer(c->x);
    long n = 0;
    if (ga->need_start && start(ga) != 0) return PL_GA_RHS_FAIL;
    for (;;) {
        if (ga->root_pending && ga->t_root <= tout) {
            ga->root_pending = 0;
            interp(ga, ga->t_root, out);
            *tret = ga->t_root;
            return PL_INTEG_ROOT;
        }
        if (ga->have_stop && ga->t0 >= ga->tstop && ga->tstop <= tout) {
            memcpy(out, ga->x0, sizeof(double) * (size_t)ga->nx);
            *tret = ga->tstop;
            ga->have_stop = 0;
            return PL_INTEG_TSTOP;
        }
        if (ga->t0 >= tout) {
            interp(ga, tout, out);
            *tret = tout;
            return 0;
        }
        if (++n > ga->max_steps) return PL_GA_TOO_MUCH_WORK;
        int r = step(ga);
        if (r < 0) return r;
        double g1 = root_fn(ga, ga->t0, ga->nx1);
        double gp = ga->g0_root;
        ga->g0_root = g1;
        if ((gp < 0.0 && g1 > 0.0) || (gp > 0.0 && g1 < 0.0)) {
            ga->t_root = locate_root(ga, gp, g1);
            ga->root_pending = 1;
        } else if (g1 == 0.0 && gp != 0.0) {
            ga->t_root = ga->t0;
            ga->root_pending = 1;
        }
    }
}

int pl_ga_probe(pl_sim_ctx *c, double t, double h, const double *x0, const double *a0, double *x1,
                double *a1)
{
    pl_ga *ga = c->integ;
    memcpy(ga->x1, x0, sizeof(double) * (size_t)ga->nx);
    if (eval(ga, t) != 0) return PL_GA_RHS_FAIL;
    memcpy(ga->x0, x0, sizeof(double) * (size_t)ga->nx);
    memcpy(ga->f0, ga->f1, sizeof(double) * (size_t)ga->nx);
    memcpy(ga->a0, a0, sizeof(double) * (size_t)ga->na);
    ga->t0 = t;
    ga->first = 0;
    double save = ga->h_fixed, err;
    ga->h_fixed = h;
    int r = try_step(ga, h, &err);
    ga->h_fixed = save;
    if (r) return r < 0 ? r : PL_GA_LSOLVE_FAIL;
    memcpy(x1, ga->x1, sizeof(double) * (size_t)ga->nx);
    memcpy(a1, ga->a1, sizeof(double) * (size_t)ga->na);
    return 0;
}
