/* The controller block (controller.h): allocation, the reference maneuver, accessors. */
#include "control_io.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void pl_controller_free(pl_controller *c)
{
    if (!c) return;
    pl_free(c->Sx);
    pl_free(c->R);
    pl_free(c->Ac);
    pl_free(c->Bc);
    pl_free(c->Cc);
    pl_free(c->Dc);
    pl_free(c->in);
    pl_free(c->state_name);
    pl_free(c);
}

pl_controller *pl_ctl_new(const pl_system *s, int nm, int nc, int nd, int full_state, pl_error *err)
{
    pl_controller *c = pl_calloc(1, sizeof *c);
    if (!c) {
        pl_fail(err, PL_E_NOMEM, "out of memory for a controller");
        return NULL;
    }
    size_t n2 = 2 * (size_t)s->nq, m = (size_t)nm, k = (size_t)nc, d = (size_t)nd;
    c->nq = s->nq;
    c->nu = s->nu;
    c->nm = nm;
    c->nc = nc;
    c->nd = nd;
    c->full_state = full_state;
    int bad = 0;
    if (!full_state) bad |= !(c->Sx = pl_calloc(m * n2, sizeof(double)));
    bad |= !(c->R = pl_calloc(2 * m, sizeof(double)));
    if (nc > 0) {
        bad |= !(c->Ac = pl_calloc(k * k, sizeof(double)));
        bad |= !(c->Bc = pl_calloc(k * m, sizeof(double)));
        bad |= !(c->Cc = pl_calloc(d * k, sizeof(double)));
        bad |= !(c->state_name = pl_calloc(k, sizeof *c->state_name));
    }
    bad |= !(c->Dc = pl_calloc(d * m, sizeof(double)));
    bad |= !(c->in = pl_calloc(d, sizeof(int)));
    if (bad) {
        pl_controller_free(c);
        pl_fail(err, PL_E_NOMEM, "out of memory for a controller of %d measurements and %d states", nm, nc);
        return NULL;
    }
    return c;
}

/* 1 when row i of Sx is exactly the unit row e_j. */
static int unit_row(const pl_controller *c, int i, int j)
{
    size_t nm = (size_t)c->nm;
    for (int l = 0; l < 2 * c->nq; l++)
        if (c->Sx[(size_t)i + nm * (size_t)l] != (l == j ? 1.0 : 0.0)) return 0;
    return 1;
}

void pl_ctl_finish(pl_controller *c)
{
    int any = 0;
    size_t nm = (size_t)c->nm;
    for (int i = 0; i < c->nm; i++) {
        int th = c->full_state ? i == 0 : unit_row(c, i, 0);
        int om = c->full_state ? i == c->nq : unit_row(c, i, c->nq);
        c->R[i] = th ? 1.0 : 0.0;
        c->R[nm + (size_t)i] = om ? 1.0 : 0.0;
        any |= th | om;
    }
    if (!any) {
        pl_free(c->R);
        c->R = NULL;
    }
    c->ref = c->ref0;
}

static const char *ref_text(const pl_reference *r, char *buf, size_t len)
{
    if (r->kind == PL_REF_CYCLOID)
        snprintf(buf, len, "cycloid:%.17g,%.17g,%.17g", r->angle, r->duration, r->t0);
    else
        snprintf(buf, len, "step:%.17g,%.17g", r->angle, r->t0);
    return buf;
}

pl_status pl_controller_set_reference(pl_controller *c, const pl_reference *r, pl_error *err)
{
    if (!c) return pl_fail(err, PL_E_INVALID, "reference: the controller is missing");
    if (!r || r->kind == PL_REF_NONE) {
        c->ref = c->ref0;
        return PL_OK;
    }
    char t[160];
    if (r->kind != PL_REF_STEP && r->kind != PL_REF_CYCLOID)
        return pl_fail(err, PL_E_INVALID, "reference kind = %d: unknown (allowed: none, step, cycloid)",
                       (int)r->kind);
    if (!isfinite(r->angle) || !isfinite(r->t0) || !(r->t0 >= 0.0))
        return pl_fail(err, PL_E_INVALID, "reference %s: angle and t0 must be finite, t0 >= 0",
                       ref_text(r, t, sizeof t));
    if (r->kind == PL_REF_CYCLOID && !(isfinite(r->duration) && r->duration > 0.0))
        return pl_fail(err, PL_E_INVALID, "reference %s: the duration must be finite and > 0 s",
                       ref_text(r, t, sizeof t));
    if (!c->R)
        return pl_fail(
            err, PL_E_INVALID,
            "reference %s: the controller measures neither theta nor theta_dot (allowed: a controller that does)",
            ref_text(r, t, sizeof t));
    if (c->ref_final && r->angle != c->ref0.angle)
        return pl_fail(
            err, PL_E_INVALID,
            "reference %s ends at %.17g rad but the controller's THETA_REF is %.17g rad (allowed: the same final angle)",
            ref_text(r, t, sizeof t), r->angle, c->ref0.angle);
    c->ref = *r;
    return PL_OK;
}

int pl_controller_nstates(const pl_controller *c) { return c ? c->nc : 0; }

const char *pl_controller_state_name(const pl_controller *c, int i)
{
    return c && i >= 0 && i < c->nc ? c->state_name[i] : "";
}
