/* The inputs of the time simulation: signals, held inputs and the controllers (the linear
 * block of controller.h and the callback), continuous inside the right-hand side or sampled
 * with a zero-order hold, an optional one-sample delay and saturation of their part. */
#include "sim.h"

#include <math.h>
#include <string.h>

static int all_finite(const double *v, size_t n)
{
    for (size_t i = 0; v && i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static pl_status check_ctrl(const pl_system *s, const pl_sim_options *o, pl_error *err)
{
    const pl_controller *k = o->ctrl;
    if (k->nq != s->nq)
        return pl_fail(err, PL_E_INVALID, "controller: built for %d coordinates, the model has %d (allowed: %d)",
                       k->nq, s->nq, s->nq);
    if (k->nm < 1 || k->nc < 0 || k->nd < 0)
        return pl_fail(err, PL_E_INVALID,
                       "controller: sizes nm = %d, nc = %d, nd = %d (allowed: nm >= 1, nc >= 0, nd >= 0)",
                       k->nm, k->nc, k->nd);
    if (k->full_state && k->nm != 2 * s->nq)
        return pl_fail(err, PL_E_INVALID, "controller: full state with %d measurements (allowed: 2 ndof = %d)",
                       k->nm, 2 * s->nq);
    if (!k->full_state && !k->Sx)
        return pl_fail(err, PL_E_INVALID, "controller: no measurement matrix Sx (allowed: Sx or full state)");
    if (k->nd > 0 && !k->in) return pl_fail(err, PL_E_INVALID, "controller: %d outputs without driven inputs", k->nd);
    for (int j = 0; j < k->nd; j++)
        if (k->in[j] < 0 || k->in[j] >= s->nu)
            return pl_fail(err, PL_E_INVALID, "controller: output %d drives input %d (allowed: 0 to %d)", j + 1,
                           k->in[j], s->nu - 1);
    if (k->nc > 0 && (!k->Ac || !k->Bc || !k->Cc))
        return pl_fail(err, PL_E_INVALID, "controller: %d states need Ac, Bc and Cc", k->nc);
    size_t nm = (size_t)k->nm, nc = (size_t)k->nc, nd = (size_t)k->nd, nx = 2 * (size_t)s->nq;
    struct { const double *v; size_t n; const char *name; } arr[] = {
        {k->full_state ? NULL : k->Sx, nm * nx, "Sx"}, {k->R, nm * 2, "R"}, {k->Ac, nc * nc, "Ac"},
        {k->Bc, nc * nm, "Bc"},  {k->Cc, nd * nc, "Cc"}, {k->Dc, nd * nm, "Dc"}};
    for (size_t i = 0; i < sizeof arr / sizeof arr[0]; i++)
        if (!all_finite(arr[i].v, arr[i].n))
            return pl_fail(err, PL_E_INVALID, "controller: %s has a non-finite entry (allowed: finite values)",
                           arr[i].name);
    if (!(isfinite(k->Ts) && k->Ts >= 0.0))
        return pl_fail(err, PL_E_INVALID, "controller: Ts = %g (allowed: 0 = continuous, or > 0 s)", k->Ts);
    if (k->Ts > 0.0 && !(fabs(o->sample_time - k->Ts) <= 1e-12 * k->Ts))
        return pl_fail(err, PL_E_INVALID,
                       "controller: discrete with Ts = %g s, sample_time = %g s (allowed: sample_time = Ts)",
                       k->Ts, o->sample_time);
    if (k->Ts == 0.0 && o->sample_time > 0.0 && k->nc > 0)
        return pl_fail(err, PL_E_INVALID,
                       "controller: continuous with %d states, sample_time = %g s (allowed: a discrete "
                       "controller with Ts = sample_time, or one without states)",
                       k->nc, o->sample_time);
    const pl_reference *r = &k->ref;
    if (r->kind != PL_REF_NONE && r->kind != PL_REF_STEP && r->kind != PL_REF_CYCLOID)
        return pl_fail(err, PL_E_INVALID, "controller: reference kind %d (allowed: none, step, cycloid)", (int)r->kind);
    /* a step from t0 = -inf is a constant reference (a PD's THETA_REF) */
    if (r->kind != PL_REF_NONE &&
        !(isfinite(r->angle) && (isfinite(r->t0) || (r->kind == PL_REF_STEP && r->t0 == -INFINITY))))
        return pl_fail(err, PL_E_INVALID, "controller: reference angle and t0 must be finite");
    if (r->kind == PL_REF_CYCLOID && !(isfinite(r->duration) && r->duration > 0.0))
        return pl_fail(err, PL_E_INVALID, "controller: cycloid duration = %g s (allowed: > 0, finite)", r->duration);
    return PL_OK;
}

pl_status pl_simc_check(const pl_system *s, const pl_sim_options *o, pl_error *err)
{
    if (!(isfinite(o->sample_time) && o->sample_time >= 0.0))
        return pl_fail(err, PL_E_INVALID, "sample_time = %g: out of range (allowed: 0 = continuous, or > 0 s, finite)",
                       o->sample_time);
    if (o->delay != 0 && o->delay != 1)
        return pl_fail(err, PL_E_INVALID, "delay = %d: out of range (allowed: 0 or 1 sample)", o->delay);
    if (o->delay && o->sample_time == 0.0)
        return pl_fail(err, PL_E_INVALID, "delay = 1: needs sample_time > 0 (allowed in continuous control: 0)");
    for (int j = 0; j < s->nu; j++) {
        double lo = o->u_min ? o->u_min[j] : -INFINITY, hi = o->u_max ? o->u_max[j] : INFINITY;
        if (isnan(lo) || isnan(hi) || lo > hi)
            return pl_fail(err, PL_E_INVALID, "saturation of %s: [%g, %g] (allowed: u_min <= u_max, not NaN)",
                           pl_system_input_name(s, j), lo, hi);
    }
    return o->ctrl ? check_ctrl(s, o, err) : PL_OK;
}

pl_status pl_simc_alloc(pl_sim_ctx *c, pl_error *err)
{
    const pl_sim_options *o = c->o;
    const pl_controller *k = o->ctrl;
    size_t nu = (size_t)c->s->nu, nm = k ? (size_t)k->nm : 0, nd = k ? (size_t)k->nd : 0;
    size_t nc = k ? (size_t)k->nc : 0;
    c->sampled = o->sample_time > 0.0;
    c->ctrl_rhs = k && !c->sampled;
    c->fn_rhs = o->controller && !c->sampled;
    c->nc = c->ctrl_rhs ? (int)nc : 0;
    size_t lim = (o->u_min ? nu : 0) + (o->u_max ? nu : 0);
    c->ctl_mem = pl_dalloc(4 * nu + lim + 2 * nc + nm + nd + 1, err);
    c->sat = c->ctl_mem ? pl_calloc(nu + 1, 1) : NULL;
    if (!c->sat) {
        pl_simc_free(c);
        return pl_fail(err, PL_E_NOMEM, "out of memory for the controller state");
    }
    double *m = c->ctl_mem;
    c->u_hold = m, m += nu;
    c->u_samp = m, m += nu;
    c->u_next = m, m += nu;
    c->ufn = m, m += nu;
    if (o->u_min) c->u_min = m, memcpy(m, o->u_min, sizeof(double) * nu), m += nu;
    if (o->u_max) c->u_max = m, memcpy(m, o->u_max, sizeof(double) * nu), m += nu;
    c->xc_disc = m, m += nc;
    c->xc_tmp = m, m += nc;
    c->meas = m, m += nm;
    c->ud = m;
    return PL_OK;
}

void pl_simc_free(pl_sim_ctx *c)
{
    pl_free(c->ctl_mem);
    pl_free(c->sat);
    c->ctl_mem = NULL;
    c->sat = NULL;
}

void pl_simc_clear(pl_sim_ctx *c)
{
    size_t nu = (size_t)c->s->nu, nc = c->o->ctrl ? (size_t)c->o->ctrl->nc : 0;
    memset(c->u_hold, 0, sizeof(double) * nu);
    memset(c->u_samp, 0, sizeof(double) * nu);
    memset(c->u_next, 0, sizeof(double) * nu);
    memset(c->xc_disc, 0, sizeof(double) * nc);
    memset(c->sat, 0, nu);
    c->held = 0;
}

void pl_simc_measure(const pl_controller *k, const double *q, const double *qd, const double *rho,
                     double *m)
{
    int nq = k->nq, nm = k->nm;
    if (k->full_state) {
        for (int i = 0; i < nq; i++) {
            m[i] = q[i];
            m[nq + i] = qd ? qd[i] : 0.0;
        }
    } else {
        memset(m, 0, sizeof(double) * (size_t)nm);
        for (int i = 0; i < 2 * nq; i++) {
            double x = i < nq ? q[i] : (qd ? qd[i - nq] : 0.0);
            if (x == 0.0) continue;
            const double *col = &k->Sx[(size_t)i * (size_t)nm];
            for (int r = 0; r < nm; r++) m[r] += col[r] * x;
        }
    }
    if (rho && k->R)
        for (int r = 0; r < nm; r++) m[r] -= k->R[r] * rho[0] + k->R[nm + r] * rho[1];
}

void pl_simc_reference(const pl_controller *k, double t, double mid, double rho[2])
{
    pl_reference_eval(&k->ref, k->ref.kind == PL_REF_STEP ? mid : t, rho);
}

/* ud = Cc xc + Dc m (nd values) */
static void ctrl_output(const pl_controller *k, const double *xc, const double *m, double *ud)
{
    int nd = k->nd, nc = k->nc, nm = k->nm;
    memset(ud, 0, sizeof(double) * (size_t)nd);
    for (int i = 0; i < nc; i++)
        for (int j = 0; j < nd; j++) ud[j] += k->Cc[(size_t)i * (size_t)nd + (size_t)j] * xc[i];
    for (int r = 0; k->Dc && r < nm; r++)
        for (int j = 0; j < nd; j++) ud[j] += k->Dc[(size_t)r * (size_t)nd + (size_t)j] * m[r];
}

/* out = Ac xc + Bc m (nc values; out must not alias xc) */
static void ctrl_state(const pl_controller *k, const double *xc, const double *m, double *out)
{
    int nc = k->nc, nm = k->nm;
    memset(out, 0, sizeof(double) * (size_t)nc);
    for (int l = 0; l < nc; l++)
        for (int i = 0; i < nc; i++) out[i] += k->Ac[(size_t)l * (size_t)nc + (size_t)i] * xc[l];
    for (int r = 0; r < nm; r++)
        for (int i = 0; i < nc; i++) out[i] += k->Bc[(size_t)r * (size_t)nc + (size_t)i] * m[r];
}

/* Clamps the controllers' part uc to the limits; sat[j] = 1 where it was clipped. */
static void saturate(pl_sim_ctx *c, double *uc)
{
    if (!c->u_min && !c->u_max) return;
    for (int j = 0; j < c->s->nu; j++) {
        double lo = c->u_min ? c->u_min[j] : -INFINITY, hi = c->u_max ? c->u_max[j] : INFINITY;
        c->sat[j] = uc[j] < lo || uc[j] > hi;
        if (uc[j] < lo) uc[j] = lo;
        if (uc[j] > hi) uc[j] = hi;
    }
}

/* The controllers' part at time t of the state q, qd (c->q, c->qd), into c->uc. */
static int controllers(pl_sim_ctx *c, double t, double mid, const double *xc, double *xcdot, int discrete)
{
    const pl_system *s = c->s;
    const pl_sim_options *o = c->o;
    const pl_controller *k = o->ctrl;
    size_t nu = (size_t)s->nu;
    int r = 0;
    memset(c->uc, 0, sizeof(double) * nu);
    if (k) {
        double rho[2];
        pl_simc_reference(k, t, mid, rho);
        pl_simc_measure(k, c->q, c->qd, rho, c->meas);
        ctrl_output(k, discrete ? c->xc_disc : xc, c->meas, c->ud);
        for (int j = 0; j < k->nd; j++) c->uc[k->in[j]] += c->ud[j];
        if (xcdot && k->nc > 0) ctrl_state(k, xc, c->meas, xcdot);
        if (discrete && k->nc > 0) { /* xc[k+1] = Ac xc[k] + Bc m[k] */
            ctrl_state(k, c->xc_disc, c->meas, c->xc_tmp);
            memcpy(c->xc_disc, c->xc_tmp, sizeof(double) * (size_t)k->nc);
        }
    }
    if (o->controller) {
        pl_system_outputs(s, c->q, c->y);
        memset(c->ufn, 0, sizeof(double) * nu);
        r = o->controller(t, c->q, c->qd, c->y, c->ufn, o->controller_user);
        for (size_t j = 0; j < nu; j++) c->uc[j] += c->ufn[j];
    }
    saturate(c, c->uc);
    return r;
}

int pl_simc_inputs(pl_sim_ctx *c, double t, const double *xc, double *xcdot)
{
    const pl_system *s = c->s;
    const pl_sim_options *o = c->o;
    int nu = s->nu;
    for (int j = 0; j < nu; j++) c->u[j] = o->inputs ? pl_signal_eval_piece(o->inputs[j], t, c->seg_mid) : 0.0;
    if (c->held) /* (a zero hold adds nothing, not even the sign of a zero) */
        for (int j = 0; j < nu; j++) c->u[j] += c->u_hold[j];
    if (c->sampled) {
        for (int j = 0; j < nu; j++) c->u[j] += c->u_samp[j];
        return 0;
    }
    if (!c->ctrl_rhs && !c->fn_rhs) return 0;
    pl_sys_z_to_q(s, c->z, c->q);
    pl_sys_z_to_q(s, c->zd, c->qd);
    int r = controllers(c, t, c->seg_mid, xc, xcdot, 0);
    for (int j = 0; j < nu; j++) c->u[j] += c->uc[j];
    return r;
}

int pl_simc_sample(pl_sim_ctx *c, double t, const double *xv)
{
    const pl_system *s = c->s;
    size_t nu = (size_t)s->nu;
    if (!c->o->ctrl && !c->o->controller) return 0;
    memset(c->z, 0, sizeof(double) * (size_t)c->nz);
    memset(c->zd, 0, sizeof(double) * (size_t)c->nz);
    for (int i = 0; i < c->nd; i++) {
        c->z[s->qz[i]] = xv[i];
        c->zd[s->qz[i]] = xv[c->nd + i];
    }
    pl_sys_z_to_q(s, c->z, c->q);
    pl_sys_z_to_q(s, c->zd, c->qd);
    int r = controllers(c, t, t, NULL, NULL, c->o->ctrl && c->o->ctrl->Ts > 0.0);
    if (c->o->delay) {
        memcpy(c->u_samp, c->u_next, sizeof(double) * nu);
        memcpy(c->u_next, c->uc, sizeof(double) * nu);
    } else {
        memcpy(c->u_samp, c->uc, sizeof(double) * nu);
    }
    return r;
}
